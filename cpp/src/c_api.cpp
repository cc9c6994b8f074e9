// flexjoint C API: the only translation unit of the shared library. Converts
// the plain C structs to the C++ core and back; no C++ exception crosses the
// boundary (every entry point is noexcept and guarded).
#include "flexjoint/c/flexjoint.h"

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <limits>
#include <new>

#include "flexjoint/flexjoint.hpp"

using flexjoint::ClosedLoop;
using flexjoint::ControllerConfig;
using flexjoint::ControllerKind;
using flexjoint::Diagnostic;
using flexjoint::DisturbanceKind;
using flexjoint::PlantParams;
using flexjoint::Sample;
using flexjoint::SimConfig;
using flexjoint::Status;

static_assert(FJ_FLAG_SATURATED == flexjoint::Sample::kSaturated &&
                  FJ_FLAG_PROJECTION == flexjoint::Sample::kProjection &&
                  FJ_FLAG_SATURATED == flexjoint::Adsc::kFlagSaturated &&
                  FJ_FLAG_PROJECTION == flexjoint::Adsc::kFlagProjection &&
                  FJ_FLAG_SATURATED == flexjoint::Controller::kFlagSaturated &&
                  FJ_FLAG_PROJECTION == flexjoint::Controller::kFlagProjection &&
                  FJ_FLAG_REJECTED == flexjoint::Controller::kFlagRejected &&
                  FJ_FLAG_REACQUIRED == flexjoint::Controller::kFlagReacquired &&
                  FJ_FLAG_FROZEN == flexjoint::Controller::kFlagFrozen &&
                  FJ_FLAG_RESTARTED == flexjoint::Controller::kFlagRestarted &&
                  FJ_FLAG_REJECTED == flexjoint::Sample::kRejected &&
                  FJ_FLAG_REACQUIRED == flexjoint::Sample::kReacquired &&
                  FJ_FLAG_REDUCED_BANDWIDTH == flexjoint::Sample::kReducedBandwidth &&
                  FJ_FLAG_REDUCED_BANDWIDTH == flexjoint::Controller::kFlagReducedBandwidth &&
                  FJ_FLAG_REDUCED_BANDWIDTH == flexjoint::Lqg::kFlagReducedBandwidth &&
                  FJ_FLAG_REDUCED_BANDWIDTH == flexjoint::Aof::kFlagReducedGain,
              "flag bits differ");
static_assert(FJ_MAX_SINE_TERMS == flexjoint::kMaxSineTerms, "sine-term capacity differs");
static_assert(FJ_MAX_PLANT_CHANGES == flexjoint::kMaxPlantChanges, "plant-change capacity differs");
static_assert(FJ_OK == static_cast<int>(Status::ok) && FJ_DIVERGED == static_cast<int>(Status::diverged) &&
                  FJ_CONTROLLER_FAULT == static_cast<int>(Status::controller_fault) &&
                  FJ_MEASUREMENT_REJECTED == static_cast<int>(Status::measurement_rejected) &&
                  FJ_ERR_NULL_POINTER == static_cast<int>(Status::null_pointer) &&
                  FJ_ERR_BAD_LENGTH == static_cast<int>(Status::bad_length) &&
                  FJ_ERR_NOT_FINITE == static_cast<int>(Status::not_finite) &&
                  FJ_ERR_NON_POSITIVE == static_cast<int>(Status::non_positive) &&
                  FJ_ERR_NOT_HURWITZ == static_cast<int>(Status::not_hurwitz) &&
                  FJ_ERR_TAU_BELOW_DT == static_cast<int>(Status::tau_below_dt) &&
                  FJ_ERR_NEGATIVE == static_cast<int>(Status::negative) &&
                  FJ_ERR_BAD_KIND == static_cast<int>(Status::bad_kind) &&
                  FJ_ERR_OUT_OF_RANGE == static_cast<int>(Status::out_of_range) &&
                  FJ_ERR_ALLOCATION == static_cast<int>(Status::allocation) &&
                  FJ_ERR_INTERNAL == static_cast<int>(Status::internal) &&
                  FJ_ERR_ABI_MISMATCH == static_cast<int>(Status::abi_mismatch) &&
                  FJ_ERR_STOPPED == static_cast<int>(Status::stopped),
              "C and C++ status codes differ");
static_assert(FJ_CONTROLLER_OPEN_LOOP == static_cast<int>(ControllerKind::open_loop) &&
                  FJ_CONTROLLER_BACKSTEPPING == static_cast<int>(ControllerKind::backstepping) &&
                  FJ_CONTROLLER_DSC == static_cast<int>(ControllerKind::dsc) &&
                  FJ_CONTROLLER_ADSC == static_cast<int>(ControllerKind::adsc) &&
                  FJ_CONTROLLER_LQG == static_cast<int>(ControllerKind::lqg) &&
                  FJ_CONTROLLER_AOF == static_cast<int>(ControllerKind::aof),
              "controller kinds differ");
static_assert(FJ_DISTURBANCE_NONE == static_cast<int>(DisturbanceKind::none) &&
                  FJ_DISTURBANCE_SINE == static_cast<int>(DisturbanceKind::sine) &&
                  FJ_DISTURBANCE_STEP == static_cast<int>(DisturbanceKind::step),
              "disturbance kinds differ");

struct fj_sim {
  ClosedLoop loop;
  Diagnostic last_error;
};

// The controller component's handle. `magic` marks a live controller (cleared
// by fj_ctrl_destroy), so a destroyed or never-initialized buffer is refused.
struct fj_ctrl {
  static constexpr std::uint32_t kMagic = 0x666a6374u;  // "fjct"
  std::uint32_t magic = kMagic;
  bool owned = false;  // from fj_ctrl_create: destroy frees it
  flexjoint::Controller controller;
  Diagnostic last_error;
};

static_assert(sizeof(fj_ctrl) <= FJ_CTRL_STORAGE_BYTES, "FJ_CTRL_STORAGE_BYTES is too small");
static_assert(alignof(fj_ctrl) <= FJ_CTRL_STORAGE_ALIGN, "FJ_CTRL_STORAGE_ALIGN is too small");
static_assert(flexjoint::Controller::kMaxStateSize <= FJ_CTRL_MAX_STATE, "FJ_CTRL_MAX_STATE is too small");

