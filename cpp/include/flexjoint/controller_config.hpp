// flexjoint: the gains every controller of the library reads, one plain struct.
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>

#include "flexjoint/kfilters.hpp"
#include "flexjoint/kinds.def"
#include "flexjoint/params.hpp"
#include "flexjoint/signals.hpp"
#include "flexjoint/types.hpp"
#include "flexjoint/validation.hpp"

namespace flexjoint {

/// The controllers (one list: kinds.def, shared with the C API and the key table).
enum class ControllerKind : std::int32_t {
#define FJ_X(C, name, text, value, doc) name = value,
  FJ_CONTROLLER_KIND_LIST(FJ_X)
#undef FJ_X
};

/// Initial state of the K-filters: zero (the paper) or at rest for the first measured y.
enum class KFilterInit : std::int32_t {
#define FJ_X(C, name, text, value, doc) name = value,
  FJ_KFILTER_INIT_LIST(FJ_X)
#undef FJ_X
};

/// The kinds' configuration values, in the order of their values.
inline constexpr const char* kControllerKindNames[] = {
#define FJ_X(C, name, text, value, doc) text,
    FJ_CONTROLLER_KIND_LIST(FJ_X)
#undef FJ_X
};
inline constexpr const char* kKFilterInitNames[] = {
#define FJ_X(C, name, text, value, doc) text,
    FJ_KFILTER_INIT_LIST(FJ_X)
#undef FJ_X
};

/// The kind's configuration value ("open-loop", "adsc", ...); "unknown" for another value.
inline const char* controller_kind_name(ControllerKind k) noexcept {
  switch (k) {
#define FJ_X(C, name, text, value, doc) \
  case ControllerKind::name: return text;
    FJ_CONTROLLER_KIND_LIST(FJ_X)
#undef FJ_X
  }
  return "unknown";
}

/// Configuration keys of the three filter constants, for messages.
inline constexpr const char* kFilterTimeConstantNames[3] = {"controller.filter_time_constants[0]",
                                                            "controller.filter_time_constants[1]",
                                                            "controller.filter_time_constants[2]"};

/// Gains of the adaptive output-feedback controller (aof.hpp).
struct AofParams {
  double bandwidth = 5.0;             ///< w_c [rad/s] > 0: error-chain poles (s + w_c)^4
  double observer_bandwidth = 16.5;   ///< w_o [rad/s] > 0: observer poles (s + w_o)^5
  double regressor_bandwidth = 5.0;   ///< lambda [rad/s] > 0: regression filter lambda^4/(s + lambda)^4
  double forgetting_time = 20.0;      ///< T_f [s] > 0 (inf: none): P grows by P(0) dt/T_f per sample
  double dead_zone = 0.0;             ///< delta [N m] >= 0 on the filtered prediction error
  Vec4 covariance = Vec4(1000.0, 10.0, 4000.0, 0.1);  ///< diagonal of P0, >= 0 (aof.hpp 4.); trace(P) <= trace(P0)
  double identified_bandwidth = 0.0;           ///< w_ic [rad/s] >= 0: Butterworth feedback after identification; 0: w_c
  double identified_observer_bandwidth = 0.0;  ///< w_io [rad/s] >= 0: Butterworth observer after identification; 0: w_o
  double activity_low = 0.08;   ///< [N m] >= 0: disturbance activity at which the rejecting gains start (aof.hpp 8.)
  double activity_high = 0.2;   ///< [N m] > activity_low: activity at which they are fully in
  double rejection_boost = 1.2; ///< >= 1: radius ratio of the rejecting patterns to the identified ones; 1: off
  double rejection_observer_bandwidth = 0.0; ///< w_ro [rad/s] >= 0: rejecting observer radius; 0: rejection_boost w_io
};

/// Physical parameter ranges [lo, hi] of I, J, K, Mgl (configuration key controller.parameter_ranges),
/// the usual way to give the projection box of theta_hat: with theta = [a1, a2, a3, 1]/b0 in the
/// physical parameters (canonical.hpp),
///   theta = [I + J, Mgl J/K, Mgl, I J/K],
/// each component is monotone in each parameter, so the box of theta is
///   theta_min = [I_lo + J_lo, Mgl_lo J_lo/K_hi, Mgl_lo, I_lo J_lo/K_hi],
///   theta_max = [I_hi + J_hi, Mgl_hi J_hi/K_lo, Mgl_hi, I_hi J_hi/K_lo].
struct ParameterRanges {
  Vec4 lo = Vec4::Zero();  ///< I, J, K, Mgl: 0 < lo (Mgl: 0 <= lo)
  Vec4 hi = Vec4::Zero();  ///< lo <= hi

