// flexjoint: the sampled-data closed loop. At each sample t_k = k dt:
//   1. apply the plant changes due (t_change <= t_k);
//   2. read the state; stop if it is non-finite or max|x_i| > divergence_bound;
//   3. measure y_k = q1 and / or y_motor_k = q2 (measurement.hpp: noise,
//      encoder quantization, delay 0..16, plant.sensors; the baselines read
//      the true full state);
//   4. the controller's reference: y_d (reference.hpp: sines, moves or
//      samples), plus the start-up transition if configured (signals.hpp);
//      the log keeps the user's y_d;
//   5. compute u_k (open loop here; every controller kind through the
//      Controller component, controller.hpp, which also clamps it to
//      +-torque_limit); stop if it is not finite (it is never applied). A
//      reading the controller rejects (non-finite, implausible jump) is not a
//      stop: u is held and the sample carries the rejected flag (the baselines
//      read the plant's exact state: only its finiteness is checked);
//   6. log the sample, then integrate the plant over [t_k, t_k + dt) with u_k held.
// A stopped loop refuses to step until reset().
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>

#include "flexjoint/adsc.hpp"
#include "flexjoint/baselines.hpp"
#include "flexjoint/canonical.hpp"
#include "flexjoint/controller.hpp"
#include "flexjoint/controller_config.hpp"
#include "flexjoint/flags.hpp"
#include "flexjoint/kfilters.hpp"
#include "flexjoint/measurement.hpp"
#include "flexjoint/plant.hpp"
#include "flexjoint/reference.hpp"
#include "flexjoint/signals.hpp"
#include "flexjoint/sim_config.hpp"
#include "flexjoint/types.hpp"

// Inline every call of the function into it (GCC, Clang); no-op elsewhere.
#if defined(__GNUC__) || defined(__clang__)
#define FJ_FLATTEN __attribute__((flatten))
#else
#define FJ_FLATTEN
#endif

namespace flexjoint {

/// One logged sample (at t, before the plant integrates).
struct Sample {
  /// Bits of `flags`.
  enum : std::int32_t {
    kSaturated = flag::saturated,
    kProjection = flag::projection,
    kRejected = flag::rejected,
    kReacquired = flag::reacquired,
    kReducedBandwidth = flag::reduced_bandwidth
  };

  double t = 0.0;
  Vec4 x = Vec4::Zero();
  double u = 0.0;          ///< torque held over [t, t + dt) [N m] (after the limit)
  double y_ref = 0.0;      ///< the user's y_d(t) [rad]
  double y_meas = 0.0;     ///< what the controller read of q1 [rad] (NaN: not measured)
  double y_motor = 0.0;    ///< what the controller read of q2 [rad] (NaN: not measured)
  double tau = 0.0;        ///< motor torque tau(t) [N m] (the torque lag's state; no lag: u)
  std::int32_t flags = 0;  ///< kSaturated: u clamped; kProjection: theta_hat clamped; kRejected: reading rejected (u held); kReacquired; kReducedBandwidth: lqg / aof supervisor on a lower rung
  Vec4 z_hat = Vec4::Zero();              ///< NaN where the controller has no K-filters
  Vec4 z_hat_true_params = Vec4::Zero();  ///< NaN where the controller has no K-filters
  Vec4 theta_hat = Vec4::Zero();          ///< NaN unless ADSC
};

class ClosedLoop {
 public:
  ClosedLoop() noexcept {
    // A default-constructed loop is the valid default configuration.
    Diagnostic ignored;
    (void)configure(SimConfig{}, &ignored);
  }

