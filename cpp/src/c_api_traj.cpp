// flexjoint C API: the trajectory generator alone (fj_traj_*), over flexjoint::Trajectory
// (trajectory.hpp). Like fj_ctrl: one placed by fj_traj_init is the caller's memory marked live by a
// magic word; one from fj_traj_create is also behind a token of the handle table (c_api_handles.cpp),
// so a destroyed heap trajectory is refused, never read or freed again. The moves are planned in
// init / create / configure (validate-then-commit: Trajectory::configure_moves changes nothing on
// failure); step / sample / reset are the core's real-time calls.
#include <cmath>
#include <cstring>

#include "c_api_internal.hpp"

using flexjoint::Diagnostic;
using flexjoint::Status;

struct fj_traj {
  static constexpr std::uint32_t kMagic = 0x666a7472u;  // "fjtr"
  std::uint32_t magic = kMagic;
  bool owned = false;  // from fj_traj_create: destroy frees it
  flexjoint::Trajectory trajectory;
  flexjoint::Diagnostic last_error;
};

static_assert(sizeof(fj_traj) <= FJ_TRAJ_STORAGE_BYTES, "FJ_TRAJ_STORAGE_BYTES is too small");
static_assert(alignof(fj_traj) <= FJ_TRAJ_STORAGE_ALIGN, "FJ_TRAJ_STORAGE_ALIGN is too small");
static_assert(alignof(fj_traj) >= 2, "a placed trajectory's address must have bit 0 clear (tokens set it)");
static_assert(FJ_TRAJ_MAX_MOVES == flexjoint::kMaxMoves, "FJ_TRAJ_MAX_MOVES and kMaxMoves differ");
static_assert(FJ_TRAJ_FEASIBILITY_STRETCH == static_cast<int>(flexjoint::Feasibility::stretch) &&
                  FJ_TRAJ_FEASIBILITY_ERROR == static_cast<int>(flexjoint::Feasibility::error),
              "fj_traj_feasibility and Feasibility differ");
static_assert(FJ_TRAJ_BOUND_TORQUE == static_cast<int>(flexjoint::MoveBound::torque) &&
                  FJ_TRAJ_BOUND_VELOCITY == static_cast<int>(flexjoint::MoveBound::velocity),
              "fj_traj_bound and MoveBound differ");

