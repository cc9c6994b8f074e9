"""Adaptive output-feedback controller (kind "aof"), the NumPy reference of
cpp/include/flexjoint/aof.hpp (same sampled algorithm, same order of
operations; the two agree to ~1e-9, see python/tests/test_aof.py).

Equations (y = q1 measured, y_d the controller's reference, theta =
[I + J, Mgl J / K, Mgl, I J / K] = [a1/b0, a2/b0, a3/b0, 1/b0]):

  plant, flat in y:   theta4 y'''' + theta1 y'' + theta2 (sin y)'' + theta3 sin y = u - d

  1. feedforward (certainty equivalence, at t + h/2 for the zero-order hold):
       u_ff = theta_hat1 y_d'' + theta_hat2 (cos y_d y_d'' - sin y_d y_d'^2)
              + theta_hat3 sin y_d + theta_hat4 y_d''''
  2. extended-state observer of the tracking error e = y - y_d, a chain of four
     integrators plus the lumped term sigma (disturbance, model error):
       eps' = A5 eps + e4 v + L (e - eps1),   L from (s + w_o)^5,
     exact discretization for e linear between samples and v held;
  3. feedback in normalized units (pole placement (s + w_c)^4 on the chain),
     scheduled by theta_hat4 = 1/b0_hat:
       v = -(k . eps[0:4] + eps5),   u = u_ff + theta_hat4 v,
     clamped to the torque limit; the observer is driven by the applied
     v_app = (u_app - u_ff) / theta_hat4 (anti-windup);
  4. modular estimator on the filtered regression (swapping): with
     F(s) = lambda^4 / (s + lambda)^4,
       F[u] = theta^T phi - F[d],  phi = [s^2 F[y], s^2 F[sin y], F[sin y], s^4 F[y]],
     recursive least squares with forgetting (time constant T_f), a dead zone
     on the prediction error, a bounded covariance and projection onto the
     theta box. It never reads the tracking error (decoupled from the loop).
"""
from __future__ import annotations

import math

import numpy as np

from .sampled import expm


def _chain_gains(w: float, n: int) -> np.ndarray:
    """Coefficients c_1..c_n of (s + w)^n = s^n + c_1 s^(n-1) + ... + c_n."""
    return np.array([math.comb(n, i) * w ** i for i in range(1, n + 1)])


