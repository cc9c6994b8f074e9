// flexjoint FMI 2.0 Co-Simulation binary, on top of the C API (flexjoint.h).
//
// One shared library serves the FMUs that `flexjoint export-fmu` writes; the
// GUID in modelDescription.xml selects which one an instance is:
//   closed-loop: plant + controller (fj_sim); parameters = the configuration,
//                outputs q1, q1_dot, q2, q2_dot, u, y_ref, y_meas, theta_hat[1..4], z_hat[1..4].
//   controller:  the controller alone (fj_ctrl); parameters = simulation.dt, the
//                nominal plant.I/J/K/Mgl (backstepping, DSC) and every controller key;
//                inputs y (ADSC) or q1, q1_dot, q2, q2_dot (backstepping, DSC),
//                y_ref, y_ref_dot, y_ref_ddot, y_ref_d3, y_ref_d4; outputs u,
//                theta_hat[1..4], z_hat[1..4], surfaces[1..4], flags, status.
//
// The variable table below is the binary's side of the model description. The
// exporter (python/flexjoint/integrations/fmi.py) reads it through
// flexjoint_fmu_describe() and matches it, name by name and type by type,
// against the TOML schema (flexjoint/config.py SCHEMA): a key on one side only
// is an export error, so the two cannot drift. The start values of an exported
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

struct Var {
  const char* name;
  VType type;
  Causality causality;
  const char* choices;                 // enumeration: "a,b,c" = 0, 1, 2
  double* (*real)(Instance&);          // real parameter
  int32_t* (*integer)(Instance&);      // integer / enumeration parameter
  double (*output)(const Instance&);   // real output
  int32_t (*output_int)(const Instance&);  // integer output
  const char* description;
};

