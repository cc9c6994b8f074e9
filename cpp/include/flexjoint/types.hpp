// flexjoint: fixed-size linear-algebra types, named once, for every scalar
// type (Vec4T<float> in the Cortex-M float build); the plain names are double.
#pragma once

#include "flexjoint/eigen.hpp"

namespace flexjoint {

template <typename Scalar>
using Vec3T = Eigen::Matrix<Scalar, 3, 1>;
template <typename Scalar>
using Vec4T = Eigen::Matrix<Scalar, 4, 1>;
template <typename Scalar>
using Mat4T = Eigen::Matrix<Scalar, 4, 4>;
/// Five filter states side by side: [omega, phi1, phi2, phi3, v] (eq. 12).
template <typename Scalar>
using Mat45T = Eigen::Matrix<Scalar, 4, 5>;

using Vec3 = Vec3T<double>;
using Vec4 = Vec4T<double>;
using Mat4 = Mat4T<double>;
using Mat45 = Mat45T<double>;

/// Maximum number of terms of a sum-of-sines signal.
inline constexpr int kMaxSineTerms = 8;
/// Maximum number of timed plant-parameter changes in one run.
inline constexpr int kMaxPlantChanges = 16;

}  // namespace flexjoint
