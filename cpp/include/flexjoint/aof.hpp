// flexjoint: adaptive output-feedback controller (kind aof, "adaptive output
// feedback"), for hardware: reads y = q1 only, noise-aware. Reference
// implementation in NumPy: python/tests/verification/aof.py (agrees to ~1e-9).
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
//    (closed form, independent of the parameters; 7. for the other patterns). Exact
//    discretization for e linear between samples and w held (15x15 Van Loan
//    exponential, as in kfilters.hpp):
//      eps^_k = Phi eps^_{k-1} + G0 L e_{k-1} + G1 L (e_k - e_{k-1}) + G0 e4 w_{k-1}.
// 3. Control (feedback linearization with the estimate, pole placement (s + w_c)^4
//    of the error chain):
//      u = u_ff + theta_c4 (Df^ - k . eps^[1..4] - eps^5),  k = [w_c^4, 4 w_c^3, 6 w_c^2, 4 w_c],
//    clamped to +-torque_limit. The observer gets the w of the applied torque
//    (anti-windup); unclamped, w = -(k . eps^ + eps^5): observer and feedback are one
//    fixed linear filter from e, with poles (s + w_c)^4 (s + w_o)^5 when theta_c is
//    the truth (separation). Df^ uses y^ = y_d + eps^1, y^' = y_d' + eps^2, y^'' = y_d'' + eps^3.
//    The feedback model theta_c starts at the centre of the theta box (geometric mean
//    of the bounds where both are > 0), follows theta_hat during the start-up
//    identification window (4.) from kScheduleTime on while the data determine it, and is
//    frozen when it is committed (9.): over
//    the +-30 % box b0 / b0_c spans 0.4 .. 2.5, beyond the gain margin of any fixed
//    design, while the start-up transient determines theta4 = 1 / b0 within ~10 % by 3 s
//    (measured, docs/hardware.md). After the window a single sine excites one
//    combination of theta only, and scheduling on the running estimate was measured to
//    destabilize the loop: there theta_hat acts through the feedforward only.
// 4. Estimator (modular / swapping, decoupled from the tracking error): with
//    F(s) = lambda^4 / (s + lambda)^4 (unit DC gain),
//      F[u] = theta^T phi + nu^T psi(t) - F[d],   phi = [s^2 F[y], s^2 F[sin y], F[sin y], s^4 F[y]],
//    three 4-state filters (y, sin y: linear between samples; u: held) in
//    controllable canonical form, exact discretization, started at rest at y(0). The
//    joint does not start at rest: the filters' free response, the span of
//    psi_j(t) = e^{-lambda t} (lambda t)^j / j!, j = 0..3, carries the unknown initial
//    conditions (Laplace: F(s) times a polynomial of degree 3 in s). Its coefficients nu
//    are estimated beside theta during the identification window lambda t <=
//    kIdentLambdaTimes, at whose end psi_3 = 1.7e-4 and nu is dropped. So the estimator
//    uses the saturated start-up transient, which excites every parameter (theta4
//    included) as no smooth reference does. Least squares as a Kalman filter on
//    [theta, nu]: P(0) = diag(kStartPrior P0, kNuVariance I),
//      g = P phi / (1 + phi^T P phi),  x += g eps_p,  P -= g phi^T P,
//    on the prediction error eps_p = F[u] - theta_ls^T phi - nu^T psi, with a dead zone
//    delta (the update uses eps_p - delta sign(eps_p) when abs(eps_p) > delta; inside it
//    nothing moves, P neither); after the window the theta block alone, with
//    trace(P) <= trace(P0). theta_ls is the unconstrained estimate; theta_hat, which the
//    control uses, its projection onto [theta_min, theta_max] (required: finite,
//    theta_min4 > 0; theta_hat(0) = theta0 projected). Projecting the estimator's own
//    state made the start-up estimates bang between the bounds (measured). Load
//    changes: a random walk along the direction a change of Mgl moves theta,
//    v = [0, theta_c2 / theta_c3, 1, 0] (theta2 = Mgl J / K, theta3 = Mgl; I + J and
//    I J / K do not depend on the load): P += (h / T_f) P0_3 v v^T each sample.
// 5. Start-up gains. The joint starts at an unknown x(0) and the first ~0.5 s saturate
//    the torque; with (s + 5)^4 the error chain needs > 2.5 s to bring that back within
//    0.01 rad even with the true theta (measured), while the u noise band is judged only
//    later. For kStartTime after reset/restart the observer runs (s + 1.85 w_o)^5 and the
//    feedback (s + 1.5 w_c)^4 (each capped at pi/dt), where their command fits the limit
//    (else the other gains); both then blend linearly to the gains of 7. over kBlendTime
//    (the observer by interpolating its matrices, as in 8.; switching it at once left a
//    0.01 rad bump at 500 Hz, measured). The first saturated sample after kStartGraceTime
//    ends the start-up gains early (on the low-b0 corners the start-up loop limit-cycles
//    otherwise), and so does rho > 1/2 (8.).
// 6. Limit-cycle supervisor. A plant whose b0 exceeds the feedback model's b0_c by more
//    than ~1.6 (the gain margin of this design; the +-30 % box spans b0 / b0_c = 0.4 .. 2.5)
//    limit-cycles against the torque limit. After kStartGraceTime, kMinAlternations
//    saturations at alternating limits within one kWindowTime window step b0_c up by
//    kRungRatio (kRungs rungs): u = u_ff + Df^ - theta_c4 r^-j (...). It does not latch: one rung
//    back after kCalmTime without a saturated sample, and rung 0 when the feedback model is
//    committed (9.: the limit cycle's cause, an undetermined model, is gone). A saturation whose
//    feedforward alone exceeds the limit (an infeasible reference, not a limit cycle) is not counted.
// 7. Identified-model gains. Until the feedback model is committed (9.) the robust
//    binomial gains (w_c, w_o) run (outside the start-up gains of 5.). Then the observer
//    switches to the 5th-order Butterworth pattern of radius w_io
//    (identified_observer_bandwidth), L_i = c_i w_io^i, and the feedback blends over
//    kBlendTime to the 4th-order Butterworth pattern of radius w_ic (identified_bandwidth).
//    With b0_c identified the loop no longer needs the binomial pattern's wide gain
//    margin (b0 / b0_c in 0.65 .. 1.55; Butterworth: 0.84 .. 1.15, linear analysis) and
//    gets the Butterworth pattern's rejection of sigma at equal noise. w_ic = w_io = 0
//    (the default): the robust gains throughout.
// 8. Disturbance-activity scheduling (with 7. only, after the commit of 9.). The noise band of u and the rejection
//    of a varying sigma trade against each other through (w_ic, w_io): the quiet pair
//    (10, 11.5) rad/s leaves 0.019 rad under 0.5 sin 3t, the pair that rejects it within
//    0.01 rad doubles the noise band of u (docs/hardware.md). So after the identification
//    window the controller measures the activity of the lumped term in torque units,
//    d^ = theta_c4 sigma^, low-passed at kActivityBand (the disturbances' band, not the
//    noise of sigma^), with mean m and variance a2 at rate w_a = kActivityRate:
//      d_f' = w_b (d^ - d_f),  m' = w_a (d_f - m),  a2' = w_a ((d_f - m)^2 - a2),  a = sqrt(a2),
//    d_f and m starting at the first d^ after the window and a2 at 0 (a constant d^, which the
//    extended state removes at any bandwidth, does not count), and moves rho in [0, 1]
//    toward clamp((a - a_low) / (a_high - a_low), 0, 1) (controller.aof.activity_low /
//    activity_high; rising with
//    time constant kRhoRise, falling with kRhoFall; held at 0 until the blend of 7. is over).
//    Feedback gains and observer are interpolated by rho between the identified patterns and
//    the same Butterworth patterns at rejection_boost times their radii, the observer's at
//    w_ro = rejection_observer_bandwidth where that is set (> 0: a wider observer / feedback
//    ratio while rejecting, for the gain margin to a 1/b0 estimate that a large disturbance
//    biased during the identification window; docs/hardware.md) (the observer's Phi,
//    G0 L, G1 L, G0 e4 are affine in L to first order in h, so the interpolation is the
//    observer of the interpolated gains to that order). rho > 1/2 also ends the start-up
//    gains (5.). Measured (NumPy mirror, 20 s): quiet runs (nominal, PE, 500 Hz, corners,
//    class) a <= 0.073 N m over 4-10 s (the start-up residue) and <= 0.008 N m from 10 s,
//    rho = 0 throughout; 0.5 sin 3t: a = 0.36-0.40 N m, rho = 1 from ~4.3 s; payload step
//    Mgl 5 -> 7.5: a = 0.48-0.50 N m after the step, rho = 1.
//
// 9. Information gate. The start-up transient determines the model (3.), a joint that starts at
//    rest on its reference and holds does not: whatever the window's least squares ends with
//    there is its prior. So the feedback model follows theta_hat, and is committed (frozen, with
//    the identified gains of 7. and the scheduling of 8. from then on), only where the data
//    determine it: sqrt(P_ii / P_ii(0)) <= kGateRatio for theta1, theta3 and theta4 (the
//    covariance of the least squares against its prior: what the data have taught; following in the
//    window needs <= kFollowRatio for theta1 and theta4, the loop's gain and resonance). The commit is
//    the first such sample after the identification window (the free response nu has decayed by
//    then); until then the robust gains run, for as long as it takes (an idle start of any length),
//    and the supervisor (6.) guards the corners of the box beyond their gain margin. Measured
//    (docs/hardware.md): the issue-9 start-up commits at the end of the window as before; after an
//    idle start the first move commits it.
// Sampled order at t_k: observer and filters advanced with e_k, y_k (w_{k-1},
// u_{k-1} held), estimator, then u_k with the new theta_hat. step() is
// noexcept, O(1), no heap.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

