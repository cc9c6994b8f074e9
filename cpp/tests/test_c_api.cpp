// The C API as a C caller sees it (only flexjoint.h is included).
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "alloc_counter.hpp"
#include "flexjoint/c/flexjoint.h"

namespace {

struct Handle {
  fj_sim* sim = nullptr;
  explicit Handle(const fj_config& cfg) {
    char err[256] = {0};
    const int32_t s = fj_sim_create(&cfg, sizeof(cfg), &sim, err, sizeof(err));
    EXPECT_EQ(s, FJ_OK) << err;
  }
  ~Handle() { fj_sim_destroy(sim); }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
};

fj_config defaults() {
  fj_config c;
  EXPECT_EQ(fj_config_default(&c, sizeof(c)), FJ_OK);
  return c;
}

struct RunBuffers {
  std::vector<double> t, x, u, y_ref, z_hat, z_true, theta;
  std::vector<int32_t> status, flags;
  std::vector<double> y_meas;
  fj_run_buffers b{};
  explicit RunBuffers(size_t n)
      : t(n), x(4 * n), u(n), y_ref(n), z_hat(4 * n), z_true(4 * n), theta(4 * n), status(n), flags(n),
        y_meas(n) {
    b = fj_run_buffers{t.data(),      t.size(),      x.data(),      x.size(),      u.data(),
                       u.size(),      y_ref.data(),  y_ref.size(),  z_hat.data(),  z_hat.size(),
                       z_true.data(), z_true.size(), theta.data(),  theta.size(),  status.data(),
                       status.size(), y_meas.data(), y_meas.size(), flags.data(),  flags.size(),
                       nullptr,       0,             nullptr,       0};  // 8.1: y_motor, tau
  }
};

std::string last_error(const fj_sim* sim) { return fj_sim_last_error(sim); }

}  // namespace

TEST(CApi, VersionAndAbi) {
  EXPECT_EQ(fj_abi_version(), FJ_ABI_VERSION);
  EXPECT_STREQ(fj_version(), "0.1.0");
  EXPECT_STREQ(fj_status_string(FJ_OK), "ok");
  EXPECT_STRNE(fj_status_string(FJ_ERR_NOT_HURWITZ), fj_status_string(FJ_ERR_TAU_BELOW_DT));
  EXPECT_STREQ(fj_status_string(12345), "unknown status code");
}

TEST(CApi, DefaultConfigIsThePaper) {
  const fj_config c = defaults();
  EXPECT_EQ(c.controller_kind, FJ_CONTROLLER_ADSC);
  EXPECT_DOUBLE_EQ(c.plant_K, 40.0);
  EXPECT_DOUBLE_EQ(c.plant_x0[0], 0.5);
  EXPECT_DOUBLE_EQ(c.controller_adaptation_gains[0], 950.0);
  EXPECT_EQ(c.reference_n_terms, 1);
}

TEST(CApi, NullPointersAndSizes) {
  fj_config c = defaults();
  fj_sim* sim = reinterpret_cast<fj_sim*>(0x1);
  char err[128];
  EXPECT_EQ(fj_sim_create(nullptr, sizeof(c), &sim, err, sizeof(err)), FJ_ERR_NULL_POINTER);
  EXPECT_EQ(sim, nullptr);
  EXPECT_EQ(fj_sim_create(&c, sizeof(c), nullptr, err, sizeof(err)), FJ_ERR_NULL_POINTER);
  EXPECT_EQ(fj_sim_create(&c, sizeof(c) - 8, &sim, err, sizeof(err)), FJ_ERR_ABI_MISMATCH);
  EXPECT_NE(std::string(err).find("cfg_size"), std::string::npos);
  EXPECT_EQ(fj_config_default(nullptr, sizeof(c)), FJ_ERR_NULL_POINTER);
  EXPECT_EQ(fj_sim_reset(nullptr), FJ_ERR_NULL_POINTER);
  EXPECT_EQ(fj_sim_step(nullptr, nullptr, 0), FJ_ERR_NULL_POINTER);
  EXPECT_EQ(fj_sim_destroy(nullptr), FJ_OK);
  Handle h(c);
  EXPECT_EQ(fj_sim_run(h.sim, 10, nullptr, sizeof(fj_run_buffers), nullptr), FJ_ERR_NULL_POINTER);
  fj_sample sample;
  EXPECT_EQ(fj_sim_step(h.sim, &sample, sizeof(sample) + 1), FJ_ERR_ABI_MISMATCH);
  EXPECT_EQ(fj_sim_set_plant_params(h.sim, nullptr, 4), FJ_ERR_NULL_POINTER);
  const double p3[3] = {1, 1, 40};
  EXPECT_EQ(fj_sim_set_plant_params(h.sim, p3, 3), FJ_ERR_BAD_LENGTH);
  EXPECT_NE(last_error(h.sim).find("4 values"), std::string::npos) << last_error(h.sim);
  double t = -1;
  ASSERT_EQ(fj_sim_time(h.sim, &t), FJ_OK);
  EXPECT_EQ(t, 0.0);  // nothing advanced
}

