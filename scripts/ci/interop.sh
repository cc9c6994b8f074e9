#!/usr/bin/env bash
# CI of issue 11 (interoperability), run from scripts/test.sh after bootstrap:
#  1. CMake package + pkg-config: install into a temporary prefix, build and run
#     consumers through find_package, pkg-config and FetchContent (local path).
#  2. Wheel: scripts/wheel.sh (build once, auditwheel repair), install it into a
#     fresh venv, compile + run the C consumer against flexjoint.get_include()
#     and flexjoint.get_library() of that venv (python/tests/test_wheel.py).
#  3. FMU export (fmpy): run by pytest python/tests/test_fmi.py with the suite.
set -euo pipefail
cd "$(dirname "$0")/../.."
ROOT=$PWD
WORK=$(mktemp -d "${TMPDIR:-/tmp}/flexjoint-interop.XXXXXX")
trap 'rm -rf "$WORK"' EXIT

echo "== interop: CMake install into a temporary prefix"
cmake -S . -B "$WORK/build" -G Ninja -DCMAKE_BUILD_TYPE=Release -DFLEXJOINT_WERROR=ON \
  -DFLEXJOINT_BUILD_TESTS=OFF -DCMAKE_INSTALL_PREFIX="$WORK/prefix" >/dev/null
cmake --build "$WORK/build" --parallel 2 --target flexjoint
cmake --install "$WORK/build" >/dev/null
lib=$(ls "$WORK"/prefix/lib*/libflexjoint.so.*.*.*)
soname=$(objdump -p "$lib" | awk '/SONAME/ {print $2}')
abi=$(sed -n 's/^#define FJ_ABI_VERSION \([0-9]*\).*/\1/p' cpp/include/flexjoint/c/flexjoint.h)
echo "installed $(basename "$lib"), SONAME $soname"
[ "$soname" = "libflexjoint.so.$abi" ] || { echo "SONAME $soname != libflexjoint.so.$abi"; exit 1; }

cp -r examples/consumers "$WORK/consumers"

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

echo "== interop: consumer through pkg-config"
PKG_CONFIG_PATH="$(dirname "$lib")/pkgconfig" make -s -C "$WORK/consumers/pkg_config" >/dev/null
"$WORK/consumers/pkg_config/consumer_c"
"$WORK/consumers/pkg_config/consumer_cpp"

echo "== interop: consumer through FetchContent (local source dir)"
cmake -S "$WORK/consumers/subdirectory" -B "$WORK/sub" -G Ninja -DFLEXJOINT_SOURCE_DIR="$ROOT" \
  -DFLEXJOINT_WERROR=ON >/dev/null
cmake --build "$WORK/sub" --parallel 2 >/dev/null
"$WORK/sub/consumer_c"
"$WORK/sub/consumer_cpp"
