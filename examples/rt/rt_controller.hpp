// flexjoint RT example: the controller the loop steps, behind the three calls
// a real-time loop needs (configure before the loop; step per tick, noexcept,
// no allocation, returns a status).
#pragma once

#include <cstddef>
#include <cstdio>

#include "flexjoint/adsc.hpp"

namespace fjrt {

class RtController {
 public:
  static constexpr const char* kName = "flexjoint::Adsc (C++ header API)";

  /// 0 or the negative flexjoint status; the message goes to msg.
  int configure(const flexjoint::ControllerConfig& config, double dt, char* msg, std::size_t len) noexcept {
    flexjoint::Diagnostic diag;
    const flexjoint::Status s = adsc_.configure(config, dt, &diag);
    if (s != flexjoint::Status::ok) {
      std::snprintf(msg, len, "%s", diag.message);
      return static_cast<int>(s);
    }
    adsc_.reset();
    return 0;
  }

  /// u from the measurement y and the reference y_d, y_d'. Real-time safe.
  int step(double y, double yd, double yd_dot, double* u) noexcept {
    return static_cast<int>(adsc_.step(y, yd, yd_dot, u));
  }

 private:
  flexjoint::Adsc adsc_{};
};

}  // namespace fjrt
