"""An independent plant for the tests of the stiff-joint controllers: eq. (1) with what real
joints have, written from the equations (not the core's plant.hpp), classic RK4 with sub-steps
and the torque held over each sample:

    I q1'' + Mgl sin q1 + K (q1 - q2) + D (q1' - q2') + b1 q1'            = 0
    J q2'' + K (q2 - q1) + D (q2' - q1') + b2 q2' + Fc tanh(q2' / v_c) + d = tau
    T tau' = u - tau      (first-order torque lag, integrated exactly; T = 0: tau = u)

and the reading q1 (or q2) plus Gaussian noise, quantized to the encoder's counts, delayed by
a whole number of samples. Coulomb friction is the tanh regularization (v_c = 1e-3 rad/s by
default; at 1 kHz with 4 RK4 sub-steps the stick phase is a stiff, well-damped linear region,
not a switched model). Also the move profiles of the issue's scenarios.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass
class RigParams:
    I: float = 0.8
    J: float = 0.4
    K: float = 400.0
    Mgl: float = 8.0
    D: float = 0.0
    b1: float = 0.0
    b2: float = 0.0
    Fc: float = 0.0
    vc: float = 1e-3
    lag: float = 0.0
    delay: int = 0
    counts: int = 65536
    noise: float = 1e-4
    motor_sensor: bool = False
    substeps: int = 4


class Rig:
    def __init__(self, p: RigParams, seed: int = 1, x0=(0.0, 0.0, 0.0, 0.0)):
        self.p = p
        self.rng = np.random.default_rng(seed)
        self.x = np.array(x0, float)
        self.tau = 0.0
        self.line: list[float] = []

    def _rhs(self, s, torque, d):
        p = self.p
        spring = p.K * (s[0] - s[2]) + p.D * (s[1] - s[3])
        fr = p.b2 * s[3] + p.Fc * math.tanh(s[3] / p.vc)
        return np.array([s[1], -(p.Mgl * math.sin(s[0]) + spring + p.b1 * s[1]) / p.I, s[3],
                         (torque + spring - fr - d) / p.J])

    def measure(self) -> float:
        """The reading of this sample; also returns the count index when quantized."""
        p = self.p
        a = self.x[2] if p.motor_sensor else self.x[0]
        if p.noise > 0:
            a += p.noise * self.rng.standard_normal()
        if p.counts > 0:
            q = 2 * math.pi / p.counts
            a = math.floor(a / q + 0.5) * q
        self.line.insert(0, a)
        del self.line[p.delay + 1:]
        return self.line[-1]

    def step(self, u: float, dt: float, d: float = 0.0):
        p = self.p
        h = dt / p.substeps
        for _ in range(p.substeps):
            if p.lag > 0:
                t0, tm, t1 = self.tau, u + (self.tau - u) * math.exp(-0.5 * h / p.lag), u + (self.tau - u) * math.exp(-h / p.lag)
            else:
                t0 = tm = t1 = u
            x = self.x
            k1 = self._rhs(x, t0, d)
            k2 = self._rhs(x + 0.5 * h * k1, tm, d)
            k3 = self._rhs(x + 0.5 * h * k2, tm, d)
            k4 = self._rhs(x + h * k3, t1, d)
            self.x = x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
            self.tau = t1


POLY9 = np.array([0, 0, 0, 0, 0, 126, -420, 540, -315, 70], float)


def poly9(a: float, b: float, T: float, t: float) -> np.ndarray:
    """y_d^(0..4) of the rest-to-rest degree-9 move from a to b in T, t after its start."""
    if t <= 0.0:
        return np.array([a, 0, 0, 0, 0.0])
    if t >= T:
        return np.array([b, 0, 0, 0, 0.0])
    s = t / T
    out = np.zeros(5)
    c = POLY9.copy()
    for k in range(5):
        out[k] = np.polynomial.polynomial.polyval(s, c) / T ** k
        c = np.polynomial.polynomial.polyder(c)
    out *= (b - a)
    out[0] += a
    return out


class Moves:
    """Hold at q0 for dwells[0], then move to targets[i] in durations[i] and hold dwells[i + 1]."""

    def __init__(self, q0, targets, durations, dwells):
        self.segs = []  # (t0, t1, from, to, T or None)
        t, q = 0.0, float(q0)
        self.segs.append((t, t + dwells[0], q, q, None))
        t += dwells[0]
        for i, (qt, T) in enumerate(zip(targets, durations)):
            self.segs.append((t, t + T, q, float(qt), float(T)))
            t += T
            q = float(qt)
            dw = dwells[i + 1] if i + 1 < len(dwells) else math.inf
            self.segs.append((t, t + dw, q, q, None))
            t += dw

    def __call__(self, t: float) -> np.ndarray:
        for t0, t1, qa, qb, T in self.segs:
            if t0 <= t < t1:
                return poly9(qa, qb, T, t - t0) if T is not None else np.array([qa, 0, 0, 0, 0.0])
        return np.array([self.segs[-1][3], 0, 0, 0, 0.0])

    def moves(self):
        """(start, end, target) of each move."""
        return [(s[0], s[1], s[3]) for s in self.segs if s[4] is not None]

    def moving(self, t: np.ndarray) -> np.ndarray:
        m = np.zeros(t.shape, bool)
        for t0, t1, _, _, T in self.segs:
            if T is not None:
                m |= (t >= t0) & (t < t1)
        return m


def inverse_dynamics(p: RigParams, yd) -> float:
    """u of the rig's model (viscous friction included, Coulomb at q2') along y_d^(0..4)."""
    y, y1, y2, y3, y4 = yd
    s, c = math.sin(y), math.cos(y)
    q2 = y + (p.I * y2 + p.Mgl * s + p.b1 * y1) / p.K
    q2d = y1 + (p.I * y3 + p.Mgl * c * y1 + p.b1 * y2) / p.K
    q2dd = y2 + (p.I * y4 + p.Mgl * (c * y2 - s * y1 * y1) + p.b1 * y3) / p.K
    del q2
    return p.J * q2dd + p.I * y2 + p.b1 * y1 + p.Mgl * s + p.b2 * q2d + p.Fc * math.tanh(q2d / p.vc)


def fastest_duration(p: RigParams, distance: float, torque: float, q0: float = 0.0) -> float:
    """Shortest duration of the degree-9 move q0 -> q0 + distance whose inverse dynamics
    stays within torque (bisection on 400 points of the move)."""
    lo, hi = 0.02, 20.0
    for _ in range(60):
        T = 0.5 * (lo + hi)
        peak = max(abs(inverse_dynamics(p, poly9(q0, q0 + distance, T, t))) for t in np.linspace(0, T, 400))
        lo, hi = (T, hi) if peak > torque else (lo, T)
    return hi
