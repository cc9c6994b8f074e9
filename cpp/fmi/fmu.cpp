// flexjoint FMI 2.0 Co-Simulation binary, on top of the C API (flexjoint.h).
//
// One shared library serves the FMUs that `flexjoint export-fmu` writes; the
// GUID in modelDescription.xml selects which one an instance is:
//   closed-loop: plant + controller (fj_sim); parameters = the configuration keys the
//                simulation reads, outputs q1, q1_dot, q2, q2_dot, u, y_ref, y_meas,
//                theta_hat[1..4], z_hat[1..4].
//   controller:  the controller alone (fj_ctrl); parameters = the keys the controller
//                reads: simulation.dt, the nominal plant.I/J/K/Mgl and controller.*;
//                inputs y (ADSC) or q1, q1_dot, q2, q2_dot (backstepping, DSC),
//                y_ref, y_ref_dot, y_ref_ddot, y_ref_d3, y_ref_d4; outputs u,
//                theta_hat[1..4], z_hat[1..4], surfaces[1..4], flags, status.
//
// The parameters come from the library's key table (fj_key_at: config_keys.def),
// so a new key is a new parameter with no change here. The exporter
// (python/flexjoint/integrations/fmi.py) reads this binary's table through
// flexjoint_fmu_describe() and matches it, name by name and type by type,
// against the Python schema (read from the same key table of the library it
// loaded): a binary of another version is an export error. The start values of an exported
// FMU (its configuration) travel in resources/start_values.txt ("vr value" per
// line), written from the same numbers as the XML start attributes.
//
// Sampling: the FMU's time advances in whole samples of simulation.dt. At a
// communication point t the outputs are the sample taken at t (the plant state
// x(t), the torque u(t) applied over [t, t + dt), y_ref(t), the estimates).
// fmi2DoStep(h) takes round(h / dt) samples; h must be a multiple of dt, of at most
// kMaxStepSamples (10^7) samples.
// The controller FMU has direct feedthrough: its outputs at t are fj_ctrl_step
// of the inputs set at t (recomputed from the state saved at the start of the
// sample whenever an input changes, so the state advances exactly once per
// sample, at fmi2DoStep; inputs are held over a step of several samples).
#include <cmath>
#include <cstdarg>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <new>
#include <string>
#include <vector>

#include "fmi2Functions.h"
#include "flexjoint/c/flexjoint.h"

namespace {

enum class Model : int { closed_loop = 0, controller = 1 };
constexpr int kNumModels = 2;
const char* const kModelNames[kNumModels] = {"closed-loop", "controller"};

enum class VType { real, integer, enumeration };
enum class Causality { parameter, input, output };

struct Instance;

// One model variable. A parameter is a configuration key (or one element of it): it lives in
// Instance::cfg at `offset` (a double for Real, an int32_t for Integer / Enumeration), except an
// unsigned 64-bit key (plant.noise_seed), which FMI's 32-bit Integer holds in Instance::shadow.
struct Var {
  std::string name;
  VType type;
  Causality causality;
  std::string choices;                           // enumeration: "a,b,c" = 0, 1, 2
  size_t offset = SIZE_MAX;                      // parameter: offset in fj_config
  int shadow = -1;                               // uint64 parameter: index in Instance::shadow
  double* (*input)(Instance&) = nullptr;         // real input
  double (*output)(const Instance&) = nullptr;   // real output
  int32_t (*output_int)(const Instance&) = nullptr;  // integer output
  std::string description;

