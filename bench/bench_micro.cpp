// flexjoint microbenchmarks (Google Benchmark): one controller step, the plant
// RK4 step, one closed-loop sample, a 20 s run at 1 kHz. Every benchmark is
// one step per iteration (so real_time is ns per step) except the 20 s runs,
// whose counter per_step is seconds per sample. Inputs are replayed from a
// recorded closed-loop run of the same scenario, so the controllers see the
// signals (and compute the torques) they do in the loop; the replay wraps
// after 20 s with a reset, which is amortized over 20001 steps.
//
//   fj_bench_micro [--benchmark_filter=REGEX] [--benchmark_repetitions=N] ...
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstddef>
#include <vector>

#include "bench_common.hpp"
#include "hardware_config.hpp"
#include "fj_bench_build_info.hpp"
#include "minimal_loop.hpp"
#include "flexjoint/c/flexjoint.h"
#include "flexjoint/flexjoint.hpp"

namespace {

using fjbench::kRunSamples;
using fjbench::Trajectory;
using flexjoint::ClosedLoop;
using flexjoint::ControllerKind;
using flexjoint::Diagnostic;
using flexjoint::Sample;
using flexjoint::SimConfig;
using flexjoint::Status;
using flexjoint::Vec4;

const Trajectory& trajectory(ControllerKind kind) {
  static const Trajectory tr[4] = {fjbench::record(ControllerKind::open_loop),
                                   fjbench::record(ControllerKind::backstepping),
                                   fjbench::record(ControllerKind::dsc), fjbench::record(ControllerKind::adsc)};
  return tr[static_cast<int>(kind)];
}

void set_steps(benchmark::State& state, double steps_per_iteration) {
  state.counters["steps"] = steps_per_iteration;
  state.counters["per_step"] = benchmark::Counter(
      steps_per_iteration, benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations() * static_cast<int64_t>(steps_per_iteration)));
}

// ---- controllers alone -------------------------------------------------------
// ADSC: K-filters + adaptation + the three surfaces, from y = q1 and y_d, y_d'.
void BM_AdscStep(benchmark::State& state) {
  const Trajectory& tr = trajectory(ControllerKind::adsc);
  const SimConfig cfg = fjbench::scenario(ControllerKind::adsc);
  flexjoint::Adsc adsc;
  Diagnostic diag;
  if (adsc.configure(cfg.controller, cfg.dt, &diag) != Status::ok) state.SkipWithError(diag.message);
  adsc.reset();
  std::size_t k = 0;
  double u = 0.0;
  for (auto _ : state) {
    if (k == tr.size()) {
      adsc.reset();
      k = 0;
    }
    const Status s = adsc.step(tr.x[k](0), tr.yd[0][k], tr.yd[1][k], &u);
    benchmark::DoNotOptimize(s);
    benchmark::DoNotOptimize(u);
    ++k;
  }
  set_steps(state, 1.0);
}
BENCHMARK(BM_AdscStep)->UseRealTime();

// Adaptive output feedback (aof.hpp): observer, regression filters, least
// squares, feedforward, from y = q1 and y_d..y_d''''. Scenario: the shipped
// hardware configuration (cpp/tests/hardware_config.hpp, checked against
// hardware.toml: noise, quantization, +-35 % box, 20 N m, the identified and
// rejecting gains, theta_hat(0) 0.5x), inputs replayed from a recorded closed-loop run.
// Arg 0: the whole 20 s run; arg 1: the identification window only (the first
// 3 s, where the least squares runs on 8 unknowns); arg 2: the whole run under the
// disturbance 0.5 sin 3t, where the activity scheduling interpolates the observer
// and the feedback gains (aof.hpp 8.) from ~4 s on.
void BM_AofStep(benchmark::State& state) {
  SimConfig cfg = flexjoint_test::hardware_config(0.5);
  const bool disturbed = state.range(0) == 2;
  if (disturbed) {
    cfg.disturbance.kind = flexjoint::DisturbanceKind::sine;
    cfg.disturbance.amplitude = 0.5;
    cfg.disturbance.frequency = 3.0;
  }
  static std::vector<double> recorded_y[2], recorded_yd[2];  // recorded once per case
  std::vector<double>& y = recorded_y[disturbed ? 1 : 0];
  std::vector<double>& yd = recorded_yd[disturbed ? 1 : 0];
  if (y.empty()) {
    ClosedLoop loop;
    Diagnostic d;
    if (loop.configure(cfg, &d) != Status::ok) state.SkipWithError(d.message);
    Sample smp;
    for (std::size_t k = 0; k < kRunSamples && loop.step(&smp) == Status::ok; ++k) {
      y.push_back(smp.y_meas);
      double r[5];
      cfg.reference.derivatives(smp.t, 4, r);
      yd.insert(yd.end(), r, r + 5);
    }
  }
  flexjoint::Aof aof;
  Diagnostic diag;
  if (aof.configure(cfg.controller, cfg.dt, &diag) != Status::ok) state.SkipWithError(diag.message);
  aof.reset();
  const std::size_t n = state.range(0) == 1 ? std::min<std::size_t>(y.size(), 3000) : y.size();
  std::size_t k = 0;
  double u = 0.0;
  for (auto _ : state) {
    if (k == n) {
      aof.reset();
      k = 0;
    }
    const Status s = aof.step(y[k], &yd[5 * k], &u);
    benchmark::DoNotOptimize(s);
    benchmark::DoNotOptimize(u);
    ++k;
  }
  set_steps(state, 1.0);
}

