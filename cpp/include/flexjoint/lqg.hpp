// flexjoint: the known-model baseline (controller kind "lqg"): flatness
// feedforward, a steady-state Kalman filter with a motor-side disturbance
// state, pole-placement state feedback on the tracking error, torque limit with
// anti-windup and a saturation supervisor. Reads y = q1 only; the controller
// knows the nominal I, J, K, Mgl (the configuration's plant section).
//
// Model, x = [q1, q1', q2, q2'], d the motor-side disturbance torque:
//   I q1'' + Mgl sin q1 + K (q1 - q2) = 0,   J q2'' + K (q2 - q1) + d = u.
//
// 1. Flatness feedforward. The plant is flat in q1: with y = q1,
//      q2   = y + (I y'' + Mgl sin y) / K
//      q2'  = y' + (I y''' + Mgl cos y y') / K
//      q2'' = y'' + (I y'''' + Mgl (cos y y'' - sin y y'^2)) / K
//      u    = J q2'' + I y'' + Mgl sin y
//    x_d(t) = [y_d, y_d', q2(y_d), q2'(y_d)] at the sample time t_k, and
//    u_ff = u(y_d, ..., y_d'''') at t_k + dt/2: the torque is held over
//    [t_k, t_k + dt) (ZOH), whose mean is the mid-sample value to O(dt^2).
//    The controller is given y_d^(m)(t_k), m = 0..4, only; the mid-sample
//    values are their Taylor series, y_d^(j)(t_k + h) = sum_{m=j..4}
//    y_d^(m)(t_k) h^(m-j)/(m-j)!, h = dt/2 (the y_d'''' term, weighted I J/K,
//    is first order: 1e-5 N m for sin t at 1 kHz).
//
// 2. Discrete model. Linearized about q1 = 0 with the gravity residue
//    g(q1) = sin q1 - q1 kept as an input, xi = [x, d], d' = 0:
//      xi' = Ae xi + Be u + Ee g,  Ae = [[0, 1, 0, 0, 0],
//                                        [-(K + Mgl)/I, 0, K/I, 0, 0],
//                                        [0, 0, 0, 1, 0],
//                                        [K/J, 0, -K/J, 0, -1/J],
//                                        [0, 0, 0, 0, 0]],
//      Be = [0, 0, 0, 1/J, 0]^T,  Ee = [0, -Mgl/I, 0, 0, 0]^T.
//    With u and g held over the sample (exact ZOH of the linear part, from one
//    7x7 matrix exponential): xi_{k+1} = Phi xi_k + Gu u_k + Gg g_k, and the
//    nonlinear prediction evaluates g at the mid-sample angle q1 + q1' dt/2.
//
// 3. Steady-state Kalman filter (filter form), y_k = q1(t_k) + v_k:
//      predict  xi-_k = Phi xi+_{k-1} + Gu u_{k-1} + Gg g(q1+ + q1+' dt/2)
//      correct  xi+_k = xi-_k + L (y_k - xi-_k(0)),  L = P C^T / (C P C^T + r)
//    P the stabilizing solution of the filter DARE
//      P = Phi P Phi^T - Phi P C^T (C P C^T + r)^-1 C P Phi^T + Q,
//    C = e1^T, r = 1, Q = q e5 e5^T (a random walk on d). The weight sets the
//    observer bandwidth w_o: for the continuous model (w -> d -> y has
//    relative degree 5 and gain b0 = K/(I J)) the filter poles tend to a
//    Butterworth pattern of radius (q_c b0^2 / r_c)^(1/10); with the sampled
//    densities r_c = r dt, q_c = q / dt this gives q = dt^2 w_o^10 / b0^2.
//    u_{k-1} is the applied (clamped) torque: the filter never winds up.
//
// 4. State feedback on the tracking error e = xi+_k(0..3) - x_d(t_k):
//      u_k = u_ff + d_hat - F e,
//    F places the four poles of Phi4 - Gu4 F (Phi4, Gu4: the plant block) at
//    z = exp(s dt), s on the Butterworth circle of radius w (the bandwidth):
//    s = w exp(i (pi/2 + (2m - 1) pi/8)), m = 1..4. Computed in the delta form
//    (A = (Phi4 - I)/dt, B = Gu4/dt, poles (z - 1)/dt: well conditioned as
//    dt -> 0) by Ackermann's formula F = e4^T [B, AB, A^2 B, A^3 B]^-1 p(A).
//    (An output-weighted LQR was tried first: near the plant's 9.1 rad/s
//    resonance it leaves that mode with damping 0.05, a slow ringing start.)
//    The Kalman filter (3) and the feedback give an LQG-type controller; the
//    DARE is solved in configure by the structured doubling algorithm
//    (fixed-size matrices, no heap).
//
// 5. Torque limit and saturation supervisor. u is clamped to +-torque_limit
//    (the filter sees the clamped torque). A feedback designed for bandwidth w
//    asks for ~w^4 / b0 N m per rad of error, so a large error (start-up from
//    an unknown x(0), a payload hit) saturates it, and a saturated
//    high-gain loop of a fourth-order chain can lose the link. Deeper ladders
//    (down to w/11) were measured worse: the weak rungs let the link swing
//    away while the filter's disturbance estimate recovers, so three rungs
//    (w, w/sqrt 2, w/2) it is. The supervisor
//    holds a ladder of feedback gains for w_j = w 2^(-j/2), j = 0..kRungs-1. Each
//    sample it uses the current rung j; if that command exceeds the limit it
//    descends at once to the first rung whose command fits (or the last), and
//    it climbs one rung when the command of rung j-1 has stayed within
//    kClimbFraction of the limit for ceil(1 / (w_j dt)) samples (one time
//    constant of the current rung). Without a torque limit it stays at rung 0.
//
// 6. Scalar (LqgT<Scalar>; Lqg = LqgT<double>; float for single-precision FPUs).
//    configure's numerics (the 7x7 expm, the DARE, the Ackermann ladder) run in
//    double for every Scalar and are rounded once; the step (predict, correct,
//    feedforward, feedback, supervisor, clamp) runs in Scalar. A steady-state
//    gain has no covariance to update, so float is enough but for Phi = I +
//    O(w dt): in float its diagonal keeps few bits of Phi - I and every product
//    Phi_ii xi_i rounds at the scale of xi. The float build (kDeltaForm) stores
//    Phi - I (exact in double) and predicts xi- = xi + ((Phi - I) xi + Gu u + Gg g):
//    the increment in float, one rounding at the scale of xi; it keeps I, J, K,
//    Mgl rounded once too (kModelCopy: no double in the step). The double build
//    keeps Phi xi (bit-identical to the double-only class). Measured, 20 s
//    (cpp/tests/test_float_scalar.cpp): the float law on the double loop's
//    readings is within 2.6e-3 N m of the double law (configs/lqg.toml) and
//    4.6e-4 N m (I = 0.8, J = 0.4, Mgl = 8, K = 400; with Phi in float: 0.011 and
//    0.009); in its own loop e stays within 2.8e-5 / 4.8e-5 rad of the double
//    loop's (u within 0.12 / 0.03 N m: encoder-count flips); at 10 kHz Phi in
//    float doubled the RMS error, the delta form keeps the double's (docs/cortex-m.md).
//
// Sampled-data order at sample k: predict (not at the first sample: the
// filter starts from y_0 at rest, xi = [y0, 0, y0 + Mgl sin(y0)/K, 0, 0]),
// correct with y_k, feedback and supervisor, clamp, remember the applied u.
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>
#include <type_traits>

