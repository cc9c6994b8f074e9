#include <gtest/gtest.h>

#include <cmath>

#include "flexjoint/adsc.hpp"
#include "flexjoint/closed_loop.hpp"

using namespace flexjoint;

namespace {
SimConfig adsc_config(double tau) {
  SimConfig cfg;
  cfg.controller.kind = ControllerKind::adsc;
  cfg.controller.filter_time_constants = Vec3::Constant(tau);
  return cfg;
}
}  // namespace

// With theta_hat frozen at the true theta (Lambda = 0) and small filters the
// design is a linear output-feedback tracker: it must track sin t.
TEST(Adsc, FrozenTrueThetaTracks) {
  SimConfig cfg = adsc_config(0.005);
  cfg.controller.adaptation_gains.setZero();
  cfg.controller.theta0 = CanonicalParams::from_plant(cfg.plant).theta();
  ClosedLoop loop;
  Diagnostic diag;
  ASSERT_EQ(loop.configure(cfg, &diag), Status::ok) << diag.message;
  Sample s;
  double worst_late = 0.0;
  for (int k = 0; k <= 20000; ++k) {
    ASSERT_EQ(loop.step(&s), Status::ok) << "t = " << s.t;
    if (s.t >= 10.0) worst_late = std::max(worst_late, std::abs(s.x(0) - s.y_ref));
    EXPECT_EQ(s.theta_hat, cfg.controller.theta0);
  }
  EXPECT_LT(worst_late, 1e-2);
  // With the true parameters the state estimate converges (z~' = A0 z~).
  EXPECT_LT((s.z_hat_true_params - x_to_z(s.x, cfg.plant)).norm(), 1e-3);
}

TEST(Adsc, AdaptationFromZeroTracksWithSmallFilters) {
  SimConfig cfg = adsc_config(0.005);
  ClosedLoop loop;
  Diagnostic diag;
  ASSERT_EQ(loop.configure(cfg, &diag), Status::ok) << diag.message;
  Sample s;
  double worst_late = 0.0;
  for (int k = 0; k <= 20000; ++k) {
    ASSERT_EQ(loop.step(&s), Status::ok) << "t = " << s.t;
    if (s.t >= 10.0) worst_late = std::max(worst_late, std::abs(s.x(0) - s.y_ref));
  }
  EXPECT_LT(worst_late, 5e-2);
}

TEST(Adsc, LeakageWithoutExcitationDecaysThetaHat) {
  // s1 = 0 throughout if y = y_d = 0: theta_hat' = -Lambda eta theta_hat exactly.
  Adsc adsc;
  ControllerConfig c;
  c.leakage = 0.1;
  c.theta0 = Vec4(1.0, 1.0, 1.0, 1.0);
  Diagnostic diag;
  ASSERT_EQ(adsc.configure(c, 1e-3, &diag), Status::ok);
  adsc.reset();
  double u = 0.0;
  for (int k = 0; k <= 1000; ++k) ASSERT_EQ(adsc.step(0.0, 0.0, 0.0, &u), Status::ok);
  for (int i = 0; i < 4; ++i) {
    const double rate = c.adaptation_gains(i) * c.leakage;
    // Trapezoidal rule: ((1 - h r/2)/(1 + h r/2))^1000 vs exp(-r); both checked.
    const double tr = std::pow((1 - 0.5e-3 * rate) / (1 + 0.5e-3 * rate), 1000);
    EXPECT_NEAR(adsc.theta_hat()(i), tr, 1e-12);
    EXPECT_NEAR(adsc.theta_hat()(i), std::exp(-rate), 1e-3 + 0.02 * std::exp(-rate));
  }
}

TEST(Adsc, RejectsInvalidGainsAndKeepsConfiguration) {
  Adsc adsc;
  ControllerConfig c;
  Diagnostic diag;
  ASSERT_EQ(adsc.configure(c, 1e-3, &diag), Status::ok);
  ControllerConfig bad = c;
  bad.adaptation_gains(2) = -1.0;
  EXPECT_EQ(adsc.configure(bad, 1e-3, &diag), Status::negative);
  EXPECT_NE(std::string(diag.message).find("adaptation_gains[2]"), std::string::npos) << diag.message;
  bad = c;
  bad.observer.gains = Vec4(1, 1, 1, 1);
  EXPECT_EQ(adsc.configure(bad, 1e-3, &diag), Status::not_hurwitz);
  bad = c;
  bad.filter_time_constants(0) = 1e-4;
  EXPECT_EQ(adsc.configure(bad, 1e-3, &diag), Status::tau_below_dt);
  bad = c;
  bad.leakage = -0.5;
  EXPECT_EQ(adsc.configure(bad, 1e-3, &diag), Status::negative);
  bad = c;
  bad.theta0(1) = std::numeric_limits<double>::infinity();
  EXPECT_EQ(adsc.configure(bad, 1e-3, &diag), Status::not_finite);
  EXPECT_EQ(adsc.config().adaptation_gains, c.adaptation_gains);
  EXPECT_EQ(adsc.config().filter_time_constants, c.filter_time_constants);
}

namespace {
SimConfig practical() {
  SimConfig cfg = adsc_config(0.02);
  cfg.controller.torque_limit = 20.0;
  const Vec4 theta = CanonicalParams::from_plant(cfg.plant).theta();
  cfg.controller.theta0 = 1.5 * theta;
  cfg.controller.theta_min = 0.5 * theta;
  cfg.controller.theta_max = 2.0 * theta;
  cfg.measurement.encoder_counts_per_rev = 65536;
  cfg.measurement.noise_std = 1e-4;
  cfg.reference_transition_time = 0.3;
  return cfg;
}
}  // namespace

