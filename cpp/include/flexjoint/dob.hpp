// flexjoint: disturbance-observer output feedback with an adaptive feedforward
// (controller kind "dob"), for joints whose lowest resonance over the
// uncertainty box lies well above the bandwidth the tracking needs (stiff
// joints): the joint is controlled as a rigid body in physical coordinates, its
// elastic mode left near where it is and given a little damping. Reads the link
// angle q1 (or the motor angle q2) and y_d..y_d''''. NumPy reference:
// python/tests/verification/dob.py (agrees to ~1e-9).
//
// Model (eq. 1), the nominal one of the plant section, d a motor-side lumped
// disturbance (everything the model does not explain), x = [q1, q1', q2, q2']:
//   I q1'' + Mgl sin q1 + K (q1 - q2) = 0,   J q2'' + K (q2 - q1) + d = u.
//
// 1. Discrete model. Linearized at q1 = 0, the gravity residue
//    g(q1) = sin q1 - q1 a known input (as lqg.hpp), xi = [x, d], d' = 0 (a random
//    walk), exact ZOH over dt of
//      xi' = Ae xi + Be u + Ee g,
//      Ae = [[0, 1, 0, 0, 0], [-(K + Mgl)/I, 0, K/I, 0, 0], [0, 0, 0, 1, 0],
//            [K/J, 0, -K/J, 0, -1/J], [0, 0, 0, 0, 0]],  Be = e4 / J,  Ee = -e2 Mgl / I,
//    from one 7x7 matrix exponential (expm.hpp): xi_{k+1} = Phi xi_k + Gu u_k + Gg g_k,
//    g evaluated at the mid-sample angle q1 + q1' dt / 2.
// 2. Observer (predictor-corrector, poles placed, not a Kalman gain from a noise
//    ratio: that makes the disturbance estimate far too slow on stiff plants):
//      predict  xi-_k = Phi xi+_{k-1} + Gu (u_{k-1} - du_{k-1}) + Gg g(...)
//      correct  xi+_k = xi-_k + L (y_k - C xi-_k),   C = e1^T (link) or e3^T (motor),
//    eig((I - L C) Phi) = exp(s dt) for s: a Butterworth-3 pattern of radius w_o (the
//    rigid pair and d) and the elastic pair at w_eo = max(w_r, 1.5 w_o) with damping
//    zeta_o, w_r = sqrt(K (1/I + 1/J)) the nominal resonance. L = Phi^-1 Lp, Lp placing
//    Phi - Lp C (Ackermann on the delta form A = (Phi - I)/dt, time and states scaled
//    by w_r, so that it stays conditioned as dt -> 0). u_{k-1} is the applied
//    (clamped) torque: the observer never winds up.
// 3. Reference state and feedforward, by flatness of the nominal model:
//      q2(y) = y + (I y'' + Mgl sin y)/K,   q2'(y) = y' + (I y''' + Mgl cos y y')/K,
//      x_d = [y_d, y_d', q2(y_d), q2'(y_d)] at t_k,
//      u_ff(theta) = theta . phi_ff,  phi_ff = [y'', (sin y)'', sin y, y'''', q2', tanh(q2'/v_c)]
//    along y_d at t_k + dt/2 (the mean of the held torque; a Taylor shift of y_d^(0..4)),
//    theta = [I + J, Mgl J/K, Mgl, I J/K, b, Fc] (estimator.hpp); u_ff(theta_nom) is the
//    flat inverse dynamics J q2'' + I y'' + Mgl sin y of the nominal model.
// 4. Adaptive feedforward. theta_a = theta_nom + G (theta_hat - theta_nom), theta_hat
//    from the estimator (estimator.hpp, friction regressors on, the motor velocity its
//    observer's q2', link sensing only), G = diag(g_i), each g_i moving toward 1 while
//    r_i <= identified_threshold and toward 0 otherwise at the rate 1 / kGateTime (the
//    estimator's information measure: no model from a window that did not excite it).
//    The difference
//      du = u_ff(theta_a) - u_ff(theta_nom)
//    is fed to the observer as a KNOWN input (it propagates with u - du): d_hat
//    estimates only what the adapted model does not explain, and the feedback loop
//    from y to u is exactly the non-adaptive LTI loop (du is an exogenous signal:
//    stability does not depend on the estimate).
// 5. Control, torque limit:
//      u_k = clamp(u_ff(theta_a) + d_hat - F (x_hat - x_d), +-torque_limit),
//    eig(Phi4 - Gu4 F) = exp(s dt) for s: the Butterworth-2 pair of radius w_c and the
//    elastic pair at w_ec = max(w_r, 1.5 w_c) with damping zeta_c (Ackermann, delta form,
//    scaled). Saturation: the observer gets the applied torque (anti-windup); the
//    reference state the feedback sees is limited (kErrorLimit) so that an infeasible
//    command saturates and recovers instead of winding the loop up.
// 6. Sensor. Link (q1): C = e1, the estimator runs. Motor (q2): C = e3, no adaptation
//    (the estimator's regression is on the link angle; theta_a = theta_nom).
// 7. Gain rule (a key of 0): w_o = w_rmin / 3, w_c = ..., see rule_gains().
//
// Sampled order at t_k: predict and correct with y_k; estimator; gates; feedforward and
// reference state; u_k, clamped; remember the applied torque and du_k. The first sample
// starts the observer at rest at y_0. step() is noexcept, O(1), no heap.
//
// Measured (issue 21 targets: max |e| during moves <= 0.01 rad, residual from 0.5 s after
// arrival <= 1e-3 rad, u HF RMS at rest <= 0.5 % of the limit, theta on a bound <= 5 %).
// `python -m tools.eval_dob --harness BUILD/cpp/tests/dob_eval` (the Controller component
// against the independent plant of cpp/tests/joint_rig.hpp; moves 0 -> 1 -> 0 -> 1 -> 0 rad
// at the fastest degree-9 profile for 50 % of the limit, 1 ms torque lag, 2 samples delay,
// 65536 counts/rev, noise 1e-4 rad; the gain rule of 7.; worst of the 16 corners of +-30 %,
// idle starts 0 / 3 / 10 / 60 s; "first" = the first move, "later" = the adapted ones):
//   plant      friction  first move  later moves  residual        u HF [N m]   theta on a bound
//   K = 400    off       0.097-0.147 0.028-0.082  0.066-0.090     0.021-0.025  19-96 %
//   K = 400    on        0.109-0.153 0.071-0.140  0.055-0.062     0.075-0.142  85-98 %
//   K = 4000   off       0.010-0.012 0.0055-0.0056 3.4e-4-1.1e-3  0.092-0.104  19-98 %
//   K = 4000   on        0.0099-0.011 0.0051-0.0098 1.1e-3-1.6e-3 0.073-0.083  93-98 %
//   horizontal off       0.189       0.039-0.191  0.113-0.121     0.0066-0.0072 99.5-99.9 %
//   horizontal on        0.387-0.390 0.126-0.169  0.262-0.270     0.0069-0.0070 90-97 % (656-688 saturated)
//   sine class with friction, max |e| after 3 s: K = 400 0.048, K = 4000 0.0050, horizontal 0.084.
// Nominal plant (idle 3 s, no friction): K = 400 0.0084 rad / residual 3.0e-3 / u HF 0.0036;
// K = 4000 0.0046 / 1.1e-4 / 0.077; horizontal 0.0152 / 3.2e-3 / 0.0002. No lost link, fault
// or non-finite value anywhere. Targets MET: u HF on K = 400 and the horizontal joint, K = 4000
// nominal; NOT met: max |e| and the residual at the corners of K = 400 and the horizontal joint
// (the 30 % feedforward error before the estimate is in; 5x smaller on the later moves), K = 4000
// at the limit (0.010-0.012 rad, u HF 0.09-0.10 N m against 0.1), theta on a bound (the
// viscous estimate runs to its lower bound -0.05 on friction-free plants: the lag and delay read
// as negative damping; at the corners the truth itself is on the box).
//
// Scalar: the loop's type (double; float for a Cortex-M4F build). configure computes
// everything in double and rounds it once.
#pragma once

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdint>
#include <limits>

