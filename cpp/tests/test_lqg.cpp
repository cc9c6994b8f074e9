// The known-model baseline (lqg.hpp): design stability over the bandwidth
// range, the DARE solver, allocation-free steps, torque bound, no NaN under
// noise, start-up from an unknown x(0), rejected configurations.
#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <cstring>

#include <Eigen/Eigenvalues>

#include "alloc_counter.hpp"
#include "flexjoint/closed_loop.hpp"
#include "flexjoint/lqg.hpp"

using namespace flexjoint;

namespace {

/// The issue-4 scenario (1 kHz, q1 only, 65536 counts/rev, noise 1e-4 rad, |u| <= 20 N m).
SimConfig issue4(double bandwidth = 12.0, double observer_bandwidth = 14.0) {
  SimConfig cfg;
  cfg.measurement.encoder_counts_per_rev = 65536;
  cfg.measurement.noise_std = 1e-4;
  cfg.controller.kind = ControllerKind::lqg;
  cfg.controller.torque_limit = 20.0;
  cfg.controller.bandwidth = bandwidth;
  cfg.controller.observer_bandwidth = observer_bandwidth;
  return cfg;
}

/// The sampled loop linearized about the origin (nominal plant, no limit, rung j):
/// state [x_k, xi+_{k-1}] with the plant as the exact ZOH of its linearization.
Eigen::Matrix<double, 9, 9> closed_loop_matrix(const Lqg& c, double dt, int rung) {
  const PlantParams& p = c.model();
  const double I = p.link_inertia, J = p.motor_inertia, K = p.stiffness, M = p.gravity_torque;
  Eigen::Matrix<double, 5, 5> m = Eigen::Matrix<double, 5, 5>::Zero();
  m(0, 1) = 1.0;
  m(1, 0) = -(K + M) / I;
  m(1, 2) = K / I;
  m(2, 3) = 1.0;
  m(3, 0) = K / J;
  m(3, 2) = -K / J;
  m(3, 4) = 1.0 / J;
  const Eigen::Matrix<double, 5, 5> e = expm(Eigen::Matrix<double, 5, 5>(m * dt));
  const Mat4 ap = e.block<4, 4>(0, 0);
  const Vec4 bp = e.block<4, 1>(0, 4);
  Vec5 w;
  w.head<4>() = -c.feedback_gain(rung);
  w(4) = 1.0;
  // xi+_k = (I - L C)(Phi + Gu w^T) xi+_{k-1} + L x_k(0);  u_k = w^T xi+_k.
  Mat5 il = Mat5::Identity();
  il.col(0) -= c.kalman_gain();
  const Mat5 ctrl = il * (c.phi() + c.input_gain() * w.transpose());
  Eigen::Matrix<double, 9, 9> a = Eigen::Matrix<double, 9, 9>::Zero();
  // x_{k+1} = ap x_k + bp w^T (ctrl xi+_{k-1} + L x_k(0))
  a.block<4, 4>(0, 0) = ap;
  a.block<4, 1>(0, 0) += bp * w.dot(c.kalman_gain());
  a.block<4, 5>(0, 4) = bp * (w.transpose() * ctrl);
  a.block<5, 1>(4, 0) = c.kalman_gain();
  a.block<5, 5>(4, 4) = ctrl;
  return a;
}

double spectral_radius(const Eigen::Matrix<double, 9, 9>& a) {
  Eigen::EigenSolver<Eigen::Matrix<double, 9, 9>> es(a, false);
  return es.eigenvalues().cwiseAbs().maxCoeff();
}

}  // namespace

