// flexjoint C API: the closed-loop simulation handle (fj_sim_*). The output signals of fj_sim_step
// and fj_sim_run are the rows of FJ_SIM_OUTPUT_LIST (outputs.def): the buffer checks, the copy-out
// of each sample and the NaN fill after a stop are generated from it.
#include <cmath>
#include <cstring>

#include "c_api_objects.hpp"
#include "flexjoint/outputs.def"

using flexjoint::ClosedLoop;
using flexjoint::Diagnostic;
using flexjoint::PlantParams;
using flexjoint::Sample;
using flexjoint::SimConfig;
using flexjoint::Status;

namespace {

int32_t resolve(const fj_sim* h, fj_sim** out) noexcept {
  *out = fjc::live_sim(h);
  if (*out != nullptr) return FJ_OK;
  return h == nullptr ? FJ_ERR_NULL_POINTER : FJ_ERR_BAD_HANDLE;
}

int32_t record(fj_sim* sim, const Diagnostic& d) noexcept {
  sim->last_error = d;
  return fjc::code(d.status);
}

int32_t record(fj_sim* sim, Status s, const char* message) noexcept {
  sim->last_error.status = s;
  std::snprintf(sim->last_error.message, sizeof(sim->last_error.message), "%s", message);
  return fjc::code(s);
}

template <typename F>
int32_t guarded(fj_sim* sim, F&& body) noexcept {
  return fjc::guard(static_cast<F&&>(body), [sim](Status s, const char* m) { record(sim, s, m); });
}

// The run stopped at this sample: say when and why.
int32_t record_stop(fj_sim* sim) noexcept {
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

// ---- one sample into the caller's struct (fjc::assign, fjc::put: c_api_objects.hpp) --------------------
void write_sample(const Sample& s, fj_sample* out) noexcept {
#define FJ_SAMPLE_1(name) fjc::assign(out->name, s.name);
#define FJ_SAMPLE_0(name)
#define FJ_X(name, type, cols, fill, in_sample, estimate, unit, minor, doc) FJ_SAMPLE_##in_sample(name)
  FJ_SIM_OUTPUT_LIST(FJ_X)
#undef FJ_X
}

inline void set_nan(double& d) noexcept { d = fjc::kNan; }
inline void set_nan(double (&d)[4]) noexcept {
  for (double& v : d) v = fjc::kNan;
}

// The stopped sample's output: NaN, except t (and flags 0).
void stop_sample(double t, fj_sample* out) noexcept {
#define FJ_STOP_FILL_TIME(name, cols) out->name = t;
#define FJ_STOP_FILL_NAN(name, cols) set_nan(out->name);
#define FJ_STOP_FILL_ZERO(name, cols) out->name = 0;
#define FJ_STOP_FILL_STOP(name, cols)
#define FJ_STOP_1(name, cols, fill) FJ_STOP_##fill(name, cols)
#define FJ_STOP_0(name, cols, fill)
#define FJ_X(name, type, cols, fill, in_sample, estimate, unit, minor, doc) FJ_STOP_##in_sample(name, cols, fill)
  FJ_SIM_OUTPUT_LIST(FJ_X)
#undef FJ_X
}

// The rows after a stop (fj_sim_run): NaN, the stop code, times continuing on the grid.
inline void fill_row(double* d, int cols) noexcept {
  for (int c = 0; c < cols; ++c) d[c] = fjc::kNan;
}
inline void fill_time(double* d, double t) noexcept { *d = t; }
inline void fill_code(int32_t* d, Status st) noexcept { *d = fjc::code(st); }
// (which overloads the table of outputs.def uses depends on its rows)
inline void fill_zero(int32_t* d) noexcept { *d = 0; }
[[maybe_unused]] inline void fill_zero(double* d) noexcept { *d = 0.0; }

}  // namespace

extern "C" {

int32_t fj_sim_create(const fj_config* cfg, size_t cfg_size, fj_sim** out, char* err, size_t err_len) {
  if (out == nullptr) return fjc::say(err, err_len, FJ_ERR_NULL_POINTER, "fj_sim_create: out is NULL");
  *out = nullptr;
  return fjc::guard([&]() -> int32_t {
    Diagnostic d;
    fj_config full;
    if (const int32_t s = fjc::read_config(cfg, cfg_size, &full, "fj_sim_create", &d); s != FJ_OK)
      return fjc::say(err, err_len, s, d.message);
    SimConfig sc;
    if (const Status s = fjc::to_sim_config(full, &sc, &d); s != Status::ok)
      return fjc::say(err, err_len, fjc::code(s), d.message);
    fj_sim* sim = new (std::nothrow) fj_sim();
    if (sim == nullptr) return fjc::say(err, err_len, FJ_ERR_ALLOCATION, "fj_sim_create: out of memory");
    if (const Status s = sim->loop.configure(sc, &d); s != Status::ok) {
      delete sim;
      return fjc::say(err, err_len, fjc::code(s), d.message);
    }
    const std::uintptr_t token = fjc::register_handle(sim, fjc::HandleKind::sim);
    if (token == 0) {
      delete sim;
      return fjc::say(err, err_len, FJ_ERR_ALLOCATION, "fj_sim_create: out of memory (handle table)");
    }
    *out = reinterpret_cast<fj_sim*>(token);
    return FJ_OK;
  }, [&](Status s, const char* m) { fjc::say(err, err_len, fjc::code(s), m); });
}

int32_t fj_sim_destroy(fj_sim* h) {
  if (h == nullptr) return FJ_OK;
  void* obj = fjc::release_handle(reinterpret_cast<std::uintptr_t>(h), fjc::HandleKind::sim);
  if (obj == nullptr) return FJ_ERR_BAD_HANDLE;
  delete static_cast<fj_sim*>(obj);
  return FJ_OK;
}

int32_t fj_sim_configure(fj_sim* h, const fj_config* cfg, size_t cfg_size) {
  fj_sim* sim = nullptr;
  if (const int32_t s = resolve(h, &sim); s != FJ_OK) return s;
  return guarded(sim, [&]() -> int32_t {
    Diagnostic d;
    fj_config full;
    if (fjc::read_config(cfg, cfg_size, &full, "fj_sim_configure", &d) != FJ_OK) return record(sim, d);
    SimConfig sc;
    if (fjc::to_sim_config(full, &sc, &d) != Status::ok) return record(sim, d);
    if (sc.reference_kind == flexjoint::ReferenceKind::samples && !sim->reference_segments.empty())
      sc.reference_samples = {sim->reference_segments.data(), static_cast<int>(sim->reference_segments.size()),
                              sim->reference_tolerance};  // the segments this handle holds
    if (sim->loop.configure(sc, &d) != Status::ok) return record(sim, d);
    sim->last_error.clear();
    return FJ_OK;
  });
}

int32_t fj_sim_set_reference_samples(fj_sim* h, const double* breaks, size_t n_breaks, const double* coefs,
                                     size_t coefs_len, int32_t degree, double continuity_tolerance) {
  fj_sim* sim = nullptr;
  if (const int32_t s = resolve(h, &sim); s != FJ_OK) return s;
  constexpr const char* kWhat = "fj_sim_set_reference_samples";
  if (breaks == nullptr || coefs == nullptr) {
    Diagnostic d;
    flexjoint::fail(&d, Status::null_pointer, "%s: %s is NULL", kWhat, breaks == nullptr ? "breaks" : "coefs");
    return record(sim, d);
  }
  if (degree < 0 || degree > flexjoint::kTrajDegree) {
    Diagnostic d;
    flexjoint::fail(&d, Status::out_of_range, "%s: degree must be 0..%d (got %d)", kWhat, flexjoint::kTrajDegree,
                    static_cast<int>(degree));
    return record(sim, d);
  }
  // n_breaks - 1 segments; an int count for the core, and (degree + 1) coefficients each without overflow
  constexpr size_t kMaxSegments = static_cast<size_t>(std::numeric_limits<int>::max() / (flexjoint::kTrajDegree + 1));
  if (n_breaks < 2 || n_breaks - 1 > kMaxSegments) {
    Diagnostic d;
    flexjoint::fail(&d, Status::bad_length, "%s: n_breaks must be 2 .. %zu (segments + 1), got %zu", kWhat,
                    kMaxSegments + 1, n_breaks);
    return record(sim, d);
  }
  const size_t n = n_breaks - 1, per = static_cast<size_t>(degree) + 1;
  if (coefs_len != n * per) {
    Diagnostic d;
    flexjoint::fail(&d, Status::bad_length,
                    "%s: coefs holds %zu values; %zu segments of degree %d need %zu (row i: the coefficients of "
                    "(t - breaks[i])^0 .. ^%d)", kWhat, coefs_len, n, static_cast<int>(degree), n * per,
                    static_cast<int>(degree));
    return record(sim, d);
  }
  if (!std::isfinite(continuity_tolerance) || continuity_tolerance < 0.0) {
    Diagnostic d;
    flexjoint::fail(&d, Status::out_of_range, "%s: continuity_tolerance must be finite and >= 0 (got %g)", kWhat,
                    continuity_tolerance);
    return record(sim, d);
  }
  return guarded(sim, [&]() -> int32_t {
    Diagnostic d;
    std::vector<flexjoint::TrajSegment> segments(n);
    for (size_t i = 0; i < n; ++i) {
      const double t0 = breaks[i], t1 = breaks[i + 1];
      if (!std::isfinite(t0) || !std::isfinite(t1)) {
        flexjoint::fail(&d, Status::not_finite, "%s: breaks[%zu] is not finite", kWhat,
                        std::isfinite(t0) ? i + 1 : i);
        return record(sim, d);
      }
      if (!(t1 > t0)) {
        flexjoint::fail(&d, Status::out_of_range, "%s: the breaks must increase (breaks[%zu] = %.9g, breaks[%zu] = %.9g)",
                        kWhat, i, t0, i + 1, t1);
        return record(sim, d);
      }
      for (size_t j = 0; j < per; ++j)
        if (!std::isfinite(coefs[i * per + j])) {
          flexjoint::fail(&d, Status::not_finite, "%s: coefs[%zu] (segment %zu, power %zu) is not finite", kWhat,
                          i * per + j, i, j);
          return record(sim, d);
        }
      flexjoint::make_segment(t0, t1 - t0, coefs + i * per, static_cast<int>(degree), &segments[i]);
    }
    SimConfig sc = sim->loop.config();
    sc.reference_kind = flexjoint::ReferenceKind::samples;
    sc.reference_samples = {segments.data(), static_cast<int>(n), continuity_tolerance};
    if (sim->loop.configure(sc, &d) != Status::ok) return record(sim, d);
    sim->reference_segments.swap(segments);  // the buffer the loop points at moves with the swap
    sim->reference_tolerance = continuity_tolerance;
    sim->last_error.clear();
    return FJ_OK;
  });
}

int32_t fj_sim_get_config(const fj_sim* h, fj_config* cfg, size_t cfg_size) {
  fj_sim* sim = nullptr;
  if (const int32_t s = resolve(h, &sim); s != FJ_OK) return s;
  if (cfg == nullptr) return FJ_ERR_NULL_POINTER;
  if (!fjc::known_size(FJ_STRUCT_CONFIG, cfg_size, nullptr, nullptr, nullptr)) return FJ_ERR_ABI_MISMATCH;
  return fjc::guard([&]() -> int32_t {
    fjc::write_config(fjc::from_sim_config(sim->loop.config()), cfg, cfg_size);
    return FJ_OK;
  });
  return FJ_OK;
}

int32_t fj_sim_reset(fj_sim* h) {
  fj_sim* sim = nullptr;
  if (const int32_t s = resolve(h, &sim); s != FJ_OK) return s;
  sim->loop.reset();
  sim->last_error.clear();
  return FJ_OK;
}

int32_t fj_sim_set_plant_params(fj_sim* h, const double* params, size_t len) {
  fj_sim* sim = nullptr;
  if (const int32_t s = resolve(h, &sim); s != FJ_OK) return s;
  if (params == nullptr) return record(sim, Status::null_pointer, "fj_sim_set_plant_params: params is NULL");
  if (len != 4)
    return record(sim, Status::bad_length, "fj_sim_set_plant_params: params must hold 4 values [I, J, K, Mgl]");
  PlantParams p = sim->loop.plant().params();  // the losses (friction, lag) are kept
  p.link_inertia = params[0];
  p.motor_inertia = params[1];
  p.stiffness = params[2];
  p.gravity_torque = params[3];
  Diagnostic d;
  if (sim->loop.set_plant_params(p, &d) != Status::ok) return record(sim, d);
  return FJ_OK;
}

int32_t fj_sim_set_controller(fj_sim* h, const fj_config* cfg, size_t cfg_size) {
  fj_sim* sim = nullptr;
  if (const int32_t s = resolve(h, &sim); s != FJ_OK) return s;
  return guarded(sim, [&]() -> int32_t {
    Diagnostic d;
    fj_config given;
    if (fjc::read_config(cfg, cfg_size, &given, "fj_sim_set_controller", &d) != FJ_OK) return record(sim, d);
    fj_config next = fjc::from_sim_config(sim->loop.config());
    fjc::copy_section(given, &next, "controller.");
    SimConfig sc;
    if (fjc::to_sim_config(next, &sc, &d) != Status::ok) return record(sim, d);
    if (sim->loop.set_controller(sc.controller, &d) != Status::ok) return record(sim, d);
    return FJ_OK;
  });
}

int32_t fj_sim_step(fj_sim* h, fj_sample* out, size_t out_size) {
  fj_sim* sim = nullptr;
  if (const int32_t s = resolve(h, &sim); s != FJ_OK) return s;
  if (out != nullptr && !fjc::known_size(FJ_STRUCT_SAMPLE, out_size, nullptr, nullptr, nullptr)) {
    Diagnostic d;
    fjc::known_size(FJ_STRUCT_SAMPLE, out_size, "fj_sim_step", "out_size", &d);
    return record(sim, d);
  }
  const double t = sim->loop.time();
  Sample s;
  const Status st = sim->loop.step(&s);
  fj_sample full;
  fj_sample* dst = out == nullptr || out_size == sizeof(fj_sample) ? out : &full;
  if (st == Status::ok) {
    if (dst != nullptr) write_sample(s, dst);
  } else if (dst != nullptr) {
    stop_sample(t, dst);
  }
  if (dst == &full) fjc::write_prefix(full, out, out_size);
  if (st == Status::ok) return FJ_OK;
  if (st == Status::stopped)
    return record(sim, st, "fj_sim_step: the run has stopped (diverged or faulted); call fj_sim_reset");
  return record_stop(sim);
}

int32_t fj_sim_run(fj_sim* h, size_t n_steps, const fj_run_buffers* buffers, size_t buffers_size, size_t* n_valid) {
  fj_sim* sim = nullptr;
  if (const int32_t s = resolve(h, &sim); s != FJ_OK) return s;
  if (buffers == nullptr) return record(sim, Status::null_pointer, "fj_sim_run: buffers is NULL");
  Diagnostic d;
  if (!fjc::known_size(FJ_STRUCT_RUN_BUFFERS, buffers_size, "fj_sim_run", "buffers_size", &d)) return record(sim, d);
  if (n_valid != nullptr) *n_valid = 0;
  fj_run_buffers full;
  std::memset(&full, 0, sizeof full);  // signals the caller's struct does not have: skipped
  fjc::read_prefix(buffers, buffers_size, &full);
  const fj_run_buffers* b = &full;
  struct Field {
    const void* ptr;
    size_t len;
    size_t width;
    const char* name;
  };
  const Field fields[] = {
#define FJ_X(name, type, cols, fill, in_sample, estimate, unit, minor, doc) {b->name, b->name##_len, cols, #name},
      FJ_SIM_OUTPUT_LIST(FJ_X)
#undef FJ_X
  };
  for (const Field& f : fields) {
    if (f.ptr == nullptr && f.len != 0) {
      flexjoint::fail(&d, Status::null_pointer, "fj_sim_run: buffer %s is NULL but its length is %zu", f.name, f.len);
      return record(sim, d);
    }
    if (f.ptr != nullptr && (n_steps > f.len / f.width)) {
      flexjoint::fail(&d, Status::bad_length, "fj_sim_run: buffer %s holds %zu values, %zu steps need %zu", f.name,
                      f.len, n_steps, n_steps * f.width);
      return record(sim, d);
    }
  }
  if (sim->loop.stopped())
    return record(sim, Status::stopped, "fj_sim_run: the run has stopped (diverged or faulted); call fj_sim_reset");
  // The batch loop (ClosedLoop::run_into, every stage inlined) scatters each sample into the caller's
  // arrays; the estimates are computed only when one of their arrays is given.
  const bool estimates = false
#define FJ_ESTIMATE_1(name) || b->name != nullptr
#define FJ_ESTIMATE_0(name)
#define FJ_X(name, type, cols, fill, in_sample, estimate, unit, minor, doc) FJ_ESTIMATE_##estimate(name)
      FJ_SIM_OUTPUT_LIST(FJ_X)
#undef FJ_X
      ;
  size_t i = 0;
  const Status st = sim->loop.run_into(
      n_steps, estimates,
      [b](std::size_t k, const Sample& s) noexcept {
// A signal of the sample, or the row's status (the one output that is not in Sample).
#define FJ_COPY_1(name, cols) \
  if (b->name) fjc::put(b->name + (cols) * k, s.name);
#define FJ_COPY_0(name, cols) \
  if (b->name) b->name[k] = FJ_OK;
#define FJ_X(name, type, cols, fill, in_sample, estimate, unit, minor, doc) FJ_COPY_##in_sample(name, cols)
        FJ_SIM_OUTPUT_LIST(FJ_X)
#undef FJ_X
#undef FJ_COPY_0
#undef FJ_COPY_1
      },
      &i);
  if (st != Status::ok) {
    // Fill the rest: NaN, the stop code, times continuing on the grid (the loop's time is the
    // stopped sample's).
    const double t = sim->loop.time();
    for (size_t j = i; j < n_steps; ++j) {
      const double tj = t + static_cast<double>(j - i) * sim->loop.config().dt;
#define FJ_FILL_FILL_TIME(name, cols) fill_time(b->name + j, tj);
#define FJ_FILL_FILL_NAN(name, cols) fill_row(b->name + (cols) * j, cols);
#define FJ_FILL_FILL_STOP(name, cols) fill_code(b->name + j, st);
#define FJ_FILL_FILL_ZERO(name, cols) fill_zero(b->name + j);
#define FJ_X(name, type, cols, fill, in_sample, estimate, unit, minor, doc) \
  if (b->name) FJ_FILL_##fill(name, cols)
      FJ_SIM_OUTPUT_LIST(FJ_X)
#undef FJ_X
    }
    record_stop(sim);
  }
  if (n_valid != nullptr) *n_valid = i;
  return fjc::code(st);
}

int32_t fj_sim_time(const fj_sim* h, double* t) {
  fj_sim* sim = nullptr;
  if (const int32_t s = resolve(h, &sim); s != FJ_OK) return s;
  if (t == nullptr) return FJ_ERR_NULL_POINTER;
  *t = sim->loop.time();
  return FJ_OK;
}

int32_t fj_sim_stopped_at(const fj_sim* h, double* t) {
  fj_sim* sim = nullptr;
  if (const int32_t s = resolve(h, &sim); s != FJ_OK) return s;
  if (t == nullptr) return FJ_ERR_NULL_POINTER;
  *t = sim->loop.stopped_at();
  return FJ_OK;
}

const char* fj_sim_last_error(const fj_sim* h) {
  if (h == nullptr) return "NULL handle";
  const fj_sim* sim = fjc::live_sim(h);
  if (sim == nullptr) return "not a live simulation handle (destroyed or never created)";
  return sim->last_error.message;
}

}  // extern "C"
