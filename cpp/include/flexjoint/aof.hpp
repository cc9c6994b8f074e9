// flexjoint: adaptive output-feedback controller (kind aof, "adaptive output
// feedback"), for hardware: reads y = q1 only, noise-aware. Reference
// implementation in NumPy: python/flexjoint/aof.py (agrees to ~1e-9).
//
// Plant (eq. 1), flat in y, linear in theta = [I + J, Mgl J/K, Mgl, I J/K]
// = [a1/b0, a2/b0, a3/b0, 1/b0]:
//   theta4 y'''' + theta1 y'' + theta2 (sin y)'' + theta3 sin y = u - d
// Extended canonical state zeta = [z1..z4, zeta5], z as in canonical.hpp and
// zeta5 = -b0 d (constant model):
//   zeta' = A5 zeta + a1 F1(y) + a2 F2(y) + a3 F3(y) + b0 e4 u,  y = zeta1,
//   F1 = -e2 y, F2 = -e2 sin y, F3 = -e4 sin y, A5 the 5x5 upper shift.
//
// 1. Observer: extended K-filters (A0 = A5 - L e1^T, characteristic polynomial
//    (s + w_o)^5, L_i = C(5, i) w_o^i, independent of the parameters):
//      omega' = A0 omega + L y, phi_i' = A0 phi_i + F_i(y), v' = A0 v + e4 u,
//      zeta_hat = omega + a1_hat phi1 + a2_hat phi2 + a3_hat phi3 + b0_hat v,
//    so zeta_hat is, for every theta_hat, the observer that would have run with
//    that theta_hat from the start (no state reset when theta_hat moves), and
//    zeta~' = A0 zeta~ for a constant d: zeta_hat5 estimates -b0 d.
//    Discretized exactly for y linear between samples and u held (as
//    kfilters.hpp, 15x15 Van Loan exponential).
// 2. Flat-output derivatives from the estimate:
//      y^ = zeta1, y^' = zeta2, y^'' = zeta3 - a1 zeta1 - a2 sin zeta1,
//      y^''' = zeta4 - a1 zeta2 - a2 cos zeta1 zeta2;  eps = [y^ - y_d, ..., y^''' - y_d'''].
// 3. Control (certainty-equivalence feedback linearization; gains scheduled by
//    theta_hat4 = 1/b0_hat; pole placement (s + w_c)^4 of the error chain):
//      u_ff = theta1 y_d'' + theta2 (sin y_d)'' + theta3 sin y_d + theta4 y_d''''
//             with y_d taken at t + h/2 (the centre of the zero-order hold);
//      u = u_ff + theta1 eps3 + theta2 [(sin y^)'' - (sin y_d)''] + theta3 [sin y^ - sin y_d]
//          - theta4 (k . eps + zeta_hat5),   k = [w_c^4, 4 w_c^3, 6 w_c^2, 4 w_c],
//    clamped to +-torque_limit; the K-filter v is driven by the applied torque.
//    With the true theta: y'''' - y_d'''' = -k . eps (+ observer error), so the
//    loop poles are (s + w_c)^4 and (s + w_o)^5 (separation).
// 4. Estimator (modular / swapping, decoupled from the tracking error): with
//    F(s) = lambda^4 / (s + lambda)^4 (unit DC gain),
//      F[u] = theta^T phi - F[d],   phi = [s^2 F[y], s^2 F[sin y], F[sin y], s^4 F[y]],
//    three 4-state filters (y, sin y: linear between samples; u: held) in
//    controllable canonical form, exact discretization. Recursive least squares
//    with exponential forgetting mu = exp(-h / T_f), a dead zone delta on the
//    prediction error eps_p = F[u] - theta_hat^T phi (the update uses
//    eps_p - delta sign(eps_p) when abs(eps_p) > delta; inside it nothing moves,
//    P neither), the covariance trace bounded by that of P0, and projection of
//    theta_hat onto [theta_min, theta_max] (required: finite, theta_min4 > 0;
//    theta_hat(0) is theta0 projected onto the box).
//      g = P phi / (mu + phi^T P phi),  theta_hat += g eps_p,  P = (P - g phi^T P) / mu.
//
// Sampled order at t_k: filters advanced with y_k (and u_{k-1}), estimator,
// zeta_hat with the new theta_hat, u_k. step() is noexcept, O(1), no heap.
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>

