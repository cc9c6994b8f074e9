// The estimator block (estimator.hpp): bit for bit the aof's for theta of 4; the friction
// regressors identify b and Fc on an independent plant; the information measure; state,
// reset, validation, float.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "flexjoint/aof.hpp"
#include "flexjoint/controller.hpp"
#include "flexjoint/estimator.hpp"
#include "hardware_config.hpp"
#include "joint_rig.hpp"

using namespace flexjoint;
using flexjoint_test::hardware_config;
using flexjoint_test::JointRig;
using flexjoint_test::RigParams;

namespace flexjoint {
template class EstimatorT<double, 4>;
template class EstimatorT<double, 6>;
template class EstimatorT<float, 4>;
template class EstimatorT<float, 6>;
}  // namespace flexjoint

namespace {

EstimatorParams<4> aof_estimator_params(const ControllerConfig& c) {
  EstimatorParams<4> p;
  p.regressor_bandwidth = c.aof.regressor_bandwidth;
  p.forgetting_time = c.aof.forgetting_time;
  p.dead_zone = c.aof.dead_zone;
  p.covariance = c.aof.covariance;
  p.theta_min = c.theta_min;
  p.theta_max = c.theta_max;
  p.theta0 = c.theta0;
  return p;
}

bool same_bits(const Vec4& a, const Vec4& b) { return std::memcmp(a.data(), b.data(), sizeof(double) * 4) == 0; }
bool same_bits(const Mat4& a, const Mat4& b) { return std::memcmp(a.data(), b.data(), sizeof(double) * 16) == 0; }

// theta of 6 with the friction box around theta of the plant
EstimatorParams<6> friction_params(const RigParams& r, double frac, double sigma) {
  EstimatorParams<6> p;
  const Vec4 th(r.I + r.J, r.Mgl * r.J / r.K, r.Mgl, r.I * r.J / r.K);
  p.theta_min << th / frac, -0.1, -0.1;
  p.theta_max << th * frac, 2.0, 2.0;
  p.theta0 << th, 0.0, 0.0;
  for (int i = 0; i < 6; ++i) {
    const double hw = 0.5 * (p.theta_max(i) - p.theta_min(i));
    p.covariance(i) = hw * hw / (sigma * sigma * Estimator6::kStartPrior);
  }
  p.forgetting_time = std::numeric_limits<double>::infinity();
  return p;
}

// An excited run of the rig: u = gravity + a PD on the motor angle (collocated: stable) around a sum of sines,
// returns the samples (y, u held over the period that ended, true motor velocity).
struct RigRun {
  std::vector<double> y, u_held, v;
};
RigRun excited_run(const RigParams& r, int n, double dt, double amplitude = 1.0) {
  JointRig rig(r);
  RigRun out;
  double u = 0.0;
  for (int k = 0; k < n; ++k) {
    const double t = k * dt;
    const double y = rig.measure();
    out.y.push_back(y);
    out.u_held.push_back(u);
    out.v.push_back(rig.x[3]);
    const double yd = amplitude * (0.6 * std::sin(1.3 * t) + 0.3 * std::sin(3.1 * t + 0.4) + 0.1 * std::sin(7.0 * t));
    u = r.Mgl * std::sin(y) + 40.0 * (yd - rig.x[2]) - 8.0 * rig.x[3];
    rig.step(u, dt);
  }
  return out;
}

}  // namespace

