// flexjoint C API, private: the objects of the fj_sim and fj_ctrl handles (c_api_sim.cpp,
// c_api_ctrl.cpp). Apart from c_api_internal.hpp because they hold the closed loop and the controller,
// whose headers are the expensive ones to compile (see c_api_internal.hpp).
#pragma once

#include <cstdint>
#include <vector>

#include "c_api_internal.hpp"
#include "flexjoint/closed_loop.hpp"
#include "flexjoint/controller.hpp"
#include "flexjoint/reference.hpp"

struct fj_sim {
  flexjoint::ClosedLoop loop;
  flexjoint::Diagnostic last_error;
  // reference.kind = samples: the segments fj_sim_set_reference_samples copied (the loop points into
  // them; replaced only by a successful call, so the loop never points at freed storage).
  std::vector<flexjoint::TrajSegment> reference_segments;
  double reference_tolerance = 1e-6;
};

// The controller component's object. `magic` marks a live controller (cleared by fj_ctrl_destroy),
// so a destroyed or never-initialized placed buffer is refused; a heap one is also behind a token.
struct fj_ctrl {
  static constexpr std::uint32_t kMagic = 0x666a6374u;  // "fjct"
  std::uint32_t magic = kMagic;
  bool owned = false;  // from fj_ctrl_create: destroy frees it
  fj_ctrl() noexcept = default;
  /// For fj_ctrl_init_exported: no default configure() (Controller::Unconfigured).
  explicit fj_ctrl(flexjoint::Controller::Unconfigured u) noexcept : controller(u) {}
  flexjoint::Controller controller;
  flexjoint::Diagnostic last_error;
};

namespace fjc {

// ---- one value of an output into a caller's struct (assign) or array (put) -----------------------
inline void assign(double& d, double v) noexcept { d = v; }
inline void assign(int32_t& d, int32_t v) noexcept { d = v; }
inline void assign(int32_t& d, Status v) noexcept { d = code(v); }
inline void assign(double (&d)[4], const flexjoint::Vec4& v) noexcept {
  for (int i = 0; i < 4; ++i) d[i] = v(i);
}
inline void put(double* d, double v) noexcept { *d = v; }
inline void put(int32_t* d, int32_t v) noexcept { *d = v; }
inline void put(int32_t* d, Status v) noexcept { *d = code(v); }
inline void put(double* d, const flexjoint::Vec4& v) noexcept {
  for (int i = 0; i < 4; ++i) d[i] = v(i);
}

inline fj_sim* live_sim(const fj_sim* h) noexcept {
  return static_cast<fj_sim*>(lookup_handle(reinterpret_cast<std::uintptr_t>(h), HandleKind::sim));
}

}  // namespace fjc
