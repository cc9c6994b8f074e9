#include <gtest/gtest.h>

#include <cmath>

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