TEST(Lqg, DareSolverSatisfiesTheEquation) {
  Mat4 a;
  a << 1.0, 0.01, 0.0, 0.0, -0.4, 1.0, 0.3, 0.0, 0.0, 0.0, 1.0, 0.01, 0.3, 0.0, -0.3, 1.0;
  const Vec4 b(0.0, 0.0, 0.0, 0.01);
  Mat4 q = Mat4::Zero();
  q(0, 0) = 1.0;
  const double r = 1e-3;
  Mat4 x;
  ASSERT_TRUE(solve_dare_sda<4>(a, b, q, r, &x));
  const Mat4 rhs = a.transpose() * x * a -
                   (a.transpose() * x * b) * (b.transpose() * x * a) / (r + b.dot(x * b)) + q;
  EXPECT_LT((x - rhs).cwiseAbs().maxCoeff(), 1e-9 * x.cwiseAbs().maxCoeff());
  // Stabilizing: A - B F inside the unit circle.
  const Eigen::Matrix<double, 1, 4> f = (b.transpose() * x * a) / (r + b.dot(x * b));
  Eigen::EigenSolver<Mat4> es(a - b * f, false);
  EXPECT_LT(es.eigenvalues().cwiseAbs().maxCoeff(), 1.0);
}

TEST(Lqg, LinearizedLoopStableOverTheBandwidthRange) {
  for (double dt : {5e-4, 1e-3, 2e-3}) {
    for (double w : {2.0, 5.0, 10.0, 20.0, 40.0}) {
      for (double wo : {5.0, 14.0, 30.0, 60.0, 120.0}) {
        Lqg c;
        ControllerConfig cc = issue4(w, wo).controller;
        Diagnostic diag;
        ASSERT_EQ(c.configure(cc, PlantParams{}, dt, &diag), Status::ok) << diag.message;
        for (int j = 0; j < Lqg::kRungs; ++j) {
          const double rho = spectral_radius(closed_loop_matrix(c, dt, j));
          EXPECT_LT(rho, 1.0) << "dt " << dt << " w " << w << " wo " << wo << " rung " << j;
        }
        // The feedback places the plant poles on the Butterworth circle: the
        // slowest closed-loop pole of (Phi, Gu, F) has |log z| / dt = w (rung 0).
        const Mat4 acl = c.phi().block<4, 4>(0, 0) - c.input_gain().head<4>() * c.feedback_gain(0).transpose();
        Eigen::EigenSolver<Mat4> es(acl, false);
        for (int i = 0; i < 4; ++i)
          EXPECT_NEAR(std::abs(std::log(es.eigenvalues()(i))) / dt, w, 1e-6 * w) << dt << " " << w;
      }
    }
  }
}

TEST(Lqg, TracksTheIssue4ScenarioWithinBounds) {
  SimConfig cfg = issue4();
  ClosedLoop loop;
  Diagnostic diag;
  ASSERT_EQ(loop.configure(cfg, &diag), Status::ok) << diag.message;
  Sample s;
  double max_e_late = 0.0, max_u = 0.0;
  for (int k = 0; k <= 20000; ++k) {
    ASSERT_EQ(loop.step(&s), Status::ok) << "t = " << s.t;
    ASSERT_TRUE(std::isfinite(s.u));
    max_u = std::max(max_u, std::abs(s.u));
    if (s.t >= 2.5) max_e_late = std::max(max_e_late, std::abs(s.x(0) - s.y_ref));
    ASSERT_TRUE(s.z_hat.allFinite());
  }
  EXPECT_LE(max_u, 20.0);
  EXPECT_LT(max_e_late, 0.01);
}

TEST(Lqg, NoNanUnderHeavyNoiseAndTheLimitHolds) {
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    SimConfig cfg = issue4(20.0, 60.0);
    cfg.measurement.noise_std = 1e-2;  // 100x the scenario's
    cfg.measurement.noise_seed = seed;
    cfg.controller.torque_limit = 5.0;
    cfg.divergence_bound = 1e9;
    ClosedLoop loop;
    Diagnostic diag;
    ASSERT_EQ(loop.configure(cfg, &diag), Status::ok) << diag.message;
    Sample s;
    for (int k = 0; k < 5000; ++k) {
      const Status st = loop.step(&s);
      ASSERT_NE(st, Status::controller_fault);
      if (st != Status::ok) break;
      ASSERT_TRUE(std::isfinite(s.u));
      ASSERT_LE(std::abs(s.u), 5.0);
      if (std::abs(s.u) == 5.0) {
        EXPECT_TRUE(s.flags & Sample::kSaturated);
      }
    }
  }
}

