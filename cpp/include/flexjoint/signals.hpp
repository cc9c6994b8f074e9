// flexjoint: time signals used by the loop: a sum of sines (reference y_d and
// open-loop input) with its derivatives, and the disturbance torque d(t).
#pragma once

#include <cmath>
#include <cstdint>

#include "flexjoint/kinds.def"
#include "flexjoint/types.hpp"
#include "flexjoint/validation.hpp"

namespace flexjoint {

/// s(t) = sum_j A_j sin(w_j t + p_j). Default: sin t.
struct SineSum {
  int n_terms = 1;
  double amplitude[kMaxSineTerms] = {1.0};  ///< signal units
  double frequency[kMaxSineTerms] = {1.0};  ///< rad/s
  double phase[kMaxSineTerms] = {0.0};      ///< rad

  Status validate(const char* name, Diagnostic* diag) const noexcept {
    if (n_terms < 0 || n_terms > kMaxSineTerms)
      return fail(diag, Status::out_of_range, "%s: number of terms must be 0..%d (got %d)", name,
                  kMaxSineTerms, n_terms);
    for (int j = 0; j < n_terms; ++j) {
      const double* fields[3] = {amplitude, frequency, phase};
      const char* names[3] = {"amplitudes", "frequencies", "phases"};
      for (int f = 0; f < 3; ++f) {
        if (!std::isfinite(fields[f][j]))
          return fail(diag, Status::not_finite, "%s.%s[%d] must be finite (got %g)", name, names[f], j,
                      fields[f][j]);
      }
    }
    return Status::ok;
  }

  /// Every |frequency| at most the Nyquist frequency pi/dt of the sample
  /// period (a faster term aliases: the sampled loop cannot represent it).
  Status validate_nyquist(const char* name, double dt, Diagnostic* diag) const noexcept {
    const double nyquist = 3.14159265358979323846 / dt;
    for (int j = 0; j < n_terms && j < kMaxSineTerms; ++j) {
      if (std::fabs(frequency[j]) > nyquist)
        return fail(diag, Status::out_of_range,
                    "%s.frequencies[%d] = %g rad/s is above the Nyquist frequency pi/dt = %g rad/s of "
                    "simulation.dt = %g s",
                    name, j, frequency[j], nyquist, dt);
    }
    return Status::ok;
  }

  /// s(t). Real-time safe.
  double value(double t) const noexcept {
    double s = 0.0;
    for (int j = 0; j < n_terms; ++j) s += amplitude[j] * std::sin(frequency[j] * t + phase[j]);
    return s;
  }

  /// d[m] = d^m s / dt^m for m = 0..order (order <= 4). One sin and one cos
  /// per term. Real-time safe.
  void derivatives(double t, int order, double* d) const noexcept {
    for (int m = 0; m <= order; ++m) d[m] = 0.0;
    for (int j = 0; j < n_terms; ++j) {
      const double w = frequency[j];
      const double arg = w * t + phase[j];
      const double s = amplitude[j] * std::sin(arg);
      d[0] += s;
      if (order < 1) continue;
      const double c = amplitude[j] * std::cos(arg);
      const double w2 = w * w;
      d[1] += w * c;
      if (order >= 2) d[2] -= w2 * s;
      if (order >= 3) d[3] -= w2 * w * c;
      if (order >= 4) d[4] += w2 * w2 * s;
    }
  }
};

/// Start-up transition of the reference from the measured initial angle:
///   y_r(t) = y_d(t) + e0 phi1(t/T) + e1 T phi2(t/T),
///   phi1(s) = (1 + s) e^{-s},  phi2(s) = s e^{-s},
/// with e0 = y(0) - y_d(0) and e1 = 0 - y_d'(0) (the joint is taken to start at
/// rest), so y_r(0) = y(0), y_r'(0) = 0 and y_r -> y_d with time constant T.
/// The controller then starts with zero tracking error instead of a 0.5 rad
/// step, which is what asks for thousands of N m. T = 0 disables it.
/// d^m/ds^m [(1 + s) e^{-s}] = (-1)^m (1 + s - m) e^{-s},
/// d^m/ds^m [s e^{-s}]       = (-1)^m (s - m) e^{-s}.
class ReferenceTransition {
 public:
  Status configure(double time_constant, Diagnostic* diag) noexcept {
    if (Status s = check_non_negative(time_constant, "reference.transition_time", diag); s != Status::ok) return s;
    time_constant_ = time_constant;
    return Status::ok;
  }

  /// Record the start: y0 = the first measured angle, yd = y_d derivatives at t = 0.
  void start(double y0, const double* yd) noexcept {
    e0_ = y0 - yd[0];
    e1_ = -yd[1];
  }

  /// Add the transition's derivatives 0..order (<= 4) at time t to d. Real-time safe.
  void apply(double t, int order, double* d) const noexcept {
    if (time_constant_ <= 0.0) return;
    const double s = t / time_constant_;
    if (s > 700.0) return;  // e^{-s} underflows: the transition is over
    const double decay = std::exp(-s);
    double scale = 1.0;  // (-1/T)^m
    for (int m = 0; m <= order; ++m) {
      d[m] += scale * decay * (e0_ * (1.0 + s - m) + e1_ * time_constant_ * (s - m));
      scale *= -1.0 / time_constant_;
    }
  }

  double time_constant() const noexcept { return time_constant_; }

 private:
  double time_constant_ = 0.0;
  double e0_ = 0.0, e1_ = 0.0;
};

/// The disturbance kinds (one list: kinds.def).
enum class DisturbanceKind : std::int32_t {
#define FJ_X(C, name, text, value, doc) name = value,
  FJ_DISTURBANCE_KIND_LIST(FJ_X)
#undef FJ_X
};

/// The disturbance kinds' configuration values, in the order of their values.
inline constexpr const char* kDisturbanceKindNames[] = {
#define FJ_X(C, name, text, value, doc) text,
    FJ_DISTURBANCE_KIND_LIST(FJ_X)
#undef FJ_X
};

/// Disturbance torque d(t) [N m] of eq. (1): sine d = A sin(w t), step d = A for t >= t_s.
struct Disturbance {
  DisturbanceKind kind = DisturbanceKind::none;
  double amplitude = 0.0;  ///< N m
  double frequency = 1.0;  ///< rad/s
  double step_time = 0.0;  ///< s

  Status validate(Diagnostic* diag) const noexcept {
    if (static_cast<std::uint32_t>(kind) >= sizeof(kDisturbanceKindNames) / sizeof(kDisturbanceKindNames[0]))
      return fail_choice(diag, "disturbance.kind", static_cast<int>(kind), kDisturbanceKindNames);
    if (Status s = check_finite(amplitude, "disturbance.amplitude", diag); s != Status::ok) return s;
    if (Status s = check_finite(frequency, "disturbance.frequency", diag); s != Status::ok) return s;
    return check_finite(step_time, "disturbance.step_time", diag);
  }

  double value(double t) const noexcept {
    switch (kind) {
      case DisturbanceKind::sine: return amplitude * std::sin(frequency * t);
      case DisturbanceKind::step: return t >= step_time ? amplitude : 0.0;
      case DisturbanceKind::none: break;
    }
    return 0.0;
  }
};

}  // namespace flexjoint
