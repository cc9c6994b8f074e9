// flexjoint: adaptive dynamic surface control with K-filters (eq. 15-30,
// corrected in the paper notes). Reads y = q1 only.
//
//   s1 = y - y_d
//   psi = [phi1_2, phi2_2, phi3_2, l1 s1 + omega_2 - y_d']          (eq. 16)
//   s1' = b0 (v2 + theta^T psi) - l1 s1 + z~2                        (eq. 15, corrected)
//   v2_bar = -theta_hat^T psi                                        (eq. 17)
//   theta_hat' = Lambda psi s1 - Lambda eta theta_hat                (eq. 18)
//   tau2 v2d' + v2d = v2_bar, s2 = v2 - v2d, v3_bar = -l2 s2 + k2 v1 + v2d'   (eq. 19-22)
//   tau3 v3d' + v3d = v3_bar, s3 = v3 - v3d, v4_bar = -l3 s3 + k3 v1 + v3d'   (eq. 23-26)
//   tau4 v4d' + v4d = v4_bar, s4 = v4 - v4d, u = -l4 s4 + k4 v1 + v4d' - Delta (eq. 27-30)
// theta = [a1/b0, a2/b0, a3/b0, 1/b0]; filters start at rest (vid(0) = vi_bar(0)).
//
// Sampled-data order at sample k (y_k read at t_k):
//  1. K-filters advanced from t_{k-1} to t_k with y_{k-1}, y_k and the torque
//     u_{k-1} held over the period (see kfilters.hpp);
//  2. theta_hat_k by the trapezoidal rule (A-stable, O(h^2)) on eq. (18):
//     theta_k = theta_{k-1} + h/2 [Lambda (g_{k-1} + g_k) - Lambda eta (theta_{k-1} + theta_k)],
//     g = psi s1, solved for theta_k (Lambda is diagonal);
//  3. the three surfaces in order, each filter advanced with its input at t_k
//     (lowpass.hpp), which needs only quantities already known at t_k;
//  4. u_k, checked finite, clamped to +-torque_limit.
//
// Practical extensions (all off with the defaults, which are the paper's):
//  - torque limit with anti-windup: the K-filter v is driven by the applied
//    (clamped) torque, so z_hat stays the estimate of the real plant, and the
//    adaptation pauses (only the leakage acts) for the sample after a clamped
//    one, so theta_hat does not integrate the error the limit causes;
//  - projection: after each update theta_hat is clamped to [theta_min,
//    theta_max] (box projection of the discrete update);
//  - K-filters started at rest for the first measured y (KFilterInit::rest).
//
// Scalar: the type of the loop's arithmetic (double; float for the Cortex-M4F
// build). The configuration stays double; configure() computes every
// coefficient in double and rounds it to Scalar once.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

#include "flexjoint/canonical.hpp"
#include "flexjoint/controller_config.hpp"
#include "flexjoint/flags.hpp"
#include "flexjoint/kfilters.hpp"
#include "flexjoint/lowpass.hpp"
#include "flexjoint/types.hpp"

namespace flexjoint {

template <typename Scalar>
class AdscT {
 public:
  using S = Scalar;

  /// Bits of flags().
  enum : std::int32_t { kFlagSaturated = flag::saturated, kFlagProjection = flag::projection };

  /// Smallest theta_hat4 used to turn theta_hat into parameters for the
  /// logged state estimate (b0_hat = 1/max(theta_hat4, floor) <= 1000).
  static constexpr S kTheta4Floor = S(1e-3);