#include <Eigen/LU>
#include <unsupported/Eigen/MatrixFunctions>

#include "flexjoint/canonical.hpp"
#include "flexjoint/controller_config.hpp"
#include "flexjoint/types.hpp"

namespace flexjoint {

class Aof {
 public:
  using Vec5 = Eigen::Matrix<double, 5, 1>;
  using Mat5 = Eigen::Matrix<double, 5, 5>;
  using Mat43 = Eigen::Matrix<double, 4, 3>;

  enum : std::int32_t { kFlagSaturated = 1, kFlagProjection = 2 };

  /// Validates (kind is ignored) and installs; on failure nothing changes. No heap use.
  Status configure(const ControllerConfig& config, double dt, Diagnostic* diag) noexcept {
    ControllerConfig c = config;
    c.kind = ControllerKind::aof;
    if (Status s = c.validate(dt, diag); s != Status::ok) return s;
    Aof next = *this;
    const AofParams& a = c.aof;
    const double h = dt;
    // feedback gains on [e, e', e'', e''']: (s + wc)^4
    const double wc = a.bandwidth;
    next.kfb_ = Vec4(wc * wc * wc * wc, 4.0 * wc * wc * wc, 6.0 * wc * wc, 4.0 * wc);
    // observer
    const double wo = a.observer_bandwidth;
    Vec5 l;
    l << 5.0 * wo, 10.0 * wo * wo, 10.0 * wo * wo * wo, 5.0 * wo * wo * wo * wo, wo * wo * wo * wo * wo;
    Mat5 a0 = Mat5::Zero();
    for (int i = 0; i < 4; ++i) a0(i, i + 1) = 1.0;
    a0.col(0) = -l;
    Eigen::Matrix<double, 15, 15> m = Eigen::Matrix<double, 15, 15>::Zero();
    m.block<5, 5>(0, 0) = a0 * h;
    m.block<5, 5>(0, 5) = Mat5::Identity() * h;
    m.block<5, 5>(5, 10) = Mat5::Identity();
    const Eigen::Matrix<double, 15, 15> e = m.exp();
    const Mat5 g0 = e.block<5, 5>(0, 5), g1 = e.block<5, 5>(0, 10);
    next.ophi_ = e.block<5, 5>(0, 0);
    next.og0l_.noalias() = g0 * l;
    next.og1l_.noalias() = g1 * l;
    next.og0e2_ = g0.col(1);
    next.og1e2_ = g1.col(1);
    next.og0e4_ = g0.col(3);
    next.og1e4_ = g1.col(3);
    // regression filter lambda^4 / (s + lambda)^4
    const double lam = a.regressor_bandwidth;
    next.lam4_ = lam * lam * lam * lam;
    next.fc_ = Vec4(next.lam4_, 4.0 * lam * lam * lam, 6.0 * lam * lam, 4.0 * lam);
    Eigen::Matrix<double, 6, 6> mf = Eigen::Matrix<double, 6, 6>::Zero();
    for (int i = 0; i < 3; ++i) mf(i, i + 1) = h;
    mf.block<1, 4>(3, 0) = -next.fc_.transpose() * h;
    mf(3, 4) = next.lam4_ * h;
    mf(4, 5) = 1.0;
    const Eigen::Matrix<double, 6, 6> ef = mf.exp();
    next.fphi_ = ef.block<4, 4>(0, 0);
    next.fg0_ = ef.block<4, 1>(0, 4);
    next.fg1_ = ef.block<4, 1>(0, 5);
    if (!next.ophi_.allFinite() || !g0.allFinite() || !g1.allFinite() || !ef.allFinite())
      return fail(diag, Status::internal, "aof discretization is not finite for dt = %g", dt);
    const double tf = a.forgetting_time;
    next.mu_ = std::isfinite(tf) ? std::exp(-h / tf) : 1.0;
    next.p0_ = a.covariance.asDiagonal();
    next.p_trace_max_ = a.covariance.sum();
    next.config_ = c;
    *this = next;
    return Status::ok;
  }

