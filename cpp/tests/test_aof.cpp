#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <string>

#include <unsupported/Eigen/MatrixFunctions>

#include "flexjoint/aof.hpp"
#include "flexjoint/closed_loop.hpp"
#include "hardware_config.hpp"

using namespace flexjoint;
using flexjoint_test::hardware_config;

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
      return std::numeric_limits<double>::infinity();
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
      {[](ControllerConfig& c) { c.aof.observer_bandwidth = std::numeric_limits<double>::quiet_NaN(); }, Status::not_finite,
       "controller.aof.observer_bandwidth"},
      {[](ControllerConfig& c) { c.aof.observer_bandwidth = 5000.0; }, Status::out_of_range, "Nyquist"},
      {[](ControllerConfig& c) { c.aof.regressor_bandwidth = -1.0; }, Status::non_positive,
       "controller.aof.regressor_bandwidth"},
      {[](ControllerConfig& c) { c.aof.forgetting_time = 0.0; }, Status::non_positive,
       "controller.aof.forgetting_time"},
      {[](ControllerConfig& c) { c.aof.dead_zone = -0.1; }, Status::negative, "controller.aof.dead_zone"},
      {[](ControllerConfig& c) { c.aof.covariance(2) = -1.0; }, Status::negative, "controller.aof.covariance[2]"},
      {[](ControllerConfig& c) { c.theta_max(1) = std::numeric_limits<double>::infinity(); }, Status::out_of_range, "parameter_ranges"},
      {[](ControllerConfig& c) { c.theta_min(3) = 0.0; }, Status::non_positive, "theta4"},
      {[](ControllerConfig& c) { c.theta0(0) = std::numeric_limits<double>::quiet_NaN(); }, Status::not_finite, "controller.theta0[0]"},
      {[](ControllerConfig& c) { c.torque_limit = -1.0; }, Status::non_positive, "controller.torque_limit"},
      {[](ControllerConfig& c) { c.aof.identified_bandwidth = -1.0; }, Status::negative,
       "controller.aof.identified_bandwidth"},
      {[](ControllerConfig& c) { c.aof.identified_observer_bandwidth = std::numeric_limits<double>::quiet_NaN(); }, Status::not_finite,
       "controller.aof.identified_observer_bandwidth"},
      {[](ControllerConfig& c) { c.aof.identified_bandwidth = 4000.0; }, Status::out_of_range, "Nyquist"},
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
  c.aof.forgetting_time = std::numeric_limits<double>::infinity();
  EXPECT_EQ(ctrl.configure(c, 1e-3, &diag), Status::ok) << diag.message;
}

// The shipped hardware design (issue 9) at the stiff corner of the +-30 % box (I = J = 0.7,
// K = 52: b0 = 2.6 b0 of the box centre, beyond the binomial design's gain margin), from the
// unknown x(0) = [0.5, 0, 0, 0], quantized noisy q1, |u| <= 20 N m, theta_hat(0) = nominal:
// the start-up transient identifies 1 / b0 within 10 % by the end of the identification
// window (3 s), the feedback model follows theta_hat in the window and stays frozen after it,
// and the loop then runs the identified Butterworth gains without saturating.
TEST(Aof, StartUpIdentificationSchedulesTheFeedbackModel) {
  SimConfig cfg = hardware_config(1.0);
  cfg.plant.link_inertia = 0.7;
  cfg.plant.motor_inertia = 0.7;
  cfg.plant.stiffness = 52.0;
  cfg.plant.gravity_torque = 6.5;
  const Vec4 truth = CanonicalParams::from_plant(cfg.plant).theta();
  ClosedLoop loop;
  Diagnostic diag;
  ASSERT_EQ(loop.configure(cfg, &diag), Status::ok) << diag.message;
  const Vec4 centre = loop.aof().feedback_model();
  EXPECT_GT(centre(3) / truth(3), 2.0);  // b0 of the plant > 2x the box centre's
  Sample s;
  Vec4 frozen = Vec4::Zero();
  double worst = 0.0;
  int saturated_after_3s = 0;
  for (int k = 0; k <= 10000; ++k) {
    ASSERT_EQ(loop.step(&s), Status::ok) << "t = " << s.t;
    ASSERT_TRUE(std::isfinite(s.u));
    if (k == 3000) {  // end of the identification window (lambda t = 15, lambda = 5)
      frozen = loop.aof().feedback_model();
      EXPECT_EQ(frozen, loop.aof().theta_hat());
      EXPECT_LT(std::abs(frozen(3) / truth(3) - 1.0), 0.1) << frozen.transpose();
    }
    if (k > 3000) {
      ASSERT_EQ(loop.aof().feedback_model(), frozen) << "t = " << s.t;
      saturated_after_3s += (s.flags & Sample::kSaturated) != 0;
    }
    if (s.t >= 5.0) worst = std::max(worst, std::abs(s.x(0) - s.y_ref));
  }
  EXPECT_EQ(saturated_after_3s, 0);
  EXPECT_LT(worst, 0.01);
  EXPECT_EQ(loop.aof().flags() & Aof::kFlagReducedGain, 0);
}