namespace {

constexpr double kNan = std::numeric_limits<double>::quiet_NaN();

int32_t code(Status s) { return static_cast<int32_t>(s); }

// ---- C <-> C++ conversions (pure copies; validation is the core's) -------
PlantParams to_cpp(const fj_plant_params& p) {
  PlantParams r;
  r.link_inertia = p.link_inertia;
  r.motor_inertia = p.motor_inertia;
  r.stiffness = p.stiffness;
  r.gravity_torque = p.gravity_torque;
  return r;
}

fj_plant_params to_c(const PlantParams& p) {
  fj_plant_params r;
  r.link_inertia = p.link_inertia;
  r.motor_inertia = p.motor_inertia;
  r.stiffness = p.stiffness;
  r.gravity_torque = p.gravity_torque;
  return r;
}

flexjoint::SineSum to_cpp(const fj_sine_sum& s) {
  flexjoint::SineSum r;
  r.n_terms = s.n_terms;
  for (int j = 0; j < FJ_MAX_SINE_TERMS; ++j) {
    r.amplitude[j] = s.amplitude[j];
    r.frequency[j] = s.frequency[j];
    r.phase[j] = s.phase[j];
  }
  return r;
}

fj_sine_sum to_c(const flexjoint::SineSum& s) {
  fj_sine_sum r;
  std::memset(&r, 0, sizeof(r));  // padding too: configurations compare with memcmp
  r.n_terms = s.n_terms;
  for (int j = 0; j < FJ_MAX_SINE_TERMS; ++j) {
    r.amplitude[j] = s.amplitude[j];
    r.frequency[j] = s.frequency[j];
    r.phase[j] = s.phase[j];
  }
  return r;
}

template <int N>
void copy_in(Eigen::Matrix<double, N, 1>& dst, const double* src) {
  for (int i = 0; i < N; ++i) dst(i) = src[i];
}

template <int N>
void copy_out(double* dst, const Eigen::Matrix<double, N, 1>& src) {
  for (int i = 0; i < N; ++i) dst[i] = src(i);
}

ControllerConfig to_cpp(const fj_controller_config& c) {
  ControllerConfig r;
  r.kind = static_cast<ControllerKind>(c.kind);
  copy_in(r.observer.gains, c.observer_gains);
  copy_in(r.surface_gains, c.surface_gains);
  copy_in(r.filter_time_constants, c.filter_time_constants);
  copy_in(r.adaptation_gains, c.adaptation_gains);
  r.leakage = c.leakage;
  copy_in(r.theta0, c.theta0);
  r.robust_term = c.robust_term;
  r.open_loop_input = to_cpp(c.open_loop_input);
  r.torque_limit = c.torque_limit;
  copy_in(r.theta_min, c.theta_min);
  copy_in(r.theta_max, c.theta_max);
  r.kfilter_init = static_cast<flexjoint::KFilterInit>(c.kfilter_init);
  r.aof.bandwidth = c.aof.bandwidth;
  r.aof.observer_bandwidth = c.aof.observer_bandwidth;
  r.aof.regressor_bandwidth = c.aof.regressor_bandwidth;
  r.aof.forgetting_time = c.aof.forgetting_time;
  r.aof.dead_zone = c.aof.dead_zone;
  copy_in(r.aof.covariance, c.aof.covariance);
  r.aof.identified_bandwidth = c.aof.identified_bandwidth;
  r.aof.identified_observer_bandwidth = c.aof.identified_observer_bandwidth;
  r.aof.activity_low = c.aof.activity_low;
  r.aof.activity_high = c.aof.activity_high;
  r.aof.rejection_boost = c.aof.rejection_boost;
  r.aof.rejection_observer_bandwidth = c.aof.rejection_observer_bandwidth;
  r.max_velocity = c.max_velocity;
  r.max_measurement_step = c.max_measurement_step;
  r.max_rejections = c.max_rejections;
  r.frozen_samples = c.frozen_samples;
  r.frozen_reference_change = c.frozen_reference_change;
  r.bandwidth = c.bandwidth;
  r.observer_bandwidth = c.observer_bandwidth;
  return r;
}

fj_controller_config to_c(const ControllerConfig& c) {
  fj_controller_config r;
  std::memset(&r, 0, sizeof(r));
  r.kind = static_cast<int32_t>(c.kind);
  copy_out(r.observer_gains, c.observer.gains);
  copy_out(r.surface_gains, c.surface_gains);
  copy_out(r.filter_time_constants, c.filter_time_constants);
  copy_out(r.adaptation_gains, c.adaptation_gains);
  r.leakage = c.leakage;
  copy_out(r.theta0, c.theta0);
  r.robust_term = c.robust_term;
  r.open_loop_input = to_c(c.open_loop_input);
  r.torque_limit = c.torque_limit;
  copy_out(r.theta_min, c.theta_min);
  copy_out(r.theta_max, c.theta_max);
  r.kfilter_init = static_cast<int32_t>(c.kfilter_init);
  r.aof.bandwidth = c.aof.bandwidth;
  r.aof.observer_bandwidth = c.aof.observer_bandwidth;
  r.aof.regressor_bandwidth = c.aof.regressor_bandwidth;
  r.aof.forgetting_time = c.aof.forgetting_time;
  r.aof.dead_zone = c.aof.dead_zone;
  copy_out(r.aof.covariance, c.aof.covariance);
  r.aof.identified_bandwidth = c.aof.identified_bandwidth;
  r.aof.identified_observer_bandwidth = c.aof.identified_observer_bandwidth;
  r.aof.activity_low = c.aof.activity_low;
  r.aof.activity_high = c.aof.activity_high;
  r.aof.rejection_boost = c.aof.rejection_boost;
  r.aof.rejection_observer_bandwidth = c.aof.rejection_observer_bandwidth;
  r.max_velocity = c.max_velocity;
  r.max_measurement_step = c.max_measurement_step;
  r.max_rejections = c.max_rejections;
  r.frozen_samples = c.frozen_samples;
  r.frozen_reference_change = c.frozen_reference_change;
  r.bandwidth = c.bandwidth;
  r.observer_bandwidth = c.observer_bandwidth;
  return r;
}

SimConfig to_cpp(const fj_config& c) {
  SimConfig r;
  r.dt = c.dt;
  r.plant_substeps = c.plant_substeps;
  r.divergence_bound = c.divergence_bound;
  r.plant = to_cpp(c.plant);
  copy_in(r.x0, c.x0);
  r.reference = to_cpp(c.reference);
  r.reference_transition_time = c.reference_transition_time;
  r.measurement.encoder_counts_per_rev = c.encoder_counts_per_rev;
  r.measurement.noise_std = c.measurement_noise_std;
  r.measurement.noise_seed = c.noise_seed;
  r.measurement.delay_samples = c.measurement_delay;
  r.disturbance.kind = static_cast<DisturbanceKind>(c.disturbance.kind);
  r.disturbance.amplitude = c.disturbance.amplitude;
  r.disturbance.frequency = c.disturbance.frequency;
  r.disturbance.step_time = c.disturbance.step_time;
  r.n_plant_changes = c.n_plant_changes;
  for (int i = 0; i < FJ_MAX_PLANT_CHANGES; ++i) {
    r.plant_changes[i].time = c.plant_changes[i].time;
    r.plant_changes[i].mask = c.plant_changes[i].mask;
    r.plant_changes[i].params = to_cpp(c.plant_changes[i].params);
  }
  r.controller = to_cpp(c.controller);
  return r;
}

fj_config to_c(const SimConfig& c) {
  fj_config r;
  std::memset(&r, 0, sizeof(r));
  r.dt = c.dt;
  r.plant_substeps = c.plant_substeps;
  r.divergence_bound = c.divergence_bound;
  r.plant = to_c(c.plant);
  copy_out(r.x0, c.x0);
  r.reference = to_c(c.reference);
  r.reference_transition_time = c.reference_transition_time;
  r.encoder_counts_per_rev = c.measurement.encoder_counts_per_rev;
  r.measurement_noise_std = c.measurement.noise_std;
  r.noise_seed = c.measurement.noise_seed;
  r.measurement_delay = c.measurement.delay_samples;
  r.disturbance.kind = static_cast<int32_t>(c.disturbance.kind);
  r.disturbance.amplitude = c.disturbance.amplitude;
  r.disturbance.frequency = c.disturbance.frequency;
  r.disturbance.step_time = c.disturbance.step_time;
  r.n_plant_changes = c.n_plant_changes;
  for (int i = 0; i < FJ_MAX_PLANT_CHANGES; ++i) {
    r.plant_changes[i].time = c.plant_changes[i].time;
    r.plant_changes[i].mask = c.plant_changes[i].mask;
    r.plant_changes[i].params = to_c(c.plant_changes[i].params);
  }
  r.controller = to_c(c.controller);
  return r;
}

// Copies a validation failure into the handle's last error.
int32_t record(fj_sim* sim, const Diagnostic& d) {
  sim->last_error = d;
  return code(d.status);
}

int32_t record(fj_sim* sim, Status s, const char* message) {
  sim->last_error.status = s;
  std::snprintf(sim->last_error.message, sizeof(sim->last_error.message), "%s", message);
  return code(s);
}

// The run stopped at this sample: say when and why.
int32_t record_stop(fj_sim* sim) {
  const ClosedLoop& loop = sim->loop;
  Diagnostic d;
  if (loop.stop_status() == Status::diverged) {
    flexjoint::fail(&d, Status::diverged,
                    "run stopped at t = %.6g s: state non-finite or beyond simulation.divergence_bound = %g",
                    loop.stopped_at(), loop.config().divergence_bound);
  } else {
    flexjoint::fail(&d, loop.stop_status(), "run stopped at t = %.6g s: the controller produced a non-finite u",
                    loop.stopped_at());
  }
  return record(sim, d);
}

void write_sample(const Sample& s, fj_sample* out) {
  out->t = s.t;
  copy_out(out->x, s.x);
  out->u = s.u;
  out->y_ref = s.y_ref;
  out->y_meas = s.y_meas;
  out->flags = s.flags;
  copy_out(out->z_hat, s.z_hat);
  copy_out(out->z_hat_true_params, s.z_hat_true_params);
  copy_out(out->theta_hat, s.theta_hat);
}

void nan_sample(double t, fj_sample* out) {
  out->t = t;
  for (int i = 0; i < 4; ++i) {
    out->x[i] = out->z_hat[i] = out->z_hat_true_params[i] = out->theta_hat[i] = kNan;
  }
  out->u = out->y_ref = out->y_meas = kNan;
  out->flags = 0;
}

// Every entry point runs its body through guard(): an escaping exception
// (none is expected: the core is noexcept) becomes FJ_ERR_INTERNAL.
template <typename F>
int32_t guard(fj_sim* sim, F&& body) noexcept {
  try {
    return body();
  } catch (const std::bad_alloc&) {
    if (sim != nullptr) record(sim, Status::allocation, "out of memory");
    return FJ_ERR_ALLOCATION;
  } catch (...) {
    if (sim != nullptr) record(sim, Status::internal, "unexpected internal exception");
    return FJ_ERR_INTERNAL;
  }
}

// Validated [I, J, K, Mgl] from a caller array.
int32_t read_params(const double* params, size_t len, PlantParams* out) {
  if (params == nullptr) return FJ_ERR_NULL_POINTER;
  if (len != 4) return FJ_ERR_BAD_LENGTH;
  out->link_inertia = params[0];
  out->motor_inertia = params[1];
  out->stiffness = params[2];
  out->gravity_torque = params[3];
  return code(out->validate(nullptr));
}

template <typename Map>
int32_t map_states(const double* params, size_t params_len, const double* in, size_t in_len, double* out,
                          size_t out_len, Map map) {
  PlantParams p;
  if (int32_t s = read_params(params, params_len, &p); s != FJ_OK) return s;
  if (in == nullptr || out == nullptr) return FJ_ERR_NULL_POINTER;
  if (in_len % 4 != 0 || out_len < in_len) return FJ_ERR_BAD_LENGTH;
  for (size_t i = 0; i < in_len; i += 4) {
    const flexjoint::Vec4 v(in[i], in[i + 1], in[i + 2], in[i + 3]);
    copy_out(out + i, map(v, p));
  }
  return FJ_OK;
}

}  // namespace

