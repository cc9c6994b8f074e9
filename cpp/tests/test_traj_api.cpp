// The trajectory generator's C API (fj_traj_*) as a C caller sees it: the same y_d^(0..4) as the
// C++ generator (flexjoint::Trajectory), caller memory without heap, bad input with its message,
// the torque check (error refuses, stretch fits the limit, checked by an independent inverse
// dynamics through q2), validate-then-commit, stale handles.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "alloc_counter.hpp"
#include "flexjoint/c/flexjoint.h"
#include "flexjoint/trajectory.hpp"

namespace {

constexpr double kNan = std::numeric_limits<double>::quiet_NaN();

fj_traj_spec default_spec() {
  fj_traj_spec s;
  EXPECT_EQ(fj_traj_spec_default(&s, sizeof(s)), FJ_OK);
  return s;
}

// The paper plant (I = J = 1, K = 40, Mgl = 5), the torque limit.
fj_traj_spec paper_spec() {
  fj_traj_spec s = default_spec();
  s.plant[0] = 1.0;
  s.plant[1] = 1.0;
  s.plant[2] = 40.0;
  s.plant[3] = 5.0;
  s.torque_limit = 20.0;
  return s;
}

struct Traj {
  fj_traj* h = nullptr;
  int32_t status = FJ_OK;
  std::string err;
  Traj(const fj_traj_spec& spec, const std::vector<double>& targets, const std::vector<double>& dwell,
       const std::vector<double>& durations = {}) {
    char buf[256] = {0};
    status = fj_traj_create(&spec, sizeof(spec), targets.empty() ? nullptr : targets.data(), targets.size(),
                            dwell.empty() ? nullptr : dwell.data(), dwell.size(),
                            durations.empty() ? nullptr : durations.data(), durations.size(), &h, buf, sizeof(buf));
    err = buf;
  }
  ~Traj() { fj_traj_destroy(h); }
  Traj(const Traj&) = delete;
  Traj& operator=(const Traj&) = delete;
};

// Independent inverse dynamics of eq. (1) along y(t): q2 = y + (I y'' + Mgl sin y)/K,
// u = J q2'' + K (q2 - y), q2'' by a central difference of q2 (not the theta form of the core).
double torque_by_q2(fj_traj* h, const fj_traj_spec& s, double t, double step = 1e-4) {
  const double I = s.plant[0], J = s.plant[1], K = s.plant[2], mgl = s.plant[3];
  double ts[3] = {t - step, t, t + step};
  double yd[15];
  EXPECT_EQ(fj_traj_sample(h, ts, 3, yd, 15), FJ_OK);
  double q2[3];
  for (int i = 0; i < 3; ++i) q2[i] = yd[5 * i] + (I * yd[5 * i + 2] + mgl * std::sin(yd[5 * i])) / K;
  const double q2dd = (q2[2] - 2.0 * q2[1] + q2[0]) / (step * step);
  return J * q2dd + K * (q2[1] - yd[5]);
}

TEST(TrajApi, StepAndSampleAreTheCppGenerator) {
  fj_traj_spec s = paper_spec();
  s.start = 0.2;
  s.initial_hold = 0.3;
  s.max_velocity = 2.0;
  s.max_acceleration = 6.0;
  s.max_jerk = 60.0;
  s.feasibility = FJ_TRAJ_FEASIBILITY_STRETCH;
  s.torque_fraction = 0.5;
  const std::vector<double> targets = {1.2, -0.4, -0.4, 0.5}, dwell = {0.2, 0.0, 0.1, 0.3}, dur = {0.0, 0.0, 0.5, 2.0};
  Traj tr(s, targets, dwell, dur);
  ASSERT_EQ(tr.status, FJ_OK) << tr.err;

  flexjoint::MovesSpec m;
  m.start = 0.2;
  m.initial_hold = 0.3;
  m.n_moves = 4;
  for (int i = 0; i < 4; ++i) m.moves[i] = {targets[static_cast<size_t>(i)], dwell[static_cast<size_t>(i)],
                                            dur[static_cast<size_t>(i)]};
  m.max_velocity = 2.0;
  m.max_acceleration = 6.0;
  m.max_jerk = 60.0;
  m.feasibility = flexjoint::Feasibility::stretch;
  m.torque_fraction = 0.5;
  flexjoint::TrajectoryModel model;
  model.plant.link_inertia = 1.0;
  model.plant.motor_inertia = 1.0;
  model.plant.stiffness = 40.0;
  model.plant.gravity_torque = 5.0;
  model.torque_limit = 20.0;
  flexjoint::Trajectory ref;
  flexjoint::Diagnostic d;
  ASSERT_EQ(ref.configure_moves(m, model, 0.001, &d), flexjoint::Status::ok) << d.message;

  double duration = 0.0;
  ASSERT_EQ(fj_traj_duration(tr.h, &duration), FJ_OK);
  EXPECT_EQ(duration, ref.end_time());
  size_t n = 0;
  ASSERT_EQ(fj_traj_move_count(tr.h, &n), FJ_OK);
  ASSERT_EQ(n, 4u);
  for (size_t i = 0; i < n; ++i) {
    double st, du, pk, pkt;
    int32_t bound;
    ASSERT_EQ(fj_traj_move_info(tr.h, i, &st, &du, &pk, &pkt, &bound), FJ_OK);
    const flexjoint::MovePlan& p = ref.move_plan(static_cast<int>(i));
    EXPECT_EQ(st, p.start_time);
    EXPECT_EQ(du, p.duration);
    EXPECT_EQ(pk, p.peak_torque);
    EXPECT_EQ(pkt, p.peak_torque_time);
    EXPECT_EQ(bound, static_cast<int32_t>(p.bound));
  }
  EXPECT_EQ(fj_traj_move_info(tr.h, 4, nullptr, nullptr, nullptr, nullptr, nullptr), FJ_ERR_OUT_OF_RANGE);
  // The third move holds (same target): no motion; the last has its own duration 2 s as a bound.
  int32_t bound = -1;
  ASSERT_EQ(fj_traj_move_info(tr.h, 3, nullptr, nullptr, nullptr, nullptr, &bound), FJ_OK);
  EXPECT_EQ(bound, FJ_TRAJ_BOUND_DURATION);

  // Every sample of a run past the end: step() bit for bit, sample() = evaluate().
  const int steps = static_cast<int>(duration / 0.001) + 200;
  std::vector<double> t(static_cast<size_t>(steps)), yd(5 * t.size());
  for (int k = 0; k < steps; ++k) {
    double a[5], b[5];
    ASSERT_EQ(fj_traj_step(tr.h, a, 5), FJ_OK);
    ref.step(b);
    for (int mm = 0; mm < 5; ++mm) ASSERT_EQ(a[mm], b[mm]) << "k = " << k << " m = " << mm;
    t[static_cast<size_t>(k)] = 0.001 * k;
  }
  ASSERT_EQ(fj_traj_sample(tr.h, t.data(), t.size(), yd.data(), yd.size()), FJ_OK);
  flexjoint::Trajectory ref2 = ref;
  for (size_t k = 0; k < t.size(); ++k) {
    double b[5];
    ref2.evaluate(t[k], b);
    for (int mm = 0; mm < 5; ++mm) ASSERT_EQ(yd[5 * k + static_cast<size_t>(mm)], b[mm]) << k;
  }
  // The end holds the last target at rest; a shorter yd gets the first derivatives only.
  double y2[2] = {kNan, kNan};
  ASSERT_EQ(fj_traj_step(tr.h, y2, 2), FJ_OK);
  EXPECT_EQ(y2[0], 0.5);
  EXPECT_EQ(y2[1], 0.0);
  // reset: back to t = 0 (the start, held).
  ASSERT_EQ(fj_traj_reset(tr.h), FJ_OK);
  double y0[5];
  ASSERT_EQ(fj_traj_step(tr.h, y0, 5), FJ_OK);
  EXPECT_EQ(y0[0], 0.2);
}

TEST(TrajApi, OneMoveIsTheClosedFormNinthOrderPolynomial) {
  // 0 -> 1 rad in exactly 1 s: y = 126 s^5 - 420 s^6 + 540 s^7 - 315 s^8 + 70 s^9 (power basis in s = t).
  fj_traj_spec s = default_spec();
  Traj tr(s, {1.0}, {0.5}, {1.0});
  ASSERT_EQ(tr.status, FJ_OK) << tr.err;
  double worst = 0.0;
  for (int i = 0; i <= 1000; ++i) {
    const double t = i * 1e-3;
    double yd[5];
    ASSERT_EQ(fj_traj_sample(tr.h, &t, 1, yd, 5), FJ_OK);
    const double c[10] = {0, 0, 0, 0, 0, 126, -420, 540, -315, 70};
    for (int m = 0; m <= 4; ++m) {
      double v = 0.0;
      for (int j = m; j < 10; ++j) {
        double f = 1.0;
        for (int q = 0; q < m; ++q) f *= j - q;
        v += c[j] * f * std::pow(t, j - m);
      }
      const double peak = flexjoint::rest_to_rest::kPeak[m];
      worst = std::max(worst, std::fabs(yd[m] - v) / peak);
    }
  }
  EXPECT_LT(worst, 1e-12);
}

TEST(TrajApi, PlacedInCallerMemoryWithoutAllocation) {
  size_t bytes = 0, align = 0;
  ASSERT_EQ(fj_traj_size(&bytes, &align), FJ_OK);
  EXPECT_LE(bytes, static_cast<size_t>(FJ_TRAJ_STORAGE_BYTES));
  EXPECT_LE(align, static_cast<size_t>(FJ_TRAJ_STORAGE_ALIGN));
  alignas(FJ_TRAJ_STORAGE_ALIGN) static unsigned char mem[FJ_TRAJ_STORAGE_BYTES];
  fj_traj_spec s = paper_spec();
  s.feasibility = FJ_TRAJ_FEASIBILITY_STRETCH;
  s.torque_fraction = 0.5;
  s.initial_hold = 3.0;
  const double targets[3] = {1.0, -0.5, 0.0}, dwell[3] = {1.0, 1.0, 1.0};
  fj_traj* tr = nullptr;
  char err[256] = {0};
  std::size_t allocations = 0;
  int32_t st_init, st_cfg;
  {
    if (!flexjoint::testing::allocation_counting_available()) GTEST_SKIP() << "no allocation counting under sanitizers";
    flexjoint::testing::AllocationGuard guard;
    st_init = fj_traj_init(mem, sizeof(mem), &s, sizeof(s), targets, 3, dwell, 3, nullptr, 0, &tr, err, sizeof(err));
    double yd[5], t = 0.0, acc = 0.0;
    for (int k = 0; k < 20000; ++k) {
      fj_traj_step(tr, yd, 5);
      acc += yd[0];
      t = 1e-3 * k;
      fj_traj_sample(tr, &t, 1, yd, 5);
      if (k % 5000 == 0) fj_traj_reset(tr);
    }
    st_cfg = fj_traj_configure(tr, &s, sizeof(s), targets, 2, dwell, 2, nullptr, 0);
    allocations = guard.count();
    EXPECT_TRUE(std::isfinite(acc));
  }
  EXPECT_EQ(st_init, FJ_OK) << err;
  EXPECT_EQ(st_cfg, FJ_OK) << fj_traj_last_error(tr);
  EXPECT_EQ(allocations, 0u);
  EXPECT_EQ(static_cast<void*>(tr), static_cast<void*>(mem));
  // Too small or misaligned memory: refused with a message, *out NULL.
  fj_traj* bad = reinterpret_cast<fj_traj*>(&s);
  EXPECT_EQ(fj_traj_init(mem, bytes - 1, &s, sizeof(s), targets, 3, dwell, 3, nullptr, 0, &bad, err, sizeof(err)),
            FJ_ERR_BAD_LENGTH);
  EXPECT_EQ(bad, nullptr);
  EXPECT_NE(std::string(err).find("fj_traj_size"), std::string::npos) << err;
  EXPECT_EQ(fj_traj_init(mem + 1, bytes, &s, sizeof(s), targets, 3, dwell, 3, nullptr, 0, &bad, err, sizeof(err)),
            FJ_ERR_OUT_OF_RANGE);
  // destroy invalidates it; every later call is refused.
  EXPECT_EQ(fj_traj_destroy(tr), FJ_OK);
  double yd[5];
  EXPECT_EQ(fj_traj_step(tr, yd, 5), FJ_ERR_BAD_HANDLE);
  EXPECT_EQ(fj_traj_destroy(tr), FJ_ERR_BAD_HANDLE);
}

void expect_refused(const fj_traj_spec& s, const std::vector<double>& targets, const std::vector<double>& dwell,
                    const std::vector<double>& durations, int32_t status, const char* words) {
  Traj tr(s, targets, dwell, durations);
  EXPECT_EQ(tr.status, status) << tr.err;
  EXPECT_EQ(tr.h, nullptr);
  EXPECT_NE(tr.err.find(words), std::string::npos) << "message: " << tr.err << "\nexpected: " << words;
}

TEST(TrajApi, BadInputIsRefusedWithItsName) {
  const fj_traj_spec ok = paper_spec();
  expect_refused(ok, {0.5, kNan}, {}, {}, FJ_ERR_NOT_FINITE, "reference.move_targets[1]");
  expect_refused(ok, {0.5, 1.0}, {0.1, -0.1}, {}, FJ_ERR_NEGATIVE, "reference.move_dwells[1]");
  expect_refused(ok, {0.5}, {0.1}, {-1.0}, FJ_ERR_NEGATIVE, "reference.move_durations[0]");
  expect_refused(ok, {0.5, 1.0}, {0.1}, {}, FJ_ERR_BAD_LENGTH, "dwell has 1 values, targets 2");
  expect_refused(ok, std::vector<double>(33, 0.1), {}, {}, FJ_ERR_OUT_OF_RANGE, "at most 32 moves");
  for (double bad : {0.0, -1.0}) {
    fj_traj_spec s = ok;
    s.max_velocity = bad;
    expect_refused(s, {1.0}, {}, {}, FJ_ERR_NON_POSITIVE, "reference.max_velocity must be > 0");
    s = ok;
    s.max_acceleration = bad;
    expect_refused(s, {1.0}, {}, {}, FJ_ERR_NON_POSITIVE, "reference.max_acceleration must be > 0");
    s = ok;
    s.max_jerk = bad;
    expect_refused(s, {1.0}, {}, {}, FJ_ERR_NON_POSITIVE, "reference.max_jerk must be > 0");
    s = ok;
    s.dt = bad;
    expect_refused(s, {1.0}, {}, {1.0}, FJ_ERR_NON_POSITIVE, "simulation.dt");
    s = ok;
    s.torque_limit = bad;
    expect_refused(s, {1.0}, {}, {1.0}, FJ_ERR_NON_POSITIVE, "torque_limit must be > 0");
  }
  fj_traj_spec s = ok;
  s.max_velocity = kNan;
  expect_refused(s, {1.0}, {}, {}, FJ_ERR_NOT_FINITE, "reference.max_velocity");
  s = ok;
  s.initial_hold = -1.0;
  expect_refused(s, {1.0}, {}, {1.0}, FJ_ERR_NEGATIVE, "reference.initial_hold");
  s = ok;
  s.feasibility = 7;
  expect_refused(s, {1.0}, {}, {1.0}, FJ_ERR_BAD_KIND, "reference.feasibility");
  s = ok;
  s.torque_fraction = 1.5;
  expect_refused(s, {1.0}, {}, {1.0}, FJ_ERR_OUT_OF_RANGE, "reference.torque_fraction");
  s = ok;
  s.plant[2] = -40.0;
  expect_refused(s, {1.0}, {}, {1.0}, FJ_ERR_NON_POSITIVE, "K");
  // No limit and no duration: no move can be planned.
  expect_refused(default_spec(), {1.0}, {}, {}, FJ_ERR_OUT_OF_RANGE, "has no duration");
  // A struct the library does not know, or one fj_traj_spec_default did not fill.
  {
    fj_traj* h = nullptr;
    char err[256] = {0};
    const double t1 = 1.0;
    EXPECT_EQ(fj_traj_create(&ok, sizeof(ok) - 8, &t1, 1, nullptr, 0, &t1, 1, &h, err, sizeof(err)),
              FJ_ERR_ABI_MISMATCH);
    EXPECT_NE(std::string(err).find("fj_traj_spec"), std::string::npos) << err;
    fj_traj_spec raw;
    std::memset(&raw, 0, sizeof(raw));
    EXPECT_EQ(fj_traj_create(&raw, sizeof(raw), &t1, 1, nullptr, 0, &t1, 1, &h, err, sizeof(err)), FJ_ERR_ABI_MISMATCH);
    EXPECT_NE(std::string(err).find("fj_traj_spec_default"), std::string::npos) << err;
    EXPECT_EQ(fj_traj_create(nullptr, sizeof(ok), &t1, 1, nullptr, 0, &t1, 1, &h, err, sizeof(err)),
              FJ_ERR_NULL_POINTER);
    EXPECT_EQ(fj_traj_create(&ok, sizeof(ok), nullptr, 1, nullptr, 0, nullptr, 0, &h, err, sizeof(err)),
              FJ_ERR_NULL_POINTER);
    EXPECT_EQ(h, nullptr);
    EXPECT_EQ(fj_traj_spec_default(&raw, 12), FJ_ERR_ABI_MISMATCH);
    size_t size = 0;
    ASSERT_EQ(fj_struct_size(FJ_STRUCT_TRAJ_SPEC, -1, &size), FJ_OK);
    EXPECT_EQ(size, sizeof(fj_traj_spec));
  }
  // Bad arguments of the per-sample calls.
  Traj tr(ok, {1.0}, {}, {1.0});
  ASSERT_EQ(tr.status, FJ_OK) << tr.err;
  double yd[10];
  EXPECT_EQ(fj_traj_step(tr.h, yd, 0), FJ_ERR_BAD_LENGTH);
  EXPECT_EQ(fj_traj_step(tr.h, yd, 6), FJ_ERR_BAD_LENGTH);
  EXPECT_EQ(fj_traj_step(tr.h, nullptr, 5), FJ_ERR_NULL_POINTER);
  const double t2[2] = {0.1, kNan};
  EXPECT_EQ(fj_traj_sample(tr.h, t2, 2, yd, 9), FJ_ERR_BAD_LENGTH);
  EXPECT_EQ(fj_traj_sample(tr.h, t2, 2, yd, 10), FJ_ERR_NOT_FINITE);
  EXPECT_NE(std::string(fj_traj_last_error(tr.h)).find("finite"), std::string::npos);
}

TEST(TrajApi, ErrorRefusesAnInfeasibleMoveAndStretchFitsTheLimit) {
  // The move the torque limit cannot follow: 0 -> 1 rad in 0.5 s needs 190 N m.
  fj_traj_spec s = paper_spec();
  s.torque_fraction = 0.5;
  s.feasibility = FJ_TRAJ_FEASIBILITY_ERROR;
  {
    Traj tr(s, {1.0}, {1.0}, {0.5});
    EXPECT_EQ(tr.status, FJ_ERR_OUT_OF_RANGE);
    EXPECT_EQ(tr.h, nullptr);
    EXPECT_NE(tr.err.find("reference.moves[0] (0 -> 1 rad in 0.5 s) needs 189.6 N m"), std::string::npos) << tr.err;
    EXPECT_NE(tr.err.find("it fits from 1.083 s on (feasibility = stretch)"), std::string::npos) << tr.err;
  }
  // The 1 s move (13.2 N m) fits 20 N m with error; refused at 50 %.
  s.torque_fraction = 1.0;
  { Traj tr(s, {1.0}, {1.0}, {1.0}); EXPECT_EQ(tr.status, FJ_OK) << tr.err; }
  // stretch: the same moves on three plants and fractions, checked by the independent inverse dynamics.
  struct Case {
    double I, J, K, mgl, limit, fraction, target;
  };
  for (const Case& c : {Case{1.0, 1.0, 40.0, 5.0, 20.0, 0.5, 1.0}, Case{0.8, 0.4, 400.0, 8.0, 20.0, 0.5, 1.0},
                        Case{0.05, 0.02, 20.0, 0.0, 2.0, 0.5, 1.0}}) {
    fj_traj_spec st = default_spec();
    st.plant[0] = c.I;
    st.plant[1] = c.J;
    st.plant[2] = c.K;
    st.plant[3] = c.mgl;
    st.torque_limit = c.limit;
    st.torque_fraction = c.fraction;
    st.feasibility = FJ_TRAJ_FEASIBILITY_STRETCH;
    Traj tr(st, {c.target}, {0.5}, {0.5});
    ASSERT_EQ(tr.status, FJ_OK) << tr.err;
    double start = 0.0, duration = 0.0;
    int32_t bound = 0;
    ASSERT_EQ(fj_traj_move_info(tr.h, 0, &start, &duration, nullptr, nullptr, &bound), FJ_OK);
    EXPECT_EQ(bound, FJ_TRAJ_BOUND_TORQUE);
    EXPECT_GT(duration, 0.5);
    double peak = 0.0;
    for (int i = 1; i < 4000; ++i) peak = std::max(peak, std::fabs(torque_by_q2(tr.h, st, start + duration * i / 4000.0)));
    const double L = c.fraction * c.limit;
    EXPECT_LE(peak, L * (1 + 1e-5)) << "K = " << c.K;
    EXPECT_GE(peak, L * (1 - 1e-3)) << "K = " << c.K;  // stretched no more than needed
  }
}

TEST(TrajApi, FailedConfigureChangesNothing) {
  fj_traj_spec s = paper_spec();
  s.feasibility = FJ_TRAJ_FEASIBILITY_ERROR;
  Traj tr(s, {1.0, 0.0}, {0.5, 0.5}, {1.0, 1.0});
  ASSERT_EQ(tr.status, FJ_OK) << tr.err;
  double before[5], after[5], d0 = 0.0, d1 = 0.0;
  for (int k = 0; k < 700; ++k) ASSERT_EQ(fj_traj_step(tr.h, before, 5), FJ_OK);
  ASSERT_EQ(fj_traj_duration(tr.h, &d0), FJ_OK);
  const double bad_targets[1] = {1.0}, bad_dur[1] = {0.5};
  EXPECT_EQ(fj_traj_configure(tr.h, &s, sizeof(s), bad_targets, 1, nullptr, 0, bad_dur, 1), FJ_ERR_OUT_OF_RANGE);
  EXPECT_NE(std::string(fj_traj_last_error(tr.h)).find("needs"), std::string::npos);
  ASSERT_EQ(fj_traj_duration(tr.h, &d1), FJ_OK);
  EXPECT_EQ(d0, d1);
  // The cursor went on as before: the next sample is the 701st of the old plan.
  ASSERT_EQ(fj_traj_step(tr.h, after, 5), FJ_OK);
  double t = 0.7, ref[5];
  ASSERT_EQ(fj_traj_sample(tr.h, &t, 1, ref, 5), FJ_OK);
  for (int m = 0; m < 5; ++m) EXPECT_NEAR(after[m], ref[m], 1e-9 * (1.0 + std::fabs(ref[m])));
  // A good configure re-plans and starts again at t = 0.
  const double t3[1] = {-1.0};
  EXPECT_EQ(fj_traj_configure(tr.h, &s, sizeof(s), t3, 1, nullptr, 0, nullptr, 0), FJ_ERR_OUT_OF_RANGE);
  const double d3[1] = {2.0};
  EXPECT_EQ(fj_traj_configure(tr.h, &s, sizeof(s), t3, 1, nullptr, 0, d3, 1), FJ_OK);
  EXPECT_STREQ(fj_traj_last_error(tr.h), "");
  ASSERT_EQ(fj_traj_duration(tr.h, &d1), FJ_OK);
  EXPECT_EQ(d1, 2.0);
  // A destroyed heap handle is refused by every call.
  fj_traj* stale = tr.h;
  ASSERT_EQ(fj_traj_destroy(tr.h), FJ_OK);
  tr.h = nullptr;
  EXPECT_EQ(fj_traj_reset(stale), FJ_ERR_BAD_HANDLE);
  EXPECT_EQ(fj_traj_duration(stale, &d1), FJ_ERR_BAD_HANDLE);
  EXPECT_EQ(fj_traj_destroy(stale), FJ_ERR_BAD_HANDLE);
}

}  // namespace

