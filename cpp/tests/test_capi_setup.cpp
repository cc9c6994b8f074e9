// The controller handle's configuration read (c_api_config.cpp, to_controller_setup: the rows of dt,
// plant.* and controller.* read in place from the caller's struct) against the simulator's (the whole
// fj_config copied, converted to a SimConfig, its dt, plant and controller taken): the same setup for
// every preset with every row of the table perturbed (doubles scaled, integers and enums changed,
// infinities kept), for the older ABI's struct size, and with controller.parameter_ranges given or
// refused. Compiled with c_api_config.cpp itself (its internal functions are not exported).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <vector>

#include "../src/c_api_internal.hpp"
#include "flexjoint/controller_config.hpp"
#include "flexjoint/sim_config.hpp"

namespace {

using flexjoint::ControllerSetup;
using flexjoint::Diagnostic;
using flexjoint::SimConfig;
using flexjoint::Status;

// The fj_config of a setup's dt, plant and controller over a default SimConfig: one comparable
// struct (generated_from_sim zeroes the padding) that names every row of the table.
fj_config as_config(const ControllerSetup& s) {
  SimConfig sc;
  sc.dt = s.dt;
  sc.plant = s.model;
  sc.controller = s.controller;
  return fjc::from_sim_config(sc);
}

struct Both {
  Status old_status, new_status;
  ControllerSetup old_setup, new_setup;
};

Both read_both(const fj_config* cfg, size_t size) {
  Both r{};
  Diagnostic d;
  fj_config full;
  EXPECT_EQ(fjc::read_config(cfg, size, &full, "test", &d), FJ_OK) << d.message;
  SimConfig sc;
  r.old_status = fjc::to_sim_config(full, &sc, &d);
  r.old_setup.dt = sc.dt;
  r.old_setup.model = sc.plant;
  r.old_setup.controller = sc.controller;
  EXPECT_EQ(fjc::check_config(cfg, size, "test", &d), FJ_OK) << d.message;
  r.new_status = fjc::to_controller_setup(cfg, size, &r.new_setup, &d);
  return r;
}

// Names the rows where two configurations differ.
std::string differing_rows(const fj_config& a, const fj_config& b) {
  std::string out;
  size_t n = 0;
  fj_key_count(&n);
  for (size_t i = 0; i < n; ++i) {
    fj_key_info k;
    fj_key_at(i, &k, sizeof k);
    if (k.member == nullptr) continue;
    if (std::memcmp(reinterpret_cast<const char*>(&a) + k.offset, reinterpret_cast<const char*>(&b) + k.offset,
                    k.size) != 0)
      out += std::string(k.path) + " ";
  }
  return out;
}

// Every row of the table changed: finite doubles scaled by (1 + 1e-3 (r + 1)) plus a small offset
// (NaN and infinities kept), int32 / enum / count values + 1, uint64 + 1; the RANGES row left as given.
void perturb(fj_config* c, int salt) {
  size_t n = 0;
  fj_key_count(&n);
  char* base = reinterpret_cast<char*>(c);
  for (size_t i = 0; i < n; ++i) {
    fj_key_info k;
    fj_key_at(i, &k, sizeof k);
    if (k.member == nullptr || k.type == FJ_KEY_RANGES) continue;
    const double f = 1.0 + 1e-3 * static_cast<double>(i + 1 + static_cast<size_t>(salt));
    switch (k.type) {
      case FJ_KEY_DOUBLE: case FJ_KEY_OPTIONAL: case FJ_KEY_LIST: case FJ_KEY_PAIRS: {
        double* v = reinterpret_cast<double*>(base + k.offset);
        for (size_t j = 0; j < k.size / sizeof(double); ++j)
          if (std::isfinite(v[j])) v[j] = v[j] * f + 1e-7 * static_cast<double>(j + 1);
        break;
      }
      case FJ_KEY_INT32: case FJ_KEY_ENUM: case FJ_KEY_COUNT: {
        int32_t v;
        std::memcpy(&v, base + k.offset, sizeof v);
        v += 1 + salt;
        std::memcpy(base + k.offset, &v, sizeof v);
        break;
      }
      case FJ_KEY_UINT64: {
        uint64_t v;
        std::memcpy(&v, base + k.offset, sizeof v);
        v += 1u + static_cast<uint64_t>(salt);
        std::memcpy(base + k.offset, &v, sizeof v);
        break;
      }
      case FJ_KEY_CHANGES: {  // doubles and a mask per change: every double
        fj_plant_change* ch = reinterpret_cast<fj_plant_change*>(base + k.offset);
        for (size_t j = 0; j < k.count; ++j) ch[j].K = ch[j].K * f + 1.0;
        break;
      }
      default: break;
    }
  }
}

void expect_same(const fj_config* cfg, size_t size, const char* what) {
  const Both r = read_both(cfg, size);
  ASSERT_EQ(r.old_status, r.new_status) << what;
  if (r.old_status != Status::ok) return;
  const fj_config a = as_config(r.old_setup), b = as_config(r.new_setup);
  EXPECT_EQ(std::memcmp(&a, &b, sizeof a), 0) << what << ": rows differ: " << differing_rows(a, b);
  EXPECT_EQ(std::memcmp(&r.old_setup.model, &r.new_setup.model, sizeof r.old_setup.model), 0) << what;
  EXPECT_EQ(r.old_setup.full_state_is_exact, r.new_setup.full_state_is_exact);
}

}  // namespace