  double* real(Instance& m) const;      // a Real parameter or input, else nullptr
  int32_t* integer(Instance& m) const;  // an Integer / Enumeration parameter, else nullptr
};

constexpr int kMaxShadows = 4;

struct Instance {
  Model model = Model::closed_loop;
  std::string name;
  fmi2CallbackFunctions cb{};
  bool logging = false;
  fj_config cfg{};             // the parameters (both models: the controller reads its keys of it)
  int32_t shadow[kMaxShadows] = {};  // uint64 keys as FMI Integers (>= 0)
  std::vector<double> start_real;    // start values (for fmi2Reset), by vr
  std::vector<int32_t> start_int;
  fj_sim* sim = nullptr;
  fj_sample sample{};
  // controller model
  fj_ctrl* ctrl = nullptr;
  fj_ctrl_input in{};
  fj_ctrl_output out{};
  double saved[FJ_CTRL_MAX_STATE] = {};  // the controller's state at the start of the current sample
  size_t saved_n = 0;
  bool fresh = false;                    // out is fj_ctrl_step of the current inputs
  enum class State { instantiated, initialization, stepping, error, terminated } state = State::instantiated;
  bool dirty = true;           // parameters changed since the handle was built
  int64_t samples = 0;         // samples taken after t = 0
};

double* Var::real(Instance& m) const {
  if (causality == Causality::input) return input(m);
  if (causality != Causality::parameter || type != VType::real) return nullptr;
  return reinterpret_cast<double*>(reinterpret_cast<unsigned char*>(&m.cfg) + offset);
}

int32_t* Var::integer(Instance& m) const {
  if (causality != Causality::parameter || type == VType::real) return nullptr;
  if (shadow >= 0) return &m.shadow[shadow];
  return reinterpret_cast<int32_t*>(reinterpret_cast<unsigned char*>(&m.cfg) + offset);
}

// ---- the variable tables ------------------------------------------------------------------------
// Parameters: the keys of the library's table (fj_key_at) that the model's handle reads, element by
// element (arrays and lists as name[1]..name[n], [lo, hi] pairs as name[i,1], name[i,2]; a sum of
// sines uses all FJ_MAX_SINE_TERMS slots, an unused term has amplitude 0). Not parameters: the
// counts of lists (all slots are used), controller.parameter_ranges (the exporter folds it into
// the controller.theta_bounds start values), plant_change (timed changes: no FMU equivalent) and the
// host-only keys. Inputs and outputs are the handles' signals, listed below.
#define FJ_IN(name, expr, desc) \
  Var{name, VType::real, Causality::input, "", SIZE_MAX, -1, [](Instance& m) -> double* { return &(m.expr); }, nullptr, nullptr, desc}
#define FJ_OUT(name, expr, desc) \
  Var{name, VType::real, Causality::output, "", SIZE_MAX, -1, nullptr, [](const Instance& m) -> double { return m.expr; }, nullptr, desc}
#define FJ_OUTI(name, expr, desc) \
  Var{name, VType::integer, Causality::output, "", SIZE_MAX, -1, nullptr, nullptr, [](const Instance& m) -> int32_t { return m.expr; }, desc}

std::vector<Var> parameters(uint32_t use) {
  std::vector<Var> out;
  size_t n = 0;
  fj_key_count(&n);
  int shadows = 0;
  for (size_t i = 0; i < n; ++i) {
    fj_key_info k;
    if (fj_key_at(i, &k, sizeof k) != FJ_OK || (k.use & use) == 0 || (k.use & FJ_KEY_INTERNAL) != 0) continue;
    const std::string doc = k.doc, unit = *k.unit ? std::string(" [") + k.unit + "]" : std::string();
    auto add = [&](const std::string& name, VType type, size_t offset, const std::string& what) {
      Var v{name, type, Causality::parameter, "", offset, -1, nullptr, nullptr, nullptr, what + unit};
      out.push_back(v);
    };
    switch (k.type) {
      case FJ_KEY_DOUBLE:
      case FJ_KEY_OPTIONAL:
      case FJ_KEY_LIST:
        if (k.count == 1) {
          add(k.path, VType::real, k.offset, doc + (k.type == FJ_KEY_OPTIONAL ? "; INF: none" : ""));
        } else {
          for (size_t e = 0; e < k.count; ++e)
            add(std::string(k.path) + "[" + std::to_string(e + 1) + "]", VType::real, k.offset + e * sizeof(double),
                doc + " (" + std::to_string(e + 1) + ")");
        }
        break;
      case FJ_KEY_PAIRS:
        for (size_t e = 0; e < k.count; ++e)
          for (size_t j = 0; j < 2; ++j)
            add(std::string(k.path) + "[" + std::to_string(e + 1) + "," + std::to_string(j + 1) + "]", VType::real,
                k.offset + (2 * e + j) * sizeof(double),
                std::string(j == 0 ? "lower" : "upper") + " bound " + std::to_string(e + 1) + " (" +
                    (j == 0 ? "-INF" : "INF") + ": none): " + doc);
        break;
      case FJ_KEY_INT32: add(k.path, VType::integer, k.offset, doc); break;
      case FJ_KEY_UINT64:
        if (shadows < kMaxShadows) {
          add(k.path, VType::integer, k.offset, doc + " (>= 0; FMI Integer: up to 2^31 - 1)");
          out.back().shadow = shadows++;
        }
        break;
      case FJ_KEY_ENUM: {
        std::string choices;
        for (size_t c = 0; c < k.n_choices; ++c) choices += (c ? "," : "") + std::string(k.choices[c]);
        add(k.path, VType::enumeration, k.offset, doc);
        out.back().choices = choices;
        break;
      }
      default: break;  // COUNT, RANGES, CHANGES, HOST_*: not parameters (see above)
    }
  }
  return out;
}

std::vector<Var> closed_loop_vars() {
  std::vector<Var> v = parameters(FJ_KEY_USE_SIM);
  const Var outputs[] = {
      FJ_OUT("q1", sample.x[0], "link angle [rad]"),
      FJ_OUT("q1_dot", sample.x[1], "link velocity [rad/s]"),
      FJ_OUT("q2", sample.x[2], "motor angle [rad]"),
      FJ_OUT("q2_dot", sample.x[3], "motor velocity [rad/s]"),
      FJ_OUT("u", sample.u, "motor torque applied over [t, t + dt) [N m]"),
      FJ_OUT("y_ref", sample.y_ref, "reference y_d(t) [rad]"),
      FJ_OUT("y_meas", sample.y_meas, "the controller's reading of q1 [rad]"),
      FJ_OUT("theta_hat[1]", sample.theta_hat[0], "ADSC estimate theta_hat 1 (NaN for other controllers)"),
      FJ_OUT("theta_hat[2]", sample.theta_hat[1], "ADSC estimate theta_hat 2"),
      FJ_OUT("theta_hat[3]", sample.theta_hat[2], "ADSC estimate theta_hat 3"),
      FJ_OUT("theta_hat[4]", sample.theta_hat[3], "ADSC estimate theta_hat 4"),
      FJ_OUT("z_hat[1]", sample.z_hat[0], "K-filter state estimate z_hat 1 (NaN for the full-state baselines)"),
      FJ_OUT("z_hat[2]", sample.z_hat[1], "K-filter state estimate z_hat 2"),
      FJ_OUT("z_hat[3]", sample.z_hat[2], "K-filter state estimate z_hat 3"),
      FJ_OUT("z_hat[4]", sample.z_hat[3], "K-filter state estimate z_hat 4"),
  };
  v.insert(v.end(), std::begin(outputs), std::end(outputs));
  return v;
}

std::vector<Var> controller_vars() {
  std::vector<Var> v = parameters(FJ_KEY_USE_CTRL);
  const Var signals[] = {
      FJ_IN("y", in.y, "measured q1 [rad] (ADSC, lqg, aof)"),
      FJ_IN("q1", in.x[0], "measured q1 [rad] (backstepping, DSC)"),
      FJ_IN("q1_dot", in.x[1], "measured q1 velocity [rad/s] (backstepping, DSC)"),
      FJ_IN("q2", in.x[2], "measured q2 [rad] (backstepping, DSC)"),
      FJ_IN("q2_dot", in.x[3], "measured q2 velocity [rad/s] (backstepping, DSC)"),
      FJ_IN("y_ref", in.y_ref[0], "reference y_d [rad]"),
      FJ_IN("y_ref_dot", in.y_ref[1], "first derivative of y_d [rad/s]"),
      FJ_IN("y_ref_ddot", in.y_ref[2], "second derivative of y_d [rad/s^2] (backstepping, lqg, aof)"),
      FJ_IN("y_ref_d3", in.y_ref[3], "third derivative of y_d [rad/s^3] (backstepping, lqg, aof)"),
      FJ_IN("y_ref_d4", in.y_ref[4], "fourth derivative of y_d [rad/s^4] (backstepping, lqg, aof)"),
      FJ_OUT("u", out.u, "torque to hold until the next sample [N m]"),
      FJ_OUT("theta_hat[1]", out.theta_hat[0], "ADSC estimate theta_hat 1 (NaN for other controllers)"),
      FJ_OUT("theta_hat[2]", out.theta_hat[1], "ADSC estimate theta_hat 2"),
      FJ_OUT("theta_hat[3]", out.theta_hat[2], "ADSC estimate theta_hat 3"),
      FJ_OUT("theta_hat[4]", out.theta_hat[3], "ADSC estimate theta_hat 4"),
      FJ_OUT("z_hat[1]", out.z_hat[0], "ADSC K-filter state estimate z_hat 1 (NaN for other controllers)"),
      FJ_OUT("z_hat[2]", out.z_hat[1], "ADSC K-filter state estimate z_hat 2"),
      FJ_OUT("z_hat[3]", out.z_hat[2], "ADSC K-filter state estimate z_hat 3"),
      FJ_OUT("z_hat[4]", out.z_hat[3], "ADSC K-filter state estimate z_hat 4"),
      FJ_OUT("surfaces[1]", out.surfaces[0], "ADSC s1 / baselines e1"),
      FJ_OUT("surfaces[2]", out.surfaces[1], "ADSC s2 / baselines e2"),
      FJ_OUT("surfaces[3]", out.surfaces[2], "ADSC s3 / baselines e3"),
      FJ_OUT("surfaces[4]", out.surfaces[3], "ADSC s4 / baselines e4"),
      FJ_OUTI("flags", out.flags, "1 saturated, 2 projection, 4 rejected reading, 8 re-acquired, 16 frozen sensor"),
      FJ_OUTI("status", out.status, "the step's status: 0 ok, 2 controller fault (u = 0), 3 reading rejected"),
  };
  v.insert(v.end(), std::begin(signals), std::end(signals));
  return v;
}

struct Table {
  const Var* vars;
  size_t n;
};

Table table(Model m) {
  static const std::vector<Var> closed = closed_loop_vars();
  static const std::vector<Var> controller = controller_vars();
  const std::vector<Var>& v = m == Model::controller ? controller : closed;
  return {v.data(), v.size()};
}

// The GUID names the model and the table's layout: an FMU whose
// modelDescription was written for another binary is refused at instantiate.
std::string guid(Model m) {
  const Table t = table(m);
  uint64_t h = 1469598103934665603ULL;  // FNV-1a over names, types, causalities
  for (size_t i = 0; i < t.n; ++i) {
    for (const char* p = t.vars[i].name.c_str(); *p; ++p) h = (h ^ static_cast<unsigned char>(*p)) * 1099511628211ULL;
    h = (h ^ (static_cast<uint64_t>(t.vars[i].type) * 4 + static_cast<uint64_t>(t.vars[i].causality)))
        * 1099511628211ULL;
  }
  char buf[96];
  std::snprintf(buf, sizeof buf, "{flexjoint-%s-%s-abi%d-%016llx}", kModelNames[static_cast<int>(m)],
                fj_version(), static_cast<int>(fj_abi_version()), static_cast<unsigned long long>(h));
  return buf;
}

void log(const Instance& m, fmi2Status status, const char* category, const char* fmt, ...)
    __attribute__((format(printf, 4, 5)));
void log(const Instance& m, fmi2Status status, const char* category, const char* fmt, ...) {
  if (m.cb.logger == nullptr) return;
  if (status == fmi2OK && !m.logging) return;
  char buf[1024];
  va_list ap;
  va_start(ap, fmt);
  std::vsnprintf(buf, sizeof buf, fmt, ap);
  va_end(ap);
  // The logger's message is a printf format: pass the text with '%' doubled, so
  // that importers that format it and importers that print it as is (ctypes
  // callbacks cannot read variadic arguments) both show the text.
  std::string text;
  for (const char* p = buf; *p; ++p) text += (*p == '%') ? std::string("%%") : std::string(1, *p);
  m.cb.logger(m.cb.componentEnvironment, m.name.c_str(), status, category, text.c_str());
}

fmi2Status fail(Instance& m, const std::string& message) {
  log(m, fmi2Error, "logStatusError", "%s", message.c_str());
  return fmi2Error;
}

// Percent-decoded local path of a file:// URI (file:///p, file:/p, or a plain path).
std::string uri_to_path(const char* uri) {
  std::string s = uri ? uri : "";
  if (s.rfind("file://", 0) == 0) {
    s = s.substr(7);
    if (s.rfind("localhost/", 0) == 0) s = s.substr(9);
  } else if (s.rfind("file:", 0) == 0) {
    s = s.substr(5);
  }
  std::string out;
  for (size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '%' && i + 2 < s.size()) {
      out += static_cast<char>(std::strtol(s.substr(i + 1, 2).c_str(), nullptr, 16));
      i += 2;
    } else {
      out += s[i];
    }
  }
  if (!out.empty() && out.back() != '/') out += '/';
  return out;
}

