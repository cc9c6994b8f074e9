// The key table as the C API exposes it: every key settable and gettable by path, every key
// carried by the generated conversions to the C++ core and back (one key changes one key), the
// defaults the C++ member initializers give, the key-value access's statuses, the header and size
// checks of fj_config, the known sizes of each minor, the output tables and the status / flag lists.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <set>
#include <string>
#include <vector>

#include "../src/c_api_internal.hpp"  // minor_sizes: the size rule, on a synthetic struct
#include "flexjoint/c/flexjoint.h"
#include "flexjoint/closed_loop.hpp"

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

fj_config defaults() {
  fj_config c;
  EXPECT_EQ(fj_config_default(&c, sizeof c), FJ_OK);
  return c;
}

std::vector<fj_key_info> keys() {
  size_t n = 0;
  EXPECT_EQ(fj_key_count(&n), FJ_OK);
  std::vector<fj_key_info> out(n);
  for (size_t i = 0; i < n; ++i) EXPECT_EQ(fj_key_at(i, &out[i], sizeof out[i]), FJ_OK);
  return out;
}

const unsigned char* bytes(const fj_config& c, size_t offset) { return reinterpret_cast<const unsigned char*>(&c) + offset; }

// The first key whose members differ in a and b, but `except` (its count too) and `also`.
std::string others_differ(const fj_config& a, const fj_config& b, const fj_key_info& except, const char* also = "") {
  for (const fj_key_info& k : keys()) {
    if (k.offset == SIZE_MAX || std::strcmp(k.path, except.path) == 0 || std::strcmp(k.path, also) == 0) continue;
    if (except.count_offset != SIZE_MAX && k.offset == except.count_offset) continue;  // a list's count
    if (std::memcmp(bytes(a, k.offset), bytes(b, k.offset), k.size) != 0) return k.path;
  }
  return "";
}

// A valid value of key k different from its default, written into c (the key alone changes).
void perturb(const fj_key_info& k, fj_config* c) {
  const std::string p = k.path;
  const size_t sz = sizeof *c;
  switch (k.type) {
    case FJ_KEY_DOUBLE: {
      std::vector<double> v(k.count);
      size_t n = 0;
      ASSERT_EQ(fj_config_get_doubles(c, sz, k.path, v.data(), v.size(), &n), FJ_OK) << p;
      for (double& x : v) x = x * 1.01 + (p == "simulation.dt" ? 1e-5 : 0.003);
      ASSERT_EQ(fj_config_set_doubles(c, sz, k.path, v.data(), v.size()), FJ_OK) << p;
      return;
    }
    case FJ_KEY_OPTIONAL: ASSERT_EQ(fj_config_set_double(c, sz, k.path, 25.0), FJ_OK) << p; return;
    case FJ_KEY_INT32: {
      int64_t v = 0;
      ASSERT_EQ(fj_config_get_int(c, sz, k.path, &v), FJ_OK) << p;
      ASSERT_EQ(fj_config_set_int(c, sz, k.path, p == "plant.measurement_delay" ? 1 : v + 1), FJ_OK) << p;
      return;
    }
    case FJ_KEY_UINT64: ASSERT_EQ(fj_config_set_uint64(c, sz, k.path, UINT64_MAX - 3), FJ_OK) << p; return;
    case FJ_KEY_ENUM:
      // (plant.sensors: "both", which every controller kind accepts; "motor" only some)
      ASSERT_EQ(fj_config_set_string(c, sz, k.path,
                                     p == "controller.kind" ? "dsc" : p == "plant.sensors" ? "both" : k.choices[1]),
                FJ_OK)
          << p;
      return;
    case FJ_KEY_COUNT: return;  // set with its lists
    case FJ_KEY_LIST: {
      const double v[2] = {0.25, p.find("frequencies") != std::string::npos ? 3.0 : 0.5};
      ASSERT_EQ(fj_config_set_doubles(c, sz, k.path, v, 2), FJ_OK) << p;
      return;
    }
    case FJ_KEY_PAIRS: {
      const double v[8] = {-1, 4, -1, 1, -1, 8, 0.01, 1};  // theta0 = 0 inside, theta4 > 0 (theta0[3] checked)
      ASSERT_EQ(fj_config_set_doubles(c, sz, k.path, v, 8), FJ_OK) << p;
      ASSERT_EQ(fj_config_set_double(c, sz, "controller.theta0[3]", 0.5), FJ_OK);
      return;
    }
    case FJ_KEY_RANGES: {
      const double v[8] = {0.5, 2, 0.5, 2, 30, 50, 2, 8};
      ASSERT_EQ(fj_config_set_doubles(c, sz, k.path, v, 8), FJ_OK) << p;
      const double theta0[4] = {2.0, 0.125, 5.0, 0.025};  // inside the box
      ASSERT_EQ(fj_config_set_doubles(c, sz, "controller.theta0", theta0, 4), FJ_OK);
      return;
    }
    case FJ_KEY_CHANGES:
      ASSERT_EQ(fj_config_set_double(c, sz, "plant_change[0].t", 0.5), FJ_OK);
      ASSERT_EQ(fj_config_set_double(c, sz, "plant_change[0].Mgl", 7.5), FJ_OK);
      return;
    default: FAIL() << p << ": type " << k.type;
  }
}

}  // namespace

