// The floor: the ADSC closed loop written by hand as plain scalar code, the
// way a minimal firmware loop would be: no Eigen, no status, no divergence
// check, no plant-change schedule, no logging, one sine term in the
// reference, d = 0, one RK4 sub-step, the K-filter sin y shared with the first
// RK4 stage (in the library the controller and the plant are separate
// objects, so each computes it). Same algorithm and order of operations as
// the library (see adsc.hpp, kfilters.hpp, lowpass.hpp, plant.hpp); the
// benchmark checks that it reproduces ClosedLoop's trajectory.
#pragma once

#include <cmath>
#include <unsupported/Eigen/MatrixFunctions>

#include "flexjoint/flexjoint.hpp"

namespace fjbench {

class MinimalAdscLoop {
 public:
  explicit MinimalAdscLoop(const flexjoint::SimConfig& c) {
    flexjoint::KFilters kf;
    flexjoint::Diagnostic diag;
    (void)kf.configure(c.controller.observer, c.dt, &diag);
    // Recover Phi, G0 k, G1 k, G0 e2, ... exactly as KFilters computes them.
    Eigen::Matrix<double, 12, 12> m = Eigen::Matrix<double, 12, 12>::Zero();
    m.block<4, 4>(0, 0) = c.controller.observer.a0() * c.dt;
    m.block<4, 4>(0, 4) = flexjoint::Mat4::Identity() * c.dt;
    m.block<4, 4>(4, 8) = flexjoint::Mat4::Identity();
    const Eigen::Matrix<double, 12, 12> e = m.exp();
    const flexjoint::Mat4 g0 = e.block<4, 4>(0, 4), g1 = e.block<4, 4>(0, 8);
    const flexjoint::Vec4 g0k = g0 * c.controller.observer.gains, g1k = g1 * c.controller.observer.gains;
    for (int i = 0; i < 4; ++i) {
      for (int j = 0; j < 4; ++j) phi_[i][j] = kf.transition()(i, j);
      g0k_[i] = g0k(i);
      g1k_[i] = g1k(i);
      g0e2_[i] = g0(i, 1);
      g1e2_[i] = g1(i, 1);
      g0e4_[i] = g0(i, 3);
      g1e4_[i] = g1(i, 3);
      k_[i] = c.controller.observer.gains(i);
      l_[i] = c.controller.surface_gains(i);
      const double le = 0.5 * c.dt * c.controller.adaptation_gains(i) * c.controller.leakage;
      decay_[i] = (1.0 - le) / (1.0 + le);
      gain_[i] = 0.5 * c.dt * c.controller.adaptation_gains(i) / (1.0 + le);
    }
    for (int i = 0; i < 3; ++i) {
      const double r = c.dt / c.controller.filter_time_constants(i);
      const double one_minus_a = -std::expm1(-r);
      fa_[i] = 1.0 - one_minus_a;
      fc0_[i] = one_minus_a;
      fc1_[i] = 1.0 - one_minus_a / r;
      finv_tau_[i] = 1.0 / c.controller.filter_time_constants(i);
    }
    dt_ = c.dt;
    h6_ = c.dt / 6.0;
    amp_ = c.reference.amplitude[0];
    freq_ = c.reference.frequency[0];
    phase_ = c.reference.phase[0];
    kstiff_ = c.plant.stiffness;
    mgl_ = c.plant.gravity_torque;
    inv_i_ = 1.0 / c.plant.link_inertia;
    inv_j_ = 1.0 / c.plant.motor_inertia;
    for (int i = 0; i < 4; ++i) x0_[i] = c.x0(i);
    theta0_ = c.controller.theta0;
    reset();
  }

  void reset() {
    for (int i = 0; i < 4; ++i) {
      x_[i] = x0_[i];
      theta_[i] = theta0_(i);
      g_prev_[i] = 0.0;
      for (int j = 0; j < 5; ++j) xi_[i][j] = 0.0;
    }
    k_index_ = 0;
    u_prev_ = 0.0;
  }

