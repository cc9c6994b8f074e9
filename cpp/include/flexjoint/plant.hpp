// flexjoint: the flexible-joint plant of eq. (1)-(2), integrated by fixed-step RK4.
#pragma once

#include <cmath>

#include "flexjoint/params.hpp"
#include "flexjoint/signals.hpp"
#include "flexjoint/types.hpp"

namespace flexjoint {

/// x = [q1, q1', q2, q2'] (rad, rad/s, rad, rad/s), eq. (2):
///   x1' = x2
///   x2' = -(Mgl sin x1 + K (x1 - x3)) / I
///   x3' = x4
///   x4' = (u - K (x3 - x1) - d(t)) / J
/// The torque u is held over a step (zero-order hold from the sampled
/// controller); d(t) is evaluated at each RK4 stage time. Parameters may be
/// changed between steps (payload change); the state is kept.
class Plant {
 public:
  static constexpr int kMaxSubsteps = 1000;

  /// Validates and installs parameters, disturbance and sub-step count; on
  /// failure nothing changes. Real-time safe.
  Status configure(const PlantParams& params, const Disturbance& disturbance, int substeps,
                   Diagnostic* diag) noexcept {
    if (Status s = params.validate(diag); s != Status::ok) return s;
    if (Status s = disturbance.validate(diag); s != Status::ok) return s;
    if (substeps < 1 || substeps > kMaxSubsteps)
      return fail(diag, Status::out_of_range, "simulation.plant_substeps must be 1..%d (got %d)",
                  kMaxSubsteps, substeps);
    disturbance_ = disturbance;
    substeps_ = substeps;
    install(params);
    return Status::ok;
  }

  /// Payload change: new physical parameters from the next step on. Validated;
  /// on failure nothing changes. Real-time safe.
  Status set_params(const PlantParams& params, Diagnostic* diag) noexcept {
    if (Status s = params.validate(diag); s != Status::ok) return s;
    install(params);
    return Status::ok;
  }

  /// Real-time safe.
  void reset(const Vec4& x0) noexcept { x_ = x0; }

  /// Right-hand side f(x, u, d) of eq. (2). Real-time safe.
  Vec4 derivative(const Vec4& x, double u, double d) const noexcept {
    const double spring = p_.stiffness * (x(0) - x(2));
    return Vec4(x(1), -(p_.gravity_torque * std::sin(x(0)) + spring) * inv_i_, x(3),
                (u + spring - d) * inv_j_);
  }

  /// Advance x from time t to t + dt with u held, `substeps` classic RK4
  /// steps. Real-time safe; O(substeps).
  void step(double t, double u, double dt) noexcept {
    const double h = dt / substeps_;
    for (int n = 0; n < substeps_; ++n) {
      const double t0 = t + n * h;
      const double d0 = disturbance_.value(t0);
      const double dm = disturbance_.value(t0 + 0.5 * h);
      const double d1 = disturbance_.value(t0 + h);
      const Vec4 k1 = derivative(x_, u, d0);
      const Vec4 k2 = derivative(x_ + (0.5 * h) * k1, u, dm);
      const Vec4 k3 = derivative(x_ + (0.5 * h) * k2, u, dm);
      const Vec4 k4 = derivative(x_ + h * k3, u, d1);
      x_ += (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4);
    }
  }

  const Vec4& state() const noexcept { return x_; }
  const PlantParams& params() const noexcept { return p_; }
  const Disturbance& disturbance() const noexcept { return disturbance_; }
  int substeps() const noexcept { return substeps_; }

 private:
  void install(const PlantParams& params) noexcept {
    p_ = params;
    inv_i_ = 1.0 / params.link_inertia;
    inv_j_ = 1.0 / params.motor_inertia;
  }

  PlantParams p_{};
  Disturbance disturbance_{};
  int substeps_ = 1;
  double inv_i_ = 1.0;
  double inv_j_ = 1.0;
  Vec4 x_ = Vec4::Zero();
};

}  // namespace flexjoint
