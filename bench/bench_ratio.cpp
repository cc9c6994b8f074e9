// flexjoint benchmarks: the library's 20 s ADSC run against the hand-written
// loop of the same algorithm (bench/minimal_loop.hpp), as paired ratios.
//
// On a shared VM the speed of the machine drifts by 10-30 % within seconds,
// so medians of separately timed benchmarks (fj_bench_micro) give ratios
// that move with the drift. Here every round times, back to back in a
// shuffled order, one 20 s run of each variant and of the hand-written loop;
// the ratio of each round is variant / loop, and the report is the median
// of the per-round ratios (and their quartiles) over many rounds.
//
//   fj_bench_ratio [--rounds N] [--json FILE]
//
// Variants (the same scenario as fj_bench_micro: paper plant and gains, ADSC
// tau = 5 ms, eta = 0, y_d = sin t, 20001 samples):
//   batch_nolog   ClosedLoop::run(nullptr, n): nothing logged, the loop's
//                 outputs (u stays inside, as in the hand-written loop);
//   batch_logged  ClosedLoop::run(log, n): every sample into a Sample array;
//   step_logged   n calls of ClosedLoop::step(&log[k]);
//   c_api         fj_sim_run with all ten output arrays (what
//                 flexjoint.simulate calls).
// The loop is checked against ClosedLoop's trajectory first (q1 to 1e-9 rad).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "bench_common.hpp"
#include "flexjoint/c/flexjoint.h"
#include "flexjoint/flexjoint.hpp"
#include "minimal_loop.hpp"

namespace {

using flexjoint::ClosedLoop;
using flexjoint::ControllerKind;
using flexjoint::Diagnostic;
using flexjoint::Sample;
using flexjoint::Status;

double now_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

double quantile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const std::size_t i = static_cast<std::size_t>(pos);
  const double f = pos - static_cast<double>(i);
  return i + 1 < v.size() ? v[i] * (1.0 - f) + v[i + 1] * f : v[i];
}

// Each variant in a function of its own (not inlined into the timing code).
// The hand-written loop is constructed in its function, as in fj_bench_micro's
// BM_MinimalRun20s: its address never escapes, so GCC keeps the loop's state
// in registers across samples (the floor the issue-12 target is set against;
// with its state in an object between samples the same loop takes about a
// third longer, bench/findings.md). Its construction is not timed; flatten:
// its step() is inlined into the loop whatever GCC's heuristics say (a
// non-inlined step() costs the loop about 30 %).
__attribute__((noinline, flatten)) double run_loop(const flexjoint::SimConfig& c, std::size_t n, double* seconds) {
  fjbench::MinimalAdscLoop m(c);  // constructed here, outside the timed part, as in BM_MinimalRun20s
  const double t0 = now_s();
  m.reset();
  double acc = 0.0;
  for (std::size_t k = 0; k < n; ++k) acc += m.step();
  *seconds = now_s() - t0;
  return acc;
}
__attribute__((noinline)) double run_batch(ClosedLoop& loop, Sample* log, std::size_t n) {
  loop.reset();
  (void)loop.run(log, n);
  return loop.plant().state()(0);
}
__attribute__((noinline)) double run_steps(ClosedLoop& loop, Sample* log, std::size_t n) {
  loop.reset();
  for (std::size_t k = 0; k < n; ++k) (void)loop.step(&log[k]);
  return log[n - 1].u;
}
__attribute__((noinline)) double run_c_api(fj_sim* sim, const fj_run_buffers* b, std::size_t n) {
  size_t valid = 0;
  (void)fj_sim_reset(sim);
  (void)fj_sim_run(sim, n, b, sizeof(*b), &valid);
  return b->u[n - 1];
}

}  // namespace