// lqg (known-model baseline) on the issue-4 scenario (quantized noisy q1, |u| <= 20 N m):
// Kalman predict/correct with the mid-sample gravity term, flat feedforward, feedback and the
// saturation supervisor, from the recorded readings y_k and y_d^(m)(t_k).
struct LqgReplay {
  flexjoint::SimConfig cfg;
  std::vector<double> y;
  std::vector<double> yd[5];
};

const LqgReplay& lqg_replay() {
  static const LqgReplay r = [] {
    LqgReplay out;
    out.cfg.controller.kind = ControllerKind::lqg;
    out.cfg.controller.torque_limit = 20.0;
    out.cfg.measurement.encoder_counts_per_rev = 65536;
    out.cfg.measurement.noise_std = 1e-4;
    ClosedLoop loop;
    Diagnostic diag;
    (void)loop.configure(out.cfg, &diag);
    Sample s;
    for (std::size_t k = 0; k < kRunSamples; ++k) {
      if (loop.step(&s) != Status::ok) break;
      double d[5];
      out.cfg.reference.derivatives(s.t, 4, d);
      out.y.push_back(s.y_meas);
      for (int m = 0; m < 5; ++m) out.yd[m].push_back(d[m]);
    }
    return out;
  }();
  return r;
}

void BM_LqgStep(benchmark::State& state) {
  const LqgReplay& r = lqg_replay();
  flexjoint::Lqg lqg;
  Diagnostic diag;
  if (lqg.configure(r.cfg.controller, r.cfg.plant, r.cfg.dt, &diag) != Status::ok) state.SkipWithError(diag.message);
  std::size_t k = 0;
  double u = 0.0;
  for (auto _ : state) {
    if (k == r.y.size()) {
      lqg.reset();
      k = 0;
    }
    const double yd[5] = {r.yd[0][k], r.yd[1][k], r.yd[2][k], r.yd[3][k], r.yd[4][k]};
    const Status s = lqg.step(r.y[k], yd, &u);  // mid-sample reference from the Taylor series, as in the loop
    benchmark::DoNotOptimize(s);
    benchmark::DoNotOptimize(u);
    ++k;
  }
  set_steps(state, 1.0);
}
BENCHMARK(BM_AofStep)->Arg(0)->Arg(1)->Arg(2)->UseRealTime();
BENCHMARK(BM_LqgStep)->UseRealTime();

// The K-filter update alone (part of the ADSC step).
void BM_KFiltersUpdate(benchmark::State& state) {
  const Trajectory& tr = trajectory(ControllerKind::adsc);
  const SimConfig cfg = fjbench::scenario(ControllerKind::adsc);
  flexjoint::KFilters kf;
  Diagnostic diag;
  if (kf.configure(cfg.controller.observer, cfg.dt, &diag) != Status::ok) state.SkipWithError(diag.message);
  kf.reset(tr.x[0](0));
  std::size_t k = 1;
  for (auto _ : state) {
    if (k == tr.size()) {
      kf.reset(tr.x[0](0));
      k = 1;
    }
    kf.update(tr.x[k](0), tr.u[k - 1]);
    benchmark::DoNotOptimize(kf.states().data());
    benchmark::ClobberMemory();
    ++k;
  }
  set_steps(state, 1.0);
}
BENCHMARK(BM_KFiltersUpdate)->UseRealTime();

