"""The least-squares parameter estimator on the filtered regression (estimator.hpp) in NumPy,
written again from the equations at the top of that header (read them there).

theta = [I + J, Mgl J/K, Mgl, I J/K] (4 entries) or with the friction terms [.., b, Fc] (6):
  F[u] = theta . phi + nu . psi(t) - F[d],  F = lambda^4 / (s + lambda)^4,
  phi  = [s^2 F[y], s^2 F[sin y], F[sin y], s^4 F[y], (s F[y], F[tanh(v / v_c)])],
  psi  = e^(-lambda t) (lambda t)^j / j!, j = 0..3, estimated during lambda t <= 15 only;
Kalman-filter least squares with P(0) = diag(10 P0, 1e6 I), a dead zone, a random walk
P0_3 h / T_f along [0, r, 1, 0, ..] (r = theta2 / theta3 of a model the caller gives),
trace(P) <= trace(P0) after the window, theta_hat the projection of theta_ls onto the box;
the information measure r_i = max(sqrt(P_ii) rms / half-width_i, sqrt(P_ii / P_ii(0))).
"""
from __future__ import annotations

import math

import numpy as np
import scipy.linalg

IDENT_LAMBDA_TIMES = 15.0
START_PRIOR = 10.0
NU_VARIANCE = 1.0e6
ERROR_RMS_TIME = 1.0


def filter_discretization(lam: float, h: float):
    """Phi, G0 (held part), G1 (ramp part) of the 4-state filter lambda^4 / (s + lambda)^4 in
    controllable canonical form, and its characteristic coefficients fc (x4' = lambda^4 w - fc . x)."""
    fc = np.array([lam ** 4, 4 * lam ** 3, 6 * lam ** 2, 4 * lam])
    a = np.zeros((4, 4))
    a[0, 1] = a[1, 2] = a[2, 3] = 1.0
    a[3, :] = -fc
    b = np.array([0.0, 0.0, 0.0, lam ** 4])
    # w(t) = w0 + (w1 - w0) t / h over the sample: augmented states [x, w0, slope*h]
    m = np.zeros((6, 6))
    m[:4, :4] = a * h
    m[:4, 4] = b * h
    m[4, 5] = 1.0
    e = scipy.linalg.expm(m)
    return e[:4, :4], e[:4, 4].copy(), e[:4, 5].copy(), fc