TEST(CApi, RunFillsBuffersAndMatchesStep) {
  fj_config c = defaults();
  for (int i = 0; i < 3; ++i) c.controller_filter_time_constants[i] = 0.005;
  Handle h(c);
  const size_t n = 2000;
  RunBuffers r(n);
  size_t n_valid = 0;
  ASSERT_EQ(fj_sim_run(h.sim, n, &r.b, sizeof(r.b), &n_valid), FJ_OK) << last_error(h.sim);
  EXPECT_EQ(n_valid, n);
  EXPECT_DOUBLE_EQ(r.t[0], 0.0);
  EXPECT_DOUBLE_EQ(r.t[n - 1], (n - 1) * 1e-3);
  EXPECT_DOUBLE_EQ(r.x[0], 0.5);
  EXPECT_DOUBLE_EQ(r.y_ref[1], std::sin(1e-3));
  for (size_t i = 0; i < n; ++i) {
    ASSERT_EQ(r.status[i], FJ_OK);
    ASSERT_TRUE(std::isfinite(r.u[i]));
  }
  // The same samples one step at a time.
  ASSERT_EQ(fj_sim_reset(h.sim), FJ_OK);
  fj_sample s;
  for (size_t i = 0; i < n; ++i) {
    ASSERT_EQ(fj_sim_step(h.sim, &s, sizeof(s)), FJ_OK);
    ASSERT_EQ(s.u, r.u[i]) << i;
    ASSERT_EQ(s.x[1], r.x[4 * i + 1]) << i;
    ASSERT_EQ(s.theta_hat[3], r.theta[4 * i + 3]) << i;
  }
}

TEST(CApi, RunResetRunIsBitIdentical) {
  fj_config c = defaults();
  for (int i = 0; i < 3; ++i) c.controller_filter_time_constants[i] = 0.005;
  Handle h(c);
  RunBuffers a(5000), b(5000);
  size_t n = 0;
  ASSERT_EQ(fj_sim_run(h.sim, 5000, &a.b, sizeof(a.b), &n), FJ_OK);
  ASSERT_EQ(fj_sim_reset(h.sim), FJ_OK);
  ASSERT_EQ(fj_sim_run(h.sim, 5000, &b.b, sizeof(b.b), &n), FJ_OK);
  EXPECT_EQ(std::memcmp(a.x.data(), b.x.data(), a.x.size() * sizeof(double)), 0);
  EXPECT_EQ(std::memcmp(a.u.data(), b.u.data(), a.u.size() * sizeof(double)), 0);
  EXPECT_EQ(std::memcmp(a.theta.data(), b.theta.data(), a.theta.size() * sizeof(double)), 0);
}