TEST(Adsc, TorqueLimitAndProjectionAreRespectedUnderNoise) {
  SimConfig cfg = practical();
  cfg.controller.filter_time_constants = Vec3::Constant(0.005);  // noisy enough to saturate
  ClosedLoop loop;
  Diagnostic diag;
  ASSERT_EQ(loop.configure(cfg, &diag), Status::ok) << diag.message;
  Sample s;
  int saturated = 0, projected = 0;
  for (int k = 0; k <= 5000; ++k) {
    const Status st = loop.step(&s);
    if (st != Status::ok) break;
    ASSERT_TRUE(std::isfinite(s.u));
    ASSERT_LE(std::abs(s.u), 20.0);
    for (int i = 0; i < 4; ++i) {
      ASSERT_GE(s.theta_hat(i), cfg.controller.theta_min(i));
      ASSERT_LE(s.theta_hat(i), cfg.controller.theta_max(i));
    }
    saturated += (s.flags & Sample::kSaturated) != 0;
    projected += (s.flags & Sample::kProjection) != 0;
    if (std::abs(s.u) == 20.0) {
      EXPECT_TRUE(s.flags & Sample::kSaturated);
    }
  }
  EXPECT_GT(saturated, 0);  // the test exercises the limit
  EXPECT_GT(projected, 0);  // and the bounds
}

// The K-filter v is driven by the applied torque: with the true parameters the
// estimate stays exact (z~' = A0 z~) even while u is clamped.
TEST(Adsc, KFiltersSeeTheAppliedTorque) {
  SimConfig cfg = adsc_config(0.005);
  cfg.controller.torque_limit = 5.0;
  cfg.controller.adaptation_gains.setZero();
  cfg.controller.theta0 = CanonicalParams::from_plant(cfg.plant).theta();
  ClosedLoop loop;
  Diagnostic diag;
  ASSERT_EQ(loop.configure(cfg, &diag), Status::ok) << diag.message;
  Sample s;
  int saturated = 0;
  for (int k = 0; k <= 8000; ++k) {
    ASSERT_EQ(loop.step(&s), Status::ok);
    saturated += (s.flags & Sample::kSaturated) != 0;
  }
  EXPECT_GT(saturated, 10);
  // |z| ~ 45 here; a K-filter fed the unclamped command would be off by the
  // integral of thousands of N m.
  EXPECT_LT((s.z_hat_true_params - x_to_z(s.x, cfg.plant)).norm(), 5e-3);
}

TEST(Adsc, AdaptationPausesWhileSaturated) {
  Adsc adsc;
  ControllerConfig c;
  c.torque_limit = 1e-3;  // every step saturates
  c.filter_time_constants = Vec3::Constant(0.005);
  c.theta0 = Vec4(1.0, 0.1, 4.0, 0.02);
  Diagnostic diag;
  ASSERT_EQ(adsc.configure(c, 1e-3, &diag), Status::ok);
  adsc.reset();
  double u = 0;
  ASSERT_EQ(adsc.step(0.5, 0.0, 1.0, &u), Status::ok);  // first: no update yet
  for (int k = 1; k < 100; ++k) ASSERT_EQ(adsc.step(0.5, std::sin(k * 1e-3), std::cos(k * 1e-3), &u), Status::ok);
  EXPECT_EQ(adsc.theta_hat(), c.theta0);  // eta = 0: frozen
  EXPECT_LE(std::abs(u), 1e-3);
}

TEST(Adsc, RejectsBadPracticalOptions) {
  Adsc adsc;
  Diagnostic diag;
  ControllerConfig c;
  c.torque_limit = 0.0;
  EXPECT_EQ(adsc.configure(c, 1e-3, &diag), Status::non_positive);
  c = ControllerConfig{};
  c.theta_min = Vec4(0, 0, 0, 0);
  c.theta_max = Vec4(1, 1, 1, 1);
  EXPECT_EQ(adsc.configure(c, 1e-3, &diag), Status::non_positive);  // theta4 lower bound 0
  EXPECT_NE(std::string(diag.message).find("theta4"), std::string::npos) << diag.message;
  c.theta_min(3) = 0.01;
  c.theta0 = Vec4(2, 2, 2, 0.5);
  EXPECT_EQ(adsc.configure(c, 1e-3, &diag), Status::out_of_range);  // theta0 outside
  c.theta0 = Vec4(0.5, 0.5, 0.5, 0.5);
  c.theta_max(2) = -1;
  EXPECT_EQ(adsc.configure(c, 1e-3, &diag), Status::out_of_range);  // lo > hi
}

TEST(Adsc, StartsWithoutTorqueSpikeWithTransition) {
  SimConfig cfg = adsc_config(0.005);
  auto peak = [](const SimConfig& c) {
    ClosedLoop loop;
    Diagnostic diag;
    EXPECT_EQ(loop.configure(c, &diag), Status::ok) << diag.message;
    Sample s;
    double m = 0;
    for (int k = 0; k < 200; ++k) {
      EXPECT_EQ(loop.step(&s), Status::ok);
      m = std::max(m, std::abs(s.u));
    }
    return m;
  };
  const double raw = peak(cfg);
  cfg.reference_transition_time = 0.3;
  cfg.controller.kfilter_init = KFilterInit::rest;
  const double shaped = peak(cfg);
  EXPECT_GT(raw, 1000.0);
  EXPECT_LT(shaped, raw / 10.0) << raw << " -> " << shaped;
}
