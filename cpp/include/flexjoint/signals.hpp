// flexjoint: time signals used by the loop: a sum of sines (reference y_d and
// open-loop input) with its derivatives, and the disturbance torque d(t).
#pragma once

#include <cmath>
#include <cstdint>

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
      if (!std::isfinite(amplitude[j]) || !std::isfinite(frequency[j]) || !std::isfinite(phase[j]))
        return fail(diag, Status::not_finite, "%s: term %d has a non-finite amplitude, frequency or phase",
                    name, j);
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

enum class DisturbanceKind : std::int32_t { none = 0, sine = 1, step = 2 };

/// Disturbance torque d(t) [N m] of eq. (1): sine d = A sin(w t), step d = A for t >= t_s.
struct Disturbance {
  DisturbanceKind kind = DisturbanceKind::none;
  double amplitude = 0.0;  ///< N m
  double frequency = 1.0;  ///< rad/s
  double step_time = 0.0;  ///< s

  Status validate(Diagnostic* diag) const noexcept {
    if (kind != DisturbanceKind::none && kind != DisturbanceKind::sine && kind != DisturbanceKind::step)
      return fail(diag, Status::bad_kind, "disturbance.kind must be none, sine or step (got %d)",
                  static_cast<int>(kind));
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
