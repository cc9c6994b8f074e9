#!/usr/bin/env bash
# Fuzzers (issue 10): the libFuzzer harness of the C API (clang-14,
# -fsanitize=fuzzer,address,undefined) and the atheris harness of the
# configuration front end (TOML, --set, resolve, C validation).
#
#   bash scripts/fuzz.sh [--minutes N | --seconds N]   (each fuzzer; default 1 minute)
#
# Seeds: fuzz/seeds/ (checked in; regenerate with fuzz/make_seeds.py). The
# corpus that grows while fuzzing lives in build/fuzz/ (never the tracked
# seeds); a finding is written to build/fuzz/crash-* and fails the script.
set -euo pipefail
cd "$(dirname "$0")/.."
SECONDS_EACH=60
while [ $# -gt 0 ]; do
  case "$1" in
    --minutes) SECONDS_EACH=$(( $2 * 60 )); shift 2 ;;
    --seconds) SECONDS_EACH=$2; shift 2 ;;
    *) echo "usage: scripts/fuzz.sh [--minutes N | --seconds N]" >&2; exit 2 ;;
  esac
done
command -v clang++-14 >/dev/null || { echo "fuzz.sh: clang++-14 missing (apt-get install clang-14 libclang-rt-14-dev)" >&2; exit 2; }
[ -x .venv/bin/python ] || bash scripts/bootstrap.sh
.venv/bin/python -c "import atheris" 2>/dev/null || .venv/bin/python -m pip install -q "atheris>=2.3"

F=build/fuzz
mkdir -p $F/c_api $F/config
echo "fuzz: building the C API fuzzer (clang-14, fuzzer+address+undefined)"
clang++-14 -std=c++17 -O1 -g -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all \
  -Icpp/include -I/usr/include/eigen3 -DEIGEN_NO_DEBUG fuzz/c_api_fuzzer.cpp cpp/src/c_api_*.cpp -o $F/c_api_fuzzer

status=0
echo "fuzz: C API, ${SECONDS_EACH} s"
ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 \
  $F/c_api_fuzzer -max_len=8192 -max_total_time="$SECONDS_EACH" -timeout=20 -rss_limit_mb=2048 -print_final_stats=1 \
  -artifact_prefix=$F/ $F/c_api fuzz/seeds/c_api > $F/c_api.log 2>&1 || status=1
grep -E "^stat::number_of_executed_units|^Done|ERROR|invariant" $F/c_api.log || true
[ $status -eq 0 ] || { tail -40 $F/c_api.log; echo "fuzz: C API fuzzer found a problem (see $F/crash-*)" >&2; }

echo "fuzz: configuration front end (atheris), ${SECONDS_EACH} s"
# The installed package (bootstrap), run from fuzz/ so that python/ is not on sys.path.
(cd fuzz && ../.venv/bin/python config_fuzzer.py -max_total_time="$SECONDS_EACH" -timeout=20 -rss_limit_mb=2048 \
  -print_final_stats=1 -artifact_prefix=../$F/ ../$F/config seeds/config) > $F/config.log 2>&1 || status=1
grep -E "^stat::number_of_executed_units|^Done|Error|Uncaught" $F/config.log || true
[ $status -eq 0 ] || { tail -40 $F/config.log; echo "fuzz: a fuzzer found a problem (see $F/crash-*)" >&2; }
exit $status