bool settable(const Instance& m) {
  return m.state == Instance::State::instantiated || m.state == Instance::State::initialization;
}

void snapshot_starts(Instance& m) {
  const Table t = table(m.model);
  m.start_real.assign(t.n, 0.0);
  m.start_int.assign(t.n, 0);
  for (size_t i = 0; i < t.n; ++i) {
    if (const double* p = t.vars[i].real(m)) m.start_real[i] = *p;
    if (const int32_t* q = t.vars[i].integer(m)) m.start_int[i] = *q;
  }
}

void restore_starts(Instance& m) {
  const Table t = table(m.model);
  for (size_t i = 0; i < t.n; ++i) {
    if (double* p = t.vars[i].real(m)) *p = m.start_real[i];
    if (int32_t* q = t.vars[i].integer(m)) *q = m.start_int[i];
  }
}

// resources/start_values.txt: "vr value" lines (value "inf", "-inf" allowed).
bool read_start_values(Instance& m, const std::string& dir) {
  const std::string path = dir + "start_values.txt";
  std::FILE* f = std::fopen(path.c_str(), "r");
  if (f == nullptr) {
    log(m, fmi2Error, "logStatusError", "cannot open %s (the FMU's resources/start_values.txt)", path.c_str());
    return false;
  }
  const Table t = table(m.model);
  char line[256];
  bool ok = true;
  while (ok && std::fgets(line, sizeof line, f) != nullptr) {
    if (line[0] == '#' || line[0] == '\n') continue;
    char* end = nullptr;
    const unsigned long vr = std::strtoul(line, &end, 10);
    if (end == line || vr >= t.n || t.vars[vr].causality != Causality::parameter) {
      log(m, fmi2Error, "logStatusError", "%s: bad line '%s'", path.c_str(), line);
      ok = false;
      break;
    }
    const char* text = end;
    const double v = std::strtod(text, &end);
    if (end == text) {
      log(m, fmi2Error, "logStatusError", "%s: bad value in '%s'", path.c_str(), line);
      ok = false;
    } else if (double* p = t.vars[vr].real(m)) {
      *p = v;
    } else if (int32_t* q = t.vars[vr].integer(m)) {
      *q = static_cast<int32_t>(v);
    }
  }
  std::fclose(f);
  return ok;
}

