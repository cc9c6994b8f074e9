// flexjoint: the flexible-joint plant of eq. (1)-(2) with the losses of a real
// joint, integrated by fixed-step RK4.
//
//   I q1'' + Mgl sin q1 + K (q1 - q2) + D (q1' - q2') + b1 q1'             = 0
//   J q2'' + K (q2 - q1) + D (q2' - q1') + b2 q2' + Fc sgn(q2') + d(t) = tau
//   T tau' = u - tau     (first-order current-loop lag; T = 0: tau = u, no extra state)
//
// b1, b2 link / motor viscous friction [N m s/rad], D transmission damping
// [N m s/rad], Fc motor Coulomb friction [N m], T torque lag [s] (PlantParams).
// With every loss 0 (the default) the plant is eq. (1) and the integration is
// the original one, operation for operation (bit-identical).
//
// Coulomb friction (stick-slip at 1 kHz) by operator splitting per RK4 sub-step
// of length h: the smooth part (everything but Fc) by one RK4 step, then the
// exact solution of J v' = -Fc sgn(v) over h applied to the motor velocity,
//     v <- sgn(v) max(|v| - h Fc / J, 0)
// (implicit, maximal-dissipation friction: a motor at rest stays at rest
// exactly while |net torque| < Fc, and then q2 is left where it was; no
// chattering; unconditionally stable). The splitting is first order in h at
// the stick/slip events and where the velocity changes sign (docs/plant.md:
// measured error against an event-driven reference).
// The lag state tau is the 5th state of the smooth RK4 step; reset(x0) sets
// tau = 0 (a motor at rest, current off), reset(x0, tau0) sets it.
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

  /// x = x0, tau = tau0 (the lag state; ignored when T = 0). Real-time safe.
  void reset(const Vec4& x0, double tau0 = 0.0) noexcept {
    x_ = x0;
    tau_ = tau0;
  }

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
    if (lossy_) {
      step_lossy(t, u);
      return;
    }
    tau_ = u;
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
  /// The motor torque tau [N m] at the end of the last step (T = 0: the u held over it).
  double torque() const noexcept { return tau_; }
  const PlantParams& params() const noexcept { return p_; }
  const Disturbance& disturbance() const noexcept { return disturbance_; }
  int substeps() const noexcept { return substeps_; }

 private:
  /// The plant with losses: `substeps` RK4 steps of the smooth part (the lag
  /// state tau as a 5th state when T > 0), each followed by the exact Coulomb
  /// step (top of file). Real-time safe.
  void step_lossy(double t, double u) noexcept {
    const double h = h_, half = half_h_;
    const bool disturbed = disturbance_.kind != DisturbanceKind::none;
    const bool lag = p_.torque_lag > 0.0;
    const double fc_dv = h * p_.motor_coulomb_friction * inv_j_;
    if (!lag) tau_ = u;
    for (int n = 0; n < substeps_; ++n) {
      const double t0 = t + n * h;
      double d0 = 0.0, dm = 0.0, d1 = 0.0;
      if (disturbed) {
        d0 = disturbance_.value(t0);
        dm = disturbance_.value(t0 + half);
        d1 = disturbance_.value(t0 + h);
      }
      double x0[5], k1[5], k2[5], k3[5], k4[5], xs[5];
      for (int i = 0; i < 4; ++i) x0[i] = x_(i);
      x0[4] = tau_;
      rhs_lossy(x0, u, d0, lag, k1);
      for (int i = 0; i < 5; ++i) xs[i] = x0[i] + half * k1[i];
      rhs_lossy(xs, u, dm, lag, k2);
      for (int i = 0; i < 5; ++i) xs[i] = x0[i] + half * k2[i];
      rhs_lossy(xs, u, dm, lag, k3);
      for (int i = 0; i < 5; ++i) xs[i] = x0[i] + h * k3[i];
      rhs_lossy(xs, u, d1, lag, k4);
      double x1[5];
      for (int i = 0; i < 5; ++i) x1[i] = x0[i] + sixth_h_ * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
      if (fc_dv > 0.0) {
        const double v = x1[3];
        if (std::fabs(v) <= fc_dv) {
          x1[3] = 0.0;
          if (x0[3] == 0.0) x1[2] = x0[2];  // stuck over the whole sub-step: q2 stays
        } else {
          x1[3] = v > 0.0 ? v - fc_dv : v + fc_dv;
        }
      }
      for (int i = 0; i < 4; ++i) x_(i) = x1[i];
      if (lag) tau_ = x1[4];
    }
  }

  /// The smooth part of the lossy plant on [q1, q1', q2, q2', tau] (tau' = 0
  /// without lag: tau is then u, held).
  void rhs_lossy(const double* x, double u, double d, bool lag, double* dx) const noexcept {
    const double spring = p_.stiffness * (x[0] - x[2]) + p_.transmission_damping * (x[1] - x[3]);
    const double tau = lag ? x[4] : u;
    dx[0] = x[1];
    dx[1] = -(p_.gravity_torque * std::sin(x[0]) + spring + p_.link_viscous_friction * x[1]) * inv_i_;
    dx[2] = x[3];
    dx[3] = (tau + spring - p_.motor_viscous_friction * x[3] - d) * inv_j_;
    dx[4] = lag ? (u - x[4]) * inv_t_ : 0.0;
  }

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
    inv_t_ = params.torque_lag > 0.0 ? 1.0 / params.torque_lag : 0.0;
    lossy_ = params.has_losses();
  }

  PlantParams p_{};
  Disturbance disturbance_{};
  int substeps_ = 1;
  double inv_i_ = 1.0;
  double inv_j_ = 1.0;
  double inv_t_ = 0.0;
  bool lossy_ = false;
  double tau_ = 0.0;  ///< motor torque (the lag state when T > 0)
  Vec4 x_ = Vec4::Zero();
  double step_dt_ = std::numeric_limits<double>::quiet_NaN();  ///< dt that h_, half_h_, sixth_h_ belong to
  double h_ = 0.0, half_h_ = 0.0, sixth_h_ = 0.0;
};

}  // namespace flexjoint