#include "flexjoint/eigen.hpp"

#include "flexjoint/controller_config.hpp"
#include "flexjoint/estimator.hpp"
#include "flexjoint/expm.hpp"
#include "flexjoint/params.hpp"
#include "flexjoint/types.hpp"

namespace flexjoint {

/// The four gains of dob.hpp 2. and 5. after the rule (7.) filled the zeros.
struct DobGains {
  double bandwidth = 0.0, observer_bandwidth = 0.0, damping = 0.0, observer_damping = 0.0;
  double resonance = 0.0;      ///< w_r nominal [rad/s]
  double resonance_min = 0.0;  ///< lowest resonance over the theta box [rad/s]
  /// The members, for export.hpp.
  template <class V>
  void visit_data(V& v) noexcept {
    v(bandwidth), v(observer_bandwidth), v(damping), v(observer_damping), v(resonance), v(resonance_min);
  }
};

template <typename Scalar>
class DobT {
 public:
  using S = Scalar;
  using Vec4S = Eigen::Matrix<S, 4, 1>;
  using Vec5S = Eigen::Matrix<S, 5, 1>;
  using Mat5S = Eigen::Matrix<S, 5, 5>;
  using Vec6S = Eigen::Matrix<S, 6, 1>;
  using Est = EstimatorT<S, 6>;
  static constexpr double kPi = 3.141592653589793;
  /// Rate of the adaptation gates (4.) [s].
  static constexpr double kGateTime = 0.5;
  /// Bits of flags().
  enum : std::int32_t { kFlagSaturated = 1, kFlagProjection = 2 };