// The configuration from the parameters: every list uses all its slots (an unused sine term has
// amplitude 0, which adds exactly 0), the uint64 keys come from their FMI Integers, no plant changes.
fj_config build_config(const Instance& m) {
  fj_config c = m.cfg;
  size_t n = 0;
  fj_key_count(&n);
  for (size_t i = 0; i < n; ++i) {
    fj_key_info k;
    if (fj_key_at(i, &k, sizeof k) != FJ_OK || k.type != FJ_KEY_LIST) continue;
    const int32_t all = static_cast<int32_t>(k.count);
    std::memcpy(reinterpret_cast<unsigned char*>(&c) + k.count_offset, &all, sizeof all);
  }
  const Table t = table(m.model);
  for (size_t i = 0; i < t.n; ++i) {
    if (t.vars[i].shadow < 0) continue;
    const uint64_t v = static_cast<uint64_t>(static_cast<uint32_t>(m.shadow[t.vars[i].shadow]));
    std::memcpy(reinterpret_cast<unsigned char*>(&c) + t.vars[i].offset, &v, sizeof v);
  }
  c.plant_change_count = 0;
  return c;
}

// An FMI Integer holding an unsigned key must be >= 0; an error names it.
bool check_shadows(Instance& m) {
  const Table t = table(m.model);
  for (size_t i = 0; i < t.n; ++i) {
    if (t.vars[i].shadow >= 0 && m.shadow[t.vars[i].shadow] < 0) {
      log(m, fmi2Error, "logStatusError", "invalid parameters: %s must be >= 0", t.vars[i].name.c_str());
      return false;
    }
  }
  return true;
}