  /// Ok, or the first range that is not 0 < lo <= hi (Mgl: 0 <= lo <= hi), named in `diag`.
  Status validate(Diagnostic* diag) const noexcept {
    static constexpr const char* kNames[4] = {"I", "J", "K", "Mgl"};
    for (int i = 0; i < 4; ++i) {
      const bool ok = (0.0 < lo(i) && lo(i) <= hi(i)) || (i == 3 && 0.0 <= lo(i) && lo(i) <= hi(i));
      if (!ok)
        return fail(diag, Status::out_of_range, "controller.parameter_ranges.%s: need 0 < lo <= hi, got [%g, %g]",
                    kNames[i], lo(i), hi(i));
    }
    return Status::ok;
  }

  /// The box of theta (see above). Real-time safe.
  void theta_box(Vec4* theta_min, Vec4* theta_max) const noexcept {
    const double i0 = lo(0), j0 = lo(1), k0 = lo(2), m0 = lo(3);
    const double i1 = hi(0), j1 = hi(1), k1 = hi(2), m1 = hi(3);
    *theta_min = Vec4(i0 + j0, m0 * j0 / k1, m0, i0 * j0 / k1);
    *theta_max = Vec4(i1 + j1, m1 * j1 / k0, m1, i1 * j1 / k0);
  }
};

/// Which angle the dob controller reads (dob.hpp 6.).
enum class DobSensor : std::int32_t {
#define FJ_X(C, name, text, value, doc) name = value,
  FJ_DOB_SENSOR_LIST(FJ_X)
#undef FJ_X
};

inline const char* dob_sensor_name(DobSensor s) noexcept { return s == DobSensor::motor ? "motor" : "link"; }

/// Gains of the disturbance-observer output feedback with adaptive feedforward (dob.hpp).
/// The nominal model is the plant section; the theta box is controller.parameter_ranges
/// (theta_min / theta_max); the torque limit controller.torque_limit.
struct DobParams {
  double bandwidth = 0.0;           ///< w_c [rad/s] >= 0: rigid feedback pair (Butterworth); 0: the gain rule (dob.hpp 7.)
  double observer_bandwidth = 0.0;  ///< w_o [rad/s] >= 0: observer's rigid pair and d (Butterworth-3); 0: the rule
  double damping = 0.0;             ///< zeta_c in [0, 1) of the feedback's elastic pair; 0: the rule
  double observer_damping = 0.0;    ///< zeta_o in [0, 1) of the observer's elastic pair; 0: the rule
  DobSensor sensor = DobSensor::link;  ///< link (q1) or motor (q2) encoder
  std::int32_t adaptation = 1;      ///< 1: adaptive feedforward from the estimator (link sensor only); 0: off
  double regressor_bandwidth = 5.0;  ///< lambda [rad/s] > 0 of the estimator's filters (estimator.hpp)
  double forgetting_time = 20.0;     ///< T_f [s] > 0 (inf: none): random walk along the load direction
  double dead_zone = 0.0;            ///< [N m] >= 0 on the filtered prediction error
  double error_scale = 0.05;         ///< sigma_e [N m] > 0: P(0) = (half-width / sigma_e)^2 per parameter
  double identified_threshold = 0.1; ///< > 0: the feedforward adapts theta_i once its r_i (estimator.hpp 6.) is below it
  /// [b_lo, b_hi, Fc_lo, Fc_hi]: box of the total viscous friction [N m s/rad] and the motor
  /// Coulomb friction [N m] the estimator identifies; lo <= 0 <= hi, finite; [0, 0]: not estimated.
  Vec4 friction_bounds = Vec4(-0.05, 1.0, -0.05, 1.0);
  double coulomb_velocity = 0.01;   ///< v_c [rad/s] > 0 of tanh(v / v_c)
};

/// Defaults: the paper's printed gains (section 4.2).
struct ControllerConfig {
  ControllerKind kind = ControllerKind::adsc;
  /// k of the K-filters (eq. 12); A0 = A - k e1^T must be Hurwitz.
  KFilterParams observer{};
  /// ADSC: l1..l4 (eq. 16, 22, 26, 30). Baselines: c1..c4. All >= 0.
  Vec4 surface_gains = Vec4(10.0, 9.0, 6.0, 4.0);
  /// ADSC: tau2..tau4 (eq. 19, 23, 27); DSC: the filters of alpha1..alpha3. [s], >= dt.
  Vec3 filter_time_constants = Vec3(0.2, 0.2, 0.2);
  /// Diagonal of Lambda (eq. 18), >= 0.
  Vec4 adaptation_gains = Vec4(950.0, 60.0, 830.0, 0.3);
  /// eta >= 0 (eq. 18).
  double leakage = 0.0;
  /// theta_hat(0) (eq. 18).
  Vec4 theta0 = Vec4::Zero();
  /// Delta [N m] (eq. 30), subtracted from u. A constant: acts as a bias.
  double robust_term = 0.0;
  /// u(t) for ControllerKind::open_loop [N m]; default sin t.
  SineSum open_loop_input{};
  /// |u| <= torque_limit [N m], > 0; +inf: no limit. The applied (clamped)
  /// torque drives the K-filter v, and adaptation pauses while u is clamped.
  double torque_limit = std::numeric_limits<double>::infinity();
  /// Projection box for theta_hat (eq. 18): theta_min <= theta_hat <= theta_max
  /// componentwise; infinite bounds = no projection. A finite theta_min(3)
  /// must be > 0 (theta4 = 1/b0 > 0). From physical ranges: ParameterRanges::theta_box.
  Vec4 theta_min = Vec4::Constant(-std::numeric_limits<double>::infinity());
  Vec4 theta_max = Vec4::Constant(std::numeric_limits<double>::infinity());
  /// K-filters' initial state.
  KFilterInit kfilter_init = KFilterInit::zero;
  /// Adaptive output feedback (kind aof); also reads theta0, theta_min/max, torque_limit.
  AofParams aof{};
  /// Disturbance-observer output feedback (kind dob); also reads theta_min/max, torque_limit.
  DobParams dob{};
  /// Measurement plausibility (controller.hpp): a physical bound on the speed of
  /// the measured positions [rad/s], > 0 (+inf: no jump check). With the
  /// default max_measurement_step it gives the jump bound max_velocity dt.
  double max_velocity = kDefaultMaxVelocity;
  /// Largest accepted change of a measured position per sample [rad], > 0;
  /// 0 (default): max_velocity dt; +inf: no jump check (non-finite readings
  /// are always rejected).
  double max_measurement_step = 0.0;
  /// After this many consecutive rejected samples (>= 1) the next finite
  /// reading is accepted whatever its jump (re-acquisition).
  std::int32_t max_rejections = 100;
  /// Frozen sensor: a reading bit-identical to the last accepted one for more
  /// than frozen_samples samples (>= 0; 0: off) while y_d moved by more than
  /// frozen_reference_change [rad] (> 0) is rejected (controller.hpp).
  std::int32_t frozen_samples = 50;
  double frozen_reference_change = 0.01;

