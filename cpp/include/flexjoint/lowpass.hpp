// flexjoint: the first-order filter of dynamic surface control,
//   tau x' + x = w      (eq. 19, 23, 27; the DSC baseline's filters),
// with its derivative x' = (w - x) / tau fed forward to the next surface.
//
// Discretization: exact for an input linear between samples (first-order
// hold), with a = e^{-h/tau}:
//   x_k = a x_{k-1} + (1 - a) w_{k-1} + c1 (w_k - w_{k-1}),  c1 = 1 - (tau/h)(1 - a).
// It is causal here because in each surface w_k does not depend on x_k. Why
// this one: it is stable for every tau > 0 (0 < a < 1), exact for constant and
// ramp inputs, so its error is O(h^2) for any tau >= h, and it does not need
// tau >> h like forward Euler (unstable for tau < h/2) nor ring like Tustin
// when tau is close to h (Tustin's pole (2 tau - h)/(2 tau + h) tends to -1).
// The derivative at t_k is evaluated from the continuous equation,
// x'_k = (w_k - x_k)/tau, so the chain sees the filter's true rate.
// Scalar: the type of the state and of the loop's arithmetic; the
// coefficients are computed in double in configure() and rounded once.
#pragma once

#include <cmath>

#include "flexjoint/validation.hpp"

namespace flexjoint {

template <typename Scalar>
class FirstOrderFilterT {
 public:
  using S = Scalar;

  /// tau >= dt > 0, both finite. `name` appears in the message. No allocation.
  Status configure(double tau, double dt, const char* name, Diagnostic* diag) noexcept {
    if (Status s = check_positive(tau, name, diag); s != Status::ok) return s;
    if (Status s = check_positive(dt, "simulation.dt", diag); s != Status::ok) return s;
    if (tau < dt)
      return fail(diag, Status::tau_below_dt, "%s = %g s is below the sample period dt = %g s", name, tau, dt);
    const double r = dt / tau;
    const double one_minus_a = -std::expm1(-r);
    a_ = static_cast<S>(1.0 - one_minus_a);
    c0_ = static_cast<S>(one_minus_a);
    c1_ = static_cast<S>(1.0 - one_minus_a / r);
    inv_tau_ = static_cast<S>(1.0 / tau);
    return Status::ok;
  }

  /// Start at rest on input w0: x = w0, x' = 0. Real-time safe.
  void start(S w0) noexcept {
    x_ = w0;
    w_prev_ = w0;
  }

  /// Advance one period with the new input w = w_k; returns x_k. Real-time safe.
  S update(S w) noexcept {
    x_ = a_ * x_ + c0_ * w_prev_ + c1_ * (w - w_prev_);
    w_prev_ = w;
    return x_;
  }

  /// start(w) on the first sample of a run, update(w) after it.
  void feed(S w, bool first_sample) noexcept {
    if (first_sample) {
      start(w);
    } else {
      update(w);
    }
  }

  /// Every member configure() sets, for export.hpp (the state is reset()'s).
  template <class V>
  void visit_data(V& v) noexcept {
    v(a_), v(c0_), v(c1_), v(inv_tau_);
  }

  S value() const noexcept { return x_; }
  /// x' = (w - x)/tau for the current input w.
  S rate() const noexcept { return (w_prev_ - x_) * inv_tau_; }
  /// The last input w_{k-1}; with value() the filter's whole state.
  S last_input() const noexcept { return w_prev_; }
  /// Restore a state saved from value() and last_input(). Real-time safe.
  void set_state(S x, S w_prev) noexcept {
    x_ = x;
    w_prev_ = w_prev;
  }

 private:
  S a_ = S(0), c0_ = S(1), c1_ = S(1), inv_tau_ = S(1);
  S x_ = S(0), w_prev_ = S(0);
};

using FirstOrderFilter = FirstOrderFilterT<double>;

}  // namespace flexjoint