// Controller model: the output of fj_ctrl_step for the current inputs, from the
// state saved at the start of the sample.
fmi2Status ensure_fresh(Instance& m) {
  if (m.model != Model::controller || m.fresh) return fmi2OK;
  if (m.ctrl == nullptr) return fmi2OK;  // before initialization: outputs stay at rest
  int32_t st = fj_ctrl_set_state(m.ctrl, m.saved, m.saved_n);
  if (st == FJ_OK) st = fj_ctrl_step(m.ctrl, &m.in, sizeof m.in, &m.out, sizeof m.out);
  if (st < 0) {
    log(m, fmi2Error, "logStatusError", "controller step rejected: %s: %s", fj_status_string(st),
        fj_ctrl_last_error(m.ctrl));
    return fmi2Error;
  }
  if (st == FJ_CONTROLLER_FAULT)
    log(m, fmi2Warning, "logStatusWarning", "controller fault at t = %.6g s (u = 0): %s",
        static_cast<double>(m.samples) * m.cfg.simulation_dt, fj_ctrl_last_error(m.ctrl));
  m.fresh = true;
  return fmi2OK;
}

fmi2Status prepare_controller(Instance& m) {
  if (!check_shadows(m)) return fmi2Error;
  const fj_config c = build_config(m);
  char err[512] = "";
  int32_t st;
  if (m.ctrl == nullptr) {
    st = fj_ctrl_create(&c, sizeof c, &m.ctrl, err, sizeof err);
  } else {
    st = fj_ctrl_configure(m.ctrl, &c, sizeof c);
    if (st != FJ_OK) std::snprintf(err, sizeof err, "%s", fj_ctrl_last_error(m.ctrl));
    if (st == FJ_OK) st = fj_ctrl_reset(m.ctrl);
  }
  if (st != FJ_OK) {
    log(m, fmi2Error, "logStatusError", "invalid parameters: %s (%s)", err, fj_status_string(st));
    return fmi2Error;
  }
  st = fj_ctrl_state_size(m.ctrl, &m.saved_n);
  if (st == FJ_OK && m.saved_n > FJ_CTRL_MAX_STATE) st = FJ_ERR_OUT_OF_RANGE;
  if (st == FJ_OK) st = fj_ctrl_get_state(m.ctrl, m.saved, m.saved_n);
  if (st != FJ_OK) {
    log(m, fmi2Error, "logStatusError", "controller state: %s", fj_status_string(st));
    return fmi2Error;
  }
  m.samples = 0;
  m.fresh = false;
  m.dirty = false;
  return fmi2OK;
}

// Validate the parameters and build (or rebuild) the handle; take the sample at t = 0.
fmi2Status prepare(Instance& m) {
  if (m.model == Model::controller) return prepare_controller(m);
  if (!check_shadows(m)) return fmi2Error;
  const fj_config c = build_config(m);
  char err[512] = "";
  int32_t st;
  if (m.sim == nullptr) {
    st = fj_sim_create(&c, sizeof c, &m.sim, err, sizeof err);
  } else {
    st = fj_sim_configure(m.sim, &c, sizeof c);
    if (st != FJ_OK) std::snprintf(err, sizeof err, "%s", fj_sim_last_error(m.sim));
  }
  if (st != FJ_OK) {
    log(m, fmi2Error, "logStatusError", "invalid parameters: %s (%s)", err, fj_status_string(st));
    return fmi2Error;
  }
  st = fj_sim_step(m.sim, &m.sample, sizeof m.sample);
  if (st != FJ_OK) {
    log(m, fmi2Error, "logStatusError", "the first sample failed: %s: %s", fj_status_string(st),
        fj_sim_last_error(m.sim));
    return fmi2Error;
  }
  m.samples = 0;
  m.dirty = false;
  return fmi2OK;
}

Instance* as_instance(fmi2Component c) { return static_cast<Instance*>(c); }

// A string as the inside of a JSON string literal (the docs of the key table hold quotes).
std::string json_text(const std::string& s) {
  std::string out;
  for (const char ch : s) {
    if (ch == '"' || ch == '\\') out += '\\';
    out += ch;
  }
  return out;
}

}  // namespace

// ---- exporter's view of the binary ------------------------------------------
extern "C" FMI2_Export const char* flexjoint_fmu_describe(int model);

/** JSON description of model `model` (0 = closed-loop): its GUID and variables
 *  (value reference = index). A static buffer; NULL for an unknown model. */
