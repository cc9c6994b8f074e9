#!/usr/bin/env bash
# CI step of the sweep (issue 12): installs the optional extras flexjoint[sweep] and flexjoint[dask]
# into .venv (idempotent: pip skips what is there), so python/tests/test_sweep.py runs every path
# (threads, resume after a kill, dask-local, dask at a loopback address, pictures) in the pytest run.
# The requirement strings are those of pyproject.toml [project.optional-dependencies] sweep / dask.
set -euo pipefail
cd "$(dirname "$0")/../.."
echo "== sweep: pip install the sweep and dask extras (pyarrow, tqdm, dask[distributed])"
.venv/bin/python -m pip install -q "pyarrow>=12" "tqdm>=4.60" "dask[distributed]>=2023.1"
