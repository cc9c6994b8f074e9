#!/usr/bin/env bash
# Installs what is needed, then runs every test: the C++ suite (GoogleTest and
# the C example, through ctest) and the Python suite (pytest) against the
# installed package.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/bootstrap.sh
bash scripts/ci/sweep.sh

echo "== C++: configure, build (warnings are errors), ctest"
cmake -S . -B build/ci -G Ninja -DCMAKE_BUILD_TYPE=Release -DFLEXJOINT_WERROR=ON -DFLEXJOINT_BUILD_BENCH=ON >/dev/null
cmake --build build/ci --parallel 2
ctest --test-dir build/ci --output-on-failure --parallel 2
bash scripts/ci/cortex_m.sh  # Cortex-M4F float firmware on QEMU vs the host build (issue 8)

bash scripts/ci/integ.sh   # python-control and MuJoCo extras, MuJoCo example (integ)
bash scripts/ci/interop.sh

echo "== Python: pytest"
# Run from a neutral directory so the installed package (not the source tree) is tested.
cd python/tests
env -u FLEXJOINT_LIBRARY ../../.venv/bin/python -m pytest -q -p no:cacheprovider --rootdir=. .

(cd ../.. && bash scripts/ci/harden.sh)  # issue 10: sanitizers, valgrind, TSan, fuzzers (cwd is python/tests here)
