#!/usr/bin/env bash
# Paired before/after timing of the core: the headers (and cpp/src/c_api*.cpp) of git
# revision REV ("before") against the working tree ("after"), compiled into
# one program (the "before" side's namespaces renamed) that times both in
# alternating blocks, so that the shared machine's background load hits both
# alike; then flexjoint.simulate with the two libflexjoint builds, alternating
# processes. Writes bench/results/before_after.json (rendered into
# bench/RESULTS.md by `python -m flexjoint bench`, i.e. bench/harness.py) and prints a table.
#
#   bash bench/before_after.sh REV [BUILD_DIR]      e.g. bench/before_after.sh HEAD
#
# Environment: CXX (default c++), PYTHON (default .venv/bin/python or python3),
# ROUNDS (C++ rounds, default 200), PY_ROUNDS (default 15).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
rev=${1:?usage: bash bench/before_after.sh REV [BUILD_DIR]}
work=${2:-$root/build-before-after}
CXX=${CXX:-c++}
if [ -z "${PYTHON:-}" ]; then
  if [ -x "$root/.venv/bin/python" ]; then PYTHON=$root/.venv/bin/python; else PYTHON=python3; fi
fi
ROUNDS=${ROUNDS:-200}
PY_ROUNDS=${PY_ROUNDS:-15}
sha=$(git -C "$root" rev-parse --short "$rev")
flags=(-O3 -DNDEBUG -std=c++17)
eigen=(-isystem /usr/include/eigen3)
if pkg-config --exists eigen3 2>/dev/null; then read -r -a eigen <<<"$(pkg-config --cflags eigen3)"; fi

echo "before_after: before = $rev ($sha), after = working tree; build in $work"
rm -rf "$work/before" "$work/after"
mkdir -p "$work/before" "$work/after"
git -C "$root" archive "$sha" cpp/include cpp/src | tar -x -C "$work/before"
cp -r "$root/cpp" "$work/after/"
ba="$root/bench/before_after"
"$CXX" "${flags[@]}" "${eigen[@]}" -I "$work/before/cpp/include" -I "$root/bench" -Dflexjoint=flexjoint_before \
  -Dfjbench=fjbench_before -DFJ_SIDE=before -c "$ba/side.cpp" -o "$work/side_before.o" &
"$CXX" "${flags[@]}" "${eigen[@]}" -I "$work/after/cpp/include" -I "$root/bench" -DFJ_SIDE=after \
  -c "$ba/side.cpp" -o "$work/side_after.o" &
for side in before after; do
  "$CXX" "${flags[@]}" -DEIGEN_NO_DEBUG -DFLEXJOINT_BUILDING_LIBRARY -fPIC -shared -fvisibility=hidden \
    -fvisibility-inlines-hidden "${eigen[@]}" -I "$work/$side/cpp/include" "$work/$side"/cpp/src/c_api*.cpp \
    -o "$work/$side/libflexjoint.so" &
done
"$CXX" "${flags[@]}" -c "$ba/main.cpp" -o "$work/main.o"
wait
"$CXX" "$work/side_before.o" "$work/side_after.o" "$work/main.o" -o "$work/fj_bench_before_after"

echo "before_after: C++, $ROUNDS alternating rounds per workload"
"$work/fj_bench_before_after" --rounds "$ROUNDS" --json "$work/cpp.json"

echo "before_after: Python flexjoint.simulate, $PY_ROUNDS alternating rounds"
"$PYTHON" - "$root" "$work" "$sha" "$PY_ROUNDS" "$CXX ${flags[*]}" <<'PYEOF'
import datetime, json, os, statistics, subprocess, sys
root, work, sha, rounds, how = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4]), sys.argv[5]
code = r'''
import json, time, flexjoint
from harness import SCENARIO  # bench/harness.py
cfg = flexjoint.Config(SCENARIO)
flexjoint.simulate(cfg)
ts = []
for _ in range(10):
    t0 = time.perf_counter(); flexjoint.simulate(cfg); ts.append(time.perf_counter() - t0)
print(json.dumps(sorted(ts)[len(ts) // 2]))
'''
def one(side):
    env = dict(os.environ, FLEXJOINT_LIBRARY=f"{work}/{side}/libflexjoint.so",
               PYTHONPATH=f"{root}/python" + os.pathsep + f"{root}/bench" + os.pathsep + os.environ.get("PYTHONPATH", ""))
    r = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(r.stderr.strip().splitlines()[-1] if r.stderr.strip() else "failed")
    return json.loads(r.stdout)
py = None
try:
    tb, ta, ratio = [], [], []
    for r in range(rounds):
        order = ("before", "after") if r % 2 == 0 else ("after", "before")
        got = {side: one(side) for side in order}
        tb.append(got["before"]); ta.append(got["after"]); ratio.append(got["after"] / got["before"])
    py = {"what": "flexjoint.simulate, 20 s ADSC run (median of 10 per process)", "rounds": rounds,
          "before_ms": statistics.median(tb) * 1e3, "after_ms": statistics.median(ta) * 1e3,
          "ratio_median": statistics.median(ratio)}
    print(f"{'flexjoint.simulate (ms)':26s} {py['before_ms']:12.3f} {py['after_ms']:12.3f} {py['ratio_median']:10.3f}")
except RuntimeError as exc:
    print(f"before_after: Python part skipped ({exc})")
cpp = json.load(open(f"{work}/cpp.json"))
load = os.getloadavg()
out = {"before_rev": sha, "after": "working tree", "compiled_with": how,
       "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
       "loadavg_end": list(load), "cpp": cpp, "python": py}
os.makedirs(f"{root}/bench/results", exist_ok=True)
with open(f"{root}/bench/results/before_after.json", "w") as f:
    json.dump(out, f, indent=1)
    f.write("\n")
print(f"before_after: wrote {root}/bench/results/before_after.json")
PYEOF

# Refresh the report if a full run's results exist (no measurement).
if [ -f "$root/bench/results/latest.json" ]; then
  PYTHONPATH="$root/python" FLEXJOINT_LIBRARY="$work/after/libflexjoint.so" "$PYTHON" -m flexjoint bench --render-only \
    || echo "before_after: could not regenerate bench/RESULTS.md (run python -m flexjoint bench --render-only)"
fi
