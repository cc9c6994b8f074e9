// flexjoint: the K-filters ("K-state observer") of eq. (12), corrected.
//
//   omega'  = A0 omega + k y
//   phi_i'  = A0 phi_i + F_i(y),   F1 = -e2 y, F2 = -e2 sin y, F3 = -e4 sin y
//   v'      = A0 v + e4 u
//   z_hat   = omega + a1 phi1 + a2 phi2 + a3 phi3 + b0 v   (algebraic)
// with A0 = A - k e1^T Hurwitz; then z~ = z - z_hat obeys z~' = A0 z~ - b0 e4 d.
//
// Discretization (sample period h): exact for the inputs as they are between
// samples. u is held by the zero-order hold, so its term is exact. y is
// continuous; it is taken as linear between the samples y_{k-1}, y_k
// (triangle / first-order hold), which is causal because the filters are
// advanced to t_k only once y_k is read. With
//   Phi = e^{A0 h},  G0 = int_0^h e^{A0 (h-s)} ds,  G1 = int_0^h e^{A0 (h-s)} s/h ds
//   xi_k = Phi xi_{k-1} + G0 B w_{k-1} + G1 B (w_k - w_{k-1})
// (u: w_k = w_{k-1} = u_{k-1}). Phi, G0, G1 come from one matrix exponential
// of the augmented generator M = [[A0 h, I h, 0], [0, 0, I], [0, 0, 0]] (Van Loan).
// The scheme is stable for every h (|eig Phi| < 1 since A0 is Hurwitz) and its
// error against the continuous filters is O(h^2) in the y-driven states.
//
// Scalar: the type of the states and of update(); the discretization is
// computed in double in configure() and rounded to Scalar once, so the float
// build (Cortex-M4F) has the best float coefficients.
#pragma once

#include <cmath>
#include "flexjoint/eigen.hpp"

#include "flexjoint/canonical.hpp"
#include "flexjoint/expm.hpp"
#include "flexjoint/types.hpp"
#include "flexjoint/validation.hpp"

namespace flexjoint {

/// Observer gain vector k; default the paper's [10, 50, 110, 80].
struct KFilterParams {
  Vec4 gains = Vec4(10.0, 50.0, 110.0, 80.0);

  /// A0 = A - k e1^T is a companion matrix with characteristic polynomial
  /// s^4 + k1 s^3 + k2 s^2 + k3 s + k4; Routh-Hurwitz: all k_i > 0,
  /// k1 k2 > k3 and k3 (k1 k2 - k3) > k1^2 k4.
  Status validate(Diagnostic* diag) const noexcept {
    for (int i = 0; i < 4; ++i) {
      if (!std::isfinite(gains(i)))
        return fail(diag, Status::not_finite, "controller.observer_gains[%d] must be finite (got %g)", i,
                    gains(i));
    }
    const double k1 = gains(0), k2 = gains(1), k3 = gains(2), k4 = gains(3);
    if (!(k1 > 0 && k2 > 0 && k3 > 0 && k4 > 0))
      return fail(diag, Status::not_hurwitz,
                  "controller.observer_gains k = [%g, %g, %g, %g]: A0 = A - k e1^T is not Hurwitz "
                  "(every k_i must be > 0)",
                  k1, k2, k3, k4);
    if (!(k1 * k2 > k3))
      return fail(diag, Status::not_hurwitz,
                  "controller.observer_gains k = [%g, %g, %g, %g]: A0 is not Hurwitz (Routh: k1 k2 = %g "
                  "must exceed k3)",
                  k1, k2, k3, k4, k1 * k2);
    if (!(k3 * (k1 * k2 - k3) > k1 * k1 * k4))
      return fail(diag, Status::not_hurwitz,
                  "controller.observer_gains k = [%g, %g, %g, %g]: A0 is not Hurwitz (Routh: k3 (k1 k2 - k3) "
                  "= %g must exceed k1^2 k4 = %g)",
                  k1, k2, k3, k4, k3 * (k1 * k2 - k3), k1 * k1 * k4);
    return Status::ok;
  }

