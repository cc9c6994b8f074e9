"""The lqg closed loop, sample by sample, in NumPy: the independent reference of the C++
(cpp/include/flexjoint/lqg.hpp, closed_loop.hpp), written from the equations at the top of
lqg.hpp with the gains of `design` (SciPy). Plant integrator, measurement and reference are
the ones of verification.sampled (the NumPy mirror of the loop). Slow: a Python loop."""
from __future__ import annotations

import math

import numpy as np

from flexjoint.config import Config
from flexjoint.report.lqg_design import CLIMB_FRACTION, RUNGS, design

from ..sampled import _Measurement, _transition, plant_step, sine_sum

NAN = float("nan")


def half_sample(yd, dt):
    """y_d^(j)(t + dt/2) from y_d^(m)(t), m = 0..4, by the truncated Taylor series (lqg.hpp)."""
    hh = 0.5 * dt
    return [sum(yd[m] * hh ** (m - j) / math.factorial(m - j) for m in range(j, 5)) for j in range(5)]


class LqgReference:
    """One lqg controller: step(y, yd, yd_half) -> (u, flags)."""

    def __init__(self, dt, model, bandwidth, observer_bandwidth, torque_limit=math.inf):
        self.d = design(dt, model["I"], model["J"], model["K"], model["Mgl"], bandwidth, observer_bandwidth)
        self.model = model
        self.dt = dt
        self.limit = torque_limit
        self.first = True
        self.rung = 0
        self.calm = 0
        self.xi = np.zeros(5)
        self.u_prev = 0.0

    def step(self, y, yd, yd_half):
        I, J, K, Mgl = (self.model[k] for k in ("I", "J", "K", "Mgl"))
        d = self.d
        if self.first:
            self.xi = np.array([y, 0.0, y + Mgl * math.sin(y) / K, 0.0, 0.0])
        else:
            qm = self.xi[0] + 0.5 * self.dt * self.xi[1]
            pred = d.phi @ self.xi + d.gu * self.u_prev + d.gg * (math.sin(qm) - qm)
            self.xi = pred + d.kalman * (y - pred[0])
        xd = np.array([yd[0], yd[1], yd[0] + (I * yd[2] + Mgl * math.sin(yd[0])) / K,
                       yd[1] + (I * yd[3] + Mgl * math.cos(yd[0]) * yd[1]) / K])
        y0, y1, y2, y4 = yd_half[0], yd_half[1], yd_half[2], yd_half[4]
        q2dd = y2 + (I * y4 + Mgl * (math.cos(y0) * y2 - math.sin(y0) * y1 * y1)) / K
        u_ff = J * q2dd + I * y2 + Mgl * math.sin(y0)
        err = self.xi[:4] - xd
        base = u_ff + self.xi[4]
        out = base - d.feedback[self.rung] @ err
        if math.isfinite(self.limit):
            while abs(out) > self.limit and self.rung < RUNGS - 1:
                self.rung += 1
                self.calm = 0
                out = base - d.feedback[self.rung] @ err
            if self.rung > 0:
                up = base - d.feedback[self.rung - 1] @ err
                self.calm = self.calm + 1 if abs(up) <= CLIMB_FRACTION * self.limit else 0
                if self.calm >= d.dwell[self.rung]:
                    self.rung -= 1
                    self.calm = 0
                    out = up
        self.first = False
        flags = 64 if self.rung > 0 else 0
        if abs(out) > self.limit:
            out = math.copysign(self.limit, out)
            flags |= 1
        self.u_prev = out
        return out, flags


def simulate_lqg_sampled(config=None, trace=False) -> dict:
    """Same run as flexjoint.simulate(config) for controller.kind = "lqg", in NumPy.
    Returns t, x, u, y_ref, y_meas, flags, x_hat (N x 4), d_hat, rung, diverged_at, n_valid."""
    cfg = config if isinstance(config, Config) else Config(config)
    data = cfg.data
    sim, ctrl = data["simulation"], data["controller"]
    if ctrl["kind"] != "lqg":
        raise ValueError("simulate_lqg_sampled: controller.kind must be lqg")
    h = sim["dt"]
    n = cfg.n_samples
    substeps = sim["plant_substeps"]
    bound = sim["divergence_bound"]
    p = {k: data["plant"][k] for k in ("I", "J", "K", "Mgl")}
    limit = math.inf if ctrl["torque_limit"] is None else ctrl["torque_limit"]
    c = LqgReference(h, dict(p), ctrl["bandwidth"], ctrl["observer_bandwidth"], limit)
    changes = list(data["plant_change"])
    x = np.array(data["plant"]["x0"], dtype=float)
    out = {"t": np.arange(n) * h, "x": np.full((n, 4), NAN), "u": np.full(n, NAN), "y_ref": np.full(n, NAN),
           "y_meas": np.full(n, NAN), "flags": np.zeros(n, dtype=np.int32), "x_hat": np.full((n, 4), NAN),
           "d_hat": np.full(n, NAN), "rung": np.zeros(n, dtype=np.int32)}
    meas = _Measurement(data["plant"])
    T_tr = data["reference"]["transition_time"]
    e0 = e1 = 0.0
    diverged_at, n_valid, next_change = NAN, n, 0
    for i in range(n):
        t = i * h
        while next_change < len(changes) and changes[next_change]["t"] <= t + 1e-9 * h:
            p.update({q: v for q, v in changes[next_change].items() if q != "t"})
            next_change += 1
        if not np.all(np.isfinite(x)) or np.max(np.abs(x)) > bound:
            diverged_at, n_valid = t, i
            break
        yd_user = sine_sum(data["reference"], t, 4)
        y = meas.measure(x[0])
        if i == 0:
            e0, e1 = y - yd_user[0], -yd_user[1]
        yd = list(yd_user)
        _transition(T_tr, e0, e1, t, 4, yd)
        yd_half = half_sample(yd, h)
        u, flags = c.step(y, yd, yd_half)
        out["x"][i], out["u"][i], out["y_ref"][i], out["y_meas"][i], out["flags"][i] = x, u, yd_user[0], y, flags
        out["x_hat"][i], out["d_hat"][i], out["rung"][i] = c.xi[:4], c.xi[4], c.rung
        x = plant_step(x, u, t, h, substeps, p, data["disturbance"])
    out["diverged_at"] = diverged_at
    out["n_valid"] = n_valid
    return out