#include "flexjoint/eigen.hpp"

#include "flexjoint/canonical.hpp"
#include "flexjoint/controller_config.hpp"
#include "flexjoint/flags.hpp"
#include "flexjoint/expm.hpp"
#include "flexjoint/params.hpp"
#include "flexjoint/types.hpp"

namespace flexjoint {

using Vec5 = Eigen::Matrix<double, 5, 1>;
using Mat5 = Eigen::Matrix<double, 5, 5>;

/// Stabilizing solution X of the discrete algebraic Riccati equation
///   X = A^T X A - A^T X B (R + B^T X B)^-1 B^T X A + Q,  single input,
/// by the structured doubling algorithm (quadratic convergence):
///   W = I + G H, A' = A W^-1 A, G' = G + A W^-1 G A^T, H' = H + A^T H W^-1 A,
/// from A, G = B B^T / R, H = Q; H converges to X. No heap (fixed sizes).
/// Returns false if it does not converge or leaves the finite range.
template <int N>
bool solve_dare_sda(const Eigen::Matrix<double, N, N>& a, const Eigen::Matrix<double, N, 1>& b,
                    const Eigen::Matrix<double, N, N>& q, double r, Eigen::Matrix<double, N, N>* x) noexcept {
  using M = Eigen::Matrix<double, N, N>;
  M ak = a;
  M g = b * b.transpose() / r;
  M h = q;
  const M eye = M::Identity();
  for (int it = 0; it < 100; ++it) {
    const Eigen::PartialPivLU<M> w(eye + g * h);
    const M w_a = w.solve(ak);         // W^-1 A
    const M w_g = w.solve(g);          // W^-1 G
    const M h_next = h + ak.transpose() * h * w_a;
    const M g_next = g + ak * w_g * ak.transpose();
    const M a_next = ak * w_a;
    if (!h_next.allFinite() || !g_next.allFinite() || !a_next.allFinite()) return false;
    const double change = (h_next - h).cwiseAbs().maxCoeff();
    const double scale = h_next.cwiseAbs().maxCoeff();
    h = 0.5 * (h_next + h_next.transpose());
    g = 0.5 * (g_next + g_next.transpose());
    ak = a_next;
    if (change <= 1e-13 * scale) {
      *x = h;
      return true;
    }
  }
  return false;
}

template <typename Scalar>
class LqgT {
 public:
  using S = Scalar;
  using Vec4S = Eigen::Matrix<S, 4, 1>;
  using Vec5S = Eigen::Matrix<S, 5, 1>;
  using Mat5S = Eigen::Matrix<S, 5, 5>;
  /// The prediction in the delta form (6. at the top of the file): every scalar but double.
  static constexpr bool kDeltaForm = !std::is_same_v<S, double>;
  /// The step's I, J, K, Mgl: every scalar but double keeps them rounded once (no double in the
  /// step); the double build reads the model itself (its exported data unchanged).
  static constexpr bool kModelCopy = !std::is_same_v<S, double>;
  /// Rungs of the supervisor's gain ladder (bandwidths w 2^(-j/2)).
  static constexpr int kRungs = 3;
  /// The supervisor climbs when the next rung's command stays within this fraction of the limit.
  static constexpr double kClimbFraction = 0.8;
  /// ... for kDwellTimeConstants / w_j seconds.
  static constexpr double kDwellTimeConstants = 1.0;
  static constexpr double kPi = 3.141592653589793;
  /// Bits of flags().
  enum : std::int32_t { kFlagSaturated = flag::saturated, kFlagReducedBandwidth = flag::reduced_bandwidth };
  /// Offsets of the flat state of get_state / set_state.
  enum : int {
    kOffXi = 0,      ///< 5: [q1, q1', q2, q2', d] estimate
    kOffUPrev = 5,
    kOffRung = 6,    ///< supervisor rung, < kRungs
    kOffCalm = 7,    ///< samples without saturation on this rung
    kOffFirst = 8,   ///< 0 / 1
    kOffFlags = 9,
    kOffError = 10,  ///< 4: x_hat - x_d of the last step
    kStateSize = 14
  };