TEST(ConfigKeys, TableIsWellFormed) {
  const std::vector<fj_key_info> all = keys();
  ASSERT_GT(all.size(), 50u);
  std::set<std::string> paths, members;
  size_t end = offsetof(fj_config, struct_size) + sizeof(uint32_t);
  for (const fj_key_info& k : all) {
    EXPECT_TRUE(paths.insert(k.path).second) << "duplicate key " << k.path;
    EXPECT_NE(std::strlen(k.doc), 0u) << k.path;
    EXPECT_NE(std::strlen(k.range), 0u) << k.path;
    // 8.0: every key but these; 8.1 appended controller.dob.*, the plant's losses and sensors and the moves
    // of reference.kind (rows only ever appended)
    const std::string path = k.path;
    static const std::set<std::string> reference_minor1 = {
        "reference.kind", "reference.start", "reference.initial_hold", "reference.n_moves",
        "reference.move_targets", "reference.n_move_dwells", "reference.move_dwells", "reference.n_move_durations",
        "reference.move_durations", "reference.max_velocity", "reference.max_acceleration", "reference.max_jerk",
        "reference.feasibility", "reference.torque_fraction"};
    const bool minor1 = path.rfind("controller.dob.", 0) == 0 || path == "plant.link_viscous_friction" ||
                        path == "plant.motor_viscous_friction" || path == "plant.motor_coulomb_friction" ||
                        path == "plant.transmission_damping" || path == "plant.torque_lag" ||
                        path == "plant.sensors" || reference_minor1.count(path) == 1;
    EXPECT_EQ(k.abi_minor, minor1 ? 1 : 0) << k.path;
    size_t index = SIZE_MAX;
    EXPECT_EQ(fj_key_find(k.path, &index), FJ_OK);
    EXPECT_EQ(&all[index], &k) << k.path;
    if (k.type == FJ_KEY_HOST_DOUBLE || k.type == FJ_KEY_HOST_INT) {
      EXPECT_EQ(k.member, nullptr);
      EXPECT_EQ(k.offset, SIZE_MAX);
      EXPECT_EQ(k.use, FJ_KEY_USE_HOST);
      EXPECT_FALSE(std::isnan(k.host_default)) << k.path;
      continue;
    }
    EXPECT_TRUE(std::isnan(k.host_default)) << k.path;
    // The member is named after the key: '.' -> '_' (plant_change: the list itself).
    std::string member = k.path;
    for (char& ch : member) ch = ch == '.' ? '_' : ch;
    EXPECT_EQ(member, k.member);
    EXPECT_TRUE(members.insert(k.member).second) << k.member;
    EXPECT_GE(k.offset, end) << k.path << ": members out of order";  // appended in order
    end = k.offset + k.size;
    EXPECT_LE(end, sizeof(fj_config)) << k.path;
    EXPECT_NE(k.use & FJ_KEY_USE_SIM, 0u) << k.path;  // every fj_config key is read by the simulation
    if (k.type == FJ_KEY_ENUM) {
      ASSERT_GT(k.n_choices, 1u) << k.path;
      for (size_t c = 0; c < k.n_choices; ++c) EXPECT_NE(k.choices[c], nullptr);
    } else {
      EXPECT_EQ(k.choices, nullptr) << k.path;
    }
    if (k.type == FJ_KEY_LIST || k.type == FJ_KEY_CHANGES) {
      ASSERT_NE(k.count_offset, SIZE_MAX) << k.path;
      EXPECT_LT(k.count_offset, k.offset) << k.path << ": the count precedes its list";
    }
  }
  EXPECT_TRUE(paths.count("controller.aof.bandwidth"));
  EXPECT_EQ(fj_key_at(all.size(), &const_cast<fj_key_info&>(all[0]), sizeof(fj_key_info)), FJ_ERR_OUT_OF_RANGE);
  size_t i = 0;
  EXPECT_EQ(fj_key_find("controller.nope", &i), FJ_ERR_UNKNOWN_KEY);
}