namespace {

bool live(const fj_traj* c) noexcept {
  return c != nullptr && *static_cast<const volatile std::uint32_t*>(&c->magic) == fj_traj::kMagic;
}

void end(fj_traj* c) noexcept {
  volatile std::uint32_t* magic = &c->magic;
  c->~fj_traj();
  *magic = 0;
}

fj_traj* object(const fj_traj* h) noexcept {
  if (fjc::is_token(h))
    return static_cast<fj_traj*>(fjc::lookup_handle(reinterpret_cast<std::uintptr_t>(h), fjc::HandleKind::traj));
  return const_cast<fj_traj*>(h);
}

int32_t resolve(const fj_traj* h, fj_traj** out) noexcept {
  if (h == nullptr) return FJ_ERR_NULL_POINTER;
  fj_traj* c = object(h);
  if (!live(c)) return FJ_ERR_BAD_HANDLE;
  *out = c;
  return FJ_OK;
}

int32_t record(fj_traj* c, const Diagnostic& d) noexcept {
  c->last_error = d;
  return fjc::code(d.status);
}

int32_t record(fj_traj* c, Status s, const char* message) noexcept {
  c->last_error.status = s;
  std::snprintf(c->last_error.message, sizeof(c->last_error.message), "%s", message);
  return fjc::code(s);
}

fj_traj_spec default_spec() noexcept {
  fj_traj_spec s;
  std::memset(&s, 0, sizeof(s));
  const double inf = std::numeric_limits<double>::infinity();
  const flexjoint::PlantParams p{};
  s.abi_version = FJ_ABI_VERSION;
  s.struct_size = sizeof(fj_traj_spec);
  s.dt = 0.001;
  s.start = 0.0;
  s.initial_hold = 0.0;
  s.max_velocity = inf;
  s.max_acceleration = inf;
  s.max_jerk = inf;
  s.feasibility = FJ_TRAJ_FEASIBILITY_OFF;
  s.reserved = 0;
  s.torque_fraction = 1.0;
  s.torque_limit = inf;
  s.plant[0] = p.link_inertia;
  s.plant[1] = p.motor_inertia;
  s.plant[2] = p.stiffness;
  s.plant[3] = p.gravity_torque;
  return s;
}

// An optional array of n values: NULL with length 0 (all zero), or exactly n values.
Status read_list(const double* values, size_t len, size_t n, const char* fn, const char* name, Diagnostic* d) noexcept {
  if (values == nullptr && len == 0) return Status::ok;
  if (values == nullptr) return flexjoint::fail(d, Status::null_pointer, "%s: %s is NULL with length %zu", fn, name, len);
  if (len != n)
    return flexjoint::fail(d, Status::bad_length, "%s: %s has %zu values, targets %zu (one per move, or NULL with 0)",
                           fn, name, len, n);
  return Status::ok;
}

// The spec and moves of a caller's arguments, checked (sizes, lengths), and the model.
Status read_moves(const fj_traj_spec* spec, size_t spec_size, const double* targets, size_t n_targets,
                  const double* dwell, size_t dwell_len, const double* durations, size_t durations_len,
                  const char* fn, flexjoint::MovesSpec* moves, flexjoint::TrajectoryModel* model, double* dt,
                  Diagnostic* d) noexcept {
  if (spec == nullptr) return flexjoint::fail(d, Status::null_pointer, "%s: spec is NULL", fn);
  if (!fjc::known_size(FJ_STRUCT_TRAJ_SPEC, spec_size, fn, "spec_size", d)) return Status::abi_mismatch;
  if (spec->abi_version != FJ_ABI_VERSION || spec->struct_size != spec_size)
    return flexjoint::fail(d, Status::abi_mismatch,
                           "%s: spec header {abi_version %u, struct_size %u} is not {%d, spec_size %zu}: fill it with "
                           "fj_traj_spec_default",
                           fn, static_cast<unsigned>(spec->abi_version), static_cast<unsigned>(spec->struct_size),
                           FJ_ABI_VERSION, spec_size);  // uint32_t is unsigned long on arm-none-eabi
  fj_traj_spec full = default_spec();
  fjc::read_prefix(spec, spec_size, &full);
  if (targets == nullptr && n_targets > 0) return flexjoint::fail(d, Status::null_pointer, "%s: targets is NULL", fn);
  if (n_targets > static_cast<size_t>(flexjoint::kMaxMoves))
    return flexjoint::fail(d, Status::out_of_range, "reference.move_targets: at most %d moves (got %zu)", flexjoint::kMaxMoves,
                           n_targets);
  if (Status s = read_list(dwell, dwell_len, n_targets, fn, "dwell", d); s != Status::ok) return s;
  if (Status s = read_list(durations, durations_len, n_targets, fn, "durations", d); s != Status::ok) return s;
  if (full.feasibility < FJ_TRAJ_FEASIBILITY_OFF || full.feasibility > FJ_TRAJ_FEASIBILITY_STRETCH)
    return flexjoint::fail(d, Status::bad_kind, "reference.feasibility must be off (0), error (1) or stretch (2) (got %d)",
                           static_cast<int>(full.feasibility));  // int32_t is long on arm-none-eabi
  flexjoint::MovesSpec m;
  m.start = full.start;
  m.initial_hold = full.initial_hold;
  m.n_moves = static_cast<int>(n_targets);
  for (size_t i = 0; i < n_targets; ++i) {
    m.moves[i].target = targets[i];
    m.moves[i].dwell = dwell != nullptr ? dwell[i] : 0.0;
    m.moves[i].duration = durations != nullptr ? durations[i] : 0.0;
  }
  m.max_velocity = full.max_velocity;
  m.max_acceleration = full.max_acceleration;
  m.max_jerk = full.max_jerk;
  m.feasibility = static_cast<flexjoint::Feasibility>(full.feasibility);
  m.torque_fraction = full.torque_fraction;
  flexjoint::TrajectoryModel mod;
  mod.plant.link_inertia = full.plant[0];
  mod.plant.motor_inertia = full.plant[1];
  mod.plant.stiffness = full.plant[2];
  mod.plant.gravity_torque = full.plant[3];
  mod.torque_limit = full.torque_limit;
  *moves = m;
  *model = mod;
  *dt = full.dt;
  return Status::ok;
}

int32_t init_in(void* mem, size_t mem_len, const fj_traj_spec* spec, size_t spec_size, const double* targets,
                size_t n_targets, const double* dwell, size_t dwell_len, const double* durations, size_t durations_len,
                fj_traj** out, char* err, size_t err_len, const char* fn) noexcept {
  if (out == nullptr) return fjc::say(err, err_len, FJ_ERR_NULL_POINTER, "fj_traj_init: out is NULL");
  *out = nullptr;
  if (mem == nullptr) return fjc::say(err, err_len, FJ_ERR_NULL_POINTER, "fj_traj_init: mem is NULL");
  if (mem_len < sizeof(fj_traj)) {
    char msg[160];
    std::snprintf(msg, sizeof(msg), "fj_traj_init: mem_len = %zu bytes, the trajectory needs %zu (fj_traj_size)",
                  mem_len, sizeof(fj_traj));
    return fjc::say(err, err_len, FJ_ERR_BAD_LENGTH, msg);
  }
  if (reinterpret_cast<std::uintptr_t>(mem) % alignof(fj_traj) != 0) {
    char msg[160];
    std::snprintf(msg, sizeof(msg), "fj_traj_init: mem is not aligned to %zu bytes (fj_traj_size)", alignof(fj_traj));
    return fjc::say(err, err_len, FJ_ERR_OUT_OF_RANGE, msg);
  }
  return fjc::guard([&]() -> int32_t {
    Diagnostic d;
    flexjoint::MovesSpec moves;
    flexjoint::TrajectoryModel model;
    double dt = 0.0;
    if (const Status s = read_moves(spec, spec_size, targets, n_targets, dwell, dwell_len, durations, durations_len, fn,
                                    &moves, &model, &dt, &d);
        s != Status::ok)
      return fjc::say(err, err_len, fjc::code(s), d.message);
    fj_traj* c = new (mem) fj_traj();
    if (const Status s = c->trajectory.configure_moves(moves, model, dt, &d); s != Status::ok) {
      end(c);
      return fjc::say(err, err_len, fjc::code(s), d.message);
    }
    c->owned = false;
    *out = c;
    return FJ_OK;
  }, [&](Status s, const char* m) { fjc::say(err, err_len, fjc::code(s), m); });
}

}  // namespace

