// flexjoint C API: the controller component (fj_ctrl_*). A controller placed by fj_ctrl_init is the
// caller's memory, marked live by a magic word; one from fj_ctrl_create is also behind a token of the
// handle table (c_api_handles.cpp), so a destroyed heap controller is refused, never read or freed
// again. The outputs of fj_ctrl_step / fj_ctrl_run are the rows of FJ_CTRL_OUTPUT_LIST (outputs.def).
#include <cmath>
#include <cstring>

#include "c_api_objects.hpp"
#include "flexjoint/outputs.def"

using flexjoint::Diagnostic;
using flexjoint::SimConfig;
using flexjoint::Status;

static_assert(sizeof(fj_ctrl) <= FJ_CTRL_STORAGE_BYTES, "FJ_CTRL_STORAGE_BYTES is too small");
static_assert(alignof(fj_ctrl) <= FJ_CTRL_STORAGE_ALIGN, "FJ_CTRL_STORAGE_ALIGN is too small");
static_assert(alignof(fj_ctrl) >= 2, "a placed controller's address must have bit 0 clear (tokens set it)");
static_assert(flexjoint::Controller::kMaxStateSize <= FJ_CTRL_MAX_STATE, "FJ_CTRL_MAX_STATE is too small");

namespace {

// The magic word is read and cleared through volatile: its clearing happens
// as the object's lifetime ends, a store the compiler could otherwise drop.
bool live(const fj_ctrl* c) noexcept {
  return c != nullptr && *static_cast<const volatile std::uint32_t*>(&c->magic) == fj_ctrl::kMagic;
}

void end(fj_ctrl* c) noexcept {
  volatile std::uint32_t* magic = &c->magic;
  c->~fj_ctrl();
  *magic = 0;
}

// The controller behind a handle: a token (fj_ctrl_create) or a placed pointer (fj_ctrl_init).
fj_ctrl* object(const fj_ctrl* h) noexcept {
  if (fjc::is_token(h))
    return static_cast<fj_ctrl*>(fjc::lookup_handle(reinterpret_cast<std::uintptr_t>(h), fjc::HandleKind::ctrl));
  return const_cast<fj_ctrl*>(h);
}

int32_t resolve(const fj_ctrl* h, fj_ctrl** out) noexcept {
  if (h == nullptr) return FJ_ERR_NULL_POINTER;
  fj_ctrl* c = object(h);
  if (!live(c)) return FJ_ERR_BAD_HANDLE;
  *out = c;
  return FJ_OK;
}

int32_t record(fj_ctrl* c, const Diagnostic& d) noexcept {
  c->last_error = d;
  return fjc::code(d.status);
}

int32_t record(fj_ctrl* c, Status s, const char* message) noexcept {
  c->last_error.status = s;
  std::snprintf(c->last_error.message, sizeof(c->last_error.message), "%s", message);
  return fjc::code(s);
}

// The setup of a caller's fj_config (not validated), read in place: no fj_config or SimConfig copy on
// the stack (c_api_config.cpp, to_controller_setup).
Status read_setup(const fj_config* cfg, size_t cfg_size, const char* fn, flexjoint::ControllerSetup* setup,
                  Diagnostic* d) noexcept {
  if (const int32_t s = fjc::check_config(cfg, cfg_size, fn, d); s != FJ_OK) return static_cast<Status>(s);
  return fjc::to_controller_setup(cfg, cfg_size, setup, d);
}

// ---- outputs (fjc::assign, fjc::put: c_api_objects.hpp) ----------------------------------------------

void write_output(const flexjoint::Controller& c, const flexjoint::ControllerOutput& o, fj_ctrl_output* out) noexcept {
  flexjoint::ControllerOutput full = o;
  c.fill_diagnostics(&full);
#define FJ_X(name, type, cols, diagnostic, unit, minor, doc) fjc::assign(out->name, full.name);
  FJ_CTRL_OUTPUT_LIST(FJ_X)
#undef FJ_X
}

// The caller's memory for a placed controller (fj_ctrl_init, fj_ctrl_init_exported: `name` in the
// messages): out, mem, length and alignment; *out = NULL from here on.
int32_t check_placement(void* mem, size_t mem_len, fj_ctrl** out, char* err, size_t err_len,
                        const char* name) noexcept {
  char msg[160];
  if (out == nullptr) {
    std::snprintf(msg, sizeof(msg), "%s: out is NULL", name);
    return fjc::say(err, err_len, FJ_ERR_NULL_POINTER, msg);
  }
  *out = nullptr;
  if (mem == nullptr) {
    std::snprintf(msg, sizeof(msg), "%s: mem is NULL", name);
    return fjc::say(err, err_len, FJ_ERR_NULL_POINTER, msg);
  }
  if (mem_len < sizeof(fj_ctrl)) {
    std::snprintf(msg, sizeof(msg), "%s: mem_len = %zu bytes, the controller needs %zu (fj_ctrl_size)", name,
                  mem_len, sizeof(fj_ctrl));
    return fjc::say(err, err_len, FJ_ERR_BAD_LENGTH, msg);
  }
  if (reinterpret_cast<std::uintptr_t>(mem) % alignof(fj_ctrl) != 0) {
    std::snprintf(msg, sizeof(msg), "%s: mem is not aligned to %zu bytes (fj_ctrl_size)", name, alignof(fj_ctrl));
    return fjc::say(err, err_len, FJ_ERR_OUT_OF_RANGE, msg);
  }
  return FJ_OK;
}

// The caller's config as a validated ControllerSetup (fj_ctrl_init, fj_ctrl_init_exported); the
// status, with the message in err, if it is not one.
int32_t read_valid_setup(const fj_config* cfg, size_t cfg_size, const char* fn, flexjoint::ControllerSetup* setup,
                         char* err, size_t err_len) noexcept {
  Diagnostic d;
  if (const Status s = read_setup(cfg, cfg_size, fn, setup, &d); s != Status::ok)
    return fjc::say(err, err_len, fjc::code(s), d.message);
  if (const Status s = setup->validate(&d); s != Status::ok) return fjc::say(err, err_len, fjc::code(s), d.message);
  return FJ_OK;
}

int32_t init_in(void* mem, size_t mem_len, const fj_config* cfg, size_t cfg_size, fj_ctrl** out, char* err,
                size_t err_len, const char* fn) noexcept {
  if (const int32_t s = check_placement(mem, mem_len, out, err, err_len, "fj_ctrl_init"); s != FJ_OK) return s;
  return fjc::guard([&]() -> int32_t {
    Diagnostic d;
    flexjoint::ControllerSetup setup;
    if (const int32_t s = read_valid_setup(cfg, cfg_size, fn, &setup, err, err_len); s != FJ_OK) return s;
    fj_ctrl* c = new (mem) fj_ctrl();
    if (const Status s = c->controller.configure(setup, &d); s != Status::ok) {
      end(c);
      return fjc::say(err, err_len, fjc::code(s), d.message);
    }
    c->owned = false;
    *out = c;
    return FJ_OK;
  }, [&](Status s, const char* m) { fjc::say(err, err_len, fjc::code(s), m); });
}

// ---- export (fj_ctrl_export, fj_ctrl_init_exported; flexjoint/export.hpp) ---------------------------
// The members of the configured kind as counted by an ExportWriter (the controller is not changed:
// a writer only reads what it visits).
void export_counts(const fj_ctrl* c, size_t* n_data, size_t* n_ints) noexcept {
  flexjoint::ExportWriter w(nullptr, 0, nullptr, 0);
  const_cast<fj_ctrl*>(c)->controller.visit_data(w);
  *n_data = 1 + w.n_data();
  *n_ints = flexjoint::kExportHeaderInts + w.n_ints();
}

int32_t init_exported_in(void* mem, size_t mem_len, const fj_config* cfg, size_t cfg_size, const double* data,
                         size_t n_data, const int64_t* ints, size_t n_ints, fj_ctrl** out, char* err,
                         size_t err_len) noexcept {
  const char* fn = "fj_ctrl_init_exported";
  char msg[256];
  if (const int32_t s = check_placement(mem, mem_len, out, err, err_len, fn); s != FJ_OK) return s;
  if (data == nullptr || ints == nullptr)
    return fjc::say(err, err_len, FJ_ERR_NULL_POINTER, "fj_ctrl_init_exported: data and ints must not be NULL");
  return fjc::guard([&]() -> int32_t {
    Diagnostic d;
    flexjoint::ControllerSetup setup;
    if (const int32_t s = read_valid_setup(cfg, cfg_size, fn, &setup, err, err_len); s != FJ_OK) return s;
    // The format tag (export.hpp).
    if (n_ints < static_cast<size_t>(flexjoint::kExportHeaderInts) || n_data < 1) {
      std::snprintf(msg, sizeof(msg), "%s: n_ints = %zu, n_data = %zu: shorter than the format tag (%d ints, 1 double)",
                    fn, n_ints, n_data, flexjoint::kExportHeaderInts);
      return fjc::say(err, err_len, FJ_ERR_BAD_LENGTH, msg);
    }
    if (ints[flexjoint::kExportIntMagic] != flexjoint::kExportMagic)
      return fjc::say(err, err_len, FJ_ERR_ABI_MISMATCH,
                      "fj_ctrl_init_exported: ints[0] is not the export magic (not from fj_ctrl_export?)");
    if (ints[flexjoint::kExportIntFormat] != flexjoint::kExportFormat || ints[flexjoint::kExportIntAbi] != FJ_ABI_VERSION ||
        ints[flexjoint::kExportIntScalar] != static_cast<int64_t>(sizeof(double))) {
      std::snprintf(msg, sizeof(msg),
                    "%s: exported with format %lld, ABI %lld, scalar of %lld bytes; this library reads format %lld, "
                    "ABI %d, double (export again with this version)",
                    fn, static_cast<long long>(ints[flexjoint::kExportIntFormat]),
                    static_cast<long long>(ints[flexjoint::kExportIntAbi]),
                    static_cast<long long>(ints[flexjoint::kExportIntScalar]),
                    static_cast<long long>(flexjoint::kExportFormat), FJ_ABI_VERSION);
      return fjc::say(err, err_len, FJ_ERR_ABI_MISMATCH, msg);
    }
    if (ints[flexjoint::kExportIntKind] != static_cast<int64_t>(setup.controller.kind)) {
      std::snprintf(msg, sizeof(msg), "%s: the data are of controller kind %lld, the config's is %s (%d)", fn,
                    static_cast<long long>(ints[flexjoint::kExportIntKind]),
                    flexjoint::controller_kind_name(setup.controller.kind), static_cast<int>(setup.controller.kind));
      return fjc::say(err, err_len, FJ_ERR_BAD_KIND, msg);
    }
    if (ints[flexjoint::kExportIntNData] != static_cast<int64_t>(n_data) ||
        ints[flexjoint::kExportIntNInts] != static_cast<int64_t>(n_ints)) {
      std::snprintf(msg, sizeof(msg), "%s: n_data = %zu, n_ints = %zu, the format tag says %lld and %lld (truncated?)",
                    fn, n_data, n_ints, static_cast<long long>(ints[flexjoint::kExportIntNData]),
                    static_cast<long long>(ints[flexjoint::kExportIntNInts]));
      return fjc::say(err, err_len, FJ_ERR_BAD_LENGTH, msg);
    }
    for (size_t i = 0; i < n_data; ++i) {
      if (std::isnan(data[i])) {
        std::snprintf(msg, sizeof(msg), "%s: data[%zu] is NaN (corrupted?)", fn, i);
        return fjc::say(err, err_len, FJ_ERR_NOT_FINITE, msg);
      }
    }
    if (data[0] != setup.dt) {
      std::snprintf(msg, sizeof(msg), "%s: the data were exported for dt = %.17g s, the config's is %.17g s", fn,
                    data[0], setup.dt);
      return fjc::say(err, err_len, FJ_ERR_OUT_OF_RANGE, msg);
    }
    fj_ctrl* c = new (mem) fj_ctrl(flexjoint::Controller::Unconfigured{});
    flexjoint::ExportReader r(data + 1, n_data - 1, ints + flexjoint::kExportHeaderInts,
                              n_ints - static_cast<size_t>(flexjoint::kExportHeaderInts), setup.controller);
    const Status loaded = c->controller.load_data(setup, r, &d);
    size_t want_data = 0, want_ints = 0;
    export_counts(c, &want_data, &want_ints);  // the kind's counts (load_data selected it)
    if (loaded != Status::bad_kind && (want_data != n_data || want_ints != n_ints)) {
      end(c);
      std::snprintf(msg, sizeof(msg), "%s: kind %s needs n_data = %zu and n_ints = %zu (got %zu and %zu)", fn,
                    flexjoint::controller_kind_name(setup.controller.kind), want_data, want_ints, n_data, n_ints);
      return fjc::say(err, err_len, FJ_ERR_BAD_LENGTH, msg);
    }
    if (loaded != Status::ok) {
      end(c);
      return fjc::say(err, err_len, fjc::code(loaded), d.message);
    }
    if (ints[flexjoint::kExportIntStateSize] != static_cast<int64_t>(c->controller.state_size())) {
      end(c);
      std::snprintf(msg, sizeof(msg), "%s: the data's state size is %lld, this library's kind %s has %d", fn,
                    static_cast<long long>(ints[flexjoint::kExportIntStateSize]),
                    flexjoint::controller_kind_name(setup.controller.kind), c->controller.state_size());
      return fjc::say(err, err_len, FJ_ERR_ABI_MISMATCH, msg);
    }
    c->owned = false;
    *out = c;
    return FJ_OK;
  }, [&](Status s, const char* m) { fjc::say(err, err_len, fjc::code(s), m); });
}

}  // namespace