  /// Validates the whole configuration, then installs it and resets. On
  /// failure nothing changes. No heap use (the K-filter discretization is
  /// one small matrix exponential; a copy of the loop is staged on the stack,
  /// a few kB): not meant for the loop, but safe.
  Status configure(const SimConfig& config, Diagnostic* diag) noexcept {
    if (Status s = config.validate(diag); s != Status::ok) return s;
    ClosedLoop next = *this;  // staged: *this changes only if everything succeeds
    next.config_ = config;
    if (Status s = next.plant_.configure(config.plant, config.disturbance, config.plant_substeps, diag);
        s != Status::ok)
      return s;
    if (Status s = next.install_controller(config.controller, diag); s != Status::ok) return s;
    if (Status s = next.measurement_.configure(config.measurement, diag); s != Status::ok) return s;
    if (Status s = next.transition_.configure(config.reference_transition_time, diag); s != Status::ok) return s;
    TrajectoryModel model;
    model.plant = config.plant;  // the nominal model (a plant change is the true plant's)
    model.torque_limit = config.controller.torque_limit;
    if (Status s = next.reference_.configure(config.reference_kind, config.reference, config.reference_moves,
                                             config.reference_samples, model, config.dt, diag);
        s != Status::ok)
      return s;
    *this = next;
    reset();
    return Status::ok;
  }

  /// Back to t = 0: x0, the configured plant parameters, controllers at rest.
  /// Real-time safe.
  void reset() noexcept {
    Diagnostic ignored;
    (void)plant_.set_params(config_.plant, &ignored);
    true_canon_ = CanonicalParams::from_plant(config_.plant);
    plant_.reset(config_.x0);
    measurement_.reset();
    reference_.reset();
    observer_.reset(config_.x0(0));
    controller_.reset();
    first_ = true;
    k_ = 0;
    next_change_ = 0;
    stop_status_ = Status::ok;
    stopped_at_ = std::numeric_limits<double>::quiet_NaN();
  }

  /// Payload change from the next sample on. Validated; real-time safe.
  Status set_plant_params(const PlantParams& p, Diagnostic* diag) noexcept {
    if (Status s = plant_.set_params(p, diag); s != Status::ok) return s;
    true_canon_ = CanonicalParams::from_plant(p);
    return Status::ok;
  }

  /// New gains during a run (validated against dt). Same kind: states kept.
  /// Other kind: the new controller starts at rest. Real-time safe.
  Status set_controller(const ControllerConfig& c, Diagnostic* diag) noexcept {
    if (Status s = c.validate(config_.dt, diag); s != Status::ok) return s;
    ClosedLoop next = *this;
    if (Status s = next.install_controller(c, diag); s != Status::ok) return s;
    const bool same_kind = c.kind == config_.controller.kind;
    next.config_.controller = c;
    *this = next;
    if (!same_kind) {
      observer_.reset(plant_.state()(0));
      controller_.reset();
      first_ = true;
    }
    return Status::ok;
  }

  /// One sample (see top of file). Returns ok, or the stop status
  /// (diverged / controller_fault) at the sample where the run stops (then
  /// *out is not written), or Status::stopped afterwards. Real-time safe.
  Status step(Sample* out) noexcept { return step_impl(out, true); }

  /// n samples, as n calls of step() (bit-identical), into out[0, n) (out
  /// may be nullptr: nothing is logged). Stops at the first sample that is
  /// not ok and returns its status; *n_done (optional) = the samples
  /// written. The batch form of the loop: one function with every stage
  /// inlined, which the compiler schedules across the stages (measured in
  /// bench/: BM_Run20sBatch against BM_Run20s). Real-time safe.
  FJ_FLATTEN Status run(Sample* out, std::size_t n, std::size_t* n_done = nullptr) noexcept {
    std::size_t i = 0;
    Status s = Status::ok;
    for (; i < n; ++i) {
      s = step_impl(out != nullptr ? out + i : nullptr, true);
      if (s != Status::ok) break;
    }
    if (n_done != nullptr) *n_done = i;
    return s;
  }

