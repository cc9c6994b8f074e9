// flexjoint: the least-squares parameter estimator on the filtered regression of
// the flexible joint (the estimator of aof.hpp, section 4., as its own block),
// with optional friction regressors and an information measure for gating.
// NumPy reference: python/tests/verification/estimator.py.
//
// Model (eq. 1 with motor-side friction), flat in y = q1, linear in theta:
//   theta4 y'''' + theta1 y'' + theta2 (sin y)'' + theta3 sin y
//       + theta5 y' + theta6 tanh(v / v_c) = u - d,
//   theta = [I + J, Mgl J / K, Mgl, I J / K, b, Fc]   (NTheta = 6; NTheta = 4: the first four)
// b the total viscous friction (link + motor: at the frequencies of a stiff joint
// q2' = y' + O(1/K)), Fc the motor Coulomb friction, regularized by tanh with
// velocity v_c, v the motor velocity (an estimate the caller supplies, e.g. an
// observer's q2').
//
// 1. Regression filters. F(s) = lambda^4 / (s + lambda)^4 (unit DC gain), in
//    controllable canonical form (state [F, F', F'', F'''] of the channel), one
//    channel each for y, sin y, u and (NTheta = 6) c = tanh(v / v_c). Exact
//    discretization, from one 6x6 matrix exponential, for inputs linear between
//    samples (y, sin y, c) or held (u, the applied torque):
//      f_k = Phi f_{k-1} + G0 w_{k-1} + G1 (w_k - w_{k-1}).
//    The filters start at rest at the first sample (y, sin y channels at their
//    first value, u and c at zero).
//      F[u] = theta^T phi + nu^T psi(t) - F[d],
//      phi = [s^2 F[y], s^2 F[sin y], F[sin y], s^4 F[y], s F[y], F[c]],
//    s^4 F[y] = lambda^4 y - fc . f_y (the filter's own equation), fc = [lambda^4,
//    4 lambda^3, 6 lambda^2, 4 lambda].
// 2. Free response. The joint does not start at rest: the filters' free response
//    is in the span of psi_j(t) = e^{-lambda t} (lambda t)^j / j!, j = 0..3 (Laplace:
//    F(s) times a polynomial of degree 3). Its coefficients nu are estimated beside
//    theta during the identification window lambda t <= kIdentLambdaTimes, at whose
//    end psi_3 = 1.7e-4 and nu is dropped.
// 3. Least squares as a Kalman filter on [theta, nu] (in units of the prediction-
//    error variance): P(0) = diag(kStartPrior P0, kNuVariance I),
//      eps_p = F[u] - theta_ls^T phi - nu^T psi,
//      g = P phi / (1 + phi^T P phi),  x += g eps_p,  P -= g phi^T P,
//    with a dead zone delta (the update uses eps_p - delta sign(eps_p) when
//    abs(eps_p) > delta; inside it nothing moves, P neither); after the window the
//    theta block alone, with trace(P) <= trace(P0).
// 4. Load changes: a random walk along the direction a change of Mgl moves theta,
//    v = [0, r, 1, 0, ...], r = theta2 / theta3 of a model the caller names (aof: its
//    feedback model; r = 0 when theta3 = 0): P += (h / T_f) P0_3 v v^T before each
//    update (outside the dead zone).
// 5. Projection. theta_ls is the unconstrained estimate; theta_hat its projection
//    onto [theta_min, theta_max] (finite bounds; theta_hat(0) = theta0 projected).
//    Projecting the estimator's own state made the start-up estimates bang between
//    the bounds (measured for the aof).
// 6. Information measure (gating). m2, the running mean square of the prediction
//    error eps_p (rate 1 / kErrorRmsTime, from the first update), and
//      r_i = max(sqrt(P_ii) rms / w_i, sqrt(P_ii / P_ii(0))),
//    w_i the half-width of the box of theta_i: the first term is the posterior
//    standard deviation relative to the box (P is in units of the error variance),
//    the second the fraction of the prior's standard deviation the data have left
//    (a window without excitation leaves P at its prior; there the first term alone
//    would read small whenever the error is small, e.g. at rest). r_i = 0 for a
//    parameter whose box or prior is empty (not estimated). identified() is
//    max_i r_i <= the threshold (a parameter).
//
// Sampled order at t_k: the filters advance to t_k with y_k (and c_k), the torque
// held over [t_{k-1}, t_k); the least squares; the projection. For NTheta = 4 the
// arithmetic is the aof's operation by operation (test_estimator checks it bit for
// bit against Aof). Scalar: the loop's type (float for a Cortex-M4F build; the
// configuration is computed in double and rounded once). step() is noexcept, O(1),
// no heap.
#pragma once