// restart() (a long measurement gap) keeps what was learned (theta_hat, theta_c) and runs the
// identification window again with a new free response: the state after it round-trips.
TEST(Aof, RestartKeepsTheEstimateAndClearsTheFreeResponse) {
  SimConfig cfg = aof_config();
  cfg.measurement.noise_std = 1e-4;
  ClosedLoop loop;
  Diagnostic diag;
  ASSERT_EQ(loop.configure(cfg, &diag), Status::ok) << diag.message;
  Sample s;
  for (int k = 0; k < 1000; ++k) ASSERT_EQ(loop.step(&s), Status::ok);
  Aof a = loop.aof();
  double before[Aof::kStateSize];
  a.get_state(before);
  for (int i = 0; i < 4; ++i) EXPECT_NE(before[89 + i], 0.0);  // nu learned in the window
  a.restart();
  double after[Aof::kStateSize];
  a.get_state(after);
  for (int i = 0; i < 4; ++i) {
    EXPECT_EQ(after[81 + i], before[81 + i]);  // theta_hat
    EXPECT_EQ(after[93 + i], before[93 + i]);  // theta_c
    EXPECT_EQ(after[89 + i], 0.0);             // nu
    EXPECT_EQ(a.covariance()(i, i), before[17 + 9 * i]);
  }
  EXPECT_EQ(after[102], 0.0);  // k: the window starts again
  EXPECT_TRUE(Aof::state_valid(after));
  Aof b = a;
  b.set_state(after);
  double again[Aof::kStateSize];
  b.get_state(again);
  EXPECT_EQ(std::memcmp(after, again, sizeof(after)), 0);
}

// Disturbance-activity scheduling (aof.hpp 8.): the shipped identified gains on the nominal
// plant; without a disturbance rho stays 0 (the quiet gains, the u noise band of the nominal
// scenario), with 0.5 sin 3t it goes to the rejecting gains and the error after 7 s stays
// within the 0.01 rad (the quiet pair alone: 0.019 rad, docs/hardware.md).
TEST(Aof, DisturbanceActivitySchedulesTheRejectingGains) {
  for (const bool disturbed : {false, true}) {
    SimConfig cfg = hardware_config(0.5);
    if (disturbed) {
      cfg.disturbance.kind = DisturbanceKind::sine;
      cfg.disturbance.amplitude = 0.5;
      cfg.disturbance.frequency = 3.0;
    }
    ClosedLoop loop;
    Diagnostic diag;
    ASSERT_EQ(loop.configure(cfg, &diag), Status::ok) << diag.message;
    Sample s;
    double rho_max = 0.0, rho_window = 0.0, worst = 0.0;
    for (int k = 0; k <= 12000; ++k) {
      ASSERT_EQ(loop.step(&s), Status::ok) << "t = " << s.t;
      ASSERT_TRUE(std::isfinite(s.u));
      const double rho = loop.aof().rejection();
      ASSERT_GE(rho, 0.0);
      ASSERT_LE(rho, 1.0);
      if (k < 4000) rho_window = std::max(rho_window, rho);  // window and blend: not scheduled
      rho_max = std::max(rho_max, rho);
      if (s.t >= 7.0) worst = std::max(worst, std::abs(s.x(0) - s.y_ref));
    }
    EXPECT_EQ(rho_window, 0.0);
    if (disturbed) {
      // the activity under 0.5 sin 3t moves within 0.23-0.43 N m over 5-20 s (NumPy mirror), about
      // the shipped activity_high = 0.3; rho follows it up at 0.2 s and down at 2 s
      EXPECT_GT(loop.aof().rejection(), 0.9);
      EXPECT_GT(loop.aof().activity(), cfg.controller.aof.activity_low);
      EXPECT_LT(worst, 0.01);
    } else {
      EXPECT_EQ(rho_max, 0.0) << "activity " << loop.aof().activity();
      EXPECT_LT(loop.aof().activity(), cfg.controller.aof.activity_low);
      EXPECT_LT(worst, 0.002);
    }
  }
}