struct Instance {
  Model model = Model::closed_loop;
  std::string name;
  fmi2CallbackFunctions cb{};
  bool logging = false;
  fj_config cfg{};
  int32_t seed = 1;            // plant.noise_seed (FMI Integer is 32-bit)
  std::vector<double> start_real;    // start values (for fmi2Reset), by vr
  std::vector<int32_t> start_int;
  fj_sim* sim = nullptr;
  fj_sample sample{};
  // controller model
  fj_ctrl_config ccfg{};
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

// ---- the variable table of the closed-loop FMU --------------------------------
#define FJ_R(expr) [](Instance& m) -> double* { return &(m.expr); }
#define FJ_I(expr) [](Instance& m) -> int32_t* { return &(m.expr); }
#define FJ_O(expr) [](const Instance& m) -> double { return m.expr; }
#define FJ_OI(expr) [](const Instance& m) -> int32_t { return m.expr; }
#define FJ_PR(name, expr, desc) \
  {name, VType::real, Causality::parameter, nullptr, FJ_R(expr), nullptr, nullptr, nullptr, desc}
#define FJ_PI(name, expr, desc) \
  {name, VType::integer, Causality::parameter, nullptr, nullptr, FJ_I(expr), nullptr, nullptr, desc}
#define FJ_PE(name, choices, expr, desc) \
  {name, VType::enumeration, Causality::parameter, choices, nullptr, FJ_I(expr), nullptr, nullptr, desc}
#define FJ_IN(name, expr, desc) {name, VType::real, Causality::input, nullptr, FJ_R(expr), nullptr, nullptr, nullptr, desc}
#define FJ_OUT(name, expr, desc) \
  {name, VType::real, Causality::output, nullptr, nullptr, nullptr, FJ_O(expr), nullptr, desc}
#define FJ_OUTI(name, expr, desc) \
  {name, VType::integer, Causality::output, nullptr, nullptr, nullptr, nullptr, FJ_OI(expr), desc}
#define FJ_SINES(prefix, field, what)                                                              \
  FJ_PR(prefix ".amplitudes[1]", field.amplitude[0], what " amplitude 1"),                         \
  FJ_PR(prefix ".amplitudes[2]", field.amplitude[1], what " amplitude 2"),                         \
  FJ_PR(prefix ".amplitudes[3]", field.amplitude[2], what " amplitude 3"),                         \
  FJ_PR(prefix ".amplitudes[4]", field.amplitude[3], what " amplitude 4"),                         \
  FJ_PR(prefix ".amplitudes[5]", field.amplitude[4], what " amplitude 5"),                         \
  FJ_PR(prefix ".amplitudes[6]", field.amplitude[5], what " amplitude 6"),                         \
  FJ_PR(prefix ".amplitudes[7]", field.amplitude[6], what " amplitude 7"),                         \
  FJ_PR(prefix ".amplitudes[8]", field.amplitude[7], what " amplitude 8"),                         \
  FJ_PR(prefix ".frequencies[1]", field.frequency[0], what " frequency 1 [rad/s]"),                \
  FJ_PR(prefix ".frequencies[2]", field.frequency[1], what " frequency 2 [rad/s]"),                \
  FJ_PR(prefix ".frequencies[3]", field.frequency[2], what " frequency 3 [rad/s]"),                \
  FJ_PR(prefix ".frequencies[4]", field.frequency[3], what " frequency 4 [rad/s]"),                \
  FJ_PR(prefix ".frequencies[5]", field.frequency[4], what " frequency 5 [rad/s]"),                \
  FJ_PR(prefix ".frequencies[6]", field.frequency[5], what " frequency 6 [rad/s]"),                \
  FJ_PR(prefix ".frequencies[7]", field.frequency[6], what " frequency 7 [rad/s]"),                \
  FJ_PR(prefix ".frequencies[8]", field.frequency[7], what " frequency 8 [rad/s]"),                \
  FJ_PR(prefix ".phases[1]", field.phase[0], what " phase 1 [rad]"),                               \
  FJ_PR(prefix ".phases[2]", field.phase[1], what " phase 2 [rad]"),                               \
  FJ_PR(prefix ".phases[3]", field.phase[2], what " phase 3 [rad]"),                               \
  FJ_PR(prefix ".phases[4]", field.phase[3], what " phase 4 [rad]"),                               \
  FJ_PR(prefix ".phases[5]", field.phase[4], what " phase 5 [rad]"),                               \
  FJ_PR(prefix ".phases[6]", field.phase[5], what " phase 6 [rad]"),                               \
  FJ_PR(prefix ".phases[7]", field.phase[6], what " phase 7 [rad]"),                               \
  FJ_PR(prefix ".phases[8]", field.phase[7], what " phase 8 [rad]")
#define FJ_VEC4(prefix, field, what)                                 \
  FJ_PR(prefix "[1]", field[0], what " 1"), FJ_PR(prefix "[2]", field[1], what " 2"), \
  FJ_PR(prefix "[3]", field[2], what " 3"), FJ_PR(prefix "[4]", field[3], what " 4")

// Controller keys (shared by every model that has a controller).
#define FJ_CONTROLLER_VARS(c)                                                                          \
  FJ_PE("controller.kind", "open-loop,backstepping,dsc,adsc,lqg,aof", c.kind, "controller"),                   \
  FJ_VEC4("controller.observer_gains", c.observer_gains, "observer gain k"),                           \
  FJ_VEC4("controller.surface_gains", c.surface_gains, "surface gain l (ADSC) / c (baselines)"),       \
  FJ_PR("controller.filter_time_constants[1]", c.filter_time_constants[0], "filter time constant tau2 [s]"), \
  FJ_PR("controller.filter_time_constants[2]", c.filter_time_constants[1], "filter time constant tau3 [s]"), \
  FJ_PR("controller.filter_time_constants[3]", c.filter_time_constants[2], "filter time constant tau4 [s]"), \
  FJ_VEC4("controller.adaptation_gains", c.adaptation_gains, "adaptation gain (diagonal of Lambda)"),  \
  FJ_PR("controller.leakage", c.leakage, "sigma-modification eta"),                                    \
  FJ_VEC4("controller.theta0", c.theta0, "theta_hat(0)"),                                              \
  FJ_PR("controller.robust_term", c.robust_term, "robust term Delta [N m]"),                           \
  FJ_SINES("controller.open_loop_input", c.open_loop_input, "open-loop input [N m]"),                  \
  FJ_PR("controller.torque_limit", c.torque_limit, "abs(u) <= torque_limit [N m]; INF: none"),         \
  FJ_PR("controller.theta_bounds[1,1]", c.theta_min[0], "lower bound of theta_hat 1 (-INF: none)"),    \
  FJ_PR("controller.theta_bounds[1,2]", c.theta_max[0], "upper bound of theta_hat 1 (INF: none)"),     \
  FJ_PR("controller.theta_bounds[2,1]", c.theta_min[1], "lower bound of theta_hat 2 (-INF: none)"),    \
  FJ_PR("controller.theta_bounds[2,2]", c.theta_max[1], "upper bound of theta_hat 2 (INF: none)"),     \
  FJ_PR("controller.theta_bounds[3,1]", c.theta_min[2], "lower bound of theta_hat 3 (-INF: none)"),    \
  FJ_PR("controller.theta_bounds[3,2]", c.theta_max[2], "upper bound of theta_hat 3 (INF: none)"),     \
  FJ_PR("controller.theta_bounds[4,1]", c.theta_min[3], "lower bound of theta_hat 4 (-INF: none)"),    \
  FJ_PR("controller.theta_bounds[4,2]", c.theta_max[3], "upper bound of theta_hat 4 (INF: none)"),     \
  FJ_PE("controller.kfilter_init", "zero,rest", c.kfilter_init, "K-filters' initial state"),              \
  FJ_PR("controller.max_velocity", c.max_velocity, "bound on the measured positions' speed [rad/s]"),      \
  FJ_PR("controller.max_measurement_step", c.max_measurement_step,                                          \
        "largest accepted jump per sample [rad]; 0: max_velocity dt"),                                      \
  FJ_PI("controller.max_rejections", c.max_rejections, "re-acquire after this many rejections in a row"),  \
  FJ_PI("controller.frozen_samples", c.frozen_samples, "frozen-sensor run length [samples]; 0: off"),        \
  FJ_PR("controller.frozen_reference_change", c.frozen_reference_change,                                    \
        "a frozen reading is rejected while y_d moved more than this [rad]"),                               \
  FJ_PR("controller.bandwidth", c.bandwidth, "lqg: closed-loop bandwidth [rad/s]"),                         \
  FJ_PR("controller.observer_bandwidth", c.observer_bandwidth, "lqg: Kalman filter bandwidth [rad/s]"),     \
  FJ_PR("controller.aof.bandwidth", c.aof.bandwidth, "aof: tracking-error poles (s + w_c)^4 [rad/s]"),      \
  FJ_PR("controller.aof.observer_bandwidth", c.aof.observer_bandwidth, "aof: observer poles [rad/s]"),      \
  FJ_PR("controller.aof.regressor_bandwidth", c.aof.regressor_bandwidth, "aof: regression filter [rad/s]"), \
  FJ_PR("controller.aof.forgetting_time", c.aof.forgetting_time, "aof: covariance drift time T_f [s]"),     \
  FJ_PR("controller.aof.dead_zone", c.aof.dead_zone, "aof: dead zone on the prediction error [N m]"),       \
  FJ_VEC4("controller.aof.covariance", c.aof.covariance, "aof: diagonal of P0"),                          \
  FJ_PR("controller.aof.identified_bandwidth", c.aof.identified_bandwidth,                                  \
        "aof: Butterworth feedback radius after identification [rad/s]; 0: off"),                           \
  FJ_PR("controller.aof.identified_observer_bandwidth", c.aof.identified_observer_bandwidth,                \
        "aof: Butterworth observer radius after identification [rad/s]; 0: off"),                           \
  FJ_PR("controller.aof.activity_low", c.aof.activity_low, "aof: activity where rejection starts [N m]"),  \
  FJ_PR("controller.aof.activity_high", c.aof.activity_high, "aof: activity of full rejection [N m]"),     \
  FJ_PR("controller.aof.rejection_boost", c.aof.rejection_boost, "aof: rejecting / identified radius"),     \
  FJ_PR("controller.aof.rejection_observer_bandwidth", c.aof.rejection_observer_bandwidth,                  \
        "aof: rejecting observer radius [rad/s]; 0: rejection_boost x identified")

const Var kClosedLoopVars[] = {
    FJ_PR("simulation.dt", cfg.dt, "sample period [s]"),
    FJ_PI("simulation.plant_substeps", cfg.plant_substeps, "RK4 sub-steps per sample"),
    FJ_PR("simulation.divergence_bound", cfg.divergence_bound, "stop when max|x_i| exceeds it"),
    FJ_PR("plant.I", cfg.plant.link_inertia, "link inertia [kg m^2]"),
    FJ_PR("plant.J", cfg.plant.motor_inertia, "motor inertia [kg m^2]"),
    FJ_PR("plant.K", cfg.plant.stiffness, "joint stiffness [N m/rad]"),
    FJ_PR("plant.Mgl", cfg.plant.gravity_torque, "gravity torque [N m]"),
    FJ_PR("plant.x0[1]", cfg.x0[0], "q1(0) [rad]"),
    FJ_PR("plant.x0[2]", cfg.x0[1], "q1'(0) [rad/s]"),
    FJ_PR("plant.x0[3]", cfg.x0[2], "q2(0) [rad]"),
    FJ_PR("plant.x0[4]", cfg.x0[3], "q2'(0) [rad/s]"),
    FJ_PI("plant.encoder_counts_per_rev", cfg.encoder_counts_per_rev, "quantization of the measured q1; 0: none"),
    FJ_PR("plant.measurement_noise_std", cfg.measurement_noise_std, "Gaussian noise on the measured q1 [rad]"),
    FJ_PI("plant.noise_seed", seed, "seed of the deterministic noise"),
    FJ_PI("plant.measurement_delay", cfg.measurement_delay, "0 or 1 sample"),
    FJ_SINES("reference", cfg.reference, "reference y_d"),
    FJ_PR("reference.transition_time", cfg.reference_transition_time, "start-up transition from q1(0) [s]"),
    FJ_PE("disturbance.kind", "none,sine,step", cfg.disturbance.kind, "disturbance d(t) on the motor"),
    FJ_PR("disturbance.amplitude", cfg.disturbance.amplitude, "disturbance amplitude [N m]"),
    FJ_PR("disturbance.frequency", cfg.disturbance.frequency, "disturbance frequency [rad/s]"),
    FJ_PR("disturbance.step_time", cfg.disturbance.step_time, "disturbance step time [s]"),
    FJ_CONTROLLER_VARS(cfg.controller),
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

const Var kControllerVars[] = {
    FJ_PR("simulation.dt", ccfg.dt, "sample period [s]"),
    FJ_PR("plant.I", ccfg.model.link_inertia, "nominal link inertia (backstepping, DSC) [kg m^2]"),
    FJ_PR("plant.J", ccfg.model.motor_inertia, "nominal motor inertia (backstepping, DSC) [kg m^2]"),
    FJ_PR("plant.K", ccfg.model.stiffness, "nominal joint stiffness (backstepping, DSC) [N m/rad]"),
    FJ_PR("plant.Mgl", ccfg.model.gravity_torque, "nominal gravity torque (backstepping, DSC) [N m]"),
    FJ_CONTROLLER_VARS(ccfg.controller),
    FJ_IN("y", in.y, "measured q1 [rad] (ADSC)"),
    FJ_IN("q1", in.x[0], "measured q1 [rad] (backstepping, DSC)"),
    FJ_IN("q1_dot", in.x[1], "measured q1 velocity [rad/s] (backstepping, DSC)"),
    FJ_IN("q2", in.x[2], "measured q2 [rad] (backstepping, DSC)"),
    FJ_IN("q2_dot", in.x[3], "measured q2 velocity [rad/s] (backstepping, DSC)"),
    FJ_IN("y_ref", in.y_ref[0], "reference y_d [rad]"),
    FJ_IN("y_ref_dot", in.y_ref[1], "first derivative of y_d [rad/s]"),
    FJ_IN("y_ref_ddot", in.y_ref[2], "second derivative of y_d [rad/s^2] (backstepping)"),
    FJ_IN("y_ref_d3", in.y_ref[3], "third derivative of y_d [rad/s^3] (backstepping)"),
    FJ_IN("y_ref_d4", in.y_ref[4], "fourth derivative of y_d [rad/s^4] (backstepping)"),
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

struct Table {
  const Var* vars;
  size_t n;
};

Table table(Model m) {
  if (m == Model::controller) return {kControllerVars, sizeof kControllerVars / sizeof kControllerVars[0]};
  return {kClosedLoopVars, sizeof kClosedLoopVars / sizeof kClosedLoopVars[0]};
}

// The GUID names the model and the table's layout: an FMU whose
// modelDescription was written for another binary is refused at instantiate.
std::string guid(Model m) {
  const Table t = table(m);
  uint64_t h = 1469598103934665603ULL;  // FNV-1a over names, types, causalities
  for (size_t i = 0; i < t.n; ++i) {
    for (const char* p = t.vars[i].name; *p; ++p) h = (h ^ static_cast<unsigned char>(*p)) * 1099511628211ULL;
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
    if (t.vars[i].real) m.start_real[i] = *t.vars[i].real(m);
    if (t.vars[i].integer) m.start_int[i] = *t.vars[i].integer(m);
  }
}

void restore_starts(Instance& m) {
  const Table t = table(m.model);
  for (size_t i = 0; i < t.n; ++i) {
    if (t.vars[i].real) *t.vars[i].real(m) = m.start_real[i];
    if (t.vars[i].integer) *t.vars[i].integer(m) = m.start_int[i];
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
    } else if (t.vars[vr].real) {
      *t.vars[vr].real(m) = v;
    } else {
      *t.vars[vr].integer(m) = static_cast<int32_t>(v);
    }
  }
  std::fclose(f);
  return ok;
}

// The configuration from the parameters: sine sums use all FJ_MAX_SINE_TERMS
// slots (an unused term has amplitude 0, which adds exactly 0).
fj_config build_config(const Instance& m) {
  fj_config c = m.cfg;
  c.reference.n_terms = FJ_MAX_SINE_TERMS;
  c.controller.open_loop_input.n_terms = FJ_MAX_SINE_TERMS;
  c.noise_seed = static_cast<uint64_t>(static_cast<uint32_t>(m.seed));
  c.n_plant_changes = 0;
  return c;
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
        static_cast<double>(m.samples) * m.ccfg.dt, fj_ctrl_last_error(m.ctrl));
  m.fresh = true;
  return fmi2OK;
}

fmi2Status prepare_controller(Instance& m) {
  char err[512] = "";
  int32_t st;
  if (m.ctrl == nullptr) {
    st = fj_ctrl_create(&m.ccfg, sizeof m.ccfg, &m.ctrl, err, sizeof err);
  } else {
    st = fj_ctrl_configure(m.ctrl, &m.ccfg, sizeof m.ccfg);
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
  if (m.seed < 0) return fail(m, "invalid parameters: plant.noise_seed must be >= 0");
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
         v.description + "\"" + (v.choices ? std::string(", \"choices\": \"") + v.choices + "\"" : "") + "}";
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
    fj_ctrl_config_default(&m->ccfg, sizeof m->ccfg);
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
    if (v.real) value[i] = *v.real(m);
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
    if (vr[i] >= t.n || (t.vars[vr[i]].integer == nullptr && t.vars[vr[i]].output_int == nullptr))
      return fail(m, "fmi2GetInteger: value reference is not an Integer or Enumeration");
    if (t.vars[vr[i]].output_int) {
      if ((m.state == Instance::State::initialization || m.state == Instance::State::stepping) &&
          ensure_fresh(m) != fmi2OK)
        return fmi2Error;
      value[i] = t.vars[vr[i]].output_int(m);
    } else {
      value[i] = *t.vars[vr[i]].integer(m);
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
    if (vr[i] >= t.n || t.vars[vr[i]].real == nullptr)
      return fail(m, "fmi2SetReal: value reference is not a Real parameter or input");
    parameter = parameter || t.vars[vr[i]].causality == Causality::parameter;
  }
  if (parameter && !settable(m)) return fail(m, "fmi2SetReal: parameters are fixed after initialization");
  for (size_t i = 0; i < nvr; ++i) *t.vars[vr[i]].real(m) = value[i];
  if (parameter) m.dirty = true;
  m.fresh = false;
  return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
  if (c == nullptr || (nvr > 0 && (vr == nullptr || value == nullptr))) return fmi2Error;
  Instance& m = *as_instance(c);
  const Table t = table(m.model);
  for (size_t i = 0; i < nvr; ++i)
    if (vr[i] >= t.n || t.vars[vr[i]].integer == nullptr)
      return fail(m, "fmi2SetInteger: value reference is not an Integer parameter");
  if (!settable(m)) return fail(m, "fmi2SetInteger: parameters are fixed after initialization");
  for (size_t i = 0; i < nvr; ++i) *t.vars[vr[i]].integer(m) = value[i];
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
  const double dt = m.model == Model::controller ? m.ccfg.dt : m.cfg.dt;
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
    *value = static_cast<double>(m.samples) * (m.model == Model::controller ? m.ccfg.dt : m.cfg.dt);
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