// The aof's estimator and this block, fed what the aof was fed (the measured y, the torque it
// applied, the load direction of its feedback model before the step), agree bit for bit over a
// run with rejected readings, a long gap (restart) and the end of the window it restarts.
TEST(Estimator, BitIdenticalToTheAofEstimator) {
  SimConfig sim = hardware_config(1.3);
  ClosedLoop loop;
  Diagnostic diag;
  ASSERT_EQ(loop.configure(sim, &diag), Status::ok) << diag.message;
  std::vector<double> ys, yds[5];
  Sample s;
  for (int k = 0; k < 9000; ++k) {
    ASSERT_EQ(loop.step(&s), Status::ok);
    ys.push_back(s.y_meas);
  }
  ControllerSetup setup;
  setup.controller = sim.controller;
  Controller ctrl;
  ASSERT_EQ(ctrl.configure(setup, &diag), Status::ok) << diag.message;
  Estimator4 est;
  ASSERT_EQ(est.configure(aof_estimator_params(sim.controller), setup.dt, "controller.aof", &diag), Status::ok)
      << diag.message;
  double u_prev = 0.0;
  int checked = 0, rejected = 0, restarted = 0;
  for (int k = 0; k < 9000; ++k) {
    ControllerInput in;
    const double t = k * 1e-3;
    in.y = (k % 997 == 500 || (k >= 5000 && k < 5150)) ? std::nan("") : ys[k];
    in.yd[0] = std::sin(t);
    in.yd[1] = std::cos(t);
    in.yd[2] = -std::sin(t);
    in.yd[3] = -std::cos(t);
    in.yd[4] = std::sin(t);
    const Vec4& fb = ctrl.aof().feedback_model();
    const double r = Estimator4::load_ratio(fb(1), fb(2));
    ControllerOutput out;
    const Status st = ctrl.step(in, &out);
    if (st == Status::measurement_rejected) {
      est.hold(u_prev);
      ++rejected;
    } else {
      ASSERT_EQ(st, Status::ok);
      if (out.flags & Controller::kFlagRestarted) {
        est.restart();
        ++restarted;
      }
      est.step(in.y, u_prev, 0.0, r);
    }
    u_prev = out.u;
    ASSERT_TRUE(same_bits(est.theta_hat(), ctrl.aof().theta_hat())) << "sample " << k;
    ASSERT_TRUE(same_bits(est.theta_ls(), ctrl.aof().theta_ls())) << "sample " << k;
    ASSERT_TRUE(same_bits(est.covariance(), ctrl.aof().covariance())) << "sample " << k;
    if (st == Status::ok) {  // (a rejected sample's aof flags are 0)
      ASSERT_EQ(est.projected(), (ctrl.aof().flags() & Aof::kFlagProjection) != 0) << "sample " << k;
    }
    ++checked;
  }
  EXPECT_EQ(checked, 9000);
  EXPECT_GT(rejected, 150);
  EXPECT_EQ(restarted, 1);
  EXPECT_FALSE(est.in_window());  // the window restarted at the gap (k = 5150) ended 3 s later
}

// Noise-free, excited data of a plant with motor viscous and Coulomb friction (tanh of the
// same v_c, the true motor velocity supplied): all six parameters within a few per cent.
TEST(Estimator, IdentifiesViscousAndCoulombFriction) {
  RigParams r;
  r.b2 = 0.4;
  r.b1 = 0.1;
  r.Fc = 0.5;
  r.vc = 0.01;
  const double dt = 1e-3;
  const RigRun run = excited_run(r, 30000, dt);
  Estimator6 est;
  Diagnostic diag;
  EstimatorParams<6> p = friction_params(r, 1.3, 0.05);
  p.coulomb_velocity = r.vc;
  ASSERT_EQ(est.configure(p, dt, "test", &diag), Status::ok) << diag.message;
  for (std::size_t k = 0; k < run.y.size(); ++k) est.step(run.y[k], run.u_held[k], run.v[k], 0.0);
  Eigen::Matrix<double, 6, 1> truth;
  truth << r.I + r.J, r.Mgl * r.J / r.K, r.Mgl, r.I * r.J / r.K, r.b1 + r.b2, r.Fc;
  const Eigen::Matrix<double, 6, 1> th = est.theta_ls();
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(th(i) / truth(i), 1.0, 0.05) << i << ": " << th.transpose();
  EXPECT_NEAR(th(4), truth(4), 0.03) << th.transpose();
  EXPECT_NEAR(th(5), truth(5), 0.03) << th.transpose();
  // theta2 = Mgl J / K enters through (sin y)'' beside theta1's y'': nearly collinear for these
  // amplitudes, so it stays uncertain relative to its (narrow) box; the others are identified
  for (int i : {0, 2, 4, 5}) EXPECT_LT(est.relative_std(i), 0.1) << i;
  EXPECT_GT(est.relative_std(1), 0.3);
  EXPECT_FALSE(est.identified());
  EXPECT_FALSE(est.projected());
}

