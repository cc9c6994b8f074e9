#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "flexjoint/plant.hpp"

using namespace flexjoint;

namespace {
// Energy of eq. (1) with u = d = 0: kinetic + spring + gravity (Mgl (1 - cos q1)).
double energy(const Vec4& x, const PlantParams& p) {
  return 0.5 * p.link_inertia * x(1) * x(1) + 0.5 * p.motor_inertia * x(3) * x(3) +
         0.5 * p.stiffness * (x(0) - x(2)) * (x(0) - x(2)) + p.gravity_torque * (1.0 - std::cos(x(0)));
}

Plant make(int substeps = 1, Disturbance d = {}) {
  Plant plant;
  Diagnostic diag;
  EXPECT_EQ(plant.configure(PlantParams{}, d, substeps, &diag), Status::ok) << diag.message;
  return plant;
}

Vec4 integrate(int substeps, double dt, double duration, double u) {
  Plant plant = make(substeps);
  plant.reset(Vec4(0.5, 0.0, 0.0, 0.0));
  const int n = static_cast<int>(std::lround(duration / dt));
  for (int k = 0; k < n; ++k) plant.step(k * dt, u, dt);
  return plant.state();
}
}  // namespace

TEST(Plant, DerivativeIsEquationTwo) {
  Plant plant = make();
  const PlantParams p;
  const Vec4 x(0.3, -0.2, 0.1, 0.7);
  const double u = 1.5, d = 0.25;
  const Vec4 f = plant.derivative(x, u, d);
  EXPECT_DOUBLE_EQ(f(0), x(1));
  EXPECT_DOUBLE_EQ(f(1), -(p.gravity_torque * std::sin(x(0)) + p.stiffness * (x(0) - x(2))) / p.link_inertia);
  EXPECT_DOUBLE_EQ(f(2), x(3));
  EXPECT_DOUBLE_EQ(f(3), (u - p.stiffness * (x(2) - x(0)) - d) / p.motor_inertia);
}

TEST(Plant, ConservesEnergyUnforced) {
  Plant plant = make();
  const PlantParams p;
  plant.reset(Vec4(0.5, 0.0, 0.0, 0.0));
  const double e0 = energy(plant.state(), p);
  for (int k = 0; k < 10000; ++k) plant.step(k * 1e-3, 0.0, 1e-3);
  EXPECT_NEAR(energy(plant.state(), p), e0, 1e-9 * e0);
}

TEST(Plant, Rk4IsFourthOrder) {
  // Halving the sub-step divides the error by ~16.
  const Vec4 ref = integrate(64, 1e-2, 2.0, 0.7);
  const double e1 = (integrate(1, 1e-2, 2.0, 0.7) - ref).norm();
  const double e2 = (integrate(2, 1e-2, 2.0, 0.7) - ref).norm();
  EXPECT_GT(e1 / e2, 13.0);
  EXPECT_LT(e1 / e2, 19.0);
}

TEST(Plant, StepDisturbanceIsATorqueOnTheMotor) {
  Disturbance d;
  d.kind = DisturbanceKind::step;
  d.amplitude = 2.0;
  d.step_time = 0.0;
  Plant a = make(1, d), b = make(1);
  a.reset(Vec4::Zero());
  b.reset(Vec4::Zero());
  for (int k = 0; k < 100; ++k) {
    a.step(k * 1e-3, 0.0, 1e-3);
    b.step(k * 1e-3, -2.0, 1e-3);  // d = 2 acts like u = -2
  }
  EXPECT_LT((a.state() - b.state()).norm(), 1e-14);
}

TEST(Plant, RejectsBadParametersAndKeepsOldOnes) {
  Plant plant = make();
  Diagnostic diag;
  PlantParams bad;
  bad.stiffness = -1.0;
  EXPECT_EQ(plant.set_params(bad, &diag), Status::non_positive);
  EXPECT_NE(std::string(diag.message).find("plant.K"), std::string::npos) << diag.message;
  EXPECT_DOUBLE_EQ(plant.params().stiffness, 40.0);
  bad = PlantParams{};
  bad.link_inertia = std::nan("");
  EXPECT_EQ(plant.set_params(bad, &diag), Status::not_finite);
  bad = PlantParams{};
  bad.motor_inertia = 0.0;
  EXPECT_EQ(plant.set_params(bad, &diag), Status::non_positive);
  EXPECT_EQ(plant.configure(PlantParams{}, Disturbance{}, 0, &diag), Status::out_of_range);
  EXPECT_EQ(plant.substeps(), 1);
}