extern "C" {

const char* fj_status_string(int32_t status) {
  switch (status) {
    case FJ_OK: case FJ_DIVERGED: case FJ_CONTROLLER_FAULT: case FJ_MEASUREMENT_REJECTED:
    case FJ_ERR_NULL_POINTER: case FJ_ERR_BAD_LENGTH:
    case FJ_ERR_NOT_FINITE: case FJ_ERR_NON_POSITIVE: case FJ_ERR_NOT_HURWITZ: case FJ_ERR_TAU_BELOW_DT:
    case FJ_ERR_NEGATIVE: case FJ_ERR_BAD_KIND: case FJ_ERR_OUT_OF_RANGE: case FJ_ERR_ALLOCATION:
    case FJ_ERR_INTERNAL: case FJ_ERR_ABI_MISMATCH: case FJ_ERR_STOPPED:
      return flexjoint::status_string(static_cast<Status>(status));
    default:
      return "unknown status code";
  }
}

const char* fj_status_name(int32_t status) {
  switch (status) {
    case FJ_OK: return "ok";
    case FJ_DIVERGED: return "diverged";
    case FJ_CONTROLLER_FAULT: return "controller_fault";
    case FJ_MEASUREMENT_REJECTED: return "measurement_rejected";
    case FJ_ERR_NULL_POINTER: return "null_pointer";
    case FJ_ERR_BAD_LENGTH: return "bad_length";
    case FJ_ERR_NOT_FINITE: return "not_finite";
    case FJ_ERR_NON_POSITIVE: return "non_positive";
    case FJ_ERR_NOT_HURWITZ: return "not_hurwitz";
    case FJ_ERR_TAU_BELOW_DT: return "tau_below_dt";
    case FJ_ERR_NEGATIVE: return "negative";
    case FJ_ERR_BAD_KIND: return "bad_kind";
    case FJ_ERR_OUT_OF_RANGE: return "out_of_range";
    case FJ_ERR_ALLOCATION: return "allocation";
    case FJ_ERR_INTERNAL: return "internal";
    case FJ_ERR_ABI_MISMATCH: return "abi_mismatch";
    case FJ_ERR_STOPPED: return "stopped";
    default: return nullptr;
  }
}

const char* fj_version(void) { return flexjoint::kVersion; }

int32_t fj_abi_version(void) { return FJ_ABI_VERSION; }

int32_t fj_config_default(fj_config* cfg, size_t cfg_size) {
  if (cfg == nullptr) return FJ_ERR_NULL_POINTER;
  if (cfg_size != sizeof(fj_config)) return FJ_ERR_ABI_MISMATCH;
  return guard(nullptr, [&]() -> int32_t {
    *cfg = to_c(SimConfig{});
    return FJ_OK;
  });
}

int32_t fj_canonical_params(const double* params, size_t params_len, double* out, size_t out_len) {
  PlantParams p;
  if (int32_t s = read_params(params, params_len, &p); s != FJ_OK) return s;
  if (out == nullptr) return FJ_ERR_NULL_POINTER;
  if (out_len != 4) return FJ_ERR_BAD_LENGTH;
  const flexjoint::CanonicalParams c = flexjoint::CanonicalParams::from_plant(p);
  out[0] = c.a1;
  out[1] = c.a2;
  out[2] = c.a3;
  out[3] = c.b0;
  return FJ_OK;
}

int32_t fj_x_to_z(const double* params, size_t params_len, const double* x, size_t x_len, double* z,
                  size_t z_len) {
  return map_states(params, params_len, x, x_len, z, z_len,
                    [](const flexjoint::Vec4& v, const PlantParams& p) { return flexjoint::x_to_z(v, p); });
}

int32_t fj_z_to_x(const double* params, size_t params_len, const double* z, size_t z_len, double* x,
                  size_t x_len) {
  return map_states(params, params_len, z, z_len, x, x_len,
                    [](const flexjoint::Vec4& v, const PlantParams& p) { return flexjoint::z_to_x(v, p); });
}

int32_t fj_sim_create(const fj_config* cfg, size_t cfg_size, fj_sim** out, char* err, size_t err_len) {
  auto say = [&](int32_t status, const char* msg) {
    if (err != nullptr && err_len > 0) std::snprintf(err, err_len, "%s", msg);
    return status;
  };
  if (out == nullptr) return say(FJ_ERR_NULL_POINTER, "fj_sim_create: out is NULL");
  *out = nullptr;
  if (cfg == nullptr) return say(FJ_ERR_NULL_POINTER, "fj_sim_create: cfg is NULL");
  if (cfg_size != sizeof(fj_config))
    return say(FJ_ERR_ABI_MISMATCH, "fj_sim_create: cfg_size differs from sizeof(fj_config) of the library");
  return guard(nullptr, [&]() -> int32_t {
    fj_sim* sim = new (std::nothrow) fj_sim();
    if (sim == nullptr) return say(FJ_ERR_ALLOCATION, "fj_sim_create: out of memory");
    Diagnostic d;
    const Status s = sim->loop.configure(to_cpp(*cfg), &d);
    if (s != Status::ok) {
      delete sim;
      return say(code(s), d.message);
    }
    *out = sim;
    return FJ_OK;
  });
}

int32_t fj_sim_destroy(fj_sim* sim) {
  delete sim;
  return FJ_OK;
}

int32_t fj_sim_configure(fj_sim* sim, const fj_config* cfg, size_t cfg_size) {
  if (sim == nullptr) return FJ_ERR_NULL_POINTER;
  if (cfg == nullptr) return record(sim, Status::null_pointer, "fj_sim_configure: cfg is NULL");
  if (cfg_size != sizeof(fj_config))
    return record(sim, Status::abi_mismatch, "fj_sim_configure: cfg_size differs from sizeof(fj_config)");
  return guard(sim, [&]() -> int32_t {
    Diagnostic d;
    const Status s = sim->loop.configure(to_cpp(*cfg), &d);
    if (s != Status::ok) return record(sim, d);
    sim->last_error.clear();
    return FJ_OK;
  });
}

int32_t fj_sim_get_config(const fj_sim* sim, fj_config* cfg, size_t cfg_size) {
  if (sim == nullptr || cfg == nullptr) return FJ_ERR_NULL_POINTER;
  if (cfg_size != sizeof(fj_config)) return FJ_ERR_ABI_MISMATCH;
  *cfg = to_c(sim->loop.config());
  return FJ_OK;
}

int32_t fj_sim_reset(fj_sim* sim) {
  if (sim == nullptr) return FJ_ERR_NULL_POINTER;
  sim->loop.reset();
  sim->last_error.clear();
  return FJ_OK;
}

int32_t fj_sim_set_plant_params(fj_sim* sim, const double* params, size_t len) {
  if (sim == nullptr) return FJ_ERR_NULL_POINTER;
  if (params == nullptr) return record(sim, Status::null_pointer, "fj_sim_set_plant_params: params is NULL");
  if (len != 4)
    return record(sim, Status::bad_length, "fj_sim_set_plant_params: params must hold 4 values [I, J, K, Mgl]");
  PlantParams p;
  p.link_inertia = params[0];
  p.motor_inertia = params[1];
  p.stiffness = params[2];
  p.gravity_torque = params[3];
  Diagnostic d;
  if (sim->loop.set_plant_params(p, &d) != Status::ok) return record(sim, d);
  return FJ_OK;
}

int32_t fj_sim_set_controller(fj_sim* sim, const fj_controller_config* cfg, size_t cfg_size) {
  if (sim == nullptr) return FJ_ERR_NULL_POINTER;
  if (cfg == nullptr) return record(sim, Status::null_pointer, "fj_sim_set_controller: cfg is NULL");
  if (cfg_size != sizeof(fj_controller_config))
    return record(sim, Status::abi_mismatch,
                  "fj_sim_set_controller: cfg_size differs from sizeof(fj_controller_config)");
  return guard(sim, [&]() -> int32_t {
    Diagnostic d;
    if (sim->loop.set_controller(to_cpp(*cfg), &d) != Status::ok) return record(sim, d);
    return FJ_OK;
  });
}

int32_t fj_sim_step(fj_sim* sim, fj_sample* out, size_t out_size) {
  if (sim == nullptr) return FJ_ERR_NULL_POINTER;
  if (out != nullptr && out_size != sizeof(fj_sample))
    return record(sim, Status::abi_mismatch, "fj_sim_step: out_size differs from sizeof(fj_sample)");
  const double t = sim->loop.time();
  Sample s;
  const Status st = sim->loop.step(&s);
  if (st == Status::ok) {
    if (out != nullptr) write_sample(s, out);
    return FJ_OK;
  }
  if (out != nullptr) nan_sample(t, out);
  if (st == Status::stopped)
    return record(sim, st, "fj_sim_step: the run has stopped (diverged or faulted); call fj_sim_reset");
  return record_stop(sim);
}

int32_t fj_sim_run(fj_sim* sim, size_t n_steps, const fj_run_buffers* b, size_t buffers_size, size_t* n_valid) {
  if (sim == nullptr) return FJ_ERR_NULL_POINTER;
  if (b == nullptr) return record(sim, Status::null_pointer, "fj_sim_run: buffers is NULL");
  if (buffers_size != sizeof(fj_run_buffers))
    return record(sim, Status::abi_mismatch, "fj_sim_run: buffers_size differs from sizeof(fj_run_buffers)");
  if (n_valid != nullptr) *n_valid = 0;
  struct Field {
    const void* ptr;
    size_t len;
    size_t width;
    const char* name;
  };
  const Field fields[] = {{b->t, b->t_len, 1, "t"},
                          {b->x, b->x_len, 4, "x"},
                          {b->u, b->u_len, 1, "u"},
                          {b->y_ref, b->y_ref_len, 1, "y_ref"},
                          {b->z_hat, b->z_hat_len, 4, "z_hat"},
                          {b->z_hat_true_params, b->z_hat_true_params_len, 4, "z_hat_true_params"},
                          {b->theta_hat, b->theta_hat_len, 4, "theta_hat"},
                          {b->status, b->status_len, 1, "status"},
                          {b->y_meas, b->y_meas_len, 1, "y_meas"},
                          {b->flags, b->flags_len, 1, "flags"}};
  for (const Field& f : fields) {
    if (f.ptr == nullptr && f.len != 0) {
      Diagnostic d;
      flexjoint::fail(&d, Status::null_pointer, "fj_sim_run: buffer %s is NULL but its length is %zu", f.name, f.len);
      return record(sim, d);
    }
    if (f.ptr != nullptr && (n_steps > f.len / f.width)) {
      Diagnostic d;
      flexjoint::fail(&d, Status::bad_length, "fj_sim_run: buffer %s holds %zu values, %zu steps need %zu", f.name,
                      f.len, n_steps, n_steps * f.width);
      return record(sim, d);
    }
  }
  if (sim->loop.stopped())
    return record(sim, Status::stopped, "fj_sim_run: the run has stopped (diverged or faulted); call fj_sim_reset");
  // The batch loop (ClosedLoop::run_into, every stage inlined) scatters each
  // sample into the caller's arrays; the estimates are computed only when
  // one of their arrays is given.
  const bool estimates = b->z_hat != nullptr || b->z_hat_true_params != nullptr || b->theta_hat != nullptr;
  size_t i = 0;
  const Status st = sim->loop.run_into(
      n_steps, estimates,
      [b](std::size_t k, const Sample& s) noexcept {
        if (b->t) b->t[k] = s.t;
        if (b->x) copy_out(b->x + 4 * k, s.x);
        if (b->u) b->u[k] = s.u;
        if (b->y_ref) b->y_ref[k] = s.y_ref;
        if (b->z_hat) copy_out(b->z_hat + 4 * k, s.z_hat);
        if (b->z_hat_true_params) copy_out(b->z_hat_true_params + 4 * k, s.z_hat_true_params);
        if (b->theta_hat) copy_out(b->theta_hat + 4 * k, s.theta_hat);
        if (b->status) b->status[k] = FJ_OK;
        if (b->y_meas) b->y_meas[k] = s.y_meas;
        if (b->flags) b->flags[k] = s.flags;
      },
      &i);
  if (st != Status::ok) {
    // Fill the rest: NaN, the stop code, times continuing on the grid (the
    // loop's time is the stopped sample's).
    const double t = sim->loop.time();
    for (size_t j = i; j < n_steps; ++j) {
      const double tj = t + static_cast<double>(j - i) * sim->loop.config().dt;
      if (b->t) b->t[j] = tj;
      if (b->x) for (int c = 0; c < 4; ++c) b->x[4 * j + c] = kNan;
      if (b->u) b->u[j] = kNan;
      if (b->y_ref) b->y_ref[j] = kNan;
      if (b->z_hat) for (int c = 0; c < 4; ++c) b->z_hat[4 * j + c] = kNan;
      if (b->z_hat_true_params) for (int c = 0; c < 4; ++c) b->z_hat_true_params[4 * j + c] = kNan;
      if (b->theta_hat) for (int c = 0; c < 4; ++c) b->theta_hat[4 * j + c] = kNan;
      if (b->status) b->status[j] = code(st);
      if (b->y_meas) b->y_meas[j] = kNan;
      if (b->flags) b->flags[j] = 0;
    }
    record_stop(sim);
  }
  if (n_valid != nullptr) *n_valid = i;
  return code(st);
}

int32_t fj_sim_time(const fj_sim* sim, double* t) {
  if (sim == nullptr || t == nullptr) return FJ_ERR_NULL_POINTER;
  *t = sim->loop.time();
  return FJ_OK;
}

int32_t fj_sim_stopped_at(const fj_sim* sim, double* t) {
  if (sim == nullptr || t == nullptr) return FJ_ERR_NULL_POINTER;
  *t = sim->loop.stopped_at();
  return FJ_OK;
}

const char* fj_sim_last_error(const fj_sim* sim) {
  if (sim == nullptr) return "NULL handle";
  return sim->last_error.message;
}


}  // extern "C"

