// flexjoint: the configuration of a run, SimConfig: what the closed loop (closed_loop.hpp) needs,
// and its validation. The sampled-data loop it configures, at every sample t_k = k dt:
//   x_{k+1} = Phi_RK4(x_k, u_k, dt / plant_substeps)    (plant.hpp, eq. (1), u_k held over the sample)
//   y_k = q1 (link) and / or y_motor_k = q2               (measurement.hpp: noise, encoder, delay)
//   u_k = sat(controller(y_k, y_d(t_k), ...), torque_limit)   (controller.hpp, ControllerConfig)
// with the plant's parameters replaced at the timed plant changes (PlantChange: at the first sample
// with t_k >= time, the masked parameters take the new values).
// Apart from closed_loop.hpp so that code which only reads or converts a configuration (the C API's
// key table, fj_plant) does not compile the controllers: the header needs the configurations of the
// plant, the measurement, the reference and the controller, not their laws.
#pragma once

#include <cmath>
#include <cstdint>

#include "flexjoint/controller_config.hpp"
#include "flexjoint/measurement.hpp"
#include "flexjoint/params.hpp"
#include "flexjoint/plant.hpp"
#include "flexjoint/reference.hpp"
#include "flexjoint/signals.hpp"
#include "flexjoint/status.hpp"
#include "flexjoint/trajectory.hpp"
#include "flexjoint/types.hpp"
#include "flexjoint/validation.hpp"

namespace flexjoint {

/// At the first sample with t >= time, the parameters selected by `mask`
/// (bit 0 I, bit 1 J, bit 2 K, bit 3 Mgl) take the values in `params`.
struct PlantChange {
  double time = 0.0;  ///< s
  std::uint32_t mask = 0;
  PlantParams params{};

  enum : std::uint32_t { kI = 1u, kJ = 2u, kK = 4u, kMgl = 8u, kAll = 15u };

  PlantParams applied_to(const PlantParams& p) const noexcept {
    PlantParams r = p;
    if (mask & kI) r.link_inertia = params.link_inertia;
    if (mask & kJ) r.motor_inertia = params.motor_inertia;
    if (mask & kK) r.stiffness = params.stiffness;
    if (mask & kMgl) r.gravity_torque = params.gravity_torque;
    return r;
  }
};

/// Everything a run needs. Defaults: the paper's scenario with the printed ADSC gains.
struct SimConfig {
  double dt = 1e-3;                ///< sample period [s] > 0
  int plant_substeps = 1;          ///< RK4 sub-steps per sample
  double divergence_bound = 1e3;   ///< stop when max|x_i| exceeds it
  PlantParams plant{};
  Vec4 x0 = Vec4(0.5, 0.0, 0.0, 0.0);
  SineSum reference{};             ///< y_d(t) [rad] of reference_kind = sines; default sin t
  ReferenceKind reference_kind = ReferenceKind::sines;  ///< reference.kind (reference.hpp)
  /// reference.kind = moves: waypoints, limits, feasibility (trajectory.hpp);
  /// checked against the nominal `plant` and controller.torque_limit.
  MovesSpec reference_moves{};
  /// How many dwell times / least durations were given (fj_config's lists):
  /// 0 (all 0) or reference_moves.n_moves; the values are in reference_moves.
  std::int32_t reference_n_move_dwells = 0;
  std::int32_t reference_n_move_durations = 0;
  ReferenceSamples reference_samples{};  ///< reference.kind = samples: the caller's segments
  double reference_transition_time = 0.0;  ///< T of the start-up transition [s]; 0: none
  MeasurementParams measurement{};        ///< what the controller reads of q1
  Disturbance disturbance{};
  int n_plant_changes = 0;
  PlantChange plant_changes[kMaxPlantChanges]{};
  ControllerConfig controller{};

  Status validate(Diagnostic* diag) const noexcept {
    if (Status s = validate_plant(diag); s != Status::ok) return s;
    if (Status s = validate_reference(diag); s != Status::ok) return s;
    if (Status s = check_non_negative(reference_transition_time, "reference.transition_time", diag);
        s != Status::ok)
      return s;
    if (reference_transition_time > 0.0 && reference_transition_time < dt)
      return fail(diag, Status::out_of_range,
                  "reference.transition_time = %g s must be 0 (none) or at least simulation.dt = %g s",
                  reference_transition_time, dt);
    if (Status s = validate_sensors(diag); s != Status::ok) return s;
    if (n_plant_changes < 0 || n_plant_changes > kMaxPlantChanges)
      return fail(diag, Status::out_of_range, "plant_change: at most %d changes (got %d)", kMaxPlantChanges,
                  n_plant_changes);
    PlantParams p = plant;
    for (int i = 0; i < n_plant_changes; ++i) {
      const PlantChange& c = plant_changes[i];
      if (!std::isfinite(c.time))
        return fail(diag, Status::not_finite, "plant_change[%d].t must be finite (got %g)", i, c.time);
      if (c.time < 0.0)
        return fail(diag, Status::negative, "plant_change[%d].t must be >= 0 (got %g)", i, c.time);
      if (i > 0 && c.time < plant_changes[i - 1].time)
        return fail(diag, Status::out_of_range, "plant_change[%d].t = %g is before plant_change[%d].t = %g", i,
                    c.time, i - 1, plant_changes[i - 1].time);
      if (c.mask > PlantChange::kAll)
        return fail(diag, Status::out_of_range, "plant_change[%d]: mask %u has unknown bits", i,
                    static_cast<unsigned>(c.mask));
      p = c.applied_to(p);
      Diagnostic inner;
      if (Status s = p.validate(&inner); s != Status::ok)
        return fail(diag, s, "plant_change[%d]: %s", i, inner.message);
    }
    return controller.validate(dt, diag);
  }