#include <cmath>
#include <cstdint>

#include "flexjoint/expm.hpp"
#include "flexjoint/status.hpp"
#include "flexjoint/types.hpp"
#include "flexjoint/validation.hpp"

namespace flexjoint {

/// Configuration of EstimatorT<Scalar, N> (double: configure rounds it once).
template <int N>
struct EstimatorParams {
  using VecN = Eigen::Matrix<double, N, 1>;
  double regressor_bandwidth = 5.0;  ///< lambda [rad/s] > 0, <= pi/dt
  double forgetting_time = 20.0;     ///< T_f [s] > 0 (inf: no random walk)
  double dead_zone = 0.0;            ///< delta [N m] >= 0
  VecN covariance = VecN::Zero();    ///< diagonal of P0 >= 0 (units of the error variance)
  VecN theta_min = VecN::Zero();     ///< box, finite, theta_min <= theta_max
  VecN theta_max = VecN::Zero();
  VecN theta0 = VecN::Zero();        ///< theta_hat(0) (projected onto the box), finite
  double coulomb_velocity = 0.01;    ///< v_c [rad/s] > 0 of tanh(v / v_c) (N = 6)
  double identified_threshold = 0.1; ///< identified() when max_i r_i <= it; > 0

  /// The members, for export.hpp.
  template <class V>
  void visit_data(V& v) noexcept {
    v(regressor_bandwidth), v(forgetting_time), v(dead_zone), v(covariance), v(theta_min), v(theta_max);
    v(theta0), v(coulomb_velocity), v(identified_threshold);
  }

  Status validate(double dt, const char* prefix, Diagnostic* diag) const noexcept {
    char name[48];  // check_each appends "[i]" into 64 bytes
    auto key = [&](const char* k) noexcept {
      std::snprintf(name, sizeof name, "%s.%s", prefix, k);
      return static_cast<const char*>(name);
    };
    if (Status s = check_positive(regressor_bandwidth, key("regressor_bandwidth"), diag); s != Status::ok) return s;
    if (regressor_bandwidth * dt > 3.141592653589793)
      return fail(diag, Status::out_of_range, "%s = %g rad/s must not exceed the Nyquist rate pi/dt = %g rad/s",
                  key("regressor_bandwidth"), regressor_bandwidth, 3.141592653589793 / dt);
    if (std::isnan(forgetting_time) || !(forgetting_time > 0.0))
      return fail(diag, std::isnan(forgetting_time) ? Status::not_finite : Status::non_positive,
                  "%s must be > 0 s (or inf: no forgetting) (got %g)", key("forgetting_time"), forgetting_time);
    if (Status s = check_non_negative(dead_zone, key("dead_zone"), diag); s != Status::ok) return s;
    if (Status s = check_each(covariance.data(), N, key("covariance"), diag, check_non_negative); s != Status::ok)
      return s;
    if (Status s = check_positive(coulomb_velocity, key("coulomb_velocity"), diag); s != Status::ok) return s;
    if (Status s = check_positive(identified_threshold, key("identified_threshold"), diag); s != Status::ok)
      return s;
    for (int i = 0; i < N; ++i) {
      if (!std::isfinite(theta_min(i)) || !std::isfinite(theta_max(i)) || !(theta_min(i) <= theta_max(i)))
        return fail(diag, Status::out_of_range, "%s: the box of theta%d must be finite with lower <= upper (got [%g, %g])",
                    prefix, i + 1, theta_min(i), theta_max(i));
      if (!std::isfinite(theta0(i)))
        return fail(diag, Status::not_finite, "%s: theta0[%d] must be finite (got %g)", prefix, i, theta0(i));
    }
    return Status::ok;
  }
};

template <typename Scalar, int N>
class EstimatorT {
  static_assert(N == 4 || N == 6, "theta has 4 entries (no friction) or 6 (viscous and Coulomb friction)");

