// flexjoint: adaptive output-feedback controller (kind aof, "adaptive output
// feedback"), for hardware: reads y = q1 only, noise-aware. Reference
// implementation in NumPy: python/flexjoint/aof.py (agrees to ~1e-9).
//
// Plant (eq. 1), flat in y, linear in theta = [I + J, Mgl J/K, Mgl, I J/K]
// = [a1/b0, a2/b0, a3/b0, 1/b0] (canonical.hpp):
//   theta4 y'''' + theta1 y'' + theta2 (sin y)'' + theta3 sin y = u - d
// Tracking-error coordinates eps = [e, e', e'', e''', sigma], e = y - y_d:
//   e'''' = b0 (u - u_ff) - Df + sigma,
//   Df = a1 e'' + a2 [(sin y)'' - (sin y_d)''] + a3 [sin y - sin y_d]  (the model along the error),
//   sigma = the rest (disturbance -b0 d, the feedforward's parameter error), modelled constant.
// Every model error enters at the last integrator (matched), so an extended-state
// observer absorbs it; the part that depends on the state multiplies the small
// tracking error, not the signals.
//
// 1. Feedforward (certainty equivalence; the plant is flat in y):
//      u_ff = theta1 y_d'' + theta2 (sin y_d)'' + theta3 sin y_d + theta4 y_d''''
//    with theta = theta_hat, y_d taken at t + h/2 (the centre of the zero-order hold;
//    a Taylor shift of the derivatives 0..4 at t).
// 2. Extended-state observer of eps, model-assisted (Df with the feedback model
//    theta_c and the estimate):
//      eps^' = A5 eps^ + e4 w + L (e - eps^1),   w = (u - u_ff) / theta_c4 - Df^,
//    A0 = A5 - L e1^T with characteristic polynomial (s + w_o)^5, L_i = C(5, i) w_o^i
//    (closed form, independent of the parameters). Exact discretization for e linear
//    between samples and w held (15x15 Van Loan exponential, as in kfilters.hpp):
//      eps^_k = Phi eps^_{k-1} + G0 L e_{k-1} + G1 L (e_k - e_{k-1}) + G0 e4 w_{k-1}.
// 3. Control (feedback linearization with the estimate, pole placement (s + w_c)^4
//    of the error chain):
//      u = u_ff + theta_c4 (Df^ - k . eps^[1..4] - eps^5),  k = [w_c^4, 4 w_c^3, 6 w_c^2, 4 w_c],
//    clamped to +-torque_limit. The observer gets the w of the applied torque
//    (anti-windup); unclamped, w = -(k . eps^ + eps^5): observer and feedback are one
//    fixed linear filter from e, with poles (s + w_c)^4 (s + w_o)^5 when theta_c is
//    the truth (separation). Df^ uses y^ = y_d + eps^1, y^' = y_d' + eps^2, y^'' = y_d'' + eps^3.
//    The feedback model theta_c is FIXED at the centre of the theta box (geometric
//    mean of the bounds where both are > 0): scheduling the feedback gain 1/b0^ on
//    theta_hat4 lets the poorly excited directions of the estimate (one sine excites
//    one combination of theta) move the loop gain, which was measured to destabilize
//    the loop (docs/hardware.md); theta_hat acts through the feedforward only, so the
//    estimator cannot destabilize the loop and sigma^ absorbs what u_ff misses.
// 4. Estimator (modular / swapping, decoupled from the tracking error): with
//    F(s) = lambda^4 / (s + lambda)^4 (unit DC gain),
//      F[u] = theta^T phi - F[d],   phi = [s^2 F[y], s^2 F[sin y], F[sin y], s^4 F[y]],
//    three 4-state filters (y, sin y: linear between samples; u: held) in
//    controllable canonical form, exact discretization. Least squares as a Kalman
//    filter on a random-walk theta: P += (h / T_f) P0 each sample (the prior
//    uncertainty returns over T_f, so the estimate tracks a payload change without
//    the wind-up of exponential forgetting in unexcited directions), a dead zone
//    delta on the prediction error eps_p = F[u] - theta_hat^T phi (the update uses
//    eps_p - delta sign(eps_p) when abs(eps_p) > delta; inside it nothing moves, P
//    neither), trace(P) <= trace(P0), and projection of theta_hat onto
//    [theta_min, theta_max] (required: finite, theta_min4 > 0; theta_hat(0) is
//    theta0 projected onto the box). No update before lambda t = 10: the filters start at
//    rest, the joint does not, and that start-up error decays as e^{-lambda t} times a
//    cubic in lambda t (1e-2 at lambda t = 10). P is in units of the prediction-error variance:
//      g = P phi / (1 + phi^T P phi),  theta_hat += g eps_p,  P -= g phi^T P.
//
// Sampled order at t_k: observer and filters advanced with e_k, y_k (w_{k-1},
// u_{k-1} held), estimator, then u_k with the new theta_hat. step() is
// noexcept, O(1), no heap.
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>