// ---- reference.kind = moves through the key table: fj_sim's y_d is fj_traj's ----------------------
namespace {

struct SimMoves {
  fj_config cfg;
  SimMoves() {
    EXPECT_EQ(fj_config_default(&cfg, sizeof cfg), FJ_OK);
    EXPECT_EQ(fj_config_set_string(&cfg, sizeof cfg, "reference.kind", "moves"), FJ_OK);
    EXPECT_EQ(fj_config_set_string(&cfg, sizeof cfg, "controller.kind", "lqg"), FJ_OK);
    EXPECT_EQ(fj_config_set_double(&cfg, sizeof cfg, "controller.torque_limit", 20.0), FJ_OK);
  }
  void set(const char* path, std::vector<double> v) {
    EXPECT_EQ(fj_config_set_doubles(&cfg, sizeof cfg, path, v.data(), v.size()), FJ_OK) << path;
  }
};

}  // namespace

TEST(ReferenceKeys, MovesThroughTheKeyValueApiAreTheTrajectoryGeneratorsMoves) {
  SimMoves m;
  m.set("reference.move_targets", {1.0, -0.5, 0.25});
  m.set("reference.move_dwells", {0.4, 0.2, 0.3});
  EXPECT_EQ(fj_config_set_double(&m.cfg, sizeof m.cfg, "reference.start", 0.1), FJ_OK);
  EXPECT_EQ(fj_config_set_double(&m.cfg, sizeof m.cfg, "reference.initial_hold", 0.3), FJ_OK);
  EXPECT_EQ(fj_config_set_double(&m.cfg, sizeof m.cfg, "reference.max_velocity", 2.0), FJ_OK);
  EXPECT_EQ(fj_config_set_string(&m.cfg, sizeof m.cfg, "reference.feasibility", "stretch"), FJ_OK);
  EXPECT_EQ(fj_config_set_double(&m.cfg, sizeof m.cfg, "reference.torque_fraction", 0.5), FJ_OK);
  fj_sim* sim = nullptr;
  char err[256] = {0};
  ASSERT_EQ(fj_sim_create(&m.cfg, sizeof m.cfg, &sim, err, sizeof err), FJ_OK) << err;
  const std::size_t n = 5001;
  std::vector<double> y_ref(n), u(n);
  fj_run_buffers b;
  std::memset(&b, 0, sizeof b);
  b.y_ref = y_ref.data();
  b.y_ref_len = n;
  b.u = u.data();
  b.u_len = n;
  size_t n_valid = 0;
  ASSERT_EQ(fj_sim_run(sim, n, &b, sizeof b, &n_valid), FJ_OK) << fj_sim_last_error(sim);
  ASSERT_EQ(n_valid, n);
  fj_sim_destroy(sim);

  fj_traj_spec s = paper_spec();
  s.start = 0.1;
  s.initial_hold = 0.3;
  s.max_velocity = 2.0;
  s.feasibility = FJ_TRAJ_FEASIBILITY_STRETCH;
  s.torque_fraction = 0.5;
  Traj tr(s, {1.0, -0.5, 0.25}, {0.4, 0.2, 0.3});
  ASSERT_EQ(tr.status, FJ_OK) << tr.err;
  double moved = 0.0;
  for (std::size_t k = 0; k < n; ++k) {
    double yd[5];
    ASSERT_EQ(fj_traj_step(tr.h, yd, 5), FJ_OK);
    ASSERT_EQ(y_ref[k], yd[0]) << "sample " << k;  // the same generator, bit for bit
    moved = std::max(moved, std::abs(yd[0] - 0.1));
    ASSERT_TRUE(std::isfinite(u[k]) && std::abs(u[k]) <= 20.0) << k;
  }
  EXPECT_GT(moved, 0.85);  // the run does move (0.1 -> 1.0 -> ...)
}