const char* flexjoint_fmu_describe(int model) {
  static std::string out[kNumModels];
  if (model < 0 || model >= kNumModels) return nullptr;
  std::string& s = out[model];
  if (!s.empty()) return s.c_str();
  const Model m = static_cast<Model>(model);
  const Table t = table(m);
  s = "{\"model\": \"" + std::string(kModelNames[model]) + "\", \"guid\": \"" + guid(m) + "\", \"variables\": [";
  for (size_t i = 0; i < t.n; ++i) {
    const Var& v = t.vars[i];
    const char* type = v.type == VType::real ? "real" : v.type == VType::integer ? "integer" : "enumeration";
    s += std::string(i ? ", " : "") + "{\"name\": \"" + v.name + "\", \"vr\": " + std::to_string(i) +
         ", \"type\": \"" + type + "\", \"causality\": \"" +
         (v.causality == Causality::parameter ? "parameter" : v.causality == Causality::input ? "input" : "output") +
         "\", \"description\": \"" +
         json_text(v.description) + "\"" + (!v.choices.empty() ? ", \"choices\": \"" + v.choices + "\"" : "") + "}";
  }
  s += "]}";
  return s.c_str();
}

// ---- FMI 2.0 common functions -------------------------------------------------
extern "C" {

const char* fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char* fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t, const fmi2String[]) {
  if (c == nullptr) return fmi2Error;
  as_instance(c)->logging = loggingOn != fmi2False;
  return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions* functions,
                              fmi2Boolean, fmi2Boolean loggingOn) {
  Instance* m = new (std::nothrow) Instance();
  if (m == nullptr) return nullptr;
  m->name = instanceName ? instanceName : "flexjoint";
  if (functions) m->cb = *functions;
  m->logging = loggingOn != fmi2False;
  int found = -1;
  for (int k = 0; k < kNumModels && fmuGUID; ++k)
    if (guid(static_cast<Model>(k)) == fmuGUID) found = k;
  bool ok = true;
  if (fmuType != fmi2CoSimulation) {
    log(*m, fmi2Error, "logStatusError", "this FMU supports Co-Simulation only");
    ok = false;
  } else if (found < 0) {
    log(*m, fmi2Error, "logStatusError",
        "GUID %s does not match this binary (flexjoint %s): re-export the FMU with the installed flexjoint",
        fmuGUID ? fmuGUID : "(null)", fj_version());
    ok = false;
  }
  if (ok) {
    m->model = static_cast<Model>(found);
    fj_config_default(&m->cfg, sizeof m->cfg);
    const Table t = table(m->model);
    for (size_t i = 0; i < t.n; ++i) {  // the uint64 keys' defaults as FMI Integers
      if (t.vars[i].shadow < 0) continue;
      uint64_t v = 0;
      std::memcpy(&v, reinterpret_cast<const unsigned char*>(&m->cfg) + t.vars[i].offset, sizeof v);
      m->shadow[t.vars[i].shadow] = static_cast<int32_t>(v & 0x7fffffffu);
    }
    ok = read_start_values(*m, uri_to_path(fmuResourceLocation));
  }
  if (!ok) {
    delete m;
    return nullptr;
  }
  snapshot_starts(*m);
  return m;
}