TEST(CtrlSetup, EveryPresetWithEveryRowPerturbedReadsAsTheSimulatorReadsIt) {
  size_t n = 0;
  ASSERT_EQ(fj_preset_count(&n), FJ_OK);
  ASSERT_GT(n, 0u);
  for (size_t i = 0; i < n; ++i) {
    int32_t p = 0;
    ASSERT_EQ(fj_preset_at(i, &p, nullptr, nullptr), FJ_OK);
    fj_config c;
    ASSERT_EQ(fj_config_preset(&c, sizeof c, p), FJ_OK);
    expect_same(&c, sizeof c, "preset");
    for (int salt = 0; salt < 3; ++salt) {
      fj_config q = c;
      perturb(&q, salt);
      expect_same(&q, sizeof q, "perturbed preset");
    }
  }
}

TEST(CtrlSetup, ThePerturbationReachesEveryControllerRow) {
  // Not a vacuous comparison: the perturbed config's setup differs from the preset's in every row
  // whose path is simulation.dt, plant.* or controller.* (but parameter_ranges).
  fj_config c, q;
  ASSERT_EQ(fj_config_default(&c, sizeof c), FJ_OK);
  q = c;
  perturb(&q, 0);
  const Both a = read_both(&c, sizeof c), b = read_both(&q, sizeof q);
  const fj_config ca = as_config(a.new_setup), cb = as_config(b.new_setup);
  size_t n = 0, checked = 0;
  fj_key_count(&n);
  for (size_t i = 0; i < n; ++i) {
    fj_key_info k;
    fj_key_at(i, &k, sizeof k);
    if (k.member == nullptr || k.type == FJ_KEY_RANGES) continue;
    const std::string path = k.path;
    // plant.* keys of the simulated sensor and start, not of the model (SimConfig's x0 and measurement)
    const bool sensor = path == "plant.x0" || path == "plant.encoder_counts_per_rev" ||
                        path == "plant.measurement_noise_std" || path == "plant.noise_seed" ||
                        path == "plant.measurement_delay" || path == "plant.sensors";
    const bool ctrl = path == "simulation.dt" || (path.rfind("plant.", 0) == 0 && !sensor) ||
                      path.rfind("controller.", 0) == 0;
    const bool differs = std::memcmp(reinterpret_cast<const char*>(&ca) + k.offset,
                                     reinterpret_cast<const char*>(&cb) + k.offset, k.size) != 0;
    if (ctrl) {
      ++checked;
      // a row of infinities only (a default "none") cannot change under scaling
      const double* v = reinterpret_cast<const double*>(reinterpret_cast<const char*>(&c) + k.offset);
      bool all_inf = k.type != FJ_KEY_INT32 && k.type != FJ_KEY_ENUM && k.type != FJ_KEY_UINT64;
      for (size_t j = 0; all_inf && j < k.size / sizeof(double); ++j) all_inf = std::isinf(v[j]);
      if (!all_inf) EXPECT_TRUE(differs) << path << " is not read by the controller's setup";
    } else {
      EXPECT_FALSE(differs) << path << " is not a controller row but reached the setup";
    }
  }
  EXPECT_GT(checked, 40u);
}

TEST(CtrlSetup, AnOlderCallersStructTakesTheRestFromTheDefaults) {
  fj_config c;
  ASSERT_EQ(fj_config_preset(&c, sizeof c, FJ_PRESET_HARDWARE), FJ_OK);
  perturb(&c, 1);
  // the 8.0 struct's size: a known size smaller than the library's own
  size_t older = 0;
  for (size_t s = 8; s < sizeof c; s += 8)
    if (fjc::known_size(FJ_STRUCT_CONFIG, s, nullptr, nullptr, nullptr)) {
      older = s;
      break;
    }
  ASSERT_GT(older, 0u);
  c.struct_size = static_cast<uint32_t>(older);
  expect_same(&c, older, "8.0 size");
}

TEST(CtrlSetup, ParameterRangesMapAndRefuseAlike) {
  fj_config c;
  ASSERT_EQ(fj_config_default(&c, sizeof c), FJ_OK);
  const double r[4][2] = {{0.7, 1.3}, {0.7, 1.3}, {28.0, 52.0}, {3.5, 6.5}};
  std::memcpy(c.controller_parameter_ranges, r, sizeof r);
  expect_same(&c, sizeof c, "ranges");
  const Both ok = read_both(&c, sizeof c);
  EXPECT_TRUE(std::isfinite(ok.new_setup.controller.theta_min(0)));
  fj_config bad = c;
  bad.controller_theta_bounds[0][0] = 0.5;  // both given: refused by both paths
  const Both both = read_both(&bad, sizeof bad);
  EXPECT_EQ(both.new_status, Status::out_of_range);
  EXPECT_EQ(both.old_status, both.new_status);
  fj_config inverted = c;
  inverted.controller_parameter_ranges[2][0] = 60.0;  // lo > hi
  const Both inv = read_both(&inverted, sizeof inverted);
  EXPECT_NE(inv.new_status, Status::ok);
  EXPECT_EQ(inv.old_status, inv.new_status);
}
