"""The identified model simulated from a logged torque (held over each sample, RK4 with sub-steps; Coulomb
friction tanh-regularized at vc, as tools/rig and the plant issue's simulator do):

    I q1'' + Mgl sin(q1 - c1) + K (q1 - q2 - (c1 - c2)) + D (q1' - q2') + b1 q1' = 0
    J q2'' - K (q1 - q2 - (c1 - c2)) - D (q1' - q2') + b2 q2' + Fc tanh(q2' / vc) = u

(c1, c2: the encoder offsets; the states are the measured angles). Used for the held-out validation;
numba when installed, plain Python otherwise (the same arithmetic)."""
from __future__ import annotations

import math

import numpy as np

try:
    import numba as _nb
    _jit = _nb.njit(cache=False)
except ImportError:  # pragma: no cover - plain Python
    def _jit(f):
        return f


@_jit
def _run(x0, u, p, dt, nsub, out):
    I, J, K, Mgl, c1, D, b1, b2, Fc, c2, vc = p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7], p[8], p[9], p[10]
    a0, a1, a2, a3 = x0[0], x0[1], x0[2], x0[3]
    h = dt / nsub
    n = u.shape[0]
    for k in range(n):
        out[k, 0] = a0
        out[k, 1] = a1
        out[k, 2] = a2
        out[k, 3] = a3
        uk = u[k]
        for _ in range(nsub):
            # four stages, written out (numba and plain Python alike)
            s0, s1, s2, s3 = a0, a1, a2, a3
            k1 = np.zeros(4)
            k2 = np.zeros(4)
            k3 = np.zeros(4)
            k4 = np.zeros(4)
            for st in range(4):
                if st == 0:
                    y0, y1, y2, y3 = s0, s1, s2, s3
                elif st == 1:
                    y0, y1, y2, y3 = s0 + 0.5 * h * k1[0], s1 + 0.5 * h * k1[1], s2 + 0.5 * h * k1[2], s3 + 0.5 * h * k1[3]
                elif st == 2:
                    y0, y1, y2, y3 = s0 + 0.5 * h * k2[0], s1 + 0.5 * h * k2[1], s2 + 0.5 * h * k2[2], s3 + 0.5 * h * k2[3]
                else:
                    y0, y1, y2, y3 = s0 + h * k3[0], s1 + h * k3[1], s2 + h * k3[2], s3 + h * k3[3]
                spring = K * (y0 - y2 - (c1 - c2)) + D * (y1 - y3)
                d1 = -(Mgl * math.sin(y0 - c1) + spring + b1 * y1) / I
                fr = b2 * y3 + Fc * math.tanh(y3 / vc)
                d3 = (uk + spring - fr) / J
                kk = k1 if st == 0 else (k2 if st == 1 else (k3 if st == 2 else k4))
                kk[0] = y1
                kk[1] = d1
                kk[2] = y3
                kk[3] = d3
            a0 = s0 + h / 6.0 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
            a1 = s1 + h / 6.0 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
            a2 = s2 + h / 6.0 * (k1[2] + 2 * k2[2] + 2 * k3[2] + k4[2])
            a3 = s3 + h / 6.0 * (k1[3] + 2 * k2[3] + 2 * k3[3] + k4[3])
        if not (abs(a0) < 1e6 and abs(a2) < 1e6):
            for j in range(k + 1, n):
                out[j, 0] = np.nan
                out[j, 1] = np.nan
                out[j, 2] = np.nan
                out[j, 3] = np.nan
            return


def simulate(p: dict, u: np.ndarray, dt: float, x0, nsub: int = 4, vc: float = 1e-3) -> np.ndarray:
    """States [q1, q1', q2, q2'] (measured-angle coordinates) at the samples of u."""
    vec = np.array([p["I"], p["J"], p["K"], p["Mgl"], p.get("c1", 0.0), p.get("D", 0.0), p.get("b1", 0.0),
                    p.get("b2", 0.0), p.get("Fc", 0.0), p.get("c2", 0.0), vc], float)
    out = np.empty((len(u), 4))
    _run(np.asarray(x0, float), np.ascontiguousarray(u, float), vec, float(dt), int(nsub), out)
    return out