TEST(ReferenceKeys, MoveListsOfAnotherLengthAndSamplesAreRefusedWithTheirKeys) {
  {
    SimMoves m;
    m.set("reference.move_targets", {1.0, 0.0});
    m.set("reference.move_dwells", {0.5});
    fj_sim* sim = nullptr;
    char err[256] = {0};
    EXPECT_EQ(fj_sim_create(&m.cfg, sizeof m.cfg, &sim, err, sizeof err), FJ_ERR_BAD_LENGTH);
    EXPECT_NE(std::string(err).find("reference.move_dwells has 1 values for 2 move_targets"), std::string::npos)
        << err;
    EXPECT_EQ(sim, nullptr);
  }
  {
    SimMoves m;
    m.set("reference.move_targets", {1.0});
    m.set("reference.move_durations", {0.5});
    EXPECT_EQ(fj_config_set_string(&m.cfg, sizeof m.cfg, "reference.feasibility", "error"), FJ_OK);
    fj_sim* sim = nullptr;
    char err[256] = {0};
    EXPECT_EQ(fj_sim_create(&m.cfg, sizeof m.cfg, &sim, err, sizeof err), FJ_ERR_OUT_OF_RANGE);
    EXPECT_NE(std::string(err).find("reference.moves[0] (0 -> 1 rad in 0.5 s) needs 189.6 N m"), std::string::npos)
        << err;
  }
  {
    SimMoves m;
    EXPECT_EQ(fj_config_set_string(&m.cfg, sizeof m.cfg, "reference.kind", "samples"), FJ_OK);
    fj_sim* sim = nullptr;
    char err[256] = {0};
    EXPECT_NE(fj_sim_create(&m.cfg, sizeof m.cfg, &sim, err, sizeof err), FJ_OK);
    EXPECT_NE(std::string(err).find("fj_sim_set_reference_samples"), std::string::npos) << err;
  }
  {  // the default stays the sum of sines: moves fields are not read (nor validated) there
    fj_config c;
    ASSERT_EQ(fj_config_default(&c, sizeof c), FJ_OK);
    const char* kind = nullptr;
    ASSERT_EQ(fj_config_get_string(&c, sizeof c, "reference.kind", &kind), FJ_OK);
    EXPECT_STREQ(kind, "sines");
    c.reference_torque_fraction = -1.0;
    fj_sim* sim = nullptr;
    char err[256] = {0};
    EXPECT_EQ(fj_sim_create(&c, sizeof c, &sim, err, sizeof err), FJ_OK) << err;
    fj_sim_destroy(sim);
  }
}