// Without the friction regressors the same data corrupt theta: the friction has to go
// somewhere (the measurement: estimates on their bounds); the 6-parameter block
// is what keeps them honest.
TEST(Estimator, FrictionWithoutItsRegressorsCorruptsTheta) {
  RigParams r;
  r.b2 = 0.4;
  r.Fc = 0.5;
  r.vc = 0.01;
  const double dt = 1e-3;
  const RigRun run = excited_run(r, 30000, dt);
  EstimatorParams<6> p6 = friction_params(r, 1.3, 0.05);
  p6.coulomb_velocity = r.vc;
  EstimatorParams<4> p4;
  p4.theta_min = p6.theta_min.head<4>();
  p4.theta_max = p6.theta_max.head<4>();
  p4.theta0 = p6.theta0.head<4>();
  p4.covariance = p6.covariance.head<4>();
  p4.forgetting_time = p6.forgetting_time;
  Estimator4 e4;
  Estimator6 e6;
  Diagnostic diag;
  ASSERT_EQ(e4.configure(p4, dt, "test", &diag), Status::ok);
  ASSERT_EQ(e6.configure(p6, dt, "test", &diag), Status::ok);
  for (std::size_t k = 0; k < run.y.size(); ++k) {
    e4.step(run.y[k], run.u_held[k], 0.0, 0.0);
    e6.step(run.y[k], run.u_held[k], run.v[k], 0.0);
  }
  const Vec4 truth(r.I + r.J, r.Mgl * r.J / r.K, r.Mgl, r.I * r.J / r.K);
  const double err4 = (e4.theta_ls().array() / truth.array() - 1.0).abs().maxCoeff();
  const double err6 = (e6.theta_ls().head<4>().array() / truth.array() - 1.0).abs().maxCoeff();
  EXPECT_GT(err4, 0.3) << e4.theta_ls().transpose();
  EXPECT_LT(err6, 0.05) << e6.theta_ls().transpose();
}

// The information measure: at the prior r_i = 1; a window at rest (no excitation, only
// noise) leaves it there however long; an excited run brings every r_i down.
TEST(Estimator, InformationMeasureGatesOnExcitationNotOnTime) {
  RigParams r;
  r.noise = 1e-4;
  r.counts = 65536;
  const double dt = 1e-3;
  Estimator6 est;
  Diagnostic diag;
  ASSERT_EQ(est.configure(friction_params(r, 1.3, 0.05), dt, "test", &diag), Status::ok);
  for (int i = 0; i < 6; ++i) EXPECT_DOUBLE_EQ(est.relative_std(i), 1.0);
  JointRig rig(r);  // at rest, gravity compensated at q1 = 0: nothing moves
  for (int k = 0; k < 60000; ++k) {
    est.step(rig.measure(), 0.0, 0.0, 0.0);
    rig.step(0.0, dt);
  }
  EXPECT_FALSE(est.identified());
  double rmin = 1.0;
  for (int i = 0; i < 6; ++i) rmin = std::min(rmin, est.relative_std(i));
  EXPECT_GT(rmin, 0.3) << "a still joint informs no parameter";
  const RigRun run = excited_run(r, 20000, dt);
  Estimator6 moved;
  ASSERT_EQ(moved.configure(friction_params(r, 1.3, 0.05), dt, "test", &diag), Status::ok);
  for (std::size_t k = 0; k < run.y.size(); ++k) moved.step(run.y[k], run.u_held[k], run.v[k], 0.0);
  for (int i : {0, 2, 4, 5}) EXPECT_LT(moved.relative_std(i), 0.1) << i;
  EXPECT_LT(moved.relative_std(3), 0.3);
  // identified() needs every r_i below the threshold: with a loose one it holds
  EstimatorParams<6> loose = friction_params(r, 1.3, 0.05);
  loose.identified_threshold = 0.95;
  Estimator6 moved_loose;
  ASSERT_EQ(moved_loose.configure(loose, dt, "test", &diag), Status::ok);
  for (std::size_t k = 0; k < run.y.size(); ++k) moved_loose.step(run.y[k], run.u_held[k], run.v[k], 0.0);
  EXPECT_TRUE(moved_loose.identified());
  EXPECT_FALSE(moved.identified());
}

