// fj_ctrl_export / fj_ctrl_init_exported (flexjoint/export.hpp, issue 23 item 2): for every kind a
// configured controller's data loaded into other memory steps bit-identically to it (u and the
// whole flat state, every sample of a closed loop with noise, saturation and rejected readings,
// long enough for the aof's identification window and the lqg's integrator); a truncated,
// corrupted, foreign or mismatched array is refused with its status and leaves no controller;
// init_exported allocates nothing.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "alloc_counter.hpp"
#include "flexjoint/c/flexjoint.h"

namespace {

constexpr double kNan = std::numeric_limits<double>::quiet_NaN();

struct Case {
  const char* name;
  fj_config cfg;
};

fj_config base(int32_t kind) {
  fj_config c;
  EXPECT_EQ(fj_config_default(&c, sizeof(c)), FJ_OK);
  c.controller_kind = kind;
  for (double& tau : c.controller_filter_time_constants) tau = 0.005;
  c.plant_measurement_noise_std = 2e-4;
  c.plant_encoder_counts_per_rev = 65536;
  if (kind == FJ_CONTROLLER_AOF || kind == FJ_CONTROLLER_DOB) {  // +-35 % of I, J, K, Mgl: finite theta bounds
    const double nominal[4] = {c.plant_I, c.plant_J, c.plant_K, c.plant_Mgl};
    for (int i = 0; i < 4; ++i) {
      c.controller_parameter_ranges[i][0] = 0.65 * nominal[i];
      c.controller_parameter_ranges[i][1] = 1.35 * nominal[i];
    }
  }
  return c;
}

// Every kind, some twice: with a torque limit that saturates, a theta box, the identified / rejecting
// aof patterns, the dob's motor sensor.
std::vector<Case> cases() {
  std::vector<Case> v;
  v.push_back({"backstepping", base(FJ_CONTROLLER_BACKSTEPPING)});
  v.push_back({"dsc", base(FJ_CONTROLLER_DSC)});
  {
    fj_config c = base(FJ_CONTROLLER_ADSC);
    c.controller_torque_limit = 6.0;
    c.controller_kfilter_init = FJ_KFILTER_INIT_REST;
    for (int i = 0; i < 4; ++i) {
      c.controller_theta_bounds[i][0] = -1e3;
      c.controller_theta_bounds[i][1] = 1e3;
    }
    c.controller_theta_bounds[3][0] = 1e-3;
    c.controller_theta0[3] = 0.025;  // 1 / b0 = I J / K of the paper's plant
    v.push_back({"adsc", c});
  }
  {
    fj_config c = base(FJ_CONTROLLER_LQG);
    c.controller_torque_limit = 8.0;
    v.push_back({"lqg", c});
  }
  {
    fj_config c = base(FJ_CONTROLLER_AOF);
    c.controller_torque_limit = 12.0;
    v.push_back({"aof", c});
  }
  {
    fj_config c = base(FJ_CONTROLLER_AOF);
    c.controller_torque_limit = 20.0;
    c.controller_aof_identified_bandwidth = 12.0;
    c.controller_aof_identified_observer_bandwidth = 40.0;
    c.controller_aof_activity_low = 0.01;
    c.controller_aof_activity_high = 0.05;
    c.disturbance_kind = FJ_DISTURBANCE_SINE;
    c.disturbance_amplitude = 1.0;
    c.disturbance_frequency = 3.0;
    v.push_back({"aof_identified", c});
  }
  {
    fj_config c = base(FJ_CONTROLLER_DOB);
    c.controller_torque_limit = 4.0;
    v.push_back({"dob", c});
  }
  {
    fj_config c = base(FJ_CONTROLLER_DOB);
    c.controller_dob_sensor = FJ_DOB_SENSOR_MOTOR;
    c.plant_sensors = FJ_PLANT_SENSORS_BOTH;
    v.push_back({"dob_motor", c});
  }
  return v;
}

struct Exported {
  std::vector<double> data;
  std::vector<int64_t> ints;
  fj_config cfg;
};

Exported export_of(const fj_ctrl* c) {
  Exported e;
  size_t nd = 0, ni = 0;
  EXPECT_EQ(fj_ctrl_export_size(c, &nd, &ni), FJ_OK);
  e.data.assign(nd, kNan);
  e.ints.assign(ni, -1);
  EXPECT_EQ(fj_ctrl_export(c, e.data.data(), nd, e.ints.data(), ni), FJ_OK) << fj_ctrl_last_error(c);
  EXPECT_EQ(fj_ctrl_get_config(c, &e.cfg, sizeof(e.cfg)), FJ_OK);
  return e;
}

std::vector<double> state_of(const fj_ctrl* c) {
  size_t n = 0;
  EXPECT_EQ(fj_ctrl_state_size(c, &n), FJ_OK);
  std::vector<double> v(n);
  EXPECT_EQ(fj_ctrl_get_state(c, v.data(), v.size()), FJ_OK);
  return v;
}

bool same_bits(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0;
}

struct Placed {
  alignas(FJ_CTRL_STORAGE_ALIGN) unsigned char mem[FJ_CTRL_STORAGE_BYTES];
};

int32_t init_exported(Placed* p, const Exported& e, fj_ctrl** out, std::string* err = nullptr) {
  char buf[256] = {0};
  const int32_t s = fj_ctrl_init_exported(p->mem, sizeof(p->mem), &e.cfg, sizeof(e.cfg), e.data.data(), e.data.size(),
                                          e.ints.data(), e.ints.size(), out, buf, sizeof(buf));
  if (err != nullptr) *err = buf;
  return s;
}

}  // namespace