#include <unsupported/Eigen/MatrixFunctions>

#include "flexjoint/canonical.hpp"
#include "flexjoint/controller_config.hpp"
#include "flexjoint/types.hpp"


namespace flexjoint {

class Aof {
 public:
  static constexpr int kN = 5;  ///< observer order: the error chain and sigma
  /// The estimator starts after lambda t = kHoldLambdaTimes: the regression filters start
  /// at rest while the joint does not, and that start-up error decays as
  /// e^{-lambda t} (1 + lambda t + (lambda t)^2/2 + (lambda t)^3/6), 1e-2 at lambda t = 10.
  static constexpr double kHoldLambdaTimes = 10.0;
  using Vec5 = Eigen::Matrix<double, kN, 1>;
  using Mat5 = Eigen::Matrix<double, kN, kN>;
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
    Vec5 l;  // (s + wo)^N: l_i = C(N, i) wo^i
    double binom = 1.0, power = 1.0;
    for (int i = 1; i <= kN; ++i) {
      binom = binom * (kN - i + 1) / i;
      power *= wo;
      l(i - 1) = binom * power;
    }
    Mat5 a0 = Mat5::Zero();
    for (int i = 0; i < kN - 1; ++i) a0(i, i + 1) = 1.0;
    a0.col(0) = -l;
    Eigen::Matrix<double, 3 * kN, 3 * kN> m = Eigen::Matrix<double, 3 * kN, 3 * kN>::Zero();
    m.template block<kN, kN>(0, 0) = a0 * h;
    m.template block<kN, kN>(0, kN) = Mat5::Identity() * h;
    m.template block<kN, kN>(kN, 2 * kN) = Mat5::Identity();
    const Eigen::Matrix<double, 3 * kN, 3 * kN> e = m.exp();
    const Mat5 g0 = e.template block<kN, kN>(0, kN), g1 = e.template block<kN, kN>(0, 2 * kN);
    next.ophi_ = e.template block<kN, kN>(0, 0);
    next.og0l_.noalias() = g0 * l;
    next.og1l_.noalias() = g1 * l;
    next.og0e4_ = g0.col(3);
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
    next.drift_ = std::isfinite(tf) ? h / tf : 0.0;
    next.half_dt_ = 0.5 * h;
    next.k_hold_ = static_cast<std::int64_t>(std::ceil(kHoldLambdaTimes / (lam * h)));
    next.p0_ = a.covariance.asDiagonal();
    next.p_trace_max_ = a.covariance.sum();
    next.config_ = c;
    *this = next;
    return Status::ok;
  }


  /// theta_hat = theta0 projected onto [theta_min, theta_max], P = P0; observer
  /// and filters start at the next sample. Real-time safe.
  void reset() noexcept {
    first_ = true;
    theta_hat_ = config_.theta0.cwiseMax(config_.theta_min).cwiseMin(config_.theta_max);
    for (int i = 0; i < 4; ++i) {  // centre of the box (geometric where both bounds are > 0)
      const double lo = config_.theta_min(i), hi = config_.theta_max(i);
      theta_fb_(i) = lo > 0.0 ? std::sqrt(lo * hi) : 0.5 * (lo + hi);
    }
    p_ = p0_;
    eps_.setZero();
    eta_.setZero();
    fx_.setZero();
    y_prev_ = s_prev_ = u_prev_ = e_prev_ = w_prev_ = 0.0;
    flags_ = 0;
    k_ = 0;
  }

