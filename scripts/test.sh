#!/usr/bin/env bash
# The test command (README, Quickstart).
#
#   bash scripts/test.sh          what a contributor needs: the Python dependencies into .venv (no
#                                 package build), one C++ build (the library, the FMU, every GoogleTest
#                                 suite, the C examples; warnings are errors), ctest, and pytest of this
#                                 source tree against that build's library with every integration
#                                 (python-control, MuJoCo, FMPy, sweeps with Dask), without the tests
#                                 marked slow (python/tests/conftest.py: half of the suite's time).
#   bash scripts/test.sh --full   everything (CI: .ci/run): the package installed by pip, the
#                                 benchmarks' build and smoke tests, the firmware loop's host programs
#                                 and the Cortex-M4F image on QEMU, the Linux RT loop, the MuJoCo
#                                 example, the CMake / pkg-config / FetchContent consumers and the
#                                 wheel, pytest against the installed package, and the hardening jobs
#                                 (ASan+UBSan build and pytest, valgrind, TSan, fuzzers).
#
# Both print the elapsed time at each step. ccache is used when it is installed (bootstrap installs it):
# it does nothing for a first build, and makes the next ones fast.
set -euo pipefail
cd "$(dirname "$0")/.."
full=0
case "${1:-}" in
  --full) full=1 ;;
  "") ;;
  *) echo "usage: bash scripts/test.sh [--full]" >&2; exit 2 ;;
esac
T0=$SECONDS
step() { echo "== test: $1 (t = $((SECONDS - T0)) s)"; }

if command -v ccache >/dev/null 2>&1; then
  # CMake takes these as the default launcher of every tree it configures (also pip's and the CI scripts').
  export CMAKE_C_COMPILER_LAUNCHER=${CMAKE_C_COMPILER_LAUNCHER:-ccache} CMAKE_CXX_COMPILER_LAUNCHER=${CMAKE_CXX_COMPILER_LAUNCHER:-ccache}
  export CCACHE_BASEDIR=${CCACHE_BASEDIR:-$PWD}
fi

if [ $full -eq 0 ]; then
  step "bootstrap --system (the Debian packages: compilers, CMake, Eigen, GoogleTest)"
  bash scripts/bootstrap.sh --system
  # The Python side (.venv, pip: 1-2 min, mostly waiting on files) installs beside the C++ build, which
  # needs no Python; pytest waits for it.
  mkdir -p build
  step "bootstrap --deps-only in the background (.venv with the Python dependencies and extras; log: build/bootstrap-python.log)"
  bash scripts/bootstrap.sh --deps-only > build/bootstrap-python.log 2>&1 &
  pip_pid=$!
  trap 'kill $pip_pid 2>/dev/null || true' EXIT

  # Clang-14 with the test programs at -O0 and one precompiled header that holds the template
  # instantiations of the core's headers (cpp/tests/CMakeLists.txt): the suites compile in a fifth of the
  # time GCC takes for them at any -O level (GCC instantiates the controller stack again in every suite).
  # The library and the FMU are Release (-O3), as shipped. Without clang-14: the default compiler.
  B=build/fast
  if command -v clang++-14 >/dev/null 2>&1; then
    compiler=(-DCMAKE_C_COMPILER=clang-14 -DCMAKE_CXX_COMPILER=clang++-14 -DFLEXJOINT_TEST_OPTIMIZATION=-O0
              -DFLEXJOINT_TEST_PCH=ON)
  else
    echo "test: clang++-14 not found (bootstrap installs it): building with the default compiler, slower"
    compiler=()
  fi
  step "C++: configure, build (warnings are errors)"
  # Not in this build (they are in --full): the benchmarks, the firmware loop's host programs, the RT loop.
  cmake -S . -B $B -G Ninja -DCMAKE_BUILD_TYPE=Release -DFLEXJOINT_WERROR=ON -DFLEXJOINT_BUILD_BENCH=OFF \
    -DFLEXJOINT_BUILD_FIRMWARE_HOST=OFF -DFLEXJOINT_BUILD_RT_LOOP=OFF "${compiler[@]}" >/dev/null
  cmake --build $B --parallel 2
  # Not here (--full runs them): the GoogleTest cases of CTEST_SLOW, tens of seconds each at -O0.
  CTEST_SLOW='^(Dob\.IdleStartsOfAnyLengthKeepTheLink)$'  # 40 s: idle starts of 0-60 s at the 16 corners
  step "ctest (not $CTEST_SLOW)"
  ctest --test-dir $B --output-on-failure --parallel 2 -E "$CTEST_SLOW"

  step "waiting for the Python side of the bootstrap"
  if ! wait $pip_pid; then
    cat build/bootstrap-python.log
    echo "test: bootstrap --deps-only failed (its log above)" >&2
    exit 1
  fi
  trap - EXIT

  step "pytest: this source tree against $B/libflexjoint.so (and its FMU binary), two workers, not the slow ones"
  (cd python/tests && PYTHONPATH="$PWD/.." FLEXJOINT_LIBRARY="$PWD/../../$B/libflexjoint.so" \
     ../../.venv/bin/python -m pytest -q -p no:cacheprovider --rootdir=. -n 2 --dist loadfile -m "not slow" .)
  step "done (bash scripts/test.sh --full runs everything, also the pytest marked slow: python/tests/conftest.py)"
  exit 0
