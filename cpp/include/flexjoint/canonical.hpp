// flexjoint: the canonical (observer) form of the plant, eq. (3)-(11) as
// corrected in the paper notes.
//
// Eliminating q2 from eq. (1) gives, with y = q1,
//   y'''' + a1 y'' + a2 (sin y)'' + a3 sin y = b0 (u - d),
//   a1 = K (I + J) / (I J), a2 = Mgl / I, a3 = K Mgl / (I J), b0 = K / (I J).
// With z1 = y, z2 = y', z3 = y'' + a1 y + a2 sin y, z4 = z3':
//   z' = A z + a1 F1(y) + a2 F2(y) + a3 F3(y) + b0 e4 (u - d),
//   F1 = -e2 y, F2 = -e2 sin y, F3 = -e4 sin y, A the upper shift matrix.
// The map x -> z is linear: z3 = K (q1/J + q2/I), z4 = K (q1'/J + q2'/I).
#pragma once

#include "flexjoint/params.hpp"
#include "flexjoint/types.hpp"

namespace flexjoint {

/// (a1, a2, a3, b0) of the canonical form; units 1/s^2, 1/s^2, 1/s^4, 1/(kg m^2 s^2).
/// Scalar = double everywhere except the float controller build.
template <typename Scalar>
struct CanonicalParamsT {
  using S = Scalar;
  S a1 = S(0);
  S a2 = S(0);
  S a3 = S(0);
  S b0 = S(0);

  /// The members, for export.hpp.
  template <class V>
  void visit_data(V& v) noexcept {
    v(a1), v(a2), v(a3), v(b0);
  }

  /// Computed in Scalar from the (double) physical parameters.
  static CanonicalParamsT from_plant(const PlantParams& p) noexcept {
    const S li = static_cast<S>(p.link_inertia), mi = static_cast<S>(p.motor_inertia);
    const S k = static_cast<S>(p.stiffness), mgl = static_cast<S>(p.gravity_torque);
    const S ij = li * mi;
    CanonicalParamsT c;
    c.a1 = k * (li + mi) / ij;
    c.a2 = mgl / li;
    c.a3 = k * mgl / ij;
    c.b0 = k / ij;
    return c;
  }

  /// theta = [a1/b0, a2/b0, a3/b0, 1/b0] (eq. 16), the ADSC's unknown vector.
  Vec4T<S> theta() const noexcept { return Vec4T<S>(a1 / b0, a2 / b0, a3 / b0, S(1) / b0); }

  /// Inverse of theta(); requires theta(3) != 0.
  static CanonicalParamsT from_theta(const Vec4T<S>& theta) noexcept {
    CanonicalParamsT c;
    c.b0 = S(1) / theta(3);
    c.a1 = theta(0) * c.b0;
    c.a2 = theta(1) * c.b0;
    c.a3 = theta(2) * c.b0;
    return c;
  }
};

using CanonicalParams = CanonicalParamsT<double>;

/// z = T x (exact, linear): z1 = q1, z2 = q1', z3 = K (q1/J + q2/I), z4 = K (q1'/J + q2'/I).
inline Vec4 x_to_z(const Vec4& x, const PlantParams& p) noexcept {
  const double kj = p.stiffness / p.motor_inertia;
  const double ki = p.stiffness / p.link_inertia;
  return Vec4(x(0), x(1), kj * x(0) + ki * x(2), kj * x(1) + ki * x(3));
}

/// x = T^-1 z: q2 = (I/K) (z3 - K q1 / J), q2' = (I/K) (z4 - K q1' / J).
inline Vec4 z_to_x(const Vec4& z, const PlantParams& p) noexcept {
  const double kj = p.stiffness / p.motor_inertia;
  const double ik = p.link_inertia / p.stiffness;
  return Vec4(z(0), z(1), ik * (z(2) - kj * z(0)), ik * (z(3) - kj * z(1)));
}

/// x_to_z / z_to_x for another scalar (the float controller build): the
/// coefficients are computed in double and rounded once. The double
/// overloads above are the ones double callers get.
template <typename Scalar>
Vec4T<Scalar> x_to_z(const Vec4T<Scalar>& x, const PlantParams& p) noexcept {
  const Scalar kj = static_cast<Scalar>(p.stiffness / p.motor_inertia);
  const Scalar ki = static_cast<Scalar>(p.stiffness / p.link_inertia);
  return Vec4T<Scalar>(x(0), x(1), kj * x(0) + ki * x(2), kj * x(1) + ki * x(3));
}

template <typename Scalar>
Vec4T<Scalar> z_to_x(const Vec4T<Scalar>& z, const PlantParams& p) noexcept {
  const Scalar kj = static_cast<Scalar>(p.stiffness / p.motor_inertia);
  const Scalar ik = static_cast<Scalar>(p.link_inertia / p.stiffness);
  return Vec4T<Scalar>(z(0), z(1), ik * (z(2) - kj * z(0)), ik * (z(3) - kj * z(1)));
}

}  // namespace flexjoint