  /// 100 rad/s: far above what a flexible-joint link does (the paper's runs
  /// stay below 10 rad/s), 0.1 rad per sample at 1 kHz.
  static constexpr double kDefaultMaxVelocity = 100.0;

  /// The jump bound per sample for the sample period dt.
  double measurement_step_bound(double dt) const noexcept {
    return max_measurement_step > 0.0 ? max_measurement_step : max_velocity * dt;
  }
  /// lqg: closed-loop bandwidth w [rad/s] (Butterworth radius of the placed poles, lqg.hpp), 0 < w dt <= 1.
  double bandwidth = 12.0;
  /// lqg: Kalman filter bandwidth w_o [rad/s] (Butterworth radius, lqg.hpp), 0 < w_o dt <= 1.
  double observer_bandwidth = 14.0;

  /// Checks the fields the kind uses, against the sample period dt.
  Status validate(double dt, Diagnostic* diag) const noexcept {
    if (Status s = check_measurement_guard(diag); s != Status::ok) return s;
    switch (kind) {
      case ControllerKind::open_loop:
        if (Status s = observer.validate(diag); s != Status::ok) return s;
        if (Status s = open_loop_input.validate("controller.open_loop_input", diag); s != Status::ok) return s;
        if (Status s = open_loop_input.validate_nyquist("controller.open_loop_input", dt, diag); s != Status::ok)
          return s;
        return check_torque_limit(diag);
      case ControllerKind::backstepping:
        if (Status s = check_each(surface_gains.data(), 4, "controller.surface_gains", diag, check_non_negative);
            s != Status::ok)
          return s;
        return check_torque_limit(diag);
      case ControllerKind::dsc:
        if (Status s = check_each(surface_gains.data(), 4, "controller.surface_gains", diag, check_non_negative);
            s != Status::ok)
          return s;
        if (Status s = check_taus(dt, diag); s != Status::ok) return s;
        return check_torque_limit(diag);
      case ControllerKind::adsc: {
        if (Status s = observer.validate(diag); s != Status::ok) return s;
        if (Status s = check_each(surface_gains.data(), 4, "controller.surface_gains", diag, check_non_negative);
            s != Status::ok)
          return s;
        if (Status s = check_taus(dt, diag); s != Status::ok) return s;
        if (Status s =
                check_each(adaptation_gains.data(), 4, "controller.adaptation_gains", diag, check_non_negative);
            s != Status::ok)
          return s;
        if (Status s = check_non_negative(leakage, "controller.leakage", diag); s != Status::ok) return s;
        if (Status s = check_each(theta0.data(), 4, "controller.theta0", diag, check_finite); s != Status::ok)
          return s;
        if (Status s = check_finite(robust_term, "controller.robust_term", diag); s != Status::ok) return s;
        if (Status s = check_bounds(diag); s != Status::ok) return s;
        if (static_cast<std::uint32_t>(kfilter_init) >= sizeof(kKFilterInitNames) / sizeof(kKFilterInitNames[0]))
          return fail_choice(diag, "controller.kfilter_init", static_cast<int>(kfilter_init), kKFilterInitNames);
        return check_torque_limit(diag);
      }
      case ControllerKind::lqg:
        if (Status s = check_bandwidth(bandwidth, "controller.bandwidth", dt, diag); s != Status::ok) return s;
        if (Status s = check_bandwidth(observer_bandwidth, "controller.observer_bandwidth", dt, diag);
            s != Status::ok)
          return s;
        return check_torque_limit(diag);
      case ControllerKind::aof: return check_aof(dt, diag);
      case ControllerKind::dob: return check_dob(dt, diag);
    }
    return fail_choice(diag, "controller.kind", static_cast<int>(kind), kControllerKindNames);
  }