#include "flexjoint/canonical.hpp"
#include "flexjoint/controller_config.hpp"
#include "flexjoint/expm.hpp"
#include "flexjoint/flags.hpp"
#include "flexjoint/types.hpp"


namespace flexjoint {

class Aof {
 public:
  static constexpr int kN = 5;  ///< observer order: the error chain and sigma
  static constexpr double kPi = 3.141592653589793;
  /// Identification window lambda t <= kIdentLambdaTimes (3 s at lambda = 5): the regression
  /// carries the filters' free response (psi_3 = e^{-15} 15^3 / 6 = 1.7e-4 at its end, where
  /// it is dropped) and the feedback model follows theta_hat from kScheduleTime on.
  static constexpr double kIdentLambdaTimes = 15.0;
  /// The feedback model follows theta_hat from this time on (the estimate of the first few
  /// hundred samples is not yet determined by the data). Measured (docs/hardware.md): 0.3 /
  /// 0.5 / 0.7 s gave 29 / 30 / 30 class runs and 16 / 16 / 15 corners within the targets.
  static constexpr double kScheduleTime = 0.5;  ///< [s]
  /// Information gate (9.): the feedback model follows theta_hat, and is committed with the identified
  /// gains, only where the data determine it: sqrt(P_ii / P_ii(0)) <= kGateRatio for theta1, theta3 and
  /// theta4 (the least-squares covariance against its prior: what the data have taught, whatever the
  /// noise level). theta2 = Mgl J/K, which weights the small (sin y)'' term of the model, is not gated
  /// (measured: it is the last to be determined, 0.39-0.50 at 3 s of the saturated start-up transient
  /// that determines the others to 0.007-0.05).
  static constexpr double kGateRatio = 0.1;
  /// ... and the feedback model follows theta_hat in the window while theta1 and theta4 (the loop gain
  /// b0 = 1/theta4 and a1 = theta1/theta4) are determined to kFollowRatio: the saturated start-up
  /// transient gets there by 0.3-0.5 s, where the scheduling matters on the low-b0 corners (measured:
  /// following only once kGateRatio holds, ~1.25 s, left 0.12-0.18 rad after 2.5 s on 3 of 100 class runs
  /// of seed 21), an idle start never does (the ratios stay at 1.0).
  static constexpr double kFollowRatio = 0.8;
  /// P(0) of theta = kStartPrior P0: the start-up transient determines theta better than the
  /// prior. Measured: x1: 1 of 40 seed runs above RMS 2e-4 rad (median 1.5e-4); x10: none
  /// (median 4.9e-5); x100 and x1000 lose class runs (the first estimates are too free).
  static constexpr double kStartPrior = 10.0;
  /// P(0) of nu, the free-response coefficients, in units of the prediction-error variance
  /// (like P0). Measured: 1e4: 23 of 30 class runs within the targets; 1e5 and 1e6: 30.
  static constexpr double kNuVariance = 1.0e6;
  /// Start-up gains: for kStartTime after reset/restart the observer has poles
  /// (s + kStartBoost w_o)^5 and the feedback (s + kStartBoost w_c)^4 (each at most pi/dt);
  /// the feedback blends linearly to the gains of 7. over the next kBlendTime, the observer
  /// switches at kStartTime. Measured (docs/hardware.md): the start from the unknown x(0)
  /// saturates the torque for ~0.5 s, and the nominal (s + 5)^4 chain needs > 2.5 s to
  /// bring that back within 0.01 rad even with the true theta; u HF counts only later.
  static constexpr double kStartBoost = 1.5;
  /// The start-up observer runs (s + kStartObserverBoost w_o)^5: it sets the disturbance
  /// rejection of the identification window. Measured (0.5 sin 3t, seeds 1-8, both signs of
  /// theta_hat(0)): 1.5 / 1.8 / 1.85 / 1.9 give worst max abs(e) after 2.5 s 0.013 / 0.0098 /
  /// 0.0092 / 0.0088 rad; 1.9 / 2.0 raise the nominal start-up residue (0.0043 / 0.0044 rad
  /// at 2.5 s against 0.001) and the worst interior point (0.0093 rad at 1.9).
  static constexpr double kStartObserverBoost = 1.85;
  static constexpr double kStartTime = 6.0;   ///< [s]
  static constexpr double kBlendTime = 1.0;   ///< [s] (also the blend to the identified gains)
  /// Saturation supervisor of the start-up gains: the first saturated sample after
  /// kStartGraceTime ends them early (blend from there); on the low-b0 corners (b0 / b0_c ~ 0.4)
  /// the start-up loop limit-cycles otherwise (measured: 3.4 rad).
  static constexpr double kStartGraceTime = 1.5;  ///< [s]
  /// Limit-cycle supervisor: after kStartGraceTime, as soon as the command has saturated at
  /// alternating limits (+ then -, or - then +) kMinAlternations times within one window of
  /// kWindowTime (windows aligned to the sample count), the feedback model's b0_c = 1 / theta_c4 grows by kRungRatio
  /// (at most kRungs - 1 times; back to rung 0 only at reset). A plant whose b0 exceeds b0_c by
  /// more than ~1.6 (the gain margin of the (s + w_c)^4 (s + w_o)^5 design) limit-cycles
  /// against the torque limit at ~10 rad/s (5-7 alternations per second, measured at
  /// I = J = 0.7, K = 52); each rung lowers the loop gain b0 / b0_c by kRungRatio. A slow
  /// saturated start (|u| <= 3 N m, 10x noise) alternates at most 3 times per second, the
  /// nominal start twice in its first second, and the nominal runs never after 1 s.
  static constexpr int kRungs = 4;
  static constexpr double kWindowTime = 1.0;  ///< [s]
  static constexpr int kMinAlternations = 4;
  /// The supervisor climbs back one rung after kCalmTime without a saturated sample (it does not latch),
  /// and returns to rung 0 when the feedback model is committed (9.). A command whose feedforward alone
  /// exceeds the limit (an infeasible reference) does not count as an alternation.
  static constexpr double kCalmTime = 5.0;  ///< [s]
  static constexpr double kRungRatio = 1.4142135623730951;
  /// Coefficients of s^3, s^2, s^1 of the unit 4th-order Butterworth polynomial
  /// s^4 + 2.6131 s^3 + 3.4142 s^2 + 2.6131 s + 1 (poles e^{j pi (2k + 3) / 8}).
  static constexpr double kButter4[3] = {2.6131259297527532, 3.4142135623730950, 2.6131259297527532};
  /// Coefficients of s^4 .. s^0 of the unit 5th-order Butterworth polynomial
  /// s^5 + 3.2361 s^4 + 5.2361 s^3 + 5.2361 s^2 + 3.2361 s + 1.
  static constexpr double kButter5[5] = {3.2360679774997897, 5.2360679774997897, 5.2360679774997897,
                                         3.2360679774997897, 1.0};
  /// Disturbance-activity scheduling (8.): the filter rate of the activity measure, its band and
  /// the time constants of rho (the thresholds and the radius ratio are configuration keys,
  /// controller.aof.activity_low / activity_high / rejection_boost / rejection_observer_bandwidth; their
  /// shipped values and
  /// reasons: docs/hardware.md).
  static constexpr double kActivityRate = 1.0;   ///< [rad/s]
  static constexpr double kActivityBand = 5.0;   ///< [rad/s] first-order low-pass of d^ before the measure
  static constexpr double kRhoRise = 0.2;        ///< [s]
  static constexpr double kRhoFall = 2.0;        ///< [s]
  using Vec5 = Eigen::Matrix<double, kN, 1>;
  using Mat5 = Eigen::Matrix<double, kN, kN>;
  using Mat43 = Eigen::Matrix<double, 4, 3>;
  using Vec8 = Eigen::Matrix<double, 8, 1>;
  using Mat8 = Eigen::Matrix<double, 8, 8>;