TEST(ConfigKeys, DefaultsAreTheCppMemberInitializers) {
  // The library's defaults are the table applied to a default SimConfig: compare member by member
  // with the C++ struct, written out independently of the table.
  const fj_config c = defaults();
  const flexjoint::SimConfig s{};
  EXPECT_EQ(c.abi_version, static_cast<uint32_t>(FJ_ABI_VERSION));
  EXPECT_EQ(c.struct_size, sizeof c);
  EXPECT_EQ(c.simulation_dt, s.dt);
  EXPECT_EQ(c.simulation_plant_substeps, s.plant_substeps);
  EXPECT_EQ(c.simulation_divergence_bound, s.divergence_bound);
  EXPECT_EQ(c.plant_I, s.plant.link_inertia);
  EXPECT_EQ(c.plant_J, s.plant.motor_inertia);
  EXPECT_EQ(c.plant_K, s.plant.stiffness);
  EXPECT_EQ(c.plant_Mgl, s.plant.gravity_torque);
  for (int i = 0; i < 4; ++i) EXPECT_EQ(c.plant_x0[i], s.x0(i));
  EXPECT_EQ(c.plant_noise_seed, s.measurement.noise_seed);
  EXPECT_EQ(c.reference_n_terms, s.reference.n_terms);
  EXPECT_EQ(c.reference_amplitudes[0], s.reference.amplitude[0]);
  EXPECT_EQ(c.disturbance_kind, static_cast<int32_t>(s.disturbance.kind));
  EXPECT_EQ(c.disturbance_frequency, s.disturbance.frequency);
  EXPECT_EQ(c.controller_kind, static_cast<int32_t>(s.controller.kind));
  for (int i = 0; i < 4; ++i) {
    EXPECT_EQ(c.controller_observer_gains[i], s.controller.observer.gains(i));
    EXPECT_EQ(c.controller_adaptation_gains[i], s.controller.adaptation_gains(i));
    EXPECT_EQ(c.controller_aof_covariance[i], s.controller.aof.covariance(i));
    EXPECT_EQ(c.controller_theta_bounds[i][0], -kInf);
    EXPECT_EQ(c.controller_theta_bounds[i][1], kInf);
    EXPECT_TRUE(std::isnan(c.controller_parameter_ranges[i][0]));  // none
  }
  EXPECT_EQ(c.controller_torque_limit, kInf);
  EXPECT_EQ(c.controller_aof_observer_bandwidth, s.controller.aof.observer_bandwidth);
  EXPECT_EQ(c.controller_aof_rejection_boost, s.controller.aof.rejection_boost);
  EXPECT_EQ(c.controller_max_rejections, s.controller.max_rejections);
  EXPECT_EQ(c.controller_frozen_samples, s.controller.frozen_samples);
  EXPECT_EQ(c.controller_bandwidth, s.controller.bandwidth);
  EXPECT_EQ(c.controller_observer_bandwidth, s.controller.observer_bandwidth);
  EXPECT_EQ(c.plant_change_count, 0);
  // The paper's values (section 4), as the header promises.
  EXPECT_EQ(c.simulation_dt, 1e-3);
  EXPECT_EQ(c.plant_K, 40.0);
  EXPECT_EQ(c.controller_kind, FJ_CONTROLLER_ADSC);
  // Host-only keys carry their defaults in the table.
  size_t i = 0;
  ASSERT_EQ(fj_key_find("simulation.duration", &i), FJ_OK);
  fj_key_info k;
  ASSERT_EQ(fj_key_at(i, &k, sizeof k), FJ_OK);
  EXPECT_EQ(k.host_default, 20.0);
  ASSERT_EQ(fj_key_find("simulation.max_output_bytes", &i), FJ_OK);
  ASSERT_EQ(fj_key_at(i, &k, sizeof k), FJ_OK);
  EXPECT_EQ(k.host_default, 2147483648.0);
}

TEST(ConfigKeys, EveryKeyRoundTripsThroughEachHandleAlone) {
  // One key changed (by the key API) changes that key and no other, through the generated
  // conversion to the C++ core and back (fj_sim_create + fj_sim_get_config, and for the keys the
  // controller reads, fj_ctrl_create + fj_ctrl_get_config): so no two rows convert to the same C++
  // member and no row converts to none.
  const fj_config base = defaults();
  for (const fj_key_info& k : keys()) {
    if (k.offset == SIZE_MAX || k.type == FJ_KEY_COUNT) continue;
    fj_config c = base;
    perturb(k, &c);
    // the bounds also move theta0 into the box
    const char* also = k.type == FJ_KEY_PAIRS || k.type == FJ_KEY_RANGES ? "controller.theta0" : "";
    ASSERT_EQ(others_differ(c, base, k, also), "") << k.path << " changed another key";
    ASSERT_NE(std::memcmp(bytes(c, k.offset), bytes(base, k.offset), k.size), 0) << k.path;
    char err[256] = {0};
    fj_sim* sim = nullptr;
    ASSERT_EQ(fj_sim_create(&c, sizeof c, &sim, err, sizeof err), FJ_OK) << k.path << ": " << err;
    fj_config back;
    ASSERT_EQ(fj_sim_get_config(sim, &back, sizeof back), FJ_OK);
    EXPECT_EQ(fj_sim_destroy(sim), FJ_OK);
    if (k.type == FJ_KEY_RANGES) {  // comes back as the theta box it maps to
      double box[8], ranges[8];
      size_t n = 0;
      ASSERT_EQ(fj_config_get_doubles(&c, sizeof c, k.path, ranges, 8, &n), FJ_OK);
      ASSERT_EQ(fj_theta_box(ranges, 8, box, 8), FJ_OK);
      for (int i = 0; i < 4; ++i) {
        EXPECT_EQ(back.controller_theta_bounds[i][0], box[2 * i]);
        EXPECT_EQ(back.controller_theta_bounds[i][1], box[2 * i + 1]);
        EXPECT_TRUE(std::isnan(back.controller_parameter_ranges[i][0]));
      }
      continue;
    }
    EXPECT_EQ(std::memcmp(&back, &c, sizeof c), 0) << k.path << ": fj_sim_get_config differs";
    if ((k.use & FJ_KEY_USE_CTRL) == 0) continue;
    fj_ctrl* ctrl = nullptr;
    ASSERT_EQ(fj_ctrl_create(&c, sizeof c, &ctrl, err, sizeof err), FJ_OK) << k.path << ": " << err;
    ASSERT_EQ(fj_ctrl_get_config(ctrl, &back, sizeof back), FJ_OK);
    EXPECT_EQ(fj_ctrl_destroy(ctrl), FJ_OK);
    EXPECT_EQ(std::memcmp(bytes(back, k.offset), bytes(c, k.offset), k.size), 0) << k.path;
    EXPECT_EQ(others_differ(back, base, k, also), "") << k.path;  // the controller keeps only its keys
  }
}