  /// Offsets of get_state / set_state.
  enum : int {
    kOffXi = 0,                  ///< 5: [q1, q1', q2, q2', d] after the correction
    kOffUPrev = 5,               ///< applied torque of the last step [N m]
    kOffDuPrev = 6,              ///< du of the last step [N m]
    kOffGate = 7,                ///< 6: g_i (4.)
    kOffError = 13,              ///< 4: x_hat - x_d of the last step (diagnostic)
    kOffFirst = 17,              ///< 1: the next sample starts the observer
    kOffFlags = 18,
    kOffEstimator = 19,          ///< Est::kStateSize
    kStateSize = kOffEstimator + Est::kStateSize
  };

  /// Gains with the rule of 7. for the entries that are 0.
  static DobGains rule_gains(const DobParams& p, const PlantParams& m, const Vec4& theta_min,
                             const Vec4& theta_max) noexcept {
    DobGains g;
    g.resonance = std::sqrt(m.stiffness * (1.0 / m.link_inertia + 1.0 / m.motor_inertia));
    // w_r^2 = K (I + J) / (I J) = theta1 / theta4: the lowest over the box
    const double lo = theta_max(3) > 0.0 ? theta_min(0) / theta_max(3) : 0.0;
    g.resonance_min = lo > 0.0 ? std::sqrt(lo) : g.resonance;
    g.observer_bandwidth = p.observer_bandwidth > 0.0 ? p.observer_bandwidth : g.resonance_min / 3.0;
    g.bandwidth = p.bandwidth > 0.0 ? p.bandwidth : 0.4 * g.resonance_min;
    g.damping = p.damping > 0.0 ? p.damping : 0.2;
    g.observer_damping = p.observer_damping > 0.0 ? p.observer_damping : 0.2;
    return g;
  }