  /// The members, for export.hpp.
  template <class V>
  void visit_data(V& v) noexcept {
    v(gains);
  }

  /// A0 = A - k e1^T.
  Mat4 a0() const noexcept {
    Mat4 a = Mat4::Zero();
    a(0, 1) = a(1, 2) = a(2, 3) = 1.0;
    a.col(0) = -gains;
    return a;
  }
};

/// The 20 filter states and their exact sampled-data update (see top of file).
template <typename Scalar>
class KFiltersT {
 public:
  using S = Scalar;

  /// Validates k and computes the discretization for period dt. May not be
  /// called in the loop (one 12x12 matrix exponential); no heap use.
  Status configure(const KFilterParams& params, double dt, Diagnostic* diag) noexcept {
    if (Status s = params.validate(diag); s != Status::ok) return s;
    if (Status s = check_positive(dt, "simulation.dt", diag); s != Status::ok) return s;
    Eigen::Matrix<double, 12, 12> m = Eigen::Matrix<double, 12, 12>::Zero();
    m.block<4, 4>(0, 0) = params.a0() * dt;
    m.block<4, 4>(0, 4) = Mat4::Identity() * dt;
    m.block<4, 4>(4, 8) = Mat4::Identity();
    const Eigen::Matrix<double, 12, 12> e = expm(m);  // expm.hpp: heap-free
    // In normalized time sigma = t/h the state [xi, w, w1 - w0] has generator
    // M, so the first block row of e^M is [Phi, G0, G1]:
    // xi(h) = Phi xi0 + G0 w0 + G1 (w1 - w0).
    const Mat4 phi = e.block<4, 4>(0, 0);
    const Mat4 g0 = e.block<4, 4>(0, 4);
    const Mat4 g1 = e.block<4, 4>(0, 8);
    if (!phi.allFinite() || !g0.allFinite() || !g1.allFinite())
      return fail(diag, Status::internal, "K-filter discretization is not finite for dt = %g", dt);
    Vec4 g0_k, g1_k, a0_inv_k;
    g0_k.noalias() = g0 * params.gains;
    g1_k.noalias() = g1 * params.gains;
    const Mat4 a0_inv = params.a0().inverse();  // det A0 = k4 > 0
    a0_inv_k.noalias() = a0_inv * params.gains;
    params_ = params;
    phi_ = phi.cast<S>();
    g0_k_ = g0_k.cast<S>();
    g1_k_ = g1_k.cast<S>();
    g0_e2_ = g0.col(1).cast<S>();
    g1_e2_ = g1.col(1).cast<S>();
    g0_e4_ = g0.col(3).cast<S>();
    g1_e4_ = g1.col(3).cast<S>();
    a0_inv_k_ = a0_inv_k.cast<S>();
    a0_inv_e2_ = a0_inv.col(1).cast<S>();
    a0_inv_e4_ = a0_inv.col(3).cast<S>();
    return Status::ok;
  }

  /// Filters at zero (the paper's initial condition); y0 is the first sample,
  /// remembered for the first-order hold. Real-time safe.
  void reset(S y0) noexcept {
    xi_.setZero();
    y_prev_ = y0;
    sin_prev_ = std::sin(y0);
  }

  /// Filters at rest for a constant y = y0 and u = 0 (xi' = 0, also the fixed
  /// point of the sampled update): omega = -A0^-1 k y0, phi1 = A0^-1 e2 y0,
  /// phi2 = A0^-1 e2 sin y0, phi3 = A0^-1 e4 sin y0, v = 0. Real-time safe.
  void reset_at_rest(S y0) noexcept {
    reset(y0);
    xi_.col(0) = -a0_inv_k_ * y0;
    xi_.col(1) = a0_inv_e2_ * y0;
    xi_.col(2) = a0_inv_e2_ * sin_prev_;
    xi_.col(3) = a0_inv_e4_ * sin_prev_;
  }