 public:
  using S = Scalar;
  static constexpr int kTheta = N;
  static constexpr int kChannels = N == 6 ? 4 : 3;  ///< y, sin y, u (, tanh(v / v_c))
  static constexpr int kWindow = N + 4;             ///< [theta, nu] during the identification window
  using VecN = Eigen::Matrix<S, N, 1>;
  using MatN = Eigen::Matrix<S, N, N>;
  using VecW = Eigen::Matrix<S, kWindow, 1>;
  using MatW = Eigen::Matrix<S, kWindow, kWindow>;
  using Vec4S = Eigen::Matrix<S, 4, 1>;
  using Mat4S = Eigen::Matrix<S, 4, 4>;
  using Filters = Eigen::Matrix<S, 4, kChannels>;
  using Row = Eigen::Matrix<S, 1, kChannels>;

  /// Constants of aof.hpp 4., same values (Aof::kIdentLambdaTimes, kStartPrior, kNuVariance).
  static constexpr double kIdentLambdaTimes = 15.0;
  static constexpr double kStartPrior = 10.0;
  static constexpr double kNuVariance = 1.0e6;
  /// Time constant of the running mean square of the prediction error (6.) [s]: long
  /// against the regression filter (1 / lambda = 0.2 s at lambda = 5), short against
  /// an idle start.
  static constexpr double kErrorRmsTime = 1.0;

  /// Offsets of get_state / set_state (each a block of the sizes written beside it).
  enum : int {
    kOffFilters = 0,                               ///< 4 x kChannels, column-major
    kOffPWindow = kOffFilters + 4 * kChannels,     ///< kWindow x kWindow, column-major
    kOffP = kOffPWindow + kWindow * kWindow,       ///< N x N (after the window)
    kOffThetaHat = kOffP + N * N,                  ///< N
    kOffThetaLs = kOffThetaHat + N,                ///< N
    kOffNu = kOffThetaLs + N,                      ///< 4
    kOffYPrev = kOffNu + 4,                        ///< y, sin y, c of the last accepted sample
    kOffSPrev,
    kOffCPrev,
    kOffErrorMs,                                   ///< m2 (6.)
    kOffSamples,                                   ///< samples since reset / restart
    kOffFirst,                                     ///< 1: the next sample starts the filters
    kOffProjected,                                 ///< 1: theta_hat != theta_ls
    kStateSize
  };