extern "C" {

int32_t fj_traj_spec_default(fj_traj_spec* spec, size_t spec_size) {
  if (spec == nullptr) return FJ_ERR_NULL_POINTER;
  if (!fjc::known_size(FJ_STRUCT_TRAJ_SPEC, spec_size, nullptr, nullptr, nullptr)) return FJ_ERR_ABI_MISMATCH;
  fj_traj_spec full = default_spec();
  full.struct_size = static_cast<uint32_t>(spec_size);
  fjc::write_prefix(full, spec, spec_size);
  return FJ_OK;
}

int32_t fj_traj_size(size_t* bytes, size_t* align) {
  if (bytes != nullptr) *bytes = sizeof(fj_traj);
  if (align != nullptr) *align = alignof(fj_traj);
  return FJ_OK;
}

int32_t fj_traj_init(void* mem, size_t mem_len, const fj_traj_spec* spec, size_t spec_size, const double* targets,
                     size_t n_targets, const double* dwell, size_t dwell_len, const double* durations,
                     size_t durations_len, fj_traj** out, char* err, size_t err_len) {
  return init_in(mem, mem_len, spec, spec_size, targets, n_targets, dwell, dwell_len, durations, durations_len, out,
                 err, err_len, "fj_traj_init");
}

int32_t fj_traj_create(const fj_traj_spec* spec, size_t spec_size, const double* targets, size_t n_targets,
                       const double* dwell, size_t dwell_len, const double* durations, size_t durations_len,
                       fj_traj** out, char* err, size_t err_len) {
  if (out == nullptr) return fjc::say(err, err_len, FJ_ERR_NULL_POINTER, "fj_traj_create: out is NULL");
  *out = nullptr;
  if (!fjc::kHasHeap)
    return fjc::say(err, err_len, FJ_ERR_ALLOCATION,
                    "fj_traj_create: this firmware library has no heap (place the trajectory with fj_traj_size and fj_traj_init)");
  return fjc::guard([&]() -> int32_t {
    void* mem = fjc::heap_alloc(sizeof(fj_traj), alignof(fj_traj));
    if (mem == nullptr) return fjc::say(err, err_len, FJ_ERR_ALLOCATION, "fj_traj_create: out of memory");
    fj_traj* c = nullptr;
    const int32_t s = init_in(mem, sizeof(fj_traj), spec, spec_size, targets, n_targets, dwell, dwell_len, durations,
                              durations_len, &c, err, err_len, "fj_traj_create");
    if (s != FJ_OK) {
      fjc::heap_free(mem, alignof(fj_traj));
      return s;
    }
    c->owned = true;
    const std::uintptr_t token = fjc::register_handle(c, fjc::HandleKind::traj);
    if (token == 0) {
      end(c);
      fjc::heap_free(mem, alignof(fj_traj));
      return fjc::say(err, err_len, FJ_ERR_ALLOCATION, "fj_traj_create: out of memory (handle table)");
    }
    *out = reinterpret_cast<fj_traj*>(token);
    return FJ_OK;
  }, [&](Status s, const char* m) { fjc::say(err, err_len, fjc::code(s), m); });
}

int32_t fj_traj_destroy(fj_traj* h) {
  if (h == nullptr) return FJ_OK;
  if (fjc::is_token(h)) {
    void* obj = fjc::release_handle(reinterpret_cast<std::uintptr_t>(h), fjc::HandleKind::traj);
    if (obj == nullptr) return FJ_ERR_BAD_HANDLE;
    end(static_cast<fj_traj*>(obj));
    fjc::heap_free(obj, alignof(fj_traj));
    return FJ_OK;
  }
  if (!live(h)) return FJ_ERR_BAD_HANDLE;
  if (h->owned) return FJ_ERR_BAD_HANDLE;  // a heap trajectory's memory, not its handle
  end(h);
  return FJ_OK;
}

int32_t fj_traj_configure(fj_traj* h, const fj_traj_spec* spec, size_t spec_size, const double* targets,
                          size_t n_targets, const double* dwell, size_t dwell_len, const double* durations,
                          size_t durations_len) {
  fj_traj* c = nullptr;
  if (const int32_t s = resolve(h, &c); s != FJ_OK) return s;
  return fjc::guard([&]() -> int32_t {
    Diagnostic d;
    flexjoint::MovesSpec moves;
    flexjoint::TrajectoryModel model;
    double dt = 0.0;
    if (read_moves(spec, spec_size, targets, n_targets, dwell, dwell_len, durations, durations_len,
                   "fj_traj_configure", &moves, &model, &dt, &d) != Status::ok)
      return record(c, d);
    if (c->trajectory.configure_moves(moves, model, dt, &d) != Status::ok) return record(c, d);
    c->last_error.clear();
    return FJ_OK;
  }, [&](Status s, const char* m) { record(c, s, m); });
}

int32_t fj_traj_reset(fj_traj* h) {
  fj_traj* c = nullptr;
  if (const int32_t s = resolve(h, &c); s != FJ_OK) return s;
  c->trajectory.reset();
  return FJ_OK;
}

int32_t fj_traj_step(fj_traj* h, double* yd, size_t yd_len) {
  fj_traj* c = nullptr;
  if (const int32_t s = resolve(h, &c); s != FJ_OK) return s;
  if (yd == nullptr) return record(c, Status::null_pointer, "fj_traj_step: yd is NULL");
  if (yd_len < 1 || yd_len > flexjoint::kTrajOrder + 1)
    return record(c, Status::bad_length, "fj_traj_step: yd_len must be 1..5 (y_d^(0..yd_len-1))");
  double all[flexjoint::kTrajOrder + 1];
  c->trajectory.step(all);
  for (size_t m = 0; m < yd_len; ++m) yd[m] = all[m];
  return FJ_OK;
}

int32_t fj_traj_sample(fj_traj* h, const double* t, size_t n, double* yd, size_t yd_len) {
  fj_traj* c = nullptr;
  if (const int32_t s = resolve(h, &c); s != FJ_OK) return s;
  constexpr size_t kRow = flexjoint::kTrajOrder + 1;
  if ((t == nullptr || yd == nullptr) && n > 0)
    return record(c, Status::null_pointer, "fj_traj_sample: t or yd is NULL");
  if (n > yd_len / kRow) return record(c, Status::bad_length, "fj_traj_sample: yd_len must be >= 5 n");
  for (size_t i = 0; i < n; ++i)
    if (!std::isfinite(t[i])) return record(c, Status::not_finite, "fj_traj_sample: t[i] must be finite");
  for (size_t i = 0; i < n; ++i) c->trajectory.evaluate(t[i], yd + kRow * i);
  return FJ_OK;
}

int32_t fj_traj_duration(const fj_traj* h, double* duration) {
  fj_traj* c = nullptr;
  if (const int32_t s = resolve(h, &c); s != FJ_OK) return s;
  if (duration == nullptr) return FJ_ERR_NULL_POINTER;
  *duration = c->trajectory.end_time();
  return FJ_OK;
}

int32_t fj_traj_move_count(const fj_traj* h, size_t* n) {
  fj_traj* c = nullptr;
  if (const int32_t s = resolve(h, &c); s != FJ_OK) return s;
  if (n == nullptr) return FJ_ERR_NULL_POINTER;
  *n = static_cast<size_t>(c->trajectory.n_moves());
  return FJ_OK;
}

int32_t fj_traj_move_info(const fj_traj* h, size_t i, double* start_time, double* duration, double* peak_torque,
                          double* peak_torque_time, int32_t* bound) {
  fj_traj* c = nullptr;
  if (const int32_t s = resolve(h, &c); s != FJ_OK) return s;
  if (i >= static_cast<size_t>(c->trajectory.n_moves())) return FJ_ERR_OUT_OF_RANGE;
  const flexjoint::MovePlan& p = c->trajectory.move_plan(static_cast<int>(i));
  if (start_time != nullptr) *start_time = p.start_time;
  if (duration != nullptr) *duration = p.duration;
  if (peak_torque != nullptr) *peak_torque = p.peak_torque;
  if (peak_torque_time != nullptr) *peak_torque_time = p.peak_torque_time;
  if (bound != nullptr) *bound = static_cast<int32_t>(p.bound);
  return FJ_OK;
}

const char* fj_traj_last_error(const fj_traj* h) {
  if (h == nullptr) return "NULL handle";
  const fj_traj* c = object(h);
  if (!live(c)) return "not a live trajectory (destroyed or never initialized)";
  return c->last_error.message;
}

}  // extern "C"
