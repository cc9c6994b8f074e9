"""Identification logs from plants simulated independently of the core and of flexjoint.identify:
verification/rig.py (eq. 1 with transmission damping, viscous and tanh-Coulomb friction, RK4, 4 sub-steps)
driven by a multisine torque around the hanging rest, and, for the whiteness test,
the same joint with an unmodelled second resonance (a mass I3 on a spring k3 on the link), written here
from its equations. Both angles are read with noise and a 65536 counts/rev quantizer."""
from __future__ import annotations

import math

import numpy as np

from .rig import Rig, RigParams

PAPER = dict(I=1.0, J=1.0, K=40.0, Mgl=5.0, D=0.05, b1=0.1, b2=0.2, Fc=0.1)
ISSUE = dict(I=0.8, J=0.4, K=400.0, Mgl=8.0, D=0.2, b1=0.3, b2=0.2, Fc=0.3)
HORIZONTAL = dict(I=0.05, J=0.02, K=20.0, Mgl=0.0, D=0.005, b1=0.02, b2=0.01, Fc=0.02)


def multisine(t, amp, f_lo, f_hi, n=24, seed=0):
    """A Schroeder-phased multisine of n log-spaced lines in [f_lo, f_hi] Hz, peak-normalized to amp."""
    f = np.geomspace(f_lo, f_hi, n)
    ph = -np.pi * np.arange(1, n + 1) * np.arange(n) / n + np.random.default_rng(seed).uniform(0, 0.3, n)
    u = np.sin(2 * np.pi * f[None, :] * t[:, None] + ph[None, :]).sum(axis=1)
    return amp * u / np.max(np.abs(u))


def make_log(p: dict, duration=20.0, dt=1e-3, seed=1, amp=None, f_lo=0.1, f_hi=None, noise=1e-4, counts=65536,
             offsets=(0.0, 0.0), extra=None, hold_pd=None):
    """dict t, u, q1, q2 (measured) and x (true states). extra = (I3, k3, d3): an unmodelled second mass on
    the link. hold_pd = (kp, kd): a PD on q1 around 0 added to the multisine (closed loop; the logged u is
    the applied torque)."""
    n = int(round(duration / dt))
    t = np.arange(n) * dt
    wr = math.sqrt(p["K"] * (p["I"] + p["J"]) / (p["I"] * p["J"]))
    if f_hi is None:
        f_hi = 2.5 * wr / (2 * math.pi)
    if amp is None:
        amp = 0.25 * max(p["Mgl"], 0.2 * p["K"] * 0.05)
    w = multisine(t, amp, f_lo, f_hi, seed=seed + 1000)
    rng = np.random.default_rng(seed)
    if extra is None and hold_pd is None:   # open loop: the whole torque is known, run the compiled rig
        X = np.empty((n, 4))
        P = np.array([p["I"], p["J"], p["K"], p["Mgl"], p.get("D", 0.0), p.get("b1", 0.0), p.get("b2", 0.0),
                      p.get("Fc", 0.0), 1e-3])
        _run_fast(np.ascontiguousarray(w), P, dt, 4, X)
        Y = X[:, [0, 2]] + np.asarray(offsets) + noise * rng.standard_normal((n, 2))
        if counts:
            delta = 2 * math.pi / counts
            Y = np.floor(Y / delta + 0.5) * delta
        return {"t": t, "u": w.copy(), "q1": Y[:, 0], "q2": Y[:, 1], "x": X}
    plant = Rig(RigParams(I=p["I"], J=p["J"], K=p["K"], Mgl=p["Mgl"], D=p.get("D", 0.0), b1=p.get("b1", 0.0),
                          b2=p.get("b2", 0.0), Fc=p.get("Fc", 0.0), noise=0.0, counts=0))
    x = np.zeros(4)
    x3 = np.zeros(2)
    X = np.empty((n, 4))
    U = np.empty(n)
    Y = np.empty((n, 2))
    delta = 2 * math.pi / counts if counts else 0.0
    for k in range(n):
        X[k] = x
        y = np.array([x[0], x[2]]) + np.asarray(offsets) + noise * rng.standard_normal(2)
        if delta:
            y = np.floor(y / delta + 0.5) * delta
        Y[k] = y
        u = w[k]
        if hold_pd is not None:
            u -= hold_pd[0] * (y[0] - offsets[0]) + hold_pd[1] * (Y[k, 0] - Y[k - 1, 0] if k else 0.0) / dt
        U[k] = u
        if extra is None:
            plant.x = x
            plant.step(u, dt)
            x = plant.x
        else:
            x, x3 = _step_extra(x, x3, u, p, extra, dt, 8)
    return {"t": t, "u": U, "q1": Y[:, 0], "q2": Y[:, 1], "x": X}


