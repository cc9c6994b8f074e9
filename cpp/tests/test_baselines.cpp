#include <gtest/gtest.h>

#include <cmath>
#include <unsupported/Eigen/MatrixFunctions>

#include "flexjoint/baselines.hpp"
#include "flexjoint/closed_loop.hpp"
#include "flexjoint/plant.hpp"

using namespace flexjoint;

namespace {
Mat4 error_matrix(const Vec4& c) {
  Mat4 m = Mat4::Zero();
  for (int i = 0; i < 4; ++i) m(i, i) = -c(i);
  for (int i = 0; i < 3; ++i) {
    m(i, i + 1) = 1.0;
    m(i + 1, i) = -1.0;
  }
  return m;
}

void desired(double t, double* yd) {
  SineSum s;
  s.n_terms = 2;
  s.amplitude[1] = 0.3;
  s.frequency[1] = 2.7;
  s.phase[1] = 0.4;
  s.derivatives(t, 4, yd);
}
}  // namespace

// The analytic alpha_i' are exact: along the closed loop (continuous time)
// de/dt = M e. de/dt is taken by central differences along the true vector field.
TEST(Backstepping, AnalyticDerivativesGiveLinearErrorDynamics) {
  PlantParams p;
  p.link_inertia = 0.8;
  p.motor_inertia = 1.4;
  p.stiffness = 30.0;
  p.gravity_torque = 4.0;
  Backstepping bs;
  Diagnostic diag;
  ControllerConfig c;
  c.kind = ControllerKind::backstepping;
  ASSERT_EQ(bs.configure(c, p, &diag), Status::ok) << diag.message;
  Plant plant;
  ASSERT_EQ(plant.configure(p, Disturbance{}, 1, &diag), Status::ok);
  const Mat4 m = error_matrix(c.surface_gains);
  for (int trial = 0; trial < 25; ++trial) {
    const Vec4 x = Vec4::Random();
    const double t = 0.37 * trial;
    double yd[5], ydp[5], ydm[5];
    desired(t, yd);
    double u = 0.0;
    ASSERT_EQ(bs.step(x, yd, &u), Status::ok);
    const Vec4 f = plant.derivative(x, u, 0.0);
    const double eps = 1e-5;
    desired(t + eps, ydp);
    desired(t - eps, ydm);
    const Vec4 de = (bs.errors(x + eps * f, ydp) - bs.errors(x - eps * f, ydm)) / (2 * eps);
    const Vec4 me = m * bs.errors(x, yd);
    EXPECT_LT((de - me).norm(), 1e-5 * (1.0 + me.norm())) << "trial " << trial << ": " << de.transpose()
                                                          << " vs " << me.transpose();
  }
}

// In the sampled loop at a small dt the tracking error follows expm(M t) e(0).
TEST(Backstepping, SampledLoopFollowsErrorDynamics) {
  SimConfig cfg;
  cfg.dt = 1e-4;
  cfg.controller.kind = ControllerKind::backstepping;
  ClosedLoop loop;
  Diagnostic diag;
  ASSERT_EQ(loop.configure(cfg, &diag), Status::ok) << diag.message;
  Backstepping bs;
  ASSERT_EQ(bs.configure(cfg.controller, cfg.plant, &diag), Status::ok);
  const Mat4 m = error_matrix(cfg.controller.surface_gains);
  Sample s;
  double yd[5];
  cfg.reference.derivatives(0.0, 4, yd);
  const Vec4 e0 = bs.errors(cfg.x0, yd);
  double worst = 0.0;
  for (int k = 0; k <= 20000; ++k) {
    ASSERT_EQ(loop.step(&s), Status::ok);
    if (k % 1000 == 0) {
      cfg.reference.derivatives(s.t, 4, yd);
      const Vec4 e = bs.errors(s.x, yd);
      const Mat4 phi = (m * s.t).exp();
      worst = std::max(worst, (e - phi * e0).norm());
    }
  }
  // ZOH of u over 0.1 ms: the error scale is |u'| dt ~ 1e-2 relative to |e0| ~ 50.
  EXPECT_LT(worst, 1e-3 * e0.norm()) << worst;
}

// DSC with filters started at rest tracks once the filters settle. Its start
// peaks: the at-rest filters' derivatives jump within tau, and each filter in
// the chain differentiates the previous jump, so max|u| grows as tau shrinks
// (about 1/tau^2) instead of converging to backstepping.
TEST(Dsc, TracksAndPeaksAsTauShrinks) {
  auto run = [](double tau, double* max_u) {
    SimConfig cfg;
    cfg.controller.kind = ControllerKind::dsc;
    cfg.controller.filter_time_constants = Vec3::Constant(tau);
    ClosedLoop loop;
    Diagnostic diag;
    EXPECT_EQ(loop.configure(cfg, &diag), Status::ok) << diag.message;
    Sample s;
    double late = 0.0;
    *max_u = 0.0;
    for (int k = 0; k <= 10000; ++k) {
      EXPECT_EQ(loop.step(&s), Status::ok);
      *max_u = std::max(*max_u, std::abs(s.u));
      if (s.t >= 5.0) late = std::max(late, std::abs(s.x(0) - s.y_ref));
    }
    return late;
  };
  double u_slow = 0.0, u_fast = 0.0;
  EXPECT_LT(run(0.02, &u_slow), 3e-2);  // measured 0.019 rad: the filter lag of tau = 0.02 s
  EXPECT_LT(run(0.005, &u_fast), 1e-2);
  EXPECT_GT(u_fast, 4.0 * u_slow);
}

TEST(Dsc, RejectsTauBelowDtAndKeepsConfiguration) {
  Dsc dsc;
  Diagnostic diag;
  ControllerConfig c;
  c.kind = ControllerKind::dsc;
  ASSERT_EQ(dsc.configure(c, PlantParams{}, 1e-3, &diag), Status::ok);
  c.filter_time_constants(1) = 1e-4;
  EXPECT_EQ(dsc.configure(c, PlantParams{}, 1e-3, &diag), Status::tau_below_dt);
  EXPECT_NE(std::string(diag.message).find("filter_time_constants[1]"), std::string::npos) << diag.message;
  c.filter_time_constants(1) = 0.2;
  c.surface_gains(2) = -1.0;
  EXPECT_EQ(dsc.configure(c, PlantParams{}, 1e-3, &diag), Status::negative);
}
