#include <gtest/gtest.h>

#include <cmath>

#include "flexjoint/lowpass.hpp"

using namespace flexjoint;

namespace {
FirstOrderFilter make(double tau, double dt) {
  FirstOrderFilter f;
  Diagnostic diag;
  EXPECT_EQ(f.configure(tau, dt, "tau", &diag), Status::ok) << diag.message;
  return f;
}
}  // namespace

TEST(FirstOrderFilter, StartsAtRest) {
  FirstOrderFilter f = make(0.2, 1e-3);
  f.start(3.0);
  EXPECT_DOUBLE_EQ(f.value(), 3.0);
  EXPECT_DOUBLE_EQ(f.rate(), 0.0);
}

TEST(FirstOrderFilter, ExactStepResponse) {
  const double tau = 0.05, h = 1e-3;
  FirstOrderFilter f = make(tau, h);
  f.start(0.0);
  // Input jumps to 1 at sample 1 and is held: the hold makes it a ramp over
  // the first period, then constant; compare with the analytic solution.
  f.update(1.0);
  const double x1 = 1.0 - tau / h * (1.0 - std::exp(-h / tau));
  EXPECT_NEAR(f.value(), x1, 1e-14);
  for (int k = 2; k <= 200; ++k) f.update(1.0);
  const double expected = 1.0 - (1.0 - x1) * std::exp(-(200 - 1) * h / tau);
  EXPECT_NEAR(f.value(), expected, 1e-13);
}

TEST(FirstOrderFilter, ExactForRampInput) {
  // w = r t: the continuous solution from rest at w(0)=0 is x = r (t - tau (1 - e^{-t/tau})).
  const double tau = 0.02, h = 1e-3, r = 2.5;
  FirstOrderFilter f = make(tau, h);
  f.start(0.0);
  // "At rest" for a ramp means x(0) = 0, x'(0) = 0, as the continuous filter from rest.
  for (int k = 1; k <= 500; ++k) f.update(r * k * h);
  const double t = 500 * h;
  EXPECT_NEAR(f.value(), r * (t - tau * (1.0 - std::exp(-t / tau))), 1e-12);
  EXPECT_NEAR(f.rate(), r * (1.0 - std::exp(-t / tau)), 1e-9);
}

TEST(FirstOrderFilter, StableAndMonotoneAtTauEqualDt) {
  const double h = 1e-3;
  FirstOrderFilter f = make(h, h);
  f.start(0.0);
  double prev = 0.0;
  for (int k = 0; k < 50; ++k) {
    f.update(1.0);
    EXPECT_GE(f.value(), prev);  // no ringing (Tustin would overshoot/oscillate near tau = h/2)
    EXPECT_LE(f.value(), 1.0 + 1e-15);
    prev = f.value();
  }
  EXPECT_NEAR(f.value(), 1.0, 1e-15);
}

TEST(FirstOrderFilter, RejectsTauBelowDtAndBadValues) {
  FirstOrderFilter f;
  Diagnostic diag;
  EXPECT_EQ(f.configure(0.5e-3, 1e-3, "controller.filter_time_constants[0]", &diag), Status::tau_below_dt);
  EXPECT_NE(std::string(diag.message).find("filter_time_constants[0]"), std::string::npos);
  EXPECT_EQ(f.configure(-0.1, 1e-3, "tau", &diag), Status::non_positive);
  EXPECT_EQ(f.configure(std::nan(""), 1e-3, "tau", &diag), Status::not_finite);
  EXPECT_EQ(f.configure(0.1, 0.0, "tau", &diag), Status::non_positive);
}