namespace {

// y(t) = a0 + a1 t + ... + a5 t^5 (one global quintic, so pieces cut from it are C-infinity at the breaks):
// its Taylor coefficients at t0 are the rows fj_sim_set_reference_samples takes.
constexpr double kQuintic[6] = {0.1, 0.4, -0.3, 0.08, -0.006, 0.0002};

double quintic(double t, int m) {
  double s = 0.0;
  for (int j = 5; j >= m; --j) {
    double f = 1.0;
    for (int i = 0; i < m; ++i) f *= j - i;
    s = s * t + kQuintic[j] * f;
  }
  return s;
}

void taylor_rows(const std::vector<double>& breaks, std::vector<double>* coefs) {
  coefs->clear();
  for (std::size_t i = 0; i + 1 < breaks.size(); ++i) {
    double fact = 1.0;
    for (int j = 0; j <= 5; ++j) {
      if (j > 0) fact *= j;
      coefs->push_back(quintic(breaks[i], j) / fact);
    }
  }
}

fj_sim* lqg_sim() {
  fj_config c;
  EXPECT_EQ(fj_config_default(&c, sizeof c), FJ_OK);
  EXPECT_EQ(fj_config_set_string(&c, sizeof c, "controller.kind", "lqg"), FJ_OK);
  fj_sim* sim = nullptr;
  char err[256] = {0};
  EXPECT_EQ(fj_sim_create(&c, sizeof c, &sim, err, sizeof err), FJ_OK) << err;
  return sim;
}

std::vector<double> run_y_ref(fj_sim* sim, std::size_t n) {
  std::vector<double> y_ref(n);
  fj_run_buffers b;
  std::memset(&b, 0, sizeof b);
  b.y_ref = y_ref.data();
  b.y_ref_len = n;
  size_t n_valid = 0;
  EXPECT_EQ(fj_sim_run(sim, n, &b, sizeof b, &n_valid), FJ_OK) << fj_sim_last_error(sim);
  EXPECT_EQ(n_valid, n);
  return y_ref;
}

}  // namespace

