#!/usr/bin/env bash
# Soak run (not in CI): N closed-loop samples per controller through the C API
# (one fj_sim_step per sample), reporting non-finite values (must be 0), stops
# (must be 0), RSS at start, after 1 % and at the end (must be flat), the
# theta_hat range (ADSC) and ns/sample. Writes bench/results/soak.json and
# prints a Markdown table for bench/RESULTS.md.
#
#   bash scripts/soak.sh [--samples N]     (default 1e8 per controller)
set -euo pipefail
cd "$(dirname "$0")/.."
N=100000000
while [ $# -gt 0 ]; do
  case "$1" in
    --samples) N="$2"; shift 2 ;;
    *) echo "usage: scripts/soak.sh [--samples N]" >&2; exit 2 ;;
  esac
done
[ -x .venv/bin/python ] || bash scripts/bootstrap.sh
B=build/soak
cmake -S . -B $B -G Ninja -DCMAKE_BUILD_TYPE=Release -DFLEXJOINT_WERROR=ON >/dev/null
cmake --build $B --parallel 2 --target flexjoint >/dev/null
cc -std=c99 -O2 -Wall -Wextra -Werror -Icpp/include cpp/harden/soak.c -o $B/fj_soak -L$B -lflexjoint \
   -Wl,-rpath,"$PWD/$B" -lm
mkdir -p $B/cfg bench/results
PYTHONPATH=python FLEXJOINT_LIBRARY=$PWD/$B/libflexjoint.so .venv/bin/python - "$B/cfg" <<'PY'
import sys
from flexjoint.config import Config, load_toml
cases = {"open-loop": {"controller": {"kind": "open-loop"}},
         "backstepping": {"controller": {"kind": "backstepping"}},
         "dsc": {"controller": {"kind": "dsc", "filter_time_constants": [0.005] * 3}},
         "adsc": load_toml("recommended")}
for name, data in cases.items():
    with open(f"{sys.argv[1]}/{name}.bin", "wb") as fh:
        fh.write(Config(data).to_c().raw())  # the fj_config bytes, header included
PY
out=bench/results/soak.json
echo "[" > $out.tmp
status=0
first=1
for c in open-loop backstepping dsc adsc; do
  echo "soak: $c, $N samples ..." >&2
  line=$($B/fj_soak $B/cfg/$c.bin "$N" "$c") || status=1
  [ $first -eq 1 ] || echo "," >> $out.tmp
  first=0
  echo "$line" >> $out.tmp
  echo "$line" >&2
done
echo "]" >> $out.tmp
mv $out.tmp $out
PYTHONPATH=python .venv/bin/python - "$out" <<'PY'
import json, sys
rows = json.load(open(sys.argv[1]))
print("| controller | samples | non-finite | stops | RSS start / 1 % / end [KiB] | theta_hat range | ns/sample |")
print("|---|---|---|---|---|---|---|")
for r in rows:
    th = ("[" + ", ".join(f"{lo:.4g}..{hi:.4g}" for lo, hi in zip(r["theta_hat_min"], r["theta_hat_max"])) + "]"
          if "theta_hat_min" in r else "-")
    print(f"| {r['label']} | {r['samples']:.3g} | {r['non_finite']} | {r['stops']} | "
          f"{r['rss_kib_start']} / {r['rss_kib_1pct']} / {r['rss_kib_end']} | {th} | {r['ns_per_sample']:.0f} |")
PY
exit $status
