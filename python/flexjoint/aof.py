"""Adaptive output-feedback controller (kind "aof"), the NumPy reference of
cpp/include/flexjoint/aof.hpp: the same sampled algorithm in the same order of
operations, written again from the equations at the top of that header (read
them there); the two agree to ~1e-9 (python/tests/test_aof.py).

In short (y = q1 measured, e = y - y_d, theta = [I + J, Mgl J/K, Mgl, I J/K]):
  u_ff      = theta_hat . [y_d(2), (sin y_d)(2), sin y_d, y_d(4)] at t + h/2 (Taylor shift)
              (x(n) = n-th time derivative);
  eps_hat   = extended-state observer of [e, e(1), e(2), e(3), sigma], poles (s + w_o)^5,
              model-assisted with the fixed feedback model theta_c (centre of the box);
  u         = u_ff + theta_c4 (Df_hat - k . eps_hat - sigma_hat), k from (s + w_c)^4, clamped;
  theta_hat = least squares (random-walk drift P0 h / T_f, dead zone, projection) on
              F[u] = theta . [s^2 F[y], s^2 F[sin y], F[sin y], s^4 F[y]], F = lambda^4 / (s + lambda)^4.
  start-up: for 6 s after reset the observer (s + 1.5 w_o)^5 and the feedback (s + 1.5 w_c)^4
              where their command fits the limit, blended back over 1 s, ended early by the first
              saturation after 1.5 s; the estimator waits for lambda t = 15;
  supervisor: 4 saturations at alternating limits within a 1 s window raise b0_c by sqrt 2 (3 rungs).
"""
from __future__ import annotations

import math

import numpy as np

from .sampled import expm


def _chain_gains(w: float, n: int) -> np.ndarray:
    """Coefficients c_1..c_n of (s + w)^n = s^n + c_1 s^(n-1) + ... + c_n."""
    return np.array([math.comb(n, i) * w ** i for i in range(1, n + 1)])


# Start-up gains and the estimator's hold-off (constants of aof.hpp, same values).
HOLD_LAMBDA_TIMES = 15.0
START_BOOST = 1.5
START_TIME = 6.0
BLEND_TIME = 1.0
START_GRACE_TIME = 1.5
RUNGS = 4
WINDOW_TIME = 1.0
MIN_ALTERNATIONS = 4
RUNG_RATIO = math.sqrt(2.0)
FLAG_REDUCED_GAIN = 64


def _observer(wo: float, h: float):
    """Exact discretization of the (s + wo)^5 observer: phi, G0 L, G1 L, G0 e4."""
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
    phi, g0, g1 = e[0:5, 0:5], e[0:5, 5:10], e[0:5, 10:15]
    return phi, g0 @ L, g1 @ L, g0[:, 3].copy()


def feedback_model(bounds) -> np.ndarray:
    """theta_c: centre of the theta box (geometric mean where both bounds are > 0)."""
    return np.array([math.sqrt(lo * hi) if lo > 0 else 0.5 * (lo + hi) for lo, hi in bounds])