  /// u_k from y_k [rad] and y_d, its derivatives 0..4 at t_k (yd[5]). The
  /// feedforward's y_d at t_k + h/2 is the Taylor shift of yd (error O(h^5) in
  /// y_d, O(h) times y_d^(5) in y_d^(4)). Status::controller_fault (u = 0) if u
  /// is not finite. Real-time safe: no allocation, no exception, O(1).
  Status step(double y, const double* yd, double* u) noexcept {
    const double hh = half_dt_;
    double yd_ahead[5];
    yd_ahead[4] = yd[4];
    yd_ahead[3] = yd[3] + hh * yd[4];
    yd_ahead[2] = yd[2] + hh * (yd[3] + 0.5 * hh * yd[4]);
    yd_ahead[1] = yd[1] + hh * (yd[2] + 0.5 * hh * (yd[3] + hh / 3.0 * yd[4]));
    yd_ahead[0] = yd[0] + hh * (yd[1] + 0.5 * hh * (yd[2] + hh / 3.0 * (yd[3] + 0.25 * hh * yd[4])));
    const double e = y - yd[0];
    const double sy = std::sin(y);
    if (first_) {
      // observer: the measured error, nothing else known; regression filters at rest (u = 0)
      eps_.setZero();
      eps_(0) = e;
      fx_.setZero();
      fx_(0, 0) = y;
      fx_(0, 1) = sy;
    } else {
      eps_ = (ophi_ * eps_).eval() + og0l_ * e_prev_ + og1l_ * (e - e_prev_) + og0e4_ * w_prev_;
      const Eigen::Matrix<double, 1, 3> w(y_prev_, s_prev_, u_prev_);
      const Eigen::Matrix<double, 1, 3> dw(y - y_prev_, sy - s_prev_, 0.0);
      fx_ = (fphi_ * fx_).eval() + fg0_ * w + fg1_ * dw;
    }
    e_prev_ = e;
    y_prev_ = y;
    s_prev_ = sy;
    const Vec4 phi(fx_(2, 0), fx_(2, 1), fx_(0, 1), lam4_ * y - fc_.dot(fx_.col(0)));
    flags_ = 0;
    if (!first_ && ++k_ > k_hold_) {
      double err = fx_(0, 2) - theta_hat_.dot(phi);
      const double dz = config_.aof.dead_zone;
      if (std::abs(err) > dz) {
        err -= std::copysign(dz, err);
        p_ += drift_ * p0_;  // random-walk drift: the prior uncertainty returns over T_f
        const Vec4 pphi = p_ * phi;
        const Vec4 gain = pphi / (1.0 + phi.dot(pphi));
        theta_hat_ += gain * err;
        p_ -= gain * pphi.transpose();
        const double tr = p_.trace();
        if (tr > p_trace_max_) p_ *= p_trace_max_ / tr;
      }
      const Vec4 projected = theta_hat_.cwiseMax(config_.theta_min).cwiseMin(config_.theta_max);
      if (projected != theta_hat_) flags_ |= kFlagProjection;
      theta_hat_ = projected;
    }
    const Vec4& tf = theta_fb_;  // the feedback's model: fixed (see top of file)
    const Vec4& th = theta_hat_;  // the feedforward's
    const double th4 = tf(3);
    // estimated flat-output derivatives and the model along the error (torque units)
    eta_ = Vec4(yd[0] + eps_(0), yd[1] + eps_(1), yd[2] + eps_(2), yd[3] + eps_(3));
    const double s1 = std::sin(eta_(0)), c1 = std::cos(eta_(0));
    const double sd = std::sin(yd[0]), cd = std::cos(yd[0]);
    const double model = tf(0) * eps_(2) +
                         tf(1) * ((c1 * eta_(2) - s1 * eta_(1) * eta_(1)) - (cd * yd[2] - sd * yd[1] * yd[1])) +
                         tf(2) * (s1 - sd);
    const double sa = std::sin(yd_ahead[0]), ca = std::cos(yd_ahead[0]);
    const double u_ff = th(0) * yd_ahead[2] + th(1) * (ca * yd_ahead[2] - sa * yd_ahead[1] * yd_ahead[1]) +
                        th(2) * sa + th(3) * yd_ahead[4];
    const double command = u_ff + model - th4 * (kfb_.dot(eps_.head<4>()) + eps_(4));
    first_ = false;
    if (!std::isfinite(command)) {
      u_prev_ = 0.0;
      w_prev_ = 0.0;
      *u = 0.0;
      return Status::controller_fault;
    }
    const double limit = config_.torque_limit;
    const double applied = command > limit ? limit : (command < -limit ? -limit : command);
    if (applied != command) flags_ |= kFlagSaturated;
    u_prev_ = applied;
    w_prev_ = (applied - u_ff - model) / th4;
    *u = applied;
    return Status::ok;
  }