  /// Validates (kind is ignored), computes the discretization and every gain;
  /// on failure nothing changes. `model` = the nominal plant the controller
  /// knows. May not be called in the loop (matrix exponential, a DARE, three pole placements); no heap.
  Status configure(const ControllerConfig& config, const PlantParams& model, double dt,
                   Diagnostic* diag) noexcept {
    ControllerConfig c = config;
    c.kind = ControllerKind::lqg;
    if (Status s = c.validate(dt, diag); s != Status::ok) return s;
    if (Status s = model.validate(diag); s != Status::ok) return s;
    LqgT next = *this;
    next.model_ = model;
    next.model_s_ = {static_cast<S>(model.link_inertia), static_cast<S>(model.motor_inertia),
                     static_cast<S>(model.stiffness), static_cast<S>(model.gravity_torque)};
    next.dt_ = static_cast<S>(dt);
    next.limit_ = static_cast<S>(c.torque_limit);
    next.bandwidth_ = c.bandwidth;
    next.observer_bandwidth_ = c.observer_bandwidth;
    const double I = model.link_inertia, J = model.motor_inertia, K = model.stiffness, Mgl = model.gravity_torque;
    const double b0 = K / (I * J);

    // Exact ZOH of [Ae Be Ee] over dt.
    Eigen::Matrix<double, 7, 7> m = Eigen::Matrix<double, 7, 7>::Zero();
    m(0, 1) = 1.0;
    m(1, 0) = -(K + Mgl) / I;
    m(1, 2) = K / I;
    m(2, 3) = 1.0;
    m(3, 0) = K / J;
    m(3, 2) = -K / J;
    m(3, 4) = -1.0 / J;
    m(3, 5) = 1.0 / J;   // Be
    m(1, 6) = -Mgl / I;  // Ee
    const Eigen::Matrix<double, 7, 7> e = expm(Eigen::Matrix<double, 7, 7>(m * dt));  // expm.hpp: heap-free
    const Mat5 phi = e.block<5, 5>(0, 0);
    const Vec5 gu = e.block<5, 1>(0, 5), gg = e.block<5, 1>(0, 6);
    if (!phi.allFinite() || !gu.allFinite() || !gg.allFinite())
      return fail(diag, Status::internal, "lqg: the discretization is not finite for dt = %g s", dt);

    // Kalman gain (dual DARE on Phi^T, C^T).
    Mat5 q = Mat5::Zero();
    q(4, 4) = dt * dt * std::pow(c.observer_bandwidth, 10) / (b0 * b0);
    Vec5 ct = Vec5::Zero();
    ct(0) = 1.0;
    Mat5 p;
    if (!solve_dare_sda<5>(phi.transpose(), ct, q, 1.0, &p))
      return fail(diag, Status::internal,
                  "lqg: the Kalman filter Riccati equation has no solution for controller.observer_bandwidth = "
                  "%g rad/s (dt = %g s)",
                  c.observer_bandwidth, dt);
    const Vec5 kalman = p.col(0) / (p(0, 0) + 1.0);

    // Pole-placement ladder on the 4 plant states (delta form, see top of file).
    const Mat4 a_delta = (phi.block<4, 4>(0, 0) - Mat4::Identity()) / dt;
    const Vec4 b_delta = gu.head<4>() / dt;
    Mat4 ctrb;
    ctrb.col(0) = b_delta;
    for (int i = 1; i < 4; ++i) ctrb.col(i) = a_delta * ctrb.col(i - 1);
    const Eigen::PartialPivLU<Mat4> ctrb_lu(ctrb);
    for (int j = 0; j < kRungs; ++j) {
      const double w = c.bandwidth * std::pow(2.0, -0.5 * j);
      // Butterworth n = 4: s = w exp(i (pi/2 + (2m - 1) pi/8)), m = 1, 2 (and conjugates);
      // delta poles (e^{s dt} - 1)/dt; p(l) = (l^2 + p1 l + p0)(l^2 + q1 l + q0).
      double coef[2][2];
      for (int pair = 0; pair < 2; ++pair) {
        const double ang = 0.5 * kPi + (2.0 * (pair + 1) - 1.0) * kPi / 8.0;
        const double re = w * std::cos(ang) * dt, im = w * std::sin(ang) * dt;
        const double mag = std::exp(re);
        const double lre = (mag * std::cos(im) - 1.0) / dt, lim = mag * std::sin(im) / dt;
        coef[pair][0] = lre * lre + lim * lim;  // constant term
        coef[pair][1] = -2.0 * lre;            // linear term
      }
      const Mat4 eye = Mat4::Identity();
      const Mat4 pa = (a_delta * a_delta + coef[0][1] * a_delta + coef[0][0] * eye) *
                      (a_delta * a_delta + coef[1][1] * a_delta + coef[1][0] * eye);
      // F = e4^T ctrb^-1 p(A):  F^T = p(A)^T ctrb^-T e4.
      const Vec4 row = ctrb_lu.transpose().solve(Vec4(0.0, 0.0, 0.0, 1.0));
      const Vec4 f = pa.transpose() * row;
      if (!f.allFinite())
        return fail(diag, Status::internal, "lqg: pole placement failed for bandwidth %g rad/s (dt = %g s)", w, dt);
      next.feedback_[j] = f.cast<S>();
      next.dwell_[j] = static_cast<std::int32_t>(std::ceil(kDwellTimeConstants / (w * dt)));
    }
    // Rounded once to the loop's scalar (no-ops for double).
    if constexpr (kDeltaForm) {
      next.phi_ = Mat5(phi - Mat5::Identity()).cast<S>();  // exact in double (Sterbenz: diag(Phi) near 1)
    } else {
      next.phi_ = phi.cast<S>();
    }
    next.gu_ = gu.cast<S>();
    next.gg_ = gg.cast<S>();
    next.kalman_ = kalman.cast<S>();
    *this = next;
    reset();
    return Status::ok;
  }

