// flexjoint: fixed-size linear-algebra types, named once.
#pragma once

#include <Eigen/Core>

namespace flexjoint {

using Vec3 = Eigen::Matrix<double, 3, 1>;
using Vec4 = Eigen::Matrix<double, 4, 1>;
using Mat4 = Eigen::Matrix<double, 4, 4>;
/// Five filter states side by side: [omega, phi1, phi2, phi3, v] (eq. 12).
using Mat45 = Eigen::Matrix<double, 4, 5>;

/// Maximum number of terms of a sum-of-sines signal.
inline constexpr int kMaxSineTerms = 8;
/// Maximum number of timed plant-parameter changes in one run.
inline constexpr int kMaxPlantChanges = 16;

}  // namespace flexjoint
