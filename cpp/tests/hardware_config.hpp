// flexjoint tests: the shipped hardware configuration (python/flexjoint/configs/hardware.toml)
// as a C++ SimConfig, for the suites that run the aof controller with the shipped gains
// (test_aof, test_controller). python/tests/test_aof.py checks its [controller.aof] keys against
// the toml, so the two cannot drift apart.
#pragma once

#include "flexjoint/canonical.hpp"
#include "flexjoint/closed_loop.hpp"

namespace flexjoint_test {

using flexjoint::CanonicalParams;
using flexjoint::ControllerKind;
using flexjoint::PlantParams;
using flexjoint::SimConfig;
using flexjoint::Vec4;

// The hardware scenario (python/flexjoint/configs/hardware.toml): the theta box of +-35 %
// ranges of I, J, K, Mgl around the nominal plant (theta is monotone in each), theta_hat(0)
// = theta0_scale x the nominal theta, |u| <= 20 N m, the identified gains, 65536 counts/rev
// and 1e-4 rad noise.
inline SimConfig hardware_config(double theta0_scale) {
  SimConfig cfg;
  cfg.controller.kind = ControllerKind::aof;
  const PlantParams p0 = cfg.plant;
  const double lo = 0.65, hi = 1.35;
  cfg.controller.theta_min = Vec4(2 * lo * p0.link_inertia, lo * p0.gravity_torque * lo * p0.motor_inertia / (hi * p0.stiffness),
                                  lo * p0.gravity_torque, lo * p0.link_inertia * lo * p0.motor_inertia / (hi * p0.stiffness));
  cfg.controller.theta_max = Vec4(2 * hi * p0.link_inertia, hi * p0.gravity_torque * hi * p0.motor_inertia / (lo * p0.stiffness),
                                  hi * p0.gravity_torque, hi * p0.link_inertia * hi * p0.motor_inertia / (lo * p0.stiffness));
  cfg.controller.theta0 = theta0_scale * CanonicalParams::from_plant(p0).theta();
  cfg.controller.torque_limit = 20.0;
  cfg.controller.aof.dead_zone = 0.00175;
  cfg.controller.aof.forgetting_time = 25.0;
  cfg.controller.aof.identified_bandwidth = 7.5;
  cfg.controller.aof.identified_observer_bandwidth = 11.25;
  cfg.controller.aof.activity_low = 0.15;
  cfg.controller.aof.activity_high = 0.3;
  cfg.controller.aof.rejection_boost = 1.36;
  cfg.controller.aof.rejection_observer_bandwidth = 21.0;
  cfg.reference_transition_time = 0.3;
  cfg.measurement.noise_std = 1e-4;
  cfg.measurement.encoder_counts_per_rev = 65536;
  return cfg;
}

}  // namespace flexjoint_test