// ---- controller component ---------------------------------------------------
// (declared extern "C" in flexjoint.h, so these definitions have C linkage)

namespace {

// The magic word is read and cleared through volatile: its clearing happens
// as the object's lifetime ends, a store the compiler could otherwise drop.
bool live(const fj_ctrl* c) {
  return c != nullptr && *static_cast<const volatile std::uint32_t*>(&c->magic) == fj_ctrl::kMagic;
}

void end(fj_ctrl* c) {
  volatile std::uint32_t* magic = &c->magic;
  c->~fj_ctrl();
  *magic = 0;
}

int32_t record(fj_ctrl* c, const Diagnostic& d) {
  c->last_error = d;
  return code(d.status);
}

int32_t record(fj_ctrl* c, Status s, const char* message) {
  c->last_error.status = s;
  std::snprintf(c->last_error.message, sizeof(c->last_error.message), "%s", message);
  return code(s);
}

flexjoint::ControllerSetup to_cpp(const fj_ctrl_config& c) {
  flexjoint::ControllerSetup r;
  r.dt = c.dt;
  r.model = to_cpp(c.model);
  r.controller = to_cpp(c.controller);
  return r;
}

fj_ctrl_config to_c(const flexjoint::ControllerSetup& s) {
  fj_ctrl_config r;
  std::memset(&r, 0, sizeof(r));
  r.dt = s.dt;
  r.model = to_c(s.model);
  r.controller = to_c(s.controller);
  return r;
}

void write_output(const flexjoint::Controller& c, const flexjoint::ControllerOutput& o, fj_ctrl_output* out) {
  flexjoint::ControllerOutput full = o;
  c.fill_diagnostics(&full);
  out->u = o.u;
  out->flags = o.flags;
  out->status = code(o.status);
  copy_out(out->theta_hat, full.theta_hat);
  copy_out(out->z_hat, full.z_hat);
  copy_out(out->surfaces, full.surfaces);
}


}  // namespace