  /// Validates and installs; on failure nothing changes. Not real-time (a matrix exponential).
  Status configure(const EstimatorParams<N>& p, double dt, const char* prefix, Diagnostic* diag) noexcept {
    if (Status s = p.validate(dt, prefix, diag); s != Status::ok) return s;
    if (Status s = check_positive(dt, "simulation.dt", diag); s != Status::ok) return s;
    EstimatorT next = *this;
    const double h = dt;
    const double lam = p.regressor_bandwidth;
    const double lam4 = lam * lam * lam * lam;
    const Eigen::Vector4d fc(lam4, 4.0 * lam * lam * lam, 6.0 * lam * lam, 4.0 * lam);
    Eigen::Matrix<double, 6, 6> mf = Eigen::Matrix<double, 6, 6>::Zero();
    for (int i = 0; i < 3; ++i) mf(i, i + 1) = h;
    mf.block<1, 4>(3, 0) = -fc.transpose() * h;
    mf(3, 4) = lam4 * h;
    mf(4, 5) = 1.0;
    const Eigen::Matrix<double, 6, 6> ef = expm(mf);  // the aof's (bit-identical filters); expm.hpp: heap-free
    if (!ef.allFinite()) return fail(diag, Status::internal, "%s: discretization is not finite for dt = %g", prefix, dt);
    next.fphi_ = ef.block<4, 4>(0, 0).cast<S>();
    next.fg0_ = ef.block<4, 1>(0, 4).cast<S>();
    next.fg1_ = ef.block<4, 1>(0, 5).cast<S>();
    next.fc_ = fc.cast<S>();
    next.lam4_ = static_cast<S>(lam4);
    next.lam_h_ = static_cast<S>(lam * h);
    const double tf = p.forgetting_time;
    next.drift_ = static_cast<S>(std::isfinite(tf) ? h / tf : 0.0);
    next.k_ident_ = static_cast<std::int64_t>(std::ceil(kIdentLambdaTimes / (lam * h)));
    next.p0_ = p.covariance.template cast<S>().asDiagonal();
    next.p_trace_max_ = static_cast<S>(p.covariance.sum());
    next.theta_min_ = p.theta_min.template cast<S>();
    next.theta_max_ = p.theta_max.template cast<S>();
    next.theta0_ = p.theta0.template cast<S>();
    next.inv_vc_ = static_cast<S>(1.0 / p.coulomb_velocity);
    next.threshold_ = static_cast<S>(p.identified_threshold);
    next.ms_gain_ = static_cast<S>(h / kErrorRmsTime);
    for (int i = 0; i < N; ++i) {
      const double w = 0.5 * (p.theta_max(i) - p.theta_min(i));
      next.inv_half_width_(i) = static_cast<S>(w > 0.0 ? 1.0 / w : 0.0);
      const double p_start = kStartPrior * p.covariance(i);
      next.inv_prior_(i) = static_cast<S>(p_start > 0.0 ? 1.0 / p_start : 0.0);
    }
    next.params_ = p;
    *this = next;
    reset();
    return Status::ok;
  }

  /// theta_hat = theta_ls = theta0 projected; P as in 3.; the filters start at the next
  /// sample. Real-time safe.
  void reset() noexcept {
    first_ = true;
    theta_hat_ = theta0_.cwiseMax(theta_min_).cwiseMin(theta_max_);
    theta_ls_ = theta_hat_;
    p_.setZero();
    p_.template topLeftCorner<N, N>() = S(kStartPrior) * p0_;
    pn_ = p_.template topLeftCorner<N, N>();
    restart_free_response();
    fx_.setZero();
    y_prev_ = s_prev_ = c_prev_ = S(0);
    err_ms_ = S(0);
    k_ = 0;
    projected_ = false;
  }

  /// The theta2 / theta3 ratio of the load direction (4.) for a model theta (0 when theta3 = 0).
  static S load_ratio(S theta2, S theta3) noexcept { return theta3 != S(0) ? theta2 / theta3 : S(0); }

  /// One sample: y_k [rad], the torque held over the period that ended [N m], the motor
  /// velocity estimate v_k [rad/s] (read for N = 6 only), the load-direction ratio r (4.).
  /// Returns true if theta_hat is a projection (theta_hat != theta_ls). Real-time safe.
  bool step(S y, S u_held, S v_motor, S r) noexcept {
    const S sy = std::sin(y);
    const S c = coulomb(v_motor);
    if (first_) {
      fx_.setZero();
      fx_(0, 0) = y;
      fx_(0, 1) = sy;
      if constexpr (N == 6) fx_(0, 3) = c;
    } else {
      Row w, dw;
      inputs(y_prev_, s_prev_, u_held, c_prev_, &w);
      inputs(y - y_prev_, sy - s_prev_, S(0), c - c_prev_, &dw);
      fx_ = (fphi_ * fx_).eval() + fg0_ * w + fg1_ * dw;
    }
    y_prev_ = y;
    s_prev_ = sy;
    c_prev_ = c;
    if (!first_) {
      ++k_;
      update(r);
    } else {
      projected_ = false;  // the first sample does not update (nor flag) theta, as the aof's
    }
    first_ = false;
    return projected_;
  }