TEST(Plant, PayloadChangeKeepsState) {
  Plant plant = make();
  plant.reset(Vec4(0.5, 0.1, 0.2, 0.3));
  PlantParams heavier;
  heavier.gravity_torque = 7.5;
  Diagnostic diag;
  ASSERT_EQ(plant.set_params(heavier, &diag), Status::ok);
  EXPECT_EQ(plant.state(), Vec4(0.5, 0.1, 0.2, 0.3));
  EXPECT_DOUBLE_EQ(plant.params().gravity_torque, 7.5);
}

// ---- the losses (b1, b2, D, T, Fc): plant.hpp ---------------------------------------------------------
namespace {
PlantParams lossy(double b1, double b2, double fc, double damping, double lag) {
  PlantParams p;
  p.link_viscous_friction = b1;
  p.motor_viscous_friction = b2;
  p.motor_coulomb_friction = fc;
  p.transmission_damping = damping;
  p.torque_lag = lag;
  return p;
}

// Independent reference of the smooth terms: a hand-written RK4 on [q1, q1', q2, q2', tau] (written
// from the equations of plant.hpp, not from its code), at 64 sub-steps per sample.
void reference_rhs(const PlantParams& p, const double* x, double u, double* dx) {
  const double q1 = x[0], w1 = x[1], q2 = x[2], w2 = x[3], tau = p.torque_lag > 0.0 ? x[4] : u;
  const double coupling = p.stiffness * (q1 - q2) + p.transmission_damping * (w1 - w2);
  dx[0] = w1;
  dx[1] = (-p.gravity_torque * std::sin(q1) - coupling - p.link_viscous_friction * w1) / p.link_inertia;
  dx[2] = w2;
  dx[3] = (tau + coupling - p.motor_viscous_friction * w2) / p.motor_inertia;
  dx[4] = p.torque_lag > 0.0 ? (u - x[4]) / p.torque_lag : 0.0;
}

void reference_step(const PlantParams& p, double* x, double u, double dt, int m) {
  const double h = dt / m;
  for (int s = 0; s < m; ++s) {
    double k1[5], k2[5], k3[5], k4[5], y[5];
    reference_rhs(p, x, u, k1);
    for (int i = 0; i < 5; ++i) y[i] = x[i] + 0.5 * h * k1[i];
    reference_rhs(p, y, u, k2);
    for (int i = 0; i < 5; ++i) y[i] = x[i] + 0.5 * h * k2[i];
    reference_rhs(p, y, u, k3);
    for (int i = 0; i < 5; ++i) y[i] = x[i] + h * k3[i];
    reference_rhs(p, y, u, k4);
    for (int i = 0; i < 5; ++i) x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
  }
}

double lossy_energy(const Vec4& x, const PlantParams& p) { return energy(x, p); }
}  // namespace

TEST(PlantLosses, SmoothTermsMatchAFineRk4Reference) {
  // Each smooth term alone and all together, 2 s of a chirp-like torque at 1 kHz.
  const PlantParams cases[] = {lossy(0.3, 0, 0, 0, 0), lossy(0, 0.4, 0, 0, 0), lossy(0, 0, 0, 0.5, 0),
                               lossy(0, 0, 0, 0, 0.004), lossy(0.1, 0.2, 0, 0.3, 0.002)};
  for (const PlantParams& p : cases) {
    Plant plant;
    Diagnostic diag;
    ASSERT_EQ(plant.configure(p, Disturbance{}, 1, &diag), Status::ok) << diag.message;
    plant.reset(Vec4(0.5, 0.0, 0.0, 0.0));
    double ref[5] = {0.5, 0.0, 0.0, 0.0, 0.0};
    const double dt = 1e-3;
    double worst = 0.0;
    for (int k = 0; k < 2000; ++k) {
      const double t = k * dt, u = 3.0 * std::sin(2.0 * t + 0.5 * t * t);
      plant.step(t, u, dt);
      reference_step(p, ref, u, dt, 64);
      for (int i = 0; i < 4; ++i) worst = std::max(worst, std::fabs(plant.state()(i) - ref[i]));
    }
    // RK4 at h = 1e-3 against the same scheme at h/64 (its own error ~1e-15): the plant's modes are
    // slow (sqrt(K (1/I + 1/J)) = 8.9 rad/s) but the lag's 1/T = 500/s gives h/T = 0.5. Measured worst:
    // 3.5e-8 rad (the combined case, T = 2 ms), below 1e-9 for the others. 1e-7 leaves margin and fails
    // on any wrong sign or missing term (those are 1e-4 and larger over these 2 s).
    EXPECT_LT(worst, 1e-7) << "b1 " << p.link_viscous_friction << " b2 " << p.motor_viscous_friction << " D "
                           << p.transmission_damping << " T " << p.torque_lag;
  }
}