// DSC baseline: full state, three filters.
void BM_DscStep(benchmark::State& state) {
  const Trajectory& tr = trajectory(ControllerKind::dsc);
  const SimConfig cfg = fjbench::scenario(ControllerKind::dsc);
  flexjoint::Dsc dsc;
  Diagnostic diag;
  if (dsc.configure(cfg.controller, cfg.plant, cfg.dt, &diag) != Status::ok) state.SkipWithError(diag.message);
  dsc.reset();
  std::size_t k = 0;
  double u = 0.0;
  for (auto _ : state) {
    if (k == tr.size()) {
      dsc.reset();
      k = 0;
    }
    const double yd[2] = {tr.yd[0][k], tr.yd[1][k]};
    const Status s = dsc.step(tr.x[k], yd, &u);
    benchmark::DoNotOptimize(s);
    benchmark::DoNotOptimize(u);
    ++k;
  }
  set_steps(state, 1.0);
}
BENCHMARK(BM_DscStep)->UseRealTime();

// Backstepping baseline: full state, analytic alpha_i' (y_d up to 4th derivative).
void BM_BacksteppingStep(benchmark::State& state) {
  const Trajectory& tr = trajectory(ControllerKind::backstepping);
  const SimConfig cfg = fjbench::scenario(ControllerKind::backstepping);
  flexjoint::Backstepping bs;
  Diagnostic diag;
  if (bs.configure(cfg.controller, cfg.plant, &diag) != Status::ok) state.SkipWithError(diag.message);
  std::size_t k = 0;
  double u = 0.0;
  for (auto _ : state) {
    if (k == tr.size()) k = 0;
    const double yd[5] = {tr.yd[0][k], tr.yd[1][k], tr.yd[2][k], tr.yd[3][k], tr.yd[4][k]};
    const Status s = bs.step(tr.x[k], yd, &u);
    benchmark::DoNotOptimize(s);
    benchmark::DoNotOptimize(u);
    ++k;
  }
  set_steps(state, 1.0);
}
BENCHMARK(BM_BacksteppingStep)->UseRealTime();

// ---- plant, reference, libm floor ------------------------------------------------
// One RK4 step of the plant (4 stages, u held), replaying the ADSC run's torques.
void BM_PlantRk4Step(benchmark::State& state) {
  const Trajectory& tr = trajectory(ControllerKind::adsc);
  const SimConfig cfg = fjbench::scenario(ControllerKind::adsc);
  flexjoint::Plant plant;
  Diagnostic diag;
  if (plant.configure(cfg.plant, cfg.disturbance, cfg.plant_substeps, &diag) != Status::ok)
    state.SkipWithError(diag.message);
  plant.reset(cfg.x0);
  std::size_t k = 0;
  for (auto _ : state) {
    if (k == tr.size()) {
      plant.reset(cfg.x0);
      k = 0;
    }
    plant.step(tr.t[k], tr.u[k], cfg.dt);
    benchmark::DoNotOptimize(plant.state().data());
    benchmark::ClobberMemory();
    ++k;
  }
  set_steps(state, 1.0);
}
BENCHMARK(BM_PlantRk4Step)->UseRealTime();

// y_d, y_d' at t_k (one sine term: one sin, one cos).
void BM_ReferenceDerivatives(benchmark::State& state) {
  const SimConfig cfg = fjbench::scenario(ControllerKind::adsc);
  std::size_t k = 0;
  double yd[5];
  for (auto _ : state) {
    if (k == kRunSamples) k = 0;
    cfg.reference.derivatives(static_cast<double>(k) * cfg.dt, 1, yd);
    benchmark::DoNotOptimize(yd[0]);
    benchmark::DoNotOptimize(yd[1]);
    ++k;
  }
  set_steps(state, 1.0);
}
BENCHMARK(BM_ReferenceDerivatives)->UseRealTime();

// The floor: the libm calls one ADSC closed-loop sample makes, on the run's
// arguments: sin t and cos t (reference), sin y (K-filters; q2 stands in for
// it so that the compiler cannot share it with the first RK4 stage), and sin
// at the four RK4 stages: 7 calls.
void BM_LibmFloor(benchmark::State& state) {
  const Trajectory& tr = trajectory(ControllerKind::adsc);
  std::size_t k = 0;
  for (auto _ : state) {
    if (k == tr.size()) k = 0;
    const double t = tr.t[k], y = tr.x[k](0), q2 = tr.x[k](2), w = 1e-4 * tr.x[k](1);
    double acc = std::sin(t) + std::cos(t);
    acc += std::sin(q2);
    acc += std::sin(y) + std::sin(y + w) + std::sin(y + 1.0001 * w) + std::sin(y + 2.0 * w);
    benchmark::DoNotOptimize(acc);
    ++k;
  }
  set_steps(state, 1.0);
}
BENCHMARK(BM_LibmFloor)->UseRealTime();

