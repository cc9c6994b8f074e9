// flexjoint firmware test: the two ARM semihosting calls it needs
// (SYS_WRITE0, SYS_EXIT), trapped by QEMU with -semihosting.
#pragma once

namespace fjfw {

inline int semihost(int op, const void* arg) noexcept {
  register int r0 __asm__("r0") = op;
  register const void* r1 __asm__("r1") = arg;
  __asm__ volatile("bkpt 0xAB" : "+r"(r0) : "r"(r1) : "memory");
  return r0;
}

/// Writes a NUL-terminated string on the host's stdout.
inline void semihost_write(const char* s) noexcept { (void)semihost(0x04, s); }

/// Ends the emulation: QEMU exits 0 for ADP_Stopped_ApplicationExit, 1 otherwise.
[[noreturn]] inline void semihost_exit(bool success) noexcept {
  for (;;) {
    // 32-bit ARM: r1 carries the reason code itself.
    (void)semihost(0x18, reinterpret_cast<const void*>(success ? 0x20026 : 0x20023));
  }
}

}  // namespace fjfw
