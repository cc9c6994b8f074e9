// flexjoint RT example: the controller the loop steps, through the plain C
// API a firmware uses (flexjoint/c/flexjoint.h, fj_ctrl_*): configured from a
// preset (fj_config_preset: the shipped configuration files in C; the loop's
// default is the hardware controller, kind aof), placed in a static buffer
// with fj_ctrl_init (no heap), one fj_ctrl_step per sample.
#pragma once

#include <cstddef>
#include <cstdio>

#include "flexjoint/c/flexjoint.h"

namespace fjrt {

class RtController {
 public:
  static constexpr const char* kName = "fj_ctrl_* C API (fj_config_preset, fj_ctrl_init in a static buffer)";

  RtController() = default;
  RtController(const RtController&) = delete;
  RtController& operator=(const RtController&) = delete;
  ~RtController() { (void)fj_ctrl_destroy(ctrl_); }

  /// Preset `preset` (enum fj_preset) at the sample period dt: 0 or the negative FJ_ERR_* status; the
  /// library's message goes to msg.
  int configure(int32_t preset, double dt, char* msg, std::size_t len) noexcept {
    if (fj_abi_version() != FJ_ABI_VERSION) {
      std::snprintf(msg, len, "ABI mismatch: library %d, header %d", static_cast<int>(fj_abi_version()),
                    FJ_ABI_VERSION);
      return -1;
    }
    fj_config cfg;
    if (const int32_t s = fj_config_preset(&cfg, sizeof cfg, preset); s != FJ_OK) {
      std::snprintf(msg, len, "fj_config_preset(%d): %s", static_cast<int>(preset), fj_status_string(s));
      return s;
    }
    cfg.simulation_dt = dt;
    transition_time_ = cfg.reference_transition_time;  // the file's start-up transition (fj_sim's key)
    const char* kind = nullptr;
    (void)fj_config_get_string(&cfg, sizeof cfg, "controller.kind", &kind);
    kind_ = kind != nullptr ? kind : "?";
    size_t bytes = 0, align = 0;
    (void)fj_ctrl_size(&bytes, &align);
    if (bytes > sizeof(storage_) || align > alignof(Storage)) {
      std::snprintf(msg, len, "fj_ctrl_size %zu (align %zu) exceeds the static buffer", bytes, align);
      return FJ_ERR_BAD_LENGTH;
    }
    const int32_t s = fj_ctrl_init(&storage_, sizeof(storage_), &cfg, sizeof cfg, &ctrl_, msg, len);
    if (s == FJ_OK) (void)fj_ctrl_reference_order(ctrl_, &order_);
    return s;
  }

  /// The preset's reference.transition_time [s] (the loop applies the start-up transition itself).
  double transition_time() const noexcept { return transition_time_; }
  /// The configured controller kind's name ("aof").
  const char* kind() const noexcept { return kind_; }
  /// Highest derivative of y_d the kind reads (adsc 1, aof 4).
  int reference_order() const noexcept { return order_; }

  /// One sample: u from the measurement y and the reference yd[0..4] = y_d^(0..4) (the kind reads
  /// yd[0..reference_order()]). Returns the step's status (FJ_OK, FJ_MEASUREMENT_REJECTED,
  /// FJ_CONTROLLER_FAULT, or a negative FJ_ERR_*). Real-time safe.
  int step(double y, const double* yd, double* u) noexcept {
    fj_ctrl_input in{};
    in.y = y;
    for (int m = 0; m < 5; ++m) in.y_ref[m] = yd[m];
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
  double transition_time_ = 0.0;
  const char* kind_ = "";
  int32_t order_ = 4;
};

}  // namespace fjrt