  /// theta_hat = theta0 projected onto [theta_min, theta_max], P = P0; observer and filters start at rest at the next sample. Real-time safe.
  void reset() noexcept {
    first_ = true;
    theta_hat_ = config_.theta0.cwiseMax(config_.theta_min).cwiseMin(config_.theta_max);
    p_ = p0_;
    xi_.setZero();
    fx_.setZero();
    y_prev_ = s_prev_ = u_prev_ = 0.0;
    flags_ = 0;
    zeta_.setZero();
  }

  /// u_k from y_k [rad], y_d and its derivatives 0..3 at t_k (yd) and 0..4 at
  /// t_k + h/2 (yd_ahead). Status::controller_fault (u = 0) if not finite.
  /// Real-time safe: no allocation, no exception, O(1).
  Status step(double y, const double* yd, const double* yd_ahead, double* u) noexcept {
    const double sy = std::sin(y);
    if (first_) {
      // at rest at y with no disturbance, for every parameter value: zeta_hat = [y, 0, a1 y + a2 sin y, 0, 0]
      xi_.setZero();
      xi_(0, 0) = y;
      xi_(2, 1) = y;
      xi_(2, 2) = sy;
      fx_.setZero();
      fx_(0, 0) = y;
      fx_(0, 1) = sy;
    } else {
      const double dy = y - y_prev_, ds = sy - s_prev_;
      xi_.col(0) = (ophi_ * xi_.col(0)).eval() + (og0l_ * y_prev_ + og1l_ * dy);
      xi_.col(1) = (ophi_ * xi_.col(1)).eval() - (og0e2_ * y_prev_ + og1e2_ * dy);
      xi_.col(2) = (ophi_ * xi_.col(2)).eval() - (og0e2_ * s_prev_ + og1e2_ * ds);
      xi_.col(3) = (ophi_ * xi_.col(3)).eval() - (og0e4_ * s_prev_ + og1e4_ * ds);
      xi_.col(4) = (ophi_ * xi_.col(4)).eval() + og0e4_ * u_prev_;
      fx_.col(0) = (fphi_ * fx_.col(0)).eval() + (fg0_ * y_prev_ + fg1_ * dy);
      fx_.col(1) = (fphi_ * fx_.col(1)).eval() + (fg0_ * s_prev_ + fg1_ * ds);
      fx_.col(2) = (fphi_ * fx_.col(2)).eval() + fg0_ * u_prev_;
    }
    y_prev_ = y;
    s_prev_ = sy;
    const Vec4 phi(fx_(2, 0), fx_(2, 1), fx_(0, 1), lam4_ * y - fc_.dot(fx_.col(0)));
    flags_ = 0;
    if (!first_) {
      double err = fx_(0, 2) - theta_hat_.dot(phi);
      const double dz = config_.aof.dead_zone;
      if (std::abs(err) > dz) {
        err -= std::copysign(dz, err);
        const Vec4 pphi = p_ * phi;
        const Vec4 gain = pphi / (mu_ + phi.dot(pphi));
        theta_hat_ += gain * err;
        p_ = (p_ - gain * pphi.transpose()) / mu_;
        const double tr = p_.trace();
        if (tr > p_trace_max_) p_ *= p_trace_max_ / tr;
      }
      const Vec4 projected = theta_hat_.cwiseMax(config_.theta_min).cwiseMin(config_.theta_max);
      if (projected != theta_hat_) flags_ |= kFlagProjection;
      theta_hat_ = projected;
    }
    const Vec4& th = theta_hat_;
    const double th4 = th(3);
    const double b0 = 1.0 / th4;
    const double a1 = th(0) * b0, a2 = th(1) * b0, a3 = th(2) * b0;
    zeta_ = xi_.col(0) + a1 * xi_.col(1) + a2 * xi_.col(2) + a3 * xi_.col(3) + b0 * xi_.col(4);
    const Vec5& z = zeta_;
    const double s1 = std::sin(z(0)), c1 = std::cos(z(0));
    const double y2 = z(2) - a1 * z(0) - a2 * s1;
    const double y3 = z(3) - a1 * z(1) - a2 * c1 * z(1);
    const Vec4 eps(z(0) - yd[0], z(1) - yd[1], y2 - yd[2], y3 - yd[3]);
    const double sd = std::sin(yd[0]), cd = std::cos(yd[0]);
    const double model = th(0) * eps(2) +
                         th(1) * ((c1 * y2 - s1 * z(1) * z(1)) - (cd * yd[2] - sd * yd[1] * yd[1])) +
                         th(2) * (s1 - sd);
    const double sa = std::sin(yd_ahead[0]), ca = std::cos(yd_ahead[0]);
    const double u_ff = th(0) * yd_ahead[2] + th(1) * (ca * yd_ahead[2] - sa * yd_ahead[1] * yd_ahead[1]) +
                        th(2) * sa + th4 * yd_ahead[4];
    const double command = u_ff + model - th4 * (kfb_.dot(eps) + z(4));
    first_ = false;
    if (!std::isfinite(command)) {
      u_prev_ = 0.0;
      *u = 0.0;
      return Status::controller_fault;
    }
    const double limit = config_.torque_limit;
    const double applied = command > limit ? limit : (command < -limit ? -limit : command);
    if (applied != command) flags_ |= kFlagSaturated;
    u_prev_ = applied;
    *u = applied;
    return Status::ok;
  }

