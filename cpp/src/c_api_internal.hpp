// flexjoint C API, private part shared by its translation units:
//   c_api_config.cpp   the key table, defaults, conversions fj_config <-> SimConfig, key access, sizes
//   c_api_sim.cpp      fj_sim_*            c_api_ctrl.cpp   fj_ctrl_*
//   c_api_plant.cpp    fj_plant_* (the plant and its encoders alone)
//   c_api_misc.cpp     statuses, flags, versions, outputs, canonical form
//   c_api_traj.cpp     fj_traj_*           (the trajectory generator alone)
//   c_api_handles.cpp  the table of live heap handles
// This header holds what every unit needs and is light (the configurations, the plant, the trajectory
// generator: no controller law). The objects of fj_sim and fj_ctrl, which hold the closed loop and the
// controller, are in c_api_objects.hpp, included by the two units that use them: a controller header
// costs about 40 s of CPU per unit that includes it (template instantiations of aof, lqg, dob, ...).
// No C++ exception crosses the boundary: every entry point is noexcept and runs its body in guard().
#pragma once

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <limits>
#include <new>
#include <vector>

#include "flexjoint/c/flexjoint.h"
#include "flexjoint/canonical.hpp"
#include "flexjoint/flags.hpp"
#include "flexjoint/measurement.hpp"
#include "flexjoint/plant.hpp"
#include "flexjoint/sim_config.hpp"
#include "flexjoint/status.hpp"
#include "flexjoint/trajectory.hpp"
#include "flexjoint/version.hpp"