TEST(Export, EveryKindStepsBitIdenticallyAfterInitExported) {
  for (const Case& tc : cases()) {
    SCOPED_TRACE(tc.name);
    fj_ctrl* a = nullptr;
    char err[256] = {0};
    ASSERT_EQ(fj_ctrl_create(&tc.cfg, sizeof(tc.cfg), &a, err, sizeof(err)), FJ_OK) << err;
    const Exported e = export_of(a);
    EXPECT_EQ(e.ints[0], 0x666a6578);
    EXPECT_EQ(e.ints[2], tc.cfg.controller_kind);
    EXPECT_EQ(e.data[0], tc.cfg.simulation_dt);
    auto placed = std::make_unique<Placed>();
    fj_ctrl* b = nullptr;
    std::string msg;
    ASSERT_EQ(init_exported(placed.get(), e, &b, &msg), FJ_OK) << msg;
    // The loaded controller exports the same data and config.
    const Exported e2 = export_of(b);
    EXPECT_TRUE(same_bits(e.data, e2.data));
    EXPECT_EQ(e.ints, e2.ints);
    EXPECT_TRUE(same_bits(state_of(a), state_of(b)));

    fj_plant* plant = nullptr;
    ASSERT_EQ(fj_plant_create(&tc.cfg, sizeof(tc.cfg), &plant, err, sizeof(err)), FJ_OK) << err;
    const double dt = tc.cfg.simulation_dt;
    double u = 0.0;
    int rejected = 0, saturated = 0, plant_resets = 0;
    const int n = 7000;  // 7 s: past the aof's identification window (3 s at lambda = 5) and its schedule
    for (int k = 0; k < n; ++k) {
      double x[4], y = 0.0, ym = 0.0;
      if (fj_plant_run(plant, 1, &u, 1, x, 4, &y, 1, &ym, 1) != FJ_OK) {  // diverged: start the plant again
        ++plant_resets;
        ASSERT_EQ(fj_plant_reset(plant, nullptr, 0), FJ_OK);
        ASSERT_EQ(fj_plant_run(plant, 1, &u, 1, x, 4, &y, 1, &ym, 1), FJ_OK) << k;
      }
      fj_ctrl_input in;
      std::memset(&in, 0, sizeof(in));
      const double t = k * dt;
      // a larger move after 3 s where a torque limit is set: saturation
      const double w = 2.0, amp = k >= 3000 && std::isfinite(tc.cfg.controller_torque_limit) ? 1.5 : 0.5;
      in.y = y;
      in.y_motor = ym;
      for (int i = 0; i < 4; ++i) in.x[i] = x[i];
      for (int m = 0; m < 5; ++m) in.y_ref[m] = amp * std::pow(w, m) * std::sin(w * t + m * 1.5707963267948966);
      if (k == 1500 || k == 1501 || (k >= 4000 && k < 4200)) {  // a dropout, then a long gap (a restart)
        in.y = in.y_motor = kNan;
        in.x[0] = kNan;
      }
      if (k == 2500) in.y += 0.5, in.y_motor += 0.5, in.x[0] += 0.5, in.x[2] += 0.5;  // a jump: rejected
      fj_ctrl_output oa, ob;
      const int32_t sa = fj_ctrl_step(a, &in, sizeof(in), &oa, sizeof(oa));
      const int32_t sb = fj_ctrl_step(b, &in, sizeof(in), &ob, sizeof(ob));
      ASSERT_EQ(sa, sb) << k;
      ASSERT_EQ(std::memcmp(&oa.u, &ob.u, sizeof(double)), 0) << k << ": " << oa.u << " vs " << ob.u;
      ASSERT_EQ(oa.flags, ob.flags) << k;
      ASSERT_TRUE(same_bits(state_of(a), state_of(b))) << k;  // the whole flat state, every sample
      rejected += sa == FJ_MEASUREMENT_REJECTED;
      saturated += (oa.flags & FJ_FLAG_SATURATED) != 0;
      u = oa.u;
    }
    EXPECT_GE(rejected, 100);  // the loop met the guard
    EXPECT_LE(plant_resets, 3) << "the closed loop diverged";
    if (std::isfinite(tc.cfg.controller_torque_limit)) {
      EXPECT_GT(saturated, 0) << "the torque limit was never reached";
    }
    fj_plant_destroy(plant);
    EXPECT_EQ(fj_ctrl_destroy(b), FJ_OK);
    fj_ctrl_destroy(a);
  }
}

