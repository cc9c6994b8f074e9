"""Adaptive output-feedback controller (kind "aof"), the NumPy reference of
cpp/include/flexjoint/aof.hpp: the same sampled algorithm in the same order of
operations, written again from the equations at the top of that header (read
them there); the two agree to ~1e-9 (python/tests/test_aof.py).

In short (y = q1 measured, e = y - y_d, theta = [I + J, Mgl J/K, Mgl, I J/K]):
  u_ff      = theta_hat . [y_d(2), (sin y_d)(2), sin y_d, y_d(4)] at t + h/2 (Taylor shift)
              (x(n) = n-th time derivative);
  eps_hat   = extended-state observer of [e, e(1), e(2), e(3), sigma], poles (s + w_o)^5,
              model-assisted with the feedback model theta_c (centre of the box; theta_hat from
              0.5 s to the end of the identification window lambda t = 15; then frozen);
  u         = u_ff + theta_c4 (Df_hat - k . eps_hat - sigma_hat), k from (s + w_c)^4, clamped;
  theta_hat = the projection onto the box of the least-squares estimate theta_ls of
              F[u] = theta . [s^2 F[y], s^2 F[sin y], F[sin y], s^4 F[y]] (+ nu . psi(t) in the
              window: the filters' free response e^(-lambda t) (lambda t)^j / j!, j = 0..3),
              F = lambda^4 / (s + lambda)^4, P(0) = diag(10 P0, 1e6 I), random walk P0_3 h / T_f
              along the load direction [0, theta_c2 / theta_c3, 1, 0], dead zone;
  start-up: for 6 s after reset the observer (s + 1.85 w_o)^5 and the feedback (s + 1.5 w_c)^4
              where their command fits the limit, both blended back over 1 s, ended early by the
              first saturation after 1.5 s;
  identified gains: after the window a Butterworth observer of radius w_io and feedback of
              radius w_ic (blended in over 1 s), where configured;
  disturbance-activity scheduling (with the identified gains): the activity a of
              theta_c4 sigma_hat (low-passed at 5 rad/s; 1 rad/s mean and variance) moves rho in [0, 1] from
              activity_low to activity_high (0.08 / 0.2 N m); observer and feedback interpolated by rho
              toward the patterns at rejection_boost (1.2) x radius (the observer's at
              rejection_observer_bandwidth where it is > 0); rho > 1/2 ends the start-up gains;
  supervisor: 4 saturations at alternating limits within a 1 s window raise b0_c by sqrt 2 (3 rungs;
              not counted where |u_ff| exceeds the limit); one rung back after 5 s without saturation;
  information gate: theta_c follows theta_hat in the window while sqrt(P_ii / P_ii(0)) <= 0.8 for
              theta1, theta4, and is committed (frozen, identified gains and scheduling from then on,
              supervisor back to rung 0) at the first sample after it with <= 0.1 for theta1, theta3, theta4.
"""
from __future__ import annotations

import math

import numpy as np

from .sampled import expm


def _chain_gains(w: float, n: int) -> np.ndarray:
    """Coefficients c_1..c_n of (s + w)^n = s^n + c_1 s^(n-1) + ... + c_n."""
    return np.array([math.comb(n, i) * w ** i for i in range(1, n + 1)])


# Constants of aof.hpp, same values.
IDENT_LAMBDA_TIMES = 15.0
SCHEDULE_TIME = 0.5
START_PRIOR = 10.0
NU_VARIANCE = 1.0e6
# unit Butterworth polynomials of order 4 and 5: coefficients after the leading s^n
BUTTER4 = (2.6131259297527532, 3.4142135623730950, 2.6131259297527532, 1.0)
BUTTER5 = (3.2360679774997897, 5.2360679774997897, 5.2360679774997897, 3.2360679774997897, 1.0)
START_BOOST = 1.5
START_OBSERVER_BOOST = 1.85
ACTIVITY_RATE = 1.0  # rad/s
ACTIVITY_BAND = 5.0  # rad/s
RHO_RISE = 0.2  # s
RHO_FALL = 2.0  # s
START_TIME = 6.0
BLEND_TIME = 1.0
START_GRACE_TIME = 1.5
GATE_RATIO = 0.1
FOLLOW_RATIO = 0.8
CALM_TIME = 5.0
RUNGS = 4
WINDOW_TIME = 1.0
MIN_ALTERNATIONS = 4
RUNG_RATIO = math.sqrt(2.0)
FLAG_REDUCED_GAIN = 64