int32_t fj_ctrl_config_default(fj_ctrl_config* cfg, size_t cfg_size) {
  if (cfg == nullptr) return FJ_ERR_NULL_POINTER;
  if (cfg_size != sizeof(fj_ctrl_config)) return FJ_ERR_ABI_MISMATCH;
  return guard(nullptr, [&]() -> int32_t {
    *cfg = to_c(flexjoint::ControllerSetup{});
    return FJ_OK;
  });
}

int32_t fj_ctrl_size(size_t* bytes, size_t* align) {
  if (bytes != nullptr) *bytes = sizeof(fj_ctrl);
  if (align != nullptr) *align = alignof(fj_ctrl);
  return FJ_OK;
}

int32_t fj_ctrl_init(void* mem, size_t mem_len, const fj_ctrl_config* cfg, size_t cfg_size, fj_ctrl** out,
                     char* err, size_t err_len) {
  auto say = [&](int32_t status, const char* msg) {
    if (err != nullptr && err_len > 0) std::snprintf(err, err_len, "%s", msg);
    return status;
  };
  if (out == nullptr) return say(FJ_ERR_NULL_POINTER, "fj_ctrl_init: out is NULL");
  *out = nullptr;
  if (mem == nullptr) return say(FJ_ERR_NULL_POINTER, "fj_ctrl_init: mem is NULL");
  if (cfg == nullptr) return say(FJ_ERR_NULL_POINTER, "fj_ctrl_init: cfg is NULL");
  if (cfg_size != sizeof(fj_ctrl_config))
    return say(FJ_ERR_ABI_MISMATCH, "fj_ctrl_init: cfg_size differs from sizeof(fj_ctrl_config) of the library");
  if (mem_len < sizeof(fj_ctrl)) {
    char msg[160];
    std::snprintf(msg, sizeof(msg), "fj_ctrl_init: mem_len = %zu bytes, the controller needs %zu (fj_ctrl_size)",
                  mem_len, sizeof(fj_ctrl));
    return say(FJ_ERR_BAD_LENGTH, msg);
  }
  if (reinterpret_cast<std::uintptr_t>(mem) % alignof(fj_ctrl) != 0) {
    char msg[160];
    std::snprintf(msg, sizeof(msg), "fj_ctrl_init: mem is not aligned to %zu bytes (fj_ctrl_size)",
                  alignof(fj_ctrl));
    return say(FJ_ERR_OUT_OF_RANGE, msg);
  }
  return guard(nullptr, [&]() -> int32_t {
    const flexjoint::ControllerSetup setup = to_cpp(*cfg);
    Diagnostic d;
    if (const Status s = setup.validate(&d); s != Status::ok) return say(code(s), d.message);
    fj_ctrl* c = new (mem) fj_ctrl();
    const Status s = c->controller.configure(setup, &d);
    if (s != Status::ok) {
      end(c);
      return say(code(s), d.message);
    }
    c->owned = false;
    *out = c;
    return FJ_OK;
  });
}