TEST(Export, BadArraysAreRefusedAndLeaveNoController) {
  fj_config cfg = base(FJ_CONTROLLER_LQG);
  fj_ctrl* a = nullptr;
  char err[256] = {0};
  ASSERT_EQ(fj_ctrl_create(&cfg, sizeof(cfg), &a, err, sizeof(err)), FJ_OK) << err;
  const Exported good = export_of(a);
  auto placed = std::make_unique<Placed>();
  auto refused = [&](const Exported& e, int32_t status, const char* what) {
    fj_ctrl* b = reinterpret_cast<fj_ctrl*>(placed.get());
    std::string msg;
    EXPECT_EQ(init_exported(placed.get(), e, &b, &msg), status) << what << ": " << msg;
    EXPECT_EQ(b, nullptr) << what;
    EXPECT_FALSE(msg.empty()) << what;
    size_t n = 0;
    EXPECT_EQ(fj_ctrl_state_size(reinterpret_cast<fj_ctrl*>(placed->mem), &n), FJ_ERR_BAD_HANDLE) << what;
  };
  Exported e = good;
  e.data.pop_back();
  refused(e, FJ_ERR_BAD_LENGTH, "truncated data (tag not updated)");
  e.ints[4] = static_cast<int64_t>(e.data.size());
  refused(e, FJ_ERR_BAD_LENGTH, "truncated data (tag updated)");
  e = good;
  e.ints.pop_back();
  e.ints[5] = static_cast<int64_t>(e.ints.size());
  refused(e, FJ_ERR_BAD_LENGTH, "truncated ints");
  e = good;
  e.data.push_back(0.0);
  e.ints[4] = static_cast<int64_t>(e.data.size());
  refused(e, FJ_ERR_BAD_LENGTH, "one value too many");
  e = good;
  e.ints.resize(3);
  refused(e, FJ_ERR_BAD_LENGTH, "shorter than the tag");
  e = good;
  e.ints[0] ^= 1;
  refused(e, FJ_ERR_ABI_MISMATCH, "magic");
  e = good;
  e.ints[1] = 2;
  refused(e, FJ_ERR_ABI_MISMATCH, "format");
  e = good;
  e.ints[3] = FJ_ABI_VERSION + 1;
  refused(e, FJ_ERR_ABI_MISMATCH, "abi");
  e = good;
  e.ints[6] = 4;
  refused(e, FJ_ERR_ABI_MISMATCH, "float data");
  e = good;
  e.cfg.controller_kind = FJ_CONTROLLER_DSC;
  refused(e, FJ_ERR_BAD_KIND, "another kind's config");
  e = good;
  e.ints[2] = FJ_CONTROLLER_AOF;
  refused(e, FJ_ERR_BAD_KIND, "another kind's tag");
  e = good;
  e.data[7] = kNan;
  refused(e, FJ_ERR_NOT_FINITE, "NaN");
  e = good;
  e.cfg.simulation_dt = 2e-3;
  refused(e, FJ_ERR_OUT_OF_RANGE, "another dt");
  e = good;
  e.ints[static_cast<size_t>(e.ints.size()) - 1] = int64_t{1} << 40;  // dwell: an int32
  refused(e, FJ_ERR_OUT_OF_RANGE, "an int32 out of range");
  e = good;
  e.cfg.plant_K = -1.0;
  refused(e, FJ_ERR_NON_POSITIVE, "an invalid config");
  {
    fj_ctrl* b = nullptr;
    char m[128];
    EXPECT_EQ(fj_ctrl_init_exported(placed->mem, sizeof(placed->mem), &good.cfg, sizeof(good.cfg), nullptr,
                                    good.data.size(), good.ints.data(), good.ints.size(), &b, m, sizeof(m)),
              FJ_ERR_NULL_POINTER);
    EXPECT_EQ(fj_ctrl_init_exported(placed->mem, 16, &good.cfg, sizeof(good.cfg), good.data.data(),
                                    good.data.size(), good.ints.data(), good.ints.size(), &b, m, sizeof(m)),
              FJ_ERR_BAD_LENGTH);
    EXPECT_EQ(fj_ctrl_init_exported(placed->mem + 8, sizeof(placed->mem) - 8, &good.cfg, sizeof(good.cfg),
                                    good.data.data(), good.data.size(), good.ints.data(), good.ints.size(), &b, m,
                                    sizeof(m)),
              FJ_ERR_OUT_OF_RANGE);
  }
  // A bool that is not 0 / 1 (the aof's schedule_).
  fj_config aof_cfg = base(FJ_CONTROLLER_AOF);
  fj_ctrl* c = nullptr;
  ASSERT_EQ(fj_ctrl_create(&aof_cfg, sizeof(aof_cfg), &c, err, sizeof(err)), FJ_OK) << err;
  Exported ea = export_of(c);
  // ints after the tag: the controller's long gap, then the aof's k_start, k_blend, k_grace, k_window, schedule
  ASSERT_GT(ea.ints.size(), 13u);
  ASSERT_EQ(ea.ints[8], 100);
  ASSERT_EQ(ea.ints[13], 0);  // schedule_ = false (no identified patterns)
  ea.ints[13] = 2;
  {
    fj_ctrl* b = nullptr;
    std::string msg;
    EXPECT_EQ(init_exported(placed.get(), ea, &b, &msg), FJ_ERR_OUT_OF_RANGE) << msg;
    EXPECT_EQ(b, nullptr);
  }
  // Export: the lengths must be fj_ctrl_export_size's.
  std::vector<double> d(good.data.size() + 1);
  std::vector<int64_t> i(good.ints.size());
  EXPECT_EQ(fj_ctrl_export(a, d.data(), d.size(), i.data(), i.size()), FJ_ERR_BAD_LENGTH);
  EXPECT_NE(std::string(fj_ctrl_last_error(a)).find("fj_ctrl_export_size"), std::string::npos);
  EXPECT_EQ(fj_ctrl_export(a, nullptr, good.data.size(), i.data(), i.size()), FJ_ERR_NULL_POINTER);
  size_t nd = 0;
  EXPECT_EQ(fj_ctrl_export_size(a, &nd, nullptr), FJ_ERR_NULL_POINTER);
  EXPECT_EQ(fj_ctrl_export_size(nullptr, &nd, &nd), FJ_ERR_NULL_POINTER);
  // A destroyed handle is refused; an exported controller is an ordinary one (configure, destroy).
  ASSERT_EQ(fj_ctrl_destroy(c), FJ_OK);
  std::vector<double> dd(good.data.size());
  std::vector<int64_t> ii(good.ints.size());
  size_t ni = 0;
  EXPECT_EQ(fj_ctrl_export_size(c, &nd, &ni), FJ_ERR_BAD_HANDLE);
  EXPECT_EQ(fj_ctrl_export(c, dd.data(), dd.size(), ii.data(), ii.size()), FJ_ERR_BAD_HANDLE);
  fj_ctrl* b = nullptr;
  std::string msg;
  ASSERT_EQ(init_exported(placed.get(), good, &b, &msg), FJ_OK) << msg;
  EXPECT_EQ(fj_ctrl_configure(b, &good.cfg, sizeof(good.cfg)), FJ_OK) << fj_ctrl_last_error(b);
  EXPECT_EQ(fj_ctrl_destroy(b), FJ_OK);
  EXPECT_EQ(fj_ctrl_export_size(b, &nd, &ni), FJ_ERR_BAD_HANDLE);
  fj_ctrl_destroy(a);
}

