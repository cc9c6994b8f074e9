// flexjoint: the paper's baselines (Fig. 6, 7), full state measured and
// parameters known, in the textbook form on the z-coordinates (paper notes):
//
//   e1 = z1 - y_d,     alpha1 = y_d' - c1 e1
//   e2 = z2 - alpha1,  alpha2 = -e1 - c2 e2 + a1 z1 + a2 sin z1 + alpha1'
//   e3 = z3 - alpha2,  alpha3 = -e2 - c3 e3 + alpha2'
//   e4 = z4 - alpha3,  u = (a3 sin z1 + alpha3' - e3 - c4 e4) / b0
//
// Backstepping ("inversion control") takes alpha_i' as exact total
// derivatives along the dynamics (y_d up to its 4th derivative), so that
// e' = M e, M tridiagonal with -c on the diagonal, +1 above and -1 below.
// DSC passes alpha_i through tau z_(i+1)d' + z_(i+1)d = alpha_i (lowpass.hpp)
// and uses z_(i+1)d for alpha_i and z_(i+1)d' for alpha_i'.
//
// Scalar: the loop's arithmetic (double; float for the Cortex-M build); the
// configuration stays double and is rounded once in configure().
#pragma once

#include <cmath>

#include "flexjoint/canonical.hpp"
#include "flexjoint/controller_config.hpp"
#include "flexjoint/lowpass.hpp"
#include "flexjoint/params.hpp"
#include "flexjoint/types.hpp"

namespace flexjoint {

/// Backstepping with analytic virtual-control derivatives. Stateless.
template <typename Scalar>
class BacksteppingT {
 public:
  using S = Scalar;

  /// gains c from config.surface_gains; `model` = the known plant parameters.
  Status configure(const ControllerConfig& config, const PlantParams& model, Diagnostic* diag) noexcept {
    ControllerConfig c = config;
    c.kind = ControllerKind::backstepping;
    if (Status s = c.validate(1.0, diag); s != Status::ok) return s;
    if (Status s = model.validate(diag); s != Status::ok) return s;
    gains_ = c.surface_gains.cast<S>();
    model_ = model;
    canon_ = CanonicalParamsT<S>::from_plant(model);
    return Status::ok;
  }

  void reset() noexcept {}

  /// Every member configure() sets, for export.hpp (the state is reset()'s).
  template <class V>
  void visit_data(V& v) noexcept {
    v(gains_), v(model_), v(canon_);
  }

  /// u from the full state x and yd[m] = d^m y_d/dt^m, m = 0..4. Real-time safe.
  Status step(const Vec4T<S>& x, const S* yd, S* u) const noexcept { return step(x, yd, u, nullptr); }

  /// The same, also writing the errors [e1, e2, e3, e4] (if errors != nullptr).
  Status step(const Vec4T<S>& x, const S* yd, S* u, Vec4T<S>* errors) const noexcept {
    const S out = law(x, yd, errors);
    if (!std::isfinite(out)) {
      *u = S(0);
      return Status::controller_fault;
    }
    *u = out;
    return Status::ok;
  }

  /// The errors [e1, e2, e3, e4] at (x, y_d); along the closed loop e' = M e.
  Vec4T<S> errors(const Vec4T<S>& x, const S* yd) const noexcept {
    Vec4T<S> e;
    (void)law(x, yd, &e);
    return e;
  }

 private:
  S law(const Vec4T<S>& x, const S* yd, Vec4T<S>* errors_out) const noexcept {
    const S c1 = gains_(0), c2 = gains_(1), c3 = gains_(2), c4 = gains_(3);
    const S a1 = canon_.a1, a2 = canon_.a2, a3 = canon_.a3;
    const Vec4T<S> z = x_to_z(x, model_);
    const S sn = std::sin(z(0)), cs = std::cos(z(0));
    // Time derivatives of z1 along the dynamics (none needs u).
    const S z1[4] = {z(0), z(1), z(2) - a1 * z(0) - a2 * sn, z(3) - a1 * z(1) - a2 * cs * z(1)};
    // Derivatives of sin z1.
    const S sz[3] = {sn, cs * z1[1], -sn * z1[1] * z1[1] + cs * z1[2]};
    // e1^(j), alpha1^(j) for j = 0..3; e2^(j), alpha2^(j) for j = 0..2.
    S e1[4], al1[4], e2[3], al2[3];
    for (int j = 0; j < 4; ++j) {
      e1[j] = z1[j] - yd[j];
      al1[j] = yd[j + 1] - c1 * e1[j];
    }
    for (int j = 0; j < 3; ++j) e2[j] = z1[j + 1] - al1[j];
    for (int j = 0; j < 3; ++j) al2[j] = -e1[j] - c2 * e2[j] + a1 * z1[j] + a2 * sz[j] + al1[j + 1];
    const S e3 = z(2) - al2[0];
    const S e3_dot = z(3) - al2[1];
    const S al3 = -e2[0] - c3 * e3 + al2[1];
    const S al3_dot = -e2[1] - c3 * e3_dot + al2[2];
    const S e4 = z(3) - al3;
    if (errors_out != nullptr) *errors_out = Vec4T<S>(e1[0], e2[0], e3, e4);
    return (a3 * sn + al3_dot - e3 - c4 * e4) / canon_.b0;
  }