  /// Bits of flags(); kFlagReducedGain = the limit-cycle supervisor runs a lower rung
  /// (same bit as the lqg's reduced-bandwidth flag).
  enum : std::int32_t {
    kFlagSaturated = flag::saturated,
    kFlagProjection = flag::projection,
    kFlagReducedGain = flag::reduced_bandwidth
  };

  /// Validates (kind is ignored) and installs; on failure nothing changes. No heap use.
  Status configure(const ControllerConfig& config, double dt, Diagnostic* diag) noexcept {
    ControllerConfig c = config;
    c.kind = ControllerKind::aof;
    if (Status s = c.validate(dt, diag); s != Status::ok) return s;
    Aof next = *this;
    const AofParams& a = c.aof;
    const double h = dt;
    // feedback gains on [e, e', e'', e''']: robust (s + wc)^4, start-up (s + kStartBoost wc)^4,
    // identified: Butterworth of radius w_ic (the robust ones when it is 0)
    const double wc = a.bandwidth;
    const double nyquist = kPi / h;
    next.kfb_robust_ = chain_gains(wc);
    next.kfb_start_ = chain_gains(std::min(kStartBoost * wc, std::max(wc, nyquist)));
    const bool ident_fb = a.identified_bandwidth > 0.0;
    next.kfb_ident_ = ident_fb ? butterworth_gains(a.identified_bandwidth) : next.kfb_robust_;
    next.kfb_reject_ = ident_fb ? butterworth_gains(std::min(a.rejection_boost * a.identified_bandwidth,
                                                             std::max(a.identified_bandwidth, nyquist)))
                                : next.kfb_robust_;
    // observer: start-up (s + kStartBoost wo)^5, robust (s + wo)^5, identified Butterworth w_io
    const double wo = a.observer_bandwidth;
    const bool ident_obs = a.identified_observer_bandwidth > 0.0;
    const double wio = ident_obs ? a.identified_observer_bandwidth : wo;
    // rejecting observer (8.): w_ro where set, else rejection_boost w_io; the robust one without 7.
    double w_reject = wo;
    if (ident_obs)
      w_reject = a.rejection_observer_bandwidth > 0.0 ? a.rejection_observer_bandwidth
                                                      : std::min(a.rejection_boost * wio, std::max(wio, nyquist));
    if (!discretize_observer(std::min(kStartObserverBoost * wo, std::max(wo, nyquist)), h, false,
                             &next.obs_[kObsStart]) ||
        !discretize_observer(wo, h, false, &next.obs_[kObsRobust]) ||
        !discretize_observer(wio, h, ident_obs, &next.obs_[kObsIdent]) ||
        !discretize_observer(w_reject, h, ident_obs, &next.obs_[kObsReject]))
      return fail(diag, Status::internal, "aof discretization is not finite for dt = %g", dt);
    // regression filter lambda^4 / (s + lambda)^4
    const double lam = a.regressor_bandwidth;
    next.lam4_ = lam * lam * lam * lam;
    next.fc_ = Vec4(next.lam4_, 4.0 * lam * lam * lam, 6.0 * lam * lam, 4.0 * lam);
    Eigen::Matrix<double, 6, 6> mf = Eigen::Matrix<double, 6, 6>::Zero();
    for (int i = 0; i < 3; ++i) mf(i, i + 1) = h;
    mf.block<1, 4>(3, 0) = -next.fc_.transpose() * h;
    mf(3, 4) = next.lam4_ * h;
    mf(4, 5) = 1.0;
    const Eigen::Matrix<double, 6, 6> ef = expm(mf);  // expm.hpp: heap-free
    next.fphi_ = ef.block<4, 4>(0, 0);
    next.fg0_ = ef.block<4, 1>(0, 4);
    next.fg1_ = ef.block<4, 1>(0, 5);
    if (!ef.allFinite())
      return fail(diag, Status::internal, "aof discretization is not finite for dt = %g", dt);
    const double tf = a.forgetting_time;
    next.drift_ = std::isfinite(tf) ? h / tf : 0.0;
    next.half_dt_ = 0.5 * h;
    // scheduling of 8. only with both identified patterns
    next.schedule_ = ident_fb && ident_obs;
    next.act_gain_ = kActivityRate * h;
    next.band_gain_ = kActivityBand * h;
    next.rho_rise_ = h / kRhoRise;
    next.rho_fall_ = h / kRhoFall;
    next.lam_h_ = lam * h;
    next.k_ident_ = static_cast<std::int64_t>(std::ceil(kIdentLambdaTimes / (lam * h)));
    next.k_schedule_ = static_cast<std::int64_t>(std::ceil(kScheduleTime / h));
    next.k_start_ = static_cast<std::int64_t>(std::ceil(kStartTime / h));
    next.k_blend_ = static_cast<std::int64_t>(std::ceil(kBlendTime / h));
    next.k_grace_ = static_cast<std::int64_t>(std::ceil(kStartGraceTime / h));
    next.k_window_ = static_cast<std::int64_t>(std::ceil(kWindowTime / h));
    next.k_calm_ = static_cast<std::int64_t>(std::ceil(kCalmTime / h));

    for (int j = 0; j < kRungs; ++j) next.rung_scale_[j] = std::pow(kRungRatio, -j);
    next.p0_ = a.covariance.asDiagonal();
    next.p_trace_max_ = a.covariance.sum();
    next.config_ = c;
    *this = next;
    return Status::ok;
  }


