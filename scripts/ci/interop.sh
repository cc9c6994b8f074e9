#!/usr/bin/env bash
# CI of issue 11 (interoperability), run from scripts/test.sh after bootstrap:
#  1. CMake package + pkg-config: install into a temporary prefix, build and run
#     consumers through find_package, pkg-config and FetchContent (local path).
#  2. Wheel: scripts/wheel.sh (build once, auditwheel repair), install it into a
#     fresh venv, compile + run the C consumer against flexjoint.get_include()
#     and flexjoint.get_library() of that venv (python/tests/test_wheel.py).
#     The installed wheel exports an FMU (flexjoint export-fmu).
#  3. FMU checks with FMPy (extra flexjoint[fmi], installed by bootstrap) run in
#     the pytest suite: python/tests/test_fmi.py.
set -euo pipefail
cd "$(dirname "$0")/../.."
ROOT=$PWD
WORK=$(mktemp -d "${TMPDIR:-/tmp}/flexjoint-interop.XXXXXX")
trap 'rm -rf "$WORK"' EXIT
t0=$SECONDS
lap() { echo "   ($((SECONDS - t0)) s)"; }

# FLEXJOINT_INSTALL_FROM: a Release build tree of this source that has built the library (test.sh --full
# passes build/ci: installing from it saves compiling the library a second time, 4-13 min of CI). Without
# it, a build of the library alone.
if [ -n "${FLEXJOINT_INSTALL_FROM:-}" ]; then
  echo "== interop: CMake install of $FLEXJOINT_INSTALL_FROM into a temporary prefix"
  cmake --build "$FLEXJOINT_INSTALL_FROM" --parallel 2 --target flexjoint >/dev/null
  cmake --install "$FLEXJOINT_INSTALL_FROM" --prefix "$WORK/prefix" >/dev/null
else
  echo "== interop: CMake install into a temporary prefix"
  cmake -S . -B "$WORK/build" -G Ninja -DCMAKE_BUILD_TYPE=Release -DFLEXJOINT_WERROR=ON \
    -DFLEXJOINT_BUILD_TESTS=OFF -DCMAKE_INSTALL_PREFIX="$WORK/prefix" >/dev/null
  cmake --build "$WORK/build" --parallel 2 --target flexjoint
  cmake --install "$WORK/build" >/dev/null
fi
lib=$(ls "$WORK"/prefix/lib*/libflexjoint.so.*.*.*)
soname=$(objdump -p "$lib" | awk '/SONAME/ {print $2}')
abi=$(sed -n 's/^#define FJ_ABI_VERSION \([0-9]*\).*/\1/p' cpp/include/flexjoint/c/flexjoint.h)
echo "installed $(basename "$lib"), SONAME $soname"
[ "$soname" = "libflexjoint.so.$abi" ] || { echo "SONAME $soname != libflexjoint.so.$abi"; exit 1; }

cp -r examples/consumers "$WORK/consumers"

lap
echo "== interop: consumer through find_package(flexjoint CONFIG)"
cmake -S "$WORK/consumers/find_package" -B "$WORK/fp" -G Ninja -DCMAKE_PREFIX_PATH="$WORK/prefix" >/dev/null
cmake --build "$WORK/fp" --parallel 2 >/dev/null
"$WORK/fp/consumer_c"
"$WORK/fp/consumer_cpp"
# The version file refuses an incompatible request.
mkdir -p "$WORK/consumers/find_package_v9"; cp "$WORK/consumers/find_package/CMakeLists.txt" "$WORK/consumers/consumer.c" "$WORK/consumers/find_package_v9/"
sed -i 's/find_package(flexjoint 0.1 /find_package(flexjoint 9.0 /' "$WORK/consumers/find_package_v9/CMakeLists.txt"
if cmake -S "$WORK/consumers/find_package_v9" -B "$WORK/fp9" -DCMAKE_PREFIX_PATH="$WORK/prefix" >"$WORK/fp9.log" 2>&1; then
  echo "find_package(flexjoint 9.0) should have failed against 0.1"; exit 1
fi
grep -q "version: 0.1.0" "$WORK/fp9.log" || { cat "$WORK/fp9.log"; exit 1; }
echo "find_package(flexjoint 9.0) refused, as it should"

