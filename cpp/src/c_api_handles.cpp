// flexjoint C API: the table of live heap handles (fj_sim, fj_ctrl from fj_ctrl_create). See
// c_api_internal.hpp for the token layout; the header (flexjoint.h, "Handles") for the guarantees.
//
// Cost on the step path: lookup_handle is a few loads (the chunk pointer, the slot's tag and its
// object) and one compare, no lock and no allocation (bench: BM_CApiStep, BM_CtrlApiStep).
// register / release (create / destroy) take a mutex; a chunk of 4096 slots is allocated when the
// live handles first need it and kept for the process's life.
#include "c_api_internal.hpp"

#if defined(FLEXJOINT_FIRMWARE)
// The firmware library (cmake/flexjointFirmware.cmake) has no heap and no threads: no handle is ever
// registered (fj_*_create refuse), so every token is unknown.
namespace fjc {
std::uintptr_t register_handle(void*, HandleKind) noexcept { return 0; }
void* release_handle(std::uintptr_t, HandleKind) noexcept { return nullptr; }
}  // namespace fjc
#else
#include <mutex>

namespace fjc {

std::atomic<HandleSlot*> g_handle_chunks[kMaxChunks] = {};

namespace {

struct Table {
  std::mutex mutex;
  std::size_t high_water = 0;                 // slots ever used: [0, high_water)
  std::size_t free_head = kMaxChunks * kChunkSlots;  // none
};

Table& table() noexcept {
  static Table t;
  return t;
}

HandleSlot* slot_at(std::size_t i) noexcept {
  HandleSlot* chunk = g_handle_chunks[i >> kChunkBits].load(std::memory_order_relaxed);
  return chunk == nullptr ? nullptr : &chunk[i & (kChunkSlots - 1)];
}

}  // namespace

std::uintptr_t register_handle(void* obj, HandleKind kind) noexcept {
  constexpr std::size_t kNone = kMaxChunks * kChunkSlots;
  Table& t = table();
  try {
    std::lock_guard<std::mutex> lock(t.mutex);
    std::size_t i = t.free_head;
    if (i != kNone) {
      HandleSlot* f = slot_at(i);
      if (f == nullptr) return 0;  // not reached: a free slot's chunk exists
      t.free_head = f->next_free;
    } else {
      if (t.high_water == kNone) return 0;  // a million live handles
      i = t.high_water;
      if ((i & (kChunkSlots - 1)) == 0 && g_handle_chunks[i >> kChunkBits].load(std::memory_order_relaxed) == nullptr) {
        HandleSlot* chunk = new (std::nothrow) HandleSlot[kChunkSlots];
        if (chunk == nullptr) return 0;
        g_handle_chunks[i >> kChunkBits].store(chunk, std::memory_order_release);
      }
      ++t.high_water;
    }
    HandleSlot* s = slot_at(i);
    if (s == nullptr) return 0;  // not reached: the chunk was allocated above
    s->object.store(obj, std::memory_order_relaxed);
    s->tag.store((s->generation << kKindBits) | static_cast<std::uint64_t>(kind), std::memory_order_release);
    return (static_cast<std::uintptr_t>(s->generation) << (kSlotBits + 1)) | (static_cast<std::uintptr_t>(i) << 1) | 1u;
  } catch (...) {  // std::mutex::lock may throw std::system_error
    return 0;
  }
}

void* release_handle(std::uintptr_t token, HandleKind kind) noexcept {
  if ((token & 1u) == 0) return nullptr;
  const std::size_t i = (token >> 1) & ((std::size_t{1} << kSlotBits) - 1);
  const std::uint64_t generation = static_cast<std::uint64_t>(token >> (kSlotBits + 1));
  Table& t = table();
  try {
    std::lock_guard<std::mutex> lock(t.mutex);
    HandleSlot* s = slot_at(i);
    if (s == nullptr || s->tag.load(std::memory_order_relaxed) != ((generation << kKindBits) | static_cast<std::uint64_t>(kind)))
      return nullptr;
    void* obj = s->object.load(std::memory_order_relaxed);
    s->tag.store(0, std::memory_order_release);
    s->object.store(nullptr, std::memory_order_relaxed);
    s->generation = (s->generation + 1) & kGenerationMask;
    if (s->generation == 0) s->generation = 1;
    s->next_free = static_cast<std::uint32_t>(t.free_head);
    t.free_head = i;
    return obj;
  } catch (...) {
    return nullptr;
  }
}

}  // namespace fjc
#endif  // FLEXJOINT_FIRMWARE
