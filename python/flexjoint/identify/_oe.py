"""Output-error refinement of the identification, through the core's plant (docs/identification.md).

The measured angle(s) against the angle(s) that the C core's plant (fj_plant through
``flexjoint.plant.Plant``: RK4 with sub-steps, the torque held over each sample, motor Coulomb friction
as the core has it: the exact stick-slip step after each sub-step) gives from the logged torque:

    y1[k] = q1(t_k; p, x0_w) + c1,    y2[k] = q2(t_k; p, x0_w) + c2         (k in window w)
    min over p = (I, J, K, Mgl, c1, c2, D, b1, b2, Fc) and x0_1 .. x0_W of
        sum_w sum_k |y_meas[k] - y[k]|^2                                   (scipy.optimize.least_squares)

Multiple shooting: the fit uses a few windows of the log (default at most 6 of 5 s, spread over the fitted
part), each with its own initial state x0_w = [q1, q1', q2, q2'] (true, not measured, coordinates): the
simulated angle cannot drift over a long log, the cost per evaluation and the memory are bounded (the
Jacobian has rows of at most 6 x 5 s x fs x sensors), and each window is short enough that a start within
the equation-error fit's bias is inside the basin of the global minimum. A first pass on short (1 s)
windows brings a poor start (the equation-error fit's errors-in-variables bias) close before the 5 s pass.

Jacobian: forward differences; a parameter is one plant run per window, the initial states of all windows
are perturbed together (window w's state affects window w only), so a Jacobian costs (n_p + 4) runs of the
windows. Standard errors: the sandwich covariance of the residuals summed in 0.25 s blocks (accounts for a
residual that is not white over shorter times; for white residuals it is the usual s^2 (J'J)^-1).
"""
from __future__ import annotations

import math
import types

import numpy as np

from . import _fit

GLOBAL = ("I", "J", "K", "Mgl", "c1", "c2", "D", "b1", "b2", "Fc")
PLANT_KEY = {"D": "transmission_damping", "b1": "link_viscous_friction", "b2": "motor_viscous_friction",
             "Fc": "motor_coulomb_friction"}
SUBSTEPS = 4
BIG = 1.0   # residual (rad) of a sample where the simulation failed (a parameter set the plant refuses)


def windows(rows: np.ndarray, length: int, count: int, min_len: int):
    """Up to `count` windows of `length` samples (or a whole shorter run of >= min_len), from the runs of
    True in rows, spread evenly over them."""
    cand = []
    for a, b in _fit.segments(rows, min_len):
        n = (b - a) // length
        if n == 0:
            cand.append((a, b))
        for i in range(n):
            cand.append((a + i * length, a + (i + 1) * length))
    if len(cand) <= count:
        return cand
    pick = np.unique(np.round(np.linspace(0, len(cand) - 1, count)).astype(int))
    return [cand[i] for i in pick]