TEST(ReferenceSamplesApi, PiecesOfOnePolynomialGiveThatPolynomialAndHoldItsEnd) {
  fj_sim* sim = lqg_sim();
  ASSERT_NE(sim, nullptr);
  const std::vector<double> breaks = {0.0, 0.37, 1.0, 1.25, 2.0};
  std::vector<double> coefs;
  taylor_rows(breaks, &coefs);
  ASSERT_EQ(fj_sim_set_reference_samples(sim, breaks.data(), breaks.size(), coefs.data(), coefs.size(), 5, 1e-6),
            FJ_OK)
      << fj_sim_last_error(sim);
  fj_config got;
  ASSERT_EQ(fj_sim_get_config(sim, &got, sizeof got), FJ_OK);
  const char* kind = nullptr;
  ASSERT_EQ(fj_config_get_string(&got, sizeof got, "reference.kind", &kind), FJ_OK);
  EXPECT_STREQ(kind, "samples");
  const std::size_t n = 2501;  // 2.5 s: past the last break, the end value is held
  std::vector<double> y = run_y_ref(sim, n);
  double worst = 0.0;
  for (std::size_t k = 0; k < n; ++k) {
    const double t = 1e-3 * static_cast<double>(k);
    const double want = t <= 2.0 ? quintic(t, 0) : quintic(2.0, 0);
    worst = std::max(worst, std::abs(y[k] - want));
  }
  EXPECT_LT(worst, 1e-12);
  // fj_sim_configure with reference.kind = samples (its own configuration back) keeps the segments
  ASSERT_EQ(fj_sim_configure(sim, &got, sizeof got), FJ_OK) << fj_sim_last_error(sim);
  EXPECT_EQ(run_y_ref(sim, n), y);
  fj_sim_destroy(sim);
}

