// ThreadSanitizer test of the threading contract (flexjoint.h, "Thread safety"), exactly as
// promised there:
//  1. distinct handles are independent: two simulation handles, two fj_ctrl controllers in caller
//     memory and two heap fj_ctrl (fj_ctrl_create) run in six threads; each thread creates /
//     initializes, configures, steps (single steps and batch runs), changes parameters, resets, reads
//     its handle's last error and destroys its own handle, with different configurations;
//  2. the calls without a handle (fj_status_string, fj_status_name, fj_version, fj_abi_version,
//     fj_config_default, fj_ctrl_size, fj_canonical_params, fj_x_to_z,
//     fj_z_to_x) run concurrently in a seventh;
//  3. a handle may move between threads when a hand-over orders the calls: one fj_sim and one fj_ctrl
//     are stepped alternately by two threads that pass them through a mutex (no overlap).
// Each sequence's samples must be bit-identical to the same sequence run alone beforehand.
// Built with clang++ -fsanitize=thread by scripts/ci/harden.sh; exit 0 = pass.
// `tsan_two_handles --overlap` does what the contract forbids (two threads step ONE handle at once):
// ThreadSanitizer must report a data race there (CI expects that run to fail), so a pass above is a
// finding of the sanitizer, not of a build that cannot see races.
#include <cmath>
#include <condition_variable>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <mutex>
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

fj_config ctrl_config_for(int which) {
  fj_config c;
  fj_config_default(&c, sizeof c);
  c.controller_filter_time_constants[0] = c.controller_filter_time_constants[1] =
      c.controller_filter_time_constants[2] = 0.005;
  if (which % 2 == 1) c.controller_kind = FJ_CONTROLLER_DSC;
  return c;
}

bool ctrl_steps(fj_ctrl* ctrl, int k0, int k1, std::vector<double>* out) {
  fj_ctrl_input in;
  fj_ctrl_output o;
  for (int k = k0; k < k1; ++k) {
    const double t = 1e-3 * k;
    in.y = 0.5 * std::cos(t);
    for (int i = 0; i < 4; ++i) in.x[i] = 0.5 * std::cos(t + i);
    for (int m = 0; m < 5; ++m) in.y_ref[m] = std::sin(t + m * 1.5707963267948966);
    if (fj_ctrl_step(ctrl, &in, sizeof in, &o, sizeof o) < 0) return false;
    out->push_back(o.u);
  }
  return true;
}

// The controller alone (fj_ctrl_*), stepped with a synthetic reading: which 0, 1 placed in caller
// memory (fj_ctrl_init), which 2, 3 on the heap (fj_ctrl_create); a rejected configure and its message
// on the way (the handle's own last-error string).
bool drive_ctrl(int which, std::vector<double>* out) {
  fj_config c = ctrl_config_for(which);
  alignas(FJ_CTRL_STORAGE_ALIGN) static thread_local unsigned char mem[FJ_CTRL_STORAGE_BYTES];
  fj_ctrl* ctrl = nullptr;
  char err[256];
  const int32_t st = which < 2 ? fj_ctrl_init(mem, sizeof mem, &c, sizeof c, &ctrl, err, sizeof err)
                               : fj_ctrl_create(&c, sizeof c, &ctrl, err, sizeof err);
  if (st != FJ_OK) return false;
  out->clear();
  if (!ctrl_steps(ctrl, 0, kSteps / 2, out)) return false;
  fj_config bad = c;
  bad.simulation_dt = -1.0;
  if (fj_ctrl_configure(ctrl, &bad, sizeof bad) == FJ_OK || std::strlen(fj_ctrl_last_error(ctrl)) == 0) return false;
  if (!ctrl_steps(ctrl, kSteps / 2, kSteps, out)) return false;
  if (fj_ctrl_reset(ctrl) != FJ_OK || !ctrl_steps(ctrl, 0, 10, out)) return false;
  fj_ctrl_destroy(ctrl);
  return true;
}

// 3. Hand-over: one fj_sim and one fj_ctrl, created by the main thread, stepped in turns by two
// threads; a mutex and a turn counter order every call (no two calls on a handle overlap).
bool hand_over(std::vector<double>* out, bool threaded) {
  fj_config sc = config_for(0);
  fj_sim* sim = nullptr;
  fj_config cc = ctrl_config_for(0);
  fj_ctrl* ctrl = nullptr;
  if (fj_sim_create(&sc, sizeof sc, &sim, nullptr, 0) != FJ_OK) return false;
  if (fj_ctrl_create(&cc, sizeof cc, &ctrl, nullptr, 0) != FJ_OK) return false;
  out->clear();
  constexpr int kTurns = 40, kPerTurn = 250;
  std::mutex mu;
  std::condition_variable cv;
  int turn = 0;
  bool ok = true;
  auto one_turn = [&] {
    fj_sample s;
    for (int k = 0; k < kPerTurn && ok; ++k) {
      ok = fj_sim_step(sim, &s, sizeof s) == FJ_OK;
      out->push_back(s.u);
    }
    ok = ok && ctrl_steps(ctrl, turn * kPerTurn, (turn + 1) * kPerTurn, out);
    ++turn;
  };
  auto work = [&](int parity) {
    for (;;) {
      std::unique_lock<std::mutex> lock(mu);
      cv.wait(lock, [&] { return turn >= kTurns || turn % 2 == parity; });
      if (turn >= kTurns) return;
      one_turn();
      cv.notify_all();
    }
  };
  if (threaded) {
    std::thread a(work, 0), b(work, 1);
    a.join();
    b.join();
  } else {
    while (turn < kTurns) one_turn();
  }
  fj_sim_destroy(sim);
  fj_ctrl_destroy(ctrl);
  return ok;
}

