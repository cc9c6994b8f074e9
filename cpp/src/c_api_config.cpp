// flexjoint C API: the configuration. Everything here is generated from the key table
// (flexjoint/config_keys.def) by the preprocessor: the conversions fj_config <-> SimConfig, the
// runtime table (fj_key_count, fj_key_at, fj_key_find), the key-value access (fj_config_set_* /
// get_*), the defaults (fj_config_default: the table applied to a default SimConfig) and the known
// sizes of every struct of the ABI (from the minors of the rows of the key and output tables), and the
// presets (flexjoint/presets.def, generated from the shipped TOML files: fj_config_preset, fj_preset_*).
// Validation is not here: it is the core's (SimConfig::validate and what it calls), except the one
// check of the mapping that lives here, controller.parameter_ranges (to_sim_config).
#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <type_traits>

#include "c_api_internal.hpp"
#include "flexjoint/config_keys.def"
#include "flexjoint/outputs.def"
#include "flexjoint/presets.def"

using flexjoint::SimConfig;

namespace fjc {
namespace {

// ---- member copies (the element conversions of the generated code) -------------------------------
template <typename D, typename S>
std::enable_if_t<std::is_arithmetic_v<S> || std::is_enum_v<S>> load(D& d, const S& s) noexcept {
  d = static_cast<D>(s);
}
template <int N>
void load(Eigen::Matrix<double, N, 1>& d, const double (&s)[N]) noexcept {
  for (int i = 0; i < N; ++i) d(i) = s[i];
}
template <std::size_t N>
void load(double (&d)[N], const double (&s)[N]) noexcept {
  for (std::size_t i = 0; i < N; ++i) d[i] = s[i];
}
template <typename C, typename S>
std::enable_if_t<std::is_arithmetic_v<S> || std::is_enum_v<S>> store(C& c, const S& s) noexcept {
  c = static_cast<C>(s);
}
template <int N>
void store(double (&c)[N], const Eigen::Matrix<double, N, 1>& s) noexcept {
  for (int i = 0; i < N; ++i) c[i] = s(i);
}
template <std::size_t N>
void store(double (&c)[N], const double (&s)[N]) noexcept {
  for (std::size_t i = 0; i < N; ++i) c[i] = s[i];
}

template <std::size_t N>
void load(flexjoint::MoveColumn d, const double (&s)[N]) noexcept {
  static_assert(N == flexjoint::kMaxMoves, "a move list holds kMaxMoves values");
  for (std::size_t i = 0; i < N; ++i) d.moves[i].*d.field = s[i];
}
template <std::size_t N>
void store(double (&c)[N], flexjoint::ConstMoveColumn s) noexcept {
  static_assert(N == flexjoint::kMaxMoves, "a move list holds kMaxMoves values");
  for (std::size_t i = 0; i < N; ++i) c[i] = s.moves[i].*s.field;
}

// ---- fj_config -> SimConfig: one statement per row --------------------------------------------------
#define FJ_IN_PLAIN(m, acc, aux) load(s.acc, c.m);
#define FJ_IN_DOUBLE FJ_IN_PLAIN
#define FJ_IN_OPTIONAL FJ_IN_PLAIN
#define FJ_IN_INT32 FJ_IN_PLAIN
#define FJ_IN_UINT64 FJ_IN_PLAIN
#define FJ_IN_ENUM FJ_IN_PLAIN
#define FJ_IN_COUNT FJ_IN_PLAIN
#define FJ_IN_LIST FJ_IN_PLAIN
#define FJ_IN_PAIRS(m, acc, aux)  \
  for (int i = 0; i < 4; ++i) {   \
    s.acc(i) = c.m[i][0];         \
    s.aux(i) = c.m[i][1];         \
  }
#define FJ_IN_RANGES(m, acc, aux) /* mapped in to_sim_config */
#define FJ_IN_CHANGES(m, acc, aux)                          \
  for (int i = 0; i < FJ_MAX_PLANT_CHANGES; ++i) {          \
    s.acc[i].time = c.m[i].t;                               \
    s.acc[i].mask = c.m[i].mask;                            \
    s.acc[i].params.link_inertia = c.m[i].I;                \
    s.acc[i].params.motor_inertia = c.m[i].J;               \
    s.acc[i].params.stiffness = c.m[i].K;                   \
    s.acc[i].params.gravity_torque = c.m[i].Mgl;            \
  }
#define FJ_IN_HOST_DOUBLE(m, acc, aux)
#define FJ_IN_HOST_INT(m, acc, aux)
#define FJ_X(type, path, m, n, acc, aux, unit, range, use, minor, doc) FJ_IN_##type(m, acc, aux)

SimConfig generated_to_sim(const fj_config& c) noexcept {
  SimConfig s;
  FJ_CONFIG_KEY_LIST(FJ_X)
  return s;
}
#undef FJ_X

// ---- fj_config -> ControllerSetup: the controller's rows only, straight from the caller's struct ----
// fj_ctrl_init / init_exported / configure read the rows whose SimConfig member lies in dt, plant or
// controller (what setup_of took from a SimConfig; the selection is by the member's name, so a new row
// there is read without a change here) into the ControllerSetup, each row from the caller's struct
// when it holds it (an older caller's smaller struct: the rest from the defaults). No fj_config and no
// SimConfig is copied on the stack (a firmware's init: issue 23, the 4 kB of stack).
constexpr bool starts_with(const char* s, const char* prefix) noexcept {
  for (; *prefix != '\0'; ++s, ++prefix)
    if (*s != *prefix) return false;
  return true;
}
constexpr bool controller_row(const char* acc) noexcept {
  return (starts_with(acc, "dt") && acc[2] == '\0') || starts_with(acc, "plant.") || starts_with(acc, "controller.");
}
// Every row the key table marks as read by both handles is one the controller reads (the `use` column
// and the selection agree; controller.parameter_ranges, RANGES, is mapped by to_controller_setup).
#define FJ_USE_IS_both(type, acc) \
  static_assert(controller_row(#acc) || starts_with(#type, "RANGES"), "a row of use = both outside dt, plant, controller");
#define FJ_USE_IS_sim(type, acc)
#define FJ_USE_IS_host(type, acc)
#define FJ_X(type, path, m, n, acc, aux, unit, range, use, minor, doc) FJ_USE_IS_##use(type, acc)
FJ_CONFIG_KEY_LIST(FJ_X)
#undef FJ_X

// The setup's members under SimConfig's names (the table's acc paths).
struct SetupView {
  double& dt;
  flexjoint::PlantParams& plant;
  flexjoint::ControllerConfig& controller;
};

template <typename C, typename V>
void generated_to_setup(const C* caller, size_t size, V s) noexcept {
#define FJ_X(type, path, m, n, acc, aux, unit, range, use, minor, doc)                                       \
  if constexpr (controller_row(#acc)) {                                                                     \
    const C& c = offsetof(C, m) + sizeof(C::m) <= size ? *caller : default_config();                      \
    FJ_IN_##type(m, acc, aux)                                                                               \
  }
  FJ_CONFIG_KEY_LIST(FJ_X)
#undef FJ_X
}

// ---- SimConfig -> fj_config ------------------------------------------------------------------------
#define FJ_OUT_PLAIN(m, acc, aux) store(c.m, s.acc);
#define FJ_OUT_DOUBLE FJ_OUT_PLAIN
#define FJ_OUT_OPTIONAL FJ_OUT_PLAIN
#define FJ_OUT_INT32 FJ_OUT_PLAIN
#define FJ_OUT_UINT64 FJ_OUT_PLAIN
#define FJ_OUT_ENUM FJ_OUT_PLAIN
#define FJ_OUT_COUNT FJ_OUT_PLAIN
#define FJ_OUT_LIST FJ_OUT_PLAIN
#define FJ_OUT_PAIRS(m, acc, aux) \
  for (int i = 0; i < 4; ++i) {   \
    c.m[i][0] = s.acc(i);         \
    c.m[i][1] = s.aux(i);         \
  }
#define FJ_OUT_RANGES(m, acc, aux) \
  for (int i = 0; i < 4; ++i) c.m[i][0] = c.m[i][1] = kNan; /* none */
#define FJ_OUT_CHANGES(m, acc, aux)                         \
  for (int i = 0; i < FJ_MAX_PLANT_CHANGES; ++i) {          \
    c.m[i].t = s.acc[i].time;                               \
    c.m[i].mask = s.acc[i].mask;                            \
    c.m[i].I = s.acc[i].params.link_inertia;                \
    c.m[i].J = s.acc[i].params.motor_inertia;               \
    c.m[i].K = s.acc[i].params.stiffness;                   \
    c.m[i].Mgl = s.acc[i].params.gravity_torque;            \
  }
#define FJ_OUT_HOST_DOUBLE(m, acc, aux)
#define FJ_OUT_HOST_INT(m, acc, aux)
#define FJ_X(type, path, m, n, acc, aux, unit, range, use, minor, doc) FJ_OUT_##type(m, acc, aux)

fj_config generated_from_sim(const SimConfig& s) noexcept {
  fj_config c;
  std::memset(&c, 0, sizeof c);  // padding too: configurations compare with memcmp
  FJ_CONFIG_KEY_LIST(FJ_X)
  c.abi_version = FJ_ABI_VERSION;
  c.struct_size = static_cast<uint32_t>(sizeof c);
  return c;
}
#undef FJ_X

// ---- the runtime table -------------------------------------------------------------------------------
const char* const FJ_CONTROLLER_KIND_LIST_names[] = {
#define FJ_X(C, name, text, value, doc) text,
    FJ_CONTROLLER_KIND_LIST(FJ_X)};
#undef FJ_X
const char* const FJ_DISTURBANCE_KIND_LIST_names[] = {
#define FJ_X(C, name, text, value, doc) text,
    FJ_DISTURBANCE_KIND_LIST(FJ_X)};
#undef FJ_X
const char* const FJ_KFILTER_INIT_LIST_names[] = {
#define FJ_X(C, name, text, value, doc) text,
    FJ_KFILTER_INIT_LIST(FJ_X)};
#undef FJ_X
const char* const FJ_DOB_SENSOR_LIST_names[] = {
#define FJ_X(C, name, text, value, doc) text,
    FJ_DOB_SENSOR_LIST(FJ_X)};
#undef FJ_X
const char* const FJ_REFERENCE_KIND_LIST_names[] = {
#define FJ_X(C, name, text, value, doc) text,
    FJ_REFERENCE_KIND_LIST(FJ_X)};
#undef FJ_X
const char* const FJ_TRAJ_FEASIBILITY_LIST_names[] = {
#define FJ_X(C, name, text, value, doc) text,
    FJ_TRAJ_FEASIBILITY_LIST(FJ_X)};
#undef FJ_X
const char* const FJ_PLANT_SENSORS_LIST_names[] = {
#define FJ_X(C, name, text, value, doc) text,
    FJ_PLANT_SENSORS_LIST(FJ_X)};
#undef FJ_X

constexpr std::size_t kNone = static_cast<std::size_t>(-1);
constexpr uint32_t kUse_sim = FJ_KEY_USE_SIM;
constexpr uint32_t kUse_both = FJ_KEY_USE_SIM | FJ_KEY_USE_CTRL;
constexpr uint32_t kUse_host = FJ_KEY_USE_HOST;

#define FJ_KI_PLAIN(T, path, m, n, aux, use, extra_use)                                                        \
  {path, #m, FJ_KEY_##T, kUse_##use | (extra_use), n, offsetof(fj_config, m), sizeof(fj_config::m), kNone, \
   nullptr, 0
#define FJ_KI_DOUBLE(path, m, n, aux, use) FJ_KI_PLAIN(DOUBLE, path, m, n, aux, use, 0u)
#define FJ_KI_OPTIONAL(path, m, n, aux, use) FJ_KI_PLAIN(OPTIONAL, path, m, n, aux, use, 0u)
#define FJ_KI_INT32(path, m, n, aux, use) FJ_KI_PLAIN(INT32, path, m, n, aux, use, 0u)
#define FJ_KI_UINT64(path, m, n, aux, use) FJ_KI_PLAIN(UINT64, path, m, n, aux, use, 0u)
#define FJ_KI_COUNT(path, m, n, aux, use) FJ_KI_PLAIN(COUNT, path, m, n, aux, use, FJ_KEY_INTERNAL)
#define FJ_KI_PAIRS(path, m, n, aux, use) FJ_KI_PLAIN(PAIRS, path, m, n, aux, use, 0u)
#define FJ_KI_RANGES(path, m, n, aux, use) FJ_KI_PLAIN(RANGES, path, m, n, aux, use, 0u)
#define FJ_KI_ENUM(path, m, n, aux, use)                                                                     \
  {path, #m, FJ_KEY_ENUM, kUse_##use, n, offsetof(fj_config, m), sizeof(fj_config::m), kNone, aux##_names, \
   sizeof(aux##_names) / sizeof(aux##_names[0])
#define FJ_KI_COUNTED(T, path, m, n, aux, use)                                                          \
  {path, #m, FJ_KEY_##T, kUse_##use, n, offsetof(fj_config, m), sizeof(fj_config::m), offsetof(fj_config, aux), \
   nullptr, 0
#define FJ_KI_LIST(path, m, n, aux, use) FJ_KI_COUNTED(LIST, path, m, n, aux, use)
#define FJ_KI_CHANGES(path, m, n, aux, use) FJ_KI_COUNTED(CHANGES, path, m, n, aux, use)
#define FJ_KI_HOST(T, path, m, n, aux, use) {path, nullptr, FJ_KEY_##T, kUse_host, n, kNone, 0, kNone, nullptr, 0
#define FJ_KI_HOST_DOUBLE(path, m, n, aux, use) FJ_KI_HOST(HOST_DOUBLE, path, m, n, aux, use)
#define FJ_KI_HOST_INT(path, m, n, aux, use) FJ_KI_HOST(HOST_INT, path, m, n, aux, use)
#define FJ_HOST_DEFAULT_HOST_DOUBLE(aux) static_cast<double>(aux)
#define FJ_HOST_DEFAULT_HOST_INT(aux) static_cast<double>(aux)
#define FJ_HOST_DEFAULT_DOUBLE(aux) kNan
#define FJ_HOST_DEFAULT_OPTIONAL(aux) kNan
#define FJ_HOST_DEFAULT_INT32(aux) kNan
#define FJ_HOST_DEFAULT_UINT64(aux) kNan
#define FJ_HOST_DEFAULT_ENUM(aux) kNan
#define FJ_HOST_DEFAULT_COUNT(aux) kNan
#define FJ_HOST_DEFAULT_LIST(aux) kNan
#define FJ_HOST_DEFAULT_PAIRS(aux) kNan
#define FJ_HOST_DEFAULT_RANGES(aux) kNan
#define FJ_HOST_DEFAULT_CHANGES(aux) kNan
#define FJ_X(type, path, m, n, acc, aux, unit, range, use, minor, doc) \
  FJ_KI_##type(path, m, n, aux, use), unit, range, doc, FJ_HOST_DEFAULT_##type(aux), minor},

const fj_key_info kKeys[] = {FJ_CONFIG_KEY_LIST(FJ_X)};
#undef FJ_X
constexpr std::size_t kKeyCount = sizeof(kKeys) / sizeof(kKeys[0]);

// Every enum key's C member is an int32_t (the choices' values), every count an int32_t.
#define FJ_INT_MEMBER_ENUM(m) static_assert(sizeof(fj_config::m) == 4, #m " must be an int32_t");
#define FJ_INT_MEMBER_COUNT FJ_INT_MEMBER_ENUM
#define FJ_INT_MEMBER_INT32 FJ_INT_MEMBER_ENUM
#define FJ_INT_MEMBER_DOUBLE(m)
#define FJ_INT_MEMBER_OPTIONAL(m)
#define FJ_INT_MEMBER_UINT64(m) static_assert(sizeof(fj_config::m) == 8, #m " must be a uint64_t");
#define FJ_INT_MEMBER_LIST(m)
#define FJ_INT_MEMBER_PAIRS(m)
#define FJ_INT_MEMBER_RANGES(m)
#define FJ_INT_MEMBER_CHANGES(m)
#define FJ_INT_MEMBER_HOST_DOUBLE(m)
#define FJ_INT_MEMBER_HOST_INT(m)
#define FJ_X(type, path, m, n, acc, aux, unit, range, use, minor, doc) FJ_INT_MEMBER_##type(m)
FJ_CONFIG_KEY_LIST(FJ_X)
#undef FJ_X

// ---- known sizes (the rule: sizes_of in c_api_internal.hpp) ------------------------------------------
using Sizes = MinorSizes<FJ_ABI_MINOR + 1>;
template <std::size_t N>
constexpr Sizes sizes_of(const Extent (&members)[N], std::size_t align, std::size_t first_end) {
  return minor_sizes<FJ_ABI_MINOR + 1>(members, align, first_end);
}
constexpr Sizes only_own(std::size_t size) {
  Sizes out{};
  for (std::size_t& s : out) s = size;
  return out;
}

#define FJ_EXTENT_PLAIN(m, minor) {offsetof(fj_config, m) + sizeof(fj_config::m), minor},
#define FJ_EXTENT_HOST(m, minor)
#define FJ_EXTENT_DOUBLE FJ_EXTENT_PLAIN
#define FJ_EXTENT_OPTIONAL FJ_EXTENT_PLAIN
#define FJ_EXTENT_INT32 FJ_EXTENT_PLAIN
#define FJ_EXTENT_UINT64 FJ_EXTENT_PLAIN
#define FJ_EXTENT_ENUM FJ_EXTENT_PLAIN
#define FJ_EXTENT_COUNT FJ_EXTENT_PLAIN
#define FJ_EXTENT_LIST FJ_EXTENT_PLAIN
#define FJ_EXTENT_PAIRS FJ_EXTENT_PLAIN
#define FJ_EXTENT_RANGES FJ_EXTENT_PLAIN
#define FJ_EXTENT_CHANGES FJ_EXTENT_PLAIN
#define FJ_EXTENT_HOST_DOUBLE FJ_EXTENT_HOST
#define FJ_EXTENT_HOST_INT FJ_EXTENT_HOST
#define FJ_X(type, path, m, n, acc, aux, unit, range, use, minor, doc) FJ_EXTENT_##type(m, minor)
constexpr Extent kConfigExtents[] = {FJ_CONFIG_KEY_LIST(FJ_X)};
#undef FJ_X

#define FJ_SAMPLE_EXTENT_1(name, minor) {offsetof(fj_sample, name) + sizeof(fj_sample::name), minor},
#define FJ_SAMPLE_EXTENT_0(name, minor) {0, minor},
#define FJ_X(name, type, cols, fill, in_sample, estimate, unit, minor, doc) FJ_SAMPLE_EXTENT_##in_sample(name, minor)
constexpr Extent kSampleExtents[] = {FJ_SIM_OUTPUT_LIST(FJ_X)};
#undef FJ_X
#define FJ_X(name, type, cols, fill, in_sample, estimate, unit, minor, doc) \
  {offsetof(fj_run_buffers, name##_len) + sizeof(std::size_t), minor},
constexpr Extent kRunBufferExtents[] = {FJ_SIM_OUTPUT_LIST(FJ_X)};
#undef FJ_X
#define FJ_X(name, type, cols, diagnostic, unit, minor, doc) \
  {offsetof(fj_ctrl_output, name) + sizeof(fj_ctrl_output::name), minor},
constexpr Extent kCtrlOutputExtents[] = {FJ_CTRL_OUTPUT_LIST(FJ_X)};
#undef FJ_X

constexpr Sizes kSizes[] = {
    sizes_of(kConfigExtents, alignof(fj_config), offsetof(fj_config, struct_size) + sizeof(uint32_t)),
    sizes_of(kSampleExtents, alignof(fj_sample), 0),
    sizes_of(kRunBufferExtents, alignof(fj_run_buffers), 0),
    // Hand-written structs: when a member is appended in minor m, replace only_own by the list of
    // the sizes of minors 0..m (the older ones: offsetof the first new member, rounded up to the
    // alignment).
    Sizes{{offsetof(fj_ctrl_input, y_motor), sizeof(fj_ctrl_input)}},  // 8.1: y_motor
    sizes_of(kCtrlOutputExtents, alignof(fj_ctrl_output), 0),
    only_own(sizeof(fj_ctrl_run_buffers)),
    only_own(sizeof(fj_key_info)),
    only_own(sizeof(fj_output_info)),
    only_own(sizeof(fj_traj_spec)),  // new in 8.1: fj_traj_* (no 8.0 caller has it)
};
constexpr const char* kStructNames[] = {"fj_config",       "fj_sample",           "fj_run_buffers",
                                        "fj_ctrl_input",   "fj_ctrl_output",      "fj_ctrl_run_buffers",
                                        "fj_key_info",     "fj_output_info",      "fj_traj_spec"};
constexpr std::size_t kOwnSizes[] = {sizeof(fj_config),      sizeof(fj_sample),           sizeof(fj_run_buffers),
                                     sizeof(fj_ctrl_input),  sizeof(fj_ctrl_output),      sizeof(fj_ctrl_run_buffers),
                                     sizeof(fj_key_info),    sizeof(fj_output_info),      sizeof(fj_traj_spec)};
constexpr int kStructCount = static_cast<int>(sizeof(kSizes) / sizeof(kSizes[0]));
static_assert(sizeof(kStructNames) / sizeof(kStructNames[0]) == kStructCount, "a struct without a name");
static_assert(FJ_STRUCT_TRAJ_SPEC + 1 == kStructCount, "enum fj_struct and the size table differ");

constexpr bool newest_is_own() {
  for (int i = 0; i < kStructCount; ++i)
    if (kSizes[i][FJ_ABI_MINOR] != kOwnSizes[i]) return false;
  return true;
}
static_assert(newest_is_own(),
              "the size of the newest minor is not sizeof the struct: a member was inserted, not appended, or "
              "a row's minor is wrong");
constexpr bool sizes_grow() {
  for (int i = 0; i < kStructCount; ++i)
    for (int m = 1; m <= FJ_ABI_MINOR; ++m)
      if (kSizes[i][static_cast<std::size_t>(m)] < kSizes[i][static_cast<std::size_t>(m - 1)]) return false;
  return true;
}
static_assert(sizes_grow(), "a struct shrank from one minor to the next");

// Members only ever appended: each row of the key table ends after the one before it, and its minor is
// not smaller (a row of minor m placed before a row of minor m - 1 would sit inside the older prefix).
static_assert(appended_in_order(kConfigExtents),
              "config_keys.def: rows out of order (append new keys at the end, minors non-decreasing)");
static_assert(appended_in_order(kRunBufferExtents) && appended_in_order(kCtrlOutputExtents),
              "outputs.def: rows out of order (append new signals at the end, minors non-decreasing)");

// ---- key lookup -------------------------------------------------------------------------------------
const fj_key_info* find_key(const char* path, std::size_t len) noexcept {
  for (const fj_key_info& k : kKeys)
    if (std::strlen(k.path) == len && std::strncmp(k.path, path, len) == 0) return &k;
  return nullptr;
}

// A parsed path: a key, and optionally [i], [i][j] or [i].field.
struct Ref {
  const fj_key_info* key = nullptr;
  long i = -1, j = -1;
  const char* field = nullptr;  // plant_change[i].<field>
};

bool parse_index(const char*& p, long* out) noexcept {
  if (*p != '[') return false;
  ++p;
  if (*p < '0' || *p > '9') return false;
  long v = 0;
  while (*p >= '0' && *p <= '9') {
    v = v * 10 + (*p - '0');
    if (v > 1000000) return false;
    ++p;
  }
  if (*p != ']') return false;
  ++p;
  *out = v;
  return true;
}

int32_t parse(const char* path, Ref* r) noexcept {
  if (path == nullptr) return FJ_ERR_NULL_POINTER;
  const char* bracket = std::strchr(path, '[');
  const std::size_t base = bracket == nullptr ? std::strlen(path) : static_cast<std::size_t>(bracket - path);
  r->key = find_key(path, base);
  if (r->key == nullptr) return FJ_ERR_UNKNOWN_KEY;
  if (bracket == nullptr) return FJ_OK;
  const char* p = bracket;
  if (!parse_index(p, &r->i)) return FJ_ERR_UNKNOWN_KEY;
  const int32_t t = r->key->type;
  if (*p == '[' && (t == FJ_KEY_PAIRS || t == FJ_KEY_RANGES)) {
    if (!parse_index(p, &r->j) || r->j > 1) return r->j > 1 ? FJ_ERR_OUT_OF_RANGE : FJ_ERR_UNKNOWN_KEY;
  } else if (*p == '.' && t == FJ_KEY_CHANGES) {
    r->field = p + 1;
    p += std::strlen(p);
  }
  if (*p != '\0') return FJ_ERR_UNKNOWN_KEY;
  if (t == FJ_KEY_DOUBLE ? r->key->count == 1 : (t != FJ_KEY_LIST && t != FJ_KEY_PAIRS && t != FJ_KEY_RANGES && t != FJ_KEY_CHANGES))
    return FJ_ERR_BAD_KIND;  // an index into a scalar
  if ((t == FJ_KEY_PAIRS || t == FJ_KEY_RANGES) && r->j < 0) return FJ_ERR_BAD_KIND;  // [i] of a pair
  if (t == FJ_KEY_CHANGES && r->field == nullptr) return FJ_ERR_BAD_KIND;
  if (static_cast<std::size_t>(r->i) >= r->key->count) return FJ_ERR_OUT_OF_RANGE;
  return FJ_OK;
}

// The header and size of a caller's struct for in-place key access.
int32_t check_struct(const fj_config* cfg, std::size_t cfg_size) noexcept {
  if (cfg == nullptr) return FJ_ERR_NULL_POINTER;
  if (!known_size(FJ_STRUCT_CONFIG, cfg_size, nullptr, nullptr, nullptr)) return FJ_ERR_ABI_MISMATCH;
  if (cfg->abi_version != FJ_ABI_VERSION || cfg->struct_size != cfg_size) return FJ_ERR_ABI_MISMATCH;
  return FJ_OK;
}

// Parses path for a struct of cfg_size bytes: the key must be in fj_config and inside the caller's prefix.
int32_t resolve(const fj_config* cfg, std::size_t cfg_size, const char* path, Ref* r) noexcept {
  if (const int32_t s = check_struct(cfg, cfg_size); s != FJ_OK) return s;
  if (const int32_t s = parse(path, r); s != FJ_OK) return s;
  if (r->key->offset == kNone || r->key->offset + r->key->size > cfg_size) return FJ_ERR_UNKNOWN_KEY;
  return FJ_OK;
}

template <typename T>
T get_at(const void* cfg, std::size_t offset) noexcept {
  T v;
  std::memcpy(&v, static_cast<const unsigned char*>(cfg) + offset, sizeof v);
  return v;
}
template <typename T>
void set_at(void* cfg, std::size_t offset, T v) noexcept {
  std::memcpy(static_cast<unsigned char*>(cfg) + offset, &v, sizeof v);
}

// plant_change[i].<field>: the offset of the double within fj_plant_change and its mask bit (0 for t).
bool change_field(const char* field, std::size_t* offset, uint32_t* bit) noexcept {
  struct F {
    const char* name;
    std::size_t offset;
    uint32_t bit;
  };
  static constexpr F kFields[] = {{"t", offsetof(fj_plant_change, t), 0u},
                                  {"I", offsetof(fj_plant_change, I), FJ_PLANT_CHANGE_I},
                                  {"J", offsetof(fj_plant_change, J), FJ_PLANT_CHANGE_J},
                                  {"K", offsetof(fj_plant_change, K), FJ_PLANT_CHANGE_K},
                                  {"Mgl", offsetof(fj_plant_change, Mgl), FJ_PLANT_CHANGE_MGL}};
  for (const F& f : kFields) {
    if (std::strcmp(field, f.name) == 0) {
      *offset = f.offset;
      *bit = f.bit;
      return true;
    }
  }
  return false;
}

// The offset of the double an element Ref names (r.i >= 0), or kNone.
std::size_t element_offset(const Ref& r) noexcept {
  const fj_key_info& k = *r.key;
  switch (k.type) {
    case FJ_KEY_DOUBLE:
    case FJ_KEY_LIST: return k.offset + static_cast<std::size_t>(r.i) * sizeof(double);
    case FJ_KEY_PAIRS:
    case FJ_KEY_RANGES: return k.offset + (static_cast<std::size_t>(r.i) * 2 + static_cast<std::size_t>(r.j)) * sizeof(double);
    default: return kNone;
  }
}

// The double a parsed path names: a scalar, an element, or plant_change[i].<field> (then the entry's
// offset and the field's mask bit, 0 for t).
struct DoubleSlot {
  std::size_t offset = kNone;
  std::size_t entry = kNone;
  uint32_t bit = 0;
};

int32_t double_slot(const Ref& r, DoubleSlot* d) noexcept {
  const fj_key_info& k = *r.key;
  if (r.i < 0) {
    if ((k.type != FJ_KEY_DOUBLE && k.type != FJ_KEY_OPTIONAL) || k.count != 1) return FJ_ERR_BAD_KIND;
    d->offset = k.offset;
    return FJ_OK;
  }
  if (k.type == FJ_KEY_CHANGES) {
    std::size_t field = 0;
    if (!change_field(r.field, &field, &d->bit)) return FJ_ERR_UNKNOWN_KEY;
    d->entry = k.offset + static_cast<std::size_t>(r.i) * sizeof(fj_plant_change);
    d->offset = d->entry + field;
    return FJ_OK;
  }
  d->offset = element_offset(r);
  return FJ_OK;
}

}  // namespace

// ---- shared with the other translation units --------------------------------------------------------
bool known_size(int32_t which, size_t size, const char* fn, const char* arg, Diagnostic* d) noexcept {
  if (which < 0 || which >= kStructCount) return false;
  for (std::size_t s : kSizes[which])
    if (s == size) return true;
  if (d != nullptr) {
    char list[160] = {0};
    std::size_t used = 0;
    for (int m = 0; m <= FJ_ABI_MINOR && used < sizeof list; ++m) {
      const int w = std::snprintf(list + used, sizeof list - used, "%s%d.%d: %zu B", m ? ", " : "", FJ_ABI_VERSION, m,
                                  kSizes[which][static_cast<std::size_t>(m)]);
      if (w < 0) break;
      used += static_cast<std::size_t>(w);
    }
    flexjoint::fail(d, Status::abi_mismatch,
                    "%s: %s = %zu is not a size of %s this library knows (ABI %s); build against the library's "
                    "flexjoint.h (a caller of a newer minor ABI needs a library at least as new)",
                    fn, arg, size, kStructNames[which], list);
  }
  return false;
}

size_t own_size(int32_t which) noexcept { return which >= 0 && which < kStructCount ? kOwnSizes[which] : 0; }

const fj_config& default_config() noexcept {
  static const fj_config c = generated_from_sim(SimConfig{});
  return c;
}

int32_t check_config(const fj_config* cfg, size_t cfg_size, const char* fn, Diagnostic* d) noexcept {
  if (cfg == nullptr) {
    flexjoint::fail(d, Status::null_pointer, "%s: cfg is NULL", fn);
    return FJ_ERR_NULL_POINTER;
  }
  if (!known_size(FJ_STRUCT_CONFIG, cfg_size, fn, "cfg_size", d)) return FJ_ERR_ABI_MISMATCH;
  if (cfg->abi_version != FJ_ABI_VERSION || cfg->struct_size != cfg_size) {
    flexjoint::fail(d, Status::abi_mismatch,
                    "%s: the fj_config was not initialized by fj_config_default (its header says ABI %u, %u bytes; "
                    "expected %d and cfg_size = %zu)",
                    fn, static_cast<unsigned>(cfg->abi_version), static_cast<unsigned>(cfg->struct_size),
                    FJ_ABI_VERSION, cfg_size);
    return FJ_ERR_ABI_MISMATCH;
  }
  return FJ_OK;
}

int32_t read_config(const fj_config* cfg, size_t cfg_size, fj_config* full, const char* fn, Diagnostic* d) noexcept {
  if (const int32_t s = check_config(cfg, cfg_size, fn, d); s != FJ_OK) return s;
  *full = default_config();
  read_prefix(cfg, cfg_size, full);
  full->abi_version = FJ_ABI_VERSION;
  full->struct_size = static_cast<uint32_t>(sizeof(fj_config));
  return FJ_OK;
}

void write_config(const fj_config& full, fj_config* cfg, size_t cfg_size) noexcept {
  fj_config c = full;
  c.abi_version = FJ_ABI_VERSION;
  c.struct_size = static_cast<uint32_t>(cfg_size);
  write_prefix(c, cfg, cfg_size);
}

namespace {
// controller.parameter_ranges (none: all NaN) mapped to the theta box of k (canonical.hpp), validated.
Status map_ranges(const double (&r)[4][2], flexjoint::ControllerConfig* k, Diagnostic* d) noexcept {
  bool given = false;
  for (int i = 0; i < 4; ++i) given = given || !std::isnan(r[i][0]) || !std::isnan(r[i][1]);
  if (!given) return Status::ok;
  flexjoint::ParameterRanges ranges;
  for (int i = 0; i < 4; ++i) {
    ranges.lo(i) = r[i][0];
    ranges.hi(i) = r[i][1];
  }
  if (const Status st = ranges.validate(d); st != Status::ok) return st;
  if ((k->theta_min.array() > -std::numeric_limits<double>::infinity()).any() ||
      (k->theta_max.array() < std::numeric_limits<double>::infinity()).any())
    return flexjoint::fail(d, Status::out_of_range,
                           "controller.theta_bounds and controller.parameter_ranges: give one, not both");
  ranges.theta_box(&k->theta_min, &k->theta_max);
  return Status::ok;
}
}  // namespace

Status to_sim_config(const fj_config& c, SimConfig* out, Diagnostic* d) noexcept {
  SimConfig s = generated_to_sim(c);
  if (const Status st = map_ranges(c.controller_parameter_ranges, &s.controller, d); st != Status::ok) return st;
  *out = s;
  return Status::ok;
}

Status to_controller_setup(const fj_config* cfg, size_t cfg_size, flexjoint::ControllerSetup* out,
                           Diagnostic* d) noexcept {
  flexjoint::ControllerSetup& setup = *out;
  setup = flexjoint::ControllerSetup{};
  generated_to_setup(cfg, cfg_size, SetupView{setup.dt, setup.model, setup.controller});
  constexpr size_t ranges_end = offsetof(fj_config, controller_parameter_ranges) + sizeof(fj_config::controller_parameter_ranges);
  const fj_config& c = ranges_end <= cfg_size ? *cfg : default_config();
  return map_ranges(c.controller_parameter_ranges, &setup.controller, d);
}

fj_config from_sim_config(const SimConfig& s) noexcept { return generated_from_sim(s); }

void copy_section(const fj_config& src, fj_config* dst, const char* prefix) noexcept {
  const std::size_t n = std::strlen(prefix);
  for (const fj_key_info& k : kKeys) {
    if (k.offset == kNone || std::strncmp(k.path, prefix, n) != 0) continue;
    std::memcpy(reinterpret_cast<unsigned char*>(dst) + k.offset, reinterpret_cast<const unsigned char*>(&src) + k.offset,
                k.size);
  }
}

// ---- presets (presets.def) ------------------------------------------------------------------------------
namespace {

// The value of choice `text` of an ENUM member, at compile time (-1: not one of its choices).
constexpr bool same_text(const char* a, const char* b) noexcept {
  while (*a != '\0' && *a == *b) {
    ++a;
    ++b;
  }
  return *a == *b;
}
#define FJ_CHOICE(C, name, text, value, doc) \
  if (same_text(s, text)) return value;
#define FJ_CHOICE_OF_ENUM(m, aux) \
  [[maybe_unused]] constexpr int32_t choice_of_##m(const char* s) noexcept { aux(FJ_CHOICE) return -1; }
#define FJ_CHOICE_OF_NONE(m, aux)
#define FJ_CHOICE_OF_DOUBLE FJ_CHOICE_OF_NONE
#define FJ_CHOICE_OF_OPTIONAL FJ_CHOICE_OF_NONE
#define FJ_CHOICE_OF_INT32 FJ_CHOICE_OF_NONE
#define FJ_CHOICE_OF_UINT64 FJ_CHOICE_OF_NONE
#define FJ_CHOICE_OF_COUNT FJ_CHOICE_OF_NONE
#define FJ_CHOICE_OF_LIST FJ_CHOICE_OF_NONE
#define FJ_CHOICE_OF_PAIRS FJ_CHOICE_OF_NONE
#define FJ_CHOICE_OF_RANGES FJ_CHOICE_OF_NONE
#define FJ_CHOICE_OF_CHANGES FJ_CHOICE_OF_NONE
#define FJ_CHOICE_OF_HOST_DOUBLE FJ_CHOICE_OF_NONE
#define FJ_CHOICE_OF_HOST_INT FJ_CHOICE_OF_NONE
#define FJ_X(type, path, m, n, acc, aux, unit, range, use, minor, doc) FJ_CHOICE_OF_##type(m, aux)
FJ_CONFIG_KEY_LIST(FJ_X)
#undef FJ_X

// The members a row sets; a value list of the wrong length does not compile.
[[maybe_unused]] void preset_set(double& d, const double (&v)[1]) noexcept { d = v[0]; }
template <std::size_t N>
void preset_set(double (&d)[N], const double (&v)[N]) noexcept {
  for (std::size_t i = 0; i < N; ++i) d[i] = v[i];
}
template <std::size_t N>
void preset_set(double (&d)[N][2], const double (&v)[2 * N]) noexcept {
  for (std::size_t i = 0; i < N; ++i) {
    d[i][0] = v[2 * i];
    d[i][1] = v[2 * i + 1];
  }
}
template <std::size_t N, std::size_t M>
void preset_list(double (&d)[N], int32_t& count, const double (&v)[M]) noexcept {
  static_assert(M <= N, "presets.def: more values than the list holds");
  for (std::size_t i = 0; i < M; ++i) d[i] = v[i];
  count = static_cast<int32_t>(M);
}

#define FJ_PRESET_D(m, ...)                     \
  {                                             \
    constexpr double v[] = {__VA_ARGS__};       \
    preset_set(c.m, v);                         \
  }
#define FJ_PRESET_L(m, count, ...)              \
  {                                             \
    constexpr double v[] = {__VA_ARGS__};       \
    preset_list(c.m, c.count, v);               \
  }
#define FJ_PRESET_Z(m, count) c.count = 0;
#define FJ_PRESET_I(m, v)                                                            \
  static_assert(sizeof(c.m) == sizeof(int32_t), "presets.def: " #m " is no int32_t"); \
  c.m = (v);
#define FJ_PRESET_U(m, v)                                                              \
  static_assert(sizeof(c.m) == sizeof(uint64_t), "presets.def: " #m " is no uint64_t"); \
  c.m = (v);
#define FJ_PRESET_E(m, text)                                                     \
  {                                                                              \
    constexpr int32_t v = choice_of_##m(text);                                   \
    static_assert(v >= 0, "presets.def: " #m " = " text " is not one of its choices"); \
    c.m = v;                                                                     \
  }
// preset_<name>(): fj_config_default with the preset's rows applied (the library's own size).
#define FJ_X(C, name, value, file, doc)                                                                  \
  fj_config preset_##name() noexcept {                                                                   \
    fj_config c = default_config();                                                                      \
    FJ_PRESET_##C##_ROWS(FJ_PRESET_D, FJ_PRESET_L, FJ_PRESET_Z, FJ_PRESET_I, FJ_PRESET_U, FJ_PRESET_E) \
    return c;                                                                                            \
  }
FJ_PRESET_LIST(FJ_X)
#undef FJ_X
#undef FJ_PRESET_D
#undef FJ_PRESET_L
#undef FJ_PRESET_Z
#undef FJ_PRESET_I
#undef FJ_PRESET_U
#undef FJ_PRESET_E

struct PresetRow {
  int32_t value;
  const char* name;
  const char* doc;
  fj_config (*make)() noexcept;
};
constexpr PresetRow kPresets[] = {
#define FJ_X(C, name, value, file, doc) {value, #name, doc, &preset_##name},
    FJ_PRESET_LIST(FJ_X)
#undef FJ_X
};
constexpr std::size_t kPresetCount = sizeof(kPresets) / sizeof(kPresets[0]);
constexpr bool presets_contiguous() {
  for (std::size_t i = 0; i < kPresetCount; ++i)
    if (kPresets[i].value != static_cast<int32_t>(i)) return false;
  return true;
}
static_assert(presets_contiguous(), "presets.def: the values are not 0, 1, 2, ... in order");
#define FJ_X(C, name, value, file, doc) static_assert(FJ_PRESET_##C == (value), "enum fj_preset and presets.def differ");
FJ_PRESET_LIST(FJ_X)
#undef FJ_X

}  // namespace

}  // namespace fjc

// ---- the C functions ------------------------------------------------------------------------------------
using fjc::kNone;
using fjc::Ref;

extern "C" {

int32_t fj_config_default(fj_config* cfg, size_t cfg_size) {
  if (cfg == nullptr) return FJ_ERR_NULL_POINTER;
  if (!fjc::known_size(FJ_STRUCT_CONFIG, cfg_size, nullptr, nullptr, nullptr)) return FJ_ERR_ABI_MISMATCH;
  return fjc::guard([&]() -> int32_t {
    fjc::write_config(fjc::default_config(), cfg, cfg_size);
    return FJ_OK;
  });
}

int32_t fj_config_preset(fj_config* cfg, size_t cfg_size, int32_t preset) {
  if (cfg == nullptr) return FJ_ERR_NULL_POINTER;
  if (!fjc::known_size(FJ_STRUCT_CONFIG, cfg_size, nullptr, nullptr, nullptr)) return FJ_ERR_ABI_MISMATCH;
  if (preset < 0 || static_cast<std::size_t>(preset) >= fjc::kPresetCount) return FJ_ERR_BAD_KIND;
  return fjc::guard([&]() -> int32_t {
    const fj_config full = fjc::kPresets[preset].make();
    // An older caller's struct holds a prefix: a preset that sets a member past it (to other than its
    // default, which is what the library reads there) cannot be given to that caller.
    const std::size_t own = sizeof(fj_config);
    if (cfg_size < own && std::memcmp(reinterpret_cast<const unsigned char*>(&full) + cfg_size,
                                      reinterpret_cast<const unsigned char*>(&fjc::default_config()) + cfg_size,
                                      own - cfg_size) != 0)
      return FJ_ERR_ABI_MISMATCH;
    fjc::write_config(full, cfg, cfg_size);
    return FJ_OK;
  });
}

int32_t fj_preset_count(size_t* n) {
  if (n == nullptr) return FJ_ERR_NULL_POINTER;
  *n = fjc::kPresetCount;
  return FJ_OK;
}

int32_t fj_preset_at(size_t i, int32_t* preset, const char** name, const char** doc) {
  if (i >= fjc::kPresetCount) return FJ_ERR_OUT_OF_RANGE;
  if (preset != nullptr) *preset = fjc::kPresets[i].value;
  if (name != nullptr) *name = fjc::kPresets[i].name;
  if (doc != nullptr) *doc = fjc::kPresets[i].doc;
  return FJ_OK;
}

int32_t fj_preset_find(const char* name, int32_t* preset) {
  if (name == nullptr || preset == nullptr) return FJ_ERR_NULL_POINTER;
  for (const fjc::PresetRow& p : fjc::kPresets) {
    if (std::strcmp(p.name, name) == 0) {
      *preset = p.value;
      return FJ_OK;
    }
  }
  return FJ_ERR_BAD_KIND;
}

int32_t fj_struct_size(int32_t which, int32_t minor, size_t* size) {
  if (size == nullptr) return FJ_ERR_NULL_POINTER;
  if (which < 0 || which >= fjc::kStructCount || minor < -1 || minor > FJ_ABI_MINOR) return FJ_ERR_OUT_OF_RANGE;
  *size = minor < 0 ? fjc::kOwnSizes[which] : fjc::kSizes[which][static_cast<std::size_t>(minor)];
  return FJ_OK;
}

int32_t fj_key_count(size_t* n) {
  if (n == nullptr) return FJ_ERR_NULL_POINTER;
  *n = fjc::kKeyCount;
  return FJ_OK;
}

int32_t fj_key_at(size_t i, fj_key_info* info, size_t info_size) {
  if (info == nullptr) return FJ_ERR_NULL_POINTER;
  if (!fjc::known_size(FJ_STRUCT_KEY_INFO, info_size, nullptr, nullptr, nullptr)) return FJ_ERR_ABI_MISMATCH;
  if (i >= fjc::kKeyCount) return FJ_ERR_OUT_OF_RANGE;
  fjc::write_prefix(fjc::kKeys[i], info, info_size);
  return FJ_OK;
}

int32_t fj_key_find(const char* path, size_t* index) {
  if (path == nullptr || index == nullptr) return FJ_ERR_NULL_POINTER;
  const fj_key_info* k = fjc::find_key(path, std::strlen(path));
  if (k == nullptr) return FJ_ERR_UNKNOWN_KEY;
  *index = static_cast<size_t>(k - fjc::kKeys);
  return FJ_OK;
}

int32_t fj_config_set_double(fj_config* cfg, size_t cfg_size, const char* path, double value) {
  Ref r;
  if (const int32_t s = fjc::resolve(cfg, cfg_size, path, &r); s != FJ_OK) return s;
  fjc::DoubleSlot d;
  if (const int32_t s = fjc::double_slot(r, &d); s != FJ_OK) return s;
  fjc::set_at(cfg, d.offset, value);
  if (d.entry != kNone) {  // plant_change[i].<field>: its mask bit, and the count covers entry i
    const std::size_t mask = d.entry + offsetof(fj_plant_change, mask);
    fjc::set_at(cfg, mask, fjc::get_at<uint32_t>(cfg, mask) | d.bit);
    if (fjc::get_at<int32_t>(cfg, r.key->count_offset) < r.i + 1)
      fjc::set_at(cfg, r.key->count_offset, static_cast<int32_t>(r.i + 1));
  }
  return FJ_OK;
}

int32_t fj_config_get_double(const fj_config* cfg, size_t cfg_size, const char* path, double* value) {
  if (value == nullptr) return FJ_ERR_NULL_POINTER;
  Ref r;
  if (const int32_t s = fjc::resolve(cfg, cfg_size, path, &r); s != FJ_OK) return s;
  fjc::DoubleSlot d;
  if (const int32_t s = fjc::double_slot(r, &d); s != FJ_OK) return s;
  const bool unset = d.bit != 0 && (fjc::get_at<uint32_t>(cfg, d.entry + offsetof(fj_plant_change, mask)) & d.bit) == 0;
  *value = unset ? fjc::kNan : fjc::get_at<double>(cfg, d.offset);  // a parameter the change does not set: NaN
  return FJ_OK;
}

int32_t fj_config_set_int(fj_config* cfg, size_t cfg_size, const char* path, int64_t value) {
  Ref r;
  if (const int32_t s = fjc::resolve(cfg, cfg_size, path, &r); s != FJ_OK) return s;
  const fj_key_info& k = *r.key;
  if (r.i >= 0) return FJ_ERR_BAD_KIND;
  switch (k.type) {
    case FJ_KEY_INT32:
    case FJ_KEY_ENUM:
    case FJ_KEY_COUNT:
      if (value < INT32_MIN || value > INT32_MAX) return FJ_ERR_OUT_OF_RANGE;
      fjc::set_at(cfg, k.offset, static_cast<int32_t>(value));
      return FJ_OK;
    case FJ_KEY_UINT64:
      if (value < 0) return FJ_ERR_OUT_OF_RANGE;
      fjc::set_at(cfg, k.offset, static_cast<uint64_t>(value));
      return FJ_OK;
    default: return FJ_ERR_BAD_KIND;
  }
}

int32_t fj_config_get_int(const fj_config* cfg, size_t cfg_size, const char* path, int64_t* value) {
  if (value == nullptr) return FJ_ERR_NULL_POINTER;
  Ref r;
  if (const int32_t s = fjc::resolve(cfg, cfg_size, path, &r); s != FJ_OK) return s;
  const fj_key_info& k = *r.key;
  if (r.i >= 0) return FJ_ERR_BAD_KIND;
  switch (k.type) {
    case FJ_KEY_INT32:
    case FJ_KEY_ENUM:
    case FJ_KEY_COUNT: *value = fjc::get_at<int32_t>(cfg, k.offset); return FJ_OK;
    case FJ_KEY_UINT64: {
      const uint64_t v = fjc::get_at<uint64_t>(cfg, k.offset);
      if (v > static_cast<uint64_t>(INT64_MAX)) return FJ_ERR_OUT_OF_RANGE;
      *value = static_cast<int64_t>(v);
      return FJ_OK;
    }
    default: return FJ_ERR_BAD_KIND;
  }
}

int32_t fj_config_set_uint64(fj_config* cfg, size_t cfg_size, const char* path, uint64_t value) {
  Ref r;
  if (const int32_t s = fjc::resolve(cfg, cfg_size, path, &r); s != FJ_OK) return s;
  if (r.i >= 0 || r.key->type != FJ_KEY_UINT64) return FJ_ERR_BAD_KIND;
  fjc::set_at(cfg, r.key->offset, value);
  return FJ_OK;
}

int32_t fj_config_get_uint64(const fj_config* cfg, size_t cfg_size, const char* path, uint64_t* value) {
  if (value == nullptr) return FJ_ERR_NULL_POINTER;
  Ref r;
  if (const int32_t s = fjc::resolve(cfg, cfg_size, path, &r); s != FJ_OK) return s;
  if (r.i >= 0 || r.key->type != FJ_KEY_UINT64) return FJ_ERR_BAD_KIND;
  *value = fjc::get_at<uint64_t>(cfg, r.key->offset);
  return FJ_OK;
}

int32_t fj_config_set_string(fj_config* cfg, size_t cfg_size, const char* path, const char* value) {
  if (value == nullptr) return FJ_ERR_NULL_POINTER;
  Ref r;
  if (const int32_t s = fjc::resolve(cfg, cfg_size, path, &r); s != FJ_OK) return s;
  const fj_key_info& k = *r.key;
  if (r.i >= 0 || k.type != FJ_KEY_ENUM) return FJ_ERR_BAD_KIND;
  for (size_t c = 0; c < k.n_choices; ++c) {
    if (std::strcmp(k.choices[c], value) == 0) {
      fjc::set_at(cfg, k.offset, static_cast<int32_t>(c));
      return FJ_OK;
    }
  }
  return FJ_ERR_BAD_KIND;
}

int32_t fj_config_get_string(const fj_config* cfg, size_t cfg_size, const char* path, const char** value) {
  if (value == nullptr) return FJ_ERR_NULL_POINTER;
  *value = nullptr;
  Ref r;
  if (const int32_t s = fjc::resolve(cfg, cfg_size, path, &r); s != FJ_OK) return s;
  const fj_key_info& k = *r.key;
  if (r.i >= 0 || k.type != FJ_KEY_ENUM) return FJ_ERR_BAD_KIND;
  const int32_t v = fjc::get_at<int32_t>(cfg, k.offset);
  if (v < 0 || static_cast<size_t>(v) >= k.n_choices) return FJ_ERR_BAD_KIND;
  *value = k.choices[v];
  return FJ_OK;
}

int32_t fj_config_set_doubles(fj_config* cfg, size_t cfg_size, const char* path, const double* values, size_t n) {
  if (values == nullptr && n > 0) return FJ_ERR_NULL_POINTER;
  Ref r;
  if (const int32_t s = fjc::resolve(cfg, cfg_size, path, &r); s != FJ_OK) return s;
  const fj_key_info& k = *r.key;
  if (r.i >= 0) return FJ_ERR_BAD_KIND;
  switch (k.type) {
    case FJ_KEY_DOUBLE:
    case FJ_KEY_OPTIONAL:
      if (n != k.count) return FJ_ERR_BAD_LENGTH;
      break;
    case FJ_KEY_PAIRS:
    case FJ_KEY_RANGES:
      if (n != 2 * k.count) return FJ_ERR_BAD_LENGTH;
      break;
    case FJ_KEY_LIST:
      if (n > k.count) return FJ_ERR_BAD_LENGTH;
      for (size_t i = n; i < k.count; ++i) fjc::set_at(cfg, k.offset + i * sizeof(double), 0.0);
      fjc::set_at(cfg, k.count_offset, static_cast<int32_t>(n));
      break;
    default: return FJ_ERR_BAD_KIND;
  }
  for (size_t i = 0; i < n; ++i) fjc::set_at(cfg, k.offset + i * sizeof(double), values[i]);
  return FJ_OK;
}

int32_t fj_config_get_doubles(const fj_config* cfg, size_t cfg_size, const char* path, double* values, size_t cap,
                              size_t* n) {
  if (n == nullptr || (values == nullptr && cap > 0)) return FJ_ERR_NULL_POINTER;
  *n = 0;
  Ref r;
  if (const int32_t s = fjc::resolve(cfg, cfg_size, path, &r); s != FJ_OK) return s;
  const fj_key_info& k = *r.key;
  if (r.i >= 0) return FJ_ERR_BAD_KIND;
  size_t count = 0;
  switch (k.type) {
    case FJ_KEY_DOUBLE:
    case FJ_KEY_OPTIONAL: count = k.count; break;
    case FJ_KEY_PAIRS:
    case FJ_KEY_RANGES: count = 2 * k.count; break;
    case FJ_KEY_LIST: {
      const int32_t used = fjc::get_at<int32_t>(cfg, k.count_offset);
      count = used < 0 ? 0 : (static_cast<size_t>(used) > k.count ? k.count : static_cast<size_t>(used));
      break;
    }
    default: return FJ_ERR_BAD_KIND;
  }
  if (cap < count) return FJ_ERR_BAD_LENGTH;
  for (size_t i = 0; i < count; ++i) values[i] = fjc::get_at<double>(cfg, k.offset + i * sizeof(double));
  *n = count;
  return FJ_OK;
}

}  // extern "C"