  /// Validates (kind is ignored) and installs; on failure nothing changes.
  /// States are kept: call reset() to start at rest. No heap use.
  Status configure(const ControllerConfig& config, double dt, Diagnostic* diag) noexcept {
    ControllerConfig c = config;
    c.kind = ControllerKind::adsc;
    if (Status s = c.validate(dt, diag); s != Status::ok) return s;
    AdscT next = *this;
    if (Status s = next.kfilters_.configure(c.observer, dt, diag); s != Status::ok) return s;
    for (int i = 0; i < 3; ++i) {
      if (Status s = next.filters_[i].configure(c.filter_time_constants(i), dt, kFilterTimeConstantNames[i], diag); s != Status::ok)
        return s;
    }
    next.config_ = c;
    constexpr double inf = std::numeric_limits<double>::infinity();
    next.bounded_ = (c.theta_min.array() > -inf).any() || (c.theta_max.array() < inf).any();
    const double h = dt;
    for (int i = 0; i < 4; ++i) {
      const double le = 0.5 * h * c.adaptation_gains(i) * c.leakage;
      next.theta_decay_(i) = static_cast<S>((1.0 - le) / (1.0 + le));
      next.theta_gain_(i) = static_cast<S>(0.5 * h * c.adaptation_gains(i) / (1.0 + le));
    }
    next.k_ = c.observer.gains.cast<S>();
    next.l_ = c.surface_gains.cast<S>();
    next.theta0_ = c.theta0.cast<S>();
    next.theta_min_ = c.theta_min.cast<S>();
    next.theta_max_ = c.theta_max.cast<S>();
    next.robust_term_ = static_cast<S>(c.robust_term);
    next.torque_limit_ = static_cast<S>(c.torque_limit);
    *this = next;
    return Status::ok;
  }

  /// Back to the initial state: K-filters zero, theta_hat = theta0, the
  /// surface filters start at rest at the next sample. Real-time safe.
  void reset() noexcept {
    first_ = true;
    restarted_ = false;
    // The filters restart on the first sample anyway; clearing them here keeps
    // no stale (possibly non-finite, after a fault) value in the state.
    kfilters_.reset(S(0));
    for (auto& f : filters_) f.start(S(0));
    theta_hat_ = theta0_;
    u_prev_ = S(0);
    saturated_ = false;
    flags_ = 0;
    g_prev_.setZero();
    s_.setZero();
  }

  /// u_k from the measured y_k = q1 [rad] and the reference y_d, y_d' at t_k.
  /// Writes u [N m]; Status::controller_fault (u set to 0) if it is not finite.
  /// Real-time safe: no allocation, no exception, O(1).
  Status step(S y, S yd, S yd_dot, S* u) noexcept {
    const Vec4T<S>& k = k_;
    const Vec4T<S>& l = l_;
    if (!first_) {
      kfilters_.update(y, u_prev_);
    } else if (config_.kfilter_init == KFilterInit::rest || restarted_) {
      kfilters_.reset_at_rest(y);
    } else {
      kfilters_.reset(y);
    }
    const Mat45T<S>& xi = kfilters_.states();
    // columns: 0 omega, 1 phi1, 2 phi2, 3 phi3, 4 v; row 1 is the "_2" component.
    const S s1 = y - yd;
    // Scalar form of psi, g = psi s1, the update and theta_hat^T psi (the same
    // operations and summation order as the 4-vector expressions: Eigen sums a
    // 4-vector dot product as (p0 + p2) + (p1 + p3)). A 4-vector assembled
    // from scalars in memory and loaded as packed pairs stalls store
    // forwarding on the loop's critical path (bench/findings.md).
    const S psi[4] = {xi(1, 1), xi(1, 2), xi(1, 3), l(0) * s1 + xi(1, 0) - yd_dot};
    S g[4];
    for (int i = 0; i < 4; ++i) g[i] = psi[i] * s1;
    flags_ = 0;
    if (!first_) {
      if (saturated_) {  // anti-windup: leakage only
        for (int i = 0; i < 4; ++i) theta_hat_(i) = theta_decay_(i) * theta_hat_(i);
      } else {
        for (int i = 0; i < 4; ++i)
          theta_hat_(i) = theta_decay_(i) * theta_hat_(i) + theta_gain_(i) * (g_prev_(i) + g[i]);
      }
      if (bounded_) {  // an unbounded box (the default) changes no finite theta_hat
        bool moved = false;
        for (int i = 0; i < 4; ++i) {
          const S p = std::min(std::max(theta_hat_(i), theta_min_(i)), theta_max_(i));
          moved = moved || p != theta_hat_(i);
          theta_hat_(i) = p;
        }
        if (moved) flags_ |= kFlagProjection;
      }
    }
    for (int i = 0; i < 4; ++i) g_prev_(i) = g[i];

    const S v1 = xi(0, 4), v2 = xi(1, 4), v3 = xi(2, 4), v4 = xi(3, 4);
    const S v2_bar = -((theta_hat_(0) * psi[0] + theta_hat_(2) * psi[2]) + (theta_hat_(1) * psi[1] + theta_hat_(3) * psi[3]));
    filters_[0].feed(v2_bar, first_);
    const S s2 = v2 - filters_[0].value();
    const S v3_bar = -l(1) * s2 + k(1) * v1 + filters_[0].rate();
    filters_[1].feed(v3_bar, first_);
    const S s3 = v3 - filters_[1].value();
    const S v4_bar = -l(2) * s3 + k(2) * v1 + filters_[1].rate();
    filters_[2].feed(v4_bar, first_);
    const S s4 = v4 - filters_[2].value();
    const S command = -l(3) * s4 + k(3) * v1 + filters_[2].rate() - robust_term_;
    first_ = false;
    s_ = Vec4T<S>(s1, s2, s3, s4);
    if (!std::isfinite(command)) {
      u_prev_ = S(0);
      *u = S(0);
      return Status::controller_fault;
    }
    const S limit = torque_limit_;
    const S applied = command > limit ? limit : (command < -limit ? -limit : command);
    saturated_ = applied != command;
    if (saturated_) flags_ |= kFlagSaturated;
    u_prev_ = applied;
    *u = applied;
    return Status::ok;
  }