  /// Validates (kind is ignored), discretizes, places the poles; on failure nothing
  /// changes. `model` = the nominal plant. Not real-time (matrix exponentials); no heap.
  Status configure(const ControllerConfig& config, const PlantParams& model, double dt, Diagnostic* diag) noexcept {
    ControllerConfig c = config;
    c.kind = ControllerKind::dob;
    if (Status s = c.validate(dt, diag); s != Status::ok) return s;
    if (Status s = model.validate(diag); s != Status::ok) return s;
    DobT next = *this;
    const DobParams& a = c.dob;
    const double I = model.link_inertia, J = model.motor_inertia, K = model.stiffness, Mgl = model.gravity_torque;
    const DobGains g = rule_gains(a, model, c.theta_min, c.theta_max);
    const double nyquist = kPi / dt;
    if (g.bandwidth > nyquist || g.observer_bandwidth > nyquist)
      return fail(diag, Status::out_of_range,
                  "controller.dob: the gain rule gives bandwidths (%g, %g rad/s) above the Nyquist rate pi/dt = %g "
                  "rad/s: the joint's resonance is too fast for dt = %g s",
                  g.bandwidth, g.observer_bandwidth, nyquist, dt);

    // 1. exact ZOH of [Ae Be Ee]
    Eigen::Matrix<double, 7, 7> m = Eigen::Matrix<double, 7, 7>::Zero();
    m(0, 1) = 1.0;
    m(1, 0) = -(K + Mgl) / I;
    m(1, 2) = K / I;
    m(2, 3) = 1.0;
    m(3, 0) = K / J;
    m(3, 2) = -K / J;
    m(3, 4) = -1.0 / J;
    m(3, 5) = 1.0 / J;
    m(1, 6) = -Mgl / I;
    const Eigen::Matrix<double, 7, 7> e = expm(Eigen::Matrix<double, 7, 7>(m * dt));
    const Mat5 phi = e.block<5, 5>(0, 0);
    const Vec5 gu = e.block<5, 1>(0, 5), gg = e.block<5, 1>(0, 6);
    if (!phi.allFinite() || !gu.allFinite() || !gg.allFinite())
      return fail(diag, Status::internal, "dob: the discretization is not finite for dt = %g s", dt);

    // 5. feedback on the 4 plant states, 2. observer gain
    const double ws = g.resonance;  // time scale of the placement
    const double wec = std::max(g.resonance, 1.5 * g.bandwidth);
    const double weo = std::max(g.resonance, 1.5 * g.observer_bandwidth);
    std::complex<double> sc[4], so[5];
    butterworth(g.bandwidth, 2, sc);
    elastic(wec, g.damping, sc + 2);
    butterworth(g.observer_bandwidth, 3, so);
    elastic(weo, g.observer_damping, so + 3);
    Vec4 f;
    Vec5 lp;
    if (!place_feedback(phi, gu, sc, dt, ws, J, &f))
      return fail(diag, Status::internal, "dob: pole placement of the feedback failed (w_c = %g rad/s, dt = %g s)",
                  g.bandwidth, dt);
    const int sensor_index = a.sensor == DobSensor::motor ? 2 : 0;
    if (!place_observer(phi, sensor_index, so, dt, ws, J, &lp))
      return fail(diag, Status::internal, "dob: pole placement of the observer failed (w_o = %g rad/s, dt = %g s)",
                  g.observer_bandwidth, dt);
    const Vec5 l = Eigen::PartialPivLU<Mat5>(phi).solve(lp);
    if (!f.allFinite() || !l.allFinite())
      return fail(diag, Status::internal, "dob: the gains are not finite (dt = %g s)", dt);

    // 4. the estimator: theta box = parameter ranges + friction box; prior from sigma_e
    EstimatorParams<6> ep;
    ep.regressor_bandwidth = a.regressor_bandwidth;
    ep.forgetting_time = a.forgetting_time;
    ep.dead_zone = a.dead_zone;
    ep.coulomb_velocity = a.coulomb_velocity;
    ep.identified_threshold = a.identified_threshold;
    const Vec4 th4 = theta_of(model);
    Vec6 th_nom;
    th_nom << th4, 0.0, 0.0;
    ep.theta_min << c.theta_min, a.friction_bounds(0), a.friction_bounds(2);
    ep.theta_max << c.theta_max, a.friction_bounds(1), a.friction_bounds(3);
    ep.theta0 = th_nom;
    for (int i = 0; i < 6; ++i) {
      const double hw = 0.5 * (ep.theta_max(i) - ep.theta_min(i));
      // P(0) = kStartPrior P0 = (hw / sigma_e)^2: the prior's standard deviation is the half-width
      ep.covariance(i) = hw * hw / (a.error_scale * a.error_scale * Est::kStartPrior);
    }
    if (Status s = next.est_.configure(ep, dt, "controller.dob", diag); s != Status::ok) return s;

    next.phi_ = phi.cast<S>();
    next.gu_ = gu.cast<S>();
    next.gg_ = gg.cast<S>();
    next.l_ = l.cast<S>();
    next.f_ = f.cast<S>();
    next.theta_nom_ = th_nom.cast<S>();
    next.gains_ = g;
    next.model_ = model;
    next.sensor_ = sensor_index;
    next.adapt_ = a.adaptation != 0 && a.sensor == DobSensor::link;
    next.limit_ = static_cast<S>(c.torque_limit);
    next.half_dt_ = static_cast<S>(0.5 * dt);
    next.i_ = static_cast<S>(I);
    next.k_ = static_cast<S>(K);
    next.mgl_ = static_cast<S>(Mgl);
    next.inv_k_ = static_cast<S>(1.0 / K);
    next.inv_vc_ = static_cast<S>(1.0 / a.coulomb_velocity);
    next.gate_rate_ = static_cast<S>(dt / kGateTime);
    next.threshold_ = static_cast<S>(a.identified_threshold);
    next.config_ = c;
    *this = next;
    reset();
    return Status::ok;
  }