void fmi2FreeInstance(fmi2Component c) {
  Instance* m = as_instance(c);
  if (m == nullptr) return;
  fj_sim_destroy(m->sim);
  fj_ctrl_destroy(m->ctrl);
  delete m;
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean, fmi2Real, fmi2Real startTime, fmi2Boolean,
                               fmi2Real) {
  if (c == nullptr) return fmi2Error;
  Instance& m = *as_instance(c);
  if (startTime != 0.0) {
    log(m, fmi2Error, "logStatusError", "start time must be 0 (the configuration's t = 0), got %g", startTime);
    return fmi2Error;
  }
  return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
  if (c == nullptr) return fmi2Error;
  Instance& m = *as_instance(c);
  if (m.state != Instance::State::instantiated) return fail(m, "fmi2EnterInitializationMode: wrong state");
  const fmi2Status s = prepare(m);
  m.state = s == fmi2OK ? Instance::State::initialization : Instance::State::error;
  return s;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
  if (c == nullptr) return fmi2Error;
  Instance& m = *as_instance(c);
  if (m.state != Instance::State::initialization) return fail(m, "fmi2ExitInitializationMode: wrong state");
  if (m.dirty) {
    const fmi2Status s = prepare(m);
    if (s != fmi2OK) {
      m.state = Instance::State::error;
      return s;
    }
  }
  m.state = Instance::State::stepping;
  return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) {
  if (c == nullptr) return fmi2Error;
  as_instance(c)->state = Instance::State::terminated;
  return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
  if (c == nullptr) return fmi2Error;
  Instance& m = *as_instance(c);
  restore_starts(m);
  m.dirty = true;
  m.samples = 0;
  m.sample = fj_sample{};
  m.out = fj_ctrl_output{};
  m.fresh = false;
  m.state = Instance::State::instantiated;
  return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
  if (c == nullptr || (nvr > 0 && (vr == nullptr || value == nullptr))) return fmi2Error;
  Instance& m = *as_instance(c);
  const Table t = table(m.model);
  if (m.state == Instance::State::initialization || m.state == Instance::State::stepping) {
    if (ensure_fresh(m) != fmi2OK) return fmi2Error;
  }
  for (size_t i = 0; i < nvr; ++i) {
    if (vr[i] >= t.n) return fail(m, "fmi2GetReal: unknown value reference");
    const Var& v = t.vars[vr[i]];
    if (const double* p = v.real(m)) value[i] = *p;
    else if (v.output) value[i] = v.output(m);
    else return fail(m, std::string("fmi2GetReal: ") + v.name + " is not a Real");
  }
  return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
  if (c == nullptr || (nvr > 0 && (vr == nullptr || value == nullptr))) return fmi2Error;
  Instance& m = *as_instance(c);
  const Table t = table(m.model);
  for (size_t i = 0; i < nvr; ++i) {
    if (vr[i] >= t.n || (t.vars[vr[i]].integer(m) == nullptr && t.vars[vr[i]].output_int == nullptr))
      return fail(m, "fmi2GetInteger: value reference is not an Integer or Enumeration");
    if (t.vars[vr[i]].output_int) {
      if ((m.state == Instance::State::initialization || m.state == Instance::State::stepping) &&
          ensure_fresh(m) != fmi2OK)
        return fmi2Error;
      value[i] = t.vars[vr[i]].output_int(m);
    } else {
      const int32_t* p = t.vars[vr[i]].integer(m);
      value[i] = p != nullptr ? *p : 0;
    }
  }
  return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference[], size_t nvr, fmi2Boolean[]) {
  if (c == nullptr) return fmi2Error;
  return nvr == 0 ? fmi2OK : fail(*as_instance(c), "fmi2GetBoolean: this FMU has no Boolean variables");
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference[], size_t nvr, fmi2String[]) {
  if (c == nullptr) return fmi2Error;
  return nvr == 0 ? fmi2OK : fail(*as_instance(c), "fmi2GetString: this FMU has no String variables");
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
  if (c == nullptr || (nvr > 0 && (vr == nullptr || value == nullptr))) return fmi2Error;
  Instance& m = *as_instance(c);
  const Table t = table(m.model);
  bool parameter = false;
  for (size_t i = 0; i < nvr; ++i) {
    if (vr[i] >= t.n || t.vars[vr[i]].real(m) == nullptr)
      return fail(m, "fmi2SetReal: value reference is not a Real parameter or input");
    parameter = parameter || t.vars[vr[i]].causality == Causality::parameter;
  }
  if (parameter && !settable(m)) return fail(m, "fmi2SetReal: parameters are fixed after initialization");
  for (size_t i = 0; i < nvr; ++i)
    if (double* p = t.vars[vr[i]].real(m)) *p = value[i];
  if (parameter) m.dirty = true;
  m.fresh = false;
  return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
  if (c == nullptr || (nvr > 0 && (vr == nullptr || value == nullptr))) return fmi2Error;
  Instance& m = *as_instance(c);
  const Table t = table(m.model);
  for (size_t i = 0; i < nvr; ++i)
    if (vr[i] >= t.n || t.vars[vr[i]].integer(m) == nullptr)
      return fail(m, "fmi2SetInteger: value reference is not an Integer parameter");
  if (!settable(m)) return fail(m, "fmi2SetInteger: parameters are fixed after initialization");
  for (size_t i = 0; i < nvr; ++i)
    if (int32_t* p = t.vars[vr[i]].integer(m)) *p = value[i];
  m.dirty = true;
  return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference[], size_t nvr, const fmi2Boolean[]) {
  if (c == nullptr) return fmi2Error;
  return nvr == 0 ? fmi2OK : fail(*as_instance(c), "fmi2SetBoolean: this FMU has no Boolean variables");
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference[], size_t nvr, const fmi2String[]) {
  if (c == nullptr) return fmi2Error;
  return nvr == 0 ? fmi2OK : fail(*as_instance(c), "fmi2SetString: this FMU has no String variables");
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate*) {
  return c ? fail(*as_instance(c), "fmi2GetFMUstate: not supported (canGetAndSetFMUstate = false)")
           : fmi2Error;
}
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate) {
  return c ? fail(*as_instance(c), "fmi2SetFMUstate: not supported (canGetAndSetFMUstate = false)")
           : fmi2Error;
}
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate*) {
  return c ? fail(*as_instance(c), "fmi2FreeFMUstate: not supported") : fmi2Error;
}
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate, size_t*) {
  return c ? fail(*as_instance(c), "fmi2SerializedFMUstateSize: not supported") : fmi2Error;
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate, fmi2Byte[], size_t) {
  return c ? fail(*as_instance(c), "fmi2SerializeFMUstate: not supported") : fmi2Error;
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte[], size_t, fmi2FMUstate*) {
  return c ? fail(*as_instance(c), "fmi2DeSerializeFMUstate: not supported") : fmi2Error;
}
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference[], size_t,
                                        const fmi2ValueReference[], size_t, const fmi2Real[], fmi2Real[]) {
  return c ? fail(*as_instance(c), "fmi2GetDirectionalDerivative: not supported") : fmi2Error;
}