lap
echo "== interop: consumer through pkg-config"
PKG_CONFIG_PATH="$(dirname "$lib")/pkgconfig" make -s -C "$WORK/consumers/pkg_config" >/dev/null
"$WORK/consumers/pkg_config/consumer_c"
"$WORK/consumers/pkg_config/consumer_cpp"

lap
echo "== interop: consumer through FetchContent (local source dir)"
cmake -S "$WORK/consumers/subdirectory" -B "$WORK/sub" -G Ninja -DFLEXJOINT_SOURCE_DIR="$ROOT" \
  -DFLEXJOINT_WERROR=ON >/dev/null
cmake --build "$WORK/sub" --parallel 2 >/dev/null
"$WORK/sub/consumer_c"
"$WORK/sub/consumer_cpp"

lap
echo "== interop: wheel (scripts/wheel.sh), checked, installed into a fresh venv, C example built against it"
whl=$(bash scripts/wheel.sh "$WORK/dist" 2>"$WORK/wheel.log" | tail -1) || { cat "$WORK/wheel.log"; exit 1; }
grep -A1 "is consistent with" "$WORK/wheel.log" | tr -s ' \n' ' '; echo
python3 - "$whl" "$abi" <<'PYEOF'
import re, sys, zipfile
whl, abi = sys.argv[1], sys.argv[2]
assert re.search(r"-py3-none-manylinux_\d+_\d+_x86_64\.whl$", whl), f"no manylinux tag: {whl}"
names = zipfile.ZipFile(whl).namelist()
libs = [n for n in names if "libflexjoint" in n]
assert libs == [f"flexjoint/libflexjoint.so.{abi}"], f"expected one library file, got {libs}"
assert "flexjoint/include/flexjoint/c/flexjoint.h" in names, "C header missing from the wheel"
assert "flexjoint/integrations/fmi_binaries/flexjoint_fmu.so" in names, "FMU binary missing from the wheel"
# The wheel is the runtime: no NumPy mirrors, tuning tools or bench harness (issue 24).
tooling = [n for n in names if n.startswith(("flexjoint/verification/", "flexjoint/tools/")) or n == "flexjoint/bench.py"]
assert not tooling, f"developer tooling in the wheel: {tooling}"
print(f"wheel ok: {whl.rsplit('/', 1)[-1]}: {libs[0]} and flexjoint/include/flexjoint/c/flexjoint.h")
PYEOF
python3 -m venv "$WORK/venv"
# The wheel without its plotting/analysis dependencies (matplotlib, scipy: not
# needed to import flexjoint, compile against it or export an FMU), + numpy.
"$WORK/venv/bin/python" -m pip install -q --no-deps "$whl" 2>&1 | grep -v "^WARNING: Location" || true
"$WORK/venv/bin/python" -m pip install -q "numpy>=1.22" 2>&1 | grep -v "^WARNING: Location" || true
inc=$(cd "$WORK" && venv/bin/python -c "import flexjoint; print(flexjoint.get_include())")
wlib=$(cd "$WORK" && venv/bin/python -c "import flexjoint; print(flexjoint.get_library())")
case "$inc$wlib" in *"$WORK/venv/"*"$WORK/venv/"*) ;; *) echo "get_include/get_library not in the venv: $inc $wlib"; exit 1;; esac
wsoname=$(objdump -p "$wlib" | awk '/SONAME/ {print $2}')
[ "$wsoname" = "libflexjoint.so.$abi" ] || { echo "wheel library SONAME $wsoname"; exit 1; }
cc -std=c99 -Wall -Wextra -Wpedantic -Werror -I"$inc" examples/c/loop.c "$wlib" \
  -Wl,-rpath,"$(dirname "$wlib")" -lm -o "$WORK/loop_from_wheel"
objdump -p "$WORK/loop_from_wheel" | grep -q "NEEDED *libflexjoint.so.$abi" || { echo "loop does not need libflexjoint.so.$abi"; exit 1; }
"$WORK/loop_from_wheel"
(cd "$WORK" && venv/bin/flexjoint export-fmu --what closed-loop --set "controller.filter_time_constants=[0.005, 0.005, 0.005]" --out "$WORK/loop.fmu")
python3 -c "import sys, zipfile; n = zipfile.ZipFile(sys.argv[1]).namelist(); assert 'binaries/linux64/flexjoint_closed_loop.so' in n and 'modelDescription.xml' in n, n" "$WORK/loop.fmu"
lap