int32_t fj_ctrl_create(const fj_ctrl_config* cfg, size_t cfg_size, fj_ctrl** out, char* err, size_t err_len) {
  auto say = [&](int32_t status, const char* msg) {
    if (err != nullptr && err_len > 0) std::snprintf(err, err_len, "%s", msg);
    return status;
  };
  if (out == nullptr) return say(FJ_ERR_NULL_POINTER, "fj_ctrl_create: out is NULL");
  *out = nullptr;
  if (cfg == nullptr) return say(FJ_ERR_NULL_POINTER, "fj_ctrl_create: cfg is NULL");
  if (cfg_size != sizeof(fj_ctrl_config))
    return say(FJ_ERR_ABI_MISMATCH, "fj_ctrl_create: cfg_size differs from sizeof(fj_ctrl_config) of the library");
  return guard(nullptr, [&]() -> int32_t {
    void* mem = ::operator new(sizeof(fj_ctrl), std::align_val_t(alignof(fj_ctrl)), std::nothrow);
    if (mem == nullptr) return say(FJ_ERR_ALLOCATION, "fj_ctrl_create: out of memory");
    fj_ctrl* c = nullptr;
    const int32_t s = fj_ctrl_init(mem, sizeof(fj_ctrl), cfg, cfg_size, &c, err, err_len);
    if (s != FJ_OK) {
      ::operator delete(mem, std::align_val_t(alignof(fj_ctrl)));
      return s;
    }
    c->owned = true;
    *out = c;
    return FJ_OK;
  });
}

