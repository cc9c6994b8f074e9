#include <gtest/gtest.h>

#include <cmath>
#include <cstddef>
#include <cstring>
#include <limits>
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

// The batch calls are the per-sample loop, bit for bit, including a stop in
// the middle of the batch (the printed ADSC design diverges near t = 0.7 s).
TEST(ClosedLoop, BatchRunEqualsSteps) {
  struct Case {
    ControllerKind kind;
    double tau;
  };
  for (const Case c : {Case{ControllerKind::open_loop, 0.005}, Case{ControllerKind::backstepping, 0.005},
                       Case{ControllerKind::dsc, 0.02}, Case{ControllerKind::adsc, 0.005},
                       Case{ControllerKind::adsc, 0.2}, Case{ControllerKind::lqg, 0.005},
                       Case{ControllerKind::aof, 0.005}}) {
    SimConfig cfg;
    cfg.controller.kind = c.kind;
    cfg.controller.filter_time_constants = Vec3::Constant(c.tau);
    if (c.kind == ControllerKind::dsc || c.kind == ControllerKind::lqg || c.kind == ControllerKind::aof) {
      cfg.measurement.noise_std = 1e-4;  // y != q1: the plant computes its own sin q1
      cfg.measurement.noise_seed = 3;
    }
    cfg.n_plant_changes = 1;
    cfg.plant_changes[0].time = 0.5;
    cfg.plant_changes[0].mask = PlantChange::kMgl;
    cfg.plant_changes[0].params.gravity_torque = 7.5;
    if (c.kind == ControllerKind::aof) {  // aof needs a finite theta box: +-20 % around the truth
      const Vec4 th = CanonicalParams::from_plant(cfg.plant).theta();
      cfg.controller.theta0 = th;
      cfg.controller.theta_min = th / 1.2;
      cfg.controller.theta_max = th * 1.2;
      cfg.reference_transition_time = 0.3;
    }
    ClosedLoop loop;
    Diagnostic diag;
    ASSERT_EQ(loop.configure(cfg, &diag), Status::ok) << diag.message;
    const std::size_t n = 3000;
    std::vector<Sample> a(n), b(n);
    std::size_t n_a = 0;
    Status sa = Status::ok;
    for (; n_a < n; ++n_a) {
      sa = loop.step(&a[n_a]);
      if (sa != Status::ok) break;
    }
    loop.reset();
    std::size_t n_b = 12345;
    const Status sb = loop.run(b.data(), n, &n_b);
    const char* name = controller_kind_name(c.kind);
    EXPECT_EQ(sa, sb) << name;
    ASSERT_EQ(n_a, n_b) << name;
    EXPECT_EQ(std::memcmp(a.data(), b.data(), n_a * sizeof(Sample)), 0) << name;
    if (c.tau == 0.2) {
      EXPECT_EQ(sb, Status::diverged);  // the printed design: the stop lands inside the batch
      EXPECT_LT(n_b, n);
      EXPECT_EQ(loop.run(b.data(), 10, &n_b), Status::stopped);
      EXPECT_EQ(n_b, 0u);
    } else {
      EXPECT_EQ(sb, Status::ok) << name;
    }
    // run_into without the estimates: the same t, x, u, y_ref, y_meas, flags.
    loop.reset();
    std::size_t n_c = 0, seen = 0;
    bool same = true;
    const Status sc = loop.run_into(
        n, false,
        [&](std::size_t k, const Sample& s) noexcept {
          same = same && k == seen && s.t == a[k].t && s.x == a[k].x && s.u == a[k].u && s.y_ref == a[k].y_ref &&
                 s.y_meas == a[k].y_meas && s.flags == a[k].flags;
          ++seen;
        },
        &n_c);
    EXPECT_EQ(sc, sa) << name;
    EXPECT_EQ(n_c, n_a) << name;
    EXPECT_EQ(seen, n_a) << name;
    EXPECT_TRUE(same) << name;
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
      {"K inf", [](SimConfig& c) { c.plant.stiffness = std::numeric_limits<double>::infinity(); }, Status::not_finite},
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
