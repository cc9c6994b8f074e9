#!/usr/bin/env bash
# CI step (issue 23 item 3): the link-time no-heap check of the Cortex-M4F
# firmware, per controller kind and per C++ dialect. For -std=gnu++17 (CMake's
# default, CMAKE_CXX_EXTENSIONS=ON) and -std=c++17 (OFF) it cross-builds
# firmware/cortex-m's fj_fw_cortex_m4f.elf (the float ADSC test program) and
# for every kind of FJ_FW_LINK_KINDS fj_fw_kind_<kind>.elf (the kind's C++ adapter
# alone, fw_kind_main.cpp) and fj_fw_capi_<kind>.elf (a C99 program on the static
# C library flexjoint::firmware with that kind alone, fw_capi_main.c), then
#  1. fails when an image contains a heap or exception-allocation symbol
#     (malloc and its relatives, _sbrk, operator new, __cxa_allocate_exception),
#     printing the symbol, the kind and the dialect; for the C library images also
#     any C++ runtime symbol (__cxa_*, __gxx_personality_v0, abort and the stubs it
#     needs: _kill, _getpid, __dso_handle) and any static constructor (.init_array);
#  2. runs every per-kind image on QEMU mps2-an386 (configure + 2000 steps,
#     every status ok and every u finite; timeout 120 s each); a C library image
#     also loads a second controller from the first one's export data
#     (fj_ctrl_init_exported), which must give the same u bit for bit, and prints
#     its costs ("cost kind=...": instructions of fj_ctrl_init, init_exported and
#     the steps, under -icount shift=6; the stack of init_exported).
# Usage: bash scripts/ci/fw_link_check.sh [BUILD_PREFIX]   (default build/cortex-m-link)
#        FJ_FW_LINK_KINDS="aof;lqg" FJ_FW_DIALECTS=gnu++17 FJ_BUILD_JOBS=1 (defaults: every kind, both, 2)
# Output: <prefix>-<dialect>/{symbols-<kind>.txt,qemu-<kind>.txt,size.txt} and a summary.
set -euo pipefail
cd "$(dirname "$0")/../.."
prefix="${1:-build/cortex-m-link}"
kinds="${FJ_FW_LINK_KINDS:-backstepping;dsc;adsc;aof;lqg;dob}"
dialects="${FJ_FW_DIALECTS:-gnu++17 c++17}"  # both in CI; one for a quick local look
# Names as arm-none-eabi-nm prints them (32-bit ARM: size_t is unsigned int, 'j').
forbidden='^(malloc|_malloc_r|calloc|_calloc_r|realloc|_realloc_r|memalign|_memalign_r|_sbrk|_sbrk_r|_Znwj|_Znaj|_Zn[wa]jRKSt9nothrow_t|_Zn[wa]jSt11align_val_t.*|__cxa_allocate_exception|__cxa_allocate_dependent_exception)$'
runtime='^(__cxa_[a-z_]*|__gxx_personality_v0|abort|_kill|_kill_r|_getpid|_getpid_r|raise|__dso_handle|__aeabi_atexit|atexit|__register_exitproc)$'
fail=0
summary=()
for dialect in $dialects; do
  ext=ON; [ "$dialect" = c++17 ] && ext=OFF
  out="$prefix-$dialect"
  echo "== fw link check: cross build, -std=$dialect ($out)"
  cmake -S firmware/cortex-m -B "$out" -G Ninja -DFLEXJOINT_WERROR=ON -DCMAKE_CXX_STANDARD=17 -DCMAKE_CXX_STANDARD_REQUIRED=ON -DCMAKE_CXX_EXTENSIONS=$ext \
    -DFJ_FW_LINK_KINDS="$kinds" -DCMAKE_TOOLCHAIN_FILE="$PWD/cmake/toolchains/arm-none-eabi-cortex-m4f.cmake" \
    ${CMAKE_CXX_COMPILER_LAUNCHER:+-DCMAKE_CXX_COMPILER_LAUNCHER=$CMAKE_CXX_COMPILER_LAUNCHER} >/dev/null
  targets=(fj_fw_cortex_m4f)
  IFS=';' read -r -a klist <<< "$kinds"
  for k in "${klist[@]}"; do targets+=("fj_fw_kind_$k" "fj_fw_capi_$k"); done
  cmake --build "$out" --parallel "${FJ_BUILD_JOBS:-2}" --target "${targets[@]}" >"$out/build.log" 2>&1 || {
    grep -E "error|undefined reference" "$out/build.log" | head -n 20
    echo "FAIL: the firmware images do not build with -std=$dialect (see $out/build.log)"
    exit 1
  }
  grep -q -- "-std=$dialect" "$out/compile_commands.json" 2>/dev/null || \
    grep -q -- "-std=$dialect" "$out/build.ninja" || { echo "FAIL: $out was not compiled with -std=$dialect"; exit 1; }
  : > "$out/size.txt"
  images=(adsc-float)
  for k in "${klist[@]}"; do images+=("$k" "capi-$k"); done
  for k in "${images[@]}"; do
    case "$k" in
      adsc-float) elf="$out/fj_fw_cortex_m4f.elf" ;;
      capi-*) elf="$out/fj_fw_capi_${k#capi-}.elf" ;;
      *) elf="$out/fj_fw_kind_$k.elf" ;;
    esac
    arm-none-eabi-nm "$elf" | awk '{print $NF}' | sort -u > "$out/symbols-$k.txt"
    found=$(grep -E "$forbidden" "$out/symbols-$k.txt" || true)
    if [ -n "$found" ]; then
      for s in $found; do echo "FAIL: kind $k, -std=$dialect: the image contains $s ($elf; see ${elf%.elf}.map)"; done
      fail=1
    fi
    if [[ "$k" == capi-* ]]; then
      found=$(grep -E "$runtime" "$out/symbols-$k.txt" || true)
      for s in $found; do echo "FAIL: kind $k, -std=$dialect: the C library image needs the C++ runtime: $s ($elf)"; fail=1; done
      ctors=$(arm-none-eabi-size -A "$elf" | awk '$1 == ".init_array" || $1 == ".preinit_array" {n += $2} END {print n + 0}')
      if [ "$ctors" -ne 0 ]; then
        echo "FAIL: kind $k, -std=$dialect: $ctors bytes of static constructors (.init_array) in $elf"; fail=1
      fi
    fi
    arm-none-eabi-size "$elf" | tail -n 1 | awk -v k="$k" -v d="$dialect" '{printf "%-17s %-8s text %7d data %5d bss %6d\n", k, d, $1, $2, $3}' | tee -a "$out/size.txt"
    [ "$k" = adsc-float ] && continue  # scripts/ci/cortex_m.sh runs and compares that one
    set +e
    rm -f "$out/qemu-$k.txt"
    # -icount: virtual time from the instruction count (fw_capi_main.c's SysTick counts instructions)
    timeout 120 qemu-system-arm -M mps2-an386 -cpu cortex-m4 -icount shift=6 -display none -serial none -monitor none \
      -chardev file,id=semi,path="$out/qemu-$k.txt" -semihosting-config enable=on,target=native,chardev=semi \
      -kernel "$elf"
    rc=$?
    set -e
    if [ $rc -ne 0 ] || ! grep -q "^PASS" "$out/qemu-$k.txt"; then
      echo "FAIL: kind $k, -std=$dialect: the image does not run cleanly on QEMU (exit $rc):"
      tail -n 3 "$out/qemu-$k.txt" || true
      fail=1
    else
      summary+=("$dialect $(grep '^kind=' "$out/qemu-$k.txt")")
      if grep -q '^cost ' "$out/qemu-$k.txt"; then summary+=("$dialect $(grep '^cost ' "$out/qemu-$k.txt")"); fi
    fi
  done
done
printf '  %s\n' "${summary[@]}"
if [ $fail -ne 0 ]; then echo "FAIL: fw link check"; exit 1; fi
# The cost gate (issue 23 item 4): the C library images' instructions, stacks and text against
# firmware/cortex-m/costs.json; more than 20 % growth fails.
dirs=()
for dialect in $dialects; do dirs+=("$prefix-$dialect"); done
python3 scripts/ci/fw_costs.py --check "${dirs[@]}" || { echo "FAIL: fw cost gate (scripts/ci/fw_costs.py)"; exit 1; }
echo "PASS: no heap or exception allocation in any image (kinds: adsc-float ${kinds//;/ }; -std: ${dialects})"
