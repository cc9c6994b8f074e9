// flexjoint: physical parameters of the flexible joint, eq. (1).
#pragma once

#include "flexjoint/validation.hpp"

namespace flexjoint {

/// Parameters of eq. (1) with the losses of a real joint (plant.hpp):
///   I q1'' + Mgl sin q1 + K (q1 - q2) + D (q1' - q2') + b1 q1'             = 0
///   J q2'' + K (q2 - q1) + D (q2' - q1') + b2 q2' + Fc sgn(q2') + d(t) = tau
///   T tau' = u - tau        (T = 0: tau = u)
/// Defaults are the paper's values (section 4), without losses. The losses
/// are the simulated plant's only: a controller's nominal model ignores them.
struct PlantParams {
  double link_inertia = 1.0;    ///< I   [kg m^2], > 0
  double motor_inertia = 1.0;   ///< J   [kg m^2], > 0
  double stiffness = 40.0;      ///< K   [N m/rad], > 0
  double gravity_torque = 5.0;  ///< Mgl [N m], >= 0
  double link_viscous_friction = 0.0;   ///< b1 [N m s/rad], >= 0
  double motor_viscous_friction = 0.0;  ///< b2 [N m s/rad], >= 0
  double motor_coulomb_friction = 0.0;  ///< Fc [N m], >= 0
  double transmission_damping = 0.0;    ///< D  [N m s/rad], >= 0
  double torque_lag = 0.0;              ///< T  [s], >= 0 (current loop's time constant)

  /// The members, for export.hpp.
  template <class V>
  void visit_data(V& v) noexcept {
    v(link_inertia), v(motor_inertia), v(stiffness), v(gravity_torque), v(link_viscous_friction);
    v(motor_viscous_friction), v(motor_coulomb_friction), v(transmission_damping), v(torque_lag);
  }

  /// Whether any loss term is non-zero (else the plant is eq. (1) exactly).
  bool has_losses() const noexcept {
    return link_viscous_friction != 0.0 || motor_viscous_friction != 0.0 || motor_coulomb_friction != 0.0 ||
           transmission_damping != 0.0 || torque_lag != 0.0;
  }

  /// Ok, or the first invalid field named in `diag`. Real-time safe.
  Status validate(Diagnostic* diag) const noexcept {
    if (Status s = check_positive(link_inertia, "plant.I (link inertia)", diag); s != Status::ok) return s;
    if (Status s = check_positive(motor_inertia, "plant.J (motor inertia)", diag); s != Status::ok) return s;
    if (Status s = check_positive(stiffness, "plant.K (stiffness)", diag); s != Status::ok) return s;
    if (Status s = check_non_negative(gravity_torque, "plant.Mgl (gravity torque)", diag); s != Status::ok) return s;
    if (Status s = check_non_negative(link_viscous_friction, "plant.link_viscous_friction", diag); s != Status::ok)
      return s;
    if (Status s = check_non_negative(motor_viscous_friction, "plant.motor_viscous_friction", diag); s != Status::ok)
      return s;
    if (Status s = check_non_negative(motor_coulomb_friction, "plant.motor_coulomb_friction", diag); s != Status::ok)
      return s;
    if (Status s = check_non_negative(transmission_damping, "plant.transmission_damping", diag); s != Status::ok)
      return s;
    return check_non_negative(torque_lag, "plant.torque_lag", diag);
  }
};

}  // namespace flexjoint