  /// theta_hat = theta_ls = theta0 projected onto [theta_min, theta_max], P as in 4., the
  /// feedback model at the centre of the box; observer and filters start at the next
  /// sample. Real-time safe.
  void reset() noexcept {
    first_ = true;
    theta_hat_ = config_.theta0.cwiseMax(config_.theta_min).cwiseMin(config_.theta_max);
    theta_ls_ = theta_hat_;
    for (int i = 0; i < 4; ++i) {  // centre of the box (geometric where both bounds are > 0)
      const double lo = config_.theta_min(i), hi = config_.theta_max(i);
      theta_fb_(i) = lo > 0.0 ? std::sqrt(lo * hi) : 0.5 * (lo + hi);
    }
    p_.setZero();
    p_.topLeftCorner<4, 4>() = kStartPrior * p0_;
    p4_ = p_.topLeftCorner<4, 4>();
    restart_free_response();
    eps_.setZero();
    eta_.setZero();
    fx_.setZero();
    y_prev_ = s_prev_ = u_prev_ = e_prev_ = w_prev_ = 0.0;
    rho_ = act_mean_ = act_var_ = act_band_ = 0.0;
    flags_ = 0;
    k_ = 0;
    k_start_end_ = k_start_;
    rung_ = 0;
    sat_count_ = 0;
    last_sat_sign_ = 0;
    calm_ = 0;
    k_commit_ = kNotCommitted;
  }

  /// u_k from y_k [rad] and y_d, its derivatives 0..4 at t_k (yd[5]). The
  /// feedforward's y_d at t_k + h/2 is the Taylor shift of yd (error O(h^5) in
  /// y_d, O(h) times y_d^(5) in y_d^(4)). Status::controller_fault (u = 0) if u
  /// is not finite. Real-time safe: no allocation, no exception, O(1).
  Status step(double y, const double* yd, double* u) noexcept {
    double yd_ahead[5];
    shift_ahead(yd, yd_ahead);
    const double e = y - yd[0];
    const Vec4 phi = advance_filters(y, e);
    flags_ = 0;
    if (!first_) {
      ++k_;
      update_estimate(phi);
    }
    const Vec4& tf = theta_fb_;   // the feedback's model (3.)
    const Vec4& th = theta_hat_;  // the feedforward's
    const double th4 = tf(3) * rung_scale_[rung_];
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
    if (schedule_ && k_ > k_commit_) update_activity(tf(3));
    const double fb = feedback(u_ff, model, th4);
    const double command = u_ff + model - th4 * (fb + eps_(4));
    first_ = false;
    if (!std::isfinite(command)) {
      u_prev_ = 0.0;
      w_prev_ = 0.0;
      *u = 0.0;
      return Status::controller_fault;
    }
    const double limit = config_.torque_limit;
    const double applied = command > limit ? limit : (command < -limit ? -limit : command);
    if (k_ > k_grace_) supervise(command, applied, u_ff);
    if (rung_ > 0) flags_ |= kFlagReducedGain;
    if (applied != command) {
      flags_ |= kFlagSaturated;
      // the start-up gains end at the first saturated sample after kStartGraceTime
      if (k_ > k_grace_ && k_ < k_start_end_) k_start_end_ = k_;
    }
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
      ObserverDisc blend;
      const ObserverDisc& o = current_observer(&blend);
      eps_ = (o.phi * eps_).eval() + o.g0l * e_prev_ + o.g0e4 * w_prev_;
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
    w_prev_ += (u_next - u_prev_) / (theta_fb_(3) * rung_scale_[rung_]);
    u_prev_ = u_next;
  }

  /// After a long measurement gap: the observer and the regression filters
  /// restart on the next reading as at the first sample, and the start-up
  /// sequence runs again (k = 0: an identification window with a new, unknown free
  /// response nu; the start-up gains); theta_hat, theta_ls, theta_c and the theta block
  /// of P (what was learned) are kept. Real-time safe.
  void restart() noexcept {
    if (k_ > k_ident_) p_.topLeftCorner<4, 4>() = p4_;  // the window's least squares goes on from it
    first_ = true;
    k_ = 0;
    k_start_end_ = k_start_;
    k_commit_ = kNotCommitted;  // committed again after the new window (theta_c kept until then)
    rho_ = act_mean_ = act_var_ = act_band_ = 0.0;  // measured again after the new window
    restart_free_response();
  }

