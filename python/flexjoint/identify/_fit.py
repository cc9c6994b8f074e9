"""Equation-error estimation of the joint's physical parameters on filtered signals (docs/identification.md).

Every term of the model is passed through the same zero-phase low-pass L (Butterworth, order 4, forward and
backward), and the derivatives are central differences of the filtered angles, so the filtered equations

    L[I q1'' + Mgl sin(q1 - c1) + K (q1 - q2 - (c1 - c2)) + D (q1' - q2') + b1 q1'] = 0
    L[J q2'' - K (q1 - q2 - (c1 - c2)) - D (q1' - q2') + b2 q2' + Fc tanh(q2'/vc)] = L[u]

(vc = 1e-3 rad/s: the Coulomb term regularized as the simulators do it, so the stick phases follow
the same law) hold exactly for the true parameters up to the measurement noise. With both angles they are linear in
[I, J, K, Mgl cos c1, Mgl sin c1, K (c1 - c2), D, b1, b2, Fc]; with the link angle only, q2 is eliminated
(D = 0): q2 = q1 + (I q1'' + G + b1 q1') / K with G = Mgl sin(q1 - c1), and the motor equation becomes a
4th-order equation in q1, nonlinear in the physical parameters, solved by Gauss-Newton
(scipy.optimize.least_squares) from the linear estimate of its theta = [I + J, I J / K, J Mgl / K, Mgl, ...].
The torque is held over each sample: its filtered value at t_k is that of (u_{k-1} + u_k) / 2, which is what
the central second difference of the angle sees.

Standard errors: the sandwich covariance with the residuals summed in contiguous blocks (a block is much
longer than the filter's memory, so the filtered residuals of two blocks are nearly independent).
"""
from __future__ import annotations

import math

import numpy as np

# SciPy is imported where it is used: `import flexjoint` (runtime, NumPy only) must not need it.

def _sosfiltfilt(sos, x, padlen):
    from scipy import signal

    return signal.sosfiltfilt(sos, x, padlen=padlen)


PHYS = ("I", "J", "K", "Mgl", "c1", "D", "b1", "b2", "Fc", "c2")


def segments(mask: np.ndarray, min_len: int):
    """(start, stop) of the runs of True of at least min_len samples."""
    m = np.concatenate([[False], mask, [False]]).astype(np.int8)
    d = np.diff(m)
    starts, stops = np.flatnonzero(d == 1), np.flatnonzero(d == -1)
    return [(int(a), int(b)) for a, b in zip(starts, stops) if b - a >= min_len]


class Filtered:
    """The filtered signals and their derivatives on the usable samples (NaN elsewhere)."""

    def __init__(self, log, fc: float, derivs: int):
        self.dt = log.dt
        fs = 1.0 / log.dt
        if not 0 < fc < 0.45 * fs:
            raise ValueError(f"filter bandwidth {fc} Hz: need 0 < bandwidth < 0.45 x the sample rate ({0.45 * fs:.4g} Hz)")
        self.fc = fc
        self.edge = int(math.ceil(5.0 * fs / fc)) + derivs + 2
        from scipy import signal

        self.sos = signal.butter(4, fc, fs=fs, output="sos")
        finite = np.isfinite(log.u)
        for q in (log.q1, log.q2):
            if q is not None:
                finite &= np.isfinite(q)
        self.segs = segments(finite, 3 * self.edge + 10)
        n = log.n
        self.usable = np.zeros(n, bool)
        for a, b in self.segs:
            self.usable[a + self.edge:b - self.edge] = True
        if log.clipped is not None and log.clipped.any():
            near = np.convolve(log.clipped.astype(float), np.ones(2 * self.edge + 1), mode="same") > 0
            self.usable &= ~near
        self.n = n

    def lp(self, x):
        out = np.full(self.n, np.nan)
        for a, b in self.segs:
            out[a:b] = _sosfiltfilt(self.sos, x[a:b], padlen=min(b - a - 1, 2 * self.edge))
        return out

    def d(self, xf, k):
        """k-th derivative (central differences) of a filtered signal."""
        h = self.dt
        y = xf
        while k >= 2:
            z = np.full_like(y, np.nan)
            z[1:-1] = (y[2:] - 2 * y[1:-1] + y[:-2]) / (h * h)
            y, k = z, k - 2
        if k == 1:
            z = np.full_like(y, np.nan)
            z[1:-1] = (y[2:] - y[:-2]) / (2 * h)
            y = z
        return y


def held_u(u):
    """(u_{k-1} + u_k) / 2: the torque held over each sample as the central differences see it."""
    out = np.array(u, float)
    out[1:] = 0.5 * (u[1:] + u[:-1])
    return out


def block_cov(Jr: np.ndarray, r: np.ndarray, block: np.ndarray):
    """Sandwich covariance of the least-squares estimate with residuals summed per block."""
    JtJ = Jr.T @ Jr
    try:
        Ainv = np.linalg.pinv(JtJ, rcond=1e-13)
    except np.linalg.LinAlgError:
        return np.full(JtJ.shape, np.nan)
    return Ainv @ block_meat(Jr * r[:, None], block) @ Ainv


def block_meat(g: np.ndarray, block: np.ndarray) -> np.ndarray:
    """The middle of a sandwich covariance: the score rows g (one per sample, one column per parameter)
    summed per block, centred, G'G with the small-sample factor m / (m - p) of m blocks and p parameters."""
    ids, inv = np.unique(block, return_inverse=True)
    G = np.zeros((len(ids), g.shape[1]))
    np.add.at(G, inv, g)
    G -= G.mean(axis=0)
    return G.T @ G * len(ids) / max(len(ids) - g.shape[1], 1)


