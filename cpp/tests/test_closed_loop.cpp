#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <vector>

#include "flexjoint/closed_loop.hpp"

using namespace flexjoint;

namespace {
std::vector<Sample> run(ClosedLoop& loop, int n) {
  std::vector<Sample> out(static_cast<size_t>(n));
  for (int k = 0; k < n; ++k) EXPECT_EQ(loop.step(&out[static_cast<size_t>(k)]), Status::ok) << k;
  return out;
}
}  // namespace

TEST(ClosedLoop, DefaultIsThePaperScenario) {
  ClosedLoop loop;
  const SimConfig& c = loop.config();
  EXPECT_EQ(c.controller.kind, ControllerKind::adsc);
  EXPECT_DOUBLE_EQ(c.dt, 1e-3);
  EXPECT_EQ(c.x0, Vec4(0.5, 0, 0, 0));
  EXPECT_EQ(c.controller.observer.gains, Vec4(10, 50, 110, 80));
  EXPECT_EQ(c.controller.surface_gains, Vec4(10, 9, 6, 4));
  EXPECT_EQ(c.controller.adaptation_gains, Vec4(950, 60, 830, 0.3));
  EXPECT_EQ(c.controller.filter_time_constants, Vec3(0.2, 0.2, 0.2));
}

TEST(ClosedLoop, ResetGivesBitIdenticalRuns) {
  for (ControllerKind kind : {ControllerKind::open_loop, ControllerKind::backstepping, ControllerKind::dsc,
                              ControllerKind::adsc}) {
    SimConfig cfg;
    cfg.controller.kind = kind;
    cfg.controller.filter_time_constants = Vec3::Constant(0.005);
    cfg.n_plant_changes = 1;
    cfg.plant_changes[0].time = 0.5;
    cfg.plant_changes[0].mask = PlantChange::kMgl;
    cfg.plant_changes[0].params.gravity_torque = 7.5;
    ClosedLoop loop;
    Diagnostic diag;
    ASSERT_EQ(loop.configure(cfg, &diag), Status::ok) << diag.message;
    const auto a = run(loop, 2000);
    loop.reset();
    const auto b = run(loop, 2000);
    ASSERT_EQ(a.size(), b.size());
    EXPECT_EQ(std::memcmp(a.data(), b.data(), a.size() * sizeof(Sample)), 0) << controller_kind_name(kind);
  }
}

TEST(ClosedLoop, PlantChangeAppliesAtItsSample) {
  SimConfig cfg;
  cfg.controller.kind = ControllerKind::open_loop;
  cfg.n_plant_changes = 1;
  cfg.plant_changes[0].time = 0.010;
  cfg.plant_changes[0].mask = PlantChange::kMgl;
  cfg.plant_changes[0].params.gravity_torque = 7.5;
  ClosedLoop loop;
  Diagnostic diag;
  ASSERT_EQ(loop.configure(cfg, &diag), Status::ok) << diag.message;
  Sample s;
  for (int k = 0; k < 10; ++k) {
    ASSERT_EQ(loop.step(&s), Status::ok);
    EXPECT_DOUBLE_EQ(loop.plant().params().gravity_torque, 5.0) << k;
  }
  ASSERT_EQ(loop.step(&s), Status::ok);  // sample at t = 0.010
  EXPECT_DOUBLE_EQ(s.t, 0.010);
  EXPECT_DOUBLE_EQ(loop.plant().params().gravity_torque, 7.5);
  EXPECT_DOUBLE_EQ(loop.plant().params().stiffness, 40.0);
  loop.reset();
  EXPECT_DOUBLE_EQ(loop.plant().params().gravity_torque, 5.0);
}