extern "C" {

int32_t fj_ctrl_size(size_t* bytes, size_t* align) {
  if (bytes != nullptr) *bytes = sizeof(fj_ctrl);
  if (align != nullptr) *align = alignof(fj_ctrl);
  return FJ_OK;
}

int32_t fj_ctrl_init(void* mem, size_t mem_len, const fj_config* cfg, size_t cfg_size, fj_ctrl** out, char* err,
                     size_t err_len) {
  return init_in(mem, mem_len, cfg, cfg_size, out, err, err_len, "fj_ctrl_init");
}

int32_t fj_ctrl_create(const fj_config* cfg, size_t cfg_size, fj_ctrl** out, char* err, size_t err_len) {
  if (out == nullptr) return fjc::say(err, err_len, FJ_ERR_NULL_POINTER, "fj_ctrl_create: out is NULL");
  *out = nullptr;
  if (!fjc::kHasHeap)
    return fjc::say(err, err_len, FJ_ERR_ALLOCATION,
                    "fj_ctrl_create: this firmware library has no heap (place the controller with fj_ctrl_size and fj_ctrl_init)");
  return fjc::guard([&]() -> int32_t {
    void* mem = fjc::heap_alloc(sizeof(fj_ctrl), alignof(fj_ctrl));
    if (mem == nullptr) return fjc::say(err, err_len, FJ_ERR_ALLOCATION, "fj_ctrl_create: out of memory");
    fj_ctrl* c = nullptr;
    const int32_t s = init_in(mem, sizeof(fj_ctrl), cfg, cfg_size, &c, err, err_len, "fj_ctrl_create");
    if (s != FJ_OK) {
      fjc::heap_free(mem, alignof(fj_ctrl));
      return s;
    }
    c->owned = true;
    const std::uintptr_t token = fjc::register_handle(c, fjc::HandleKind::ctrl);
    if (token == 0) {
      end(c);
      fjc::heap_free(mem, alignof(fj_ctrl));
      return fjc::say(err, err_len, FJ_ERR_ALLOCATION, "fj_ctrl_create: out of memory (handle table)");
    }
    *out = reinterpret_cast<fj_ctrl*>(token);
    return FJ_OK;
  }, [&](Status s, const char* m) { fjc::say(err, err_len, fjc::code(s), m); });
}

int32_t fj_ctrl_destroy(fj_ctrl* h) {
  if (h == nullptr) return FJ_OK;
  if (fjc::is_token(h)) {
    void* obj = fjc::release_handle(reinterpret_cast<std::uintptr_t>(h), fjc::HandleKind::ctrl);
    if (obj == nullptr) return FJ_ERR_BAD_HANDLE;
    fj_ctrl* c = static_cast<fj_ctrl*>(obj);
    end(c);
    fjc::heap_free(obj, alignof(fj_ctrl));
    return FJ_OK;
  }
  if (!live(h)) return FJ_ERR_BAD_HANDLE;
  if (h->owned) return FJ_ERR_BAD_HANDLE;  // a heap controller's memory, not its handle
  end(h);
  return FJ_OK;
}

int32_t fj_ctrl_configure(fj_ctrl* h, const fj_config* cfg, size_t cfg_size) {
  fj_ctrl* ctrl = nullptr;
  if (const int32_t s = resolve(h, &ctrl); s != FJ_OK) return s;
  return fjc::guard([&]() -> int32_t {
    Diagnostic d;
    flexjoint::ControllerSetup setup;
    if (read_setup(cfg, cfg_size, "fj_ctrl_configure", &setup, &d) != Status::ok) return record(ctrl, d);
    if (ctrl->controller.configure(setup, &d) != Status::ok) return record(ctrl, d);
    ctrl->last_error.clear();
    return FJ_OK;
  }, [&](Status s, const char* m) { record(ctrl, s, m); });
}

int32_t fj_ctrl_get_config(const fj_ctrl* h, fj_config* cfg, size_t cfg_size) {
  fj_ctrl* ctrl = nullptr;
  if (const int32_t s = resolve(h, &ctrl); s != FJ_OK) return s;
  if (cfg == nullptr) return FJ_ERR_NULL_POINTER;
  if (!fjc::known_size(FJ_STRUCT_CONFIG, cfg_size, nullptr, nullptr, nullptr)) return FJ_ERR_ABI_MISMATCH;
  return fjc::guard([&]() -> int32_t {
    const flexjoint::ControllerSetup& setup = ctrl->controller.setup();
    SimConfig s;
    s.dt = setup.dt;
    s.plant = setup.model;
    s.controller = setup.controller;
    fjc::write_config(fjc::from_sim_config(s), cfg, cfg_size);
    return FJ_OK;
  });
}

int32_t fj_ctrl_reset(fj_ctrl* h) {
  fj_ctrl* ctrl = nullptr;
  if (const int32_t s = resolve(h, &ctrl); s != FJ_OK) return s;
  ctrl->controller.reset();
  ctrl->last_error.clear();
  return FJ_OK;
}

int32_t fj_ctrl_step(fj_ctrl* h, const fj_ctrl_input* in, size_t in_size, fj_ctrl_output* out, size_t out_size) {
  fj_ctrl* ctrl = nullptr;
  if (const int32_t s = resolve(h, &ctrl); s != FJ_OK) return s;
  if (in == nullptr || out == nullptr)
    return record(ctrl, Status::null_pointer, "fj_ctrl_step: in and out must not be NULL");
  if (in_size != sizeof(fj_ctrl_input) || out_size != sizeof(fj_ctrl_output)) {  // the fast path: the library's own
    Diagnostic d;
    if (!fjc::known_size(FJ_STRUCT_CTRL_INPUT, in_size, "fj_ctrl_step", "in_size", &d) ||
        !fjc::known_size(FJ_STRUCT_CTRL_OUTPUT, out_size, "fj_ctrl_step", "out_size", &d))
      return record(ctrl, d);
  }
  fj_ctrl_input full_in{};
  const fj_ctrl_input* src = in;
  if (in_size != sizeof(fj_ctrl_input)) {
    fjc::read_prefix(in, in_size, &full_in);
    src = &full_in;
  }
  flexjoint::ControllerInput ci;
  ci.y = src->y;
  ci.y_motor = src->y_motor;
  for (int i = 0; i < 4; ++i) ci.x(i) = src->x[i];
  for (int m = 0; m < 5; ++m) ci.yd[m] = src->y_ref[m];
  flexjoint::ControllerOutput co;
  const Status s = ctrl->controller.step(ci, &co);
  if (out_size == sizeof(fj_ctrl_output)) {
    write_output(ctrl->controller, co, out);
  } else {
    fj_ctrl_output full_out;
    write_output(ctrl->controller, co, &full_out);
    fjc::write_prefix(full_out, out, out_size);
  }
  if (s == Status::not_finite) {
    Diagnostic d;
    flexjoint::fail(&d, s, "fj_ctrl_step: a reference value y_ref[0..%d] is not finite",
                    ctrl->controller.reference_order());
    return record(ctrl, d);
  }
  if (s == Status::controller_fault)
    return record(ctrl, s, "fj_ctrl_step: the controller produced a non-finite u (u = 0); call fj_ctrl_reset");
  return fjc::code(s);
}

int32_t fj_ctrl_run(fj_ctrl* h, size_t n, const fj_ctrl_run_buffers* buffers, size_t buffers_size, size_t* n_done) {
  fj_ctrl* ctrl = nullptr;
  if (const int32_t s = resolve(h, &ctrl); s != FJ_OK) return s;
  if (n_done != nullptr) *n_done = 0;
  if (buffers == nullptr) return record(ctrl, Status::null_pointer, "fj_ctrl_run: buffers is NULL");
  if (ctrl->controller.kind() == flexjoint::ControllerKind::dob && ctrl->controller.dob().sensor_index() != 0)
    return record(ctrl, Status::bad_kind,
                  "fj_ctrl_run: controller.dob.sensor = motor: fj_ctrl_run_buffers carries no motor angle yet (use "
                  "fj_ctrl_step with fj_ctrl_input.y_motor)");
  Diagnostic d;
  if (!fjc::known_size(FJ_STRUCT_CTRL_RUN_BUFFERS, buffers_size, "fj_ctrl_run", "buffers_size", &d))
    return record(ctrl, d);
  fj_ctrl_run_buffers full;
  std::memset(&full, 0, sizeof full);  // outputs the caller's struct does not have: skipped
  fjc::read_prefix(buffers, buffers_size, &full);
  const fj_ctrl_run_buffers* b = &full;
  flexjoint::Controller& c = ctrl->controller;
  const bool full_state = c.reads_full_state();
  const int order = c.reference_order();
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
  const Field fields[] = {
      {b->y, b->y_len, 1, !full_state, "y"},
      {b->x, b->x_len, 4, full_state, "x"},
      {b->y_ref, b->y_ref_len, width, true, "y_ref"},
#define FJ_X(name, type, cols, diagnostic, unit, minor, doc) {b->name, b->name##_len, cols, false, #name},
      FJ_CTRL_OUTPUT_LIST(FJ_X)
#undef FJ_X
  };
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
  const bool diagnostics = false
#define FJ_DIAGNOSTIC_1(name) || b->name != nullptr
#define FJ_DIAGNOSTIC_0(name)
#define FJ_X(name, type, cols, diagnostic, unit, minor, doc) FJ_DIAGNOSTIC_##diagnostic(name)
      FJ_CTRL_OUTPUT_LIST(FJ_X)
#undef FJ_X
      ;
  for (size_t i = 0; i < n; ++i) {
    if (full_state) {
      for (int j = 0; j < 4; ++j) ci.x(j) = b->x[4 * i + static_cast<size_t>(j)];
    } else {
      ci.y = b->y[i];
    }
    for (int m = 0; m <= order; ++m) ci.yd[m] = b->y_ref[i * width + static_cast<size_t>(m)];
    const Status s = c.step(ci, &co);
    co.status = s;
    faulted = faulted || s == Status::controller_fault;
    rejected = rejected || s == Status::measurement_rejected;
    if (diagnostics) c.fill_diagnostics(&co);
#define FJ_COPY_0(name, cols) \
  if (b->name) fjc::put(b->name + (cols) * i, co.name);
#define FJ_COPY_1(name, cols) \
  if (diagnostics && b->name) fjc::put(b->name + (cols) * i, co.name);
#define FJ_X(name, type, cols, diagnostic, unit, minor, doc) FJ_COPY_##diagnostic(name, cols)
    FJ_CTRL_OUTPUT_LIST(FJ_X)
#undef FJ_X
#undef FJ_COPY_0
#undef FJ_COPY_1
  }
  if (n_done != nullptr) *n_done = n;
  if (faulted)
    return record(ctrl, Status::controller_fault,
                  "fj_ctrl_run: the controller produced a non-finite u at some sample (see status[])");
  return rejected ? FJ_MEASUREMENT_REJECTED : FJ_OK;
}

int32_t fj_ctrl_reference_order(const fj_ctrl* h, int32_t* order) {
  fj_ctrl* ctrl = nullptr;
  if (const int32_t s = resolve(h, &ctrl); s != FJ_OK) return s;
  if (order == nullptr) return FJ_ERR_NULL_POINTER;
  *order = ctrl->controller.reference_order();
  return FJ_OK;
}

int32_t fj_ctrl_state_size(const fj_ctrl* h, size_t* n) {
  fj_ctrl* ctrl = nullptr;
  if (const int32_t s = resolve(h, &ctrl); s != FJ_OK) return s;
  if (n == nullptr) return FJ_ERR_NULL_POINTER;
  *n = static_cast<size_t>(ctrl->controller.state_size());
  return FJ_OK;
}

int32_t fj_ctrl_get_state(const fj_ctrl* h, double* state, size_t len) {
  fj_ctrl* ctrl = nullptr;
  if (const int32_t s = resolve(h, &ctrl); s != FJ_OK) return s;
  if (state == nullptr) return FJ_ERR_NULL_POINTER;
  if (len != static_cast<size_t>(ctrl->controller.state_size())) return FJ_ERR_BAD_LENGTH;
  ctrl->controller.get_state(state);
  return FJ_OK;
}

int32_t fj_ctrl_set_state(fj_ctrl* h, const double* state, size_t len) {
  fj_ctrl* ctrl = nullptr;
  if (const int32_t s = resolve(h, &ctrl); s != FJ_OK) return s;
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

int32_t fj_ctrl_export_size(const fj_ctrl* h, size_t* n_data, size_t* n_ints) {
  fj_ctrl* ctrl = nullptr;
  if (const int32_t s = resolve(h, &ctrl); s != FJ_OK) return s;
  if (n_data == nullptr || n_ints == nullptr)
    return record(ctrl, Status::null_pointer, "fj_ctrl_export_size: n_data and n_ints must not be NULL");
  export_counts(ctrl, n_data, n_ints);
  return FJ_OK;
}

int32_t fj_ctrl_export(const fj_ctrl* h, double* data, size_t n_data, int64_t* ints, size_t n_ints) {
  fj_ctrl* ctrl = nullptr;
  if (const int32_t s = resolve(h, &ctrl); s != FJ_OK) return s;
  if (data == nullptr || ints == nullptr)
    return record(ctrl, Status::null_pointer, "fj_ctrl_export: data and ints must not be NULL");
  size_t want_data = 0, want_ints = 0;
  export_counts(ctrl, &want_data, &want_ints);
  if (n_data != want_data || n_ints != want_ints) {
    Diagnostic d;
    flexjoint::fail(&d, Status::bad_length, "fj_ctrl_export: n_data = %zu, n_ints = %zu; kind %s needs %zu and %zu "
                    "(fj_ctrl_export_size)", n_data, n_ints, flexjoint::controller_kind_name(ctrl->controller.kind()),
                    want_data, want_ints);
    return record(ctrl, d);
  }
  flexjoint::Controller& c = ctrl->controller;
  ints[flexjoint::kExportIntMagic] = flexjoint::kExportMagic;
  ints[flexjoint::kExportIntFormat] = flexjoint::kExportFormat;
  ints[flexjoint::kExportIntKind] = static_cast<int64_t>(c.kind());
  ints[flexjoint::kExportIntAbi] = FJ_ABI_VERSION;
  ints[flexjoint::kExportIntNData] = static_cast<int64_t>(n_data);
  ints[flexjoint::kExportIntNInts] = static_cast<int64_t>(n_ints);
  ints[flexjoint::kExportIntScalar] = static_cast<int64_t>(sizeof(double));
  ints[flexjoint::kExportIntStateSize] = c.state_size();
  data[0] = c.setup().dt;
  flexjoint::ExportWriter w(data + 1, n_data - 1, ints + flexjoint::kExportHeaderInts,
                            n_ints - static_cast<size_t>(flexjoint::kExportHeaderInts));
  c.visit_data(w);  // reads only
  return FJ_OK;
}

int32_t fj_ctrl_init_exported(void* mem, size_t mem_len, const fj_config* cfg, size_t cfg_size, const double* data,
                              size_t n_data, const int64_t* ints, size_t n_ints, fj_ctrl** out, char* err,
                              size_t err_len) {
  return init_exported_in(mem, mem_len, cfg, cfg_size, data, n_data, ints, n_ints, out, err, err_len);
}

const char* fj_ctrl_last_error(const fj_ctrl* h) {
  if (h == nullptr) return "NULL handle";
  const fj_ctrl* c = object(h);
  if (!live(c)) return "not a live controller (destroyed or never initialized)";
  return c->last_error.message;
}

}  // extern "C"