class Problem:
    """Residual rows r(p) of the filtered equations on a set of samples, for the free parameters."""

    def __init__(self, F: Filtered, log, sensors: str, rows: np.ndarray, free: list[str], fixed: dict,
                 vc_sign: float):
        self.F, self.sensors, self.rows, self.free, self.fixed = F, sensors, rows, list(free), dict(fixed)
        self.vc = vc_sign
        lp, d = F.lp, F.d
        U = lp(held_u(np.nan_to_num(log.u)))[rows]
        self.U = U
        if sensors == "both":
            q1f, q2f = lp(log.q1), lp(log.q2)
            self.A1, self.A2 = d(q1f, 2)[rows], d(q2f, 2)[rows]
            V1f, V2f = d(q1f, 1), d(q2f, 1)
            self.V1, self.V2 = V1f[rows], V2f[rows]
            self.DQ = (q1f - q2f)[rows]
            self.S, self.C = lp(np.sin(log.q1))[rows], lp(np.cos(log.q1))[rows]
            self.SG = lp(np.tanh(np.nan_to_num(V2f) / vc_sign))[rows]
        else:
            q1f = lp(log.q1)
            self.q1f = q1f
            self.A = [q1f[rows]] + [d(q1f, k)[rows] for k in (1, 2, 3, 4)]
            sf, cf = lp(np.sin(log.q1)), lp(np.cos(log.q1))
            self.S = [sf[rows]] + [d(sf, k)[rows] for k in (1, 2)]
            self.C = [cf[rows]] + [d(cf, k)[rows] for k in (1, 2)]
            self._V = d(q1f, 1)[rows]
            self.SG = lp(np.tanh(np.nan_to_num(d(q1f, 1)) / vc_sign))[rows]
        self.scale_link = self.scale_motor = 1.0

    def params(self, x):
        p = dict(self.fixed)
        p.update(zip(self.free, x))
        return p

    def q2dot(self, p):
        """The motor velocity of the link-only model (filtered), for the Coulomb term's sign."""
        A, S, C = self.A, self.S, self.C
        G1 = p["Mgl"] * (math.cos(p["c1"]) * S[1] - math.sin(p["c1"]) * C[1])
        return A[1] + (p["I"] * A[3] + G1 + p["b1"] * A[2]) / p["K"]

    def residual(self, x):
        p = self.params(x)
        if self.sensors == "both":
            gs, gc = p["Mgl"] * math.cos(p["c1"]), p["Mgl"] * math.sin(p["c1"])
            spring = p["K"] * (self.DQ - (p["c1"] - p["c2"])) + p["D"] * (self.V1 - self.V2)
            r1 = p["I"] * self.A1 + gs * self.S - gc * self.C + spring + p["b1"] * self.V1
            r2 = p["J"] * self.A2 - spring + p["b2"] * self.V2 + p["Fc"] * self.SG - self.U
            return np.concatenate([r1 / self.scale_link, r2 / self.scale_motor])
        A, S, C = self.A, self.S, self.C
        cs, sn = math.cos(p["c1"]), math.sin(p["c1"])
        G = [p["Mgl"] * (cs * S[k] - sn * C[k]) for k in range(3)]
        I, J, K, b1, b2 = p["I"], p["J"], p["K"], p["b1"], p["b2"]
        q2d = A[1] + (I * A[3] + G[1] + b1 * A[2]) / K
        q2dd = A[2] + (I * A[4] + G[2] + b1 * A[3]) / K
        r = J * q2dd + I * A[2] + G[0] + b1 * A[1] + b2 * q2d + p["Fc"] * self.SG - self.U
        return r / self.scale_motor

    def solve(self, x0):
        from scipy import optimize

        res = optimize.least_squares(self.residual, x0, method="lm", x_scale=np.maximum(np.abs(x0), 1e-6),
                                     xtol=1e-12, ftol=1e-12, max_nfev=200 * (len(x0) + 1))
        return res.x, res

    def jac(self, x):
        J = np.empty((len(self.residual(x)), len(x)))
        for i in range(len(x)):
            h = 1e-6 * max(abs(x[i]), 1e-3)
            xp, xm = x.copy(), x.copy()
            xp[i] += h
            xm[i] -= h
            J[:, i] = (self.residual(xp) - self.residual(xm)) / (2 * h)
        return J


def linear_start_both(P: Problem):
    """Linear least squares in [I, J, K, Mgl cos c1, Mgl sin c1, K (c1 - c2), D, b1, b2, Fc]."""
    z = np.zeros_like(P.A1)
    one = np.ones_like(P.A1)
    L = np.column_stack([P.A1, z, P.DQ, P.S, -P.C, -one, P.V1 - P.V2, P.V1, z, z])
    M = np.column_stack([z, P.A2, -P.DQ, z, z, one, -(P.V1 - P.V2), z, P.V2, P.SG])
    return L, M


def linear_start_link(P: Problem):
    """Linear least squares of the link-only equation in its theta."""
    A, S, C = P.A, P.S, P.C
    cols = [A[2], A[4], A[3], A[1], S[0], C[0], S[2], C[2], S[1], C[1], P.SG]
    return np.column_stack(cols)
