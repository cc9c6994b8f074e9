// flexjoint: physical parameters of the flexible joint, eq. (1).
#pragma once

#include "flexjoint/validation.hpp"

namespace flexjoint {

/// Parameters of eq. (1):
///   I q1'' + Mgl sin q1 + K (q1 - q2) = 0
///   J q2'' + K (q2 - q1) + d(t)       = u
/// Defaults are the paper's values (section 4).
struct PlantParams {
  double link_inertia = 1.0;    ///< I   [kg m^2], > 0
  double motor_inertia = 1.0;   ///< J   [kg m^2], > 0
  double stiffness = 40.0;      ///< K   [N m/rad], > 0
  double gravity_torque = 5.0;  ///< Mgl [N m], >= 0

  /// Ok, or the first invalid field named in `diag`. Real-time safe.
  Status validate(Diagnostic* diag) const noexcept {
    if (Status s = check_positive(link_inertia, "plant.I (link inertia)", diag); s != Status::ok) return s;
    if (Status s = check_positive(motor_inertia, "plant.J (motor inertia)", diag); s != Status::ok) return s;
    if (Status s = check_positive(stiffness, "plant.K (stiffness)", diag); s != Status::ok) return s;
    return check_non_negative(gravity_torque, "plant.Mgl (gravity torque)", diag);
  }
};

}  // namespace flexjoint