  /// One sample; returns u_k.
  double step() {
    const double t = static_cast<double>(k_index_) * dt_;
    const double arg = freq_ * t + phase_;
    const double yd = amp_ * std::sin(arg);
    const double yd_dot = freq_ * (amp_ * std::cos(arg));
    const double y = x_[0];
    const double sy = std::sin(y);
    const bool first = k_index_ == 0;
    if (first) {
      y_prev_ = y;
      sin_prev_ = sy;
    } else {
      const double dy = y - y_prev_, ds = sy - sin_prev_;
      double n[4][5];
      for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 5; ++j)
          n[i][j] = phi_[i][0] * xi_[0][j] + phi_[i][1] * xi_[1][j] + phi_[i][2] * xi_[2][j] +
                    phi_[i][3] * xi_[3][j];
      for (int i = 0; i < 4; ++i) {
        xi_[i][0] = n[i][0] + (g0k_[i] * y_prev_ + g1k_[i] * dy);
        xi_[i][1] = n[i][1] - (g0e2_[i] * y_prev_ + g1e2_[i] * dy);
        xi_[i][2] = n[i][2] - (g0e2_[i] * sin_prev_ + g1e2_[i] * ds);
        xi_[i][3] = n[i][3] - (g0e4_[i] * sin_prev_ + g1e4_[i] * ds);
        xi_[i][4] = n[i][4] + g0e4_[i] * u_prev_;
      }
      y_prev_ = y;
      sin_prev_ = sy;
    }
    const double s1 = y - yd;
    const double psi[4] = {xi_[1][1], xi_[1][2], xi_[1][3], l_[0] * s1 + xi_[1][0] - yd_dot};
    double v2_bar = 0.0;
    for (int i = 0; i < 4; ++i) {
      const double g = psi[i] * s1;
      if (!first) theta_[i] = decay_[i] * theta_[i] + gain_[i] * (g_prev_[i] + g);
      g_prev_[i] = g;
    }
    v2_bar = -(theta_[0] * psi[0] + theta_[1] * psi[1] + theta_[2] * psi[2] + theta_[3] * psi[3]);
    const double v1 = xi_[0][4];
    const double vb0 = filter(0, v2_bar, first);
    const double s2 = xi_[1][4] - fx_[0];
    const double v3_bar = -l_[1] * s2 + k_[1] * v1 + vb0;
    const double vb1 = filter(1, v3_bar, first);
    const double s3 = xi_[2][4] - fx_[1];
    const double v4_bar = -l_[2] * s3 + k_[2] * v1 + vb1;
    const double vb2 = filter(2, v4_bar, first);
    const double s4 = xi_[3][4] - fx_[2];
    const double u = -l_[3] * s4 + k_[3] * v1 + vb2;

    // RK4, u held, d = 0; the first stage reuses sin y.
    double k1[4], k2[4], k3[4], k4[4], xs[4];
    rhs(x_, sy, u, k1);
    for (int i = 0; i < 4; ++i) xs[i] = x_[i] + (0.5 * dt_) * k1[i];
    rhs(xs, std::sin(xs[0]), u, k2);
    for (int i = 0; i < 4; ++i) xs[i] = x_[i] + (0.5 * dt_) * k2[i];
    rhs(xs, std::sin(xs[0]), u, k3);
    for (int i = 0; i < 4; ++i) xs[i] = x_[i] + dt_ * k3[i];
    rhs(xs, std::sin(xs[0]), u, k4);
    for (int i = 0; i < 4; ++i) x_[i] += h6_ * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
    u_prev_ = u;
    ++k_index_;
    return u;
  }

  const double* state() const { return x_; }

 private:
  // Returns the rate x'_k = (w_k - x_k)/tau of filter i after feeding w.
  double filter(int i, double w, bool first) {
    if (first) {
      fx_[i] = w;
    } else {
      fx_[i] = fa_[i] * fx_[i] + fc0_[i] * fw_[i] + fc1_[i] * (w - fw_[i]);
    }
    fw_[i] = w;
    return (fw_[i] - fx_[i]) * finv_tau_[i];
  }

  void rhs(const double* x, double sin_x0, double u, double* dx) const {
    const double spring = kstiff_ * (x[0] - x[2]);
    dx[0] = x[1];
    dx[1] = -(mgl_ * sin_x0 + spring) * inv_i_;
    dx[2] = x[3];
    dx[3] = (u + spring - 0.0) * inv_j_;
  }

  double phi_[4][4], g0k_[4], g1k_[4], g0e2_[4], g1e2_[4], g0e4_[4], g1e4_[4];
  double k_[4], l_[4], decay_[4], gain_[4];
  double fa_[3], fc0_[3], fc1_[3], finv_tau_[3], fx_[3] = {0, 0, 0}, fw_[3] = {0, 0, 0};
  double dt_, h6_, amp_, freq_, phase_, kstiff_, mgl_, inv_i_, inv_j_;
  double x0_[4];
  flexjoint::Vec4 theta0_;
  double x_[4], xi_[4][5], theta_[4], g_prev_[4];
  double y_prev_ = 0.0, sin_prev_ = 0.0, u_prev_ = 0.0;
  long k_index_ = 0;
};

}  // namespace fjbench
