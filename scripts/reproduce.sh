#!/usr/bin/env bash
# Installs what is needed, then runs the main job: the paper reproduction
# (figures, claim-by-claim report, stability map) into reproduction/.
# Extra arguments go to `flexjoint reproduce` (e.g. --out DIR).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/bootstrap.sh
.venv/bin/python -m flexjoint reproduce --out reproduction "$@"
