// The core templated on the scalar type: the float instantiations (the
// Cortex-M4F build) compile, and each block's float output stays within
// float rounding of the double one on the same inputs.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "flexjoint/adsc.hpp"
#include "flexjoint/baselines.hpp"
#include "flexjoint/closed_loop.hpp"
#include "flexjoint/lqg.hpp"

namespace flexjoint {
template class AdscT<float>;
template class BacksteppingT<float>;
template class DscT<float>;
template class KFiltersT<float>;
template class FirstOrderFilterT<float>;
template struct CanonicalParamsT<float>;
template class LqgT<float>;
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

namespace {

/// One run of the lqg law in Scalar S on the double plant, sensor and reference (the loop of
/// closed_loop.hpp without the measurement guard: y_k, then u_k, then the plant over the sample).
/// With `replay`, the law reads those readings instead of its own plant's (the controller alone).
struct LqgRun {
  std::vector<double> u, e, y;  ///< applied torque, q1 - y_d, the reading
  double max_e_late = 0.0;      ///< max |q1 - y_d| for t >= 2.5 s
  double max_u = 0.0;
  int faults = 0;
};

template <typename S>
LqgRun run_lqg(const SimConfig& cfg, int n, const std::vector<double>* replay = nullptr) {
  Diagnostic diag;
  LqgRun r;
  LqgT<S> c;
  Plant plant;
  Measurement meas;
  if (c.configure(cfg.controller, cfg.plant, cfg.dt, &diag) != Status::ok ||
      plant.configure(cfg.plant, cfg.disturbance, cfg.plant_substeps, &diag) != Status::ok ||
      meas.configure(cfg.measurement, &diag) != Status::ok) {
    ADD_FAILURE() << diag.message;
    return r;
  }
  plant.reset(cfg.x0);
  meas.reset();
  for (int k = 0; k < n; ++k) {
    const double t = k * cfg.dt;
    const double y = replay != nullptr ? (*replay)[static_cast<std::size_t>(k)] : meas.measure(plant.state()(0));
    double yd[5];
    cfg.reference.derivatives(t, 4, yd);
    S yds[5];
    for (int i = 0; i < 5; ++i) yds[i] = static_cast<S>(yd[i]);
    S us = S(0);
    if (c.step(static_cast<S>(y), yds, &us) != Status::ok) ++r.faults;
    const double u = static_cast<double>(us);
    const double e = plant.state()(0) - yd[0];
    r.u.push_back(u);
    r.e.push_back(e);
    r.y.push_back(y);
    r.max_u = std::max(r.max_u, std::abs(u));
    if (t >= 2.5) r.max_e_late = std::max(r.max_e_late, std::abs(e));
    plant.step(t, u, cfg.dt);
  }
  return r;
}

struct LqgDiff {
  double du = 0.0, du_late = 0.0, de = 0.0;  ///< max |u_f - u_d| (all, t >= 2.5 s), max |e_f - e_d|
};
LqgDiff lqg_diff(const LqgRun& d, const LqgRun& f, double dt) {
  LqgDiff x;
  for (std::size_t k = 0; k < d.u.size() && k < f.u.size(); ++k) {
    const double du = std::abs(f.u[k] - d.u[k]);
    x.du = std::max(x.du, du);
    if (static_cast<double>(k) * dt >= 2.5) x.du_late = std::max(x.du_late, du);
    x.de = std::max(x.de, std::abs(f.e[k] - d.e[k]));
  }
  return x;
}

/// configs/lqg.toml: the issue-4 scenario (1 kHz, q1 only, 65536 counts/rev, noise 1e-4 rad,
/// |u| <= 20 N m, x(0) = [0.5, 0, 0, 0] unknown to the filter, y_d = sin t), w = 12, w_o = 14 rad/s.
SimConfig lqg_toml() {
  SimConfig cfg;
  cfg.measurement.encoder_counts_per_rev = 65536;
  cfg.measurement.noise_std = 1e-4;
  cfg.controller.kind = ControllerKind::lqg;
  cfg.controller.torque_limit = 20.0;
  cfg.controller.bandwidth = 12.0;
  cfg.controller.observer_bandwidth = 14.0;
  return cfg;
}

/// The plant issue's joint I = 0.8, J = 0.4, Mgl = 8, K = 400 with the evaluation's lqg rule
/// (python/flexjoint/report/evaluate.py): lqg.toml's radii x sqrt(w_r / w_r(paper)),
/// w_r = sqrt(K (1/I + 1/J)): w = 24.97, w_o = 29.13 rad/s; x(0) = 0, the same sensor and limit.
SimConfig k400() {
  SimConfig cfg = lqg_toml();
  cfg.plant.link_inertia = 0.8;
  cfg.plant.motor_inertia = 0.4;
  cfg.plant.gravity_torque = 8.0;
  cfg.plant.stiffness = 400.0;
  cfg.x0 = Vec4::Zero();
  const double r = std::sqrt(std::sqrt(400.0 * (1.0 / 0.8 + 1.0 / 0.4)) / std::sqrt(40.0 * 2.0));
  cfg.controller.bandwidth = 12.0 * r;
  cfg.controller.observer_bandwidth = 14.0 * r;
  return cfg;
}

}  // namespace

// LqgT<float> in the loop of LqgT<double>'s place, 20 s each, the same noise sequence. Closed
// loop: the two plants part by encoder-count flips (one count, 9.6e-5 rad, times the filter's
// y-to-u gain), so u differs by up to ~0.1 N m while e stays within a few 1e-5 rad; during the
// start-up the supervisor may change rung a sample earlier or later in one of them (a few N m for
// that sample): max |u_f - u_d| is bounded from t = 2.5 s on. Replay: the float law on the double
// loop's readings, the controller's own float error (the delta form of the prediction: with Phi
// itself in float it is 4-20x larger, lqg.hpp 6.).
TEST(FloatScalar, LqgFloatTracksTheDoubleLawOnTheLqgScenario) {
  const SimConfig cfg = lqg_toml();
  const int n = 20001;
  const LqgRun d = run_lqg<double>(cfg, n);
  const LqgRun f = run_lqg<float>(cfg, n);
  const LqgRun fr = run_lqg<float>(cfg, n, &d.y);
  const LqgDiff c = lqg_diff(d, f, cfg.dt), rp = lqg_diff(d, fr, cfg.dt);
  std::printf("lqg.toml: closed loop max|du| %.3g (t >= 2.5 s: %.3g) N m, max|de| %.3g rad; replay max|du| %.3g N m; "
              "max|e| after 2.5 s double %.3g float %.3g rad\n",
              c.du, c.du_late, c.de, rp.du, d.max_e_late, f.max_e_late);
  EXPECT_EQ(f.faults, 0);
  EXPECT_LE(f.max_u, 20.0);
  EXPECT_LT(f.max_e_late, 0.01);                   // the double test's bound (test_lqg.cpp)
  EXPECT_LT(f.max_e_late, 1.2 * d.max_e_late);     // measured 6.89e-4 against 6.90e-4
  EXPECT_LT(c.de, 1.5e-4);                         // measured 2.8e-5 (seeds 1-3: 2.8e-5 .. 5.3e-5)
  EXPECT_LT(c.du_late, 0.3);                       // measured 0.117 (seeds 1-3: 0.117 .. 0.135)
  EXPECT_LT(rp.du, 0.008);                         // measured 0.0026 (seeds 1-3: 0.0022 .. 0.0035; Phi in float: 0.011 .. 0.014)
}

TEST(FloatScalar, LqgFloatTracksTheDoubleLawOnTheStiffJoint) {
  const SimConfig cfg = k400();
  const int n = 20001;
  const LqgRun d = run_lqg<double>(cfg, n);
  const LqgRun f = run_lqg<float>(cfg, n);
  const LqgRun fr = run_lqg<float>(cfg, n, &d.y);
  const LqgDiff c = lqg_diff(d, f, cfg.dt), rp = lqg_diff(d, fr, cfg.dt);
  std::printf("K = 400: closed loop max|du| %.3g (t >= 2.5 s: %.3g) N m, max|de| %.3g rad; replay max|du| %.3g N m; "
              "max|e| after 2.5 s double %.3g float %.3g rad\n",
              c.du, c.du_late, c.de, rp.du, d.max_e_late, f.max_e_late);
  EXPECT_EQ(f.faults, 0);
  EXPECT_LE(f.max_u, 20.0);
  EXPECT_LT(f.max_e_late, 0.01);
  EXPECT_LT(f.max_e_late, 1.2 * d.max_e_late + 2e-5);  // measured 1.18e-4 against 1.18e-4 (seed 2: 1.75e-4 / 1.41e-4)
  EXPECT_LT(c.de, 1.5e-4);                             // measured 4.8e-5 (seeds 1-3: 3.8e-5 .. 4.8e-5)
  EXPECT_LT(c.du, 0.08);                               // measured 0.028 (seeds 1-3: 0.025 .. 0.029)
  EXPECT_LT(rp.du, 0.0015);                            // measured 4.6e-4 (seeds 1-3: 3.4e-4 .. 5.2e-4; Phi in float: 0.009)
}
