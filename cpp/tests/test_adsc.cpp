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
