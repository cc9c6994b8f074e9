#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "flexjoint/measurement.hpp"
#include "flexjoint/signals.hpp"

using namespace flexjoint;

TEST(NoiseSource, DeterministicAndGaussian) {
  NoiseSource a, b;
  a.seed(42);
  b.seed(42);
  double sum = 0, sum2 = 0, sum4 = 0;
  const int n = 200000;
  for (int i = 0; i < n; ++i) {
    const double v = a.gaussian();
    ASSERT_EQ(v, b.gaussian());
    sum += v;
    sum2 += v * v;
    sum4 += v * v * v * v;
  }
  EXPECT_NEAR(sum / n, 0.0, 0.01);
  EXPECT_NEAR(sum2 / n, 1.0, 0.01);
  EXPECT_NEAR(sum4 / n, 3.0, 0.05);  // Gaussian kurtosis
  NoiseSource c;
  c.seed(43);
  a.seed(42);
  EXPECT_NE(a.gaussian(), c.gaussian());
}

TEST(Measurement, QuantizesToEncoderCounts) {
  Measurement m;
  MeasurementParams p;
  p.encoder_counts_per_rev = 1000;
  Diagnostic diag;
  ASSERT_EQ(m.configure(p, &diag), Status::ok);
  m.reset();
  const double delta = 2 * M_PI / 1000;
  for (double q : {0.0, 0.001, 0.0031, -0.0031, 0.5, -1.234567}) {
    const double y = m.measure(q);
    EXPECT_NEAR(std::remainder(y, delta), 0.0, 1e-12) << q;
    EXPECT_LE(std::abs(y - q), 0.5 * delta + 1e-15) << q;
  }
}

TEST(Measurement, NoiseHasTheConfiguredStdAndResetRepeatsIt) {
  Measurement m;
  MeasurementParams p;
  p.noise_std = 1e-3;
  p.noise_seed = 9;
  Diagnostic diag;
  ASSERT_EQ(m.configure(p, &diag), Status::ok);
  m.reset();
  std::vector<double> first;
  double s2 = 0;
  for (int i = 0; i < 50000; ++i) {
    first.push_back(m.measure(0.3));
    s2 += (first.back() - 0.3) * (first.back() - 0.3);
  }
  EXPECT_NEAR(std::sqrt(s2 / 50000), 1e-3, 2e-5);
  m.reset();
  for (int i = 0; i < 50000; ++i) ASSERT_EQ(m.measure(0.3), first[static_cast<size_t>(i)]);
}

TEST(Measurement, OneSampleDelay) {
  Measurement m;
  MeasurementParams p;
  p.delay_samples = 1;
  Diagnostic diag;
  ASSERT_EQ(m.configure(p, &diag), Status::ok);
  m.reset();
  EXPECT_EQ(m.measure(1.0), 1.0);  // the first sample has no predecessor: itself
  EXPECT_EQ(m.measure(2.0), 1.0);
  EXPECT_EQ(m.measure(3.0), 2.0);
}

TEST(Measurement, RejectsBadParameters) {
  Measurement m;
  Diagnostic diag;
  MeasurementParams p;
  p.encoder_counts_per_rev = -5;
  EXPECT_EQ(m.configure(p, &diag), Status::negative);
  p = MeasurementParams{};
  p.noise_std = std::nan("");
  EXPECT_EQ(m.configure(p, &diag), Status::not_finite);
  p = MeasurementParams{};
  p.delay_samples = 17;  // 0..16
  EXPECT_EQ(m.configure(p, &diag), Status::out_of_range);
  EXPECT_NE(std::string(diag.message).find("measurement_delay"), std::string::npos);
}

