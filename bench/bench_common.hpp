// flexjoint benchmarks: the scenarios every benchmark runs, and recorded
// closed-loop trajectories that feed the controller-only and plant-only
// benchmarks with realistic inputs.
#pragma once

#include <cstddef>
#include <vector>

#include "flexjoint/flexjoint.hpp"

namespace fjbench {

using flexjoint::ControllerKind;

/// 20 s at 1 kHz: round(20 / 0.001) + 1 samples, as flexjoint.simulate runs.
inline constexpr std::size_t kRunSamples = 20001;

/// The paper's plant and gains (defaults of SimConfig) with filter time
/// constants that keep each controller stable over 20 s: ADSC tau = 5 ms,
/// eta = 0 (README, "ADSC, tau = 0.005"), DSC tau = 20 ms. The printed
/// tau = 0.2 s diverges near t = 0.7 s, which would make a 20 s run a
/// 0.7 s one.
inline flexjoint::SimConfig scenario(ControllerKind kind) {
  flexjoint::SimConfig c;
  c.controller.kind = kind;
  if (kind == ControllerKind::adsc) {
    c.controller.filter_time_constants = flexjoint::Vec3::Constant(0.005);
    c.controller.leakage = 0.0;
  } else if (kind == ControllerKind::dsc) {
    c.controller.filter_time_constants = flexjoint::Vec3::Constant(0.02);
  }
  return c;
}

inline const char* kind_name(ControllerKind kind) { return flexjoint::controller_kind_name(kind); }

/// One recorded 20 s closed-loop run: at each sample the state x_k, the
/// reference derivatives y_d^(m)(t_k) (m = 0..4) and the torque u_k.
struct Trajectory {
  std::vector<flexjoint::Vec4> x;
  std::vector<double> t;
  std::vector<double> u;
  std::vector<double> yd[5];
  std::size_t size() const { return u.size(); }
};

/// Records `scenario(kind)` for kRunSamples samples (stops early only if the
/// run does; the scenarios do not). Not real-time: allocates.
inline Trajectory record(ControllerKind kind) {
  const flexjoint::SimConfig cfg = scenario(kind);
  flexjoint::ClosedLoop loop;
  flexjoint::Diagnostic diag;
  (void)loop.configure(cfg, &diag);
  Trajectory tr;
  flexjoint::Sample s;
  for (std::size_t k = 0; k < kRunSamples; ++k) {
    if (loop.step(&s) != flexjoint::Status::ok) break;
    double d[5];
    cfg.reference.derivatives(s.t, 4, d);
    tr.x.push_back(s.x);
    tr.t.push_back(s.t);
    tr.u.push_back(s.u);
    for (int m = 0; m < 5; ++m) tr.yd[m].push_back(d[m]);
  }
  return tr;
}

}  // namespace fjbench