def _butterworth_gains(w: float, n: int) -> np.ndarray:
    """Coefficients c_1..c_n of the Butterworth polynomial of order n (4 or 5) and radius w."""
    c = BUTTER4 if n == 4 else BUTTER5
    return np.array([c[i - 1] * w ** i for i in range(1, n + 1)])


def _rejecting_observer_radius(g: dict, wio: float, nyquist: float) -> float:
    """Radius of the rejecting observer pattern: w_ro where set, else rejection_boost w_io (aof.hpp 8.)."""
    wro = g.get("rejection_observer_bandwidth", 0.0)
    return wro if wro > 0 else min(g["rejection_boost"] * wio, max(wio, nyquist))


def _observer(wo: float, h: float, butterworth: bool = False):
    """Exact discretization of the (s + wo)^5 (or Butterworth) observer: phi, G0 L, G1 L, G0 e4."""
    L = _butterworth_gains(wo, 5) if butterworth else _chain_gains(wo, 5)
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
        self.kfb_robust = np.array([c[3], c[2], c[1], c[0]])  # on [e, e', e'', e''']
        c = _chain_gains(min(START_BOOST * wc, max(wc, nyquist)), 4)
        self.kfb_start = np.array([c[3], c[2], c[1], c[0]])
        wic, wio = g.get("identified_bandwidth", 0.0), g.get("identified_observer_bandwidth", 0.0)
        c = _butterworth_gains(wic, 4)
        self.kfb_ident = np.array([c[3], c[2], c[1], c[0]]) if wic > 0 else self.kfb_robust
        c = _butterworth_gains(min(g["rejection_boost"] * wic, max(wic, nyquist)), 4)
        self.kfb_reject = np.array([c[3], c[2], c[1], c[0]]) if wic > 0 else self.kfb_robust
        # [identified, start-up, robust, rejecting], indexed as in aof.hpp
        self.obs = [_observer(wio, h, True) if wio > 0 else _observer(wo, h),
                    _observer(min(START_OBSERVER_BOOST * wo, max(wo, nyquist)), h), _observer(wo, h),
                    _observer(_rejecting_observer_radius(g, wio, nyquist), h, True) if wio > 0 else _observer(wo, h)]
        self.schedule = wic > 0 and wio > 0
        self.act_gain = ACTIVITY_RATE * h
        self.act_low, self.act_high = g["activity_low"], g["activity_high"]
        self.band_gain = ACTIVITY_BAND * h
        self.rho_rise, self.rho_fall = h / RHO_RISE, h / RHO_FALL
        self.k_start = math.ceil(START_TIME / h)
        self.k_blend = math.ceil(BLEND_TIME / h)
        self.k_grace = math.ceil(START_GRACE_TIME / h)
        self.k_window = math.ceil(WINDOW_TIME / h)
        self.k_calm = math.ceil(CALM_TIME / h)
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
        self.k_ident = math.ceil(IDENT_LAMBDA_TIMES / (lam * h))  # identification window (aof.hpp 4.)
        self.k_schedule = math.ceil(SCHEDULE_TIME / h)
        self.lam_h = lam * h
        self.dead_zone = g["dead_zone"]
        self.p0 = np.diag(np.asarray(g["covariance"], dtype=float))
        self.p_trace_max = float(np.sum(g["covariance"]))
        self.theta0 = np.asarray(ctrl["theta0"], dtype=float)
        self.th_min = np.array([b[0] for b in bounds], dtype=float)
        self.th_max = np.array([b[1] for b in bounds], dtype=float)
        self.theta_fb0 = feedback_model(bounds)
        self.limit = math.inf if ctrl["torque_limit"] is None else ctrl["torque_limit"]
        self.reset()

    def reset(self):
        self.first = True
        self.theta = np.minimum(np.maximum(self.theta0, self.th_min), self.th_max)
        self.theta_ls = self.theta.copy()
        self.theta_fb = self.theta_fb0.copy()
        self.P = np.zeros((8, 8))
        self.P[:4, :4] = START_PRIOR * self.p0
        self.restart_free_response()
        self.eps = np.zeros(5)
        self.eta = np.zeros(4)
        self.fx = np.zeros((4, 3))  # columns: F[y], F[sin y], F[u] and their derivatives
        self.y_prev = self.s_prev = self.u_prev = self.e_prev = self.w_prev = 0.0
        self.rho = self.act_mean = self.act_var = self.act_band = 0.0
        self.flags = 0
        self.k = 0
        self.k_start_end = self.k_start
        self.rung = 0
        self.sat_count = 0  # alternations of the saturated sign in the current window
        self.last_sat_sign = 0
        self.calm = 0
        self.k_commit = None  # sample of the commit of the feedback model (information gate)

    def restart_free_response(self):
        """nu = 0 with covariance NU_VARIANCE I, uncorrelated with theta."""
        self.nu = np.zeros(4)
        self.P[:4, 4:] = 0.0
        self.P[4:, :4] = 0.0
        self.P[4:, 4:] = NU_VARIANCE * np.eye(4)

    def restart(self):
        """After a long measurement gap (aof.hpp restart())."""
        self.first = True
        self.k = 0
        self.k_start_end = self.k_start
        self.k_commit = None
        self.rho = self.act_mean = self.act_var = self.act_band = 0.0
        self.restart_free_response()

    def _drift(self, p):
        """Random walk along the load direction [0, theta_c2 / theta_c3, 1, 0] on p's theta block."""
        tc = self.theta_fb
        r = tc[1] / tc[2] if tc[2] != 0.0 else 0.0
        q = self.drift * self.p0[2, 2]
        p[1, 1] += q * r * r
        p[1, 2] += q * r
        p[2, 1] += q * r
        p[2, 2] += q

    def _ls_update(self, err, phi, p):
        """One least-squares update (aof.hpp ls_update): None inside the dead zone, else the new
        covariance and the change of the estimate (p itself gets the random walk)."""
        if not abs(err) > self.dead_zone:
            return None
        err -= math.copysign(self.dead_zone, err)
        self._drift(p)
        pphi = p @ phi
        gain = pphi / (1.0 + phi @ pphi)
        return p - np.outer(gain, pphi), gain * err

    def _committed(self) -> bool:
        return self.k_commit is not None and self.k > self.k_commit

    def information_ratio(self, with_load: bool = True) -> float:
        """max over theta1, theta3 (with_load), theta4 of sqrt(P_ii / P_ii(0)) (the information gate)."""
        p0 = START_PRIOR * np.diag(self.p0)
        return max(math.sqrt(max(self.P[i, i], 0.0) / p0[i]) if p0[i] > 0 else 0.0
                   for i in ((0, 2, 3) if with_load else (0, 3)))

    def _observer_index(self) -> int:
        return 1 if self.k < self.k_start_end else (0 if self._committed() else 2)

    def _current_observer(self):
        """obs[index], interpolated toward the rejecting one by rho after the window and from
        the start-up one over the blend after the start-up gains end (aof.hpp)."""
        i = self._observer_index()
        start_blend = self.k < self.k_start_end + self.k_blend
        if i == 1 or ((i != 0 or self.rho <= 0.0) and not start_blend):
            return self.obs[i]
        o = [np.array(m, dtype=float, copy=True) for m in self.obs[i]]

        def lerp(b, r):
            for j in range(4):
                o[j] = o[j] + r * (b[j] - o[j])

        if i == 0 and self.rho > 0.0:
            lerp(self.obs[3], self.rho)
        if start_blend:
            lerp(self.obs[1], (self.k_start_end + self.k_blend - self.k) / self.k_blend)
        return o

    def _update_activity(self, th4):
        d_raw = th4 * self.eps[4]
        if self.k == self.k_commit + 1:
            self.act_band = self.act_mean = d_raw
        self.act_band += self.band_gain * (d_raw - self.act_band)
        d = self.act_band
        self.act_mean += self.act_gain * (d - self.act_mean)
        dev = d - self.act_mean
        self.act_var += self.act_gain * (dev * dev - self.act_var)
        target = (math.sqrt(self.act_var) - self.act_low) / (self.act_high - self.act_low)
        target = min(max(target, 0.0), 1.0)
        if self.k < self.k_commit + self.k_blend:
            target = 0.0
        self.rho += (self.rho_rise if target > self.rho else self.rho_fall) * (target - self.rho)
        if self.rho > 0.5 and self.k < self.k_start_end:
            self.k_start_end = self.k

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
            ophi, og0l, og1l, og0e4 = self._current_observer()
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
            if self.k <= self.k_ident:  # identification window: [theta, nu] (aof.hpp 4.)
                lt = self.lam_h * self.k
                ex = math.exp(-lt)
                psi = np.array([ex, ex * lt, ex * lt * lt * 0.5, ex * lt * lt * lt * (1.0 / 6.0)])
                phi8 = np.concatenate([phi, psi])
                upd = self._ls_update(fu[0] - self.theta_ls @ phi - self.nu @ psi, phi8, self.P)
                if upd is not None:
                    self.P, dx = upd
                    self.theta_ls = self.theta_ls + dx[:4]
                    self.nu = self.nu + dx[4:]
            else:
                upd = self._ls_update(fu[0] - self.theta_ls @ phi, phi, self.P[:4, :4])
                if upd is not None:
                    p, dx = upd
                    self.theta_ls = self.theta_ls + dx
                    tr = np.trace(p)
                    if tr > self.p_trace_max:
                        p = p * (self.p_trace_max / tr)
                    self.P[:4, :4] = p
            self.theta = np.minimum(np.maximum(self.theta_ls, self.th_min), self.th_max)
            if np.any(self.theta != self.theta_ls):
                self.flags |= 2
            # the information gate (aof.hpp 9.): follow in the window, commit after it
            if self.k_schedule <= self.k <= self.k_ident and self.information_ratio(False) <= FOLLOW_RATIO:
                self.theta_fb = self.theta.copy()
            if self.k > self.k_ident and self.k_commit is None and self.information_ratio() <= GATE_RATIO:
                self.theta_fb = self.theta.copy()
                self.k_commit = self.k
                self.rung = 0
                self.sat_count = 0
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
        if self.schedule and self._committed():
            self._update_activity(tc[3])
        kfb = self.kfb_robust
        if self._committed():
            kid = self.kfb_ident + self.rho * (self.kfb_reject - self.kfb_ident) if self.rho > 0.0 else self.kfb_ident
            r = (self.k - self.k_commit) / self.k_blend if self.k < self.k_commit + self.k_blend else 1.0
            kfb = self.kfb_robust + r * (kid - self.kfb_robust)
        fb = kfb @ eps[0:4]
        if self.k < self.k_start_end + self.k_blend:
            r = 1.0 if self.k <= self.k_start_end else (self.k_start_end + self.k_blend - self.k) / self.k_blend
            mixed = (kfb + r * (self.kfb_start - kfb)) @ eps[0:4]
            # the start-up gains only where their command fits the limit (else the others)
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
                self.calm = 0
                sign = 1 if command > 0.0 else -1
                if sign == -self.last_sat_sign and abs(u_ff) <= self.limit:  # not an infeasible reference
                    self.sat_count += 1
                self.last_sat_sign = sign
                if self.sat_count >= MIN_ALTERNATIONS:
                    if self.rung < RUNGS - 1:
                        self.rung += 1
                    self.sat_count = 0
            elif self.rung > 0:
                self.calm += 1
                if self.calm >= self.k_calm:  # calm again: one rung back (no latching)
                    self.rung -= 1
                    self.calm = 0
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
