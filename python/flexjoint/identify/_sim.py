"""The identified model simulated from a logged torque (held over each sample, RK4 with sub-steps; Coulomb
friction tanh-regularized at vc, as tools/rig and the plant issue's simulator do):

    I q1'' + Mgl sin(q1 - c1) + K (q1 - q2 - (c1 - c2)) + D (q1' - q2') + b1 q1' = 0
    J q2'' - K (q1 - q2 - (c1 - c2)) - D (q1' - q2') + b2 q2' + Fc tanh(q2' / vc) = u

(c1, c2: the encoder offsets; the states are the measured angles). Used for the held-out validation;
plain Python (about 1 s per 10 s of held-out log)."""
from __future__ import annotations

import math

import numpy as np

def _f(y0, y1, y2, y3, uk, I, J, K, Mgl, c1, D, b1, b2, Fc, c2, vc):
    spring = K * (y0 - y2 - (c1 - c2)) + D * (y1 - y3)
    return (y1, -(Mgl * math.sin(y0 - c1) + spring + b1 * y1) / I, y3,
            (uk + spring - b2 * y3 - Fc * math.tanh(y3 / vc)) / J)


def _run(x0, u, p, dt, nsub, out):
    I, J, K, Mgl, c1, D, b1, b2, Fc, c2, vc = (float(v) for v in p)
    a = [float(v) for v in x0]
    h = dt / nsub
    par = (I, J, K, Mgl, c1, D, b1, b2, Fc, c2, vc)
    for k, uk in enumerate(u.tolist()):
        out[k] = a
        for _ in range(nsub):
            k1 = _f(*a, uk, *par)
            k2 = _f(*(a[i] + 0.5 * h * k1[i] for i in range(4)), uk, *par)
            k3 = _f(*(a[i] + 0.5 * h * k2[i] for i in range(4)), uk, *par)
            k4 = _f(*(a[i] + h * k3[i] for i in range(4)), uk, *par)
            a = [a[i] + h / 6.0 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]) for i in range(4)]
        if not (abs(a[0]) < 1e6 and abs(a[2]) < 1e6):
            out[k + 1:] = np.nan
            return


def simulate(p: dict, u: np.ndarray, dt: float, x0, nsub: int = 4, vc: float = 1e-3) -> np.ndarray:
    """States [q1, q1', q2, q2'] (measured-angle coordinates) at the samples of u."""
    vec = np.array([p["I"], p["J"], p["K"], p["Mgl"], p.get("c1", 0.0), p.get("D", 0.0), p.get("b1", 0.0),
                    p.get("b2", 0.0), p.get("Fc", 0.0), p.get("c2", 0.0), vc], float)
    out = np.empty((len(u), 4))
    _run(np.asarray(x0, float), np.ascontiguousarray(u, float), vec, float(dt), int(nsub), out)
    return out
