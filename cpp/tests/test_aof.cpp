#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <string>

#include "flexjoint/aof.hpp"
#include "flexjoint/closed_loop.hpp"

using namespace flexjoint;

namespace {
// aof with a theta box of +-`frac` (multiplicative) around the true theta, so
// the feedback model (geometric centre of the box) is the truth.
SimConfig aof_config(double frac = 1.2) {
  SimConfig cfg;
  cfg.controller.kind = ControllerKind::aof;
  const Vec4 th = CanonicalParams::from_plant(cfg.plant).theta();
  cfg.controller.theta0 = th;
  cfg.controller.theta_min = th / frac;
  cfg.controller.theta_max = th * frac;
  cfg.reference_transition_time = 0.3;
  return cfg;
}

double max_error_after(ClosedLoop& loop, int n, double t_from, bool* ok) {
  Sample s;
  double worst = 0.0;
  *ok = true;
  for (int k = 0; k < n; ++k) {
    if (loop.step(&s) != Status::ok) {
      *ok = false;
      return INFINITY;
    }
    if (s.t >= t_from) worst = std::max(worst, std::abs(s.x(0) - s.y_ref));
  }
  return worst;
}
}  // namespace

// Known model, no noise, estimator off: feedback linearization with separation,
// so the tracking error decays with (s + w_c)^4 (s + w_o)^5.
TEST(Aof, KnownModelTracksTightly) {
  SimConfig cfg = aof_config();
  cfg.controller.aof.covariance.setZero();
  ClosedLoop loop;
  Diagnostic diag;
  ASSERT_EQ(loop.configure(cfg, &diag), Status::ok) << diag.message;
  bool ok = false;
  const double worst = max_error_after(loop, 10001, 5.0, &ok);
  ASSERT_TRUE(ok);
  EXPECT_LT(worst, 1e-4);
  EXPECT_EQ(loop.aof().theta_hat(), cfg.controller.theta0);
  EXPECT_LT((loop.aof().feedback_model() - cfg.controller.theta0).norm(), 1e-12);
}

// With the true theta at the start and noise-free data the estimator's prediction
// error is only the discretization's: theta_hat stays close to theta.
TEST(Aof, EstimatorStaysAtTheTruth) {
  SimConfig cfg = aof_config();
  cfg.reference.n_terms = 2;
  cfg.reference.amplitude[1] = 0.5;
  cfg.reference.frequency[1] = 2.3;
  cfg.reference.phase[1] = 0.0;
  ClosedLoop loop;
  Diagnostic diag;
  ASSERT_EQ(loop.configure(cfg, &diag), Status::ok) << diag.message;
  bool ok = false;
  (void)max_error_after(loop, 10001, 0.0, &ok);
  ASSERT_TRUE(ok);
  const Vec4 rel = (loop.aof().theta_hat().array() / cfg.controller.theta0.array() - 1.0).abs();
  EXPECT_LT(rel.maxCoeff(), 0.05) << rel.transpose();
}

TEST(Aof, TorqueLimitBoundsAndFiniteUnderNoise) {
  SimConfig cfg = aof_config(1.5);
  cfg.controller.theta0 = cfg.controller.theta0 * 0.5;  // outside the box: starts at its projection
  cfg.controller.torque_limit = 3.0;
  cfg.measurement.noise_std = 1e-3;
  cfg.measurement.encoder_counts_per_rev = 4096;
  cfg.reference_transition_time = 0.0;  // 0.5 rad step: the limit is hit
  ClosedLoop loop;
  Diagnostic diag;
  ASSERT_EQ(loop.configure(cfg, &diag), Status::ok) << diag.message;
  Sample s;
  int saturated = 0;
  for (int k = 0; k < 8000; ++k) {
    ASSERT_EQ(loop.step(&s), Status::ok) << "t = " << s.t;
    ASSERT_TRUE(std::isfinite(s.u));
    ASSERT_LE(std::abs(s.u), 3.0);
    saturated += (s.flags & Sample::kSaturated) != 0;
    for (int i = 0; i < 4; ++i) {
      ASSERT_GE(s.theta_hat(i), cfg.controller.theta_min(i));
      ASSERT_LE(s.theta_hat(i), cfg.controller.theta_max(i));
    }
    ASSERT_TRUE(s.z_hat.allFinite());
  }
  EXPECT_GT(saturated, 0);
  EXPECT_LT(std::abs(s.x(0) - s.y_ref), 0.05);
}

