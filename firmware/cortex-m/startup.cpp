// flexjoint firmware test: start-up code for the Cortex-M4F of QEMU's
// mps2-an386: vector table, FPU enable, .data/.bss set-up, C++ static
// constructors, stack painting (measured high-water mark), no heap.
#include <cstddef>
#include <cstdint>

#include "semihosting.hpp"

extern "C" {
extern std::uint32_t _sidata, _sdata, _edata, _sbss, _ebss, __stack_bottom, __stack_top;
extern void (*__preinit_array_start[])(void);
extern void (*__preinit_array_end[])(void);
extern void (*__init_array_start[])(void);
extern void (*__init_array_end[])(void);
int fw_main(void);
void Reset_Handler(void);
void fw_start(void);
void Default_Handler(void);
// A program may count SysTick wraps (fw_capi_main.c); otherwise it is an unexpected interrupt.
void SysTick_Handler(void) __attribute__((weak, alias("Default_Handler")));
}

namespace {
constexpr std::uint32_t kStackPaint = 0x5AC4D1E5u;
}

/// Bytes of the stack touched so far: the lowest word that no longer holds
/// the paint written at start-up.
extern "C" std::size_t fw_stack_high_water(void) {
  const std::uint32_t* p = &__stack_bottom;
  while (p < &__stack_top && *p == kStackPaint) ++p;
  return static_cast<std::size_t>(reinterpret_cast<const char*>(&__stack_top) - reinterpret_cast<const char*>(p));
}
extern "C" std::size_t fw_stack_size(void) {
  return static_cast<std::size_t>(reinterpret_cast<const char*>(&__stack_top) -
                                  reinterpret_cast<const char*>(&__stack_bottom));
}

/// Paints the free stack again (below the caller's frame, 256 bytes of
/// margin), so the next fw_stack_high_water() measures only what follows.
extern "C" __attribute__((noinline)) void fw_stack_repaint(void) {
  std::uint32_t* limit =
      reinterpret_cast<std::uint32_t*>(reinterpret_cast<std::uintptr_t>(__builtin_frame_address(0)) - 256u);
  for (std::uint32_t* p = &__stack_bottom; p < limit; ++p) *p = kStackPaint;
}

/// The first instructions: enable CP10/CP11 (the FPU) before any code that
/// may use a floating-point register, then continue in C++.
extern "C" __attribute__((naked, noreturn)) void Reset_Handler(void) {
  __asm__ volatile(
      "ldr r0, =0xE000ED88\n"  // CPACR
      "ldr r1, [r0]\n"
      "orr r1, r1, #(0xF << 20)\n"
      "str r1, [r0]\n"
      "dsb\n"
      "isb\n"
      "ldr r0, =__stack_top\n"
      "mov sp, r0\n"
      "b fw_start\n");
}

extern "C" __attribute__((noreturn, used)) void fw_start(void) {
  std::uint32_t* src = &_sidata;
  for (std::uint32_t* dst = &_sdata; dst < &_edata;) *dst++ = *src++;
  for (std::uint32_t* dst = &_sbss; dst < &_ebss;) *dst++ = 0u;
  // Paint the stack below the current frame (keep 256 bytes of margin).
  std::uint32_t* limit =
      reinterpret_cast<std::uint32_t*>(reinterpret_cast<std::uintptr_t>(__builtin_frame_address(0)) - 256u);
  for (std::uint32_t* p = &__stack_bottom; p < limit; ++p) *p = kStackPaint;
  // C++ static constructors (the controller object's member initializers).
  for (auto** f = __preinit_array_start; f < __preinit_array_end; ++f) (*f)();
  for (auto** f = __init_array_start; f < __init_array_end; ++f) (*f)();
  const int rc = fw_main();
  fjfw::semihost_exit(rc == 0);
}

extern "C" void Default_Handler(void) {
  fjfw::semihost_write("FAULT: unexpected exception (hard fault or unhandled interrupt)\n");
  fjfw::semihost_exit(false);
}

// There is no heap: anything that asks for memory stops the test with a
// message (and the link is checked to contain no malloc, see
// scripts/ci/cortex_m.sh).
extern "C" void* _sbrk(std::ptrdiff_t) {
  fjfw::semihost_write("FAULT: heap requested (_sbrk) in a firmware that must not allocate\n");
  fjfw::semihost_exit(false);
}
extern "C" void _exit(int status) { fjfw::semihost_exit(status == 0); }

using Handler = void (*)(void);
extern "C" __attribute__((section(".isr_vector"), used)) const Handler g_vectors[16 + 32] = {
    reinterpret_cast<Handler>(&__stack_top),
    Reset_Handler,
    Default_Handler,  // NMI
    Default_Handler,  // HardFault
    Default_Handler,  // MemManage
    Default_Handler,  // BusFault
    Default_Handler,  // UsageFault
    nullptr, nullptr, nullptr, nullptr,
    Default_Handler,  // SVCall
    Default_Handler,  // DebugMon
    nullptr,
    Default_Handler,  // PendSV
    SysTick_Handler,  // SysTick
    // 32 device interrupts, none enabled
    Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler,
    Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler,
    Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler,
    Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler,
    Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler,
    Default_Handler, Default_Handler};