def _rhs_extra(s, u, p, extra):
    I3, k3, d3 = extra
    q1, v1, q2, v2, q3, v3 = s
    spring = p["K"] * (q1 - q2) + p.get("D", 0.0) * (v1 - v2)
    s3 = k3 * (q1 - q3) + d3 * (v1 - v3)
    fr = p.get("b2", 0.0) * v2 + p.get("Fc", 0.0) * math.tanh(v2 / 1e-3)
    return np.array([v1, -(p["Mgl"] * math.sin(q1) + spring + p.get("b1", 0.0) * v1 + s3) / p["I"],
                     v2, (u + spring - fr) / p["J"], v3, s3 / I3])


def _step_extra(x, x3, u, p, extra, dt, nsub):
    s = np.concatenate([x, x3])
    h = dt / nsub
    for _ in range(nsub):
        k1 = _rhs_extra(s, u, p, extra)
        k2 = _rhs_extra(s + 0.5 * h * k1, u, p, extra)
        k3 = _rhs_extra(s + 0.5 * h * k2, u, p, extra)
        k4 = _rhs_extra(s + h * k3, u, p, extra)
        s = s + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return s[:4], s[4:]


def write_csv(path, log, angles=("q1", "q2")):
    cols = ["t", "u", *angles]
    data = np.column_stack([log[c] for c in cols])
    np.savetxt(path, data, delimiter=",", header=",".join(cols), comments="", fmt="%.10g")


try:
    import numba as _nb
    _jit = _nb.njit
except ImportError:  # pragma: no cover
    def _jit(f):
        return f


@_jit
def _run_fast(u, P, dt, nsub, out):
    """The same joint as verification/rig.py's (a vector RK4 of its right-hand side), compiled."""
    I, J, K, Mgl, D, b1, b2, Fc, vc = P[0], P[1], P[2], P[3], P[4], P[5], P[6], P[7], P[8]
    x = np.zeros(4)
    h = dt / nsub
    for k in range(u.shape[0]):
        out[k] = x
        for _ in range(nsub):
            ks = np.zeros((4, 4))
            for st in range(4):
                c = 0.0 if st == 0 else (0.5 if st < 3 else 1.0)
                s = x + c * h * ks[st - 1] if st > 0 else x.copy()
                spring = K * (s[0] - s[2]) + D * (s[1] - s[3])
                ks[st, 0] = s[1]
                ks[st, 1] = -(Mgl * math.sin(s[0]) + spring + b1 * s[1]) / I
                ks[st, 2] = s[3]
                ks[st, 3] = (u[k] + spring - b2 * s[3] - Fc * math.tanh(s[3] / vc)) / J
            x = x + h / 6.0 * (ks[0] + 2 * ks[1] + 2 * ks[2] + ks[3])


def play(truth: dict, u, t, dt: float, seed: int = 1, noise: float = 1e-4, counts: int = 65536):
    """A torque sequence u (at times t, period dt) played on the truth by the compiled rig (4 RK4 sub-steps,
    tanh Coulomb with v_c = 1e-3), both angles measured with Gaussian noise and the encoder's quantizer:
    (log {t, u, q1, q2}, the rig's states X). truth: I, J, K, Mgl and optionally D, b1, b2, Fc."""
    u = np.ascontiguousarray(u, dtype=float)
    n = len(u)
    X = np.empty((n, 4))
    P = np.array([truth["I"], truth["J"], truth["K"], truth["Mgl"], truth.get("D", 0.0), truth.get("b1", 0.0),
                  truth.get("b2", 0.0), truth.get("Fc", 0.0), 1e-3])
    _run_fast(u, P, dt, 4, X)
    rng = np.random.default_rng(seed)
    Y = X[:, [0, 2]] + noise * rng.standard_normal((n, 2))
    d = 2 * math.pi / counts
    Y = np.floor(Y / d + 0.5) * d
    return {"t": np.asarray(t, float), "u": u, "q1": Y[:, 0], "q2": Y[:, 1]}, X