  /// A sample without a usable reading: the filters advance one period with y (and c)
  /// held and u_held; theta and P keep their values. Before the first sample nothing
  /// moves. Real-time safe.
  void hold(S u_held) noexcept {
    if (first_) return;
    Row w;
    inputs(y_prev_, s_prev_, u_held, c_prev_, &w);
    fx_ = (fphi_ * fx_).eval() + fg0_ * w;
  }

  /// After a long gap: the filters restart at the next reading and a new identification
  /// window begins (a new, unknown free response); theta_hat, theta_ls and the theta block
  /// of P are kept. Real-time safe.
  void restart() noexcept {
    if (k_ > k_ident_) p_.template topLeftCorner<N, N>() = pn_;  // the window goes on from it
    first_ = true;
    k_ = 0;
    restart_free_response();
  }

  /// Every member configure() sets, for export.hpp (the state is reset()'s).
  template <class V>
  void visit_data(V& v) noexcept {
    v(params_), v(fphi_), v(fg0_), v(fg1_), v(fc_), v(p0_), v(theta_min_), v(theta_max_), v(theta0_);
    v(inv_half_width_), v(inv_prior_), v(lam4_), v(lam_h_), v(drift_), v(p_trace_max_), v(inv_vc_);
    v(threshold_), v(ms_gain_), v(k_ident_);
  }

  const VecN& theta_hat() const noexcept { return theta_hat_; }
  /// The unconstrained estimate (theta_hat is its projection onto the box).
  const VecN& theta_ls() const noexcept { return theta_ls_; }
  /// Free-response coefficients nu (2.; meaningful inside the window).
  const Vec4S& free_response() const noexcept { return nu_; }
  /// Covariance of theta (the theta block of P), units of the error variance.
  MatN covariance() const noexcept { return k_ > k_ident_ ? pn_ : MatN(p_.template topLeftCorner<N, N>()); }
  /// Running RMS of the prediction error (6.) [N m].
  S error_rms() const noexcept { return std::sqrt(err_ms_); }
  /// r_i of 6.: the relative uncertainty of theta_i (1 at the prior, 0: not estimated).
  S relative_std(int i) const noexcept {
    const S pii = k_ > k_ident_ ? pn_(i, i) : p_(i, i);
    const S pos = pii > S(0) ? std::sqrt(pii) : S(0);
    const S a = pos * std::sqrt(err_ms_) * inv_half_width_(i);
    const S b = std::sqrt(pii * inv_prior_(i));
    return a > b ? a : b;
  }
  /// max_i r_i <= identified_threshold (6.).
  bool identified() const noexcept {
    for (int i = 0; i < N; ++i)
      if (!(relative_std(i) <= threshold_)) return false;
    return true;
  }
  bool projected() const noexcept { return projected_; }
  /// Samples since reset / restart; the window is samples() <= window_samples().
  std::int64_t samples() const noexcept { return k_; }
  std::int64_t window_samples() const noexcept { return k_ident_; }
  bool in_window() const noexcept { return k_ <= k_ident_; }
  /// The regressor phi and the target F[u] of the last sample (1.).
  VecN regressor() const noexcept { return phi(y_prev_); }
  S target() const noexcept { return fx_(0, 2); }
  const Filters& filters() const noexcept { return fx_; }
  const EstimatorParams<N>& params() const noexcept { return params_; }

