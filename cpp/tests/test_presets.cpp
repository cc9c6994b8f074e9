// The presets of the C API (fj_config_preset, fj_preset_count / at / find; presets.def, generated
// from the TOML files of python/flexjoint/configs): the table, that every preset configures an fj_ctrl (heap and
// placed) and an fj_sim that run, that FJ_PRESET_DEFAULT is fj_config_default, that the hardware
// preset's parameter ranges reach the controllers as the theta box of fj_theta_box, that a bad preset
// or size is refused without writing, and that an older (ABI 8.0) caller's struct gets the preset's
// prefix as fj_config_default gives it. That each preset equals its TOML key by key and runs the same
// closed loop bit for bit: python/tests/test_presets.py.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "flexjoint/c/flexjoint.h"

namespace {

size_t preset_count() {
  size_t n = 0;
  EXPECT_EQ(fj_preset_count(&n), FJ_OK);
  return n;
}

fj_config preset(int32_t p) {
  fj_config c;
  EXPECT_EQ(fj_config_preset(&c, sizeof c, p), FJ_OK) << p;
  return c;
}

TEST(Presets, TableNamesEveryShippedConfiguration) {
  const size_t n = preset_count();
  ASSERT_EQ(n, 4u);
  const char* const expected[] = {"default", "hardware", "lqg", "recommended"};
  const int32_t ids[] = {FJ_PRESET_DEFAULT, FJ_PRESET_HARDWARE, FJ_PRESET_LQG, FJ_PRESET_RECOMMENDED};
  for (size_t i = 0; i < n; ++i) {
    int32_t value = -1;
    const char* name = nullptr;
    const char* doc = nullptr;
    ASSERT_EQ(fj_preset_at(i, &value, &name, &doc), FJ_OK);
    EXPECT_EQ(value, static_cast<int32_t>(i));
    EXPECT_EQ(value, ids[i]);
    EXPECT_STREQ(name, expected[i]);
    ASSERT_NE(doc, nullptr);
    EXPECT_GT(std::strlen(doc), 20u);
    int32_t found = -1;
    EXPECT_EQ(fj_preset_find(name, &found), FJ_OK);
    EXPECT_EQ(found, value);
    EXPECT_EQ(fj_preset_at(i, nullptr, nullptr, nullptr), FJ_OK);
  }
  // the doc line says which host-only keys of the file the preset does not hold
  const char* doc = nullptr;
  ASSERT_EQ(fj_preset_at(FJ_PRESET_HARDWARE, nullptr, nullptr, &doc), FJ_OK);
  EXPECT_NE(std::string(doc).find("hardware.toml"), std::string::npos);
  EXPECT_NE(std::string(doc).find("simulation.duration"), std::string::npos);
  EXPECT_EQ(fj_preset_at(n, nullptr, nullptr, nullptr), FJ_ERR_OUT_OF_RANGE);
  int32_t found = 7;
  EXPECT_EQ(fj_preset_find("paper", &found), FJ_ERR_BAD_KIND);
  EXPECT_EQ(found, 7);
  EXPECT_EQ(fj_preset_find(nullptr, &found), FJ_ERR_NULL_POINTER);
  EXPECT_EQ(fj_preset_find("hardware", nullptr), FJ_ERR_NULL_POINTER);
  EXPECT_EQ(fj_preset_count(nullptr), FJ_ERR_NULL_POINTER);
}

TEST(Presets, DefaultIsConfigDefault) {
  fj_config d, p;
  std::memset(&d, 0x5a, sizeof d);
  std::memset(&p, 0xa5, sizeof p);
  ASSERT_EQ(fj_config_default(&d, sizeof d), FJ_OK);
  ASSERT_EQ(fj_config_preset(&p, sizeof p, FJ_PRESET_DEFAULT), FJ_OK);
  EXPECT_EQ(std::memcmp(&d, &p, sizeof d), 0);
  for (int32_t i = 1; i < static_cast<int32_t>(preset_count()); ++i) {
    const fj_config c = preset(i);
    EXPECT_NE(std::memcmp(&d, &c, sizeof d), 0) << i;
    EXPECT_EQ(c.abi_version, static_cast<uint32_t>(FJ_ABI_VERSION));
    EXPECT_EQ(c.struct_size, sizeof c);
  }
}

TEST(Presets, HardwareIsTheAofControllerWithItsThetaBox) {
  const fj_config c = preset(FJ_PRESET_HARDWARE);
  EXPECT_EQ(c.controller_kind, FJ_CONTROLLER_AOF);
  EXPECT_EQ(c.controller_torque_limit, 20.0);
  EXPECT_EQ(c.controller_aof_bandwidth, 5.0);
  EXPECT_EQ(c.controller_aof_identified_observer_bandwidth, 11.25);
  EXPECT_EQ(c.controller_theta0[1], 0.0625);
  EXPECT_EQ(c.plant_encoder_counts_per_rev, 65536);
  EXPECT_EQ(c.plant_noise_seed, 1u);
  EXPECT_EQ(c.reference_transition_time, 0.3);
  // parameter_ranges is held as ranges; fj_ctrl and fj_sim map it to the box of fj_theta_box
  const double ranges[8] = {0.65, 1.35, 0.65, 1.35, 26.0, 54.0, 3.25, 6.75};
  for (int i = 0; i < 4; ++i) {
    EXPECT_EQ(c.controller_parameter_ranges[i][0], ranges[2 * i]) << i;
    EXPECT_EQ(c.controller_parameter_ranges[i][1], ranges[2 * i + 1]) << i;
    EXPECT_TRUE(std::isinf(c.controller_theta_bounds[i][0]) && std::isinf(c.controller_theta_bounds[i][1]));
  }
  double box[8];
  ASSERT_EQ(fj_theta_box(ranges, 8, box, 8), FJ_OK);
  fj_ctrl* ctrl = nullptr;
  char err[256] = "";
  ASSERT_EQ(fj_ctrl_create(&c, sizeof c, &ctrl, err, sizeof err), FJ_OK) << err;
  fj_config back;
  ASSERT_EQ(fj_config_default(&back, sizeof back), FJ_OK);
  ASSERT_EQ(fj_ctrl_get_config(ctrl, &back, sizeof back), FJ_OK);
  for (int i = 0; i < 4; ++i) {
    EXPECT_EQ(back.controller_theta_bounds[i][0], box[2 * i]) << i;
    EXPECT_EQ(back.controller_theta_bounds[i][1], box[2 * i + 1]) << i;
  }
  EXPECT_EQ(back.controller_kind, FJ_CONTROLLER_AOF);
  EXPECT_EQ(fj_ctrl_destroy(ctrl), FJ_OK);
}

// One y_d = sin t sample's derivatives 0..4.
void sine_reference(double t, double* yd) {
  yd[0] = std::sin(t);
  yd[1] = std::cos(t);
  yd[2] = -std::sin(t);
  yd[3] = -std::cos(t);
  yd[4] = std::sin(t);
}

TEST(Presets, EveryPresetConfiguresAControllerAndASimulationThatRun) {
  struct alignas(FJ_CTRL_STORAGE_ALIGN) Storage {
    unsigned char bytes[FJ_CTRL_STORAGE_BYTES];
  };
  static Storage storage;
  for (int32_t p = 0; p < static_cast<int32_t>(preset_count()); ++p) {
    const fj_config c = preset(p);
    char err[256] = "";
    // the controller alone, heap and placed, against the reading y = y_d
    fj_ctrl* heap = nullptr;
    ASSERT_EQ(fj_ctrl_create(&c, sizeof c, &heap, err, sizeof err), FJ_OK) << p << ": " << err;
    fj_ctrl* placed = nullptr;
    ASSERT_EQ(fj_ctrl_init(storage.bytes, sizeof storage.bytes, &c, sizeof c, &placed, err, sizeof err), FJ_OK)
        << p << ": " << err;
    for (int k = 0; k < 200; ++k) {
      fj_ctrl_input in{};
      sine_reference(k * c.simulation_dt, in.y_ref);
      in.y = in.y_ref[0];
      for (int i = 0; i < 4; ++i) in.x[i] = 0.0;
      fj_ctrl_output a, b;
      ASSERT_EQ(fj_ctrl_step(heap, &in, sizeof in, &a, sizeof a), FJ_OK) << p << " sample " << k;
      ASSERT_EQ(fj_ctrl_step(placed, &in, sizeof in, &b, sizeof b), FJ_OK) << p << " sample " << k;
      ASSERT_TRUE(std::isfinite(a.u));
      ASSERT_EQ(std::memcmp(&a.u, &b.u, sizeof a.u), 0) << "heap and placed differ at " << k;
    }
    EXPECT_EQ(fj_ctrl_destroy(heap), FJ_OK);
    EXPECT_EQ(fj_ctrl_destroy(placed), FJ_OK);
    // the closed loop: the scenario of the file (plant, sensor, reference) under its controller
    fj_sim* sim = nullptr;
    ASSERT_EQ(fj_sim_create(&c, sizeof c, &sim, err, sizeof err), FJ_OK) << p << ": " << err;
    const size_t n = 2000;  // 2 s
    std::vector<double> u(n), x(4 * n);
    fj_run_buffers buf;
    std::memset(&buf, 0, sizeof buf);
    buf.u = u.data();
    buf.u_len = n;
    buf.x = x.data();
    buf.x_len = 4 * n;
    size_t valid = 0;
    const int32_t st = fj_sim_run(sim, n, &buf, sizeof buf, &valid);
    EXPECT_EQ(fj_sim_destroy(sim), FJ_OK);
    if (p == FJ_PRESET_DEFAULT) {
      // the paper's scenario as printed (theta_hat(0) = 0, no torque limit) leaves the divergence bound at
      // t = 0.704 s: the preset runs exactly what fj_config_default runs
      fj_config d;
      ASSERT_EQ(fj_config_default(&d, sizeof d), FJ_OK);
      ASSERT_EQ(fj_sim_create(&d, sizeof d, &sim, err, sizeof err), FJ_OK) << err;
      std::vector<double> u2(n), x2(4 * n);
      buf.u = u2.data();
      buf.x = x2.data();
      size_t valid2 = 0;
      EXPECT_EQ(fj_sim_run(sim, n, &buf, sizeof buf, &valid2), st);
      EXPECT_EQ(valid2, valid);
      EXPECT_EQ(std::memcmp(u.data(), u2.data(), n * sizeof(double)), 0);
      EXPECT_EQ(fj_sim_destroy(sim), FJ_OK);
      continue;
    }
    ASSERT_EQ(st, FJ_OK) << p;
    EXPECT_EQ(valid, n);
    for (size_t k = 0; k < n; ++k) ASSERT_TRUE(std::isfinite(u[k]) && std::isfinite(x[4 * k])) << p << " " << k;
  }
}

TEST(Presets, BadPresetOrSizeIsRefusedAndNothingWritten) {
  fj_config c;
  std::memset(&c, 0xa5, sizeof c);
  fj_config before;
  std::memcpy(&before, &c, sizeof c);
  const int32_t bad[] = {-1, static_cast<int32_t>(preset_count()), 1000, INT32_MIN, INT32_MAX};
  for (int32_t p : bad) {
    EXPECT_EQ(fj_config_preset(&c, sizeof c, p), FJ_ERR_BAD_KIND) << p;
    EXPECT_EQ(std::memcmp(&c, &before, sizeof c), 0) << p;
  }
  EXPECT_EQ(fj_config_preset(nullptr, sizeof c, FJ_PRESET_HARDWARE), FJ_ERR_NULL_POINTER);
  EXPECT_EQ(fj_config_preset(&c, sizeof c - 8, FJ_PRESET_HARDWARE), FJ_ERR_ABI_MISMATCH);
  EXPECT_EQ(fj_config_preset(&c, 0, FJ_PRESET_HARDWARE), FJ_ERR_ABI_MISMATCH);
  EXPECT_EQ(std::memcmp(&c, &before, sizeof c), 0);
}

TEST(Presets, AnOlderCallersStructGetsThePrefixAsFromConfigDefault) {
  size_t old_size = 0;
  ASSERT_EQ(fj_struct_size(FJ_STRUCT_CONFIG, 0, &old_size), FJ_OK);  // an ABI 8.0 caller's sizeof(fj_config)
  ASSERT_LT(old_size, sizeof(fj_config));
  for (int32_t p = 0; p < static_cast<int32_t>(preset_count()); ++p) {
    const fj_config full = preset(p);
    // the caller's struct is old_size bytes; what lies beyond it must not be written
    std::vector<unsigned char> mem(sizeof(fj_config), 0xa5);
    fj_config* old = reinterpret_cast<fj_config*>(mem.data());
    ASSERT_EQ(fj_config_preset(old, old_size, p), FJ_OK) << p;
    for (size_t i = old_size; i < mem.size(); ++i) ASSERT_EQ(mem[i], 0xa5) << p << ": byte " << i << " written";
    EXPECT_EQ(old->struct_size, old_size);
    EXPECT_EQ(std::memcmp(mem.data() + 8, reinterpret_cast<const unsigned char*>(&full) + 8, old_size - 8), 0) << p;
    // as fj_config_default does it: the header says old_size, the rest of the prefix is the preset's
    std::vector<unsigned char> dmem(sizeof(fj_config), 0xa5);
    ASSERT_EQ(fj_config_default(reinterpret_cast<fj_config*>(dmem.data()), old_size), FJ_OK);
    EXPECT_EQ(std::memcmp(dmem.data(), mem.data(), 8), 0) << "header";
    // the library reads the old struct as the preset: the same controller configuration as the full one
    char err[256] = "";
    fj_ctrl* a = nullptr;
    fj_ctrl* b = nullptr;
    ASSERT_EQ(fj_ctrl_create(old, old_size, &a, err, sizeof err), FJ_OK) << p << ": " << err;
    ASSERT_EQ(fj_ctrl_create(&full, sizeof full, &b, err, sizeof err), FJ_OK) << p << ": " << err;
    fj_config ca, cb;
    ASSERT_EQ(fj_config_default(&ca, sizeof ca), FJ_OK);
    ASSERT_EQ(fj_config_default(&cb, sizeof cb), FJ_OK);
    ASSERT_EQ(fj_ctrl_get_config(a, &ca, sizeof ca), FJ_OK);
    ASSERT_EQ(fj_ctrl_get_config(b, &cb, sizeof cb), FJ_OK);
    EXPECT_EQ(std::memcmp(&ca, &cb, sizeof ca), 0) << p;
    EXPECT_EQ(fj_ctrl_destroy(a), FJ_OK);
    EXPECT_EQ(fj_ctrl_destroy(b), FJ_OK);
  }
}

}  // namespace
