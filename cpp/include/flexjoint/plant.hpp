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
      // Written component by component (the same operations, in the same
      // order, as x += h/6 (k1 + 2 (k2 + k3) + k4) with k_i = f(x + c_i k_{i-1})):
      // a 4-vector assembled from scalars in memory and then loaded as packed
      // pairs cannot be store-forwarded, a stall on every stage of the loop's
      // critical path (bench/findings.md).
      double x0[4], k1[4], k2[4], k3[4], k4[4], xs[4];
      for (int i = 0; i < 4; ++i) x0[i] = x_(i);
      rhs(x0, n == 0 ? sin_q1 : std::sin(x0[0]), u, d0, k1);
      for (int i = 0; i < 4; ++i) xs[i] = x0[i] + half * k1[i];
      rhs(xs, std::sin(xs[0]), u, dm, k2);
      for (int i = 0; i < 4; ++i) xs[i] = x0[i] + half * k2[i];
      rhs(xs, std::sin(xs[0]), u, dm, k3);
      for (int i = 0; i < 4; ++i) xs[i] = x0[i] + h * k3[i];
      rhs(xs, std::sin(xs[0]), u, d1, k4);
      for (int i = 0; i < 4; ++i) x_(i) = x0[i] + sixth_h_ * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
    }
  }

  const Vec4& state() const noexcept { return x_; }
  const PlantParams& params() const noexcept { return p_; }
  const Disturbance& disturbance() const noexcept { return disturbance_; }
  int substeps() const noexcept { return substeps_; }

 private:
  /// dx = f(x, u, d) with sin x1 given, on plain arrays (the RK4 stages).
  void rhs(const double* x, double sin_x1, double u, double d, double* dx) const noexcept {
    const double spring = p_.stiffness * (x[0] - x[2]);
    dx[0] = x[1];
    dx[1] = -(p_.gravity_torque * sin_x1 + spring) * inv_i_;
    dx[2] = x[3];
    dx[3] = (u + spring - d) * inv_j_;
  }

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
