// flexjoint firmware test: the ADSC controller in Scalar (float on the
// Cortex-M4F, double or float on the host) against the firmware's own plant.
//
// Everything a run needs is here, so the target and the host run the same
// code: the plant (eq. 1, classic RK4 in double, one step per 1 ms sample,
// torque held), the encoder (Gaussian noise of 1e-4 rad from a seeded
// xorshift64* + Box-Muller, then 65536 counts/rev quantization), the
// reference sin t with the library's start-up transition, and the shipped
// tracking gains (python/flexjoint/configs/recommended.toml). The plant and
// the encoder are double in every build: only the controller's scalar
// changes, so the float/double difference is the controller's.
//
// No heap, no exceptions, no stdio: the caller gives a sink that receives
// text lines.
#pragma once

#include <cmath>
#include <cstdint>

#include "flexjoint/adsc.hpp"
#include "flexjoint/signals.hpp"

namespace fjfw {

inline constexpr int kSteps = 10000;       ///< 10 s at 1 kHz
inline constexpr double kDt = 1e-3;        ///< s
inline constexpr int kTraceEvery = 10;     ///< one trace line per 10 samples
inline constexpr double kSettleTime = 3.0; ///< tracking is judged for t >= 3 s
inline constexpr double kTrackLimit = 0.01;  ///< rad

/// The recommended practical ADSC (configs/recommended.toml, [controller]).
inline flexjoint::ControllerConfig recommended_controller() noexcept {
  using flexjoint::Vec3;
  using flexjoint::Vec4;
  flexjoint::ControllerConfig c;
  c.kind = flexjoint::ControllerKind::adsc;
  c.torque_limit = 20.0;
  c.theta0 = Vec4(1.0, 0.0625, 2.5, 0.0125);
  c.theta_min = Vec4(1.0, 0.0625, 2.5, 0.0125);
  c.theta_max = Vec4(4.0, 0.25, 10.0, 0.05);
  c.kfilter_init = flexjoint::KFilterInit::rest;
  c.robust_term = 0.0;
  c.observer.gains = Vec4(47.6115, 828.529, 6245.09, 17204.9);
  c.surface_gains = Vec4(1.79697, 23.8789, 5.56362, 3.28321);
  c.filter_time_constants = Vec3(0.0111021, 0.017592, 0.0109256);
  c.adaptation_gains = Vec4(273.644, 7463.9, 166928, 0.0205992);
  c.leakage = 0.0;
  return c;
}
inline constexpr double kTransitionTime = 0.490562;  ///< [reference] transition_time

/// Single-link flexible joint, eq. (1)-(2): I = J = 1, K = 40, Mgl = 5.
struct Plant {
  double I = 1.0, J = 1.0, K = 40.0, Mgl = 5.0;
  double x[4] = {0.5, 0.0, 0.0, 0.0};

  void f(const double* s, double u, double* d) const noexcept {
    const double spring = K * (s[0] - s[2]);
    d[0] = s[1];
    d[1] = -(Mgl * std::sin(s[0]) + spring) / I;
    d[2] = s[3];
    d[3] = (u + spring) / J;
  }
  void step(double u, double h) noexcept {
    double k1[4], k2[4], k3[4], k4[4], t[4];
    f(x, u, k1);
    for (int i = 0; i < 4; ++i) t[i] = x[i] + 0.5 * h * k1[i];
    f(t, u, k2);
    for (int i = 0; i < 4; ++i) t[i] = x[i] + 0.5 * h * k2[i];
    f(t, u, k3);
    for (int i = 0; i < 4; ++i) t[i] = x[i] + h * k3[i];
    f(t, u, k4);
    for (int i = 0; i < 4; ++i) x[i] += h / 6.0 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
  }
};

/// Encoder: q1 + N(0, 1e-4^2), quantized to 65536 counts per revolution.
struct Encoder {
  std::uint64_t state = 0x9E3779B97F4A7C15ULL;
  double spare = 0.0;
  bool has_spare = false;
  double noise_std = 1e-4;
  double delta = 6.283185307179586 / 65536.0;