  Vec4T<S> gains_ = Vec4T<S>(S(10), S(9), S(6), S(4));
  PlantParams model_{};
  CanonicalParamsT<S> canon_ = CanonicalParamsT<S>::from_plant(PlantParams{});
};

using Backstepping = BacksteppingT<double>;

/// Dynamic surface control with first-order filters on alpha1..alpha3.
template <typename Scalar>
class DscT {
 public:
  using S = Scalar;

  Status configure(const ControllerConfig& config, const PlantParams& model, double dt,
                   Diagnostic* diag) noexcept {
    ControllerConfig c = config;
    c.kind = ControllerKind::dsc;
    if (Status s = c.validate(dt, diag); s != Status::ok) return s;
    if (Status s = model.validate(diag); s != Status::ok) return s;
    DscT next = *this;
    for (int i = 0; i < 3; ++i) {
      if (Status s = next.filters_[i].configure(c.filter_time_constants(i), dt, kFilterTimeConstantNames[i], diag); s != Status::ok)
        return s;
    }
    next.gains_ = c.surface_gains.cast<S>();
    next.model_ = model;
    next.canon_ = CanonicalParamsT<S>::from_plant(model);
    *this = next;
    return Status::ok;
  }

  /// Filters start at rest at the next sample (cleared now, so that no stale,
  /// possibly non-finite value stays in the state). Real-time safe.
  void reset() noexcept {
    first_ = true;
    for (auto& f : filters_) f.start(S(0));
    e_.setZero();
  }

  /// u from the full state x and yd[0..1] = y_d, y_d'. Real-time safe.
  Status step(const Vec4T<S>& x, const S* yd, S* u) noexcept {
    const S c1 = gains_(0), c2 = gains_(1), c3 = gains_(2), c4 = gains_(3);
    const Vec4T<S> z = x_to_z(x, model_);
    const S sn = std::sin(z(0));
    const S e1 = z(0) - yd[0];
    const S alpha1 = yd[1] - c1 * e1;
    filters_[0].feed(alpha1, first_);
    const S e2 = z(1) - filters_[0].value();
    const S alpha2 = -e1 - c2 * e2 + canon_.a1 * z(0) + canon_.a2 * sn + filters_[0].rate();
    filters_[1].feed(alpha2, first_);
    const S e3 = z(2) - filters_[1].value();
    const S alpha3 = -e2 - c3 * e3 + filters_[1].rate();
    filters_[2].feed(alpha3, first_);
    const S e4 = z(3) - filters_[2].value();
    const S out = (canon_.a3 * sn + filters_[2].rate() - e3 - c4 * e4) / canon_.b0;
    first_ = false;
    e_ = Vec4T<S>(e1, e2, e3, e4);
    if (!std::isfinite(out)) {
      *u = S(0);
      return Status::controller_fault;
    }
    *u = out;
    return Status::ok;
  }

  /// Every member configure() sets, for export.hpp (the state is reset()'s).
  template <class V>
  void visit_data(V& v) noexcept {
    v(gains_), v(model_), v(canon_), v(filters_);
  }

  /// Errors [e1, e2, e3, e4] of the last step.
  const Vec4T<S>& errors() const noexcept { return e_; }

  /// Offsets of the flat state of get_state / set_state.
  /// (After a long measurement gap the filters restart: reset().)
  enum : int {
    kOffFirst = 0,    ///< 0 / 1
    kOffFilters = 1,  ///< 3 x (filter value, filter input)
    kOffErrors = 7,   ///< 4: e1..e4
    kStateSize = 11
  };
  void get_state(double* v) const noexcept {
    v[kOffFirst] = first_ ? 1.0 : 0.0;
    for (int i = 0; i < 3; ++i) {
      v[kOffFilters + 2 * i] = static_cast<double>(filters_[i].value());
      v[kOffFilters + 2 * i + 1] = static_cast<double>(filters_[i].last_input());
    }
    for (int i = 0; i < 4; ++i) v[kOffErrors + i] = static_cast<double>(e_(i));
  }
  void set_state(const double* v) noexcept {
    first_ = v[kOffFirst] != 0.0;
    for (int i = 0; i < 3; ++i)
      filters_[i].set_state(static_cast<S>(v[kOffFilters + 2 * i]), static_cast<S>(v[kOffFilters + 2 * i + 1]));
    for (int i = 0; i < 4; ++i) e_(i) = static_cast<S>(v[kOffErrors + i]);
  }
  /// The boolean of a flat state is 0 or 1.
  static bool state_valid(const double* v) noexcept { return v[kOffFirst] == 0.0 || v[kOffFirst] == 1.0; }

 private:
  Vec4T<S> gains_ = Vec4T<S>(S(10), S(9), S(6), S(4));
  PlantParams model_{};
  CanonicalParamsT<S> canon_ = CanonicalParamsT<S>::from_plant(PlantParams{});
  FirstOrderFilterT<S> filters_[3]{};
  Vec4T<S> e_ = Vec4T<S>::Zero();
  bool first_ = true;
};

using Dsc = DscT<double>;

}  // namespace flexjoint
