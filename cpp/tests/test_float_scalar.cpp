// The core templated on the scalar type: the float instantiations (the
// Cortex-M4F build) compile, and each block's float output stays within
// float rounding of the double one on the same inputs.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "flexjoint/adsc.hpp"
#include "flexjoint/baselines.hpp"
#include "flexjoint/closed_loop.hpp"

namespace flexjoint {
template class AdscT<float>;
template class BacksteppingT<float>;
template class DscT<float>;
template class KFiltersT<float>;
template class FirstOrderFilterT<float>;
template struct CanonicalParamsT<float>;
}  // namespace flexjoint

using namespace flexjoint;

TEST(FloatScalar, CanonicalAndCoordinateMapsRoundOnce) {
  const PlantParams p{1.3, 0.7, 40.0, 5.0};
  const CanonicalParams d = CanonicalParams::from_plant(p);
  const CanonicalParamsT<float> f = CanonicalParamsT<float>::from_plant(p);
  EXPECT_NEAR(f.a1, d.a1, 1e-6 * std::fabs(d.a1));
  EXPECT_NEAR(f.b0, d.b0, 1e-6 * std::fabs(d.b0));
  const Vec4 x(0.4, -0.3, 0.2, 1.1);
  const Vec4 zd = x_to_z(x, p);
  const Vec4T<float> zf = x_to_z(Vec4T<float>(x.cast<float>()), p);
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(zf(i), zd(i), 1e-5 * (1.0 + std::fabs(zd(i))));
  const Vec4T<float> back = z_to_x(zf, p);
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(back(i), x(i), 1e-5);
}

TEST(FloatScalar, BaselinesMatchDoubleOnTheSameState) {
  ControllerConfig c;
  c.filter_time_constants = Vec3(0.01, 0.01, 0.01);
  const PlantParams p{};
  Diagnostic diag;
  Backstepping bd;
  BacksteppingT<float> bf;
  ASSERT_EQ(bd.configure(c, p, &diag), Status::ok);
  ASSERT_EQ(bf.configure(c, p, &diag), Status::ok);
  Dsc dd;
  DscT<float> df;
  ASSERT_EQ(dd.configure(c, p, 1e-3, &diag), Status::ok);
  ASSERT_EQ(df.configure(c, p, 1e-3, &diag), Status::ok);
  double max_dub = 0.0, max_ub = 0.0, max_dvd = 0.0, max_vd = 0.0;
  for (int k = 0; k < 200; ++k) {
    const double t = 1e-3 * k;
    const Vec4 x(0.5 * std::cos(t), -0.5 * std::sin(t), 0.4 * std::cos(1.3 * t), 0.2 * std::sin(0.7 * t));
    const double yd[5] = {std::sin(t), std::cos(t), -std::sin(t), -std::cos(t), std::sin(t)};
    const float ydf[5] = {static_cast<float>(yd[0]), static_cast<float>(yd[1]), static_cast<float>(yd[2]),
                          static_cast<float>(yd[3]), static_cast<float>(yd[4])};
    double ud = 0.0, vd = 0.0;
    float uf = 0.0f, vf = 0.0f;
    ASSERT_EQ(bd.step(x, yd, &ud), Status::ok);
    ASSERT_EQ(bf.step(x.cast<float>(), ydf, &uf), Status::ok);
    ASSERT_EQ(dd.step(x, yd, &vd), Status::ok);
    ASSERT_EQ(df.step(x.cast<float>(), ydf, &vf), Status::ok);
    max_dub = std::fmax(max_dub, std::fabs(static_cast<double>(uf) - ud));
    max_ub = std::fmax(max_ub, std::fabs(ud));
    max_dvd = std::fmax(max_dvd, std::fabs(static_cast<double>(vf) - vd));
    max_vd = std::fmax(max_vd, std::fabs(vd));
  }
  // Backstepping is a static law: float rounding of its terms only. DSC
  // differentiates through three 10 ms filters (rate = (w - x)/tau), which
  // amplifies the float rounding of the filter states: 2e-4 of the largest |u|.
  std::printf("backstepping: max|du| %.3g of max|u| %.3g; dsc: max|du| %.3g of max|u| %.3g\n", max_dub, max_ub,
              max_dvd, max_vd);
  EXPECT_LT(max_dub, 1e-5 * max_ub);
  EXPECT_LT(max_dvd, 2e-4 * max_vd);
}

// The float ADSC in the double closed loop's place: same measurements (the
// double loop's y), the float u stays close to the double u while both track.
TEST(FloatScalar, AdscFloatFollowsTheDoubleControllerOnRecordedMeasurements) {
  SimConfig cfg;  // the paper's scenario, the corrected ADSC with tau = 5 ms
  cfg.controller.filter_time_constants = Vec3(0.005, 0.005, 0.005);
  ClosedLoop loop;
  Diagnostic diag;
  ASSERT_EQ(loop.configure(cfg, &diag), Status::ok) << diag.message;
  AdscT<float> f;
  ASSERT_EQ(f.configure(cfg.controller, cfg.dt, &diag), Status::ok) << diag.message;
  f.reset();
  double max_du = 0.0, max_u = 0.0;
  Sample s;
  for (int k = 0; k < 5000; ++k) {
    ASSERT_EQ(loop.step(&s), Status::ok);
    double yd[2];
    cfg.reference.derivatives(s.t, 1, yd);
    float uf = 0.0f;
    ASSERT_EQ(f.step(static_cast<float>(s.y_meas), static_cast<float>(yd[0]), static_cast<float>(yd[1]), &uf),
              Status::ok);
    ASSERT_TRUE(std::isfinite(uf));
    max_du = std::fmax(max_du, std::fabs(static_cast<double>(uf) - s.u));
    max_u = std::fmax(max_u, std::fabs(s.u));
  }
  // Open-loop replay of 5 s: the float controller's u within 1 % of the largest |u|.
  EXPECT_LT(max_du, 1e-2 * max_u) << "max |u_float - u_double| = " << max_du << ", max |u| = " << max_u;
}