TEST(ConfigKeys, KeyValueAccessStatuses) {
  fj_config c = defaults();
  const size_t sz = sizeof c;
  double d = 0;
  int64_t i = 0;
  uint64_t u = 0;
  const char* s = nullptr;
  size_t n = 0;
  double v[16] = {0};
  EXPECT_EQ(fj_config_set_double(&c, sz, "controller.aof.bandwidth", 6.0), FJ_OK);
  EXPECT_EQ(c.controller_aof_bandwidth, 6.0);
  EXPECT_EQ(fj_config_get_double(&c, sz, "controller.aof.bandwidth", &d), FJ_OK);
  EXPECT_EQ(d, 6.0);
  // unknown keys, host-only keys, malformed element paths
  EXPECT_EQ(fj_config_set_double(&c, sz, "controller.aof.bandwith", 6.0), FJ_ERR_UNKNOWN_KEY);
  EXPECT_EQ(fj_config_set_double(&c, sz, "simulation.duration", 6.0), FJ_ERR_UNKNOWN_KEY);
  EXPECT_EQ(fj_config_set_double(&c, sz, "plant.x0[", 1.0), FJ_ERR_UNKNOWN_KEY);
  EXPECT_EQ(fj_config_set_double(&c, sz, "plant.x0[1]x", 1.0), FJ_ERR_UNKNOWN_KEY);
  EXPECT_EQ(fj_config_set_double(&c, sz, nullptr, 1.0), FJ_ERR_NULL_POINTER);
  // wrong types
  EXPECT_EQ(fj_config_set_double(&c, sz, "controller.kind", 1.0), FJ_ERR_BAD_KIND);
  EXPECT_EQ(fj_config_set_double(&c, sz, "plant.x0", 1.0), FJ_ERR_BAD_KIND);  // an array: set_doubles
  EXPECT_EQ(fj_config_set_int(&c, sz, "plant.K", 40), FJ_ERR_BAD_KIND);
  EXPECT_EQ(fj_config_set_string(&c, sz, "plant.K", "adsc"), FJ_ERR_BAD_KIND);
  EXPECT_EQ(fj_config_set_uint64(&c, sz, "simulation.plant_substeps", 3), FJ_ERR_BAD_KIND);
  EXPECT_EQ(fj_config_set_double(&c, sz, "plant.K[0]", 1.0), FJ_ERR_BAD_KIND);
  // enum names
  EXPECT_EQ(fj_config_set_string(&c, sz, "controller.kind", "aof"), FJ_OK);
  EXPECT_EQ(c.controller_kind, FJ_CONTROLLER_AOF);
  EXPECT_EQ(fj_config_get_string(&c, sz, "controller.kind", &s), FJ_OK);
  EXPECT_STREQ(s, "aof");
  EXPECT_EQ(fj_config_set_string(&c, sz, "controller.kind", "pid"), FJ_ERR_BAD_KIND);
  EXPECT_EQ(c.controller_kind, FJ_CONTROLLER_AOF);  // unchanged
  EXPECT_EQ(fj_config_set_int(&c, sz, "controller.kind", 42), FJ_OK);  // a value: validated at create
  EXPECT_EQ(fj_config_get_string(&c, sz, "controller.kind", &s), FJ_ERR_BAD_KIND);
  EXPECT_EQ(s, nullptr);
  // integers that do not fit
  EXPECT_EQ(fj_config_set_int(&c, sz, "controller.max_rejections", int64_t{1} << 31), FJ_ERR_OUT_OF_RANGE);
  EXPECT_EQ(fj_config_set_int(&c, sz, "controller.max_rejections", -(int64_t{1} << 31) - 1), FJ_ERR_OUT_OF_RANGE);
  EXPECT_EQ(fj_config_set_int(&c, sz, "controller.max_rejections", -(int64_t{1} << 31)), FJ_OK);
  EXPECT_EQ(fj_config_set_int(&c, sz, "plant.noise_seed", -1), FJ_ERR_OUT_OF_RANGE);
  EXPECT_EQ(fj_config_set_uint64(&c, sz, "plant.noise_seed", UINT64_MAX), FJ_OK);
  EXPECT_EQ(fj_config_get_int(&c, sz, "plant.noise_seed", &i), FJ_ERR_OUT_OF_RANGE);
  EXPECT_EQ(fj_config_get_uint64(&c, sz, "plant.noise_seed", &u), FJ_OK);
  EXPECT_EQ(u, UINT64_MAX);
  // arrays and lists: lengths
  const double x0[4] = {0.1, 0.2, 0.3, 0.4};
  EXPECT_EQ(fj_config_set_doubles(&c, sz, "plant.x0", x0, 3), FJ_ERR_BAD_LENGTH);
  EXPECT_EQ(fj_config_set_doubles(&c, sz, "plant.x0", x0, 4), FJ_OK);
  EXPECT_EQ(fj_config_get_double(&c, sz, "plant.x0[2]", &d), FJ_OK);
  EXPECT_EQ(d, 0.3);
  EXPECT_EQ(fj_config_get_double(&c, sz, "plant.x0[4]", &d), FJ_ERR_OUT_OF_RANGE);
  EXPECT_EQ(fj_config_get_doubles(&c, sz, "plant.x0", v, 3, &n), FJ_ERR_BAD_LENGTH);
  const double amps[9] = {1, 2, 3, 4, 5, 6, 7, 8, 9};
  EXPECT_EQ(fj_config_set_doubles(&c, sz, "reference.amplitudes", amps, 9), FJ_ERR_BAD_LENGTH);
  EXPECT_EQ(fj_config_set_doubles(&c, sz, "reference.amplitudes", amps, 3), FJ_OK);
  EXPECT_EQ(c.reference_n_terms, 3);
  EXPECT_EQ(c.reference_amplitudes[3], 0.0);
  EXPECT_EQ(fj_config_get_doubles(&c, sz, "reference.amplitudes", v, 16, &n), FJ_OK);
  EXPECT_EQ(n, 3u);
  EXPECT_EQ(fj_config_get_int(&c, sz, "reference.n_terms", &i), FJ_OK);
  EXPECT_EQ(i, 3);
  // pairs and ranges
  EXPECT_EQ(fj_config_set_double(&c, sz, "controller.theta_bounds[1][1]", 5.0), FJ_OK);
  EXPECT_EQ(c.controller_theta_bounds[1][1], 5.0);
  EXPECT_EQ(fj_config_set_double(&c, sz, "controller.theta_bounds[1]", 5.0), FJ_ERR_BAD_KIND);
  EXPECT_EQ(fj_config_set_double(&c, sz, "controller.theta_bounds[1][2]", 5.0), FJ_ERR_OUT_OF_RANGE);
  EXPECT_EQ(fj_config_set_double(&c, sz, "controller.theta_bounds[4][0]", 5.0), FJ_ERR_OUT_OF_RANGE);
  EXPECT_EQ(fj_config_set_doubles(&c, sz, "controller.parameter_ranges", amps, 8), FJ_OK);
  EXPECT_EQ(c.controller_parameter_ranges[3][1], 8.0);
  // plant changes: fields, mask bits, the count
  EXPECT_EQ(fj_config_set_double(&c, sz, "plant_change[2].t", 1.5), FJ_OK);
  EXPECT_EQ(fj_config_set_double(&c, sz, "plant_change[2].K", 30.0), FJ_OK);
  EXPECT_EQ(c.plant_change_count, 3);
  EXPECT_EQ(c.plant_change[2].mask, FJ_PLANT_CHANGE_K);
  EXPECT_EQ(fj_config_get_double(&c, sz, "plant_change[2].K", &d), FJ_OK);
  EXPECT_EQ(d, 30.0);
  EXPECT_EQ(fj_config_get_double(&c, sz, "plant_change[2].Mgl", &d), FJ_OK);
  EXPECT_TRUE(std::isnan(d));  // not changed by this entry
  EXPECT_EQ(fj_config_set_double(&c, sz, "plant_change[2].X", 1.0), FJ_ERR_UNKNOWN_KEY);
  EXPECT_EQ(fj_config_set_double(&c, sz, "plant_change[16].t", 1.0), FJ_ERR_OUT_OF_RANGE);
  EXPECT_EQ(fj_config_set_double(&c, sz, "plant_change[1]", 1.0), FJ_ERR_BAD_KIND);
  // the struct: size and header
  EXPECT_EQ(fj_config_set_double(&c, sz + 8, "plant.K", 1.0), FJ_ERR_ABI_MISMATCH);
  fj_config zero;
  std::memset(&zero, 0, sizeof zero);
  EXPECT_EQ(fj_config_set_double(&zero, sz, "plant.K", 1.0), FJ_ERR_ABI_MISMATCH);
  EXPECT_EQ(fj_config_get_double(&c, sz, "plant.K", nullptr), FJ_ERR_NULL_POINTER);
}