  /// Offsets of the flat state of get_state / set_state.
  enum : int {
    kOffEps = 0,               ///< 5: the observer's eps
    kOffFilters = 5,           ///< 12: the regression filters, column-major
    kOffP = 17,                ///< 64: P over [theta, nu], column-major (the theta block is p4_ after the window)
    kOffThetaHat = 81,         ///< 4
    kOffThetaLs = 85,          ///< 4
    kOffNu = 89,               ///< 4
    kOffThetaFb = 93,          ///< 4: theta_c, the feedback's model (theta_c4 at kOffThetaFb + 3 > 0)
    kOffYPrev = 97,
    kOffSinYPrev = 98,
    kOffUPrev = 99,
    kOffEPrev = 100,
    kOffWPrev = 101,
    kOffSamples = 102,         ///< samples since reset
    kOffFlags = 103,
    kOffFirst = 104,           ///< 0 / 1
    kOffStartEnd = 105,        ///< sample at which the start-up gains end
    kOffRung = 106,            ///< supervisor rung, < kRungs
    kOffSatCount = 107,        ///< alternations in the current window
    kOffLastSatSign = 108,     ///< -1, 0, 1
    kOffRho = 109,             ///< [0, 1]
    kOffActMean = 110,         ///< activity mean m (8.)
    kOffActVar = 111,          ///< activity variance a2 (8.), >= 0
    kOffCommit = 112,          ///< sample of the commit, -1: not committed
    kOffCalm = 113,
    kStateSize = 114
  };
  /// Every changing quantity (not the configuration) as doubles: [eps (5), filters (12,
  /// column-major), P (64, column-major, over [theta, nu]), theta_hat (4), theta_ls (4), nu (4),
  /// theta_c (4), y_prev, sin y_prev, u_prev, e_prev, w_prev, samples since reset, flags, first,
  /// sample at which the start-up gains end, supervisor rung, alternations in the current window,
  /// sign of the last saturated command, rho, activity mean m, activity variance a2 (8.)]. (eta, the estimated derivatives, is recomputed from
  /// eps and y_d at every step and is not part of it.)
  void get_state(double* v) const noexcept {
    for (int i = 0; i < 5; ++i) v[kOffEps + i] = eps_(i);
    for (int i = 0; i < 12; ++i) v[kOffFilters + i] = fx_(i);
    for (int i = 0; i < 64; ++i) v[kOffP + i] = p_(i);
    if (k_ > k_ident_)  // after the window the theta block is p4_
      for (int j = 0; j < 4; ++j)
        for (int i = 0; i < 4; ++i) v[kOffP + 8 * j + i] = p4_(i, j);
    for (int i = 0; i < 4; ++i) {
      v[kOffThetaHat + i] = theta_hat_(i);
      v[kOffThetaLs + i] = theta_ls_(i);
      v[kOffNu + i] = nu_(i);
      v[kOffThetaFb + i] = theta_fb_(i);
    }
    v[kOffYPrev] = y_prev_;
    v[kOffSinYPrev] = s_prev_;
    v[kOffUPrev] = u_prev_;
    v[kOffEPrev] = e_prev_;
    v[kOffWPrev] = w_prev_;
    v[kOffSamples] = static_cast<double>(k_);
    v[kOffFlags] = static_cast<double>(flags_);
    v[kOffFirst] = first_ ? 1.0 : 0.0;
    v[kOffStartEnd] = static_cast<double>(k_start_end_);
    v[kOffRung] = static_cast<double>(rung_);
    v[kOffSatCount] = static_cast<double>(sat_count_);
    v[kOffLastSatSign] = static_cast<double>(last_sat_sign_);
    v[kOffRho] = rho_;
    v[kOffActMean] = act_mean_;
    v[kOffActVar] = act_var_;
    v[kOffCommit] = k_commit_ == kNotCommitted ? -1.0 : static_cast<double>(k_commit_);
    v[kOffCalm] = static_cast<double>(calm_);
  }
  /// Inverse of get_state (validated by the caller with state_valid). Real-time safe.
  void set_state(const double* v) noexcept {
    for (int i = 0; i < 5; ++i) eps_(i) = v[kOffEps + i];
    for (int i = 0; i < 12; ++i) fx_(i) = v[kOffFilters + i];
    for (int i = 0; i < 64; ++i) p_(i) = v[kOffP + i];
    p4_ = p_.topLeftCorner<4, 4>();
    for (int i = 0; i < 4; ++i) {
      theta_hat_(i) = v[kOffThetaHat + i];
      theta_ls_(i) = v[kOffThetaLs + i];
      nu_(i) = v[kOffNu + i];
      theta_fb_(i) = v[kOffThetaFb + i];
    }
    y_prev_ = v[kOffYPrev];
    s_prev_ = v[kOffSinYPrev];
    u_prev_ = v[kOffUPrev];
    e_prev_ = v[kOffEPrev];
    w_prev_ = v[kOffWPrev];
    k_ = static_cast<std::int64_t>(v[kOffSamples]);
    flags_ = static_cast<std::int32_t>(v[kOffFlags]);
    first_ = v[kOffFirst] != 0.0;
    k_start_end_ = static_cast<std::int64_t>(v[kOffStartEnd]);
    rung_ = static_cast<int>(v[kOffRung]);
    sat_count_ = static_cast<std::int64_t>(v[kOffSatCount]);
    last_sat_sign_ = static_cast<int>(v[kOffLastSatSign]);
    rho_ = v[kOffRho];
    act_mean_ = v[kOffActMean];
    act_var_ = v[kOffActVar];
    k_commit_ = v[kOffCommit] < 0.0 ? kNotCommitted : static_cast<std::int64_t>(v[kOffCommit]);
    calm_ = static_cast<std::int64_t>(v[kOffCalm]);
  }
  /// The counters and booleans of a flat state are in range, theta_c4 > 0 (the
  /// feedback divides by it), rho in [0, 1] and the activity variance >= 0.
  static bool state_valid(const double* v) noexcept {
    auto count = [](double x) noexcept { return x >= 0.0 && x == std::floor(x) && x < 9.0e15; };
    const double f = v[kOffFlags];
    const double sign = v[kOffLastSatSign];
    return count(v[kOffSamples]) && count(f) && (f <= 3.0 || (f >= kFlagReducedGain && f <= kFlagReducedGain + 3.0)) &&
           (v[kOffFirst] == 0.0 || v[kOffFirst] == 1.0) && count(v[kOffStartEnd]) && count(v[kOffRung]) &&
           v[kOffRung] < kRungs && count(v[kOffSatCount]) && (sign == -1.0 || sign == 0.0 || sign == 1.0) &&
           v[kOffThetaFb + 3] > 0.0 && v[kOffRho] >= 0.0 && v[kOffRho] <= 1.0 && v[kOffActVar] >= 0.0 &&
           (v[kOffCommit] == -1.0 || count(v[kOffCommit])) && count(v[kOffCalm]);
  }

