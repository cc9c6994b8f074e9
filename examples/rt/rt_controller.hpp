// flexjoint RT example: the controller the loop steps, through the plain C
// API a firmware uses (flexjoint/c/flexjoint.h, fj_ctrl_*): placed in a static
// buffer with fj_ctrl_init (no heap), one fj_ctrl_step per sample.
#pragma once

#include <cstddef>
#include <cstdio>

#include "flexjoint/c/flexjoint.h"
#include "flexjoint/controller_config.hpp"

namespace fjrt {

class RtController {
 public:
  static constexpr const char* kName = "fj_ctrl_* C API (fj_ctrl_init in a static buffer)";

  RtController() = default;
  RtController(const RtController&) = delete;
  RtController& operator=(const RtController&) = delete;
  ~RtController() { (void)fj_ctrl_destroy(ctrl_); }

  /// 0 or the negative FJ_ERR_* status; the library's message goes to msg.
  int configure(const flexjoint::ControllerConfig& c, double dt, char* msg, std::size_t len) noexcept {
    if (fj_abi_version() != FJ_ABI_VERSION) {
      std::snprintf(msg, len, "ABI mismatch: library %d, header %d", static_cast<int>(fj_abi_version()),
                    FJ_ABI_VERSION);
      return -1;
    }
    fj_config cfg;
    if (const int32_t s = fj_config_default(&cfg, sizeof cfg); s != FJ_OK) {
      std::snprintf(msg, len, "fj_config_default: %s", fj_status_string(s));
      return s;
    }
    cfg.simulation_dt = dt;
    cfg.controller_kind = FJ_CONTROLLER_ADSC;
    for (int i = 0; i < 4; ++i) {
      cfg.controller_observer_gains[i] = c.observer.gains(i);
      cfg.controller_surface_gains[i] = c.surface_gains(i);
      cfg.controller_adaptation_gains[i] = c.adaptation_gains(i);
      cfg.controller_theta0[i] = c.theta0(i);
      cfg.controller_theta_bounds[i][0] = c.theta_min(i);
      cfg.controller_theta_bounds[i][1] = c.theta_max(i);
    }
    for (int i = 0; i < 3; ++i) cfg.controller_filter_time_constants[i] = c.filter_time_constants(i);
    cfg.controller_leakage = c.leakage;
    cfg.controller_robust_term = c.robust_term;
    cfg.controller_torque_limit = c.torque_limit;
    cfg.controller_kfilter_init = static_cast<int32_t>(c.kfilter_init);
    size_t bytes = 0, align = 0;
    (void)fj_ctrl_size(&bytes, &align);
    if (bytes > sizeof(storage_) || align > alignof(Storage)) {
      std::snprintf(msg, len, "fj_ctrl_size %zu (align %zu) exceeds the static buffer", bytes, align);
      return FJ_ERR_BAD_LENGTH;
    }
    return fj_ctrl_init(&storage_, sizeof(storage_), &cfg, sizeof cfg, &ctrl_, msg, len);
  }

  /// One sample: u from the measurement y and the reference y_d, y_d'.
  /// Returns the step's status (FJ_OK, FJ_MEASUREMENT_REJECTED, FJ_CONTROLLER_FAULT,
  /// or a negative FJ_ERR_*). Real-time safe.
  int step(double y, double yd, double yd_dot, double* u) noexcept {
    fj_ctrl_input in{};
    in.y = y;
    in.y_ref[0] = yd;
    in.y_ref[1] = yd_dot;
    fj_ctrl_output out;
    const int32_t s = fj_ctrl_step(ctrl_, &in, sizeof in, &out, sizeof out);
    *u = out.u;
    return s;
  }

 private:
  struct alignas(FJ_CTRL_STORAGE_ALIGN) Storage {
    unsigned char bytes[FJ_CTRL_STORAGE_BYTES];
  };
  Storage storage_{};
  fj_ctrl* ctrl_ = nullptr;
};

}  // namespace fjrt