TEST(Aof, ResetIsDeterministic) {
  SimConfig cfg = aof_config(1.35);
  cfg.controller.theta0 = cfg.controller.theta0 * 0.8;
  cfg.measurement.noise_std = 1e-4;
  ClosedLoop loop;
  Diagnostic diag;
  ASSERT_EQ(loop.configure(cfg, &diag), Status::ok) << diag.message;
  Sample a, b;
  for (int k = 0; k < 3000; ++k) ASSERT_EQ(loop.step(&a), Status::ok);
  loop.reset();
  for (int k = 0; k < 3000; ++k) ASSERT_EQ(loop.step(&b), Status::ok);
  EXPECT_EQ(a.u, b.u);
  EXPECT_EQ(a.theta_hat, b.theta_hat);
}

TEST(Aof, RejectsInvalidConfigurationAndKeepsTheOldOne) {
  Aof ctrl;
  Diagnostic diag;
  SimConfig good = aof_config();
  ASSERT_EQ(ctrl.configure(good.controller, 1e-3, &diag), Status::ok) << diag.message;
  const Vec4 fb = ctrl.feedback_model();
  struct Case {
    void (*mutate)(ControllerConfig&);
    Status status;
    const char* words;
  };
  const Case cases[] = {
      {[](ControllerConfig& c) { c.aof.bandwidth = 0.0; }, Status::non_positive, "controller.aof.bandwidth"},
      {[](ControllerConfig& c) { c.aof.observer_bandwidth = NAN; }, Status::not_finite,
       "controller.aof.observer_bandwidth"},
      {[](ControllerConfig& c) { c.aof.observer_bandwidth = 5000.0; }, Status::out_of_range, "Nyquist"},
      {[](ControllerConfig& c) { c.aof.regressor_bandwidth = -1.0; }, Status::non_positive,
       "controller.aof.regressor_bandwidth"},
      {[](ControllerConfig& c) { c.aof.forgetting_time = 0.0; }, Status::non_positive,
       "controller.aof.forgetting_time"},
      {[](ControllerConfig& c) { c.aof.dead_zone = -0.1; }, Status::negative, "controller.aof.dead_zone"},
      {[](ControllerConfig& c) { c.aof.covariance(2) = -1.0; }, Status::negative, "controller.aof.covariance[2]"},
      {[](ControllerConfig& c) { c.theta_max(1) = INFINITY; }, Status::out_of_range, "parameter_ranges"},
      {[](ControllerConfig& c) { c.theta_min(3) = 0.0; }, Status::non_positive, "theta4"},
      {[](ControllerConfig& c) { c.theta0(0) = NAN; }, Status::not_finite, "controller.theta0[0]"},
      {[](ControllerConfig& c) { c.torque_limit = -1.0; }, Status::non_positive, "controller.torque_limit"},
  };
  for (const Case& k : cases) {
    ControllerConfig c = good.controller;
    k.mutate(c);
    Diagnostic d;
    EXPECT_EQ(ctrl.configure(c, 1e-3, &d), k.status) << d.message;
    EXPECT_NE(std::string(d.message).find(k.words), std::string::npos) << d.message;
    EXPECT_EQ(ctrl.feedback_model(), fb);
  }
  // forgetting_time = inf is valid (no drift)
  ControllerConfig c = good.controller;
  c.aof.forgetting_time = INFINITY;
  EXPECT_EQ(ctrl.configure(c, 1e-3, &diag), Status::ok) << diag.message;
}