  /// Advance from t_{k-1} to t_k: y = y_k, u_prev = torque held over the
  /// period. Real-time safe: one sin, ~130 flops.
  void update(S y, S u_prev) noexcept {
    const S s = std::sin(y);
    const S dy = y - y_prev_;
    const S ds = s - sin_prev_;
    // Column j of Phi xi needs column j of xi only: each column is updated in
    // place through a 4-vector temporary (registers), no 4x5 temporary and copy.
    xi_.col(0) = (phi_ * xi_.col(0)).eval() + (g0_k_ * y_prev_ + g1_k_ * dy);
    xi_.col(1) = (phi_ * xi_.col(1)).eval() - (g0_e2_ * y_prev_ + g1_e2_ * dy);
    xi_.col(2) = (phi_ * xi_.col(2)).eval() - (g0_e2_ * sin_prev_ + g1_e2_ * ds);
    xi_.col(3) = (phi_ * xi_.col(3)).eval() - (g0_e4_ * sin_prev_ + g1_e4_ * ds);
    xi_.col(4) = (phi_ * xi_.col(4)).eval() + g0_e4_ * u_prev;
    y_prev_ = y;
    sin_prev_ = s;
  }

  /// z_hat = omega + a1 phi1 + a2 phi2 + a3 phi3 + b0 v. Real-time safe.
  Vec4T<S> estimate(const CanonicalParamsT<S>& c) const noexcept {
    return xi_.col(0) + c.a1 * xi_.col(1) + c.a2 * xi_.col(2) + c.a3 * xi_.col(3) + c.b0 * xi_.col(4);
  }

  Eigen::Block<const Mat45T<S>, 4, 1, true> omega() const noexcept { return xi_.col(0); }
  /// phi_i, i = 1..3.
  Eigen::Block<const Mat45T<S>, 4, 1, true> phi(int i) const noexcept { return xi_.col(i); }
  Eigen::Block<const Mat45T<S>, 4, 1, true> v() const noexcept { return xi_.col(4); }
  /// All states [omega, phi1, phi2, phi3, v].
  const Mat45T<S>& states() const noexcept { return xi_; }
  const KFilterParams& params() const noexcept { return params_; }
  /// y of the last reset/update, and sin y as computed there.
  S last_y() const noexcept { return y_prev_; }
  S last_sin_y() const noexcept { return sin_prev_; }
  /// Restore the filter states and the last sample y_prev (sin y_prev is
  /// recomputed, bit-identical to the value update() stored). Real-time safe.
  void set_state(const Mat45T<S>& xi, S y_prev) noexcept {
    xi_ = xi;
    y_prev_ = y_prev;
    sin_prev_ = std::sin(y_prev);
  }
  /// Every member configure() sets, for export.hpp (the state is reset()'s).
  template <class V>
  void visit_data(V& v) noexcept {
    v(params_), v(phi_), v(g0_k_), v(g1_k_), v(g0_e2_), v(g1_e2_), v(g0_e4_), v(g1_e4_);
    v(a0_inv_k_), v(a0_inv_e2_), v(a0_inv_e4_);
  }
  /// Phi = e^{A0 h}.
  const Mat4T<S>& transition() const noexcept { return phi_; }

 private:
  KFilterParams params_{};
  Mat4T<S> phi_ = Mat4T<S>::Identity();
  Vec4T<S> g0_k_ = Vec4T<S>::Zero(), g1_k_ = Vec4T<S>::Zero();
  Vec4T<S> g0_e2_ = Vec4T<S>::Zero(), g1_e2_ = Vec4T<S>::Zero();
  Vec4T<S> g0_e4_ = Vec4T<S>::Zero(), g1_e4_ = Vec4T<S>::Zero();
  Vec4T<S> a0_inv_k_ = Vec4T<S>::Zero(), a0_inv_e2_ = Vec4T<S>::Zero(), a0_inv_e4_ = Vec4T<S>::Zero();
  Mat45T<S> xi_ = Mat45T<S>::Zero();
  S y_prev_ = S(0);
  S sin_prev_ = S(0);
};

using KFilters = KFiltersT<double>;

}  // namespace flexjoint