TEST(ReferenceSamplesApi, BadSamplesAreRefusedWithTheirNameAndChangeNothing) {
  fj_sim* sim = lqg_sim();
  ASSERT_NE(sim, nullptr);
  const std::vector<double> before = run_y_ref(sim, 200);  // the sine reference
  std::vector<double> breaks = {0.0, 0.5, 1.0};
  std::vector<double> coefs;
  taylor_rows(breaks, &coefs);
  auto refused = [&](int32_t status, const char* words) {
    EXPECT_NE(status, FJ_OK) << words;
    EXPECT_NE(std::string(fj_sim_last_error(sim)).find(words), std::string::npos) << fj_sim_last_error(sim);
    ASSERT_EQ(fj_sim_reset(sim), FJ_OK);
    EXPECT_EQ(run_y_ref(sim, 200), before) << words;  // still the sines
    ASSERT_EQ(fj_sim_reset(sim), FJ_OK);
  };
  const double* b = breaks.data();
  const double* c = coefs.data();
  refused(fj_sim_set_reference_samples(sim, nullptr, 3, c, 12, 5, 1e-6), "breaks is NULL");
  refused(fj_sim_set_reference_samples(sim, b, 3, nullptr, 12, 5, 1e-6), "coefs is NULL");
  refused(fj_sim_set_reference_samples(sim, b, 3, c, 12, 10, 1e-6), "degree must be 0..9 (got 10)");
  refused(fj_sim_set_reference_samples(sim, b, 1, c, 12, 5, 1e-6), "n_breaks must be 2 ..");
  refused(fj_sim_set_reference_samples(sim, b, 3, c, 11, 5, 1e-6), "coefs holds 11 values; 2 segments of degree 5 need 12");
  refused(fj_sim_set_reference_samples(sim, b, 3, c, 12, 5, -1.0), "continuity_tolerance must be finite and >= 0");
  std::vector<double> bad = breaks;
  bad[2] = 0.5;
  refused(fj_sim_set_reference_samples(sim, bad.data(), 3, c, 12, 5, 1e-6), "the breaks must increase");
  bad[2] = std::nan("");
  refused(fj_sim_set_reference_samples(sim, bad.data(), 3, c, 12, 5, 1e-6), "breaks[2] is not finite");
  std::vector<double> rough = coefs;
  rough[6 + 2] += 1e-3;  // segment 1's y'' / 2: y'' jumps at t = 0.5
  refused(fj_sim_set_reference_samples(sim, b, 3, rough.data(), 12, 5, 1e-6), "y_d^(2) jumps");
  rough = coefs;
  rough[7] = std::numeric_limits<double>::infinity();
  refused(fj_sim_set_reference_samples(sim, b, 3, rough.data(), 12, 5, 1e-6), "coefs[7] (segment 1, power 1) is not finite");
  EXPECT_EQ(fj_sim_set_reference_samples(nullptr, b, 3, c, 12, 5, 1e-6), FJ_ERR_NULL_POINTER);
  fj_sim_destroy(sim);
}