TEST(Estimator, StateRoundTripContinuesBitIdentically) {
  RigParams r;
  r.b2 = 0.2;
  r.Fc = 0.3;
  const double dt = 1e-3;
  const RigRun run = excited_run(r, 6000, dt);
  Estimator6 a, b;
  Diagnostic diag;
  ASSERT_EQ(a.configure(friction_params(r, 1.3, 0.05), dt, "test", &diag), Status::ok);
  b = a;
  b.reset();
  for (int k = 0; k < 2500; ++k) a.step(run.y[k], run.u_held[k], run.v[k], 0.1);
  double v[Estimator6::kStateSize];
  a.get_state(v);
  ASSERT_TRUE(Estimator6::state_valid(v));
  b.set_state(v);
  for (int k = 2500; k < 6000; ++k) {
    a.step(run.y[k], run.u_held[k], run.v[k], 0.1);
    b.step(run.y[k], run.u_held[k], run.v[k], 0.1);
  }
  for (int i = 0; i < 6; ++i) EXPECT_EQ(a.theta_ls()(i), b.theta_ls()(i));
  v[Estimator6::kOffFirst] = 0.5;
  EXPECT_FALSE(Estimator6::state_valid(v));
  // reset: the run again is bit-identical
  a.reset();
  b.reset();
  for (int k = 0; k < 3000; ++k) a.step(run.y[k], run.u_held[k], run.v[k], 0.0);
  for (int k = 0; k < 3000; ++k) b.step(run.y[k], run.u_held[k], run.v[k], 0.0);
  for (int i = 0; i < 6; ++i) EXPECT_EQ(a.theta_ls()(i), b.theta_ls()(i));
}

TEST(Estimator, RejectsInvalidParametersAndKeepsTheOld) {
  RigParams r;
  Estimator6 est;
  Diagnostic diag;
  const EstimatorParams<6> good = friction_params(r, 1.3, 0.05);
  ASSERT_EQ(est.configure(good, 1e-3, "controller.dob", &diag), Status::ok);
  EstimatorParams<6> bad = good;
  bad.regressor_bandwidth = -1.0;
  EXPECT_EQ(est.configure(bad, 1e-3, "controller.dob", &diag), Status::non_positive);
  EXPECT_NE(std::string(diag.message).find("controller.dob.regressor_bandwidth"), std::string::npos) << diag.message;
  bad = good;
  bad.theta_min(4) = 3.0;
  EXPECT_EQ(est.configure(bad, 1e-3, "controller.dob", &diag), Status::out_of_range);
  EXPECT_NE(std::string(diag.message).find("theta5"), std::string::npos) << diag.message;
  bad = good;
  bad.covariance(2) = -1.0;
  EXPECT_EQ(est.configure(bad, 1e-3, "controller.dob", &diag), Status::negative);
  EXPECT_NE(std::string(diag.message).find("controller.dob.covariance[2]"), std::string::npos) << diag.message;
  bad = good;
  bad.regressor_bandwidth = 4000.0;
  EXPECT_EQ(est.configure(bad, 1e-3, "controller.dob", &diag), Status::out_of_range);
  EXPECT_EQ(est.params().regressor_bandwidth, good.regressor_bandwidth);
}

// float: the same run within float rounding of the double one (the estimate, not the
// 1e6 free-response prior, which float cannot carry beside theta to more than ~1e-3).
TEST(Estimator, FloatFollowsDouble) {
  RigParams r;
  r.b2 = 0.4;
  r.Fc = 0.5;
  r.vc = 0.01;
  const double dt = 1e-3;
  const RigRun run = excited_run(r, 20000, dt);
  EstimatorParams<6> p = friction_params(r, 1.3, 0.05);
  p.coulomb_velocity = r.vc;
  Estimator6 d;
  EstimatorT<float, 6> f;
  Diagnostic diag;
  ASSERT_EQ(d.configure(p, dt, "test", &diag), Status::ok);
  ASSERT_EQ(f.configure(p, dt, "test", &diag), Status::ok);
  for (std::size_t k = 0; k < run.y.size(); ++k) {
    d.step(run.y[k], run.u_held[k], run.v[k], 0.0);
    f.step(static_cast<float>(run.y[k]), static_cast<float>(run.u_held[k]), static_cast<float>(run.v[k]), 0.0f);
  }
  for (int i = 0; i < 6; ++i) {
    const double hw = 0.5 * (p.theta_max(i) - p.theta_min(i));
    EXPECT_NEAR(static_cast<double>(f.theta_hat()(i)), d.theta_hat()(i), 0.02 * hw) << i;
  }
}