  void get_state(double* v) const noexcept {
    for (int i = 0; i < 4 * kChannels; ++i) v[kOffFilters + i] = static_cast<double>(fx_(i));
    for (int i = 0; i < kWindow * kWindow; ++i) v[kOffPWindow + i] = static_cast<double>(p_(i));
    for (int i = 0; i < N * N; ++i) v[kOffP + i] = static_cast<double>(pn_(i));
    for (int i = 0; i < N; ++i) {
      v[kOffThetaHat + i] = static_cast<double>(theta_hat_(i));
      v[kOffThetaLs + i] = static_cast<double>(theta_ls_(i));
    }
    for (int i = 0; i < 4; ++i) v[kOffNu + i] = static_cast<double>(nu_(i));
    v[kOffYPrev] = static_cast<double>(y_prev_);
    v[kOffSPrev] = static_cast<double>(s_prev_);
    v[kOffCPrev] = static_cast<double>(c_prev_);
    v[kOffErrorMs] = static_cast<double>(err_ms_);
    v[kOffSamples] = static_cast<double>(k_);
    v[kOffFirst] = first_ ? 1.0 : 0.0;
    v[kOffProjected] = projected_ ? 1.0 : 0.0;
  }
  /// Inverse of get_state (check state_valid first). Real-time safe.
  void set_state(const double* v) noexcept {
    for (int i = 0; i < 4 * kChannels; ++i) fx_(i) = static_cast<S>(v[kOffFilters + i]);
    for (int i = 0; i < kWindow * kWindow; ++i) p_(i) = static_cast<S>(v[kOffPWindow + i]);
    for (int i = 0; i < N * N; ++i) pn_(i) = static_cast<S>(v[kOffP + i]);
    for (int i = 0; i < N; ++i) {
      theta_hat_(i) = static_cast<S>(v[kOffThetaHat + i]);
      theta_ls_(i) = static_cast<S>(v[kOffThetaLs + i]);
    }
    for (int i = 0; i < 4; ++i) nu_(i) = static_cast<S>(v[kOffNu + i]);
    y_prev_ = static_cast<S>(v[kOffYPrev]);
    s_prev_ = static_cast<S>(v[kOffSPrev]);
    c_prev_ = static_cast<S>(v[kOffCPrev]);
    err_ms_ = static_cast<S>(v[kOffErrorMs]);
    k_ = static_cast<std::int64_t>(v[kOffSamples]);
    first_ = v[kOffFirst] != 0.0;
    projected_ = v[kOffProjected] != 0.0;
  }
  /// The counter and booleans of a flat state are in range, m2 >= 0.
  static bool state_valid(const double* v) noexcept {
    const double k = v[kOffSamples];
    return k >= 0.0 && k == std::floor(k) && k < 9.0e15 && (v[kOffFirst] == 0.0 || v[kOffFirst] == 1.0) &&
           (v[kOffProjected] == 0.0 || v[kOffProjected] == 1.0) && v[kOffErrorMs] >= 0.0;
  }