 private:
  Status check_dob(double dt, Diagnostic* diag) const noexcept {
    const double nyquist = 3.141592653589793 / dt;
    const char* bw[2] = {"controller.dob.bandwidth", "controller.dob.observer_bandwidth"};
    const double w[2] = {dob.bandwidth, dob.observer_bandwidth};
    for (int i = 0; i < 2; ++i) {
      if (Status s = check_non_negative(w[i], bw[i], diag); s != Status::ok) return s;
      if (w[i] > nyquist)
        return fail(diag, Status::out_of_range, "%s = %g rad/s must not exceed the Nyquist rate pi/dt = %g rad/s",
                    bw[i], w[i], nyquist);
    }
    const char* zn[2] = {"controller.dob.damping", "controller.dob.observer_damping"};
    const double z[2] = {dob.damping, dob.observer_damping};
    for (int i = 0; i < 2; ++i) {
      if (Status s = check_non_negative(z[i], zn[i], diag); s != Status::ok) return s;
      if (!(z[i] < 1.0))
        return fail(diag, Status::out_of_range, "%s = %g must be < 1 (a complex pair; 0: the gain rule)", zn[i], z[i]);
    }
    if (dob.sensor != DobSensor::link && dob.sensor != DobSensor::motor)
      return fail(diag, Status::bad_kind, "controller.dob.sensor must be link or motor (got %d)",
                  static_cast<int>(dob.sensor));
    if (dob.adaptation != 0 && dob.adaptation != 1)
      return fail(diag, Status::out_of_range, "controller.dob.adaptation must be 0 or 1 (got %d)",
                  static_cast<int>(dob.adaptation));
    if (Status s = check_positive(dob.error_scale, "controller.dob.error_scale", diag); s != Status::ok) return s;
    if (Status s = check_each(dob.friction_bounds.data(), 4, "controller.dob.friction_bounds", diag, check_finite);
        s != Status::ok)
      return s;
    for (int i = 0; i < 2; ++i) {
      const double lo = dob.friction_bounds(2 * i), hi = dob.friction_bounds(2 * i + 1);
      if (!(lo <= 0.0 && 0.0 <= hi))
        return fail(diag, Status::out_of_range,
                    "controller.dob.friction_bounds: the %s box [%g, %g] must contain 0 (lower <= 0 <= upper)",
                    i == 0 ? "viscous" : "Coulomb", lo, hi);
    }
    // the estimator's own keys (regressor_bandwidth, forgetting_time, dead_zone, coulomb_velocity,
    // identified_threshold) are checked by EstimatorParams::validate with these names
    for (int i = 0; i < 4; ++i) {
      if (!std::isfinite(theta_min(i)) || !std::isfinite(theta_max(i)))
        return fail(diag, Status::out_of_range,
                    "controller.kind = dob needs finite bounds of theta: set controller.parameter_ranges "
                    "(or theta_bounds); theta_bounds[%d] is [%g, %g]",
                    i, theta_min(i), theta_max(i));
    }
    if (Status s = check_bounds(diag, /*check_theta0=*/false); s != Status::ok) return s;
    return check_torque_limit(diag);
  }