// ---- closed loop ---------------------------------------------------------------------
// One sample of ClosedLoop::step (plant changes, divergence check, reference,
// controller, logged Sample, RK4). Reset after 20 s.
void BM_ClosedLoopSample(benchmark::State& state, ControllerKind kind, bool log) {
  ClosedLoop loop;
  Diagnostic diag;
  if (loop.configure(fjbench::scenario(kind), &diag) != Status::ok) state.SkipWithError(diag.message);
  Sample s;
  Sample* out = log ? &s : nullptr;
  std::size_t k = 0;
  for (auto _ : state) {
    if (k == kRunSamples) {
      loop.reset();
      k = 0;
    }
    const Status st = loop.step(out);
    benchmark::DoNotOptimize(st);
    benchmark::DoNotOptimize(s);
    ++k;
  }
  set_steps(state, 1.0);
}
BENCHMARK_CAPTURE(BM_ClosedLoopSample, adsc, ControllerKind::adsc, true)->UseRealTime();
BENCHMARK_CAPTURE(BM_ClosedLoopSample, adsc_nolog, ControllerKind::adsc, false)->UseRealTime();
BENCHMARK_CAPTURE(BM_ClosedLoopSample, dsc, ControllerKind::dsc, true)->UseRealTime();
BENCHMARK_CAPTURE(BM_ClosedLoopSample, backstepping, ControllerKind::backstepping, true)->UseRealTime();
BENCHMARK_CAPTURE(BM_ClosedLoopSample, open_loop, ControllerKind::open_loop, true)->UseRealTime();

// A whole 20 s run at 1 kHz (20001 samples) from reset, every sample logged
// into preallocated arrays, through the C++ API.
void BM_Run20s(benchmark::State& state, ControllerKind kind) {
  ClosedLoop loop;
  Diagnostic diag;
  if (loop.configure(fjbench::scenario(kind), &diag) != Status::ok) state.SkipWithError(diag.message);
  std::vector<Sample> log(kRunSamples);
  for (auto _ : state) {
    loop.reset();
    for (std::size_t k = 0; k < kRunSamples; ++k) {
      if (loop.step(&log[k]) != Status::ok) {
        state.SkipWithError("the run stopped");
        break;
      }
    }
    benchmark::DoNotOptimize(log.data());
    benchmark::ClobberMemory();
  }
  set_steps(state, static_cast<double>(kRunSamples));
}
BENCHMARK_CAPTURE(BM_Run20s, adsc, ControllerKind::adsc)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Run20s, dsc, ControllerKind::dsc)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Run20s, backstepping, ControllerKind::backstepping)
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

// The same 20 s run through the batch call ClosedLoop::run (every stage
// inlined into one loop): logged into a Sample array, and with nothing logged
// (the hand-written loop's outputs: u only, kept inside the loop).
void BM_Run20sBatch(benchmark::State& state, ControllerKind kind, bool logged) {
  ClosedLoop loop;
  Diagnostic diag;
  if (loop.configure(fjbench::scenario(kind), &diag) != Status::ok) state.SkipWithError(diag.message);
  std::vector<Sample> log(kRunSamples);
  for (auto _ : state) {
    loop.reset();
    std::size_t done = 0;
    if (loop.run(logged ? log.data() : nullptr, kRunSamples, &done) != Status::ok || done != kRunSamples) {
      state.SkipWithError("the run stopped");
      break;
    }
    benchmark::DoNotOptimize(log.data());
    benchmark::ClobberMemory();
  }
  set_steps(state, static_cast<double>(kRunSamples));
}
BENCHMARK_CAPTURE(BM_Run20sBatch, adsc, ControllerKind::adsc, true)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Run20sBatch, adsc_nolog, ControllerKind::adsc, false)
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