  /// The filter starts at the next sample (from that y, at rest). Real-time safe.
  void reset() noexcept {
    first_ = true;
    rung_ = 0;
    calm_ = 0;
    xi_.setZero();
    err_.setZero();
    u_prev_ = S(0);
    flags_ = 0;
  }

  /// u_k from y_k and yd[0..4] = y_d derivatives at t_k. Clamped to the
  /// torque limit. Real-time safe.
  Status step(S y, const S* yd, S* u) noexcept {
    const S h = S(0.5) * dt_;
    const S h2 = h * h / S(2), h3 = h * h * h / S(6), h4 = h * h * h * h / S(24);
    const S yd_half[5] = {yd[0] + h * yd[1] + h2 * yd[2] + h3 * yd[3] + h4 * yd[4],
                               yd[1] + h * yd[2] + h2 * yd[3] + h3 * yd[4], yd[2] + h * yd[3] + h2 * yd[4],
                               yd[3] + h * yd[4], yd[4]};
    return step(y, yd, yd_half, u);
  }

  /// The same with the mid-sample reference yd_half[0..4] = y_d^(m)(t_k + dt/2)
  /// given by the caller. Real-time safe.
  Status step(S y, const S* yd, const S* yd_half, S* u) noexcept {
    const ModelS m = step_model();
    const S I = m.i, J = m.j, K = m.k, Mgl = m.mgl;
    if (first_) {
      xi_ << y, S(0), y + Mgl * std::sin(y) / K, S(0), S(0);
    } else {
      const Vec5S pred = predict();
      xi_ = pred + kalman_ * (y - pred(0));
    }
    // Reference state at t_k and the flat feedforward at t_k + dt/2.
    const S s0 = std::sin(yd[0]), c0 = std::cos(yd[0]);
    Vec4S xd;
    xd << yd[0], yd[1], yd[0] + (I * yd[2] + Mgl * s0) / K, yd[1] + (I * yd[3] + Mgl * c0 * yd[1]) / K;
    const S sh = std::sin(yd_half[0]), ch = std::cos(yd_half[0]);
    const S q2dd = yd_half[2] + (I * yd_half[4] + Mgl * (ch * yd_half[2] - sh * yd_half[1] * yd_half[1])) / K;
    const S u_ff = J * q2dd + I * yd_half[2] + Mgl * sh;
    const Vec4S err = xi_.template head<4>() - xd;
    err_ = err;
    const S base = u_ff + xi_(4);

    // Supervisor (see top of file).
    S out = base - feedback_[rung_].dot(err);
    if (std::isfinite(limit_)) {
      while (std::abs(out) > limit_ && rung_ < kRungs - 1) {
        ++rung_;
        calm_ = 0;
        out = base - feedback_[rung_].dot(err);
      }
      if (rung_ > 0) {
        const S up = base - feedback_[rung_ - 1].dot(err);
        calm_ = std::abs(up) <= S(kClimbFraction) * limit_ ? calm_ + 1 : 0;
        if (calm_ >= dwell_[rung_]) {
          --rung_;
          calm_ = 0;
          out = up;
        }
      }
    }
    first_ = false;
    if (!std::isfinite(out)) {
      *u = S(0);
      return Status::controller_fault;
    }
    flags_ = rung_ > 0 ? std::int32_t{kFlagReducedBandwidth} : std::int32_t{0};  // int32_t is long on arm-none-eabi
    if (out > limit_ || out < -limit_) {
      out = out > limit_ ? limit_ : -limit_;
      flags_ |= kFlagSaturated;
    }
    u_prev_ = out;
    *u = out;
    return Status::ok;
  }

