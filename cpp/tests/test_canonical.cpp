#include <gtest/gtest.h>

#include <cmath>

#include "flexjoint/canonical.hpp"
#include "flexjoint/plant.hpp"

using namespace flexjoint;

TEST(Canonical, PaperValues) {
  const CanonicalParams c = CanonicalParams::from_plant(PlantParams{});
  EXPECT_DOUBLE_EQ(c.a1, 80.0);
  EXPECT_DOUBLE_EQ(c.a2, 5.0);
  EXPECT_DOUBLE_EQ(c.a3, 200.0);
  EXPECT_DOUBLE_EQ(c.b0, 40.0);
  // The paper's true theta (Fig. 9): [2, 0.125, 5, 0.025].
  const Vec4 th = c.theta();
  EXPECT_DOUBLE_EQ(th(0), 2.0);
  EXPECT_DOUBLE_EQ(th(1), 0.125);
  EXPECT_DOUBLE_EQ(th(2), 5.0);
  EXPECT_DOUBLE_EQ(th(3), 0.025);
  const CanonicalParams back = CanonicalParams::from_theta(th);
  EXPECT_NEAR(back.a1, c.a1, 1e-12);
  EXPECT_NEAR(back.a3, c.a3, 1e-12);
}

TEST(Canonical, GeneralParametersFollowTheDefinitions) {
  PlantParams p;
  p.link_inertia = 0.7;
  p.motor_inertia = 1.9;
  p.stiffness = 33.0;
  p.gravity_torque = 4.1;
  const CanonicalParams c = CanonicalParams::from_plant(p);
  EXPECT_DOUBLE_EQ(c.a1, 33.0 * (0.7 + 1.9) / (0.7 * 1.9));
  EXPECT_DOUBLE_EQ(c.a2, 4.1 / 0.7);
  EXPECT_DOUBLE_EQ(c.a3, 33.0 * 4.1 / (0.7 * 1.9));
  EXPECT_DOUBLE_EQ(c.b0, 33.0 / (0.7 * 1.9));
}

TEST(Canonical, RoundTrip) {
  PlantParams p;
  p.link_inertia = 0.7;
  p.motor_inertia = 1.9;
  const Vec4 x(0.3, -1.2, 0.8, 2.5);
  EXPECT_LT((z_to_x(x_to_z(x, p), p) - x).norm(), 1e-14);
}

// z' computed through the plant (dz/dt = T x') equals the canonical form
// z' = A z + a1 F1 + a2 F2 + a3 F3 + b0 e4 (u - d) at arbitrary states.
TEST(Canonical, DynamicsMatchCanonicalForm) {
  PlantParams p;
  p.link_inertia = 0.8;
  p.motor_inertia = 1.3;
  p.stiffness = 25.0;
  p.gravity_torque = 3.0;
  Plant plant;
  Diagnostic diag;
  ASSERT_EQ(plant.configure(p, Disturbance{}, 1, &diag), Status::ok);
  const CanonicalParams c = CanonicalParams::from_plant(p);
  for (int trial = 0; trial < 20; ++trial) {
    const Vec4 x = Vec4::Random() * 2.0;
    const double u = 3.0 * std::sin(trial), d = 0.5 * std::cos(3.0 * trial);
    const Vec4 zdot_plant = x_to_z(plant.derivative(x, u, d), p);  // T is linear and constant
    const Vec4 z = x_to_z(x, p);
    const double y = z(0), sy = std::sin(y);
    const Vec4 zdot(z(1), z(2) - c.a1 * y - c.a2 * sy, z(3), -c.a3 * sy + c.b0 * (u - d));
    EXPECT_LT((zdot_plant - zdot).norm(), 1e-11 * (1.0 + zdot.norm())) << "trial " << trial;
  }
}
