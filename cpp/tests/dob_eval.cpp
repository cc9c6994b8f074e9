// dob_eval: the measurement harness of the dob controller until the C API carries the kind
// (tools/eval_dob.py drives it and computes the metrics; figures in dob.hpp).
// The controller component (controller.hpp, kind dob) against the independent plant of
// joint_rig.hpp (friction, torque lag, delay, quantization, noise), one run per call:
//
//   dob_eval REF.bin OUT.bin key=value ...
//
// REF.bin: n x 5 little-endian doubles, y_d^(0..4) at t_k = k dt. OUT.bin: n rows of
//   [q1, q2, u, flags, theta_hat(6), gates(6), d_hat] (17 doubles).
// Keys (defaults in brackets): model=I,J,K,Mgl [0.8,0.4,400,8] (the nominal plant), truth=I,J,K,Mgl
// [model], D, b1, b2, Fc, vc [1e-3] (rig friction), lag [0], delay [0], noise [1e-4], counts [65536],
// sensor=link|motor, limit [20], box=lo,hi,lo,hi,.. (theta_min/max as 8 numbers) or unc [0.3]
// (+-ranges of I, J, K, Mgl; Mgl = 0: [0, 0.1]), wc, wo, zc, zo [0: the rule], adapt [1],
// error_scale, threshold, friction_bounds=4 numbers, lambda, forgetting, dead_zone, vcc
// (the controller's v_c), seed [1], x0=q1 [0] (the joint starts at rest there), dt [1e-3].
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "flexjoint/controller.hpp"
#include "joint_rig.hpp"

using namespace flexjoint;

namespace {

std::vector<double> numbers(const std::string& v) {
  std::vector<double> out;
  const char* p = v.c_str();
  while (*p != '\0') {
    char* end = nullptr;
    out.push_back(std::strtod(p, &end));
    if (end == p) break;
    p = end;
    if (*p == ',') ++p;
  }
  return out;
}

[[noreturn]] void die(const std::string& msg) {
  std::fprintf(stderr, "dob_eval: %s\n", msg.c_str());
  std::exit(2);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) die("usage: dob_eval REF.bin OUT.bin key=value ...");
  std::vector<double> model = {0.8, 0.4, 400.0, 8.0}, truth, box;
  flexjoint_test::RigParams rp;
  rp.noise = 1e-4;
  rp.counts = 65536;
  double unc = 0.3, dt = 1e-3, x0 = 0.0;
  std::uint64_t seed = 1;
  ControllerSetup setup;
  setup.controller.kind = ControllerKind::dob;
  setup.controller.torque_limit = 20.0;
  DobParams& dp = setup.controller.dob;
  for (int i = 3; i < argc; ++i) {
    const std::string a = argv[i];
    const std::size_t eq = a.find('=');
    if (eq == std::string::npos) die("not key=value: " + a);
    const std::string k = a.substr(0, eq), v = a.substr(eq + 1);
    const double x = std::atof(v.c_str());
    if (k == "model") model = numbers(v);
    else if (k == "truth") truth = numbers(v);
    else if (k == "box") box = numbers(v);
    else if (k == "unc") unc = x;
    else if (k == "D") rp.D = x;
    else if (k == "b1") rp.b1 = x;
    else if (k == "b2") rp.b2 = x;
    else if (k == "Fc") rp.Fc = x;
    else if (k == "vc") rp.vc = x;
    else if (k == "lag") rp.lag = x;
    else if (k == "delay") rp.delay = std::atoi(v.c_str());
    else if (k == "noise") rp.noise = x;
    else if (k == "counts") rp.counts = std::atoi(v.c_str());
    else if (k == "sensor") { rp.motor_sensor = v == "motor"; dp.sensor = rp.motor_sensor ? DobSensor::motor : DobSensor::link; }
    else if (k == "limit") setup.controller.torque_limit = x;
    else if (k == "wc") dp.bandwidth = x;
    else if (k == "wo") dp.observer_bandwidth = x;
    else if (k == "zc") dp.damping = x;
    else if (k == "zo") dp.observer_damping = x;
    else if (k == "adapt") dp.adaptation = std::atoi(v.c_str());
    else if (k == "error_scale") dp.error_scale = x;
    else if (k == "threshold") dp.identified_threshold = x;
    else if (k == "lambda") dp.regressor_bandwidth = x;
    else if (k == "forgetting") dp.forgetting_time = x;
    else if (k == "dead_zone") dp.dead_zone = x;
    else if (k == "vcc") dp.coulomb_velocity = x;
    else if (k == "friction_bounds") {
      const std::vector<double> f = numbers(v);
      if (f.size() != 4) die("friction_bounds needs 4 numbers");
      dp.friction_bounds = Vec4(f[0], f[1], f[2], f[3]);
    } else if (k == "seed") seed = static_cast<std::uint64_t>(std::atoll(v.c_str()));
    else if (k == "x0") x0 = x;
    else if (k == "dt") dt = x;
    else die("unknown key " + k);
  }
  if (model.size() != 4) die("model needs 4 numbers");
  if (truth.empty()) truth = model;
  if (truth.size() != 4) die("truth needs 4 numbers");
  setup.dt = dt;
  setup.model = PlantParams{model[0], model[1], model[2], model[3]};
  if (box.size() == 8) {
    for (int i = 0; i < 4; ++i) {
      setup.controller.theta_min(i) = box[2 * i];
      setup.controller.theta_max(i) = box[2 * i + 1];
    }
  } else {
    const double l = 1.0 - unc, h = 1.0 + unc, I = model[0], J = model[1], K = model[2], M = model[3];
    setup.controller.theta_min = Vec4(l * (I + J), l * M * l * J / (h * K), l * M, l * I * l * J / (h * K));
    setup.controller.theta_max = Vec4(h * (I + J), h * M * h * J / (l * K), h * M, h * I * h * J / (l * K));
    if (M == 0.0) {
      setup.controller.theta_max(2) = 0.1;
      setup.controller.theta_max(1) = 0.1 * h * J / (l * K);
    }
  }
  rp.I = truth[0];
  rp.J = truth[1];
  rp.K = truth[2];
  rp.Mgl = truth[3];
  Controller c;
  Diagnostic diag;
  if (c.configure(setup, &diag) != Status::ok) die(diag.message);