  /// Every member configure() sets, for export.hpp (the state is reset()'s).
  template <class V>
  void visit_data(V& v) noexcept {
    v(config_), v(obs_), v(kfb_start_), v(kfb_robust_), v(kfb_ident_), v(kfb_reject_);
    v(k_start_), v(k_blend_), v(k_grace_), v(k_window_), v(rung_scale_), v(fphi_), v(fg0_), v(fg1_), v(fc_);
    v(p0_), v(lam4_), v(lam_h_), v(drift_), v(half_dt_), v(p_trace_max_), v(schedule_), v(act_gain_);
    v(rho_rise_), v(rho_fall_), v(band_gain_), v(k_ident_), v(k_calm_), v(k_schedule_);
  }

  const Vec4& theta_hat() const noexcept { return theta_hat_; }
  /// The unconstrained least-squares estimate (theta_hat is its projection onto the box).
  const Vec4& theta_ls() const noexcept { return theta_ls_; }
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
  /// Disturbance-activity scheduling (8.): rho in [0, 1] (0: the identified gains, 1: the
  /// rejecting ones) and the activity a [N m].
  double rejection() const noexcept { return rho_; }
  double activity() const noexcept { return std::sqrt(act_var_); }
  /// The feedback model theta_c (3.).
  const Vec4& feedback_model() const noexcept { return theta_fb_; }
  /// Information gate (9.): max over theta1, theta3 (if with_load), theta4 of sqrt(P_ii / P_ii(0)); the
  /// feedback model is committed at <= kGateRatio, followed in the window at <= kFollowRatio (without theta3).
  double information_ratio(bool with_load = true) const noexcept {
    const Mat4 p = covariance();
    double worst = 0.0;
    for (int i = 0; i < 4; ++i) {
      if (i == 1 || (i == 2 && !with_load)) continue;
      const double prior = kStartPrior * p0_(i, i);
      const double r = prior > 0.0 ? std::sqrt(std::max(p(i, i), 0.0) / prior) : 0.0;
      worst = r > worst ? r : worst;
    }
    return worst;
  }
  /// True once the feedback model has been committed (9.); the sample of the commit.
  bool committed() const noexcept { return k_commit_ != kNotCommitted && k_ >= k_commit_; }
  /// Least-squares covariance of theta (the theta block of P).
  Mat4 covariance() const noexcept { return k_ > k_ident_ ? p4_ : Mat4(p_.topLeftCorner<4, 4>()); }
  const ControllerConfig& config() const noexcept { return config_; }

 private:
  // The sections of step (the header's numbers).

  // 1.: y_d at t_k + h/2 (the centre of the zero-order hold), the Taylor shift of y_d^(0..4) at t_k.
  void shift_ahead(const double* yd, double* yd_ahead) const noexcept {
    const double hh = half_dt_;
    yd_ahead[4] = yd[4];
    yd_ahead[3] = yd[3] + hh * yd[4];
    yd_ahead[2] = yd[2] + hh * (yd[3] + 0.5 * hh * yd[4]);
    yd_ahead[1] = yd[1] + hh * (yd[2] + 0.5 * hh * (yd[3] + hh / 3.0 * yd[4]));
    yd_ahead[0] = yd[0] + hh * (yd[1] + 0.5 * hh * (yd[2] + hh / 3.0 * (yd[3] + 0.25 * hh * yd[4])));
  }

  // 2. and 4.: the observer and the regression filters advance to sample k (or start on it); returns
  // the regressor phi of 4.
  Vec4 advance_filters(double y, double e) noexcept {
    const double sy = std::sin(y);
    if (first_) {
      // observer: the measured error, nothing else known; regression filters at rest (u = 0)
      eps_.setZero();
      eps_(0) = e;
      fx_.setZero();
      fx_(0, 0) = y;
      fx_(0, 1) = sy;
    } else {
      ObserverDisc blend;
      const ObserverDisc& o = current_observer(&blend);
      eps_ = (o.phi * eps_).eval() + o.g0l * e_prev_ + o.g1l * (e - e_prev_) + o.g0e4 * w_prev_;
      const Eigen::Matrix<double, 1, 3> w(y_prev_, s_prev_, u_prev_);
      const Eigen::Matrix<double, 1, 3> dw(y - y_prev_, sy - s_prev_, 0.0);
      fx_ = (fphi_ * fx_).eval() + fg0_ * w + fg1_ * dw;
    }
    e_prev_ = e;
    y_prev_ = y;
    s_prev_ = sy;
    return Vec4(fx_(2, 0), fx_(2, 1), fx_(0, 1), lam4_ * y - fc_.dot(fx_.col(0)));
  }

  // 4. and 9.: the least-squares update on phi, its projection, and the feedback model theta_c
  // (followed during the window, committed by the information gate).
  void update_estimate(const Vec4& phi) noexcept {
    if (k_ <= k_ident_) {
      // identification window: [theta, nu] with the filters' free response psi (4.)
      const double lt = lam_h_ * static_cast<double>(k_);
      const double ex = std::exp(-lt);
      Vec8 phi8;
      phi8 << phi, ex, ex * lt, ex * lt * lt * 0.5, ex * lt * lt * lt * (1.0 / 6.0);
      Vec8 dx;
      if (ls_update(fx_(0, 2) - theta_ls_.dot(phi) - nu_.dot(phi8.tail<4>()), phi8, &p_, &dx)) {
        theta_ls_ += dx.head<4>();
        nu_ += dx.tail<4>();
      }
      if (k_ == k_ident_) p4_ = p_.topLeftCorner<4, 4>();  // nu is dropped: theta's block goes on alone
    } else {
      Vec4 dx;
      if (ls_update(fx_(0, 2) - theta_ls_.dot(phi), phi, &p4_, &dx)) {
        theta_ls_ += dx;
        const double tr = p4_.trace();
        if (tr > p_trace_max_) p4_ *= p_trace_max_ / tr;
      }
    }
    theta_hat_ = theta_ls_.cwiseMax(config_.theta_min).cwiseMin(config_.theta_max);
    if (theta_hat_ != theta_ls_) flags_ |= kFlagProjection;
    // the feedback model follows the estimate during the identification window while the data
    // determine it (3., 9.), and is committed at the first determined sample after the window
    if (k_ >= k_schedule_ && k_ <= k_ident_ && information_ratio(false) <= kFollowRatio)
      theta_fb_ = theta_hat_;
    if (k_ > k_ident_ && k_commit_ == kNotCommitted && information_ratio() <= kGateRatio) {
      theta_fb_ = theta_hat_;
      k_commit_ = k_;
      rung_ = 0;  // the supervisor's cause, an undetermined feedback model, is gone
      sat_count_ = 0;
    }
  }