TEST(Lqg, SupervisorReducesTheBandwidthOnlyWhileNeeded) {
  SimConfig cfg = issue4();
  ClosedLoop loop;
  Diagnostic diag;
  ASSERT_EQ(loop.configure(cfg, &diag), Status::ok) << diag.message;
  Sample s;
  bool reduced_early = false, reduced_late = false;
  for (int k = 0; k <= 20000; ++k) {
    ASSERT_EQ(loop.step(&s), Status::ok);
    if (s.flags & Sample::kReducedBandwidth) (s.t < 2.0 ? reduced_early : reduced_late) = true;
  }
  EXPECT_TRUE(reduced_early);  // the 0.5 rad start from an unknown x(0) asks for more than 20 N m
  EXPECT_FALSE(reduced_late);
  EXPECT_EQ(loop.controller().lqg().rung(), 0);
  // Without a limit the supervisor never acts.
  cfg.controller.torque_limit = std::numeric_limits<double>::infinity();
  ASSERT_EQ(loop.configure(cfg, &diag), Status::ok);
  for (int k = 0; k < 3000; ++k) {
    ASSERT_EQ(loop.step(&s), Status::ok);
    EXPECT_EQ(s.flags, 0);
  }
}

TEST(Lqg, StartsFromTheFirstReadingAtRest) {
  Lqg c;
  Diagnostic diag;
  ASSERT_EQ(c.configure(issue4().controller, PlantParams{}, 1e-3, &diag), Status::ok);
  const double yd[5] = {0.0, 1.0, 0.0, -1.0, 0.0}, yh[5] = {0.0005, 1.0, -0.0005, -1.0, 0.0005};
  double u = 0.0;
  ASSERT_EQ(c.step(0.5, yd, yh, &u), Status::ok);
  EXPECT_DOUBLE_EQ(c.state_estimate()(0), 0.5);
  EXPECT_DOUBLE_EQ(c.state_estimate()(1), 0.0);
  EXPECT_DOUBLE_EQ(c.state_estimate()(2), 0.5 + 5.0 * std::sin(0.5) / 40.0);
  EXPECT_DOUBLE_EQ(c.disturbance_estimate(), 0.0);
  EXPECT_LE(std::abs(u), 20.0);
}

TEST(Lqg, FeedforwardCarriesTheTrackingWhenTheStartIsExact) {
  // y_d = 0.5 sin t - 0.4 sin 2t + 0.1 sin 3t and its first three derivatives
  // vanish at t = 0, so the joint at rest at 0 is on the flat trajectory and the
  // rest start of the filter is exact. No noise, no limit: the flat feedforward
  // half a sample ahead leaves only O(dt^2) errors for the feedback.
  SimConfig cfg;
  cfg.controller.kind = ControllerKind::lqg;
  cfg.x0 = Vec4::Zero();
  cfg.reference.n_terms = 3;
  const double amp[3] = {0.5, -0.4, 0.1};
  for (int j = 0; j < 3; ++j) {
    cfg.reference.amplitude[j] = amp[j];
    cfg.reference.frequency[j] = j + 1.0;
    cfg.reference.phase[j] = 0.0;
  }
  ClosedLoop loop;
  Diagnostic diag;
  ASSERT_EQ(loop.configure(cfg, &diag), Status::ok) << diag.message;
  Sample s;
  double max_e = 0.0, max_ref = 0.0;
  for (int k = 0; k <= 10000; ++k) {
    ASSERT_EQ(loop.step(&s), Status::ok);
    max_e = std::max(max_e, std::abs(s.x(0) - s.y_ref));
    max_ref = std::max(max_ref, std::abs(s.y_ref));
  }
  EXPECT_GT(max_ref, 0.5);
  EXPECT_LT(max_e, 1e-6);
}