// The same 20 s run through the C API's batch call with every output array,
// i.e. what flexjoint.simulate does below Python.
void BM_Run20sCApi(benchmark::State& state, ControllerKind kind) {
  const SimConfig sc = fjbench::scenario(kind);
  fj_config cfg;
  (void)fj_config_default(&cfg, sizeof(cfg));
  cfg.controller_kind = static_cast<int32_t>(kind);
  for (int i = 0; i < 3; ++i) cfg.controller_filter_time_constants[i] = sc.controller.filter_time_constants(i);
  cfg.controller_leakage = sc.controller.leakage;
  fj_sim* sim = nullptr;
  char err[256] = {0};
  if (fj_sim_create(&cfg, sizeof(cfg), &sim, err, sizeof(err)) != FJ_OK) {
    state.SkipWithError(err);
    return;
  }
  const std::size_t n = kRunSamples;
  std::vector<double> t(n), x(4 * n), u(n), y_ref(n), z_hat(4 * n), z_true(4 * n), theta(4 * n);
  std::vector<int32_t> status(n);
  fj_run_buffers b{};
  b.t = t.data();
  b.t_len = n;
  b.x = x.data();
  b.x_len = 4 * n;
  b.u = u.data();
  b.u_len = n;
  b.y_ref = y_ref.data();
  b.y_ref_len = n;
  b.z_hat = z_hat.data();
  b.z_hat_len = 4 * n;
  b.z_hat_true_params = z_true.data();
  b.z_hat_true_params_len = 4 * n;
  b.theta_hat = theta.data();
  b.theta_hat_len = 4 * n;
  b.status = status.data();
  b.status_len = n;
#if FJ_ABI_VERSION >= 2
  std::vector<double> y_meas(n);
  std::vector<int32_t> flags(n);
  b.y_meas = y_meas.data();
  b.y_meas_len = n;
  b.flags = flags.data();
  b.flags_len = n;
#endif
  for (auto _ : state) {
    (void)fj_sim_reset(sim);
    std::size_t n_valid = 0;
    if (fj_sim_run(sim, n, &b, sizeof(b), &n_valid) != FJ_OK) state.SkipWithError(fj_sim_last_error(sim));
    benchmark::DoNotOptimize(n_valid);
    benchmark::ClobberMemory();
  }
  fj_sim_destroy(sim);
  set_steps(state, static_cast<double>(n));
}
BENCHMARK_CAPTURE(BM_Run20sCApi, adsc, ControllerKind::adsc)->UseRealTime()->Unit(benchmark::kMillisecond);

// ---- the floor: the same ADSC loop written by hand (minimal_loop.hpp) ------------
// Checked once against ClosedLoop's recorded trajectory (q1 to 1e-9 rad over 20 s).
bool minimal_loop_matches() {
  static const bool ok = [] {
    const Trajectory& tr = trajectory(ControllerKind::adsc);
    fjbench::MinimalAdscLoop m(fjbench::scenario(ControllerKind::adsc));
    double worst = 0.0;
    for (std::size_t k = 0; k < tr.size(); ++k) {
      worst = std::fmax(worst, std::fabs(m.state()[0] - tr.x[k](0)));
      (void)m.step();
    }
    return tr.size() == kRunSamples && worst <= 1e-9;
  }();
  return ok;
}

void BM_MinimalLoopSample(benchmark::State& state) {
  if (!minimal_loop_matches()) state.SkipWithError("the hand-written loop does not reproduce ClosedLoop");
  fjbench::MinimalAdscLoop m(fjbench::scenario(ControllerKind::adsc));
  std::size_t k = 0;
  for (auto _ : state) {
    if (k == kRunSamples) {
      m.reset();
      k = 0;
    }
    const double u = m.step();
    benchmark::DoNotOptimize(u);
    ++k;
  }
  set_steps(state, 1.0);
}
BENCHMARK(BM_MinimalLoopSample)->UseRealTime();

void BM_MinimalRun20s(benchmark::State& state) {
  if (!minimal_loop_matches()) state.SkipWithError("the hand-written loop does not reproduce ClosedLoop");
  fjbench::MinimalAdscLoop m(fjbench::scenario(ControllerKind::adsc));
  for (auto _ : state) {
    m.reset();
    double acc = 0.0;
    for (std::size_t k = 0; k < kRunSamples; ++k) acc += m.step();
    benchmark::DoNotOptimize(acc);
  }
  set_steps(state, static_cast<double>(kRunSamples));
}
BENCHMARK(BM_MinimalRun20s)->UseRealTime()->Unit(benchmark::kMillisecond);

}  // namespace

int main(int argc, char** argv) {
  benchmark::AddCustomContext("fj_compiler", FJ_BENCH_COMPILER);
  benchmark::AddCustomContext("fj_build_type", FJ_BENCH_BUILD_TYPE);
  benchmark::AddCustomContext("fj_cxx_flags", FJ_BENCH_CXX_FLAGS);
  benchmark::AddCustomContext("fj_scenario",
                              "paper plant and gains, y_d = sin t, dt = 1 ms; ADSC tau = 5 ms, eta = 0; "
                              "DSC tau = 20 ms");
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
