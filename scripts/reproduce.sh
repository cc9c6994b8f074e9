#!/usr/bin/env bash
# Installs what is needed, then runs the main job into reproduction/.
# (Until `flexjoint reproduce` lands: the paper's ADSC scenario, printed gains
# and tau = 5 ms, with figures.)
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/bootstrap.sh
mkdir -p reproduction
.venv/bin/python -m flexjoint simulate --out reproduction/adsc_paper.npz --plot reproduction/adsc_paper.png
.venv/bin/python -m flexjoint simulate --set controller.filter_time_constants=[0.005,0.005,0.005] \
  --out reproduction/adsc_tau5ms.npz --plot reproduction/adsc_tau5ms.png
