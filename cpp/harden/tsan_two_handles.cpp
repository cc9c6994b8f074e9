// ThreadSanitizer test of the threading contract (flexjoint.h): distinct
// handles are independent. Two simulation handles and two fj_ctrl
// controllers (in caller memory) run in four threads. Each sim thread creates, configure, step (single
// steps and batch runs), change parameters and reset their own handle, with
// different configurations, while the stateless calls (fj_status_string,
// fj_version, fj_config_default, fj_x_to_z) run concurrently; each thread's
// samples must be bit-identical to the same sequence run alone beforehand.
// Built with clang++ -fsanitize=thread by scripts/ci/harden.sh; exit 0 = pass.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <thread>
#include <vector>

#include "flexjoint/c/flexjoint.h"

namespace {

constexpr int kSteps = 20000;

fj_config config_for(int which) {
  fj_config c;
  fj_config_default(&c, sizeof c);
  c.controller_filter_time_constants[0] = c.controller_filter_time_constants[1] =
      c.controller_filter_time_constants[2] = 0.005;
  if (which == 1) {
    c.controller_kind = FJ_CONTROLLER_DSC;
    c.plant_measurement_noise_std = 1e-4;
    c.plant_noise_seed = 7;
  }
  return c;
}

// The whole sequence of one handle; the u and x of every sample into *out.
bool drive(int which, std::vector<double>* out) {
  fj_config c = config_for(which);
  fj_sim* sim = nullptr;
  char err[256];
  if (fj_sim_create(&c, sizeof c, &sim, err, sizeof err) != FJ_OK) return false;
  out->clear();
  fj_sample s;
  for (int k = 0; k < kSteps; ++k) {
    if (k == kSteps / 2) {
      const double p[4] = {1.1, 0.9, 38.0, 5.5};
      if (fj_sim_set_plant_params(sim, p, 4) != FJ_OK) return false;
    }
    if (fj_sim_step(sim, &s, sizeof s) != FJ_OK) return false;
    out->push_back(s.u);
    out->push_back(s.x[0]);
  }
  std::vector<double> u(1000);
  fj_run_buffers b;
  std::memset(&b, 0, sizeof b);
  b.u = u.data();
  b.u_len = u.size();
  size_t n_valid = 0;
  if (fj_sim_run(sim, u.size(), &b, sizeof b, &n_valid) != FJ_OK || n_valid != u.size()) return false;
  out->insert(out->end(), u.begin(), u.end());
  if (fj_sim_reset(sim) != FJ_OK || fj_sim_step(sim, &s, sizeof s) != FJ_OK) return false;
  out->push_back(s.u);
  if (fj_sim_configure(sim, &c, sizeof c) != FJ_OK) return false;
  fj_sim_destroy(sim);
  return true;
}

// The controller alone (fj_ctrl_*): one placed in caller memory, stepped with a synthetic reading.
bool drive_ctrl(int which, std::vector<double>* out) {
  fj_config c;
  fj_config_default(&c, sizeof c);
  c.controller_filter_time_constants[0] = c.controller_filter_time_constants[1] =
      c.controller_filter_time_constants[2] = 0.005;
  if (which == 1) c.controller_kind = FJ_CONTROLLER_DSC;
  alignas(FJ_CTRL_STORAGE_ALIGN) static thread_local unsigned char mem[FJ_CTRL_STORAGE_BYTES];
  fj_ctrl* ctrl = nullptr;
  if (fj_ctrl_init(mem, sizeof mem, &c, sizeof c, &ctrl, nullptr, 0) != FJ_OK) return false;
  out->clear();
  fj_ctrl_input in;
  fj_ctrl_output o;
  for (int k = 0; k < kSteps; ++k) {
    const double t = 1e-3 * k;
    in.y = 0.5 * std::cos(t);
    for (int i = 0; i < 4; ++i) in.x[i] = 0.5 * std::cos(t + i);
    for (int m = 0; m < 5; ++m) in.y_ref[m] = std::sin(t + m * 1.5707963267948966);
    if (fj_ctrl_step(ctrl, &in, sizeof in, &o, sizeof o) < 0) return false;
    out->push_back(o.u);
  }
  fj_ctrl_destroy(ctrl);
  return true;
}

void stateless(int rounds, int* bad) {
  const double p[4] = {1.0, 1.0, 40.0, 5.0};
  const double x[4] = {0.1, 0.2, 0.3, 0.4};
  double z[4];
  for (int i = 0; i < rounds; ++i) {
    fj_config c;
    if (fj_config_default(&c, sizeof c) != FJ_OK || fj_x_to_z(p, 4, x, 4, z, 4) != FJ_OK) ++*bad;
    if (std::strlen(fj_status_string(FJ_ERR_NOT_HURWITZ)) == 0 || std::strlen(fj_version()) == 0) ++*bad;
  }
}

}  // namespace

int main() {
  std::vector<double> alone[2], threaded[2];
  for (int i = 0; i < 2; ++i) {
    if (!drive(i, &alone[i])) {
      std::fprintf(stderr, "sequential run %d failed\n", i);
      return 1;
    }
  }
  std::vector<double> ctrl_alone[2], ctrl_threaded[2];
  for (int i = 0; i < 2; ++i) {
    if (!drive_ctrl(i, &ctrl_alone[i])) {
      std::fprintf(stderr, "sequential controller %d failed\n", i);
      return 1;
    }
  }
  bool ok[4] = {false, false, false, false};
  int bad = 0;
  std::thread t0([&] { ok[0] = drive(0, &threaded[0]); });
  std::thread t1([&] { ok[1] = drive(1, &threaded[1]); });
  std::thread t2([&] { stateless(20000, &bad); });
  std::thread t3([&] { ok[2] = drive_ctrl(0, &ctrl_threaded[0]); });
  std::thread t4([&] { ok[3] = drive_ctrl(1, &ctrl_threaded[1]); });
  t0.join();
  t1.join();
  t2.join();
  t3.join();
  t4.join();
  for (int i = 0; i < 4; ++i) {
    const std::vector<double>& a = i < 2 ? alone[i] : ctrl_alone[i - 2];
    const std::vector<double>& b = i < 2 ? threaded[i] : ctrl_threaded[i - 2];
    if (!ok[i] || a.size() != b.size() || std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) != 0) {
      std::fprintf(stderr, "%s %d: threaded run differs from the sequential one\n", i < 2 ? "handle" : "controller",
                   i % 2);
      return 1;
    }
  }
  if (bad != 0) {
    std::fprintf(stderr, "stateless calls failed %d times\n", bad);
    return 1;
  }
  std::printf("tsan_two_handles: 2 simulation handles and 2 fj_ctrl controllers x %d steps in parallel, "
              "bit-identical to sequential runs\n", kSteps);
  return 0;
}
