// One side ("before" or "after") of the paired before/after comparison
// (before_after.sh). Compiled twice: once against the headers of an older
// revision with -Dflexjoint=flexjoint_before -Dfjbench=fjbench_before
// -DFJ_SIDE=before, once against the working tree's with -DFJ_SIDE=after, so
// that one program holds both versions of the core and can time them
// alternately (the machine's background load then hits both alike).
#include <cstring>
#include <memory>

#include "bench_common.hpp"
#include "side.hpp"

#ifndef FJ_SIDE
#error "define FJ_SIDE (before or after)"
#endif
#define FJ_BA_CAT2(a, b) a##b
#define FJ_BA_CAT(a, b) FJ_BA_CAT2(a, b)
#define FJ_BA_FN(name) FJ_BA_CAT(FJ_BA_CAT(fj_ba_, FJ_SIDE), FJ_BA_CAT(_, name))

namespace {

using flexjoint::ControllerKind;

struct Work {
  virtual ~Work() = default;
  virtual double run(long n) = 0;  // n steps; returns a checksum of what they computed
};

// ClosedLoop::step with the sample logged, reset after 20 s.
struct LoopWork : Work {
  explicit LoopWork(ControllerKind kind) {
    flexjoint::Diagnostic d;
    (void)loop.configure(fjbench::scenario(kind), &d);
  }
  double run(long n) override {
    double acc = 0.0;
    for (long i = 0; i < n; ++i) {
      if (k == static_cast<long>(fjbench::kRunSamples)) {
        loop.reset();
        k = 0;
      }
      (void)loop.step(&s);
      acc += s.u;
      ++k;
    }
    return acc;
  }
  flexjoint::ClosedLoop loop;
  flexjoint::Sample s;
  long k = 0;
};

// Adsc::step replaying the recorded loop's inputs.
struct AdscWork : Work {
  AdscWork() : tr(fjbench::record(ControllerKind::adsc)) {
    const flexjoint::SimConfig c = fjbench::scenario(ControllerKind::adsc);
    flexjoint::Diagnostic d;
    (void)adsc.configure(c.controller, c.dt, &d);
    adsc.reset();
  }
  double run(long n) override {
    double acc = 0.0, u = 0.0;
    for (long i = 0; i < n; ++i) {
      if (k == tr.size()) {
        adsc.reset();
        k = 0;
      }
      (void)adsc.step(tr.x[k](0), tr.yd[0][k], tr.yd[1][k], &u);
      acc += u;
      ++k;
    }
    return acc;
  }
  fjbench::Trajectory tr;
  flexjoint::Adsc adsc;
  std::size_t k = 0;
};

// Plant::step replaying the recorded torques.
struct PlantWork : Work {
  PlantWork() : tr(fjbench::record(ControllerKind::adsc)), cfg(fjbench::scenario(ControllerKind::adsc)) {
    flexjoint::Diagnostic d;
    (void)plant.configure(cfg.plant, cfg.disturbance, cfg.plant_substeps, &d);
    plant.reset(cfg.x0);
  }
  double run(long n) override {
    double acc = 0.0;
    for (long i = 0; i < n; ++i) {
      if (k == tr.size()) {
        plant.reset(cfg.x0);
        k = 0;
      }
      plant.step(tr.t[k], tr.u[k], cfg.dt);
      acc += plant.state()(0);
      ++k;
    }
    return acc;
  }
  fjbench::Trajectory tr;
  flexjoint::SimConfig cfg;
  flexjoint::Plant plant;
  std::size_t k = 0;
};

}  // namespace

void* FJ_BA_FN(make)(const char* what) {
  std::unique_ptr<Work> w;
  if (std::strcmp(what, "adsc_step") == 0) {
    w.reset(new AdscWork());
  } else if (std::strcmp(what, "plant_rk4_step") == 0) {
    w.reset(new PlantWork());
  } else if (std::strcmp(what, "closed_loop_adsc") == 0) {
    w.reset(new LoopWork(ControllerKind::adsc));
  } else if (std::strcmp(what, "closed_loop_open_loop") == 0) {
    w.reset(new LoopWork(ControllerKind::open_loop));
  } else if (std::strcmp(what, "closed_loop_dsc") == 0) {
    w.reset(new LoopWork(ControllerKind::dsc));
  } else if (std::strcmp(what, "closed_loop_backstepping") == 0) {
    w.reset(new LoopWork(ControllerKind::backstepping));
  } else {
    return nullptr;
  }
  return w.release();
}

double FJ_BA_FN(run)(void* work, long n) { return static_cast<Work*>(work)->run(n); }

void FJ_BA_FN(destroy)(void* work) { delete static_cast<Work*>(work); }