// The aof's discretizations come from the heap-free expm.hpp (issue 23 item 3; before, Eigen's
// unsupported MatrixExponential, which allocates). Both are Higham's scaling and squaring with the
// same Pade degrees, so they agree to rounding: the matrices of configure (the observer's 15 x 15
// for e linear between samples, the regression filter's 6 x 6) built as aof.hpp builds them, for
// the hardware scenario's bandwidths (start-up 1.85 x 16.5, robust 16.5, identified 11.25 and
// rejecting 21 rad/s Butterworth, lambda = 5) at dt = 1e-4, 1e-3 and 1e-2 s. Measured (GCC 12,
// x86-64, -O3): max abs difference 0, bit-identical (the same degrees, scaling and operations); the
// bound 1e-14 allows a few ulp of another compiler's contraction, while a wrong Pade degree or a
// squaring too few gives >= 1e-9.
TEST(Aof, DiscretizationMatchesEigensMatrixExponential) {
  constexpr int kN = 5;
  using M15 = Eigen::Matrix<double, 3 * kN, 3 * kN>;
  using M6 = Eigen::Matrix<double, 6, 6>;
  const double butter5[5] = {3.2360679774997897, 5.2360679774997897, 5.2360679774997897, 3.2360679774997897, 1.0};
  struct Obs {
    double wo;
    bool butterworth;
  };
  const Obs obs[] = {{1.85 * 16.5, false}, {16.5, false}, {11.25, true}, {21.0, true}};
  double worst = 0.0;
  for (const double h : {1e-4, 1e-3, 1e-2}) {
    for (const Obs& o : obs) {
      Eigen::Matrix<double, kN, 1> l;
      double binom = 1.0, power = 1.0;
      for (int i = 1; i <= kN; ++i) {
        binom = binom * (kN - i + 1) / i;
        power *= o.wo;
        l(i - 1) = (o.butterworth ? butter5[i - 1] : binom) * power;
      }
      Eigen::Matrix<double, kN, kN> a0 = Eigen::Matrix<double, kN, kN>::Zero();
      for (int i = 0; i < kN - 1; ++i) a0(i, i + 1) = 1.0;
      a0.col(0) = -l;
      M15 m = M15::Zero();
      m.block<kN, kN>(0, 0) = a0 * h;
      m.block<kN, kN>(0, kN) = Eigen::Matrix<double, kN, kN>::Identity() * h;
      m.block<kN, kN>(kN, 2 * kN) = Eigen::Matrix<double, kN, kN>::Identity();
      const M15 ours = expm(m);
      const M15 eigen = m.exp();
      ASSERT_TRUE(ours.allFinite());
      const double d = (ours - eigen).cwiseAbs().maxCoeff();
      EXPECT_LE(d, 1e-14) << "observer w_o = " << o.wo << ", dt = " << h;
      worst = std::max(worst, d);
    }
    const double lam = 5.0, lam4 = lam * lam * lam * lam;
    const Vec4 fc(lam4, 4.0 * lam * lam * lam, 6.0 * lam * lam, 4.0 * lam);
    M6 mf = M6::Zero();
    for (int i = 0; i < 3; ++i) mf(i, i + 1) = h;
    mf.block<1, 4>(3, 0) = -fc.transpose() * h;
    mf(3, 4) = lam4 * h;
    mf(4, 5) = 1.0;
    const M6 ours = expm(mf);
    const M6 eigen = mf.exp();
    const double d = (ours - eigen).cwiseAbs().maxCoeff();
    EXPECT_LE(d, 1e-14) << "regression filter, dt = " << h;
    worst = std::max(worst, d);
  }
  std::printf("aof discretization: max |expm - Eigen MatrixExponential| = %.3g\n", worst);
}