  /// A sample without a usable reading: the filter predicts over the period
  /// with the held torque and skips the correction (nothing else changes).
  /// Real-time safe.
  void hold() noexcept {
    if (!first_) xi_ = predict();
  }

  /// hold() for the controller component: predict with the torque held over
  /// the period that ended, then take `u_next` as the torque of the next one.
  void hold(S u_next) noexcept {
    if (first_) return;
    xi_ = predict();
    u_prev_ = u_next;
  }

  /// After a long measurement gap: the filter restarts from the next reading
  /// at rest, as at the first sample (the supervisor keeps its rung). Real-time safe.
  void restart() noexcept { first_ = true; }

  /// The changing state as kStateSize doubles (set_state(get_state()) continues bit-identically).
  void get_state(double* v) const noexcept {
    for (int i = 0; i < 5; ++i) v[kOffXi + i] = static_cast<double>(xi_(i));
    v[kOffUPrev] = static_cast<double>(u_prev_);
    v[kOffRung] = rung_;
    v[kOffCalm] = calm_;
    v[kOffFirst] = first_ ? 1.0 : 0.0;
    v[kOffFlags] = flags_;
    for (int i = 0; i < 4; ++i) v[kOffError + i] = static_cast<double>(err_(i));
  }
  void set_state(const double* v) noexcept {
    for (int i = 0; i < 5; ++i) xi_(i) = static_cast<S>(v[kOffXi + i]);
    u_prev_ = static_cast<S>(v[kOffUPrev]);
    rung_ = static_cast<int>(v[kOffRung]);
    calm_ = static_cast<std::int32_t>(v[kOffCalm]);
    first_ = v[kOffFirst] != 0.0;
    flags_ = static_cast<std::int32_t>(v[kOffFlags]);
    for (int i = 0; i < 4; ++i) err_(i) = static_cast<S>(v[kOffError + i]);
  }
  /// The counters and booleans of a flat state are in range.
  static bool state_valid(const double* v) noexcept {
    const double rung = v[kOffRung], calm = v[kOffCalm], first = v[kOffFirst], flags = v[kOffFlags];
    const bool rung_ok = rung >= 0.0 && rung < kRungs && rung == std::floor(rung);
    const bool calm_ok = calm >= 0.0 && calm <= 2147483647.0 && calm == std::floor(calm);
    const bool first_ok = first == 0.0 || first == 1.0;
    const bool flags_ok = flags == 0.0 || flags == kFlagSaturated || flags == kFlagReducedBandwidth ||
                          flags == (kFlagSaturated | kFlagReducedBandwidth);
    return rung_ok && calm_ok && first_ok && flags_ok;
  }