TEST(CApi, ShortBufferIsRejectedBeforeAnyStep) {
  Handle h(defaults());
  RunBuffers r(100);
  r.b.x_len = 4 * 99;
  size_t n = 77;
  EXPECT_EQ(fj_sim_run(h.sim, 100, &r.b, sizeof(r.b), &n), FJ_ERR_BAD_LENGTH);
  EXPECT_EQ(n, 0u);
  EXPECT_NE(last_error(h.sim).find("buffer x"), std::string::npos) << last_error(h.sim);
  r.b.x_len = 400;
  r.b.u = nullptr;  // NULL with a non-zero length
  EXPECT_EQ(fj_sim_run(h.sim, 100, &r.b, sizeof(r.b), &n), FJ_ERR_NULL_POINTER);
  double t = -1;
  fj_sim_time(h.sim, &t);
  EXPECT_EQ(t, 0.0);
  r.b.u_len = 0;  // skipped signal is fine
  EXPECT_EQ(fj_sim_run(h.sim, 100, &r.b, sizeof(r.b), &n), FJ_OK);
  EXPECT_EQ(n, 100u);
}

TEST(CApi, InvalidConfigurationNamesTheFieldAndChangesNothing) {
  fj_config base = defaults();
  Handle h(base);
  RunBuffers warm(50);
  size_t n = 0;
  ASSERT_EQ(fj_sim_run(h.sim, 50, &warm.b, sizeof(warm.b), &n), FJ_OK);
  struct Case {
    const char* field;
    void (*mutate)(fj_config&);
    int32_t expected;
  };
  const Case cases[] = {
      {"simulation.dt", [](fj_config& c) { c.simulation_dt = -1e-3; }, FJ_ERR_NON_POSITIVE},
      {"simulation.dt", [](fj_config& c) { c.simulation_dt = std::numeric_limits<double>::quiet_NaN(); }, FJ_ERR_NOT_FINITE},
      {"plant.I", [](fj_config& c) { c.plant_I = 0.0; }, FJ_ERR_NON_POSITIVE},
      {"plant.J", [](fj_config& c) { c.plant_J = std::numeric_limits<double>::infinity(); }, FJ_ERR_NOT_FINITE},
      {"plant.K", [](fj_config& c) { c.plant_K = -40.0; }, FJ_ERR_NON_POSITIVE},
      {"observer_gains", [](fj_config& c) { c.controller_observer_gains[3] = 1e4; }, FJ_ERR_NOT_HURWITZ},
      {"filter_time_constants[1]", [](fj_config& c) { c.controller_filter_time_constants[1] = 5e-4; },
       FJ_ERR_TAU_BELOW_DT},
      {"surface_gains[3]", [](fj_config& c) { c.controller_surface_gains[3] = -4.0; }, FJ_ERR_NEGATIVE},
      {"adaptation_gains[0]", [](fj_config& c) { c.controller_adaptation_gains[0] = -1.0; }, FJ_ERR_NEGATIVE},
      {"leakage", [](fj_config& c) { c.controller_leakage = std::numeric_limits<double>::quiet_NaN(); }, FJ_ERR_NOT_FINITE},
      {"controller.kind", [](fj_config& c) { c.controller_kind = 42; }, FJ_ERR_BAD_KIND},
      {"plant_change", [](fj_config& c) { c.plant_change_count = 17; }, FJ_ERR_OUT_OF_RANGE},
      {"divergence_bound", [](fj_config& c) { c.simulation_divergence_bound = 0.0; }, FJ_ERR_NON_POSITIVE},
  };
  fj_config before;
  ASSERT_EQ(fj_sim_get_config(h.sim, &before, sizeof(before)), FJ_OK);
  for (const Case& c : cases) {
    fj_config bad = base;
    c.mutate(bad);
    EXPECT_EQ(fj_sim_configure(h.sim, &bad, sizeof(bad)), c.expected) << c.field;
    EXPECT_NE(last_error(h.sim).find(c.field), std::string::npos) << c.field << ": " << last_error(h.sim);
    fj_config after;
    ASSERT_EQ(fj_sim_get_config(h.sim, &after, sizeof(after)), FJ_OK);
    EXPECT_EQ(std::memcmp(&before, &after, sizeof(before)), 0) << c.field;
    double t = 0;
    fj_sim_time(h.sim, &t);
    EXPECT_NEAR(t, 0.05, 1e-15) << c.field;
    // create with the same config fails with the same code and message
    fj_sim* other = nullptr;
    char err[256] = {0};
    EXPECT_EQ(fj_sim_create(&bad, sizeof(bad), &other, err, sizeof(err)), c.expected);
    EXPECT_EQ(other, nullptr);
    EXPECT_NE(std::string(err).find(c.field), std::string::npos) << err;
  }
  // The run continues exactly as if nothing had happened.
  RunBuffers rest(50);
  ASSERT_EQ(fj_sim_run(h.sim, 50, &rest.b, sizeof(rest.b), &n), FJ_OK);
  Handle ref(base);
  RunBuffers all(100);
  ASSERT_EQ(fj_sim_run(ref.sim, 100, &all.b, sizeof(all.b), &n), FJ_OK);
  EXPECT_EQ(rest.u[49], all.u[99]);
}