namespace fjc {

using flexjoint::Diagnostic;
using flexjoint::Status;

inline int32_t code(Status s) noexcept { return static_cast<int32_t>(s); }

inline constexpr double kNan = std::numeric_limits<double>::quiet_NaN();

/// Writes msg to a caller's err buffer (if any); returns status.
inline int32_t say(char* err, size_t err_len, int32_t status, const char* msg) noexcept {
  if (err != nullptr && err_len > 0) std::snprintf(err, err_len, "%s", msg);
  return status;
}

/// Runs body(); an escaping exception (none is expected: the core is noexcept) becomes
/// FJ_ERR_ALLOCATION / FJ_ERR_INTERNAL, recorded by on_error(status, message).
/// Without exceptions (-fno-exceptions: the firmware library, cmake/flexjointFirmware.cmake) nothing
/// can escape: every error of the core is already a Status, which body() returns.
template <typename F, typename E>
int32_t guard(F&& body, E&& on_error) noexcept {
#if defined(__cpp_exceptions)
  try {
    return body();
  } catch (const std::bad_alloc&) {
    on_error(Status::allocation, "out of memory");
    return FJ_ERR_ALLOCATION;
  } catch (...) {
    on_error(Status::internal, "unexpected internal exception");
    return FJ_ERR_INTERNAL;
  }
#else
  (void)on_error;
  return body();
#endif
}

/// Memory for a heap handle's object (fj_ctrl_create, fj_traj_create); nullptr when out of memory.
/// The firmware library (FLEXJOINT_FIRMWARE) has no heap: always nullptr, and no operator new is linked.
inline void* heap_alloc(std::size_t bytes, std::size_t align) noexcept {
#if defined(FLEXJOINT_FIRMWARE)
  (void)bytes;
  (void)align;
  return nullptr;
#else
  return ::operator new(bytes, std::align_val_t(align), std::nothrow);
#endif
}
inline void heap_free(void* p, std::size_t align) noexcept {
#if defined(FLEXJOINT_FIRMWARE)
  (void)p;
  (void)align;
#else
  ::operator delete(p, std::align_val_t(align));
#endif
}
/// Whether this build has a heap (the firmware library has none: fj_*_create refuse).
#if defined(FLEXJOINT_FIRMWARE)
inline constexpr bool kHasHeap = false;
#else
inline constexpr bool kHasHeap = true;
#endif
template <typename F>
int32_t guard(F&& body) noexcept {
  return guard(static_cast<F&&>(body), [](Status, const char*) {});
}

// ---- struct sizes (c_api_config.cpp) ------------------------------------------------------------
/// Whether `size` is the size of struct `which` in some minor of this major ABI; otherwise writes
/// "<fn>: <arg> = <size> is not a size of <struct> ... (8.0: N B, ...)" into d.
bool known_size(int32_t which, size_t size, const char* fn, const char* arg, Diagnostic* d) noexcept;
/// The library's own size of struct `which`.
size_t own_size(int32_t which) noexcept;

/// The extent of one member of an ABI struct: where it ends, and the minor in which it appeared.
struct Extent {
  std::size_t end;
  int minor;
};
template <std::size_t Minors>
using MinorSizes = std::array<std::size_t, Minors>;
/// The size of the struct in each minor 0..Minors-1: a struct of minor m holds the members of minor
/// <= m, so its size is the end of the last of them (at least first_end, the members every minor has)
/// rounded up to the struct's alignment. Appending never changes the alignment: every struct has a
/// double or a pointer in its first minor.
template <std::size_t Minors, std::size_t N>
constexpr MinorSizes<Minors> minor_sizes(const Extent (&members)[N], std::size_t align, std::size_t first_end) {
  MinorSizes<Minors> out{};
  for (std::size_t m = 0; m < Minors; ++m) {
    std::size_t end = first_end;
    for (const Extent& e : members)
      if (static_cast<std::size_t>(e.minor) <= m && e.end > end) end = e.end;
    out[m] = (end + align - 1) / align * align;
  }
  return out;
}
/// Members only ever appended: each ends after the one before it, and the minors do not decrease (a
/// member of minor m placed before one of minor m - 1 would sit inside the older prefix).
template <std::size_t N>
constexpr bool appended_in_order(const Extent (&members)[N]) {
  std::size_t end = 0;
  int minor = 0;
  for (const Extent& e : members) {
    if (e.end <= end || e.minor < minor) return false;
    end = e.end;
    minor = e.minor;
  }
  return true;
}

/// Reads a caller's struct of size `size` (a known size) into `full`, whose tail keeps what it
/// holds (the defaults). Real-time safe.
template <typename T>
inline void read_prefix(const T* in, size_t size, T* full) noexcept {
  if (size == sizeof(T)) {
    *full = *in;
  } else {
    std::memcpy(static_cast<void*>(full), in, size < sizeof(T) ? size : sizeof(T));
  }
}
/// Writes the first `size` bytes of `full` to the caller's struct. Real-time safe.
template <typename T>
inline void write_prefix(const T& full, T* out, size_t size) noexcept {
  if (size == sizeof(T)) {
    *out = full;
  } else {
    std::memcpy(static_cast<void*>(out), &full, size < sizeof(T) ? size : sizeof(T));
  }
}

// ---- configuration (c_api_config.cpp) ------------------------------------------------------------
/// fj_config_default of the library's own size.
const fj_config& default_config() noexcept;
/// Checks cfg (not NULL), cfg_size (a known size) and the header. FJ_OK or FJ_ERR_NULL_POINTER /
/// FJ_ERR_ABI_MISMATCH with a message naming fn.
int32_t check_config(const fj_config* cfg, size_t cfg_size, const char* fn, Diagnostic* d) noexcept;
/// Checks cfg_size and the header, then the caller's prefix over the defaults into *full.
/// FJ_OK or FJ_ERR_NULL_POINTER / FJ_ERR_ABI_MISMATCH with a message naming fn.
int32_t read_config(const fj_config* cfg, size_t cfg_size, fj_config* full, const char* fn, Diagnostic* d) noexcept;
/// The caller's prefix of `full` with the header {FJ_ABI_VERSION, cfg_size}.
void write_config(const fj_config& full, fj_config* cfg, size_t cfg_size) noexcept;
/// The C++ configuration of a (full, checked) fj_config: the generated member copies, then
/// controller.parameter_ranges mapped to the theta box (validated: the only check made here).
Status to_sim_config(const fj_config& c, flexjoint::SimConfig* out, Diagnostic* d) noexcept;
/// The controller's part of a checked fj_config (check_config) of cfg_size bytes, read in place (no
/// copy of the struct): the rows whose SimConfig member is dt, plant.* or controller.*, the members an
/// older caller's struct does not hold from the defaults, then controller.parameter_ranges mapped and
/// validated as to_sim_config does. The same setup as to_sim_config's dt, plant and controller.
Status to_controller_setup(const fj_config* cfg, size_t cfg_size, flexjoint::ControllerSetup* out,
                           Diagnostic* d) noexcept;
/// The fj_config of a SimConfig (the generated member copies; parameter_ranges: none, the theta box
/// it mapped to is in controller.theta_bounds). fj_sim_get_config, fj_ctrl_get_config.
fj_config from_sim_config(const flexjoint::SimConfig& s) noexcept;
/// Copies the members of the keys whose path starts with `prefix` ("controller.") from src to dst.
void copy_section(const fj_config& src, fj_config* dst, const char* prefix) noexcept;

// ---- the table of live heap handles (c_api_handles.cpp) -----------------------------------------
// A heap handle is a token, not a pointer: bit 0 set, the slot index in bits 1..20 and the slot's
// generation above. A slot holds its object and a tag (generation << kKindBits | kind; 0 = free); a
// destroyed handle's tag no longer matches, so every later call is refused (FJ_ERR_BAD_HANDLE)
// instead of reading freed memory. Lookups are lock-free (atomic loads); register and release
// take a mutex. Slots come in chunks allocated on demand (never freed).
enum class HandleKind : std::uint64_t { sim = 1, ctrl = 2, traj = 3, plant = 4 };
inline constexpr unsigned kKindBits = 3;  // the kind in a slot's tag: up to 7 kinds
static_assert(static_cast<std::uint64_t>(HandleKind::plant) < (1u << kKindBits), "a HandleKind does not fit the tag");

struct HandleSlot {
  std::atomic<std::uint64_t> tag{0};
  std::atomic<void*> object{nullptr};
  std::uint64_t generation = 1;  // guarded by the table's mutex
  std::uint32_t next_free = 0;   // guarded by the table's mutex
};

inline constexpr unsigned kSlotBits = 20;  // 1,048,576 live handles
inline constexpr unsigned kChunkBits = 12;
inline constexpr std::size_t kChunkSlots = std::size_t{1} << kChunkBits;
inline constexpr std::size_t kMaxChunks = std::size_t{1} << (kSlotBits - kChunkBits);
inline constexpr unsigned kGenerationBits = static_cast<unsigned>(sizeof(std::uintptr_t) * 8) - kSlotBits - 1;
inline constexpr std::uint64_t kGenerationMask = (std::uint64_t{1} << kGenerationBits) - 1;

extern std::atomic<HandleSlot*> g_handle_chunks[kMaxChunks];

/// The token of a new entry for obj; 0 if the table is full or out of memory.
std::uintptr_t register_handle(void* obj, HandleKind kind) noexcept;
/// Ends the entry of token (of this kind): returns its object (the caller frees it), or nullptr
/// if token is not a live handle of that kind.
void* release_handle(std::uintptr_t token, HandleKind kind) noexcept;

inline bool is_token(const void* h) noexcept { return (reinterpret_cast<std::uintptr_t>(h) & 1u) != 0; }

/// The object of a live token of this kind, else nullptr. Real-time safe: no lock, O(1).
inline void* lookup_handle(std::uintptr_t token, HandleKind kind) noexcept {
  if ((token & 1u) == 0) return nullptr;
#if defined(FLEXJOINT_FIRMWARE)
  (void)kind;
  return nullptr;  // no heap handles in the firmware library
#endif
  const std::size_t slot = (token >> 1) & ((std::size_t{1} << kSlotBits) - 1);
  const std::uint64_t generation = static_cast<std::uint64_t>(token >> (kSlotBits + 1));
  HandleSlot* chunk = g_handle_chunks[slot >> kChunkBits].load(std::memory_order_acquire);
  if (chunk == nullptr) return nullptr;
  HandleSlot& s = chunk[slot & (kChunkSlots - 1)];
  if (s.tag.load(std::memory_order_acquire) != ((generation << kKindBits) | static_cast<std::uint64_t>(kind))) return nullptr;
  return s.object.load(std::memory_order_relaxed);
}

}  // namespace fjc

// ---- the plant-only handle's object (fj_plant_*, c_api_plant.cpp) -----------------------------------
// (fj_sim's and fj_ctrl's: c_api_objects.hpp)
struct fj_plant {
  flexjoint::Plant plant;
  flexjoint::Measurement measurement;
  flexjoint::Vec4 x0 = flexjoint::Vec4::Zero();
  double dt = 1e-3;
  double divergence_bound = 1e3;
  std::int64_t k = 0;
  bool stopped = false;
  flexjoint::Diagnostic last_error;
};