  // 5., 7. and 8.: the feedback k . eps^[1..4] with the gains of this sample.
  double feedback(double u_ff, double model, double th4) const noexcept {
    // feedback gains: robust until the end of the identification window, then blended to the
    // identified ones over k_blend samples (7.), those interpolated by rho toward the
    // rejecting ones (8.); on top, the start-up ones until k_start_end, then blended to those
    // over k_blend samples (5.)
    Vec4 kfb = kfb_robust_;
    if (k_ > k_commit_) {
      const Vec4 kid = rho_ > 0.0 ? Vec4(kfb_ident_ + rho_ * (kfb_reject_ - kfb_ident_)) : kfb_ident_;
      const double r = k_ < k_commit_ + k_blend_
                           ? static_cast<double>(k_ - k_commit_) / static_cast<double>(k_blend_)
                           : 1.0;
      kfb += r * (kid - kfb_robust_);
    }
    double fb = kfb.dot(eps_.head<4>());
    if (k_ < k_start_end_ + k_blend_) {
      const double r =
          k_ <= k_start_end_ ? 1.0 : static_cast<double>(k_start_end_ + k_blend_ - k_) / static_cast<double>(k_blend_);
      const double mixed = (kfb + r * (kfb_start_ - kfb)).dot(eps_.head<4>());
      // the start-up gains only where their command fits the limit (else the others)
      if (std::abs(u_ff + model - th4 * (mixed + eps_(4))) <= config_.torque_limit) fb = mixed;
    }
    return fb;
  }

  // 6.: the limit-cycle supervisor (after the saturated start).
  void supervise(double command, double applied, double u_ff) noexcept {
    const double limit = config_.torque_limit;
    if (applied != command) {
      calm_ = 0;
      const int sign = command > 0.0 ? 1 : -1;
      // saturated at the opposite limit: one alternation (not where the reference itself asks for more)
      if (sign == -last_sat_sign_ && std::abs(u_ff) <= limit) ++sat_count_;
      last_sat_sign_ = sign;
      if (sat_count_ >= kMinAlternations) {  // a limit cycle: one rung down at once
        if (rung_ < kRungs - 1) ++rung_;
        sat_count_ = 0;
      }
    } else if (rung_ > 0 && ++calm_ >= k_calm_) {  // calm again: one rung back (no latching)
      --rung_;
      calm_ = 0;
    }
    if (k_ % k_window_ == 0) sat_count_ = 0;
  }