  /// Observer at rest from the next reading, theta_hat at the nominal model, gates 0.
  /// Real-time safe.
  void reset() noexcept {
    first_ = true;
    xi_.setZero();
    err_.setZero();
    gate_.setZero();
    u_prev_ = du_prev_ = S(0);
    flags_ = 0;
    est_.reset();
  }

  /// u_k from the reading y_k (q1, or q2 with the motor sensor) and yd[0..4] = y_d^(m)(t_k).
  /// Status::controller_fault (u = 0) if u is not finite. Real-time safe: no allocation,
  /// no exception, O(1).
  Status step(S y, const S* yd, S* u) noexcept {
    const S h = half_dt_;
    const S h2 = h * h / S(2), h3 = h * h * h / S(6), h4 = h * h * h * h / S(24);
    const S yd_half[5] = {yd[0] + h * yd[1] + h2 * yd[2] + h3 * yd[3] + h4 * yd[4],
                          yd[1] + h * yd[2] + h2 * yd[3] + h3 * yd[4], yd[2] + h * yd[3] + h2 * yd[4],
                          yd[3] + h * yd[4], yd[4]};
    // 2. observer
    if (first_) {
      start_observer(y);
    } else {
      const Vec5S pred = predict();
      xi_ = pred + l_ * (y - pred(sensor_));
    }
    flags_ = 0;
    // 4. estimator (link sensing) and gates
    if (adapt_) {
      if (est_.step(y, u_prev_, xi_(3), Est::load_ratio(theta_nom_(1), theta_nom_(2)))) flags_ |= kFlagProjection;
      for (int i = 0; i < 6; ++i) {
        const S target = est_.relative_std(i) <= threshold_ ? S(1) : S(0);
        gate_(i) += gate_rate_ * (target - gate_(i));
      }
    }
    // 3. reference state at t_k, feedforward at t_k + dt/2
    const S s0 = std::sin(yd[0]), c0 = std::cos(yd[0]);
    Vec4S xd;
    xd << yd[0], yd[1], yd[0] + (i_ * yd[2] + mgl_ * s0) * inv_k_, yd[1] + (i_ * yd[3] + mgl_ * c0 * yd[1]) * inv_k_;
    const Vec6S phi_ff = feedforward_regressor(yd_half);
    const Vec6S theta_a = theta_nom_ + gate_.cwiseProduct(est_.theta_hat() - theta_nom_);
    const S u_ff = theta_a.dot(phi_ff);
    const S du = u_ff - theta_nom_.dot(phi_ff);
    // 5. feedback
    err_ = xi_.template head<4>() - xd;
    const S command = u_ff + xi_(4) - f_.dot(err_);
    first_ = false;
    if (!std::isfinite(command)) {
      *u = S(0);
      return Status::controller_fault;
    }
    S applied = command;
    if (command > limit_ || command < -limit_) {
      applied = command > limit_ ? limit_ : -limit_;
      flags_ |= kFlagSaturated;
    }
    u_prev_ = applied;
    du_prev_ = du;
    *u = applied;
    return Status::ok;
  }

