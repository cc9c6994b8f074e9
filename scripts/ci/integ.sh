#!/usr/bin/env bash
# CI steps of the python-control and MuJoCo integrations: install the extras
# `control` and `mujoco` into .venv (the requirement strings are read from
# pyproject.toml, so they cannot drift; pip skips what is installed), then run
# the MuJoCo example headless. Their tests (python/tests/test_control.py,
# test_mujoco.py) run in the main pytest call of scripts/test.sh.
set -euo pipefail
cd "$(dirname "$0")/../.."
PY=.venv/bin/python
mapfile -t reqs < <("$PY" - <<'PYEOF'
import tomllib
extras = tomllib.load(open("pyproject.toml", "rb"))["project"]["optional-dependencies"]
for name in ("control", "mujoco"):
    print("\n".join(extras[name]))
PYEOF
)
echo "== integ: pip install ${reqs[*]}"
"$PY" -m pip install -q "${reqs[@]}"
"$PY" -c "import control, mujoco; print('integ: control', control.__version__, '/ mujoco', mujoco.__version__)"
echo "== integ: examples/mujoco/flexjoint_mujoco.py (headless)"
out=$(mktemp -d)
MPLBACKEND=Agg "$PY" examples/mujoco/flexjoint_mujoco.py --out "$out/mujoco.png" --duration 10
test -s "$out/mujoco.png"
rm -rf "$out"