  const Vec4& theta_hat() const noexcept { return theta_hat_; }
  std::int32_t flags() const noexcept { return flags_; }
  /// zeta_hat of the last step: [z1..z4, -b0 d] estimate with theta_hat.
  const Vec5& state_estimate() const noexcept { return zeta_; }
  /// Disturbance estimate d_hat = -theta_hat4 zeta_hat5 [N m].
  double disturbance_estimate() const noexcept { return -theta_hat_(3) * zeta_(4); }
  /// Canonical state estimate with given parameters (for logging against the truth).
  Vec4 estimate(const CanonicalParams& c) const noexcept {
    const Vec5 z = xi_.col(0) + c.a1 * xi_.col(1) + c.a2 * xi_.col(2) + c.a3 * xi_.col(3) + c.b0 * xi_.col(4);
    return z.head<4>();
  }
  const Mat4& covariance() const noexcept { return p_; }
  const ControllerConfig& config() const noexcept { return config_; }

 private:
  ControllerConfig config_{};
  Mat5 ophi_ = Mat5::Identity();
  Vec5 og0l_ = Vec5::Zero(), og1l_ = Vec5::Zero();
  Vec5 og0e2_ = Vec5::Zero(), og1e2_ = Vec5::Zero(), og0e4_ = Vec5::Zero(), og1e4_ = Vec5::Zero();
  Mat4 fphi_ = Mat4::Identity();
  Vec4 fg0_ = Vec4::Zero(), fg1_ = Vec4::Zero();
  Vec4 fc_ = Vec4::Zero();
  Vec4 kfb_ = Vec4::Zero();
  Mat4 p0_ = Mat4::Zero();
  double lam4_ = 0.0;
  double mu_ = 1.0;
  double p_trace_max_ = 0.0;
  Eigen::Matrix<double, 5, 5> xi_ = Eigen::Matrix<double, 5, 5>::Zero();  // omega, phi1..3, v
  Mat43 fx_ = Mat43::Zero();                                               // F[y], F[sin y], F[u]
  Mat4 p_ = Mat4::Zero();
  Vec4 theta_hat_ = Vec4::Zero();
  Vec5 zeta_ = Vec5::Zero();
  double y_prev_ = 0.0, s_prev_ = 0.0, u_prev_ = 0.0;
  std::int32_t flags_ = 0;
  bool first_ = true;
};

}  // namespace flexjoint
