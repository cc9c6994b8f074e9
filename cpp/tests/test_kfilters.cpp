#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <random>
#include <unsupported/Eigen/MatrixFunctions>

#include "flexjoint/kfilters.hpp"
#include "flexjoint/plant.hpp"

using namespace flexjoint;

namespace {
KFilters make(double dt, Vec4 k = Vec4(10, 50, 110, 80)) {
  KFilters f;
  KFilterParams p;
  p.gains = k;
  Diagnostic diag;
  EXPECT_EQ(f.configure(p, dt, &diag), Status::ok) << diag.message;
  return f;
}

}  // namespace

TEST(KFilters, PaperGainsAreHurwitz) {
  Diagnostic diag;
  EXPECT_EQ(KFilterParams{}.validate(&diag), Status::ok);
}

TEST(KFilters, RouthHurwitzAgreesWithEigenvalues) {
  std::mt19937 rng(12345);
  std::uniform_real_distribution<double> dist(-20.0, 150.0);
  int stable = 0, unstable = 0;
  for (int trial = 0; trial < 2000; ++trial) {
    KFilterParams p;
    p.gains = Vec4(dist(rng) / 5.0, dist(rng), dist(rng), dist(rng));
    Eigen::EigenSolver<Mat4> es(p.a0());
    const double max_re = es.eigenvalues().real().maxCoeff();
    if (std::abs(max_re) < 1e-6) continue;  // too close to call numerically
    Diagnostic diag;
    const Status s = p.validate(&diag);
    if (max_re < 0) {
      EXPECT_EQ(s, Status::ok) << p.gains.transpose();
      ++stable;
    } else {
      EXPECT_EQ(s, Status::not_hurwitz) << p.gains.transpose();
      ++unstable;
    }
  }
  EXPECT_GT(stable, 50);
  EXPECT_GT(unstable, 50);
}

TEST(KFilters, RejectsWithSpecificStatus) {
  Diagnostic diag;
  KFilterParams p;
  p.gains = Vec4(10, 50, 110, -1);
  EXPECT_EQ(p.validate(&diag), Status::not_hurwitz);
  EXPECT_NE(std::string(diag.message).find("observer_gains"), std::string::npos);
  p.gains = Vec4(1, 1, 5, 1);  // k1 k2 < k3
  EXPECT_EQ(p.validate(&diag), Status::not_hurwitz);
  p.gains = Vec4(10, 50, std::nan(""), 80);
  EXPECT_EQ(p.validate(&diag), Status::not_finite);
  KFilters f = make(1e-3);
  const Mat4 before = f.transition();
  EXPECT_EQ(f.configure(p, 1e-3, &diag), Status::not_finite);
  EXPECT_EQ(f.transition(), before);
  EXPECT_EQ(f.configure(KFilterParams{}, 0.0, &diag), Status::non_positive);
  EXPECT_EQ(f.configure(KFilterParams{}, std::nan(""), &diag), Status::not_finite);
}

TEST(KFilters, TransitionIsMatrixExponential) {
  const double h = 1e-3;
  KFilters f = make(h);
  // Independent Taylor series of exp(A0 h) (||A0 h|| ~ 0.1: 30 terms is exact to rounding).
  const Mat4 a = KFilterParams{}.a0() * h;
  Mat4 term = Mat4::Identity(), sum = Mat4::Identity();
  for (int n = 1; n < 30; ++n) {
    term = term * a / n;
    sum += term;
  }
  EXPECT_LT((f.transition() - sum).norm(), 1e-14);
}

// For y linear in time and u constant over the period the update is exact:
// compare with a fine RK4 integration of the continuous filters.
TEST(KFilters, ExactForRampOutputAndHeldInput) {
  const double h = 0.01;
  const Vec4 k(10, 50, 110, 80);
  const Mat4 a0 = [] {
    KFilterParams p;
    return p.a0();
  }();
  KFilters f = make(h, k);
  const double y0 = 0.2, y1 = 0.35, u = 1.7;
  f.reset(y0);
  // Give the filters a non-zero starting point through one update first.
  f.update(0.25, -0.4);
  Mat45 xi = f.states();
  f.update(y0, 0.9);
  xi = f.states();
  f.update(y1, u);
  // Reference: RK4 with 2000 steps, y(s) = y0 + (y1 - y0) s/h. The sin(y)
  // inputs are interpolated linearly too (that is the hold on F(y)).
  const int n = 2000;
  const double dh = h / n;
  Mat45 ref = xi;
  auto rhs = [&](const Mat45& s, double tau) {
    const double y = y0 + (y1 - y0) * tau / h;
    const double sy = std::sin(y0) + (std::sin(y1) - std::sin(y0)) * tau / h;
    Mat45 d = a0 * s;
    d.col(0) += k * y;
    d(1, 1) -= y;
    d(1, 2) -= sy;
    d(3, 3) -= sy;
    d(3, 4) += u;
    return d;
  };
  for (int i = 0; i < n; ++i) {
    const double tau = i * dh;
    const Mat45 k1 = rhs(ref, tau);
    const Mat45 k2 = rhs(ref + 0.5 * dh * k1, tau + 0.5 * dh);
    const Mat45 k3 = rhs(ref + 0.5 * dh * k2, tau + 0.5 * dh);
    const Mat45 k4 = rhs(ref + dh * k3, tau + dh);
    ref += dh / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
  }
  EXPECT_LT((f.states() - ref).cwiseAbs().maxCoeff(), 1e-12);
}

// With known parameters the estimate error obeys z~' = A0 z~ (d = 0), so
// z~(t) = e^{A0 t} z~(0) up to the O(h^2) error of holding y linear between
// samples. Slowest pole of A0: -1.42, so after 6 s z~ is ~2e-4 of z~(0).
TEST(KFilters, EstimateErrorFollowsA0OnTheOpenLoopPlant) {
  const double h = 1e-3;
  KFilters f = make(h);
  Plant plant;
  Diagnostic diag;
  ASSERT_EQ(plant.configure(PlantParams{}, Disturbance{}, 1, &diag), Status::ok);
  plant.reset(Vec4(0.5, 0, 0, 0));
  const CanonicalParams c = CanonicalParams::from_plant(PlantParams{});
  f.reset(0.5);
  const Vec4 err0 = x_to_z(plant.state(), PlantParams{}) - f.estimate(c);
  const Mat4 a0 = KFilterParams{}.a0();
  double u_prev = 0.0;
  double worst = 0.0;
  for (int k = 0; k <= 6000; ++k) {
    const double t = k * h;
    if (k > 0) f.update(plant.state()(0), u_prev);
    if (k % 500 == 0) {
      const Vec4 err = x_to_z(plant.state(), PlantParams{}) - f.estimate(c);
      const Vec4 predicted = (a0 * t).exp() * err0;
      worst = std::max(worst, (err - predicted).norm());
    }
    const double u = std::sin(t);
    plant.step(t, u, h);
    u_prev = u;
  }
  EXPECT_GT(err0.norm(), 10.0);
  EXPECT_LT(worst, 1e-5 * err0.norm()) << worst;
}