  ControllerConfig config_{};
  struct ObserverDisc {  // exact discretization of the observer (see configure)
    Mat5 phi = Mat5::Identity();
    Vec5 g0l = Vec5::Zero(), g1l = Vec5::Zero(), g0e4 = Vec5::Zero();
    template <class V>
    void visit_data(V& v) noexcept {
      v(phi), v(g0l), v(g1l), v(g0e4);
    }
  };
  enum { kObsIdent = 0, kObsStart = 1, kObsRobust = 2, kObsReject = 3 };
  /// The observer that runs: the start-up one until k_start_end, the robust one until the
  /// end of the identification window, then the identified one (7.).
  int observer_index() const noexcept {
    return k_ < k_start_end_ ? kObsStart : (k_ <= k_commit_ ? kObsRobust : kObsIdent);
  }
  /// The observer of this sample: obs_[observer_index()]; after the window with rho > 0 its
  /// interpolation toward the rejecting one (8.); over the k_blend samples after the start-up
  /// gains end, the interpolation from the start-up observer to that (5.). Interpolated
  /// matrices are written to *scratch (Phi, G0 L, G1 L, G0 e4 are affine in L to first order
  /// in h, so the interpolation is the observer of the interpolated gains to that order).
  const ObserverDisc& current_observer(ObserverDisc* scratch) const noexcept {
    const int i = observer_index();
    if (i == kObsStart) return obs_[i];
    const bool start_blend = k_ < k_start_end_ + k_blend_;
    if ((i != kObsIdent || rho_ <= 0.0) && !start_blend) return obs_[i];
    *scratch = obs_[i];
    if (i == kObsIdent && rho_ > 0.0) lerp(obs_[kObsReject], rho_, scratch);
    if (start_blend) {
      const double r = static_cast<double>(k_start_end_ + k_blend_ - k_) / static_cast<double>(k_blend_);
      lerp(obs_[kObsStart], r, scratch);
    }
    return *scratch;
  }
  /// *o += r (b - *o).
  static void lerp(const ObserverDisc& b, double r, ObserverDisc* o) noexcept {
    o->phi += r * (b.phi - o->phi);
    o->g0l += r * (b.g0l - o->g0l);
    o->g1l += r * (b.g1l - o->g1l);
    o->g0e4 += r * (b.g0e4 - o->g0e4);
  }
  /// One sample of the activity measure and of rho (8.); th4 = theta_c4.
  void update_activity(double th4) noexcept {
    const double d_raw = th4 * eps_(4);
    if (k_ == k_commit_ + 1) act_band_ = act_mean_ = d_raw;  // a constant does not count
    act_band_ += band_gain_ * (d_raw - act_band_);  // the band of disturbances, not the noise of sigma^
    const double d = act_band_;
    act_mean_ += act_gain_ * (d - act_mean_);
    const double dev = d - act_mean_;
    act_var_ += act_gain_ * (dev * dev - act_var_);
    const double lo = config_.aof.activity_low, hi = config_.aof.activity_high;
    double target = (std::sqrt(act_var_) - lo) / (hi - lo);
    target = target < 0.0 ? 0.0 : (target > 1.0 ? 1.0 : target);
    if (k_ < k_commit_ + k_blend_) target = 0.0;  // the blend to the identified gains first
    rho_ += (target > rho_ ? rho_rise_ : rho_fall_) * (target - rho_);
    if (rho_ > 0.5 && k_ < k_start_end_) k_start_end_ = k_;  // the start-up gains end (5.)
  }
  /// nu = 0 with covariance kNuVariance I, uncorrelated with theta (reset, restart).
  void restart_free_response() noexcept {
    nu_.setZero();
    p_.topRightCorner<4, 4>().setZero();
    p_.bottomLeftCorner<4, 4>().setZero();
    p_.bottomRightCorner<4, 4>() = Mat4::Identity() * kNuVariance;
  }
  /// One least-squares (Kalman filter) update on the prediction error err with regressor phi
  /// and covariance *p (the 8x8 one of the window or the 4x4 one after it, 4.): outside the dead
  /// zone, the random walk, g = P phi / (1 + phi^T P phi), *dx = g (err - delta sign(err)),
  /// P -= g phi^T P; returns false (nothing changed) inside it.
  template <int N>
  bool ls_update(double err, const Eigen::Matrix<double, N, 1>& phi, Eigen::Matrix<double, N, N>* p,
                 Eigen::Matrix<double, N, 1>* dx) const noexcept {
    const double dz = config_.aof.dead_zone;
    if (!(std::abs(err) > dz)) return false;
    err -= std::copysign(dz, err);
    drift(*p);
    const Eigen::Matrix<double, N, 1> pphi = *p * phi;
    const Eigen::Matrix<double, N, 1> gain = pphi / (1.0 + phi.dot(pphi));
    *dx = gain * err;
    *p -= gain * pphi.transpose();
    return true;
  }
  /// Random walk along the load direction v = [0, theta_c2 / theta_c3, 1, 0] (4.) on the theta
  /// block of p (the 8x8 covariance of the window or the 4x4 one after it).
  template <typename P>
  void drift(P& p) const noexcept {
    const double r = theta_fb_(2) != 0.0 ? theta_fb_(1) / theta_fb_(2) : 0.0;  // Mgl = 0: theta3 alone
    const double q = drift_ * p0_(2, 2);
    p(1, 1) += q * r * r;
    p(1, 2) += q * r;
    p(2, 1) += q * r;
    p(2, 2) += q;
  }
  /// Gains on [e, e', e'', e'''] of (s + w)^4.
  static Vec4 chain_gains(double w) noexcept { return Vec4(w * w * w * w, 4.0 * w * w * w, 6.0 * w * w, 4.0 * w); }
  /// Gains on [e, e', e'', e'''] of the 4th-order Butterworth polynomial of radius w.
  static Vec4 butterworth_gains(double w) noexcept {
    return Vec4(w * w * w * w, kButter4[2] * w * w * w, kButter4[1] * w * w, kButter4[0] * w);
  }
  /// Observer with poles (s + wo)^5 (L_i = C(5, i) wo^i) or, if butterworth, the 5th-order
  /// Butterworth pattern of radius wo (L_i = c_i wo^i); discretized for e linear between
  /// samples, w held.
  static bool discretize_observer(double wo, double h, bool butterworth, ObserverDisc* out) noexcept {
    Vec5 l;
    double binom = 1.0, power = 1.0;
    for (int i = 1; i <= kN; ++i) {
      binom = binom * (kN - i + 1) / i;
      power *= wo;
      l(i - 1) = (butterworth ? kButter5[i - 1] : binom) * power;
    }
    Mat5 a0 = Mat5::Zero();
    for (int i = 0; i < kN - 1; ++i) a0(i, i + 1) = 1.0;
    a0.col(0) = -l;
    Eigen::Matrix<double, 3 * kN, 3 * kN> m = Eigen::Matrix<double, 3 * kN, 3 * kN>::Zero();
    m.template block<kN, kN>(0, 0) = a0 * h;
    m.template block<kN, kN>(0, kN) = Mat5::Identity() * h;
    m.template block<kN, kN>(kN, 2 * kN) = Mat5::Identity();
    const Eigen::Matrix<double, 3 * kN, 3 * kN> e = expm(m);  // expm.hpp: heap-free
    const Mat5 g0 = e.template block<kN, kN>(0, kN), g1 = e.template block<kN, kN>(0, 2 * kN);
    out->phi = e.template block<kN, kN>(0, 0);
    out->g0l.noalias() = g0 * l;
    out->g1l.noalias() = g1 * l;
    out->g0e4 = g0.col(3);
    return out->phi.allFinite() && g0.allFinite() && g1.allFinite();
  }
  ObserverDisc obs_[4]{};  // [kObsIdent], [kObsStart], [kObsRobust], [kObsReject]
  Vec4 kfb_start_ = Vec4::Zero();
  Vec4 kfb_robust_ = Vec4::Zero(), kfb_ident_ = Vec4::Zero(), kfb_reject_ = Vec4::Zero();
  std::int64_t k_start_ = 0, k_blend_ = 0, k_grace_ = 0;
  std::int64_t k_start_end_ = 0;  // sample at which the start-up gains end (k_start_, or earlier on saturation)
  std::int64_t k_window_ = 1, sat_count_ = 0;  // window length; alternations in the current window
  int last_sat_sign_ = 0;                        // sign of the last saturated command (0: none yet)
  double rung_scale_[kRungs] = {1.0, 1.0, 1.0, 1.0};
  int rung_ = 0;  // limit-cycle supervisor rung
  Mat4 fphi_ = Mat4::Identity();
  Vec4 fg0_ = Vec4::Zero(), fg1_ = Vec4::Zero();
  Vec4 fc_ = Vec4::Zero();
  Mat4 p0_ = Mat4::Zero();
  double lam4_ = 0.0;
  double lam_h_ = 0.0;  // lambda h
  double drift_ = 0.0;
  double half_dt_ = 0.0;
  double p_trace_max_ = 0.0;
  bool schedule_ = false;    // 8. runs (both identified patterns configured)
  double act_gain_ = 0.0;    // kActivityRate h
  double rho_rise_ = 0.0, rho_fall_ = 0.0;  // h / kRhoRise, h / kRhoFall
  double rho_ = 0.0;         // disturbance-activity schedule (8.)
  double act_mean_ = 0.0, act_var_ = 0.0;
  double act_band_ = 0.0;    // d^ low-passed at kActivityBand
  double band_gain_ = 0.0;   // kActivityBand h
  Vec5 eps_ = Vec5::Zero();   // [e, e', e'', e''', sigma] estimate
  Vec4 eta_ = Vec4::Zero();   // [y, y', y'', y'''] estimate
  Mat43 fx_ = Mat43::Zero();  // F[y], F[sin y], F[u] and their derivatives
  Mat8 p_ = Mat8::Zero();     // covariance of [theta, nu] (identification window)
  Mat4 p4_ = Mat4::Zero();    // covariance of theta after the window
  Vec4 theta_hat_ = Vec4::Zero();
  Vec4 theta_ls_ = Vec4::Zero();  // unconstrained least-squares estimate
  Vec4 nu_ = Vec4::Zero();        // free-response coefficients (identification window)
  Vec4 theta_fb_ = Vec4::Zero();
  double y_prev_ = 0.0, s_prev_ = 0.0, u_prev_ = 0.0, e_prev_ = 0.0, w_prev_ = 0.0;
  std::int64_t k_ = 0;           // samples since reset
  std::int64_t k_ident_ = 0;     // last sample of the identification window
  static constexpr std::int64_t kNotCommitted = std::numeric_limits<std::int64_t>::max() / 4;
  std::int64_t k_commit_ = kNotCommitted;  // sample at which the feedback model was committed (9.)
  std::int64_t k_calm_ = 1, calm_ = 0;     // supervisor: samples without saturation before a rung back

  std::int64_t k_schedule_ = 0;  // first sample at which theta_c follows theta_hat
  std::int32_t flags_ = 0;
  bool first_ = true;
};

}  // namespace flexjoint