TEST(Lqg, StepIsAllocationFree) {
  if (!flexjoint::testing::allocation_counting_available()) GTEST_SKIP() << "no allocation counting under sanitizers";
  SimConfig cfg = issue4();
  cfg.disturbance.kind = DisturbanceKind::sine;
  cfg.disturbance.amplitude = 0.5;
  cfg.disturbance.frequency = 3.0;
  ClosedLoop loop;
  Diagnostic diag;
  ASSERT_EQ(loop.configure(cfg, &diag), Status::ok) << diag.message;
  Sample s;
  std::size_t allocations = 0;
  {
    flexjoint::testing::AllocationGuard guard;
    for (int k = 0; k < 100000; ++k) ASSERT_EQ(loop.step(&s), Status::ok);
    loop.reset();
    ControllerConfig c = cfg.controller;
    c.bandwidth = 8.0;
    (void)loop.set_controller(c, &diag);
    for (int k = 0; k < 1000; ++k) (void)loop.step(&s);
    allocations = guard.count();
  }
  EXPECT_EQ(allocations, 0u);
}

// The float law (the single-precision FPU build, test_float_scalar.cpp tracks it against the
// double one): step, hold, restart, reset and the flat state without a heap allocation.
TEST(Lqg, FloatStepIsAllocationFree) {
  if (!flexjoint::testing::allocation_counting_available()) GTEST_SKIP() << "no allocation counting under sanitizers";
  LqgT<float> c;
  Diagnostic diag;
  ASSERT_EQ(c.configure(issue4().controller, PlantParams{}, 1e-3, &diag), Status::ok) << diag.message;
  std::size_t allocations = 0;
  int saturated = 0;
  {
    flexjoint::testing::AllocationGuard guard;
    double state[LqgT<float>::kStateSize];
    for (int k = 0; k < 100000; ++k) {
      const float t = 1e-3f * static_cast<float>(k % 20000);
      const float yd[5] = {std::sin(t), std::cos(t), -std::sin(t), -std::cos(t), std::sin(t)};
      const float y = (k < 200 ? 0.5f : 0.0f) + 0.9f * std::sin(t);  // a wrong start: the supervisor acts
      float u = 0.0f;
      if (k % 97 == 5) {
        c.hold(u);
      } else {
        (void)c.step(y, yd, &u);
      }
      if (c.flags() & LqgT<float>::kFlagSaturated) ++saturated;
      if (k % 5000 == 4999) {
        c.get_state(state);
        c.restart();
        c.set_state(state);
      }
      if (k == 50000) c.reset();
    }
    allocations = guard.count();
  }
  EXPECT_EQ(allocations, 0u);
  EXPECT_GT(saturated, 0);
}

TEST(Lqg, BadConfigurationsAreRejectedWithTheKey) {
  struct Case {
    double w, wo, limit;
    Status status;
    const char* words;
  };
  const Case cases[] = {
      {0.0, 14.0, 20.0, Status::non_positive, "controller.bandwidth must be > 0"},
      {-3.0, 14.0, 20.0, Status::non_positive, "controller.bandwidth must be > 0"},
      {std::nan(""), 14.0, 20.0, Status::not_finite, "controller.bandwidth must be finite"},
      {12.0, 0.0, 20.0, Status::non_positive, "controller.observer_bandwidth must be > 0"},
      {12.0, 2000.0, 20.0, Status::out_of_range, "controller.observer_bandwidth = 2000 rad/s is above 1/dt"},
      {1500.0, 14.0, 20.0, Status::out_of_range, "controller.bandwidth = 1500 rad/s is above 1/dt"},
      {12.0, 14.0, -1.0, Status::non_positive, "controller.torque_limit must be > 0"},
  };
  for (const Case& k : cases) {
    SimConfig cfg = issue4(k.w, k.wo);
    cfg.controller.torque_limit = k.limit;
    ClosedLoop loop;
    const SimConfig before = loop.config();
    Diagnostic diag;
    EXPECT_EQ(loop.configure(cfg, &diag), k.status) << k.words;
    EXPECT_NE(std::strstr(diag.message, k.words), nullptr) << diag.message;
    EXPECT_EQ(loop.config().controller.kind, before.controller.kind);  // nothing changed
  }
}