  /// The plant's part (what fj_plant reads): dt, divergence bound, plant
  /// parameters and losses, x0, measurement, disturbance. (The sub-step count
  /// is checked by Plant::configure.)
  Status validate_plant(Diagnostic* diag) const noexcept {
    if (Status s = check_positive(dt, "simulation.dt", diag); s != Status::ok) return s;
    if (Status s = check_positive(divergence_bound, "simulation.divergence_bound", diag); s != Status::ok) return s;
    if (Status s = plant.validate(diag); s != Status::ok) return s;
    if (Status s = check_each(x0.data(), 4, "plant.x0", diag, check_finite); s != Status::ok) return s;
    if (disturbance.kind == DisturbanceKind::sine && std::isfinite(disturbance.frequency) &&
        std::fabs(disturbance.frequency) > 3.14159265358979323846 / dt)
      return fail(diag, Status::out_of_range,
                  "disturbance.frequency = %g rad/s is above the Nyquist frequency pi/dt = %g rad/s of "
                  "simulation.dt = %g s",
                  disturbance.frequency, 3.14159265358979323846 / dt, dt);
    if (Status s = measurement.validate(diag); s != Status::ok) return s;
    if (plant_substeps >= 1 && plant.torque_lag > 0.0 && plant.torque_lag < dt / plant_substeps / 2.5)
      return fail(diag, Status::out_of_range,
                  "plant.torque_lag = %g s is below the RK4 stability limit h / 2.5 = %g s of the sub-step h = "
                  "simulation.dt / simulation.plant_substeps (raise plant_substeps, or 0: no lag)",
                  plant.torque_lag, dt / plant_substeps / 2.5);
    return disturbance.validate(diag);
  }

  /// The measured angles fit the controller: a kind that reads q1 needs the
  /// link encoder, dob with controller.dob.sensor = motor the motor encoder.
  Status validate_sensors(Diagnostic* diag) const noexcept {
    const ControllerKind k = controller.kind;
    const bool dob_motor = k == ControllerKind::dob && controller.dob.sensor == DobSensor::motor;
    const bool reads_q1 = k == ControllerKind::adsc || k == ControllerKind::aof || k == ControllerKind::lqg ||
                          (k == ControllerKind::dob && !dob_motor);
    if (reads_q1 && !measurement.link())
      return fail(diag, Status::bad_kind,
                  "controller.kind = %s reads the link angle q1, but plant.sensors = motor measures only q2 (use "
                  "link or both%s)",
                  controller_kind_name(k), k == ControllerKind::dob ? ", or controller.dob.sensor = motor" : "");
    if (dob_motor && !measurement.motor())
      return fail(diag, Status::bad_kind,
                  "controller.dob.sensor = motor reads the motor angle q2, but plant.sensors = link measures only "
                  "q1 (use motor or both)");
    return Status::ok;
  }

  /// The fields of the selected reference kind (the moves' torque check runs
  /// in ClosedLoop::configure, where the plan is made).
  Status validate_reference(Diagnostic* diag) const noexcept {
    switch (reference_kind) {
      case ReferenceKind::sines:
        if (Status s = reference.validate("reference", diag); s != Status::ok) return s;
        return reference.validate_nyquist("reference", dt, diag);
      case ReferenceKind::moves: {
        const std::int32_t n = reference_moves.n_moves;
        if (reference_n_move_dwells != 0 && reference_n_move_dwells != n)
          return fail(diag, Status::bad_length,
                      "reference.move_dwells has %d values for %d move_targets: give one per target, or none (0 s)",
                      static_cast<int>(reference_n_move_dwells), static_cast<int>(n));
        if (reference_n_move_durations != 0 && reference_n_move_durations != n)
          return fail(diag, Status::bad_length,
                      "reference.move_durations has %d values for %d move_targets: give one per target, or none",
                      static_cast<int>(reference_n_move_durations), static_cast<int>(n));
        return reference_moves.validate(diag);
      }
      case ReferenceKind::samples: return reference_samples.validate(diag);
    }
    return fail(diag, Status::bad_kind, "reference.kind must be sines, moves or samples (got %d)",
                static_cast<int>(reference_kind));
  }
};

}  // namespace flexjoint