void stateless(int rounds, int* bad) {
  const double p[4] = {1.0, 1.0, 40.0, 5.0};
  const double x[4] = {0.1, 0.2, 0.3, 0.4};
  double z[4], back[4], a[4];
  for (int i = 0; i < rounds; ++i) {
    fj_config c;
    fj_config cc;
    size_t bytes = 0, align = 0;
    if (fj_config_default(&c, sizeof c) != FJ_OK || fj_x_to_z(p, 4, x, 4, z, 4) != FJ_OK) ++*bad;
    if (fj_z_to_x(p, 4, z, 4, back, 4) != FJ_OK || fj_canonical_params(p, 4, a, 4) != FJ_OK) ++*bad;
    if (fj_config_default(&cc, sizeof cc) != FJ_OK || fj_ctrl_size(&bytes, &align) != FJ_OK || bytes == 0) ++*bad;
    if (std::strlen(fj_status_string(FJ_ERR_NOT_HURWITZ)) == 0 || std::strlen(fj_version()) == 0) ++*bad;
    if (std::strlen(fj_status_name(FJ_ERR_BAD_LENGTH)) == 0 || fj_abi_version() != FJ_ABI_VERSION) ++*bad;
  }
}

}  // namespace

// Forbidden by the contract: overlapping calls on one handle.
int overlap() {
  fj_config c = config_for(0);
  fj_sim* sim = nullptr;
  if (fj_sim_create(&c, sizeof c, &sim, nullptr, 0) != FJ_OK) return 1;
  auto run = [sim] {
    fj_sample s;
    for (int k = 0; k < 2000; ++k) fj_sim_step(sim, &s, sizeof s);
  };
  std::thread a(run), b(run);
  a.join();
  b.join();
  fj_sim_destroy(sim);
  std::printf("tsan_two_handles --overlap: no race reported (is this a ThreadSanitizer build?)\n");
  return 0;
}

int main(int argc, char** argv) {
  if (argc > 1 && std::strcmp(argv[1], "--overlap") == 0) return overlap();
  std::vector<double> alone[2], threaded[2];
  for (int i = 0; i < 2; ++i) {
    if (!drive(i, &alone[i])) {
      std::fprintf(stderr, "sequential run %d failed\n", i);
      return 1;
    }
  }
  std::vector<double> ctrl_alone[4], ctrl_threaded[4], moved_alone, moved_threaded;
  for (int i = 0; i < 4; ++i) {
    if (!drive_ctrl(i, &ctrl_alone[i])) {
      std::fprintf(stderr, "sequential controller %d failed\n", i);
      return 1;
    }
  }
  if (!hand_over(&moved_alone, false)) {
    std::fprintf(stderr, "sequential hand-over failed\n");
    return 1;
  }
  bool ok[7] = {false, false, false, false, false, false, false};
  int bad = 0;
  {
    std::vector<std::thread> threads;
    threads.emplace_back([&] { ok[0] = drive(0, &threaded[0]); });
    threads.emplace_back([&] { ok[1] = drive(1, &threaded[1]); });
    threads.emplace_back([&] { stateless(20000, &bad); });
    for (int i = 0; i < 4; ++i) threads.emplace_back([&, i] { ok[2 + i] = drive_ctrl(i, &ctrl_threaded[i]); });
    threads.emplace_back([&] { ok[6] = hand_over(&moved_threaded, true); });
    for (std::thread& t : threads) t.join();
  }
  for (int i = 0; i < 7; ++i) {
    const std::vector<double>& a = i < 2 ? alone[i] : i < 6 ? ctrl_alone[i - 2] : moved_alone;
    const std::vector<double>& b = i < 2 ? threaded[i] : i < 6 ? ctrl_threaded[i - 2] : moved_threaded;
    if (!ok[i] || a.size() != b.size() || std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) != 0) {
      std::fprintf(stderr, "%s %d: threaded run differs from the sequential one\n",
                   i < 2 ? "simulation" : i < 6 ? "controller" : "hand-over", i < 2 ? i : i - 2);
      return 1;
    }
  }
  if (bad != 0) {
    std::fprintf(stderr, "stateless calls failed %d times\n", bad);
    return 1;
  }
  std::printf("tsan_two_handles: 2 simulation handles, 2 placed and 2 heap fj_ctrl x %d steps in parallel with "
              "the handle-free calls, and 1 fj_sim + 1 fj_ctrl handed over between 2 threads: bit-identical to "
              "sequential runs\n", kSteps);
  return 0;
}
