#!/usr/bin/env bash
# Builds the documentation site into build/docs/html (open build/docs/html/index.html):
#
#   bash scripts/docs.sh
#
# Installs what it needs (Debian: doxygen; into .venv: the "docs" extra of pyproject.toml: Sphinx,
# breathe, furo, myst-parser, sphinx-gallery; .venv itself by scripts/bootstrap.sh --deps-only when it is missing),
# builds the library when FLEXJOINT_LIBRARY is not set (build/docs/cmake, the shared library and the FMU binary),
# then runs Sphinx with -W (a warning is an error: a broken link between pages, a reference to a
# declaration the site does not have, a docstring Sphinx cannot parse, a doxygen warning) and -n
# (nitpicky; the few names no page can declare are listed in docs/conf.py), and checks the result
# (docs/check_site.py: every FJ_API function of flexjoint.h is in the C reference, every guide in the
# toctree, the key, status and flag tables are the library's, every gallery example has its page and
# a figure or says why not). The gallery (examples/gallery/plot_*.py, sphinx-gallery) runs each example
# against the library while the site is built; its output goes to docs/gallery (git-ignored). .ci/run runs it.
set -euo pipefail
cd "$(dirname "$0")/.."
T0=$SECONDS
step() { echo "== docs: $1 (t = $((SECONDS - T0)) s)"; }

step "Debian: doxygen"
if ! command -v doxygen >/dev/null 2>&1; then
  sudo=""
  [ "$(id -u)" -ne 0 ] && sudo="sudo"
  $sudo flock /tmp/apt.lock apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo flock /tmp/apt.lock apt-get install -y -qq --no-install-recommends doxygen >/dev/null
fi

step "Python: .venv with the docs extra"
[ -x .venv/bin/python ] || bash scripts/bootstrap.sh --deps-only
mapfile -t reqs < <(.venv/bin/python - <<'PYEOF'
import tomllib
print("\n".join(tomllib.load(open("pyproject.toml", "rb"))["project"]["optional-dependencies"]["docs"]))
PYEOF
)
.venv/bin/python -m pip install -q "${reqs[@]}"

if [ -z "${FLEXJOINT_LIBRARY:-}" ]; then
  step "the library (build/docs/cmake)"
  if command -v ccache >/dev/null 2>&1; then
    export CMAKE_C_COMPILER_LAUNCHER=${CMAKE_C_COMPILER_LAUNCHER:-ccache} CMAKE_CXX_COMPILER_LAUNCHER=${CMAKE_CXX_COMPILER_LAUNCHER:-ccache}
    export CCACHE_BASEDIR=${CCACHE_BASEDIR:-$PWD}
  fi
  cmake -S . -B build/docs/cmake -G Ninja -DCMAKE_BUILD_TYPE=Release -DFLEXJOINT_WERROR=ON -DFLEXJOINT_BUILD_TESTS=OFF \
    -DFLEXJOINT_BUILD_BENCH=OFF -DFLEXJOINT_BUILD_FIRMWARE_HOST=OFF -DFLEXJOINT_BUILD_RT_LOOP=OFF \
    -DFLEXJOINT_BUILD_FMU=ON >/dev/null
  cmake --build build/docs/cmake --target flexjoint flexjoint_fmu --parallel 2   # the FMU: the gallery runs it
  export FLEXJOINT_LIBRARY=$PWD/build/docs/cmake/libflexjoint.so
fi

step "Sphinx: build/docs/html (-W -n; doxygen runs inside, docs/_ext/flexjoint_docs.py)"
rm -rf build/docs/html build/docs/doctrees build/docs/doxygen docs/gallery   # the gallery runs anew each time
PYTHONPATH="$PWD/python" .venv/bin/python -m sphinx -W --keep-going -n -q -b html -d build/docs/doctrees docs build/docs/html

step "check the site (docs/check_site.py)"
PYTHONPATH="$PWD/python" .venv/bin/python docs/check_site.py build/docs/html
step "done: build/docs/html/index.html"