  double uniform() noexcept {  // xorshift64*, 53 bits, in (0, 1)
    state ^= state >> 12;
    state ^= state << 25;
    state ^= state >> 27;
    const std::uint64_t r = state * 2685821657736338717ULL;
    return (static_cast<double>(r >> 11) + 0.5) * 0x1.0p-53;
  }
  double gaussian() noexcept {
    if (has_spare) {
      has_spare = false;
      return spare;
    }
    const double r = std::sqrt(-2.0 * std::log(uniform()));
    const double a = 6.283185307179586 * uniform();
    spare = r * std::sin(a);
    has_spare = true;
    return r * std::cos(a);
  }
  double read(double q1) noexcept {
    const double a = q1 + noise_std * gaussian();
    return std::floor(a / delta + 0.5) * delta;
  }
};

/// What a run measured.
struct Result {
  int status = 0;             ///< 0 ok, else the first non-ok flexjoint::Status of configure/step
  int steps = 0;              ///< samples run
  int nonfinite = 0;          ///< samples with a non-finite u or state
  int saturated = 0;          ///< samples with u at the torque limit
  double max_err_after = 0.0; ///< max |q1 - y_d| for t >= kSettleTime [rad]
  double rms_err_after = 0.0; ///< RMS of q1 - y_d for t >= kSettleTime [rad]
  double max_abs_u = 0.0;     ///< N m
  double q1_end = 0.0;        ///< rad
  bool tracks() const noexcept {
    return status == 0 && nonfinite == 0 && steps == kSteps && max_err_after < kTrackLimit;
  }
};

/// Writes `v` as 16 hex digits of its IEEE-754 double bits (exact, and no
/// floating-point printf needed on the target). `out` has >= 17 chars.
inline void hex_bits(double v, char* out) noexcept {
  std::uint64_t b = 0;
  static_assert(sizeof(b) == sizeof(v), "double is 64 bits");
  __builtin_memcpy(&b, &v, sizeof(b));
  for (int i = 15; i >= 0; --i) {
    out[i] = "0123456789abcdef"[b & 15u];
    b >>= 4;
  }
  out[16] = '\0';
}

/// Writes "trace <k> <q1 bits> <u bits>" in `out` (>= 48 chars).
inline void format_trace(int k, double q1, double u, char* out) noexcept {
  char* p = out;
  for (const char* w = "trace "; *w != '\0'; ++w) *p++ = *w;
  int digits[12], nd = 0;
  do {
    digits[nd++] = k % 10;
    k /= 10;
  } while (k > 0);
  while (nd > 0) *p++ = static_cast<char>('0' + digits[--nd]);
  *p++ = ' ';
  hex_bits(q1, p);
  p += 16;
  *p++ = ' ';
  hex_bits(u, p);
  p += 16;
  *p = '\0';
}

/// Installs the recommended gains for dt = kDt: 0 or the negative status
/// (message in diag). Not real-time (it computes the K-filter discretization).
template <typename Scalar>
int configure(flexjoint::AdscT<Scalar>& controller, flexjoint::Diagnostic* diag) noexcept {
  return static_cast<int>(controller.configure(recommended_controller(), kDt, diag));
}

/// Runs kSteps samples of a configured controller; on_sample(k, q1, u) is
/// called at every sample (q1 = plant angle at t_k, u = the torque computed
/// from y_k and held over [t_k, t_k + dt), as double). `controller` lives
/// where the caller wants it (static memory on the target).
template <typename Scalar, typename OnSample>
Result run_configured(flexjoint::AdscT<Scalar>& controller, OnSample&& on_sample) noexcept {
  Result r;
  flexjoint::Diagnostic diag_storage;
  flexjoint::Diagnostic* diag = &diag_storage;
  controller.reset();
  Plant plant;
  Encoder encoder;
  flexjoint::SineSum reference;  // sin t
  flexjoint::ReferenceTransition transition;
  (void)transition.configure(kTransitionTime, diag);
  double sum_sq = 0.0;
  int n_after = 0;
  for (int k = 0; k < kSteps; ++k) {
    const double t = k * kDt;
    const double y = encoder.read(plant.x[0]);
    double yd[2];
    reference.derivatives(t, 1, yd);
    if (k == 0) transition.start(y, yd);
    transition.apply(t, 1, yd);
    Scalar u = Scalar(0);
    const flexjoint::Status s =
        controller.step(static_cast<Scalar>(y), static_cast<Scalar>(yd[0]), static_cast<Scalar>(yd[1]), &u);
    if (s != flexjoint::Status::ok && r.status == 0) r.status = static_cast<int>(s);
    const double ud = static_cast<double>(u);
    if (!std::isfinite(ud) || !std::isfinite(plant.x[0])) ++r.nonfinite;
    if (controller.flags() & flexjoint::AdscT<Scalar>::kFlagSaturated) ++r.saturated;
    const double e = plant.x[0] - reference.value(t);  // error against the user's y_d
    if (t >= kSettleTime - 1e-9) {
      r.max_err_after = std::fmax(r.max_err_after, std::fabs(e));
      sum_sq += e * e;
      ++n_after;
    }
    r.max_abs_u = std::fmax(r.max_abs_u, std::fabs(ud));
    on_sample(k, plant.x[0], ud);
    plant.step(ud, kDt);
    ++r.steps;
  }
  r.rms_err_after = n_after > 0 ? std::sqrt(sum_sq / n_after) : 0.0;
  r.q1_end = plant.x[0];
  return r;
}

/// configure() then run_configured(); a configure failure is in r.status and `diag`.
template <typename Scalar, typename OnSample>
Result run(flexjoint::AdscT<Scalar>& controller, OnSample&& on_sample, flexjoint::Diagnostic* diag) noexcept {
  if (const int s = configure(controller, diag); s != 0) {
    Result r;
    r.status = s;
    return r;
  }
  return run_configured(controller, on_sample);
}

/// "result status=.. steps=.. nonfinite=.. saturated=.. max_err_bits=.. rms_err_bits=.. max_u_bits=..
/// q1_end_bits=.. tracks=0|1" in `out` (>= 200 chars).
inline void format_result(const Result& r, char* out) noexcept {
  char* p = out;
  auto put = [&p](const char* s) {
    while (*s != '\0') *p++ = *s++;
  };
  auto put_int = [&p](int v) {
    if (v < 0) {
      *p++ = '-';
      v = -v;
    }
    int digits[12], nd = 0;
    do {
      digits[nd++] = v % 10;
      v /= 10;
    } while (v > 0);
    while (nd > 0) *p++ = static_cast<char>('0' + digits[--nd]);
  };
  auto put_bits = [&p](double v) {
    hex_bits(v, p);
    p += 16;
  };
  put("result status=");
  put_int(r.status);
  put(" steps=");
  put_int(r.steps);
  put(" nonfinite=");
  put_int(r.nonfinite);
  put(" saturated=");
  put_int(r.saturated);
  put(" max_err_bits=");
  put_bits(r.max_err_after);
  put(" rms_err_bits=");
  put_bits(r.rms_err_after);
  put(" max_u_bits=");
  put_bits(r.max_abs_u);
  put(" q1_end_bits=");
  put_bits(r.q1_end);
  put(" tracks=");
  put_int(r.tracks() ? 1 : 0);
  *p = '\0';
}

}  // namespace fjfw