  Status check_aof(double dt, Diagnostic* diag) const noexcept {
    if (Status s = check_positive(aof.bandwidth, "controller.aof.bandwidth", diag); s != Status::ok) return s;
    if (Status s = check_positive(aof.observer_bandwidth, "controller.aof.observer_bandwidth", diag); s != Status::ok)
      return s;
    if (Status s = check_positive(aof.regressor_bandwidth, "controller.aof.regressor_bandwidth", diag);
        s != Status::ok)
      return s;
    // the discretization is exact for any dt, but poles beyond the Nyquist rate make no sense
    const double nyquist = 3.141592653589793 / dt;
    if (aof.observer_bandwidth > nyquist || aof.bandwidth > nyquist || aof.regressor_bandwidth > nyquist)
      return fail(diag, Status::out_of_range,
                  "controller.aof: bandwidths (%g, %g, %g rad/s) must not exceed the Nyquist rate pi/dt = %g rad/s",
                  aof.bandwidth, aof.observer_bandwidth, aof.regressor_bandwidth, nyquist);
    if (Status s = check_non_negative(aof.identified_bandwidth, "controller.aof.identified_bandwidth", diag);
        s != Status::ok)
      return s;
    if (Status s = check_non_negative(aof.identified_observer_bandwidth, "controller.aof.identified_observer_bandwidth",
                                      diag);
        s != Status::ok)
      return s;
    if (aof.identified_bandwidth > nyquist || aof.identified_observer_bandwidth > nyquist)
      return fail(diag, Status::out_of_range,
                  "controller.aof: identified bandwidths (%g, %g rad/s) must not exceed the Nyquist rate pi/dt = %g "
                  "rad/s",
                  aof.identified_bandwidth, aof.identified_observer_bandwidth, nyquist);
    if (Status s = check_non_negative(aof.activity_low, "controller.aof.activity_low", diag); s != Status::ok)
      return s;
    if (Status s = check_finite(aof.activity_high, "controller.aof.activity_high", diag); s != Status::ok) return s;
    if (!(aof.activity_high > aof.activity_low))
      return fail(diag, Status::out_of_range,
                  "controller.aof.activity_high must be > controller.aof.activity_low (got %g <= %g N m)",
                  aof.activity_high, aof.activity_low);
    if (Status s = check_finite(aof.rejection_boost, "controller.aof.rejection_boost", diag); s != Status::ok)
      return s;
    if (!(aof.rejection_boost >= 1.0))
      return fail(diag, Status::out_of_range, "controller.aof.rejection_boost must be >= 1 (got %g)",
                  aof.rejection_boost);
    if (Status s = check_non_negative(aof.rejection_observer_bandwidth, "controller.aof.rejection_observer_bandwidth",
                                      diag);
        s != Status::ok)
      return s;
    if (aof.rejection_observer_bandwidth > nyquist)
      return fail(diag, Status::out_of_range,
                  "controller.aof.rejection_observer_bandwidth (%g rad/s) must not exceed the Nyquist rate pi/dt = %g "
                  "rad/s",
                  aof.rejection_observer_bandwidth, nyquist);
    if (std::isnan(aof.forgetting_time) || !(aof.forgetting_time > 0.0))
      return fail(diag, std::isnan(aof.forgetting_time) ? Status::not_finite : Status::non_positive,
                  "controller.aof.forgetting_time must be > 0 s (or inf: no forgetting) (got %g)",
                  aof.forgetting_time);
    if (Status s = check_non_negative(aof.dead_zone, "controller.aof.dead_zone", diag); s != Status::ok) return s;
    if (Status s = check_each(aof.covariance.data(), 4, "controller.aof.covariance", diag, check_non_negative);
        s != Status::ok)
      return s;
    if (Status s = check_each(theta0.data(), 4, "controller.theta0", diag, check_finite); s != Status::ok) return s;
    for (int i = 0; i < 4; ++i) {
      if (!std::isfinite(theta_min(i)) || !std::isfinite(theta_max(i)))
        return fail(diag, Status::out_of_range,
                    "controller.kind = aof needs finite bounds of theta: set controller.parameter_ranges "
                    "(or theta_bounds); theta_bounds[%d] is [%g, %g]",
                    i, theta_min(i), theta_max(i));
    }
    // theta0 may lie outside the box (e.g. 50 % off with +-35 % ranges): the controller starts from
    // its projection onto the box.
    if (Status s = check_bounds(diag, /*check_theta0=*/false); s != Status::ok) return s;
    return check_torque_limit(diag);
  }