  /// A sample without a usable measurement (the caller rejected y_k): the
  /// K-filters advance one period with y held at the last accepted sample
  /// (zero-order extrapolation, so their time stays on the sample grid) and
  /// the torque held over the period; theta_hat, the surface filters and the
  /// surfaces keep their values. `u_next` is the torque the caller holds
  /// over the coming period (the K-filters' v is driven by it next sample).
  /// Before the first accepted sample nothing moves. Real-time safe.
  void hold(S u_next) noexcept {
    if (first_) return;
    kfilters_.update(kfilters_.last_y(), u_prev_);
    u_prev_ = u_next;
    flags_ = 0;
  }

  /// After a long measurement gap: the K-filters restart at rest for the next
  /// y (whatever kfilter_init says) and the surface filters start at rest on
  /// their next inputs, as at the first sample; theta_hat (what was learned)
  /// is kept. Real-time safe.
  void restart() noexcept {
    first_ = true;
    restarted_ = true;
    saturated_ = false;
    g_prev_.setZero();
  }

  /// Offsets of the flat state of get_state / set_state (every changing quantity, not the
  /// configuration, as doubles: exact for Scalar = float too).
  enum : int {
    kOffXi = 0,          ///< 20: the K-filters' xi, column-major (omega, phi1, phi2, phi3, v)
    kOffYPrev = 20,      ///< the K-filters' last y
    kOffThetaHat = 21,   ///< 4
    kOffGPrev = 25,      ///< 4
    kOffSurfaces = 29,   ///< 4: s1..s4
    kOffUPrev = 33,
    kOffFlags = 34,
    kOffSaturated = 35,  ///< 0 / 1
    kOffFirst = 36,      ///< 0 / 1
    kOffFilters = 37,    ///< 3 x (filter value, filter input)
    kOffRestarted = 43,  ///< 0 / 1
    kStateSize = 44
  };
  void get_state(double* v) const noexcept {
    for (int i = 0; i < 20; ++i) v[kOffXi + i] = static_cast<double>(kfilters_.states()(i));
    v[kOffYPrev] = static_cast<double>(kfilters_.last_y());
    for (int i = 0; i < 4; ++i) {
      v[kOffThetaHat + i] = static_cast<double>(theta_hat_(i));
      v[kOffGPrev + i] = static_cast<double>(g_prev_(i));
      v[kOffSurfaces + i] = static_cast<double>(s_(i));
    }
    v[kOffUPrev] = static_cast<double>(u_prev_);
    v[kOffFlags] = static_cast<double>(flags_);
    v[kOffSaturated] = saturated_ ? 1.0 : 0.0;
    v[kOffFirst] = first_ ? 1.0 : 0.0;
    v[kOffRestarted] = restarted_ ? 1.0 : 0.0;
    for (int i = 0; i < 3; ++i) {
      v[kOffFilters + 2 * i] = static_cast<double>(filters_[i].value());
      v[kOffFilters + 2 * i + 1] = static_cast<double>(filters_[i].last_input());
    }
  }
  /// Inverse of get_state (validated by the caller with state_valid). Real-time safe.
  void set_state(const double* v) noexcept {
    Mat45T<S> xi;
    for (int i = 0; i < 20; ++i) xi(i) = static_cast<S>(v[kOffXi + i]);
    kfilters_.set_state(xi, static_cast<S>(v[kOffYPrev]));
    for (int i = 0; i < 4; ++i) {
      theta_hat_(i) = static_cast<S>(v[kOffThetaHat + i]);
      g_prev_(i) = static_cast<S>(v[kOffGPrev + i]);
      s_(i) = static_cast<S>(v[kOffSurfaces + i]);
    }
    u_prev_ = static_cast<S>(v[kOffUPrev]);
    flags_ = static_cast<std::int32_t>(v[kOffFlags]);
    saturated_ = v[kOffSaturated] != 0.0;
    first_ = v[kOffFirst] != 0.0;
    restarted_ = v[kOffRestarted] != 0.0;
    for (int i = 0; i < 3; ++i)
      filters_[i].set_state(static_cast<S>(v[kOffFilters + 2 * i]), static_cast<S>(v[kOffFilters + 2 * i + 1]));
  }
  /// The booleans of a flat state are 0 or 1 and the flags an integer in [0, 3].
  static bool state_valid(const double* v) noexcept {
    auto boolean = [](double x) noexcept { return x == 0.0 || x == 1.0; };
    const double flags = v[kOffFlags];
    return boolean(v[kOffSaturated]) && boolean(v[kOffFirst]) && boolean(v[kOffRestarted]) && flags >= 0.0 &&
           flags <= 3.0 && flags == std::floor(flags);
  }

