// flexjoint tests: an independent plant for the suites of the estimator and the dob
// controller: eq. (1) with what real joints have, written here from the equations
// (not plant.hpp), RK4 with sub-steps, the torque held over each sample:
//   I q1'' + Mgl sin q1 + K (q1 - q2) + D (q1' - q2') + b1 q1' = 0
//   J q2'' + K (q2 - q1) + D (q2' - q1') + b2 q2' + Fc tanh(q2' / vc) = tau
//   T tau' = u - tau   (first-order torque lag; T = 0: tau = u)
// and the reading: q1 or q2 plus Gaussian noise, quantized, delayed by n samples.
#pragma once

#include <cmath>
#include <cstdint>
#include <random>

namespace flexjoint_test {

struct RigParams {
  double I = 0.8, J = 0.4, K = 400.0, Mgl = 8.0;
  double D = 0.0;   ///< transmission damping [N m s/rad]
  double b1 = 0.0;  ///< link viscous [N m s/rad]
  double b2 = 0.0;  ///< motor viscous [N m s/rad]
  double Fc = 0.0;  ///< motor Coulomb [N m]
  double vc = 1e-3; ///< tanh regularization velocity [rad/s]
  double lag = 0.0; ///< torque lag T [s]
  int delay = 0;    ///< measurement delay [samples], <= 8
  int counts = 0;   ///< encoder counts per revolution (0: none)
  double noise = 0.0;
  bool motor_sensor = false;
  int substeps = 4;
};

class JointRig {
 public:
  explicit JointRig(const RigParams& p, std::uint64_t seed = 1) : p_(p), rng_(seed) {}
  double x[4] = {0.0, 0.0, 0.0, 0.0};
  double tau = 0.0;

  /// The reading at this sample (noise, quantization, delay).
  double measure() {
    double a = p_.motor_sensor ? x[2] : x[0];
    if (p_.noise > 0.0) a += p_.noise * gauss_(rng_);
    if (p_.counts > 0) {
      const double q = 6.283185307179586 / p_.counts;
      a = std::floor(a / q + 0.5) * q;
    }
    for (int i = 8; i > 0; --i) line_[i] = line_[i - 1];
    line_[0] = a;
    if (filled_ < 8) ++filled_;
    const int d = p_.delay < filled_ ? p_.delay : filled_ - 1;
    return line_[d];
  }

  /// Advance one sample of dt with u held (the lag integrated exactly: tau(t) = u + (tau0 - u) e^{-t/T}).
  void step(double u, double dt, double d = 0.0) {
    const double h = dt / p_.substeps;
    for (int s = 0; s < p_.substeps; ++s) {
      double t0 = u, tm = u, t1 = u;
      if (p_.lag > 0.0) {
        t0 = tau;
        tm = u + (tau - u) * std::exp(-0.5 * h / p_.lag);
        t1 = u + (tau - u) * std::exp(-h / p_.lag);
      }
      double k1[4], k2[4], k3[4], k4[4], y[4];
      rhs(x, t0, d, k1);
      for (int i = 0; i < 4; ++i) y[i] = x[i] + 0.5 * h * k1[i];
      rhs(y, tm, d, k2);
      for (int i = 0; i < 4; ++i) y[i] = x[i] + 0.5 * h * k2[i];
      rhs(y, tm, d, k3);
      for (int i = 0; i < 4; ++i) y[i] = x[i] + h * k3[i];
      rhs(y, t1, d, k4);
      for (int i = 0; i < 4; ++i) x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
      tau = t1;
    }
  }

  const RigParams& params() const { return p_; }

 private:
  void rhs(const double* s, double torque, double d, double* out) const {
    const double spring = p_.K * (s[0] - s[2]) + p_.D * (s[1] - s[3]);
    const double friction = p_.b2 * s[3] + p_.Fc * std::tanh(s[3] / p_.vc);
    out[0] = s[1];
    out[1] = -(p_.Mgl * std::sin(s[0]) + spring + p_.b1 * s[1]) / p_.I;
    out[2] = s[3];
    out[3] = (torque + spring - friction - d) / p_.J;
  }

  RigParams p_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> gauss_{0.0, 1.0};
  double line_[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0};
  int filled_ = 0;
};

/// Rest-to-rest degree-9 profile from a to b in T: y_d^(0..4) at time s after its start.
inline void poly9(double a, double b, double T, double t, double* yd) {
  static const double c[10] = {0, 0, 0, 0, 0, 126, -420, 540, -315, 70};
  const double s = t <= 0.0 ? 0.0 : (t >= T ? 1.0 : t / T);
  double scale = 1.0;
  for (int k = 0; k < 5; ++k) {
    double v = 0.0;  // d^k/ds^k of sum c_i s^i, Horner
    for (int i = 9; i >= k; --i) {
      double f = 1.0;
      for (int j = 0; j < k; ++j) f *= static_cast<double>(i - j);
      v = v * s + c[i] * f;
    }
    yd[k] = (k == 0 ? a : 0.0) + (b - a) * v / scale;
    scale *= T;
  }
  if (t <= 0.0 || t >= T)
    for (int k = 1; k < 5; ++k) yd[k] = 0.0;
}

}  // namespace flexjoint_test
