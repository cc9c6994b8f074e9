#!/usr/bin/env bash
# CI jobs of issue 10 (hardening), called once from scripts/test.sh after the
# main suites. Installs what it needs (idempotent), then:
#   1. ASan+UBSan build of the C++ suite with clang-14 (FLEXJOINT_SANITIZE=address,undefined), ctest with
#      leak checks;
#   2. the pytest suite against that ASan library (LD_PRELOAD of clang's ASan runtime, detect_leaks=0 for Python);
#   3. valgrind memcheck of the C example and of the heap-handle misuse test (--error-exitcode);
#   4. ThreadSanitizer: the threading contract (cpp/harden/tsan_two_handles.cpp), and its --overlap run
#      (what the contract forbids) must be reported;
#   5. the fuzzers, ~45 s each (scripts/fuzz.sh; FUZZ_SECONDS overrides).
# The bad-input corpus (python/tests/corpus) runs in step 2 and in the main pytest.
set -euo pipefail
cd "$(dirname "$0")/../.."
T0=$SECONDS
step() { echo "== harden: $1 (t = $((SECONDS - T0)) s)"; }

# ---- install -------------------------------------------------------------------
pkgs=(clang-14 libclang-rt-14-dev valgrind g++ cmake ninja-build libeigen3-dev libgtest-dev)
missing=()
for p in "${pkgs[@]}"; do dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p"); done
if [ ${#missing[@]} -gt 0 ]; then
  echo "harden: installing Debian packages: ${missing[*]}"
  sudo=""; [ "$(id -u)" -ne 0 ] && sudo="sudo"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi
[ -x .venv/bin/python ] || bash scripts/bootstrap.sh
.venv/bin/python -c "import hypothesis, atheris" 2>/dev/null || .venv/bin/python -m pip install -q ".[harden]"

# ---- 1. ASan + UBSan C++ suite -------------------------------------------------------
step "ASan+UBSan build of the C++ suite (clang-14: the library -O1, the test programs -O0)"
# clang-14, not g++: every target builds in ~6.5 min of wall time on 2 cores, where g++ 12 took ~16 min for a subset
# (measured 2026-12-18: test_closed_loop.cpp alone 61 s against 428 s); clang's UBSan also checks
# indirect calls through mistyped function pointers (-fsanitize=function), which GCC's has not.
# The test programs at -O0 with one precompiled header (FLEXJOINT_TEST_OPTIMIZATION, FLEXJOINT_TEST_PCH:
# Clang keeps the template instantiations of the core's headers in it, cpp/tests/CMakeLists.txt): the
# suites compile in a fraction of the -O1 time; the library stays -O1 for the ASan pytest below.
A=build/asan
CC=clang-14 CXX=clang++-14 cmake -S . -B $A -G Ninja -DCMAKE_BUILD_TYPE=None -DCMAKE_CXX_FLAGS="-O1 -g" \
  -DCMAKE_C_FLAGS="-O1 -g" -DFLEXJOINT_WERROR=ON -DFLEXJOINT_SANITIZE=address,undefined \
  -DFLEXJOINT_BUILD_BENCH=OFF -DFLEXJOINT_TEST_OPTIMIZATION=-O0 -DFLEXJOINT_TEST_PCH=ON >/dev/null
# Everything the standalone build has (every suite, the C examples, the firmware host programs, the RT
# loop, the FMU; 378 s from scratch with clang, measured). With g++ only a subset fitted the CI budget.
cmake --build $A --parallel 2
step "ctest under ASan+UBSan (leaks checked)"
ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1 \
  ctest --test-dir $A --output-on-failure --parallel 2

# ---- 2. pytest against the ASan library ---------------------------------------------
step "pytest against the ASan+UBSan library"
# Every test file that drives the C library through ctypes; the rest (reproduction, claims, metrics,
# bench, the reference self-check) is pure NumPy on top of the same calls and takes most of the
# time under ASan (the full suite: 12 min on the shared VM). HARDEN_ASAN_PYTEST=. runs everything.
ASAN_SUBSET="test_api.py test_practical.py test_properties.py test_hardening.py test_corpus.py \
  test_sampled_mirror.py test_controller.py test_cli.py"
# The library is built by clang, which leaves the ASan/UBSan runtime to the executable: CPython is not
# instrumented, so clang's shared runtime (which carries UBSan's handlers too) is preloaded.
# libstdc++ preloaded too: otherwise ASan's __cxa_throw interceptor finds no real function (CPython does not
# link libstdc++) and the first C++ exception of an extension module (matplotlib) aborts.
LIBASAN=$(clang++-14 -print-file-name=libclang_rt.asan-x86_64.so)
[ -f "$LIBASAN" ] || { echo "harden: clang's ASan runtime not found ($LIBASAN)"; exit 1; }
LIBSTDCXX=$(g++ -print-file-name=libstdc++.so)
(cd python/tests && env LD_PRELOAD="$LIBASAN $LIBSTDCXX" ASAN_OPTIONS=detect_leaks=0:abort_on_error=1 \
   UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1 FLEXJOINT_LIBRARY="$PWD/../../$A/libflexjoint.so" \
   ../../.venv/bin/python -m pytest -q -p no:cacheprovider --rootdir=. -x ${HARDEN_ASAN_PYTEST:-$ASAN_SUBSET})

# ---- 3. valgrind on the C example ------------------------------------------------------
step "valgrind memcheck of the C example and of the heap-handle misuse test"
# The programs of the main build (scripts/test.sh --full built them: the library as shipped); run
# alone, this script builds a RelWithDebInfo tree of them.
EXAMPLE=build/ci/examples/c/fj_example_loop
HANDLES=build/ci/cpp/tests/test_handles
if [ ! -x "$EXAMPLE" ] || [ ! -x "$HANDLES" ]; then
  V=build/valgrind
  cmake -S . -B $V -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DFLEXJOINT_WERROR=ON >/dev/null
  cmake --build $V --parallel 2 --target fj_example_loop test_handles
  EXAMPLE=$V/examples/c/fj_example_loop
  HANDLES=$V/cpp/tests/test_handles
fi
valgrind --quiet --error-exitcode=1 --leak-check=full --errors-for-leak-kinds=definite,indirect \
  --show-leak-kinds=definite,indirect "$EXAMPLE"
# fj_sim_destroy twice, a step after destroy, ... (issue 25 item 11): no "Invalid free", no "Invalid read"
valgrind --quiet --error-exitcode=1 --leak-check=full --errors-for-leak-kinds=definite,indirect \
  --show-leak-kinds=definite,indirect "$HANDLES" --gtest_brief=1

# ---- 4. ThreadSanitizer --------------------------------------------------------------
step "ThreadSanitizer: the threading contract of flexjoint.h (handles in parallel threads, hand-over)"
mkdir -p build/tsan
clang++-14 -std=c++17 -O1 -g -fsanitize=thread -Icpp/include -I/usr/include/eigen3 -DEIGEN_NO_DEBUG \
  cpp/harden/tsan_two_handles.cpp cpp/src/c_api_*.cpp -o build/tsan/tsan_two_handles -pthread
TSAN_OPTIONS=halt_on_error=1 build/tsan/tsan_two_handles
# what the contract forbids (two threads on one handle at once) must be reported: the build sees races
if TSAN_OPTIONS=halt_on_error=1 build/tsan/tsan_two_handles --overlap >/dev/null 2>&1; then
  echo "harden: ThreadSanitizer reported no race for overlapping calls on one handle"; exit 1
fi

# ---- 5. fuzzers ------------------------------------------------------------------------
step "fuzzers (${FUZZ_SECONDS:-45} s each)"
bash scripts/fuzz.sh --seconds "${FUZZ_SECONDS:-45}"

step "done"