  /// Every member configure() sets, for export.hpp (the state is reset()'s).
  template <class V>
  void visit_data(V& v) noexcept {
    v(config_), v(kfilters_), v(filters_), v(k_), v(l_), v(theta0_), v(theta_min_), v(theta_max_);
    v(robust_term_), v(torque_limit_), v(theta_decay_), v(theta_gain_), v(bounded_);
  }

  const Vec4T<S>& theta_hat() const noexcept { return theta_hat_; }
  /// kFlagSaturated | kFlagProjection of the last step.
  std::int32_t flags() const noexcept { return flags_; }
  /// Surfaces [s1, s2, s3, s4] of the last step.
  const Vec4T<S>& surfaces() const noexcept { return s_; }
  const KFiltersT<S>& kfilters() const noexcept { return kfilters_; }
  const ControllerConfig& config() const noexcept { return config_; }
  /// Parameters implied by theta_hat (theta_hat4 floored at kTheta4Floor).
  CanonicalParamsT<S> estimated_params() const noexcept {
    Vec4T<S> th = theta_hat_;
    th(3) = std::max(th(3), kTheta4Floor);
    return CanonicalParamsT<S>::from_theta(th);
  }
  /// z_hat with the estimated parameters.
  Vec4T<S> state_estimate() const noexcept { return kfilters_.estimate(estimated_params()); }

 private:
  ControllerConfig config_{};
  KFiltersT<S> kfilters_{};
  FirstOrderFilterT<S> filters_[3]{};
  // The configuration in Scalar (copies of config_'s fields the loop reads).
  Vec4T<S> k_ = Vec4T<S>::Zero(), l_ = Vec4T<S>::Zero(), theta0_ = Vec4T<S>::Zero();
  Vec4T<S> theta_min_ = Vec4T<S>::Zero(), theta_max_ = Vec4T<S>::Zero();
  S robust_term_ = S(0), torque_limit_ = S(0);
  Vec4T<S> theta_decay_ = Vec4T<S>::Ones();
  Vec4T<S> theta_gain_ = Vec4T<S>::Zero();
  Vec4T<S> theta_hat_ = Vec4T<S>::Zero();
  Vec4T<S> g_prev_ = Vec4T<S>::Zero();
  Vec4T<S> s_ = Vec4T<S>::Zero();
  S u_prev_ = S(0);
  std::int32_t flags_ = 0;
  bool saturated_ = false;
  bool bounded_ = false;  ///< some bound of the projection box is finite
  bool first_ = true;
  bool restarted_ = false;  ///< the next first sample is a restart (K-filters at rest)
};

using Adsc = AdscT<double>;

}  // namespace flexjoint