  /// The same batch, each sample handed to sink(i, sample) (e.g. scattered
  /// into the caller's arrays, as fj_sim_run does) instead of stored. With
  /// estimates = false the sample's z_hat, z_hat_true_params and theta_hat
  /// are not computed (left unspecified): a caller that records only t, x,
  /// u, y_ref, y_meas and flags skips their cost. Real-time safe when sink is.
  template <typename Sink>
  FJ_FLATTEN Status run_into(std::size_t n, bool estimates, Sink&& sink, std::size_t* n_done = nullptr) noexcept {
    Sample sample;
    std::size_t i = 0;
    Status s = Status::ok;
    for (; i < n; ++i) {
      s = step_impl(&sample, estimates);
      if (s != Status::ok) break;
      sink(i, static_cast<const Sample&>(sample));
    }
    if (n_done != nullptr) *n_done = i;
    return s;
  }
  double time() const noexcept { return static_cast<double>(k_) * config_.dt; }
  std::int64_t sample_index() const noexcept { return k_; }
  bool stopped() const noexcept { return stop_status_ != Status::ok; }
  Status stop_status() const noexcept { return stop_status_; }
  /// Time of the sample at which the run stopped; NaN while running.
  double stopped_at() const noexcept { return stopped_at_; }
  const SimConfig& config() const noexcept { return config_; }
  const Plant& plant() const noexcept { return plant_; }
  const Adsc& adsc() const noexcept { return controller_.adsc(); }
  const Aof& aof() const noexcept { return controller_.aof(); }
  const Controller& controller() const noexcept { return controller_; }
  const KFilters& observer() const noexcept { return observer_; }
  const Reference& reference() const noexcept { return reference_; }

 private:
  Status step_impl(Sample* out, bool estimates) noexcept {
    if (stop_status_ != Status::ok) return Status::stopped;
    const double t = static_cast<double>(k_) * config_.dt;
    while (next_change_ < config_.n_plant_changes &&
           config_.plant_changes[next_change_].time <= t + 1e-9 * config_.dt) {
      Diagnostic ignored;  // validated in configure
      (void)set_plant_params(config_.plant_changes[next_change_].applied_to(plant_.params()), &ignored);
      ++next_change_;
    }
    const Vec4& x = plant_.state();
    // Component by component: x was stored so by the plant (a packed load of
    // it would stall store forwarding).
    for (int i = 0; i < 4; ++i)
      if (!std::isfinite(x(i)) || std::fabs(x(i)) > config_.divergence_bound) return stop(Status::diverged, t);

    const ControllerKind kind = config_.controller.kind;
    const int order = kind == ControllerKind::open_loop ? 1 : controller_.reference_order();
    double yd_user[5];
    reference_.next(t, order, yd_user);
    const double y = measurement_.measure(x(0));
    const double y_motor = measurement_.measure_motor(x(2));
    if (first_) transition_.start(config_.measurement.link() ? y : y_motor, yd_user);
    double yd[5];
    for (int m = 0; m <= order; ++m) yd[m] = yd_user[m];
    transition_.apply(t, order, yd);

    double u = 0.0;
    Status s = Status::ok;
    std::int32_t flags = 0;
    if (kind == ControllerKind::open_loop) {
      u = config_.controller.open_loop_input.value(t);
      if (first_) {
        observer_.reset(y);
      } else {
        observer_.update(y, u_prev_);
      }
      if (!std::isfinite(u)) s = Status::controller_fault;
      const double limit = config_.controller.torque_limit;
      if (u > limit || u < -limit) {
        u = u > limit ? limit : -limit;
        flags |= Sample::kSaturated;
      }
    } else {
      // The baselines read the true full state, the ADSC the measured q1.
      ControllerInput in;
      in.y = y;
      in.y_motor = y_motor;
      if (controller_.reads_full_state()) in.x = x;  // ADSC, lqg, aof read y only
      for (int m = 0; m <= order; ++m) in.yd[m] = yd[m];
      ControllerOutput co;
      s = controller_.step(in, &co);
      u = co.u;
      flags = co.flags;
      if (s == Status::measurement_rejected) s = Status::ok;  // u held: not a stop
    }
    // A stop is an event (positive status): a controller that rejects its input (e.g. a reference
    // derivative that overflowed to inf) cannot produce a finite u, so it is a controller fault.
    if (s != Status::ok) return stop(static_cast<int>(s) > 0 ? s : Status::controller_fault, t);
    first_ = false;

    if (out != nullptr) {
      out->t = t;
      out->x = x;
      out->u = u;
      out->y_ref = yd_user[0];
      out->y_meas = y;
      out->y_motor = y_motor;
      out->tau = config_.plant.torque_lag > 0.0 ? plant_.torque() : u;
      out->flags = flags;
      if (estimates) log_estimates(out);
    }
    // The K-filters have just computed sin y; when y is q1 itself (ideal
    // measurement) the plant's first RK4 stage reuses it (bit-identical).
    const KFilters* kf = kind == ControllerKind::adsc        ? &controller_.adsc().kfilters()
                         : kind == ControllerKind::open_loop ? &observer_
                                                             : nullptr;
    if (kf != nullptr && kf->last_y() == x(0)) {
      plant_.step(t, u, config_.dt, kf->last_sin_y());
    } else {
      plant_.step(t, u, config_.dt);
    }
    u_prev_ = u;
    ++k_;
    return Status::ok;
  }