// The transition starts at the measured angle at rest and its derivatives are
// the derivatives of its value (central differences).
TEST(ReferenceTransition, StartsAtMeasuredAngleAtRestAndDerivativesAgree) {
  ReferenceTransition tr;
  Diagnostic diag;
  ASSERT_EQ(tr.configure(0.3, &diag), Status::ok);
  SineSum ref;
  double yd0[5];
  ref.derivatives(0.0, 4, yd0);
  tr.start(0.5, yd0);
  auto shaped = [&](double t, double* d) {
    ref.derivatives(t, 4, d);
    tr.apply(t, 4, d);
  };
  double d0[5];
  shaped(0.0, d0);
  EXPECT_DOUBLE_EQ(d0[0], 0.5);
  EXPECT_NEAR(d0[1], 0.0, 1e-15);
  for (double t : {0.05, 0.2, 0.7, 2.0}) {
    const double h = 1e-5;
    double dp[5], dm[5], d[5];
    shaped(t + h, dp);
    shaped(t - h, dm);
    shaped(t, d);
    for (int m = 0; m < 4; ++m) EXPECT_NEAR((dp[m] - dm[m]) / (2 * h), d[m + 1], 1e-5 * (1 + std::abs(d[m + 1]))) << t;
  }
  double late[5];
  shaped(10.0, late);
  EXPECT_NEAR(late[0], std::sin(10.0), 1e-12);
}

// ---- delay 0..16 and the motor encoder (measurement.hpp) ----------------------------------------------
TEST(MeasurementDelay, ReadingIsTheUndelayedOneOfNSamplesBefore) {
  for (int n : {0, 1, 2, 5, 16}) {
    MeasurementParams p;
    p.encoder_counts_per_rev = 4096;
    p.noise_std = 1e-3;
    p.noise_seed = 7;
    MeasurementParams p0 = p;
    p.delay_samples = n;
    Measurement delayed, undelayed;
    Diagnostic diag;
    ASSERT_EQ(delayed.configure(p, &diag), Status::ok) << diag.message;
    ASSERT_EQ(undelayed.configure(p0, &diag), Status::ok);
    delayed.reset();
    undelayed.reset();
    std::vector<double> a;
    for (int k = 0; k < 100; ++k) {
      const double q = std::sin(0.05 * k);
      a.push_back(undelayed.measure(q));
      const double y = delayed.measure(q);
      EXPECT_EQ(y, a[static_cast<std::size_t>(k < n ? 0 : k - n)]) << "delay " << n << " sample " << k;
    }
  }
}

TEST(MeasurementDelay, OutOfRangeIsRefused) {
  MeasurementParams p;
  Diagnostic diag;
  p.delay_samples = 17;
  EXPECT_EQ(p.validate(&diag), Status::out_of_range);
  EXPECT_NE(std::string(diag.message).find("0..16"), std::string::npos);
  p.delay_samples = -1;
  EXPECT_EQ(p.validate(&diag), Status::out_of_range);
}

TEST(MotorEncoder, QuantizedWithItsOwnNoiseStream) {
  MeasurementParams p;
  p.encoder_counts_per_rev = 65536;
  p.sensors = PlantSensors::both;
  Measurement m;
  Diagnostic diag;
  ASSERT_EQ(m.configure(p, &diag), Status::ok);
  m.reset();
  const double delta = 2.0 * 3.14159265358979323846 / 65536;
  for (int k = 0; k < 50; ++k) {
    const double q2 = 0.3 * std::cos(0.1 * k);
    EXPECT_EQ(m.measure_motor(q2), std::floor(q2 / delta + 0.5) * delta);
  }
  // noise: the streams differ, each is reproducible
  p.encoder_counts_per_rev = 0;
  p.noise_std = 1.0;
  ASSERT_EQ(m.configure(p, &diag), Status::ok);
  m.reset();
  const double l0 = m.measure(0.0), m0 = m.measure_motor(0.0);
  EXPECT_NE(l0, m0);
  m.reset();
  EXPECT_EQ(m.measure(0.0), l0);
  EXPECT_EQ(m.measure_motor(0.0), m0);
  // link only: the motor angle is NaN, and the link reading is the old one (the same stream)
  p.sensors = PlantSensors::link;
  ASSERT_EQ(m.configure(p, &diag), Status::ok);
  m.reset();
  EXPECT_EQ(m.measure(0.0), l0);
  EXPECT_TRUE(std::isnan(m.measure_motor(0.0)));
  p.sensors = PlantSensors::motor;
  ASSERT_EQ(m.configure(p, &diag), Status::ok);
  m.reset();
  EXPECT_TRUE(std::isnan(m.measure(0.0)));
  EXPECT_EQ(m.measure_motor(0.0), m0);
}
