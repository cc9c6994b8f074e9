#!/usr/bin/env bash
# Release build of the wheel:
#   bash scripts/wheel.sh [OUTDIR]        (default dist/)
# 1. pip wheel . (scikit-build-core builds the C++ core once; the build dir is
#    build/<wheel tag>, shared with bootstrap's pip install, so a rebuild is
#    incremental),
# 2. auditwheel repair: checks the library's external symbols against the
#    manylinux policies and retags the wheel (py3-none-manylinux_2_X_x86_64);
#    it needs patchelf (PyPI patchelf, or Debian's patchelf).
# FLEXJOINT_WERROR=1 builds with warnings as errors (below).
# Tools come from .venv (created by scripts/bootstrap.sh) or $PYTHON.
# Prints the path of the repaired wheel on the last line.
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:-dist}
PY=${PYTHON:-.venv/bin/python}
[ -x "$PY" ] || PY=python3
"$PY" -m pip install -q "auditwheel>=6" "patchelf>=0.17" 2>&1 | grep -v "^WARNING: Location" || true
raw=$(mktemp -d "${TMPDIR:-/tmp}/flexjoint-wheel.XXXXXX")
trap 'rm -rf "$raw"' EXIT
# FLEXJOINT_WERROR=1: warnings as errors, as bootstrap's pip install under scripts/test.sh --full (the same
# CMake definitions keep the shared build dir incremental: a changed one rebuilds every object, ~5 min)
werror=()
if [ "${FLEXJOINT_WERROR:-0}" = 1 ]; then werror=(-C cmake.define.FLEXJOINT_WERROR=ON); fi
"$PY" -m pip wheel -q --no-deps "${werror[@]}" -w "$raw" . 2>&1 | grep -v "^WARNING: Location" || true
whl=$(ls "$raw"/flexjoint-*.whl)
mkdir -p "$OUT"
rm -f "$OUT"/flexjoint-*.whl
PATH="$(dirname "$PY"):$PATH" "$PY" -m auditwheel repair -w "$OUT" "$whl" >&2
"$PY" -m auditwheel show "$OUT"/flexjoint-*.whl >&2
ls "$OUT"/flexjoint-*.whl