  Status install_controller(const ControllerConfig& c, Diagnostic* diag) noexcept {
    switch (c.kind) {
      case ControllerKind::open_loop: return observer_.configure(c.observer, config_.dt, diag);
      default: {
        // The baselines know the parameters the run starts with (nominal model).
        ControllerSetup setup;
        setup.dt = config_.dt;
        setup.model = config_.plant;
        setup.controller = c;
        setup.full_state_is_exact = true;  // the baselines read the plant's state itself
        return controller_.configure(setup, diag);
      }
    }
  }

  void log_estimates(Sample* out) const noexcept {
    constexpr double nan = std::numeric_limits<double>::quiet_NaN();
    switch (config_.controller.kind) {
      case ControllerKind::open_loop:
        out->z_hat = observer_.estimate(true_canon_);
        out->z_hat_true_params = out->z_hat;
        out->theta_hat.setConstant(nan);
        break;
      case ControllerKind::lqg:  // the Kalman estimate in z-coordinates of the nominal model
        out->z_hat = x_to_z(controller_.lqg().state_estimate(), controller_.lqg().model());
        out->z_hat_true_params.setConstant(nan);
        out->theta_hat.setConstant(nan);
        break;
      case ControllerKind::adsc:
        out->z_hat = controller_.adsc().state_estimate();
        out->z_hat_true_params = controller_.adsc().kfilters().estimate(true_canon_);
        out->theta_hat = controller_.adsc().theta_hat();
        break;
      case ControllerKind::aof: {
        const Vec4& th = controller_.aof().theta_hat();  // theta_min4 > 0 is validated
        out->z_hat = controller_.aof().estimate(CanonicalParams::from_theta(th));
        out->z_hat_true_params = controller_.aof().estimate(true_canon_);
        out->theta_hat = th;
        break;
      }
      case ControllerKind::dob:  // the observer's estimate in z-coordinates of the nominal model
        out->z_hat = x_to_z(controller_.dob().state_estimate(), controller_.dob().model());
        out->z_hat_true_params.setConstant(nan);
        out->theta_hat = controller_.dob().theta_hat().head<4>();
        break;
      default:
        out->z_hat.setConstant(nan);
        out->z_hat_true_params.setConstant(nan);
        out->theta_hat.setConstant(nan);
        break;
    }
  }

  Status stop(Status s, double t) noexcept {
    stop_status_ = s;
    stopped_at_ = t;
    return s;
  }

  SimConfig config_{};
  Plant plant_{};
  CanonicalParams true_canon_{};
  Measurement measurement_{};
  ReferenceTransition transition_{};
  Reference reference_{};
  KFilters observer_{};
  Controller controller_{};
  double u_prev_ = 0.0;
  std::int64_t k_ = 0;
  int next_change_ = 0;
  bool first_ = true;
  Status stop_status_ = Status::ok;
  double stopped_at_ = std::numeric_limits<double>::quiet_NaN();
};

}  // namespace flexjoint
