#!/usr/bin/env bash
# Bit-identity of a refactor of the core's headers: bench/before_after/bits.cpp compiled with the
# headers of git revision REV ("before") and with the working tree's ("after"); their outputs (one
# hash per run: every kind, three theta_hat(0), with and without friction, the measurement guard)
# must be equal. Exit 0 and "bit-identical" when they are, 1 and the differing lines when not.
#
#   bash bench/before_after_bits.sh REV [BUILD_DIR]      e.g. bash bench/before_after_bits.sh HEAD
#
# Environment: CXX (default c++). Takes 1-3 min (two -O2 builds of the controller stack).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
rev=${1:?usage: bash bench/before_after_bits.sh REV [BUILD_DIR]}
work=${2:-$root/build-before-after-bits}
CXX=${CXX:-c++}
sha=$(git -C "$root" rev-parse --short "$rev")
eigen=(-isystem /usr/include/eigen3)
if pkg-config --exists eigen3 2>/dev/null; then read -r -a eigen <<<"$(pkg-config --cflags eigen3)"; fi
rm -rf "$work" && mkdir -p "$work/before"
git -C "$root" archive "$sha" cpp/include | tar -x -C "$work/before"
flags=(-std=c++17 -O2 "${eigen[@]}" -I "$root/cpp/tests")
"$CXX" "${flags[@]}" -I "$work/before/cpp/include" "$root/bench/before_after/bits.cpp" -o "$work/bits_before" &
"$CXX" "${flags[@]}" -I "$root/cpp/include" "$root/bench/before_after/bits.cpp" -o "$work/bits_after"
wait
"$work/bits_before" >"$work/before.txt"
"$work/bits_after" >"$work/after.txt"
if cmp -s "$work/before.txt" "$work/after.txt"; then
  echo "before_after_bits: bit-identical to $rev ($sha): $(wc -l <"$work/after.txt") runs"
else
  echo "before_after_bits: DIFFERENT from $rev ($sha):"
  diff "$work/before.txt" "$work/after.txt" | head -40
  exit 1
fi
