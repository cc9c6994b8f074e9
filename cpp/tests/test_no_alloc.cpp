// Proves the real-time claim: after configure, 10^5 closed-loop steps (and
// reset, set_plant_params, set_controller) perform zero heap allocations.
#include <gtest/gtest.h>

#include "alloc_counter.hpp"
#include "flexjoint/closed_loop.hpp"

using namespace flexjoint;
using flexjoint::testing::AllocationGuard;

TEST(NoAllocation, CounterSeesAllocations) {
  if (!flexjoint::testing::allocation_counting_available()) GTEST_SKIP() << "no allocation counting under sanitizers";
  // The guard must be able to fail: a vector allocation is counted.
  AllocationGuard guard;
  auto* p = new std::vector<double>(100);
  const std::size_t n = guard.count();
  delete p;
  EXPECT_GE(n, 1u);
}

class NoAllocationPerKind : public ::testing::TestWithParam<ControllerKind> {};

TEST_P(NoAllocationPerKind, HundredThousandClosedLoopSteps) {
  if (!flexjoint::testing::allocation_counting_available()) GTEST_SKIP() << "no allocation counting under sanitizers";
  SimConfig cfg;
  cfg.controller.kind = GetParam();
  cfg.controller.filter_time_constants = Vec3::Constant(0.005);
  cfg.disturbance.kind = DisturbanceKind::sine;
  cfg.disturbance.amplitude = 0.5;
  cfg.disturbance.frequency = 3.0;
  cfg.n_plant_changes = 1;
  cfg.plant_changes[0].time = 50.0;
  cfg.plant_changes[0].mask = PlantChange::kMgl;
  cfg.plant_changes[0].params.gravity_torque = 7.5;
  if (GetParam() == ControllerKind::dob) {  // dob is for stiff joints: one of issue 21's
    cfg.plant.link_inertia = 0.8;
    cfg.plant.motor_inertia = 0.4;
    cfg.plant.stiffness = 4000.0;
    cfg.plant.gravity_torque = 8.0;
  }
  if (GetParam() == ControllerKind::aof || GetParam() == ControllerKind::dob) {  // they need a theta box
    const Vec4 th = CanonicalParams::from_plant(cfg.plant).theta();
    cfg.controller.theta_min = th * 0.5;
    cfg.controller.theta_max = th * 2.0;
    cfg.controller.torque_limit = 20.0;
    cfg.measurement.noise_std = 1e-4;
  }
  ClosedLoop loop;
  Diagnostic diag;
  ASSERT_EQ(loop.configure(cfg, &diag), Status::ok) << diag.message;
  Sample s;
  double checksum = 0.0;
  int ok_steps = 0;
  std::size_t allocations = 0;
  {
    AllocationGuard guard;
    for (int k = 0; k < 100000; ++k) {
      if (loop.step(&s) != Status::ok) break;
      checksum += s.u;
      ++ok_steps;
    }
    loop.reset();
    PlantParams p;
    p.gravity_torque = 6.0;
    (void)loop.set_plant_params(p, &diag);
    ControllerConfig c = cfg.controller;
    c.surface_gains(0) = 12.0;
    (void)loop.set_controller(c, &diag);
    for (int k = 0; k < 1000; ++k) (void)loop.step(&s);
    allocations = guard.count();
  }
  EXPECT_EQ(allocations, 0u);
  EXPECT_EQ(ok_steps, 100000);
  EXPECT_EQ(loop.sample_index(), 1000);
  EXPECT_TRUE(std::isfinite(checksum));
}

INSTANTIATE_TEST_SUITE_P(AllKinds, NoAllocationPerKind,
                         ::testing::Values(ControllerKind::open_loop, ControllerKind::backstepping,
                                           ControllerKind::dsc, ControllerKind::adsc, ControllerKind::lqg,
                                           ControllerKind::aof, ControllerKind::dob),
                         [](const ::testing::TestParamInfo<ControllerKind>& param_info) {
                           switch (param_info.param) {
                             case ControllerKind::open_loop: return std::string("open_loop");
                             case ControllerKind::backstepping: return std::string("backstepping");
                             case ControllerKind::dsc: return std::string("dsc");
                             case ControllerKind::adsc: return std::string("adsc");
                             case ControllerKind::lqg: return std::string("lqg");
                             case ControllerKind::aof: return std::string("aof");
                             case ControllerKind::dob: return std::string("dob");
                           }
                           return std::string("unknown");
                         });