  /// A sample without a usable measurement (the caller rejected y_k): observer
  /// and regression filters advance one period with e and y held at the last
  /// accepted sample and w, u held; theta_hat and P keep their values. Before
  /// the first accepted sample nothing moves. Returns the held torque. Real-time safe.
  double hold() noexcept {
    if (!first_) {
      eps_ = (ophi_ * eps_).eval() + og0l_ * e_prev_ + og0e4_ * w_prev_;
      const Eigen::Matrix<double, 1, 3> w(y_prev_, s_prev_, u_prev_);
      fx_ = (fphi_ * fx_).eval() + fg0_ * w;
    }
    flags_ = 0;
    return u_prev_;
  }

  /// hold() for the controller component: advance as hold() does, then take
  /// `u_next` as the torque held over the coming period (the observer input w
  /// follows it: w = (u - u_ff - model)/theta_fb4, with u_ff and model unchanged).
  void hold(double u_next) noexcept {
    if (first_) return;
    (void)hold();
    w_prev_ += (u_next - u_prev_) / theta_fb_(3);
    u_prev_ = u_next;
  }

  /// After a long measurement gap: the observer and the regression filters
  /// restart on the next reading as at the first sample, and the estimator
  /// waits out their start-up transient again (k = 0); theta_hat and P (what
  /// was learned) are kept. Real-time safe.
  void restart() noexcept {
    first_ = true;
    k_ = 0;
  }

  /// Size of the flat state of get_state / set_state.
  static constexpr int kStateSize = 49;
  /// Every changing quantity (not the configuration) as doubles: [eps (5), eta (4),
  /// filters (12, column-major), P (16, column-major), theta_hat (4), y_prev, sin y_prev,
  /// u_prev, e_prev, w_prev, samples since reset, flags, first].
  void get_state(double* v) const noexcept {
    for (int i = 0; i < 5; ++i) v[i] = eps_(i);
    for (int i = 0; i < 4; ++i) v[5 + i] = eta_(i);
    for (int i = 0; i < 12; ++i) v[9 + i] = fx_(i);
    for (int i = 0; i < 16; ++i) v[21 + i] = p_(i);
    for (int i = 0; i < 4; ++i) v[37 + i] = theta_hat_(i);
    v[41] = y_prev_;
    v[42] = s_prev_;
    v[43] = u_prev_;
    v[44] = e_prev_;
    v[45] = w_prev_;
    v[46] = static_cast<double>(k_);
    v[47] = static_cast<double>(flags_);
    v[48] = first_ ? 1.0 : 0.0;
  }
  /// Inverse of get_state (validated by the caller with state_valid). Real-time safe.
  void set_state(const double* v) noexcept {
    for (int i = 0; i < 5; ++i) eps_(i) = v[i];
    for (int i = 0; i < 4; ++i) eta_(i) = v[5 + i];
    for (int i = 0; i < 12; ++i) fx_(i) = v[9 + i];
    for (int i = 0; i < 16; ++i) p_(i) = v[21 + i];
    for (int i = 0; i < 4; ++i) theta_hat_(i) = v[37 + i];
    y_prev_ = v[41];
    s_prev_ = v[42];
    u_prev_ = v[43];
    e_prev_ = v[44];
    w_prev_ = v[45];
    k_ = static_cast<std::int64_t>(v[46]);
    flags_ = static_cast<std::int32_t>(v[47]);
    first_ = v[48] != 0.0;
  }
  /// The counters and booleans of a flat state are in range.
  static bool state_valid(const double* v) noexcept {
    return v[46] >= 0.0 && v[46] == std::floor(v[46]) && v[46] < 9.0e15 && v[47] >= 0.0 && v[47] <= 3.0 &&
           v[47] == std::floor(v[47]) && (v[48] == 0.0 || v[48] == 1.0);
  }