class AofController:
    """Same state and step as flexjoint::Aof (aof.hpp)."""

    def __init__(self, ctrl: dict, h: float, bounds):
        self.h = h
        g = ctrl["aof"]
        wc, wo, lam = g["bandwidth"], g["observer_bandwidth"], g["regressor_bandwidth"]
        nyquist = math.pi / h
        c = _chain_gains(wc, 4)
        self.kfb = np.array([c[3], c[2], c[1], c[0]])  # on [e, e', e'', e''']
        c = _chain_gains(min(START_BOOST * wc, max(wc, nyquist)), 4)
        self.kfb_start = np.array([c[3], c[2], c[1], c[0]])
        self.obs = [_observer(wo, h), _observer(min(START_BOOST * wo, max(wo, nyquist)), h)]
        self.k_start = math.ceil(START_TIME / h)
        self.k_blend = math.ceil(BLEND_TIME / h)
        self.k_grace = math.ceil(START_GRACE_TIME / h)
        self.k_window = math.ceil(WINDOW_TIME / h)
        self.rung_scale = [RUNG_RATIO ** -j for j in range(RUNGS)]
        cl = _chain_gains(lam, 4)
        self.lam4 = cl[3]
        self.fc = np.array([cl[3], cl[2], cl[1], cl[0]])  # x4' = lam^4 w - fc . x
        m = np.zeros((6, 6))
        for i in range(3):
            m[i, i + 1] = h
        m[3, 0:4] = -self.fc * h
        m[3, 4] = self.lam4 * h
        m[4, 5] = 1.0
        e = expm(m)
        self.fphi, self.fg0, self.fg1 = e[0:4, 0:4], e[0:4, 4].copy(), e[0:4, 5].copy()
        tf = g["forgetting_time"]
        self.drift = h / tf if math.isfinite(tf) else 0.0
        self.k_hold = math.ceil(HOLD_LAMBDA_TIMES / (lam * h))  # no update before lambda t = 15 (aof.hpp)
        self.dead_zone = g["dead_zone"]
        self.p0 = np.diag(np.asarray(g["covariance"], dtype=float))
        self.p_trace_max = float(np.sum(g["covariance"]))
        self.theta0 = np.asarray(ctrl["theta0"], dtype=float)
        self.th_min = np.array([b[0] for b in bounds], dtype=float)
        self.th_max = np.array([b[1] for b in bounds], dtype=float)
        self.theta_fb = feedback_model(bounds)
        self.limit = math.inf if ctrl["torque_limit"] is None else ctrl["torque_limit"]
        self.reset()

    def reset(self):
        self.first = True
        self.theta = np.minimum(np.maximum(self.theta0, self.th_min), self.th_max)
        self.P = self.p0.copy()
        self.eps = np.zeros(5)
        self.eta = np.zeros(4)
        self.fx = np.zeros((4, 3))  # columns: F[y], F[sin y], F[u] and their derivatives
        self.y_prev = self.s_prev = self.u_prev = self.e_prev = self.w_prev = 0.0
        self.flags = 0
        self.k = 0
        self.k_start_end = self.k_start
        self.rung = 0
        self.sat_count = 0  # alternations of the saturated sign in the current window
        self.last_sat_sign = 0

    def estimate(self, a1, a2, a3, b0):
        """Canonical state z (canonical.hpp) implied by the estimated derivatives."""
        y0, y1, y2, y3 = self.eta
        return np.array([y0, y1, y2 + a1 * y0 + a2 * math.sin(y0), y3 + a1 * y1 + a2 * math.cos(y0) * y1])

    def step(self, y, yd):
        """u_k from y_k and y_d, its derivatives 0..4 at t_k."""
        hh = 0.5 * self.h
        yd_ahead = [
            yd[0] + hh * (yd[1] + 0.5 * hh * (yd[2] + hh / 3.0 * (yd[3] + 0.25 * hh * yd[4]))),
            yd[1] + hh * (yd[2] + 0.5 * hh * (yd[3] + hh / 3.0 * yd[4])),
            yd[2] + hh * (yd[3] + 0.5 * hh * yd[4]),
            yd[3] + hh * yd[4],
            yd[4],
        ]
        sy = math.sin(y)
        e = y - yd[0]
        if self.first:
            self.eps = np.array([e, 0.0, 0.0, 0.0, 0.0])
            self.fx = np.zeros((4, 3))
            self.fx[0, 0], self.fx[0, 1] = y, sy
        else:
            ophi, og0l, og1l, og0e4 = self.obs[1 if self.k < self.k_start_end else 0]
            self.eps = (ophi @ self.eps + og0l * self.e_prev + og1l * (e - self.e_prev)
                        + og0e4 * self.w_prev)
            w = np.array([self.y_prev, self.s_prev, self.u_prev])
            dw = np.array([y - self.y_prev, sy - self.s_prev, 0.0])
            self.fx = self.fphi @ self.fx + np.outer(self.fg0, w) + np.outer(self.fg1, dw)
        self.e_prev, self.y_prev, self.s_prev = e, y, sy
        fy, fs, fu = self.fx[:, 0], self.fx[:, 1], self.fx[:, 2]
        phi = np.array([fy[2], fs[2], fs[0], self.lam4 * y - self.fc @ fy])
        self.flags = 0
        if not self.first:
            self.k += 1
        if not self.first and self.k > self.k_hold:
            err = fu[0] - self.theta @ phi
            if abs(err) > self.dead_zone:
                err -= math.copysign(self.dead_zone, err)
                self.P = self.P + self.drift * self.p0
                pphi = self.P @ phi
                gain = pphi / (1.0 + phi @ pphi)
                self.theta = self.theta + gain * err
                self.P = self.P - np.outer(gain, pphi)
                tr = np.trace(self.P)
                if tr > self.p_trace_max:
                    self.P = self.P * (self.p_trace_max / tr)
            projected = np.minimum(np.maximum(self.theta, self.th_min), self.th_max)
            if np.any(projected != self.theta):
                self.flags |= 2
            self.theta = projected
        tc, th, eps = self.theta_fb, self.theta, self.eps
        self.eta = np.array([yd[0] + eps[0], yd[1] + eps[1], yd[2] + eps[2], yd[3] + eps[3]])
        s1, c1 = math.sin(self.eta[0]), math.cos(self.eta[0])
        sd, cd = math.sin(yd[0]), math.cos(yd[0])
        model = (tc[0] * eps[2]
                 + tc[1] * ((c1 * self.eta[2] - s1 * self.eta[1] * self.eta[1]) - (cd * yd[2] - sd * yd[1] * yd[1]))
                 + tc[2] * (s1 - sd))
        d0, d1, d2, _, d4 = yd_ahead
        sa, ca = math.sin(d0), math.cos(d0)
        u_ff = th[0] * d2 + th[1] * (ca * d2 - sa * d1 * d1) + th[2] * sa + th[3] * d4
        fb = self.kfb @ eps[0:4]
        if self.k < self.k_start_end + self.k_blend:
            fs = self.kfb_start @ eps[0:4]
            r = 1.0 if self.k <= self.k_start_end else (self.k_start_end + self.k_blend - self.k) / self.k_blend
            mixed = fb + r * (fs - fb)
            # the start-up gains only where their command fits the limit (else the nominal ones)
            if abs(u_ff + model - tc[3] * self.rung_scale[self.rung] * (mixed + eps[4])) <= self.limit:
                fb = mixed
        th4 = tc[3] * self.rung_scale[self.rung]
        command = u_ff + model - th4 * (fb + eps[4])
        self.first = False
        if not math.isfinite(command):
            self.u_prev = self.w_prev = 0.0
            return math.nan
        applied = min(max(command, -self.limit), self.limit)
        if self.k > self.k_grace:  # limit-cycle supervisor (aof.hpp)
            if applied != command:
                sign = 1 if command > 0.0 else -1
                if sign == -self.last_sat_sign:
                    self.sat_count += 1
                self.last_sat_sign = sign
                if self.sat_count >= MIN_ALTERNATIONS:
                    if self.rung < RUNGS - 1:
                        self.rung += 1
                    self.sat_count = 0
            if self.k % self.k_window == 0:
                self.sat_count = 0
        if self.rung > 0:
            self.flags |= FLAG_REDUCED_GAIN
        if applied != command:
            self.flags |= 1
            if self.k_grace < self.k < self.k_start_end:
                self.k_start_end = self.k
        self.u_prev = applied
        self.w_prev = (applied - u_ff - model) / th4
        return applied
