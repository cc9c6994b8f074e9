// flexjoint C API: the calls without a handle: statuses, flags, versions, the output tables, the
// canonical form and the theta box of parameter ranges. The C enums (generated into flexjoint.h)
// and the C++ ones come from the same lists (status.def, kinds.def, flags.def): the static_asserts
// below compare them, list by list.
#include <cstring>

#include "c_api_internal.hpp"
#include "flexjoint/flags.def"
#include "flexjoint/kinds.def"
#include "flexjoint/outputs.def"
#include "flexjoint/status.def"

using flexjoint::PlantParams;
using flexjoint::Status;

#define FJ_X(C, name, value, message, doc) \
  static_assert(FJ_##C == static_cast<int>(Status::name), "C and C++ status " #name " differ");
FJ_STATUS_LIST(FJ_X)
#undef FJ_X
#define FJ_X(C, name, text, value, doc)                                                                     \
  static_assert(FJ_CONTROLLER_##C == static_cast<int>(flexjoint::ControllerKind::name), "kind " #name);
FJ_CONTROLLER_KIND_LIST(FJ_X)
#undef FJ_X
#define FJ_X(C, name, text, value, doc)                                                                     \
  static_assert(FJ_DISTURBANCE_##C == static_cast<int>(flexjoint::DisturbanceKind::name), "disturbance " #name);
FJ_DISTURBANCE_KIND_LIST(FJ_X)
#undef FJ_X
#define FJ_X(C, name, text, value, doc)                                                                     \
  static_assert(FJ_KFILTER_INIT_##C == static_cast<int>(flexjoint::KFilterInit::name), "kfilter_init " #name);
FJ_KFILTER_INIT_LIST(FJ_X)
#undef FJ_X
#define FJ_X(C, name, text, value, doc)                                                                     \
  static_assert(FJ_DOB_SENSOR_##C == static_cast<int>(flexjoint::DobSensor::name), "dob sensor " #name);
FJ_DOB_SENSOR_LIST(FJ_X)
#undef FJ_X
#define FJ_X(C, name, text, value, doc)                                                                     \
  static_assert(FJ_PLANT_SENSORS_##C == static_cast<int>(flexjoint::PlantSensors::name), "plant sensors " #name);
FJ_PLANT_SENSORS_LIST(FJ_X)
#undef FJ_X
#define FJ_X(C, name, text, value, doc)                                                                     \
  static_assert(FJ_REFERENCE_##C == static_cast<int>(flexjoint::ReferenceKind::name), "reference kind " #name);
FJ_REFERENCE_KIND_LIST(FJ_X)
#undef FJ_X
#define FJ_X(C, name, text, value, doc)                                                                     \
  static_assert(FJ_TRAJ_FEASIBILITY_##C == static_cast<int>(flexjoint::Feasibility::name), "feasibility " #name);
FJ_TRAJ_FEASIBILITY_LIST(FJ_X)
#undef FJ_X
#define FJ_X(C, name, bit, doc) static_assert(FJ_FLAG_##C == flexjoint::flag::name, "flag " #name);
FJ_FLAG_LIST(FJ_X)
#undef FJ_X
static_assert(FJ_MAX_SINE_TERMS == flexjoint::kMaxSineTerms, "sine-term capacity differs");
static_assert(FJ_MAX_PLANT_CHANGES == flexjoint::kMaxPlantChanges, "plant-change capacity differs");

namespace {

// The C identifier of a status starts with ERR_ exactly when the code is negative (Python derives its
// constants' names from fj_status_name and the sign).
constexpr bool err_prefix_matches(const char* c, int value) {
  const bool err = c[0] == 'E' && c[1] == 'R' && c[2] == 'R' && c[3] == '_';
  return err == (value < 0);
}
#define FJ_X(C, name, value, message, doc) \
  static_assert(err_prefix_matches(#C, value), "status " #C ": ERR_ exactly for negative codes");
FJ_STATUS_LIST(FJ_X)
#undef FJ_X

constexpr int32_t kStatusCodes[] = {
#define FJ_X(C, name, value, message, doc) value,
    FJ_STATUS_LIST(FJ_X)
#undef FJ_X
};

struct FlagRow {
  int32_t bit;
  const char* name;
  const char* doc;
};
constexpr FlagRow kFlags[] = {
#define FJ_X(C, name, bit, doc) {bit, #name, doc},
    FJ_FLAG_LIST(FJ_X)
#undef FJ_X
};

constexpr std::size_t kNone = static_cast<std::size_t>(-1);
#define FJ_IS_INT_double 0
#define FJ_IS_INT_int32_t 1
#define FJ_SAMPLE_OFFSET_1(name) offsetof(fj_sample, name)
#define FJ_SAMPLE_OFFSET_0(name) kNone
#define FJ_X(name, type, cols, fill, in_sample, estimate, unit, minor, doc) \
  {#name, FJ_IS_INT_##type, cols, FJ_SAMPLE_OFFSET_##in_sample(name), offsetof(fj_run_buffers, name), unit, doc, minor},
const fj_output_info kSimOutputs[] = {FJ_SIM_OUTPUT_LIST(FJ_X)};
#undef FJ_X
#define FJ_X(name, type, cols, diagnostic, unit, minor, doc) \
  {#name, FJ_IS_INT_##type, cols, offsetof(fj_ctrl_output, name), offsetof(fj_ctrl_run_buffers, name), unit, doc, minor},
const fj_output_info kCtrlOutputs[] = {FJ_CTRL_OUTPUT_LIST(FJ_X)};
#undef FJ_X

// Validated [I, J, K, Mgl] from a caller array.
int32_t read_params(const double* params, size_t len, PlantParams* out) {
  if (params == nullptr) return FJ_ERR_NULL_POINTER;
  if (len != 4) return FJ_ERR_BAD_LENGTH;
  out->link_inertia = params[0];
  out->motor_inertia = params[1];
  out->stiffness = params[2];
  out->gravity_torque = params[3];
  return fjc::code(out->validate(nullptr));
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
    const flexjoint::Vec4 r = map(v, p);
    for (int j = 0; j < 4; ++j) out[i + static_cast<size_t>(j)] = r(j);
  }
  return FJ_OK;
}

}  // namespace

extern "C" {

const char* fj_status_string(int32_t status) {
  switch (status) {
#define FJ_X(C, name, value, message, doc) case FJ_##C:
    FJ_STATUS_LIST(FJ_X)
#undef FJ_X
    return flexjoint::status_string(static_cast<Status>(status));
    default: return "unknown status code";
  }
}

const char* fj_status_name(int32_t status) {
  switch (status) {
#define FJ_X(C, name, value, message, doc) \
  case FJ_##C: return #name;
    FJ_STATUS_LIST(FJ_X)
#undef FJ_X
    default: return nullptr;
  }
}

int32_t fj_status_count(size_t* n) {
  if (n == nullptr) return FJ_ERR_NULL_POINTER;
  *n = sizeof(kStatusCodes) / sizeof(kStatusCodes[0]);
  return FJ_OK;
}

int32_t fj_status_at(size_t i, int32_t* code) {
  if (code == nullptr) return FJ_ERR_NULL_POINTER;
  if (i >= sizeof(kStatusCodes) / sizeof(kStatusCodes[0])) return FJ_ERR_OUT_OF_RANGE;
  *code = kStatusCodes[i];
  return FJ_OK;
}

int32_t fj_flag_count(size_t* n) {
  if (n == nullptr) return FJ_ERR_NULL_POINTER;
  *n = sizeof(kFlags) / sizeof(kFlags[0]);
  return FJ_OK;
}

int32_t fj_flag_at(size_t i, int32_t* bit, const char** name, const char** doc) {
  if (i >= sizeof(kFlags) / sizeof(kFlags[0])) return FJ_ERR_OUT_OF_RANGE;
  if (bit != nullptr) *bit = kFlags[i].bit;
  if (name != nullptr) *name = kFlags[i].name;
  if (doc != nullptr) *doc = kFlags[i].doc;
  return FJ_OK;
}

const char* fj_version(void) { return flexjoint::kVersion; }

int32_t fj_abi_version(void) { return FJ_ABI_VERSION; }

int32_t fj_abi_minor(void) { return FJ_ABI_MINOR; }

int32_t fj_output_count(int32_t set, size_t* n) {
  if (n == nullptr) return FJ_ERR_NULL_POINTER;
  if (set == FJ_OUTPUTS_SIM) {
    *n = sizeof(kSimOutputs) / sizeof(kSimOutputs[0]);
  } else if (set == FJ_OUTPUTS_CTRL) {
    *n = sizeof(kCtrlOutputs) / sizeof(kCtrlOutputs[0]);
  } else {
    return FJ_ERR_OUT_OF_RANGE;
  }
  return FJ_OK;
}

int32_t fj_output_at(int32_t set, size_t i, fj_output_info* info, size_t info_size) {
  if (info == nullptr) return FJ_ERR_NULL_POINTER;
  if (!fjc::known_size(FJ_STRUCT_OUTPUT_INFO, info_size, nullptr, nullptr, nullptr)) return FJ_ERR_ABI_MISMATCH;
  size_t n = 0;
  if (const int32_t s = fj_output_count(set, &n); s != FJ_OK) return s;
  if (i >= n) return FJ_ERR_OUT_OF_RANGE;
  fjc::write_prefix(set == FJ_OUTPUTS_SIM ? kSimOutputs[i] : kCtrlOutputs[i], info, info_size);
  return FJ_OK;
}

int32_t fj_theta_box(const double* ranges, size_t ranges_len, double* box, size_t box_len) {
  if (ranges == nullptr || box == nullptr) return FJ_ERR_NULL_POINTER;
  if (ranges_len != 8 || box_len != 8) return FJ_ERR_BAD_LENGTH;
  flexjoint::ParameterRanges r;
  for (int i = 0; i < 4; ++i) {
    r.lo(i) = ranges[2 * i];
    r.hi(i) = ranges[2 * i + 1];
  }
  if (const Status s = r.validate(nullptr); s != Status::ok) return fjc::code(s);
  flexjoint::Vec4 lo, hi;
  r.theta_box(&lo, &hi);
  for (int i = 0; i < 4; ++i) {
    box[2 * i] = lo(i);
    box[2 * i + 1] = hi(i);
  }
  return FJ_OK;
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

}  // extern "C"