  /// A sample without a usable reading: the observer predicts over the period with
  /// the held torque and skips the correction; the estimator's filters advance with y
  /// held. Real-time safe.
  void hold() noexcept {
    if (first_) return;
    xi_ = predict();
    if (adapt_) est_.hold(u_prev_);
  }
  /// hold() for the controller component, then `u_next` is the torque held over the
  /// coming period.
  void hold(S u_next) noexcept {
    if (first_) return;
    hold();
    u_prev_ = u_next;
  }
  /// After a long measurement gap: the observer restarts at rest from the next reading,
  /// the estimator a new window (theta_hat, P of theta and the gates kept). Real-time safe.
  void restart() noexcept {
    first_ = true;
    est_.restart();
  }

  void get_state(double* v) const noexcept {
    for (int i = 0; i < 5; ++i) v[kOffXi + i] = static_cast<double>(xi_(i));
    v[kOffUPrev] = static_cast<double>(u_prev_);
    v[kOffDuPrev] = static_cast<double>(du_prev_);
    for (int i = 0; i < 6; ++i) v[kOffGate + i] = static_cast<double>(gate_(i));
    for (int i = 0; i < 4; ++i) v[kOffError + i] = static_cast<double>(err_(i));
    v[kOffFirst] = first_ ? 1.0 : 0.0;
    v[kOffFlags] = static_cast<double>(flags_);
    est_.get_state(v + kOffEstimator);
  }
  void set_state(const double* v) noexcept {
    for (int i = 0; i < 5; ++i) xi_(i) = static_cast<S>(v[kOffXi + i]);
    u_prev_ = static_cast<S>(v[kOffUPrev]);
    du_prev_ = static_cast<S>(v[kOffDuPrev]);
    for (int i = 0; i < 6; ++i) gate_(i) = static_cast<S>(v[kOffGate + i]);
    for (int i = 0; i < 4; ++i) err_(i) = static_cast<S>(v[kOffError + i]);
    first_ = v[kOffFirst] != 0.0;
    flags_ = static_cast<std::int32_t>(v[kOffFlags]);
    est_.set_state(v + kOffEstimator);
  }
  /// Booleans, flags and gates of a flat state in range (and the estimator's).
  static bool state_valid(const double* v) noexcept {
    const double f = v[kOffFlags];
    bool ok = (v[kOffFirst] == 0.0 || v[kOffFirst] == 1.0) && f >= 0.0 && f <= 3.0 && f == std::floor(f);
    for (int i = 0; i < 6; ++i) ok = ok && v[kOffGate + i] >= 0.0 && v[kOffGate + i] <= 1.0;
    return ok && Est::state_valid(v + kOffEstimator);
  }

  /// [q1, q1', q2, q2'] estimate after the last correction.
  Vec4S state_estimate() const noexcept { return xi_.template head<4>(); }
  /// Estimated motor-side disturbance torque [N m] (what the adapted model does not explain).
  S disturbance_estimate() const noexcept { return xi_(4); }
  /// x_hat - x_d of the last step.
  /// Every member configure() sets, for export.hpp (the state is reset()'s).
  template <class V>
  void visit_data(V& v) noexcept {
    v(config_), v(model_), v(gains_), v(est_), v(phi_), v(gu_), v(gg_), v(l_), v(f_), v(theta_nom_), v(limit_);
    v(half_dt_), v(i_), v(k_), v(mgl_), v(inv_k_), v(inv_vc_), v(gate_rate_), v(threshold_), v(sensor_), v(adapt_);
  }

  const Vec4S& tracking_error() const noexcept { return err_; }
  /// theta_hat of the estimator (6 entries: [I + J, Mgl J/K, Mgl, I J/K, b, Fc]).
  const Vec6S& theta_hat() const noexcept { return est_.theta_hat(); }
  const Vec6S& theta_nominal() const noexcept { return theta_nom_; }
  /// The gates g_i of 4.
  const Vec6S& gates() const noexcept { return gate_; }
  const Est& estimator() const noexcept { return est_; }
  std::int32_t flags() const noexcept { return flags_; }
  const DobGains& gains() const noexcept { return gains_; }
  const PlantParams& model() const noexcept { return model_; }
  const Mat5S& phi() const noexcept { return phi_; }
  const Vec5S& input_gain() const noexcept { return gu_; }
  const Vec5S& gravity_gain() const noexcept { return gg_; }
  const Vec5S& observer_gain() const noexcept { return l_; }
  const Vec4S& feedback_gain() const noexcept { return f_; }
  int sensor_index() const noexcept { return sensor_; }
  const ControllerConfig& config() const noexcept { return config_; }