  const Vec4& theta_hat() const noexcept { return theta_hat_; }
  /// kFlagSaturated | kFlagProjection of the last step.
  std::int32_t flags() const noexcept { return flags_; }
  /// Observer state of the last step: estimates of [e, e', e'', e''', sigma].
  const Vec5& error_estimate() const noexcept { return eps_; }
  /// Estimated [y, y', y'', y'''] of the last step.
  const Vec4& output_derivatives() const noexcept { return eta_; }
  /// Disturbance-equivalent torque of the lumped term, -theta_hat4 sigma^ [N m].
  double disturbance_estimate() const noexcept { return -theta_hat_(3) * eps_(4); }
  /// Canonical state z (canonical.hpp) implied by the estimated derivatives and parameters c.
  Vec4 estimate(const CanonicalParams& c) const noexcept {
    const double s = std::sin(eta_(0)), co = std::cos(eta_(0));
    return Vec4(eta_(0), eta_(1), eta_(2) + c.a1 * eta_(0) + c.a2 * s,
                eta_(3) + c.a1 * eta_(1) + c.a2 * co * eta_(1));
  }
  /// The feedback model theta_c (centre of the theta box).
  const Vec4& feedback_model() const noexcept { return theta_fb_; }
  /// Least-squares covariance P.
  const Mat4& covariance() const noexcept { return p_; }
  const ControllerConfig& config() const noexcept { return config_; }

 private:
  ControllerConfig config_{};
  Mat5 ophi_ = Mat5::Identity();
  Vec5 og0l_ = Vec5::Zero(), og1l_ = Vec5::Zero(), og0e4_ = Vec5::Zero();
  Mat4 fphi_ = Mat4::Identity();
  Vec4 fg0_ = Vec4::Zero(), fg1_ = Vec4::Zero();
  Vec4 fc_ = Vec4::Zero();
  Vec4 kfb_ = Vec4::Zero();
  Mat4 p0_ = Mat4::Zero();
  double lam4_ = 0.0;
  double drift_ = 0.0;
  double half_dt_ = 0.0;
  double p_trace_max_ = 0.0;
  Vec5 eps_ = Vec5::Zero();   // [e, e', e'', e''', sigma] estimate
  Vec4 eta_ = Vec4::Zero();   // [y, y', y'', y'''] estimate
  Mat43 fx_ = Mat43::Zero();  // F[y], F[sin y], F[u] and their derivatives
  Mat4 p_ = Mat4::Zero();
  Vec4 theta_hat_ = Vec4::Zero();
  Vec4 theta_fb_ = Vec4::Zero();
  double y_prev_ = 0.0, s_prev_ = 0.0, u_prev_ = 0.0, e_prev_ = 0.0, w_prev_ = 0.0;
  std::int64_t k_ = 0;       // samples since reset
  std::int64_t k_hold_ = 0;  // samples without estimator updates after reset
  std::int32_t flags_ = 0;
  bool first_ = true;
};

}  // namespace flexjoint