fi

step "bootstrap (the package installed into .venv by pip; clang-14)"
FLEXJOINT_WERROR=1 bash scripts/bootstrap.sh --with-clang
bash scripts/ci/sweep.sh

# Every target with clang-14, the test programs at -O0 with the precompiled header as in the fast path
# (GCC took 21-31 min for this tree on 2 cores, clang 7-14 min; the library, the FMU, the benchmarks and
# the RT loop are Release -O3 either way). The shipped code (the library and the FMU) is built with GCC,
# warnings as errors, by the bootstrap's pip install (FLEXJOINT_WERROR=1): both compilers' warnings gate
# a merge.
step "C++: configure, build every target with clang-14 (warnings are errors), ctest"
ci_compiler=()
if command -v clang++-14 >/dev/null 2>&1; then
  ci_compiler=(-DCMAKE_C_COMPILER=clang-14 -DCMAKE_CXX_COMPILER=clang++-14 -DFLEXJOINT_TEST_OPTIMIZATION=-O0
               -DFLEXJOINT_TEST_PCH=ON)
else
  echo "test: clang++-14 not found (bootstrap installs it): building every target with the default compiler, slower"
fi
cmake -S . -B build/ci -G Ninja -DCMAKE_BUILD_TYPE=Release -DFLEXJOINT_WERROR=ON -DFLEXJOINT_BUILD_BENCH=ON \
  -DFLEXJOINT_BUILD_FIRMWARE_HOST=ON -DFLEXJOINT_BUILD_RT_LOOP=ON "${ci_compiler[@]}" >/dev/null
cmake --build build/ci --parallel 2
ctest --test-dir build/ci --output-on-failure --parallel 2

step "Cortex-M4F firmware on QEMU"
bash scripts/ci/cortex_m.sh  # Cortex-M4F float firmware on QEMU vs the host build (issue 8)

step "integrations"
bash scripts/ci/integ.sh   # python-control and MuJoCo extras, MuJoCo example (integ)
step "interop"
# FLEXJOINT_WERROR=1 as in the bootstrap: the wheel's build (scripts/wheel.sh) reuses that build dir
FLEXJOINT_WERROR=1 FLEXJOINT_INSTALL_FROM=build/ci bash scripts/ci/interop.sh

step "pytest against the installed package"
# Run from a neutral directory so the installed package (not the source tree) is tested.
(cd python/tests && env -u FLEXJOINT_LIBRARY ../../.venv/bin/python -m pytest -q -p no:cacheprovider --rootdir=. \
   -n 2 --dist loadfile --durations=15 .)

step "hardening"
bash scripts/ci/harden.sh  # issue 10: sanitizers, valgrind, TSan, fuzzers
step "done"