int32_t fj_ctrl_destroy(fj_ctrl* ctrl) {
  if (ctrl == nullptr) return FJ_OK;
  if (!live(ctrl)) return FJ_ERR_NULL_POINTER;
  const bool owned = ctrl->owned;
  end(ctrl);
  if (owned) ::operator delete(static_cast<void*>(ctrl), std::align_val_t(alignof(fj_ctrl)));
  return FJ_OK;
}

int32_t fj_ctrl_configure(fj_ctrl* ctrl, const fj_ctrl_config* cfg, size_t cfg_size) {
  if (!live(ctrl)) return FJ_ERR_NULL_POINTER;
  if (cfg == nullptr) return record(ctrl, Status::null_pointer, "fj_ctrl_configure: cfg is NULL");
  if (cfg_size != sizeof(fj_ctrl_config))
    return record(ctrl, Status::abi_mismatch, "fj_ctrl_configure: cfg_size differs from sizeof(fj_ctrl_config)");
  return guard(nullptr, [&]() -> int32_t {
    Diagnostic d;
    if (ctrl->controller.configure(to_cpp(*cfg), &d) != Status::ok) return record(ctrl, d);
    ctrl->last_error.clear();
    return FJ_OK;
  });
}

int32_t fj_ctrl_get_config(const fj_ctrl* ctrl, fj_ctrl_config* cfg, size_t cfg_size) {
  if (!live(ctrl) || cfg == nullptr) return FJ_ERR_NULL_POINTER;
  if (cfg_size != sizeof(fj_ctrl_config)) return FJ_ERR_ABI_MISMATCH;
  *cfg = to_c(ctrl->controller.setup());
  return FJ_OK;
}

int32_t fj_ctrl_reset(fj_ctrl* ctrl) {
  if (!live(ctrl)) return FJ_ERR_NULL_POINTER;
  ctrl->controller.reset();
  ctrl->last_error.clear();
  return FJ_OK;
}

int32_t fj_ctrl_step(fj_ctrl* ctrl, const fj_ctrl_input* in, size_t in_size, fj_ctrl_output* out,
                     size_t out_size) {
  if (!live(ctrl)) return FJ_ERR_NULL_POINTER;
  if (in == nullptr || out == nullptr)
    return record(ctrl, Status::null_pointer, "fj_ctrl_step: in and out must not be NULL");
  if (in_size != sizeof(fj_ctrl_input) || out_size != sizeof(fj_ctrl_output))
    return record(ctrl, Status::abi_mismatch,
                  "fj_ctrl_step: in_size / out_size differ from sizeof(fj_ctrl_input) / sizeof(fj_ctrl_output)");
  flexjoint::ControllerInput ci;
  ci.y = in->y;
  copy_in(ci.x, in->x);
  for (int m = 0; m < 5; ++m) ci.yd[m] = in->y_ref[m];
  flexjoint::ControllerOutput co;
  const Status s = ctrl->controller.step(ci, &co);
  write_output(ctrl->controller, co, out);
  if (s == Status::not_finite) {
    Diagnostic d;
    flexjoint::fail(&d, s, "fj_ctrl_step: a reference value y_ref[0..%d] is not finite",
                    ctrl->controller.reference_order());
    return record(ctrl, d);
  }
  if (s == Status::controller_fault)
    return record(ctrl, s, "fj_ctrl_step: the controller produced a non-finite u (u = 0); call fj_ctrl_reset");
  return code(s);
}