  static Vec4 theta_of(const PlantParams& p) noexcept {
    const double I = p.link_inertia, J = p.motor_inertia, K = p.stiffness, Mgl = p.gravity_torque;
    return Vec4(I + J, Mgl * J / K, Mgl, I * J / K);
  }

 private:
  using Vec5 = Eigen::Matrix<double, 5, 1>;
  using Mat5 = Eigen::Matrix<double, 5, 5>;
  using Vec6 = Eigen::Matrix<double, 6, 1>;

  void start_observer(S y) noexcept {
    xi_.setZero();
    if (sensor_ == 0) {  // at rest: K (q1 - q2) + Mgl sin q1 = 0
      xi_(0) = y;
      xi_(2) = y + mgl_ * std::sin(y) * inv_k_;
    } else {  // q1 from q2 by one Newton step from q1 = q2
      const S s = std::sin(y), co = std::cos(y);
      xi_(0) = y - mgl_ * s / (k_ + mgl_ * co);
      xi_(2) = y;
    }
  }
  Vec5S predict() const noexcept {
    const S qm = xi_(0) + half_dt_ * xi_(1);
    const S gres = std::sin(qm) - qm;
    Vec5S pred;
    pred.noalias() = phi_ * xi_;
    pred += gu_ * (u_prev_ - du_prev_) + gg_ * gres;
    return pred;
  }
  /// phi_ff of 3. along y_d at the mid-sample.
  Vec6S feedforward_regressor(const S* y) const noexcept {
    const S s = std::sin(y[0]), co = std::cos(y[0]);
    const S q2d = y[1] + (i_ * y[3] + mgl_ * co * y[1]) * inv_k_;
    Vec6S p;
    p << y[2], co * y[2] - s * y[1] * y[1], s, y[4], q2d, std::tanh(q2d * inv_vc_);
    return p;
  }