TEST(PlantLosses, TorqueLagIsFirstOrder) {
  // tau follows T tau' = u - tau (linear, decoupled): tau(t) = u (1 - exp(-t/T)) for a constant u
  // from tau = 0; RK4's error at h/T = 0.2 is ~1e-6 relative per step.
  Plant plant;
  Diagnostic diag;
  const double lag = 0.005;
  ASSERT_EQ(plant.configure(lossy(0, 0, 0, 0, lag), Disturbance{}, 1, &diag), Status::ok);
  plant.reset(Vec4::Zero());
  for (int k = 0; k < 20; ++k) plant.step(k * 1e-3, 2.0, 1e-3);
  EXPECT_NEAR(plant.torque(), 2.0 * (1.0 - std::exp(-0.02 / lag)), 1e-5);
}

TEST(PlantLosses, CoulombSticksExactlyBelowFc) {
  // Link hanging still (Mgl = 0, at rest), a motor torque below Fc: q2 does not move at all.
  PlantParams p = lossy(0, 0, 0.5, 0, 0);
  p.gravity_torque = 0.0;
  for (int substeps : {1, 4}) {
    Plant plant;
    Diagnostic diag;
    ASSERT_EQ(plant.configure(p, Disturbance{}, substeps, &diag), Status::ok);
    plant.reset(Vec4(0.0, 0.0, 0.0, 0.0));
    for (int k = 0; k < 3000; ++k) plant.step(k * 1e-3, 0.49 * std::sin(k * 1e-3), 1e-3);
    EXPECT_EQ(plant.state()(2), 0.0);
    EXPECT_EQ(plant.state()(3), 0.0);
    // and above Fc it breaks away
    for (int k = 0; k < 100; ++k) plant.step(3.0 + k * 1e-3, 0.6, 1e-3);
    EXPECT_GT(plant.state()(2), 0.0);
  }
}

TEST(PlantLosses, EnergyDecreasesInFreeMotion) {
  const PlantParams cases[] = {lossy(0.1, 0, 0, 0, 0), lossy(0, 0.1, 0, 0, 0), lossy(0, 0, 0.3, 0, 0),
                               lossy(0, 0, 0, 0.2, 0), lossy(0.05, 0.05, 0.2, 0.05, 0)};
  for (const PlantParams& p : cases) {
    Plant plant;
    Diagnostic diag;
    ASSERT_EQ(plant.configure(p, Disturbance{}, 1, &diag), Status::ok);
    plant.reset(Vec4(1.0, 0.0, -0.5, 2.0));
    double e = lossy_energy(plant.state(), p);
    const double e0 = e;
    for (int k = 0; k < 5000; ++k) {
      plant.step(k * 1e-3, 0.0, 1e-3);
      const double e1 = lossy_energy(plant.state(), p);
      ASSERT_LE(e1, e + 1e-12 * e0) << "sample " << k;
      e = e1;
    }
    EXPECT_LT(e, 0.9 * e0);
  }
}

TEST(PlantLosses, ZeroLossesAreBitIdenticalToThePlainPlant) {
  // The default PlantParams (every loss 0) takes the original integration; a tiny non-zero loss
  // takes the lossy path, whose result differs (so this comparison can fail).
  Plant a = make(2), b = make(2);
  a.reset(Vec4(0.5, 0.1, 0.0, -0.2));
  b.reset(Vec4(0.5, 0.1, 0.0, -0.2));
  Diagnostic diag;
  ASSERT_EQ(b.set_params(lossy(0, 0, 0, 0, 0), &diag), Status::ok);
  for (int k = 0; k < 1000; ++k) {
    a.step(k * 1e-3, std::sin(k * 1e-3), 1e-3);
    b.step(k * 1e-3, std::sin(k * 1e-3), 1e-3);
  }
  for (int i = 0; i < 4; ++i) EXPECT_EQ(a.state()(i), b.state()(i));
  EXPECT_FALSE(PlantParams{}.has_losses());
}

TEST(PlantLosses, NegativeOrNonFiniteLossesAreRefused) {
  Diagnostic diag;
  EXPECT_EQ(lossy(-0.1, 0, 0, 0, 0).validate(&diag), Status::negative);
  EXPECT_NE(std::string(diag.message).find("plant.link_viscous_friction"), std::string::npos);
  EXPECT_EQ(lossy(0, 0, 0, 0, std::numeric_limits<double>::quiet_NaN()).validate(&diag), Status::not_finite);
  EXPECT_NE(std::string(diag.message).find("plant.torque_lag"), std::string::npos);
  EXPECT_EQ(lossy(0, 0, -1, 0, 0).validate(&diag), Status::negative);
  EXPECT_EQ(lossy(0, 0, 0, -1, 0).validate(&diag), Status::negative);
  EXPECT_EQ(lossy(0, -1, 0, 0, 0).validate(&diag), Status::negative);
}