TEST(ConfigKeys, UninitializedAndForeignStructsAreRefusedWithAMessage) {
  fj_config c = defaults();
  char err[512] = {0};
  fj_sim* sim = nullptr;
  fj_config zero;
  std::memset(&zero, 0, sizeof zero);  // never through fj_config_default
  EXPECT_EQ(fj_sim_create(&zero, sizeof zero, &sim, err, sizeof err), FJ_ERR_ABI_MISMATCH);
  EXPECT_NE(std::string(err).find("not initialized by fj_config_default"), std::string::npos) << err;
  EXPECT_EQ(sim, nullptr);
  fj_config other = c;
  other.abi_version = 7;  // another major ABI
  EXPECT_EQ(fj_sim_create(&other, sizeof other, &sim, err, sizeof err), FJ_ERR_ABI_MISMATCH);
  other = c;
  other.struct_size = static_cast<uint32_t>(sizeof other - 8);  // header and size disagree
  EXPECT_EQ(fj_sim_create(&other, sizeof other, &sim, err, sizeof err), FJ_ERR_ABI_MISMATCH);
  fj_ctrl* ctrl = nullptr;
  EXPECT_EQ(fj_ctrl_create(&zero, sizeof zero, &ctrl, err, sizeof err), FJ_ERR_ABI_MISMATCH);
  EXPECT_NE(std::string(err).find("fj_ctrl_create"), std::string::npos) << err;
  // A size the library does not know: larger than its own, or between two known ones.
  for (size_t bad : {sizeof c + 8, sizeof c - 8, size_t{16}, size_t{0}}) {
    std::memset(err, 0, sizeof err);
    EXPECT_EQ(fj_sim_create(&c, bad, &sim, err, sizeof err), FJ_ERR_ABI_MISMATCH) << bad;
    const std::string m = err;
    EXPECT_NE(m.find("cfg_size = " + std::to_string(bad)), std::string::npos) << m;
    EXPECT_NE(m.find("8." + std::to_string(FJ_ABI_MINOR) + ": " + std::to_string(sizeof c) + " B"), std::string::npos)
        << m;  // the known sizes
    EXPECT_EQ(fj_config_default(&c, bad), FJ_ERR_ABI_MISMATCH);
  }
  // A handle's calls check the same (with the message in its last error).
  ASSERT_EQ(fj_sim_create(&c, sizeof c, &sim, err, sizeof err), FJ_OK) << err;
  EXPECT_EQ(fj_sim_configure(sim, &zero, sizeof zero), FJ_ERR_ABI_MISMATCH);
  EXPECT_NE(std::string(fj_sim_last_error(sim)).find("fj_sim_configure"), std::string::npos);
  EXPECT_EQ(fj_sim_set_controller(sim, &c, sizeof c + 8), FJ_ERR_ABI_MISMATCH);
  EXPECT_EQ(fj_sim_get_config(sim, &c, sizeof c - 8), FJ_ERR_ABI_MISMATCH);
  fj_sample sample;
  EXPECT_EQ(fj_sim_step(sim, &sample, sizeof sample + 8), FJ_ERR_ABI_MISMATCH);
  EXPECT_NE(std::string(fj_sim_last_error(sim)).find("fj_sample"), std::string::npos) << fj_sim_last_error(sim);
  EXPECT_EQ(fj_sim_destroy(sim), FJ_OK);
}