 private:
  S coulomb(S v) const noexcept {
    if constexpr (N == 6) return std::tanh(v * inv_vc_);
    (void)v;
    return S(0);
  }
  static void inputs(S y, S sy, S u, S c, Row* w) noexcept {
    if constexpr (N == 6) {
      *w << y, sy, u, c;
    } else {
      (void)c;
      *w << y, sy, u;
    }
  }
  /// phi of 1. from the filter states and y_k.
  VecN phi(S y) const noexcept {
    VecN f;
    if constexpr (N == 6) {
      f << fx_(2, 0), fx_(2, 1), fx_(0, 1), lam4_ * y - fc_.dot(fx_.col(0)), fx_(1, 0), fx_(0, 3);
    } else {
      f << fx_(2, 0), fx_(2, 1), fx_(0, 1), lam4_ * y - fc_.dot(fx_.col(0));
    }
    return f;
  }
  /// The least squares of 3. on sample k_ >= 1, then the projection (5.).
  void update(S r) noexcept {
    const VecN ph = phi(y_prev_);
    S err;
    if (k_ <= k_ident_) {
      // identification window: [theta, nu] with the filters' free response psi (2.)
      const S lt = lam_h_ * static_cast<S>(k_);
      const S ex = std::exp(-lt);
      VecW phiw;
      phiw << ph, ex, ex * lt, ex * lt * lt * S(0.5), ex * lt * lt * lt * (S(1) / S(6));
      VecW dx;
      err = fx_(0, 2) - theta_ls_.dot(ph) - nu_.dot(phiw.template tail<4>());
      if (ls_update(err, phiw, r, &p_, &dx)) {
        theta_ls_ += dx.template head<N>();
        nu_ += dx.template tail<4>();
      }
      if (k_ == k_ident_) pn_ = p_.template topLeftCorner<N, N>();  // nu dropped: theta's block goes on alone
    } else {
      VecN dx;
      err = fx_(0, 2) - theta_ls_.dot(ph);
      if (ls_update(err, ph, r, &pn_, &dx)) {
        theta_ls_ += dx;
        const S tr = pn_.trace();
        if (tr > p_trace_max_) pn_ *= p_trace_max_ / tr;
      }
    }
    err_ms_ += ms_gain_ * (err * err - err_ms_);
    theta_hat_ = theta_ls_.cwiseMax(theta_min_).cwiseMin(theta_max_);
    projected_ = theta_hat_ != theta_ls_;
  }
  /// One Kalman-filter update (3.) outside the dead zone, after the random walk (4.);
  /// returns false (nothing changed) inside it.
  template <int M>
  bool ls_update(S err, const Eigen::Matrix<S, M, 1>& phi, S r, Eigen::Matrix<S, M, M>* p,
                 Eigen::Matrix<S, M, 1>* dx) const noexcept {
    const S dz = static_cast<S>(params_.dead_zone);
    if (!(std::abs(err) > dz)) return false;
    err -= std::copysign(dz, err);
    drift(r, *p);
    const Eigen::Matrix<S, M, 1> pphi = *p * phi;
    const Eigen::Matrix<S, M, 1> gain = pphi / (S(1) + phi.dot(pphi));
    *dx = gain * err;
    *p -= gain * pphi.transpose();
    return true;
  }
  template <typename P>
  void drift(S r, P& p) const noexcept {
    const S q = drift_ * p0_(2, 2);
    p(1, 1) += q * r * r;
    p(1, 2) += q * r;
    p(2, 1) += q * r;
    p(2, 2) += q;
  }
  /// nu = 0 with covariance kNuVariance I, uncorrelated with theta.
  void restart_free_response() noexcept {
    nu_.setZero();
    p_.template topRightCorner<N, 4>().setZero();
    p_.template bottomLeftCorner<4, N>().setZero();
    p_.template bottomRightCorner<4, 4>() = Mat4S::Identity() * S(kNuVariance);
  }

  EstimatorParams<N> params_{};
  Mat4S fphi_ = Mat4S::Identity();
  Vec4S fg0_ = Vec4S::Zero(), fg1_ = Vec4S::Zero(), fc_ = Vec4S::Zero();
  MatN p0_ = MatN::Zero();
  VecN theta_min_ = VecN::Zero(), theta_max_ = VecN::Zero(), theta0_ = VecN::Zero();
  VecN inv_half_width_ = VecN::Zero(), inv_prior_ = VecN::Zero();
  S lam4_ = S(0), lam_h_ = S(0), drift_ = S(0), p_trace_max_ = S(0);
  S inv_vc_ = S(0), threshold_ = S(0.1), ms_gain_ = S(0);
  std::int64_t k_ident_ = 0;
  // state
  Filters fx_ = Filters::Zero();
  MatW p_ = MatW::Zero();  // covariance of [theta, nu] (window)
  MatN pn_ = MatN::Zero(); // covariance of theta after the window
  VecN theta_hat_ = VecN::Zero(), theta_ls_ = VecN::Zero();
  Vec4S nu_ = Vec4S::Zero();
  S y_prev_ = S(0), s_prev_ = S(0), c_prev_ = S(0);
  S err_ms_ = S(0);
  std::int64_t k_ = 0;
  bool first_ = true;
  bool projected_ = false;
};

/// The aof's estimator (no friction) and the friction one, in double.
using Estimator4 = EstimatorT<double, 4>;
using Estimator6 = EstimatorT<double, 6>;

}  // namespace flexjoint