class EstimatorMirror:
    """Same state and step as flexjoint::EstimatorT<double, n> (n = 4 or 6)."""

    def __init__(self, n: int, h: float, *, regressor_bandwidth=5.0, forgetting_time=20.0, dead_zone=0.0,
                 covariance, theta_min, theta_max, theta0, coulomb_velocity=0.01, identified_threshold=0.1):
        assert n in (4, 6)
        self.n = n
        lam = regressor_bandwidth
        self.fphi, self.fg0, self.fg1, self.fc = filter_discretization(lam, h)
        self.lam4 = lam ** 4
        self.lam_h = lam * h
        self.drift = h / forgetting_time if math.isfinite(forgetting_time) else 0.0
        self.k_ident = math.ceil(IDENT_LAMBDA_TIMES / (lam * h))
        self.dead_zone = dead_zone
        self.p0 = np.diag(np.asarray(covariance, float))
        self.trace_max = float(np.sum(covariance))
        self.lo, self.hi = np.asarray(theta_min, float), np.asarray(theta_max, float)
        self.theta0 = np.asarray(theta0, float)
        self.vc = coulomb_velocity
        self.threshold = identified_threshold
        self.ms_gain = h / ERROR_RMS_TIME
        hw = 0.5 * (self.hi - self.lo)
        self.inv_hw = np.where(hw > 0, 1.0 / np.where(hw > 0, hw, 1.0), 0.0)
        prior = START_PRIOR * np.diag(self.p0)
        self.inv_prior = np.where(prior > 0, 1.0 / np.where(prior > 0, prior, 1.0), 0.0)
        self.reset()

    def reset(self):
        n = self.n
        self.first = True
        self.theta = np.clip(self.theta0, self.lo, self.hi)
        self.theta_ls = self.theta.copy()
        self.P = np.zeros((n + 4, n + 4))
        self.P[:n, :n] = START_PRIOR * self.p0
        self.Pn = self.P[:n, :n].copy()
        self._free_response()
        self.f = np.zeros((4, 4 if n == 6 else 3))
        self.prev = np.zeros(3)  # y, sin y, tanh(v / v_c) of the last sample
        self.ms = 0.0
        self.k = 0
        self.projected = False

    def _free_response(self):
        n = self.n
        self.nu = np.zeros(4)
        self.P[:n, n:] = 0.0
        self.P[n:, :n] = 0.0
        self.P[n:, n:] = NU_VARIANCE * np.eye(4)

    def restart(self):
        if self.k > self.k_ident:
            self.P[:self.n, :self.n] = self.Pn
        self.first = True
        self.k = 0
        self._free_response()

    def _inputs(self, y, sy, u, c):
        return np.array([y, sy, u, c] if self.n == 6 else [y, sy, u])

    def step(self, y, u_held, v, r):
        sy = math.sin(y)
        c = math.tanh(v / self.vc) if self.n == 6 else 0.0
        if self.first:
            self.f[:] = 0.0
            self.f[0, 0], self.f[0, 1] = y, sy
            if self.n == 6:
                self.f[0, 3] = c
        else:
            w = self._inputs(self.prev[0], self.prev[1], u_held, self.prev[2])
            dw = self._inputs(y - self.prev[0], sy - self.prev[1], 0.0, c - self.prev[2])
            self.f = self.fphi @ self.f + np.outer(self.fg0, w) + np.outer(self.fg1, dw)
        self.prev[:] = (y, sy, c)
        if not self.first:
            self.k += 1
            self._update(y, r)
        else:
            self.projected = False
        self.first = False
        return self.projected

    def hold(self, u_held):
        if self.first:
            return
        w = self._inputs(self.prev[0], self.prev[1], u_held, self.prev[2])
        self.f = self.fphi @ self.f + np.outer(self.fg0, w)

    def regressor(self, y):
        f = self.f
        phi = [f[2, 0], f[2, 1], f[0, 1], self.lam4 * y - self.fc @ f[:, 0]]
        if self.n == 6:
            phi += [f[1, 0], f[0, 3]]
        return np.array(phi)

    def _drift(self, p, r):
        q = self.drift * self.p0[2, 2]
        p[1, 1] += q * r * r
        p[1, 2] += q * r
        p[2, 1] += q * r
        p[2, 2] += q

    def _ls(self, err, phi, p, r):
        if not abs(err) > self.dead_zone:
            return None
        err -= math.copysign(self.dead_zone, err)
        self._drift(p, r)
        pphi = p @ phi
        g = pphi / (1.0 + phi @ pphi)
        p -= np.outer(g, pphi)
        return g * err

    def _update(self, y, r):
        n = self.n
        phi = self.regressor(y)
        target = self.f[0, 2]
        if self.k <= self.k_ident:
            lt = self.lam_h * self.k
            ex = math.exp(-lt)
            psi = np.array([ex, ex * lt, ex * lt * lt / 2.0, ex * lt ** 3 / 6.0])
            err = target - self.theta_ls @ phi - self.nu @ psi
            dx = self._ls(err, np.concatenate([phi, psi]), self.P, r)
            if dx is not None:
                self.theta_ls = self.theta_ls + dx[:n]
                self.nu = self.nu + dx[n:]
            if self.k == self.k_ident:
                self.Pn = self.P[:n, :n].copy()
        else:
            err = target - self.theta_ls @ phi
            dx = self._ls(err, phi, self.Pn, r)
            if dx is not None:
                self.theta_ls = self.theta_ls + dx
                tr = np.trace(self.Pn)
                if tr > self.trace_max:
                    self.Pn *= self.trace_max / tr
        self.ms += self.ms_gain * (err * err - self.ms)
        self.theta = np.clip(self.theta_ls, self.lo, self.hi)
        self.projected = bool(np.any(self.theta != self.theta_ls))

    def covariance(self):
        return self.Pn if self.k > self.k_ident else self.P[:self.n, :self.n]

    def relative_std(self):
        pii = np.diag(self.covariance())
        pos = np.sqrt(np.maximum(pii, 0.0))
        return np.maximum(pos * math.sqrt(self.ms) * self.inv_hw, np.sqrt(pii * self.inv_prior))

    def identified(self):
        return bool(np.all(self.relative_std() <= self.threshold))


def load_ratio(theta2: float, theta3: float) -> float:
    return theta2 / theta3 if theta3 != 0.0 else 0.0