TEST(ConfigKeys, KnownSizesFollowTheMinors) {
  // The size of the newest minor is sizeof, and fj_struct_size says so for every struct.
  const size_t own[] = {sizeof(fj_config),      sizeof(fj_sample),           sizeof(fj_run_buffers),
                        sizeof(fj_ctrl_input),  sizeof(fj_ctrl_output),      sizeof(fj_ctrl_run_buffers),
                        sizeof(fj_key_info),    sizeof(fj_output_info),      sizeof(fj_traj_spec)};
  EXPECT_EQ(fj_abi_minor(), FJ_ABI_MINOR);
  for (int32_t w = FJ_STRUCT_CONFIG; w <= FJ_STRUCT_TRAJ_SPEC; ++w) {
    size_t s = 0;
    ASSERT_EQ(fj_struct_size(w, -1, &s), FJ_OK);
    EXPECT_EQ(s, own[w]) << w;
    ASSERT_EQ(fj_struct_size(w, FJ_ABI_MINOR, &s), FJ_OK);
    EXPECT_EQ(s, own[w]) << w;
  }
  size_t s = 0;
  // 8.1 appended the controller.dob.* members to fj_config: an 8.0 caller's struct ends before them
  ASSERT_EQ(fj_struct_size(FJ_STRUCT_CONFIG, 0, &s), FJ_OK);
  EXPECT_EQ(s, offsetof(fj_config, controller_dob_bandwidth));
  // 8.1 appended fj_ctrl_input.y_motor (the motor encoder)
  ASSERT_EQ(fj_struct_size(FJ_STRUCT_CTRL_INPUT, 0, &s), FJ_OK);
  EXPECT_EQ(s, offsetof(fj_ctrl_input, y_motor));
  EXPECT_EQ(fj_struct_size(FJ_STRUCT_TRAJ_SPEC + 1, 0, &s), FJ_ERR_OUT_OF_RANGE);
  EXPECT_EQ(fj_struct_size(FJ_STRUCT_CONFIG, FJ_ABI_MINOR + 1, &s), FJ_ERR_OUT_OF_RANGE);
  // The rule on a struct with members of minors 0, 0, 1, 2: {double a; int32_t b; | int32_t c; | double d;}
  // minor 0 ends after b (12 B -> 16), minor 1 after c (16), minor 2 after d (24).
  constexpr fjc::Extent members[] = {{8, 0}, {12, 0}, {16, 1}, {24, 2}};
  constexpr auto sizes = fjc::minor_sizes<3>(members, 8, 0);
  static_assert(sizes[0] == 16 && sizes[1] == 16 && sizes[2] == 24, "the size of each minor");
  static_assert(fjc::appended_in_order(members), "in order");
  constexpr fjc::Extent inserted[] = {{8, 0}, {16, 1}, {12, 0}};
  static_assert(!fjc::appended_in_order(inserted), "a member inserted before an older one is caught");
  // An older, smaller caller's struct is read as a prefix over the defaults (the tail keeps them).
  struct Two {
    double a, b;
  };
  Two full{1.0, 2.0};
  const Two caller{5.0, 9.0};
  fjc::read_prefix(&caller, sizeof(double), &full);
  EXPECT_EQ(full.a, 5.0);
  EXPECT_EQ(full.b, 2.0);
  Two out{0.0, 7.0};
  fjc::write_prefix(Two{3.0, 4.0}, &out, sizeof(double));
  EXPECT_EQ(out.a, 3.0);
  EXPECT_EQ(out.b, 7.0);  // beyond the caller's size: untouched
}