TEST(CApi, InvalidRuntimeChangesAreRejected) {
  Handle h(defaults());
  const double bad[4] = {1.0, 1.0, std::numeric_limits<double>::quiet_NaN(), 5.0};
  EXPECT_EQ(fj_sim_set_plant_params(h.sim, bad, 4), FJ_ERR_NOT_FINITE);
  EXPECT_NE(last_error(h.sim).find("plant.K"), std::string::npos);
  fj_config c = defaults();
  c.controller_filter_time_constants[0] = 1e-5;
  EXPECT_EQ(fj_sim_set_controller(h.sim, &c, sizeof(c)), FJ_ERR_TAU_BELOW_DT);
  EXPECT_EQ(fj_sim_set_controller(h.sim, &c, sizeof(c) - 1), FJ_ERR_ABI_MISMATCH);
  fj_config now;
  fj_sim_get_config(h.sim, &now, sizeof(now));
  EXPECT_DOUBLE_EQ(now.controller_filter_time_constants[0], 0.2);
  EXPECT_DOUBLE_EQ(now.plant_K, 40.0);
}

TEST(CApi, DivergenceStopsTheRunWithNanTail) {
  fj_config c = defaults();
  c.controller_kind = FJ_CONTROLLER_OPEN_LOOP;
  c.controller_open_loop_input_amplitudes[0] = 200.0;
  c.controller_open_loop_input_frequencies[0] = 0.0;
  c.controller_open_loop_input_phases[0] = M_PI / 2;
  c.simulation_divergence_bound = 50.0;
  Handle h(c);
  RunBuffers r(3000);
  size_t n_valid = 0;
  EXPECT_EQ(fj_sim_run(h.sim, 3000, &r.b, sizeof(r.b), &n_valid), FJ_DIVERGED);
  ASSERT_GT(n_valid, 0u);
  ASSERT_LT(n_valid, 3000u);
  for (size_t i = 0; i < n_valid; ++i) ASSERT_TRUE(std::isfinite(r.x[4 * i + 3])) << i;
  for (size_t i = n_valid; i < 3000; ++i) {
    ASSERT_TRUE(std::isnan(r.u[i]));
    ASSERT_EQ(r.status[i], FJ_DIVERGED);
  }
  double at = 0;
  fj_sim_stopped_at(h.sim, &at);
  EXPECT_DOUBLE_EQ(at, r.t[n_valid]);
  EXPECT_NE(last_error(h.sim).find("divergence_bound"), std::string::npos) << last_error(h.sim);
  EXPECT_EQ(fj_sim_step(h.sim, nullptr, 0), FJ_ERR_STOPPED);
  EXPECT_EQ(fj_sim_run(h.sim, 10, &r.b, sizeof(r.b), &n_valid), FJ_ERR_STOPPED);
  ASSERT_EQ(fj_sim_reset(h.sim), FJ_OK);
  EXPECT_EQ(fj_sim_step(h.sim, nullptr, 0), FJ_OK);
}

TEST(CApi, RunDoesNotAllocate) {
  if (!flexjoint::testing::allocation_counting_available()) GTEST_SKIP() << "no allocation counting under sanitizers";
  Handle h(defaults());
  RunBuffers r(100000);
  size_t n = 0;
  std::size_t count = 0;
  {
    flexjoint::testing::AllocationGuard guard;
    fj_sim_run(h.sim, 100000, &r.b, sizeof(r.b), &n);
    fj_sim_reset(h.sim);
    fj_sample s;
    for (int i = 0; i < 1000; ++i) fj_sim_step(h.sim, &s, sizeof(s));
    count = guard.count();
  }
  EXPECT_EQ(count, 0u);
  EXPECT_GT(n, 0u);
}

