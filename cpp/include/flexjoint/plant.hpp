// flexjoint: the flexible-joint plant of eq. (1)-(2), integrated by fixed-step RK4.
#pragma once

#include <cmath>
#include <limits>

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
    step_dt_ = std::numeric_limits<double>::quiet_NaN();  // h = dt / substeps is recomputed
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
    return derivative(x, std::sin(x(0)), u, d);
  }

  /// Advance x from time t to t + dt with u held, `substeps` classic RK4
  /// steps. Real-time safe; O(substeps). The step h = dt / substeps, h/2 and
  /// h/6 are computed once per dt (no division per step); d(t) is not
  /// evaluated when there is no disturbance.
  void step(double t, double u, double dt) noexcept { step(t, u, dt, std::sin(x_(0))); }

  /// The same, for a caller that already has sin_q1 = std::sin(state()(0))
  /// (the first RK4 stage needs it; the closed loop's K-filters have just
  /// computed it): bit-identical to step(t, u, dt).
  void step(double t, double u, double dt, double sin_q1) noexcept {
    if (dt != step_dt_) set_step(dt);
    const double h = h_, half = half_h_;
    const bool disturbed = disturbance_.kind != DisturbanceKind::none;
    for (int n = 0; n < substeps_; ++n) {
      const double t0 = t + n * h;
      double d0 = 0.0, dm = 0.0, d1 = 0.0;
      if (disturbed) {
        d0 = disturbance_.value(t0);
        dm = disturbance_.value(t0 + half);
        d1 = disturbance_.value(t0 + h);
      }
      const Vec4 k1 = derivative(x_, n == 0 ? sin_q1 : std::sin(x_(0)), u, d0);
      const Vec4 k2 = derivative(x_ + half * k1, u, dm);
      const Vec4 k3 = derivative(x_ + half * k2, u, dm);
      const Vec4 k4 = derivative(x_ + h * k3, u, d1);
      x_ += sixth_h_ * (k1 + 2.0 * (k2 + k3) + k4);
    }
  }

  const Vec4& state() const noexcept { return x_; }
  const PlantParams& params() const noexcept { return p_; }
  const Disturbance& disturbance() const noexcept { return disturbance_; }
  int substeps() const noexcept { return substeps_; }

 private:
  /// f(x, u, d) with sin x1 given.
  Vec4 derivative(const Vec4& x, double sin_x1, double u, double d) const noexcept {
    const double spring = p_.stiffness * (x(0) - x(2));
    return Vec4(x(1), -(p_.gravity_torque * sin_x1 + spring) * inv_i_, x(3), (u + spring - d) * inv_j_);
  }

  void set_step(double dt) noexcept {
    step_dt_ = dt;
    h_ = dt / substeps_;
    half_h_ = 0.5 * h_;
    sixth_h_ = h_ / 6.0;
  }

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
  double step_dt_ = std::numeric_limits<double>::quiet_NaN();  ///< dt that h_, half_h_, sixth_h_ belong to
  double h_ = 0.0, half_h_ = 0.0, sixth_h_ = 0.0;
};

}  // namespace flexjoint