TEST(ClosedLoop, DivergenceStopsWithStatusAndTime) {
  SimConfig cfg;
  cfg.controller.kind = ControllerKind::open_loop;
  cfg.controller.open_loop_input.amplitude[0] = 0.0;
  cfg.x0 = Vec4(0.5, 0, 0, 0);
  cfg.divergence_bound = 0.4;  // x0(0) = 0.5 is already beyond it: the first sample stops
  ClosedLoop loop;
  Diagnostic diag;
  ASSERT_EQ(loop.configure(cfg, &diag), Status::ok);
  Sample s;
  EXPECT_EQ(loop.step(&s), Status::diverged);
  EXPECT_DOUBLE_EQ(loop.stopped_at(), 0.0);
  EXPECT_EQ(loop.step(&s), Status::stopped);
  // A constant large torque drives the motor beyond a bound of 10 rad/s.
  cfg.divergence_bound = 10.0;
  cfg.controller.open_loop_input.amplitude[0] = 100.0;
  cfg.controller.open_loop_input.frequency[0] = 0.0;
  cfg.controller.open_loop_input.phase[0] = M_PI / 2;
  ASSERT_EQ(loop.configure(cfg, &diag), Status::ok);
  Status st = Status::ok;
  int k = 0;
  double last_ok_x = 0.0;
  for (; k < 100000 && st == Status::ok; ++k) {
    st = loop.step(&s);
    if (st == Status::ok) {
      EXPECT_TRUE(s.x.allFinite());
      last_ok_x = s.x.cwiseAbs().maxCoeff();
    }
  }
  EXPECT_EQ(st, Status::diverged);
  EXPECT_LE(last_ok_x, 10.0);
  EXPECT_GT(loop.stopped_at(), 0.0);
  EXPECT_DOUBLE_EQ(loop.stopped_at(), (k - 1) * 1e-3);
}

TEST(ClosedLoop, InvalidConfigurationLeavesLoopUnchanged) {
  ClosedLoop loop;
  Sample s;
  for (int k = 0; k < 100; ++k) ASSERT_EQ(loop.step(&s), Status::ok);
  const Vec4 x_before = loop.plant().state();
  const double t_before = loop.time();
  struct Case {
    const char* what;
    void (*mutate)(SimConfig&);
    Status expected;
  };
  const Case cases[] = {
      {"dt <= 0", [](SimConfig& c) { c.dt = 0.0; }, Status::non_positive},
      {"dt NaN", [](SimConfig& c) { c.dt = std::nan(""); }, Status::not_finite},
      {"I <= 0", [](SimConfig& c) { c.plant.link_inertia = -1.0; }, Status::non_positive},
      {"K inf", [](SimConfig& c) { c.plant.stiffness = INFINITY; }, Status::not_finite},
      {"k not Hurwitz", [](SimConfig& c) { c.controller.observer.gains = Vec4(1, 1, 10, 1); }, Status::not_hurwitz},
      {"tau < dt", [](SimConfig& c) { c.controller.filter_time_constants(2) = 1e-4; }, Status::tau_below_dt},
      {"negative gain", [](SimConfig& c) { c.controller.surface_gains(0) = -10; }, Status::negative},
      {"bad kind", [](SimConfig& c) { c.controller.kind = static_cast<ControllerKind>(7); }, Status::bad_kind},
      {"x0 NaN", [](SimConfig& c) { c.x0(2) = std::nan(""); }, Status::not_finite},
      {"bad substeps", [](SimConfig& c) { c.plant_substeps = 0; }, Status::out_of_range},
      {"too many terms", [](SimConfig& c) { c.reference.n_terms = 9; }, Status::out_of_range},
      {"change to K = 0",
       [](SimConfig& c) {
         c.n_plant_changes = 1;
         c.plant_changes[0].mask = PlantChange::kK;
         c.plant_changes[0].params.stiffness = 0.0;
       },
       Status::non_positive},
      {"bad disturbance kind", [](SimConfig& c) { c.disturbance.kind = static_cast<DisturbanceKind>(5); },
       Status::bad_kind},
  };
  for (const Case& c : cases) {
    SimConfig cfg;
    c.mutate(cfg);
    Diagnostic diag;
    EXPECT_EQ(loop.configure(cfg, &diag), c.expected) << c.what << ": " << diag.message;
    EXPECT_NE(diag.message[0], '\0') << c.what;
    EXPECT_EQ(loop.plant().state(), x_before) << c.what;
    EXPECT_EQ(loop.time(), t_before) << c.what;
  }
}

TEST(ClosedLoop, SetControllerSameKindKeepsState) {
  ClosedLoop loop;
  Sample s;
  for (int k = 0; k < 100; ++k) ASSERT_EQ(loop.step(&s), Status::ok);
  const Vec4 theta = loop.adsc().theta_hat();
  ControllerConfig c = loop.config().controller;
  c.adaptation_gains.setZero();
  Diagnostic diag;
  ASSERT_EQ(loop.set_controller(c, &diag), Status::ok) << diag.message;
  EXPECT_EQ(loop.adsc().theta_hat(), theta);
  ASSERT_EQ(loop.step(&s), Status::ok);
  EXPECT_EQ(s.theta_hat, theta);  // Lambda = 0: frozen
  c.filter_time_constants(0) = 0.0;
  EXPECT_EQ(loop.set_controller(c, &diag), Status::non_positive);
}