class OutputError:
    """Residuals of measured minus simulated angles on windows of a log, for free globals + states."""

    def __init__(self, lg, sensors: str, wins, free: list, fixed: dict):
        self.lg, self.sensors, self.wins = lg, sensors, list(wins)
        self.free, self.fixed = list(free), dict(fixed)
        self.ng = len(self.free)
        self.dt = lg.dt
        self.u = [np.ascontiguousarray(lg.u[a:b], float) for a, b in self.wins]
        ys = []
        for a, b in self.wins:
            cols = [lg.q1[a:b]] if sensors in ("both", "link") else []
            if sensors in ("both", "motor"):
                cols.append(lg.q2[a:b])
            ys.append(np.concatenate(cols))
        self.y = ys
        self.nrow = [len(y) for y in ys]
        self.offs = np.concatenate([[0], np.cumsum(self.nrow)])

    # parameters --------------------------------------------------------------------------------------
    def params(self, z):
        p = dict(self.fixed)
        p.update(zip(self.free, (float(v) for v in z[: self.ng])))
        return p

    def states(self, z):
        return np.asarray(z[self.ng:], float).reshape(len(self.wins), 4)

    def config(self, p):
        plant = {"I": p["I"], "J": p["J"], "K": p["K"], "Mgl": p["Mgl"], "encoder_counts_per_rev": 0,
                 "measurement_noise_std": 0.0, "measurement_delay": 0, "torque_lag": 0.0}
        for k, key in PLANT_KEY.items():
            plant[key] = float(p.get(k, 0.0))
        return {"plant": plant, "simulation": {"dt": self.dt, "plant_substeps": SUBSTEPS}}

    def simulate(self, p, X0):
        """The angles (measured coordinates) of every window, concatenated per window as self.y; None where
        the plant refuses the parameters or the run fails."""
        from ..plant import Plant
        from .._lib import FlexjointError
        from ..config import ConfigError
        out = []
        try:
            plant = Plant(self.config(p))
        except (ConfigError, FlexjointError):
            return [None] * len(self.wins)
        with plant:
            for w, u in enumerate(self.u):
                try:
                    plant.reset(X0[w])
                    x = plant.run(u).x
                except FlexjointError:
                    out.append(None)
                    continue
                cols = [x[:, 0] + p["c1"]] if self.sensors in ("both", "link") else []
                if self.sensors in ("both", "motor"):
                    cols.append(x[:, 2] + p["c2"])
                s = np.concatenate(cols)
                out.append(s if np.all(np.isfinite(s)) else None)
        return out

    def _res(self, sims):
        return np.concatenate([self.y[w] - s if s is not None else np.full(self.nrow[w], BIG)
                               for w, s in enumerate(sims)])

    def residual(self, z):
        return self._res(self.simulate(self.params(z), self.states(z)))

    def jac(self, z, steps):
        """r(z) and the Jacobian as one block per window: [d r_w / d globals, d r_w / d x0_w] (rows_w x
        (n_globals + 4)); the other windows' states do not enter window w."""
        r0 = self.residual(z)
        blocks = [np.zeros((self.nrow[w], self.ng + 4)) for w in range(len(self.wins))]

        def put(rp, col, h):
            d = (rp - r0) / h
            for w, B in enumerate(blocks):
                B[:, col] = d[self.offs[w]:self.offs[w + 1]]
        for i in range(self.ng):
            zp = np.array(z, float)
            zp[i] += steps[i]
            put(self.residual(zp), i, steps[i])
        p = self.params(z)
        X0 = self.states(z)
        for s in range(4):
            Xp = X0.copy()
            h = steps[self.ng + s]
            Xp[:, s] += h
            put(self._res(self.simulate(p, Xp)), self.ng + s, h)
        return r0, blocks

    def normal(self, blocks, r, scale):
        """J'J and J'r of the whole problem (scaled columns) from the window blocks (small products only:
        a large matrix product would fight over the 2 cores' BLAS threads)."""
        ng, W = self.ng, len(self.wins)
        n = ng + 4 * W
        A = np.zeros((n, n))
        g = np.zeros(n)
        for w, B in enumerate(blocks):
            idx = np.r_[0:ng, ng + 4 * w:ng + 4 * w + 4]
            Bs = B * scale[idx]
            rw = r[self.offs[w]:self.offs[w + 1]]
            for a in range(0, len(rw), 2000):     # row chunks keep every product small
                Bc = Bs[a:a + 2000]
                A[np.ix_(idx, idx)] += Bc.T @ Bc
                g[idx] += Bc.T @ rw[a:a + 2000]
        return A, g

    def covariance(self, z, blocks, r, block_len: int):
        """Sandwich covariance of z, the residuals summed in blocks of block_len samples of each window
        (both angles of a sample in the same block)."""
        scale = np.ones(len(z))
        A, _ = self.normal(blocks, r, scale)
        Ainv = np.linalg.pinv(A, rcond=1e-13)
        ng = self.ng
        G = []
        nch = 2 if self.sensors == "both" else 1
        for w, B in enumerate(blocks):
            idx = np.r_[0:ng, ng + 4 * w:ng + 4 * w + 4]
            rw = r[self.offs[w]:self.offs[w + 1]]
            n = len(rw) // nch
            gw = B * rw[:, None]
            gw = sum(gw[c * n:(c + 1) * n] for c in range(nch))
            for a in range(0, n, block_len):
                row = np.zeros(len(z))
                row[idx] = gw[a:a + block_len].sum(axis=0)
                G.append(row)
        G = np.array(G)
        m = len(G)
        S = (G.T @ G) * m / max(m - len(z), 1)
        return Ainv @ S @ Ainv

    def solve(self, z0, lower, upper, scale, max_iter=30):
        """Levenberg-Marquardt in the scaled variables z / scale, steps projected onto the bounds (the
        normal equations are n_z x n_z: cheap next to the simulations)."""
        scale = np.asarray(scale, float)
        steps = 1e-6 * scale
        z = np.clip(np.asarray(z0, float), lower, upper)
        r, J = self.jac(z, steps)
        cost = float(r @ r)
        if not np.isfinite(cost):
            return types.SimpleNamespace(x=z, cost=math.inf, nfev=1, status="not finite", fun=r, jac=J)
        lam, nfev, status = 1e-3, 1, "max_iter"
        for _ in range(max_iter):
            A, g = self.normal(J, r, scale)
            d = np.maximum(np.diag(A), 1e-300)
            accepted = False
            while lam < 1e10:
                try:
                    step = -np.linalg.solve(A + lam * np.diag(d), g)
                except np.linalg.LinAlgError:
                    lam *= 10
                    continue
                zn = np.clip(z + scale * step, lower, upper)
                rn = self.residual(zn)
                nfev += 1
                cn = float(rn @ rn)
                if cn < cost:
                    accepted = True
                    break
                lam *= 4
            if not accepted:
                status = "no decrease"
                break
            gain = (cost - cn) / max(cost, 1e-300)
            small = np.max(np.abs(zn - z) / scale) < 1e-8
            z, cost = zn, cn
            r, J = self.jac(z, steps)
            nfev += self.ng + 5
            lam = max(lam / 5, 1e-12)
            if gain < 1e-6 or small:
                status = "converged"
                break
        return types.SimpleNamespace(x=z, cost=0.5 * cost, nfev=nfev, status=status, fun=r, jac=J)


def fit_states(model: OutputError, p: dict, X0):
    """The initial state of each window alone (the parameters fixed): for validation."""
    m = OutputError(model.lg, model.sensors, model.wins, [], p)
    scale = np.tile([1e-2, 1e-1, 1e-2, 1e-1], len(model.wins))
    z0 = np.asarray(X0, float).ravel()
    res = m.solve(z0, np.full(z0.size, -np.inf), np.full(z0.size, np.inf), scale, max_iter=20)
    return m, res.x