TEST(ConfigKeys, OutputTablesDescribeTheStructs) {
  size_t n = 0;
  ASSERT_EQ(fj_output_count(FJ_OUTPUTS_SIM, &n), FJ_OK);
  const char* expect[] = {"t",         "x",      "u",      "y_ref", "z_hat",   "z_hat_true_params",
                          "theta_hat", "status", "y_meas", "flags", "y_motor", "tau"};
  ASSERT_EQ(n, sizeof expect / sizeof expect[0]);
  for (size_t i = 0; i < n; ++i) {
    fj_output_info o;
    ASSERT_EQ(fj_output_at(FJ_OUTPUTS_SIM, i, &o, sizeof o), FJ_OK);
    EXPECT_STREQ(o.name, expect[i]);
    EXPECT_EQ(o.cols, (std::string(o.name) == "x" || std::string(o.name).find("hat") != std::string::npos) ? 4u : 1u);
  }
  fj_output_info o;
  ASSERT_EQ(fj_output_at(FJ_OUTPUTS_SIM, 1, &o, sizeof o), FJ_OK);
  EXPECT_EQ(o.sample_offset, offsetof(fj_sample, x));
  EXPECT_EQ(o.buffer_offset, offsetof(fj_run_buffers, x));
  ASSERT_EQ(fj_output_at(FJ_OUTPUTS_SIM, 7, &o, sizeof o), FJ_OK);
  EXPECT_EQ(o.is_int, 1);
  EXPECT_EQ(o.sample_offset, SIZE_MAX);  // status is not in fj_sample
  ASSERT_EQ(fj_output_count(FJ_OUTPUTS_CTRL, &n), FJ_OK);
  EXPECT_EQ(n, 6u);
  ASSERT_EQ(fj_output_at(FJ_OUTPUTS_CTRL, 5, &o, sizeof o), FJ_OK);
  EXPECT_STREQ(o.name, "surfaces");
  EXPECT_EQ(o.sample_offset, offsetof(fj_ctrl_output, surfaces));
  EXPECT_EQ(o.buffer_offset, offsetof(fj_ctrl_run_buffers, surfaces));
  EXPECT_EQ(fj_output_at(FJ_OUTPUTS_CTRL, 6, &o, sizeof o), FJ_ERR_OUT_OF_RANGE);
  EXPECT_EQ(fj_output_at(2, 0, &o, sizeof o), FJ_ERR_OUT_OF_RANGE);
  EXPECT_EQ(fj_output_at(FJ_OUTPUTS_CTRL, 0, &o, sizeof o + 8), FJ_ERR_ABI_MISMATCH);
}