  std::FILE* fr = std::fopen(argv[1], "rb");
  if (fr == nullptr) die(std::string("cannot read ") + argv[1]);
  std::vector<double> ref;
  double buf[5];
  while (std::fread(buf, sizeof(double), 5, fr) == 5) ref.insert(ref.end(), buf, buf + 5);
  std::fclose(fr);
  const std::size_t n = ref.size() / 5;

  flexjoint_test::JointRig rig(rp, seed);
  // at rest at q1 = x0: K (q1 - q2) + Mgl sin q1 = 0
  rig.x[0] = x0;
  rig.x[2] = x0 + rp.Mgl * std::sin(x0) / rp.K;
  std::vector<double> out;
  out.reserve(n * 17);
  for (std::size_t k = 0; k < n; ++k) {
    ControllerInput in;
    const double y = rig.measure();
    if (rp.motor_sensor) in.y_motor = y; else in.y = y;
    for (int m = 0; m < 5; ++m) in.yd[m] = ref[5 * k + m];
    ControllerOutput o;
    (void)c.step(in, &o);
    const Dob& law = c.dob();
    out.push_back(rig.x[0]);
    out.push_back(rig.x[2]);
    out.push_back(o.u);
    out.push_back(static_cast<double>(o.flags) + (o.status == Status::controller_fault ? 1024.0 : 0.0));
    for (int i = 0; i < 6; ++i) out.push_back(law.theta_hat()(i));
    for (int i = 0; i < 6; ++i) out.push_back(law.gates()(i));
    out.push_back(law.disturbance_estimate());
    rig.step(o.u, dt);
    if (!std::isfinite(rig.x[0]) || std::abs(rig.x[0]) > 1e3) {
      for (std::size_t j = k + 1; j < n; ++j)
        for (int m = 0; m < 17; ++m) out.push_back(std::nan(""));
      break;
    }
  }
  std::FILE* fo = std::fopen(argv[2], "wb");
  if (fo == nullptr) die(std::string("cannot write ") + argv[2]);
  std::fwrite(out.data(), sizeof(double), out.size(), fo);
  std::fclose(fo);
  return 0;
}