  /// Tracking error x_hat - x_d of the last step.
  /// Every member configure() sets, for export.hpp (the state is reset()'s).
  template <class V>
  void visit_data(V& v) noexcept {
    v(model_), v(dt_), v(limit_), v(bandwidth_), v(observer_bandwidth_), v(phi_), v(gu_), v(gg_), v(kalman_);
    v(feedback_), v(dwell_);
    if constexpr (kModelCopy) v(model_s_.i), v(model_s_.j), v(model_s_.k), v(model_s_.mgl);
  }

  const Vec4S& tracking_error() const noexcept { return err_; }
  /// [q1, q1', q2, q2'] estimate after the last correction.
  Vec4S state_estimate() const noexcept { return xi_.template head<4>(); }
  /// Estimated motor-side disturbance torque [N m].
  S disturbance_estimate() const noexcept { return xi_(4); }
  std::int32_t flags() const noexcept { return flags_; }
  /// Supervisor rung in use (0: the configured bandwidth).
  int rung() const noexcept { return rung_; }
  const PlantParams& model() const noexcept { return model_; }
  /// Phi as the prediction uses it (kDeltaForm: I + the stored Phi - I).
  Mat5S phi() const noexcept {
    if constexpr (kDeltaForm) return phi_ + Mat5S::Identity();
    return phi_;
  }
  const Vec5S& input_gain() const noexcept { return gu_; }
  const Vec5S& gravity_gain() const noexcept { return gg_; }
  const Vec5S& kalman_gain() const noexcept { return kalman_; }
  /// Feedback gain of rung j (0 = the configured bandwidth).
  const Vec4S& feedback_gain(int j = 0) const noexcept { return feedback_[j < 0 ? 0 : (j >= kRungs ? kRungs - 1 : j)]; }