int32_t fj_ctrl_run(fj_ctrl* ctrl, size_t n, const fj_ctrl_run_buffers* b, size_t buffers_size, size_t* n_done) {
  if (!live(ctrl)) return FJ_ERR_NULL_POINTER;
  if (n_done != nullptr) *n_done = 0;
  if (b == nullptr) return record(ctrl, Status::null_pointer, "fj_ctrl_run: buffers is NULL");
  if (buffers_size != sizeof(fj_ctrl_run_buffers))
    return record(ctrl, Status::abi_mismatch, "fj_ctrl_run: buffers_size differs from sizeof(fj_ctrl_run_buffers)");
  flexjoint::Controller& c = ctrl->controller;
  const bool full = c.reads_full_state();
  const int order = c.reference_order();
  Diagnostic d;
  if (b->y_ref_order < order || b->y_ref_order > 4) {
    flexjoint::fail(&d, Status::out_of_range, "fj_ctrl_run: y_ref_order = %d, kind %s needs %d..4",
                    static_cast<int>(b->y_ref_order), flexjoint::controller_kind_name(c.kind()), order);
    return record(ctrl, d);
  }
  const size_t width = static_cast<size_t>(b->y_ref_order) + 1;
  struct Field {
    const void* ptr;
    size_t len;
    size_t per_sample;
    bool required;
    const char* name;
  };
  const Field fields[] = {{b->y, b->y_len, 1, !full, "y"},
                          {b->x, b->x_len, 4, full, "x"},
                          {b->y_ref, b->y_ref_len, width, true, "y_ref"},
                          {b->u, b->u_len, 1, false, "u"},
                          {b->status, b->status_len, 1, false, "status"},
                          {b->flags, b->flags_len, 1, false, "flags"},
                          {b->theta_hat, b->theta_hat_len, 4, false, "theta_hat"},
                          {b->z_hat, b->z_hat_len, 4, false, "z_hat"},
                          {b->surfaces, b->surfaces_len, 4, false, "surfaces"}};
  for (const Field& f : fields) {
    if (f.ptr == nullptr && (f.len != 0 || (f.required && n > 0))) {
      flexjoint::fail(&d, Status::null_pointer, "fj_ctrl_run: %s is NULL%s", f.name,
                      f.required ? " (the kind reads it)" : " but its length is not 0");
      return record(ctrl, d);
    }
    if (f.ptr != nullptr && n > f.len / f.per_sample) {
      flexjoint::fail(&d, Status::bad_length, "fj_ctrl_run: %s holds %zu values, %zu samples need %zu", f.name,
                      f.len, n, n * f.per_sample);
      return record(ctrl, d);
    }
  }
  for (size_t i = 0; i < n; ++i) {
    for (int m = 0; m <= order; ++m) {
      if (!std::isfinite(b->y_ref[i * width + static_cast<size_t>(m)])) {
        flexjoint::fail(&d, Status::not_finite, "fj_ctrl_run: y_ref[%zu][%d] is not finite", i, m);
        return record(ctrl, d);
      }
    }
  }
  bool faulted = false, rejected = false;
  flexjoint::ControllerInput ci;
  flexjoint::ControllerOutput co;
  const bool diagnostics = b->theta_hat != nullptr || b->z_hat != nullptr || b->surfaces != nullptr;
  for (size_t i = 0; i < n; ++i) {
    if (full) {
      for (int j = 0; j < 4; ++j) ci.x(j) = b->x[4 * i + static_cast<size_t>(j)];
    } else {
      ci.y = b->y[i];
    }
    for (int m = 0; m <= order; ++m) ci.yd[m] = b->y_ref[i * width + static_cast<size_t>(m)];
    const Status s = c.step(ci, &co);
    faulted = faulted || s == Status::controller_fault;
    rejected = rejected || s == Status::measurement_rejected;
    if (b->u) b->u[i] = co.u;
    if (b->status) b->status[i] = code(s);
    if (b->flags) b->flags[i] = co.flags;
    if (diagnostics) {
      c.fill_diagnostics(&co);
      if (b->theta_hat) copy_out(b->theta_hat + 4 * i, co.theta_hat);
      if (b->z_hat) copy_out(b->z_hat + 4 * i, co.z_hat);
      if (b->surfaces) copy_out(b->surfaces + 4 * i, co.surfaces);
    }
  }
  if (n_done != nullptr) *n_done = n;
  if (faulted)
    return record(ctrl, Status::controller_fault,
                  "fj_ctrl_run: the controller produced a non-finite u at some sample (see status[])");
  return rejected ? FJ_MEASUREMENT_REJECTED : FJ_OK;
}

int32_t fj_ctrl_reference_order(const fj_ctrl* ctrl, int32_t* order) {
  if (!live(ctrl) || order == nullptr) return FJ_ERR_NULL_POINTER;
  *order = ctrl->controller.reference_order();
  return FJ_OK;
}

int32_t fj_ctrl_state_size(const fj_ctrl* ctrl, size_t* n) {
  if (!live(ctrl) || n == nullptr) return FJ_ERR_NULL_POINTER;
  *n = static_cast<size_t>(ctrl->controller.state_size());
  return FJ_OK;
}

int32_t fj_ctrl_get_state(const fj_ctrl* ctrl, double* state, size_t len) {
  if (!live(ctrl) || state == nullptr) return FJ_ERR_NULL_POINTER;
  if (len != static_cast<size_t>(ctrl->controller.state_size())) return FJ_ERR_BAD_LENGTH;
  ctrl->controller.get_state(state);
  return FJ_OK;
}

int32_t fj_ctrl_set_state(fj_ctrl* ctrl, const double* state, size_t len) {
  if (!live(ctrl)) return FJ_ERR_NULL_POINTER;
  if (state == nullptr) return record(ctrl, Status::null_pointer, "fj_ctrl_set_state: state is NULL");
  if (len > static_cast<size_t>(FJ_CTRL_MAX_STATE) * 1024u) {
    Diagnostic d;
    flexjoint::fail(&d, Status::bad_length, "controller state: expected %d values (got %zu)",
                    ctrl->controller.state_size(), len);
    return record(ctrl, d);
  }
  Diagnostic d;
  if (ctrl->controller.set_state(state, static_cast<int>(len), &d) != Status::ok) return record(ctrl, d);
  return FJ_OK;
}

const char* fj_ctrl_last_error(const fj_ctrl* ctrl) {
  if (ctrl == nullptr) return "NULL handle";
  if (!live(ctrl)) return "not a live controller (destroyed or never initialized)";
  return ctrl->last_error.message;
}