  Status check_measurement_guard(Diagnostic* diag) const noexcept {
    if (std::isnan(max_velocity) || !(max_velocity > 0.0))
      return fail(diag, std::isnan(max_velocity) ? Status::not_finite : Status::non_positive,
                  "controller.max_velocity must be > 0 (or inf: no jump check) (got %g)", max_velocity);
    if (std::isnan(max_measurement_step) || max_measurement_step < 0.0)
      return fail(diag, std::isnan(max_measurement_step) ? Status::not_finite : Status::negative,
                  "controller.max_measurement_step must be > 0, or 0 for max_velocity dt (got %g)",
                  max_measurement_step);
    if (max_rejections < 1)
      return fail(diag, Status::out_of_range, "controller.max_rejections must be >= 1 (got %d)",
                  static_cast<int>(max_rejections));
    if (frozen_samples < 0)
      return fail(diag, Status::negative, "controller.frozen_samples must be >= 0 (0: off) (got %d)",
                  static_cast<int>(frozen_samples));
    if (Status s = check_positive(frozen_reference_change, "controller.frozen_reference_change", diag);
        s != Status::ok)
      return s;

    return Status::ok;
  }

  static Status check_bandwidth(double w, const char* name, double dt, Diagnostic* diag) noexcept {
    if (Status s = check_positive(w, name, diag); s != Status::ok) return s;
    if (w * dt > 1.0)
      return fail(diag, Status::out_of_range, "%s = %g rad/s is above 1/dt = %g rad/s (dt = %g s)", name, w,
                  1.0 / dt, dt);
    return Status::ok;
  }