class AofController:
    """Same state and step as flexjoint::Aof (aof.hpp)."""

    def __init__(self, ctrl: dict, h: float, bounds):
        self.h = h
        g = ctrl["aof"]
        wc, wo = g["bandwidth"], g["observer_bandwidth"]
        lam = g["regressor_bandwidth"]
        # state feedback on the chain: y'''' = v, poles (s + wc)^4: v = -(c4 e + c3 e' + c2 e'' + c1 e''')
        c = _chain_gains(wc, 4)
        self.kfb = np.array([c[3], c[2], c[1], c[0]])
        # observer: extended K-filters, A0 = A5 - L e1^T with characteristic polynomial (s + wo)^5
        L = _chain_gains(wo, 5)
        ao = np.zeros((5, 5))
        for i in range(4):
            ao[i, i + 1] = 1.0
        ao[:, 0] = -L
        m = np.zeros((15, 15))
        m[0:5, 0:5] = ao * h
        m[0:5, 5:10] = np.eye(5) * h
        m[5:10, 10:15] = np.eye(5)
        e = expm(m)
        self.ophi, g0, g1 = e[0:5, 0:5], e[0:5, 5:10], e[0:5, 10:15]
        self.og0l, self.og1l = g0 @ L, g1 @ L
        self.og0e2, self.og1e2, self.og0e4, self.og1e4 = g0[:, 1], g1[:, 1], g0[:, 3], g1[:, 3]
        a0_inv = np.linalg.inv(ao)
        self.rest_l, self.rest_e2, self.rest_e4 = -a0_inv @ L, a0_inv[:, 1], a0_inv[:, 3]
        # regression filter lambda^4/(s+lambda)^4, controllable canonical form
        cl = _chain_gains(lam, 4)
        self.lam4 = cl[3]
        self.fc = np.array([cl[3], cl[2], cl[1], cl[0]])  # x4' = lam^4 w - fc . x
        ac = np.zeros((4, 4))
        for i in range(3):
            ac[i, i + 1] = 1.0
        ac[3, :] = -self.fc
        m = np.zeros((6, 6))
        m[0:4, 0:4] = ac * h
        m[3, 4] = self.lam4 * h
        m[4, 5] = 1.0
        e = expm(m)
        self.fphi, self.fg0, self.fg1 = e[0:4, 0:4], e[0:4, 4].copy(), e[0:4, 5].copy()
        tf = g["forgetting_time"]
        self.mu = math.exp(-h / tf) if math.isfinite(tf) else 1.0
        self.dead_zone = g["dead_zone"]
        self.p0 = np.diag(np.asarray(g["covariance"], dtype=float))
        self.p_trace_max = float(np.sum(g["covariance"]))
        self.theta0 = np.asarray(ctrl["theta0"], dtype=float)
        self.th_min = np.array([b[0] for b in bounds], dtype=float)
        self.th_max = np.array([b[1] for b in bounds], dtype=float)
        self.limit = math.inf if ctrl["torque_limit"] is None else ctrl["torque_limit"]
        self.reset()

    def reset(self):
        self.first = True
        self.theta = np.minimum(np.maximum(self.theta0, self.th_min), self.th_max)
        self.P = self.p0.copy()
        self.xi = np.zeros((5, 5))  # columns: omega, phi1, phi2, phi3, v (5-vectors)
        self.fx = np.zeros((4, 3))  # columns: F[y], F[sin y], F[u] and their derivatives
        self.y_prev = self.s_prev = self.u_prev = 0.0
        self.flags = 0
        self.zeta = np.zeros(5)

    def estimate(self, a1, a2, a3, b0):
        """Canonical state estimate z_hat (4) with the given parameters."""
        xi = self.xi
        return (xi[:, 0] + a1 * xi[:, 1] + a2 * xi[:, 2] + a3 * xi[:, 3] + b0 * xi[:, 4])[0:4]

    def step(self, y, yd, yd_ahead):
        """u_k from y_k, y_d derivatives 0..3 at t_k and 0..4 at t_k + h/2."""
        sy = math.sin(y)
        if self.first:
            # observer: the joint at rest at y, no disturbance, for every parameter value;
            # regression filters at rest (u = 0)
            self.xi = np.zeros((5, 5))
            self.xi[0, 0], self.xi[2, 1], self.xi[2, 2] = y, y, sy
            self.fx = np.zeros((4, 3))
            self.fx[0, 0], self.fx[0, 1] = y, sy
        else:
            dy, ds = y - self.y_prev, sy - self.s_prev
            xi = self.ophi @ self.xi
            xi[:, 0] += self.og0l * self.y_prev + self.og1l * dy
            xi[:, 1] -= self.og0e2 * self.y_prev + self.og1e2 * dy
            xi[:, 2] -= self.og0e2 * self.s_prev + self.og1e2 * ds
            xi[:, 3] -= self.og0e4 * self.s_prev + self.og1e4 * ds
            xi[:, 4] += self.og0e4 * self.u_prev
            self.xi = xi
            w_prev = np.array([self.y_prev, self.s_prev, self.u_prev])
            dw = np.array([dy, ds, 0.0])
            self.fx = self.fphi @ self.fx + np.outer(self.fg0, w_prev) + np.outer(self.fg1, dw)
        self.y_prev, self.s_prev = y, sy
        fy, fs, fu = self.fx[:, 0], self.fx[:, 1], self.fx[:, 2]
        phi = np.array([fy[2], fs[2], fs[0], self.lam4 * y - self.fc @ fy])
        self.flags = 0
        if not self.first:
            err = fu[0] - self.theta @ phi
            if abs(err) > self.dead_zone:
                err -= math.copysign(self.dead_zone, err)
                pphi = self.P @ phi
                gain = pphi / (self.mu + phi @ pphi)
                self.theta = self.theta + gain * err
                self.P = (self.P - np.outer(gain, pphi)) / self.mu
                tr = np.trace(self.P)
                if tr > self.p_trace_max:
                    self.P *= self.p_trace_max / tr
            projected = np.minimum(np.maximum(self.theta, self.th_min), self.th_max)
            if np.any(projected != self.theta):
                self.flags |= 2
            self.theta = projected
        th = self.theta
        th4 = th[3]
        b0 = 1.0 / th4
        a1, a2, a3 = th[0] * b0, th[1] * b0, th[2] * b0
        xi = self.xi
        z = xi[:, 0] + a1 * xi[:, 1] + a2 * xi[:, 2] + a3 * xi[:, 3] + b0 * xi[:, 4]
        self.zeta = z
        # flat-output derivatives from the estimate
        s1, c1 = math.sin(z[0]), math.cos(z[0])
        y2 = z[2] - a1 * z[0] - a2 * s1
        y3 = z[3] - a1 * z[1] - a2 * c1 * z[1]
        eps = np.array([z[0] - yd[0], z[1] - yd[1], y2 - yd[2], y3 - yd[3]])
        sd, cd = math.sin(yd[0]), math.cos(yd[0])
        model = (th[0] * eps[2] + th[1] * ((c1 * y2 - s1 * z[1] * z[1]) - (cd * yd[2] - sd * yd[1] * yd[1]))
                 + th[2] * (s1 - sd))
        d0, d1, d2, _, d4 = yd_ahead
        sa, ca = math.sin(d0), math.cos(d0)
        u_ff = th[0] * d2 + th[1] * (ca * d2 - sa * d1 * d1) + th[2] * sa + th[3] * d4
        command = u_ff + model - th4 * (self.kfb @ eps + z[4])
        applied = min(max(command, -self.limit), self.limit)
        if applied != command:
            self.flags |= 1
        self.first = False
        self.u_prev = applied
        return applied