 private:
  struct ModelS {
    S i, j, k, mgl;
  };
  ModelS step_model() const noexcept {
    if constexpr (kModelCopy) {
      return model_s_;
    } else {
      return {model_.link_inertia, model_.motor_inertia, model_.stiffness, model_.gravity_torque};
    }
  }

  Vec5S predict() const noexcept {
    const S qm = xi_(0) + S(0.5) * dt_ * xi_(1);
    const S g = std::sin(qm) - qm;
    Vec5S pred;
    pred.noalias() = phi_ * xi_;
    pred += gu_ * u_prev_ + gg_ * g;
    if constexpr (kDeltaForm) pred += xi_;  // phi_ = Phi - I: the increment first, then the state
    return pred;
  }

  PlantParams model_{};
  ModelS model_s_{S(1), S(1), S(40), S(5)};  // kModelCopy: model_ rounded to S (PlantParams{}'s until configured)
  S dt_ = S(1e-3);
  S limit_ = std::numeric_limits<S>::infinity();
  double bandwidth_ = 0.0, observer_bandwidth_ = 0.0;
  Mat5S phi_ = kDeltaForm ? Mat5S(Mat5S::Zero()) : Mat5S(Mat5S::Identity());  // Phi, or Phi - I (kDeltaForm)
  Vec5S gu_ = Vec5S::Zero();
  Vec5S gg_ = Vec5S::Zero();
  Vec5S kalman_ = Vec5S::Zero();
  Vec4S feedback_[kRungs] = {Vec4S::Zero(), Vec4S::Zero(), Vec4S::Zero()};
  std::int32_t dwell_[kRungs] = {1, 1, 1};
  Vec5S xi_ = Vec5S::Zero();
  Vec4S err_ = Vec4S::Zero();
  S u_prev_ = S(0);
  int rung_ = 0;
  std::int32_t calm_ = 0;
  std::int32_t flags_ = 0;
  bool first_ = true;
};

using Lqg = LqgT<double>;

}  // namespace flexjoint