  Status check_torque_limit(Diagnostic* diag) const noexcept {
    if (std::isnan(torque_limit) || !(torque_limit > 0.0))
      return fail(diag, std::isnan(torque_limit) ? Status::not_finite : Status::non_positive,
                  "controller.torque_limit must be > 0 (or inf: no limit) (got %g)", torque_limit);
    return Status::ok;
  }

  Status check_bounds(Diagnostic* diag, bool check_theta0 = true) const noexcept {
    for (int i = 0; i < 4; ++i) {
      if (std::isnan(theta_min(i)) || std::isnan(theta_max(i)))
        return fail(diag, Status::not_finite, "controller.theta_bounds[%d] is NaN", i);
      if (!(theta_min(i) <= theta_max(i)))
        return fail(diag, Status::out_of_range, "controller.theta_bounds[%d]: lower %g exceeds upper %g", i,
                    theta_min(i), theta_max(i));
      if (check_theta0 && (theta0(i) < theta_min(i) || theta0(i) > theta_max(i)))
        return fail(diag, Status::out_of_range, "controller.theta0[%d] = %g is outside theta_bounds [%g, %g]", i,
                    theta0(i), theta_min(i), theta_max(i));
    }
    if (std::isfinite(theta_min(3)) && !(theta_min(3) > 0.0))
      return fail(diag, Status::non_positive,
                  "controller.theta_bounds[3]: the lower bound of theta4 = 1/b0 must be > 0 (got %g)", theta_min(3));
    return Status::ok;
  }

  Status check_taus(double dt, Diagnostic* diag) const noexcept {
    for (int i = 0; i < 3; ++i) {
      const double tau = filter_time_constants(i);
      if (Status s = check_positive(tau, kFilterTimeConstantNames[i], diag); s != Status::ok) return s;
      if (tau < dt)
        return fail(diag, Status::tau_below_dt, "%s = %g s is below the sample period dt = %g s", kFilterTimeConstantNames[i], tau,
                    dt);
    }
    return Status::ok;
  }
};

/// What a controller needs besides its gains: the sample period and the
/// nominal plant model (the baselines' known parameters; ADSC ignores it).
struct ControllerSetup {
  double dt = 1e-3;         ///< sample period [s] > 0
  PlantParams model{};      ///< nominal I, J, K, Mgl
  ControllerConfig controller{};
  /// The full-state input is the plant's exact state (a simulation feeding
  /// its own state), not a sensor: the jump check is skipped for it (the
  /// non-finite check stays). ClosedLoop sets it; the C API never does.
  bool full_state_is_exact = false;

  Status validate(Diagnostic* diag) const noexcept {
    if (Status s = check_positive(dt, "simulation.dt", diag); s != Status::ok) return s;
    if (Status s = model.validate(diag); s != Status::ok) return s;
    return controller.validate(dt, diag);
  }
};

}  // namespace flexjoint
