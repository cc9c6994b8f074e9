// flexjoint RT example: a lock-free single-slot mailbox (a seqlock) between
// one writer thread and one reader thread. The writer never waits; the reader
// gets the latest complete message (never a torn one) and retries only while
// a write is in progress (a few ns). Every field is an atomic word so the
// scheme is data-race free in the C++ memory model; no allocation, no lock,
// no system call.
#pragma once

#include <atomic>
#include <cstdint>
#include <cstring>
#include <type_traits>

namespace fjrt {

template <typename T>
class Mailbox {
  static_assert(std::is_trivially_copyable<T>::value, "mailbox messages are plain data");
  static constexpr std::size_t kWords = (sizeof(T) + sizeof(std::uint64_t) - 1) / sizeof(std::uint64_t);

 public:
  Mailbox() noexcept {
    for (auto& w : words_) w.store(0, std::memory_order_relaxed);
  }

  /// Writer side (one thread only). Wait-free.
  void publish(const T& msg) noexcept {
    std::uint64_t buf[kWords] = {};
    std::memcpy(buf, &msg, sizeof(T));
    const std::uint32_t s = seq_.load(std::memory_order_relaxed);
    seq_.store(s + 1, std::memory_order_relaxed);  // odd: write in progress
    std::atomic_thread_fence(std::memory_order_release);
    for (std::size_t i = 0; i < kWords; ++i) words_[i].store(buf[i], std::memory_order_relaxed);
    seq_.store(s + 2, std::memory_order_release);  // even: complete
  }

  /// Reader side: false while nothing was ever published, else the latest
  /// message in *out. Lock-free (retries only if it raced a write).
  bool latest(T* out) const noexcept {
    std::uint64_t buf[kWords];
    for (;;) {
      const std::uint32_t s0 = seq_.load(std::memory_order_acquire);
      if (s0 == 0) return false;
      if (s0 & 1u) continue;
      for (std::size_t i = 0; i < kWords; ++i) buf[i] = words_[i].load(std::memory_order_relaxed);
      std::atomic_thread_fence(std::memory_order_acquire);
      if (seq_.load(std::memory_order_relaxed) == s0) break;
    }
    std::memcpy(out, buf, sizeof(T));
    return true;
  }

 private:
  alignas(64) std::atomic<std::uint32_t> seq_{0};
  std::atomic<std::uint64_t> words_[kWords];
};

}  // namespace fjrt
