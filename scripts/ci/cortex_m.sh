#!/usr/bin/env bash
# CI step (issue 8): cross-compile the float ADSC firmware for Cortex-M4F, run
# it on QEMU (mps2-an386, semihosting) with a timeout, check that the image
# links no heap, and compare the target trajectory with the host build of the
# same program in double and in float. Fails when the firmware does not track
# within 0.01 rad (t >= 3 s) or drifts from the double trajectory.
# Then scripts/ci/fw_link_check.sh (in CI: the aof kind and the C library, -std=gnu++17; c++17 and every kind
# by hand: FJ_FW_LINK_KINDS="backstepping;dsc;adsc;aof;lqg;dob" FJ_FW_DIALECTS="gnu++17 c++17").
# Output: build/cortex-m/{qemu.txt,host_double.txt,host_float.txt,results.json},
# build/cortex-m-link-{gnu++17,c++17}/size.txt.
set -euo pipefail
cd "$(dirname "$0")/../.."
t0=$(date +%s)

need=()
command -v arm-none-eabi-g++ >/dev/null || need+=(gcc-arm-none-eabi libnewlib-arm-none-eabi libstdc++-arm-none-eabi-newlib)
[ -e /usr/lib/arm-none-eabi/lib/thumb/v7e-m+fp/hard/libc_nano.a ] || need+=(libnewlib-arm-none-eabi)
command -v qemu-system-arm >/dev/null || need+=(qemu-system-arm)
if [ ${#need[@]} -gt 0 ]; then
  echo "== cortex-m: installing ${need[*]}"
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO flock /tmp/apt.lock apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO flock /tmp/apt.lock apt-get install -y -q --no-install-recommends "${need[@]}" >/dev/null
fi

out=build/cortex-m
echo "== cortex-m: cross build (arm-none-eabi, -mcpu=cortex-m4 -mfpu=fpv4-sp-d16 -mfloat-abi=hard)"
cmake -S firmware/cortex-m -B "$out" -G Ninja -DFLEXJOINT_WERROR=ON \
  -DCMAKE_TOOLCHAIN_FILE="$PWD/cmake/toolchains/arm-none-eabi-cortex-m4f.cmake" >/dev/null
# only the ADSC test program here: the project's default target also builds the per-kind link-check images and
# the C library for every kind (heavy cross compiles; fw_link_check.sh below builds the ones CI checks)
cmake --build "$out" --parallel 2 --target fj_fw_cortex_m4f | grep -E -A1 "text|FLASH|RAM|error" || true
elf="$out/fj_fw_cortex_m4f.elf"
test -f "$elf"

echo "== cortex-m: no heap in the image"
if arm-none-eabi-nm "$elf" | grep -E -w "(malloc|_malloc_r|calloc|realloc|_sbrk_r|_Znwj|_Znaj)$"; then
  echo "FAIL: the firmware links a heap allocator (see $out/fj_fw_cortex_m4f.map)"
  exit 1
fi
arm-none-eabi-size "$elf" | tee "$out/size.txt"
# Worst static stack frames (-fstack-usage), the library's first.
find "$out" -name '*.su' -exec cat {} + | sort -t$'\t' -k2,2 -n -r > "$out/stack_usage.txt"
head -n 5 "$out/stack_usage.txt" | awk -F'\t' '{n=split($1,a,"/"); printf "  %6d B %-8s %s\n", $2, $3, substr(a[n],1,150)}'

echo "== cortex-m: run on qemu-system-arm -M mps2-an386 (timeout 120 s)"
rm -f "$out/qemu.txt"
set +e
timeout 120 qemu-system-arm -M mps2-an386 -cpu cortex-m4 -display none -serial none -monitor none \
  -chardev file,id=semi,path="$out/qemu.txt" -semihosting-config enable=on,target=native,chardev=semi \
  -kernel "$elf"
rc=$?
set -e
echo "qemu exit status $rc"
tail -n 4 "$out/qemu.txt" || true

echo "== cortex-m: the same program on the host, double and float"
cmake -S firmware/cortex-m -B build/fw-host -G Ninja -DFLEXJOINT_WERROR=ON -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build/fw-host --parallel 2 --target fj_fw_host >/dev/null
build/fw-host/fj_fw_host --scalar double > "$out/host_double.txt" || true
build/fw-host/fj_fw_host --scalar float > "$out/host_float.txt" || true

python3 scripts/ci/cortex_m_compare.py --qemu-status "$rc" --target "$out/qemu.txt" \
  --host-double "$out/host_double.txt" --host-float "$out/host_float.txt" \
  --size "$out/size.txt" --stack "$out/stack_usage.txt" --json "$out/results.json"
# Issue 23 item 3: the link-time no-heap check per kind and per dialect (gnu++17, c++17), the C
# library flexjoint::firmware per kind with its sizes, each image run on QEMU.
# CI checks the kinds and dialects verified so far (FJ_FW_LINK_KINDS / FJ_FW_DIALECTS override): each per-kind
# image is a heavy cross compile (minutes), and every kind in both dialects is ~34 of them.
FJ_FW_LINK_KINDS="${FJ_FW_LINK_KINDS:-aof}" FJ_FW_DIALECTS="${FJ_FW_DIALECTS:-gnu++17}" \
  bash scripts/ci/fw_link_check.sh build/cortex-m-link
echo "== cortex-m: done in $(( $(date +%s) - t0 )) s"
