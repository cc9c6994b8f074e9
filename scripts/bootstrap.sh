#!/usr/bin/env bash
# Installs what flexjoint needs on a Debian machine, once: the Debian packages
# that are missing (apt-get), then a virtual environment .venv. Safe to run again.
#
#   bash scripts/bootstrap.sh              .venv with the package built from this checkout
#                                          (pip install ".[test,bench,fmi,ident]" builds the C++ core
#                                          through scikit-build-core and CMake): scripts/reproduce.sh,
#                                          scripts/test.sh --full
#   bash scripts/bootstrap.sh --deps-only  .venv with the Python dependencies and the extras of the
#                                          tests and integrations only (read from pyproject.toml),
#                                          no package build: scripts/test.sh runs the source tree
#                                          against its own CMake build of the library
#   bash scripts/bootstrap.sh --with-clang as the first, and clang-14 (scripts/test.sh --full builds
#                                          its C++ tree with it)
#   bash scripts/bootstrap.sh --system     the Debian packages of --deps-only only (clang-14 included),
#                                          no .venv: scripts/test.sh builds the C++ tree while
#                                          --deps-only installs the Python side beside it
set -euo pipefail
cd "$(dirname "$0")/.."
deps_only=0
with_clang=0
system_only=0
case "${1:-}" in
  --deps-only) deps_only=1; with_clang=1 ;;
  --system) system_only=1; with_clang=1 ;;
  --with-clang) with_clang=1 ;;
  "") ;;
  *) echo "usage: bash scripts/bootstrap.sh [--deps-only | --with-clang | --system]" >&2; exit 2 ;;
esac

pkgs=(cmake g++ make ninja-build pkg-config libeigen3-dev libgtest-dev libbenchmark-dev)
command -v ccache >/dev/null 2>&1 || pkgs+=(ccache)
# scripts/test.sh (both variants) builds its C++ tree with clang-14 (test programs with a precompiled header)
if [ $with_clang -eq 1 ]; then pkgs+=(clang-14); fi
PY=${PYTHON:-python3}
command -v "$PY" >/dev/null 2>&1 || pkgs+=(python3 python3-venv python3-dev)
if command -v "$PY" >/dev/null 2>&1 && ! "$PY" -c "import venv, ensurepip" >/dev/null 2>&1; then
  pkgs+=(python3-venv)
fi
missing=()
for p in "${pkgs[@]}"; do
  dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "bootstrap: installing Debian packages: ${missing[*]}"
  sudo=""
  [ "$(id -u)" -ne 0 ] && sudo="sudo"
  $sudo flock /tmp/apt.lock apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo flock /tmp/apt.lock apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi
if [ $system_only -eq 1 ]; then exit 0; fi

if [ ! -x .venv/bin/python ]; then
  echo "bootstrap: creating .venv"
  "$PY" -m venv .venv
fi
.venv/bin/python -m pip install -q --upgrade pip
if [ $deps_only -eq 1 ]; then
  # The requirement strings of pyproject.toml (dependencies and the extras the tests use), so that
  # they cannot drift; pip skips what is installed.
  mapfile -t reqs < <(.venv/bin/python - <<'PYEOF'
import tomllib
project = tomllib.load(open("pyproject.toml", "rb"))["project"]
reqs = list(project["dependencies"])
for name in ("test", "bench", "fmi", "control", "mujoco", "sweep", "dask", "ident"):
    reqs += project["optional-dependencies"][name]
print("\n".join(dict.fromkeys(reqs)))
PYEOF
)
  echo "bootstrap: pip install the dependencies and extras (no package build): ${reqs[*]}"
  .venv/bin/python -m pip install -q "${reqs[@]}"
  exit 0
fi
echo "bootstrap: pip install .[test,bench,fmi,ident]: builds the C++ core (CMake + Ninja, about 1-2 min on 2 cores;" \
     "pip prints nothing until it is done)"
# FLEXJOINT_WERROR=1 (scripts/test.sh --full): the package's C++ build with warnings as errors
werror=()
if [ "${FLEXJOINT_WERROR:-0}" = 1 ]; then werror=(-C cmake.define.FLEXJOINT_WERROR=ON); fi
.venv/bin/python -m pip install -q "${werror[@]}" ".[test,bench,fmi,ident]"