// ---- the plant alone (fj_plant_*) ---------------------------------------------------------------------
TEST(PlantApi, HandleTableLengthsNonFiniteAndNoAllocation) {
  fj_config cfg;
  ASSERT_EQ(fj_config_default(&cfg, sizeof cfg), FJ_OK);
  cfg.plant_motor_coulomb_friction = 0.2;
  cfg.plant_torque_lag = 0.002;
  cfg.plant_measurement_delay = 3;
  cfg.plant_sensors = FJ_PLANT_SENSORS_BOTH;
  fj_plant* p = nullptr;
  char err[256] = "";
  ASSERT_EQ(fj_plant_create(&cfg, sizeof cfg, &p, err, sizeof err), FJ_OK) << err;
  std::vector<double> u(500, 1.0), x(4 * 500), y(500), ym(500);
  {
    flexjoint::testing::AllocationGuard guard;
    ASSERT_EQ(fj_plant_run(p, 500, u.data(), u.size(), x.data(), x.size(), y.data(), y.size(), ym.data(), ym.size()),
              FJ_OK);
    ASSERT_EQ(fj_plant_reset(p, nullptr, 0), FJ_OK);
    if (flexjoint::testing::allocation_counting_available()) {
      EXPECT_EQ(guard.count(), 0u);
    }
  }
  for (double v : ym) EXPECT_TRUE(std::isfinite(v));
  // lengths: nothing written
  std::vector<double> x_short(4 * 500 - 1, -7.0);
  EXPECT_EQ(fj_plant_run(p, 500, u.data(), u.size(), x_short.data(), x_short.size(), nullptr, 0, nullptr, 0),
            FJ_ERR_BAD_LENGTH);
  EXPECT_NE(std::string(fj_plant_last_error(p)).find("x holds 1999 values"), std::string::npos);
  EXPECT_EQ(x_short[0], -7.0);
  EXPECT_EQ(fj_plant_run(p, 500, u.data(), 499, nullptr, 0, nullptr, 0, nullptr, 0), FJ_ERR_BAD_LENGTH);
  EXPECT_EQ(fj_plant_run(p, 1, nullptr, 0, nullptr, 0, nullptr, 0, nullptr, 0), FJ_ERR_NULL_POINTER);
  u[10] = std::numeric_limits<double>::infinity();
  double before[5], after[5];
  ASSERT_EQ(fj_plant_state(p, before, 5, nullptr), FJ_OK);
  EXPECT_EQ(fj_plant_run(p, 500, u.data(), u.size(), x.data(), x.size(), nullptr, 0, nullptr, 0), FJ_ERR_NOT_FINITE);
  ASSERT_EQ(fj_plant_state(p, after, 5, nullptr), FJ_OK);
  for (int i = 0; i < 5; ++i) EXPECT_EQ(before[i], after[i]);
  EXPECT_EQ(fj_plant_reset(p, before, 3), FJ_ERR_BAD_LENGTH);
  // destroy twice: the second is refused, every later call too
  EXPECT_EQ(fj_plant_destroy(p), FJ_OK);
  EXPECT_EQ(fj_plant_destroy(p), FJ_ERR_BAD_HANDLE);
  EXPECT_EQ(fj_plant_reset(p, nullptr, 0), FJ_ERR_BAD_HANDLE);
  EXPECT_EQ(fj_plant_destroy(nullptr), FJ_OK);
  // a bad key: a message, no handle
  cfg.plant_transmission_damping = -1.0;
  EXPECT_EQ(fj_plant_create(&cfg, sizeof cfg, &p, err, sizeof err), FJ_ERR_NEGATIVE);
  EXPECT_EQ(p, nullptr);
  EXPECT_NE(std::string(err).find("plant.transmission_damping must be >= 0"), std::string::npos) << err;
}