// ---- FMI 2.0 Co-Simulation ----------------------------------------------------
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference[], size_t, const fmi2Integer[],
                                       const fmi2Real[]) {
  return c ? fail(*as_instance(c), "fmi2SetRealInputDerivatives: not supported") : fmi2Error;
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference[], size_t, const fmi2Integer[],
                                        fmi2Real[]) {
  return c ? fail(*as_instance(c), "fmi2GetRealOutputDerivatives: not supported") : fmi2Error;
}

// The most samples one fmi2DoStep takes (a documented maximum, docs/interop.md): a longer communication
// step is refused before any sample, so one call cannot block for hours (1e9 s at 1 ms is 1e12 samples).
constexpr int64_t kMaxStepSamples = 10000000;

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean) {
  if (c == nullptr) return fmi2Error;
  Instance& m = *as_instance(c);
  if (m.state != Instance::State::stepping) return fail(m, "fmi2DoStep: not initialized, or stopped");
  const double dt = m.cfg.simulation_dt;
  const double now = static_cast<double>(m.samples) * dt;
  if (std::fabs(currentCommunicationPoint - now) > 1e-9 * std::fmax(1.0, std::fabs(now))) {
    log(m, fmi2Error, "logStatusError", "fmi2DoStep at t = %.17g, but the FMU is at t = %.17g",
        currentCommunicationPoint, now);
    return fmi2Error;
  }
  const double n_real = communicationStepSize / dt;
  const double n_round = std::nearbyint(n_real);
  if (!(communicationStepSize >= 0.0) || std::isnan(n_real)) {
    log(m, fmi2Error, "logStatusError",
        "communication step %.17g s is not a whole number of samples of simulation.dt = %.17g s",
        communicationStepSize, dt);
    return fmi2Error;
  }
  if (!(n_round <= static_cast<double>(kMaxStepSamples))) {  // checked before any sample: nothing changes
    log(m, fmi2Error, "logStatusError",
        "communication step %.17g s is %.6g samples of simulation.dt = %.17g s; at most %lld samples per "
        "fmi2DoStep: make shorter steps",
        communicationStepSize, n_real, dt, static_cast<long long>(kMaxStepSamples));
    return fmi2Error;
  }
  if (std::fabs(n_real - n_round) > 1e-6) {
    log(m, fmi2Error, "logStatusError",
        "communication step %.17g s is not a whole number of samples of simulation.dt = %.17g s",
        communicationStepSize, dt);
    return fmi2Error;
  }
  const int64_t n = static_cast<int64_t>(n_round);
  if (m.model == Model::controller) {
    if (n == 0) return fmi2OK;
    if (ensure_fresh(m) != fmi2OK) return fmi2Error;  // the sample at t, with the inputs at t
    for (int64_t k = 1; k < n; ++k) {                  // inputs held over the rest of the step
      const int32_t st = fj_ctrl_step(m.ctrl, &m.in, sizeof m.in, &m.out, sizeof m.out);
      if (st < 0) return fail(m, std::string("controller step rejected: ") + fj_ctrl_last_error(m.ctrl));
    }
    if (fj_ctrl_get_state(m.ctrl, m.saved, m.saved_n) != FJ_OK) return fail(m, "controller state lost");
    m.samples += n;
    m.fresh = false;
    return fmi2OK;
  }
  for (int64_t k = 0; k < n; ++k) {
    const int32_t st = fj_sim_step(m.sim, &m.sample, sizeof m.sample);
    if (st != FJ_OK && st != FJ_MEASUREMENT_REJECTED) {  // a rejected reading is an event, not a stop
      log(m, fmi2Error, "logStatusError", "the loop stopped at t = %.6g s: %s: %s",
          static_cast<double>(m.samples + 1) * dt, fj_status_string(st), fj_sim_last_error(m.sim));
      m.state = Instance::State::error;
      return fmi2Error;
    }
    ++m.samples;
  }
  return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c) {
  return c ? fail(*as_instance(c), "fmi2CancelStep: steps are synchronous") : fmi2Error;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind, fmi2Status*) {
  return c ? fail(*as_instance(c), "fmi2GetStatus: not supported (steps are synchronous)") : fmi2Error;
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real* value) {
  if (c == nullptr || value == nullptr) return fmi2Error;
  Instance& m = *as_instance(c);
  if (s == fmi2LastSuccessfulTime) {
    *value = static_cast<double>(m.samples) * m.cfg.simulation_dt;
    return fmi2OK;
  }
  return fail(m, "fmi2GetRealStatus: only fmi2LastSuccessfulTime");
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind, fmi2Integer*) {
  return c ? fail(*as_instance(c), "fmi2GetIntegerStatus: not supported") : fmi2Error;
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind, fmi2Boolean*) {
  return c ? fail(*as_instance(c), "fmi2GetBooleanStatus: not supported") : fmi2Error;
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind, fmi2String*) {
  return c ? fail(*as_instance(c), "fmi2GetStringStatus: not supported") : fmi2Error;
}

}  // extern "C"