TEST(ConfigKeys, StatusAndFlagListsAreComplete) {
  size_t n = 0;
  ASSERT_EQ(fj_status_count(&n), FJ_OK);
  std::set<int32_t> codes;
  std::set<std::string> names;
  for (size_t i = 0; i < n; ++i) {
    int32_t code = 99;
    ASSERT_EQ(fj_status_at(i, &code), FJ_OK);
    EXPECT_TRUE(codes.insert(code).second);
    ASSERT_NE(fj_status_name(code), nullptr);
    EXPECT_TRUE(names.insert(fj_status_name(code)).second);
    EXPECT_STRNE(fj_status_string(code), "unknown status code");
  }
  EXPECT_TRUE(codes.count(FJ_ERR_UNKNOWN_KEY) && codes.count(FJ_ERR_BAD_HANDLE) && codes.count(FJ_OK));
  int32_t code = 0;
  EXPECT_EQ(fj_status_at(n, &code), FJ_ERR_OUT_OF_RANGE);
  ASSERT_EQ(fj_flag_count(&n), FJ_OK);
  int32_t seen = 0;
  for (size_t i = 0; i < n; ++i) {
    int32_t bit = 0;
    const char* name = nullptr;
    const char* doc = nullptr;
    ASSERT_EQ(fj_flag_at(i, &bit, &name, &doc), FJ_OK);
    EXPECT_EQ(bit & (bit - 1), 0) << name << ": one bit";
    EXPECT_EQ(seen & bit, 0) << name << ": a bit of its own";
    seen |= bit;
  }
  EXPECT_EQ(seen, FJ_FLAG_SATURATED | FJ_FLAG_PROJECTION | FJ_FLAG_REJECTED | FJ_FLAG_REACQUIRED | FJ_FLAG_FROZEN |
                      FJ_FLAG_RESTARTED | FJ_FLAG_REDUCED_BANDWIDTH);
  EXPECT_EQ(fj_flag_at(n, nullptr, nullptr, nullptr), FJ_ERR_OUT_OF_RANGE);
}

TEST(ConfigKeys, ParameterRangesMapToTheThetaBox) {
  // theta = [I + J, Mgl J/K, Mgl, I J/K], monotone in each parameter: the box from the corners.
  const double r[8] = {0.5, 2.0, 0.8, 1.5, 30.0, 50.0, 2.0, 8.0};
  double box[8];
  ASSERT_EQ(fj_theta_box(r, 8, box, 8), FJ_OK);
  double lo[4] = {kInf, kInf, kInf, kInf}, hi[4] = {-kInf, -kInf, -kInf, -kInf};
  for (int corner = 0; corner < 16; ++corner) {
    const double I = r[(corner & 1) ? 1 : 0], J = r[(corner & 2) ? 3 : 2], K = r[(corner & 4) ? 5 : 4],
                 M = r[(corner & 8) ? 7 : 6];
    const double th[4] = {I + J, M * J / K, M, I * J / K};
    for (int i = 0; i < 4; ++i) {
      lo[i] = std::fmin(lo[i], th[i]);
      hi[i] = std::fmax(hi[i], th[i]);
    }
  }
  for (int i = 0; i < 4; ++i) {
    EXPECT_DOUBLE_EQ(box[2 * i], lo[i]) << i;
    EXPECT_DOUBLE_EQ(box[2 * i + 1], hi[i]) << i;
  }
  const double bad[8] = {0.5, 2.0, 0.8, 1.5, -1.0, 50.0, 2.0, 8.0};
  EXPECT_EQ(fj_theta_box(bad, 8, box, 8), FJ_ERR_OUT_OF_RANGE);
  EXPECT_EQ(fj_theta_box(r, 7, box, 8), FJ_ERR_BAD_LENGTH);
  // Through a configuration: both given is refused; bad ranges name the parameter.
  fj_config c = defaults();
  ASSERT_EQ(fj_config_set_doubles(&c, sizeof c, "controller.parameter_ranges", bad, 8), FJ_OK);
  char err[256] = {0};
  fj_sim* sim = nullptr;
  EXPECT_EQ(fj_sim_create(&c, sizeof c, &sim, err, sizeof err), FJ_ERR_OUT_OF_RANGE);
  EXPECT_NE(std::string(err).find("controller.parameter_ranges.K"), std::string::npos) << err;
  ASSERT_EQ(fj_config_set_doubles(&c, sizeof c, "controller.parameter_ranges", r, 8), FJ_OK);
  ASSERT_EQ(fj_config_set_double(&c, sizeof c, "controller.theta_bounds[0][0]", 0.0), FJ_OK);
  EXPECT_EQ(fj_sim_create(&c, sizeof c, &sim, err, sizeof err), FJ_ERR_OUT_OF_RANGE);
  EXPECT_NE(std::string(err).find("give one, not both"), std::string::npos) << err;
}