int main(int argc, char** argv) {
  int rounds = 200;
  const char* json = nullptr;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--rounds") == 0 && i + 1 < argc) {
      rounds = std::atoi(argv[++i]);
    } else if (std::strcmp(argv[i], "--json") == 0 && i + 1 < argc) {
      json = argv[++i];
    } else {
      std::fprintf(stderr, "usage: fj_bench_ratio [--rounds N] [--json FILE]\n");
      return 2;
    }
  }
  if (rounds < 3) {
    std::fprintf(stderr, "fj_bench_ratio: --rounds must be >= 3\n");
    return 2;
  }
  const std::size_t n = fjbench::kRunSamples;
  const flexjoint::SimConfig sc = fjbench::scenario(ControllerKind::adsc);
  ClosedLoop loop;
  Diagnostic diag;
  if (loop.configure(sc, &diag) != Status::ok) {
    std::fprintf(stderr, "fj_bench_ratio: %s\n", diag.message);
    return 1;
  }
  std::vector<Sample> log(n);

  // The hand-written loop must reproduce the library's trajectory.
  fjbench::MinimalAdscLoop minimal(sc);
  std::size_t done = 0;
  if (loop.run(log.data(), n, &done) != Status::ok || done != n) {
    std::fprintf(stderr, "fj_bench_ratio: the library's run stopped\n");
    return 1;
  }
  double worst = 0.0;
  for (std::size_t k = 0; k < n; ++k) {
    worst = std::fmax(worst, std::fabs(minimal.state()[0] - log[k].x(0)));
    (void)minimal.step();
  }
  if (!(worst <= 1e-9)) {
    std::fprintf(stderr, "fj_bench_ratio: the hand-written loop differs from ClosedLoop by %g rad\n", worst);
    return 1;
  }

  // The C API handle with every output array.
  fj_config cfg;
  (void)fj_config_default(&cfg, sizeof(cfg));
  cfg.controller_kind = FJ_CONTROLLER_ADSC;
  for (int i = 0; i < 3; ++i) cfg.controller_filter_time_constants[i] = sc.controller.filter_time_constants(i);
  cfg.controller_leakage = sc.controller.leakage;
  fj_sim* sim = nullptr;
  char err[256] = {0};
  if (fj_sim_create(&cfg, sizeof(cfg), &sim, err, sizeof(err)) != FJ_OK) {
    std::fprintf(stderr, "fj_bench_ratio: %s\n", err);
    return 1;
  }
  std::vector<double> t(n), x(4 * n), u(n), y_ref(n), z_hat(4 * n), z_true(4 * n), theta(4 * n), y_meas(n);
  std::vector<int32_t> status(n), flags(n);
  fj_run_buffers b{};
  b.t = t.data(), b.t_len = n, b.x = x.data(), b.x_len = 4 * n, b.u = u.data(), b.u_len = n;
  b.y_ref = y_ref.data(), b.y_ref_len = n, b.z_hat = z_hat.data(), b.z_hat_len = 4 * n;
  b.z_hat_true_params = z_true.data(), b.z_hat_true_params_len = 4 * n, b.theta_hat = theta.data();
  b.theta_hat_len = 4 * n, b.status = status.data(), b.status_len = n, b.y_meas = y_meas.data();
  b.y_meas_len = n, b.flags = flags.data(), b.flags_len = n;

  const char* names[] = {"loop", "batch_nolog", "batch_logged", "step_logged", "c_api"};
  constexpr int kVariants = 5;
  volatile double sink = 0.0;
  auto run_variant = [&](int v) {
    if (v == 0) {
      double secs = 0.0;
      sink = sink + run_loop(sc, n, &secs);
      return secs;
    }
    const double t0 = now_s();
    switch (v) {
      case 1: sink = sink + run_batch(loop, nullptr, n); break;
      case 2: sink = sink + run_batch(loop, log.data(), n); break;
      case 3: sink = sink + run_steps(loop, log.data(), n); break;
      default: sink = sink + run_c_api(sim, &b, n); break;
    }
    return now_s() - t0;
  };
  for (int v = 0; v < kVariants; ++v) (void)run_variant(v);  // warm-up (page faults, caches)

  std::mt19937 shuffle_rng(12345);
  std::vector<std::vector<double>> secs(kVariants), ratio(kVariants);
  int order[kVariants] = {0, 1, 2, 3, 4};
  for (int r = 0; r < rounds; ++r) {
    std::shuffle(order, order + kVariants, shuffle_rng);
    double s[kVariants];
    for (int i = 0; i < kVariants; ++i) s[order[i]] = run_variant(order[i]);
    for (int v = 0; v < kVariants; ++v) {
      secs[v].push_back(s[v]);
      ratio[v].push_back(s[v] / s[0]);
    }
  }
  (void)fj_sim_destroy(sim);

  std::printf("%-14s %14s %10s %10s %10s\n", "variant", "median ns/smp", "ratio p50", "p25", "p75");
  for (int v = 0; v < kVariants; ++v)
    std::printf("%-14s %14.1f %10.3f %10.3f %10.3f\n", names[v], quantile(secs[v], 0.5) / n * 1e9,
                quantile(ratio[v], 0.5), quantile(ratio[v], 0.25), quantile(ratio[v], 0.75));
  if (json != nullptr) {
    FILE* f = std::fopen(json, "w");
    if (f == nullptr) {
      std::fprintf(stderr, "fj_bench_ratio: cannot write %s\n", json);
      return 1;
    }
    std::fprintf(f, "{\"rounds\": %d, \"samples\": %zu, \"loop_check_max_abs_q1_diff\": %.3g, \"variants\": {",
                 rounds, n, worst);
    for (int v = 0; v < kVariants; ++v)
      std::fprintf(f, "%s\"%s\": {\"median_ns_per_sample\": %.2f, \"ratio_median\": %.4f, \"ratio_p25\": %.4f, "
                   "\"ratio_p75\": %.4f}",
                   v ? ", " : "", names[v], quantile(secs[v], 0.5) / n * 1e9, quantile(ratio[v], 0.5),
                   quantile(ratio[v], 0.25), quantile(ratio[v], 0.75));
    std::fprintf(f, "}}\n");
    std::fclose(f);
  }
  return 0;
}