TEST(Export, InitExportedAllocatesNothing) {
  if (!flexjoint::testing::allocation_counting_available()) GTEST_SKIP() << "no allocation counting here";
  for (const Case& tc : cases()) {
    SCOPED_TRACE(tc.name);
    fj_ctrl* a = nullptr;
    char err[256] = {0};
    ASSERT_EQ(fj_ctrl_create(&tc.cfg, sizeof(tc.cfg), &a, err, sizeof(err)), FJ_OK) << err;
    const Exported e = export_of(a);
    auto placed = std::make_unique<Placed>();
    fj_ctrl* b = nullptr;
    size_t count = 0;
    int32_t s = 0;
    {
      flexjoint::testing::AllocationGuard guard;
      s = init_exported(placed.get(), e, &b);
      count = guard.count();
    }
    EXPECT_EQ(s, FJ_OK);
    EXPECT_EQ(count, 0u);
    {
      flexjoint::testing::AllocationGuard guard;
      size_t nd = 0, ni = 0;
      EXPECT_EQ(fj_ctrl_export_size(a, &nd, &ni), FJ_OK);
      count = guard.count();
    }
    EXPECT_EQ(count, 0u);
    fj_ctrl_destroy(b);
    fj_ctrl_destroy(a);
  }
}

// The sizes per kind (docs/export-c.md lists them; a change of a law's members shows here).
TEST(Export, SizesPerKind) {
  for (const Case& tc : cases()) {
    fj_ctrl* a = nullptr;
    char err[256] = {0};
    ASSERT_EQ(fj_ctrl_create(&tc.cfg, sizeof(tc.cfg), &a, err, sizeof(err)), FJ_OK) << err;
    size_t nd = 0, ni = 0;
    EXPECT_EQ(fj_ctrl_export_size(a, &nd, &ni), FJ_OK);
    std::printf("export size %-16s n_data %4zu  n_ints %3zu\n", tc.name, nd, ni);
    EXPECT_GT(nd, 1u);
    EXPECT_GE(ni, 9u);
    fj_ctrl_destroy(a);
  }
}