  /// s = w e^{j pi (2k + n - 1) / (2n)}, k = 1..n (conjugate pairs first, the real pole last).
  static void butterworth(double w, int n, std::complex<double>* s) noexcept {
    for (int k = 0; k < n / 2; ++k) {
      const double ang = kPi * (2.0 * (k + 1) + n - 1) / (2.0 * n);
      s[2 * k] = std::polar(w, ang);
      s[2 * k + 1] = std::conj(s[2 * k]);
    }
    if (n % 2 == 1) s[n - 1] = std::complex<double>(-w, 0.0);
  }
  static void elastic(double w, double zeta, std::complex<double>* s) noexcept {
    const double im = w * std::sqrt(1.0 - zeta * zeta);
    s[0] = std::complex<double>(-zeta * w, im);
    s[1] = std::complex<double>(-zeta * w, -im);
  }
  /// p(A) = prod (A - lambda_i), lambda_i = (e^{s_i dt} - 1) / (dt ws) (the scaled delta
  /// poles; pairs first, in conjugate pairs, a real one last), for N x N A.
  template <int N>
  static Eigen::Matrix<double, N, N> char_poly(const Eigen::Matrix<double, N, N>& a, const std::complex<double>* s,
                                               double dt, double ws) noexcept {
    using M = Eigen::Matrix<double, N, N>;
    const M eye = M::Identity();
    M p = eye;
    int i = 0;
    while (i < N) {
      const std::complex<double> lam = (std::exp(s[i] * dt) - 1.0) / (dt * ws);
      if (s[i].imag() != 0.0) {
        p = (p * (a * a - 2.0 * lam.real() * a + std::norm(lam) * eye)).eval();
        i += 2;
      } else {
        p = (p * (a - lam.real() * eye)).eval();
        i += 1;
      }
    }
    return p;
  }
  /// State scaling T = diag(1, ws, 1, ws, J ws^2): the scaled delta model has entries O(1).
  static Vec5 scaling(double ws, double J) noexcept { return Vec5(1.0, ws, 1.0, ws, J * ws * ws); }
  /// F with eig(Phi4 - Gu4 F) = e^{s dt} (Ackermann in the scaled delta form).
  static bool place_feedback(const Mat5& phi, const Vec5& gu, const std::complex<double>* s, double dt, double ws,
                             double J, Vec4* f) noexcept {
    const Vec4 t = scaling(ws, J).head<4>();
    // A~ = T^-1 (Phi4 - I)/dt T / ws, B~ = T^-1 Gu4 / (dt ws)
    Mat4 a = (phi.topLeftCorner<4, 4>() - Mat4::Identity()) / (dt * ws);
    a = t.cwiseInverse().asDiagonal() * a * t.asDiagonal();
    const Vec4 b = t.cwiseInverse().cwiseProduct(gu.head<4>()) / (dt * ws);
    Mat4 ctrb;
    ctrb.col(0) = b;
    for (int i = 1; i < 4; ++i) ctrb.col(i) = a * ctrb.col(i - 1);
    const Mat4 pa = char_poly<4>(a, s, dt, ws);
    const Vec4 row = Eigen::PartialPivLU<Mat4>(ctrb).transpose().solve(Vec4(0.0, 0.0, 0.0, 1.0));
    const Vec4 ft = pa.transpose() * row;  // F~ (a row, as a column)
    *f = ft.cwiseQuotient(t);               // F = F~ T^-1
    return f->allFinite();
  }
  /// Lp with eig(Phi - Lp C) = e^{s dt}, C = e_sensor^T (dual Ackermann, scaled delta form).
  static bool place_observer(const Mat5& phi, int sensor, const std::complex<double>* s, double dt, double ws,
                             double J, Vec5* lp) noexcept {
    const Vec5 t = scaling(ws, J);
    Mat5 a = (phi - Mat5::Identity()) / (dt * ws);
    a = t.cwiseInverse().asDiagonal() * a * t.asDiagonal();
    Eigen::Matrix<double, 1, 5> c = Eigen::Matrix<double, 1, 5>::Zero();
    c(sensor) = t(sensor);  // C~ = C T
    Mat5 obs;
    obs.row(0) = c;
    for (int i = 1; i < 5; ++i) obs.row(i) = obs.row(i - 1) * a;
    const Mat5 pa = char_poly<5>(a, s, dt, ws);
    Vec5 en = Vec5::Zero();
    en(4) = 1.0;
    const Vec5 lt = pa * Eigen::PartialPivLU<Mat5>(obs).solve(en);  // L~ = p(A~) O~^-1 e_n
    // A_delta - L_delta C = ws T (A~ - L~ C~) T^-1  =>  L_delta = ws T L~, Lp = dt L_delta
    *lp = dt * ws * t.cwiseProduct(lt);
    return lp->allFinite();
  }

  ControllerConfig config_{};
  PlantParams model_{};
  DobGains gains_{};
  Est est_{};
  Mat5S phi_ = Mat5S::Identity();
  Vec5S gu_ = Vec5S::Zero(), gg_ = Vec5S::Zero(), l_ = Vec5S::Zero();
  Vec4S f_ = Vec4S::Zero();
  Vec6S theta_nom_ = Vec6S::Zero();
  S limit_ = std::numeric_limits<S>::infinity();
  S half_dt_ = S(0), i_ = S(0), k_ = S(1), mgl_ = S(0), inv_k_ = S(0), inv_vc_ = S(0);
  S gate_rate_ = S(0), threshold_ = S(0);
  int sensor_ = 0;
  bool adapt_ = true;
  // state
  Vec5S xi_ = Vec5S::Zero();
  Vec4S err_ = Vec4S::Zero();
  Vec6S gate_ = Vec6S::Zero();
  S u_prev_ = S(0), du_prev_ = S(0);
  std::int32_t flags_ = 0;
  bool first_ = true;
};

using Dob = DobT<double>;

}  // namespace flexjoint
