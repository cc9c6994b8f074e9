#!/usr/bin/env bash
# Installs what flexjoint needs on a Debian machine, once: the Debian packages
# that are missing (apt-get), then a virtual environment .venv with the package
# built from this checkout (pip install ".[test]" builds the C++ core through
# scikit-build-core and CMake). Safe to run again.
set -euo pipefail
cd "$(dirname "$0")/.."

pkgs=(cmake g++ make ninja-build pkg-config libeigen3-dev libgtest-dev libbenchmark-dev)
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
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

if [ ! -x .venv/bin/python ]; then
  echo "bootstrap: creating .venv"
  "$PY" -m venv .venv
fi
.venv/bin/python -m pip install -q --upgrade pip
echo "bootstrap: pip install .[test,bench,fmi]: builds the C++ core (CMake + Ninja, about 1-2 min on 2 cores;" \
     "pip prints nothing until it is done)"
.venv/bin/python -m pip install -q ".[test,bench,fmi]"
