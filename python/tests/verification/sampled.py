"""The sampled-data algorithm of the C++ core, written again in NumPy.

Same plant integrator (RK4, u held, d at the stage times), same K-filter
discretization (exact for u held and y linear between samples), same
first-order-hold surface filters, same trapezoidal adaptation law, same order
of operations per sample. It exists to prove that the C++ computes the
algorithm documented in its headers: the two must agree to ~1e-9 (they differ
only by floating-point rounding). It is slow (a Python loop), and it is the
"pure NumPy" peer of the benchmarks.

Equations: see cpp/include/flexjoint/*.hpp; numbers below refer to the paper.
"""
from __future__ import annotations

import math

import numpy as np

from flexjoint.config import Config, effective_theta_bounds
# The measurement model (noise, quantizer, delay) is runtime code of the package (the MuJoCo integration
# makes the library's readings with it); the tests of this mirror check it against the C++.
from flexjoint.integrations._measurement import Measurement as _Measurement, NoiseSource  # noqa: F401

NAN = float("nan")


def expm(m: np.ndarray) -> np.ndarray:
    """Matrix exponential by scaling and squaring of a Taylor series (NumPy only)."""
    norm = np.abs(m).sum(axis=1).max()
    squarings = max(0, int(math.ceil(math.log2(norm / 0.25)))) if norm > 0.25 else 0
    a = m / (2.0 ** squarings)
    term = np.eye(m.shape[0])
    out = term.copy()
    for n in range(1, 24):
        term = term @ a / n
        out = out + term
    for _ in range(squarings):
        out = out @ out
    return out


def canonical(I, J, K, Mgl):
    """(a1, a2, a3, b0), eq. (9) corrected."""
    ij = I * J
    return K * (I + J) / ij, Mgl / I, K * Mgl / ij, K / ij


def x_to_z(x, I, J, K, Mgl):
    kj, ki = K / J, K / I
    return np.array([x[0], x[1], kj * x[0] + ki * x[2], kj * x[1] + ki * x[3]])


def sine_sum(table, t, order):
    d = [0.0] * (order + 1)
    for a, w, p in zip(table["amplitudes"], table["frequencies"], table["phases"]):
        arg = w * t + p
        s = a * math.sin(arg)
        d[0] += s
        if order >= 1:
            c = a * math.cos(arg)
            w2 = w * w
            d[1] += w * c
            if order >= 2:
                d[2] -= w2 * s
            if order >= 3:
                d[3] -= w2 * w * c
            if order >= 4:
                d[4] += w2 * w2 * s
    return d


def _transition(T, e0, e1, t, order, d):
    """Start-up transition of the reference (signals.hpp, ReferenceTransition)."""
    if T <= 0.0:
        return
    s = t / T
    if s > 700.0:
        return
    decay = math.exp(-s)
    scale = 1.0
    for m in range(order + 1):
        d[m] += scale * decay * (e0 * (1.0 + s - m) + e1 * T * (s - m))
        scale *= -1.0 / T


class _Lowpass:
    """tau x' + x = w, first-order hold (lowpass.hpp)."""

    def __init__(self, tau, h):
        r = h / tau
        one_minus_a = -math.expm1(-r)
        self.a, self.c0, self.c1 = 1.0 - one_minus_a, one_minus_a, 1.0 - one_minus_a / r
        self.inv_tau = 1.0 / tau
        self.x = self.w_prev = 0.0

    def feed(self, w, first):
        if first:
            self.x = w
        else:
            self.x = self.a * self.x + self.c0 * self.w_prev + self.c1 * (w - self.w_prev)
        self.w_prev = w

    def rate(self):
        return (self.w_prev - self.x) * self.inv_tau


class _KFilters:
    """Eq. (12) with the exact sampled update (kfilters.hpp)."""

    def __init__(self, k, h):
        self.k = np.asarray(k, dtype=float)
        a0 = np.zeros((4, 4))
        a0[0, 1] = a0[1, 2] = a0[2, 3] = 1.0
        a0[:, 0] = -self.k
        m = np.zeros((12, 12))
        m[0:4, 0:4] = a0 * h
        m[0:4, 4:8] = np.eye(4) * h
        m[4:8, 8:12] = np.eye(4)
        e = expm(m)
        self.phi, g0, g1 = e[0:4, 0:4], e[0:4, 4:8], e[0:4, 8:12]
        self.g0k, self.g1k = g0 @ self.k, g1 @ self.k
        self.g0e2, self.g1e2, self.g0e4, self.g1e4 = g0[:, 1], g1[:, 1], g0[:, 3], g1[:, 3]
        self.xi = np.zeros((4, 5))
        self.y_prev = self.sin_prev = 0.0
        a0_inv = np.linalg.inv(a0)
        self.a0_inv_k, self.a0_inv_e2, self.a0_inv_e4 = a0_inv @ self.k, a0_inv[:, 1], a0_inv[:, 3]

    def reset_at_rest(self, y0):
        self.reset(y0)
        self.xi[:, 0] = -self.a0_inv_k * y0
        self.xi[:, 1] = self.a0_inv_e2 * y0
        self.xi[:, 2] = self.a0_inv_e2 * self.sin_prev
        self.xi[:, 3] = self.a0_inv_e4 * self.sin_prev

    def reset(self, y0):
        self.xi = np.zeros((4, 5))
        self.y_prev, self.sin_prev = y0, math.sin(y0)

    def update(self, y, u_prev):
        s = math.sin(y)
        dy, ds = y - self.y_prev, s - self.sin_prev
        n = self.phi @ self.xi
        n[:, 0] += self.g0k * self.y_prev + self.g1k * dy
        n[:, 1] -= self.g0e2 * self.y_prev + self.g1e2 * dy
        n[:, 2] -= self.g0e2 * self.sin_prev + self.g1e2 * ds
        n[:, 3] -= self.g0e4 * self.sin_prev + self.g1e4 * ds
        n[:, 4] += self.g0e4 * u_prev
        self.xi = n
        self.y_prev, self.sin_prev = y, s

    def estimate(self, a1, a2, a3, b0):
        xi = self.xi
        return xi[:, 0] + a1 * xi[:, 1] + a2 * xi[:, 2] + a3 * xi[:, 3] + b0 * xi[:, 4]


def plant_step(x, u, t, h, substeps, p, disturbance):
    """x after one sample period h from time t with u held: `substeps` classic RK4 steps, d(t) at
    each stage time (as Plant::step)."""
    hs = h / substeps
    for m in range(substeps):
        t0 = t + m * hs
        d0 = _disturbance(disturbance, t0)
        dm = _disturbance(disturbance, t0 + 0.5 * hs)
        d1 = _disturbance(disturbance, t0 + hs)
        k1 = _plant_rhs(x, u, d0, p)
        k2 = _plant_rhs(x + 0.5 * hs * k1, u, dm, p)
        k3 = _plant_rhs(x + 0.5 * hs * k2, u, dm, p)
        k4 = _plant_rhs(x + hs * k3, u, d1, p)
        x = x + (hs / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)
    return x


LOSS_KEYS = ("link_viscous_friction", "motor_viscous_friction", "motor_coulomb_friction", "transmission_damping",
             "torque_lag")


def plant_step_lossy(x, tau, u, t, h, substeps, p, losses, disturbance):
    """The plant with losses (plant.hpp): per sub-step one RK4 step of the smooth part on
    [q1, q1', q2, q2', tau] (tau' = (u - tau)/T; T = 0: tau = u), then the exact Coulomb step
    v <- sgn(v) max(|v| - hs Fc/J, 0) (q2 kept when stuck over the whole sub-step). Returns (x, tau)."""
    b1, b2, fc, damping, lag = (losses[k] for k in LOSS_KEYS)

    def rhs(y, d):
        coupling = p["K"] * (y[0] - y[2]) + damping * (y[1] - y[3])
        torque = y[4] if lag > 0 else u
        return np.array([y[1], -(p["Mgl"] * math.sin(y[0]) + coupling + b1 * y[1]) / p["I"], y[3],
                         (torque + coupling - b2 * y[3] - d) / p["J"], (u - y[4]) / lag if lag > 0 else 0.0])
    hs = h / substeps
    y = np.array([*x, tau if lag > 0 else u], dtype=float)
    dv = hs * fc / p["J"]
    for m in range(substeps):
        t0 = t + m * hs
        d0 = _disturbance(disturbance, t0)
        dm = _disturbance(disturbance, t0 + 0.5 * hs)
        d1 = _disturbance(disturbance, t0 + hs)
        k1 = rhs(y, d0)
        k2 = rhs(y + 0.5 * hs * k1, dm)
        k3 = rhs(y + 0.5 * hs * k2, dm)
        k4 = rhs(y + hs * k3, d1)
        y1 = y + (hs / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)
        if dv > 0:
            if abs(y1[3]) <= dv:
                y1[3] = 0.0
                if y[3] == 0.0:
                    y1[2] = y[2]
            else:
                y1[3] -= math.copysign(dv, y1[3])
        y = y1
    return y[:4], y[4]


def _plant_rhs(x, u, d, p):
    spring = p["K"] * (x[0] - x[2])
    return np.array([x[1], -(p["Mgl"] * math.sin(x[0]) + spring) / p["I"], x[3], (u + spring - d) / p["J"]])


def _disturbance(dist, t):
    if dist["kind"] == "sine":
        return dist["amplitude"] * math.sin(dist["frequency"] * t)
    if dist["kind"] == "step":
        return dist["amplitude"] if t >= dist["step_time"] else 0.0
    return 0.0


def simulate_sampled(config=None) -> dict:
    """Same run as flexjoint.simulate(config), in NumPy. Returns the same
    arrays (t, x, u, y_ref, z_hat, z_hat_true_params, theta_hat, status,
    diverged_at, n_valid)."""
    cfg = config if isinstance(config, Config) else Config(config)
    data = cfg.data
    sim, ctrl = data["simulation"], data["controller"]
    h = sim["dt"]
    n = cfg.n_samples
    substeps = sim["plant_substeps"]
    bound = sim["divergence_bound"]
    p = {k: data["plant"][k] for k in ("I", "J", "K", "Mgl")}
    p0 = dict(p)
    changes = list(data["plant_change"])
    kind = ctrl["kind"]
    x = np.array(data["plant"]["x0"], dtype=float)
    out = {"t": np.full(n, NAN), "x": np.full((n, 4), NAN), "u": np.full(n, NAN), "y_ref": np.full(n, NAN),
           "z_hat": np.full((n, 4), NAN), "z_hat_true_params": np.full((n, 4), NAN),
           "theta_hat": np.full((n, 4), NAN), "status": np.zeros(n, dtype=np.int32),
           "y_meas": np.full(n, NAN), "flags": np.zeros(n, dtype=np.int32)}
    meas = _Measurement(data["plant"])
    losses = {k: data["plant"][k] for k in LOSS_KEYS}
    lossy = any(v != 0 for v in losses.values())
    tau = 0.0
    T_tr = data["reference"]["transition_time"]
    tr_e0 = tr_e1 = 0.0
    limit = math.inf if ctrl["torque_limit"] is None else ctrl["torque_limit"]
    bounds = effective_theta_bounds(ctrl)
    th_min = np.array([-math.inf] * 4 if bounds is None else [b[0] for b in bounds])
    th_max = np.array([math.inf] * 4 if bounds is None else [b[1] for b in bounds])
    saturated = False

    kf = _KFilters(ctrl["observer_gains"], h) if kind in ("open-loop", "adsc") else None
    taus = ctrl["filter_time_constants"]
    filters = [_Lowpass(tau, h) for tau in taus] if kind in ("dsc", "adsc") else []
    l = ctrl["surface_gains"]
    k = ctrl["observer_gains"]
    lam = np.asarray(ctrl["adaptation_gains"], dtype=float)
    le = 0.5 * h * lam * ctrl["leakage"]
    theta_decay, theta_gain = (1.0 - le) / (1.0 + le), 0.5 * h * lam / (1.0 + le)
    theta = np.asarray(ctrl["theta0"], dtype=float).copy()
    g_prev = np.zeros(4)
    model = canonical(*(p0[q] for q in ("I", "J", "K", "Mgl")))  # baselines: nominal model
    u_prev = 0.0
    diverged_at = NAN
    n_valid = n
    next_change = 0
    aof = None

    for i in range(n):
        t = i * h
        while next_change < len(changes) and changes[next_change]["t"] <= t + 1e-9 * h:
            p.update({q: v for q, v in changes[next_change].items() if q != "t"})
            next_change += 1
        if not np.all(np.isfinite(x)) or np.max(np.abs(x)) > bound:
            diverged_at, n_valid = t, i
            out["status"][i:] = 1
            break
        first = i == 0
        order = 4 if kind in ("backstepping", "aof") else 1
        yd_user = sine_sum(data["reference"], t, order)
        y = meas.measure(x[0])
        if first:
            tr_e0, tr_e1 = y - yd_user[0], -yd_user[1]
        yd = list(yd_user)
        _transition(T_tr, tr_e0, tr_e1, t, order, yd)
        flags = 0
        if kind == "open-loop":
            u = sine_sum(ctrl["open_loop_input"], t, 0)[0]
            if first:
                kf.reset(y)
            else:
                kf.update(y, u_prev)
        elif kind == "aof":
            if aof is None:
                from .aof import AofController
                aof = AofController(ctrl, h, bounds)
            u = aof.step(y, yd)
            flags = aof.flags
        elif kind == "adsc":
            if not first:
                kf.update(y, u_prev)
            elif ctrl["kfilter_init"] == "rest":
                kf.reset_at_rest(y)
            else:
                kf.reset(y)
            xi = kf.xi
            s1 = y - yd[0]
            psi = np.array([xi[1, 1], xi[1, 2], xi[1, 3], l[0] * s1 + xi[1, 0] - yd[1]])
            g = psi * s1
            if not first:
                if saturated:
                    theta = theta_decay * theta
                else:
                    theta = theta_decay * theta + theta_gain * (g_prev + g)
                projected = np.minimum(np.maximum(theta, th_min), th_max)
                if np.any(projected != theta):
                    flags |= 2
                theta = projected
            g_prev = g
            v1, v2, v3, v4 = xi[0, 4], xi[1, 4], xi[2, 4], xi[3, 4]
            v2_bar = -float(theta @ psi)
            filters[0].feed(v2_bar, first)
            s2 = v2 - filters[0].x
            v3_bar = -l[1] * s2 + k[1] * v1 + filters[0].rate()
            filters[1].feed(v3_bar, first)
            s3 = v3 - filters[1].x
            v4_bar = -l[2] * s3 + k[2] * v1 + filters[1].rate()
            filters[2].feed(v4_bar, first)
            s4 = v4 - filters[2].x
            u = -l[3] * s4 + k[3] * v1 + filters[2].rate() - ctrl["robust_term"]
        else:
            a1, a2, a3, b0 = model
            c1, c2, c3, c4 = l
            z = x_to_z(x, *(p0[q] for q in ("I", "J", "K", "Mgl")))
            sn = math.sin(z[0])
            if kind == "backstepping":
                cs = math.cos(z[0])
                z1 = [z[0], z[1], z[2] - a1 * z[0] - a2 * sn, z[3] - a1 * z[1] - a2 * cs * z[1]]
                sz = [sn, cs * z1[1], -sn * z1[1] * z1[1] + cs * z1[2]]
                e1 = [z1[j] - yd[j] for j in range(4)]
                al1 = [yd[j + 1] - c1 * e1[j] for j in range(4)]
                e2 = [z1[j + 1] - al1[j] for j in range(3)]
                al2 = [-e1[j] - c2 * e2[j] + a1 * z1[j] + a2 * sz[j] + al1[j + 1] for j in range(3)]
                e3, e3_dot = z[2] - al2[0], z[3] - al2[1]
                al3 = -e2[0] - c3 * e3 + al2[1]
                al3_dot = -e2[1] - c3 * e3_dot + al2[2]
                e4 = z[3] - al3
                u = (a3 * sn + al3_dot - e3 - c4 * e4) / b0
            else:  # dsc
                e1 = z[0] - yd[0]
                filters[0].feed(yd[1] - c1 * e1, first)
                e2 = z[1] - filters[0].x
                filters[1].feed(-e1 - c2 * e2 + a1 * z[0] + a2 * sn + filters[0].rate(), first)
                e3 = z[2] - filters[1].x
                filters[2].feed(-e2 - c3 * e3 + filters[1].rate(), first)
                e4 = z[3] - filters[2].x
                u = (a3 * sn + filters[2].rate() - e3 - c4 * e4) / b0
        if not math.isfinite(u):
            diverged_at, n_valid = t, i
            out["status"][i:] = 2
            break
        applied = min(max(u, -limit), limit)
        if applied != u:
            flags |= 1
        saturated = applied != u
        u = applied

        out["t"][i], out["x"][i], out["u"][i], out["y_ref"][i] = t, x, u, yd_user[0]
        out["y_meas"][i], out["flags"][i] = y, flags
        true_c = canonical(p["I"], p["J"], p["K"], p["Mgl"])
        if kind == "open-loop":
            out["z_hat"][i] = out["z_hat_true_params"][i] = kf.estimate(*true_c)
        elif kind == "adsc":
            th4 = max(theta[3], 1e-3)
            b0_hat = 1.0 / th4
            out["z_hat"][i] = kf.estimate(theta[0] * b0_hat, theta[1] * b0_hat, theta[2] * b0_hat, b0_hat)
            out["z_hat_true_params"][i] = kf.estimate(*true_c)
            out["theta_hat"][i] = theta
        elif kind == "aof":
            th = aof.theta
            out["z_hat"][i] = aof.estimate(th[0] / th[3], th[1] / th[3], th[2] / th[3], 1.0 / th[3])
            out["z_hat_true_params"][i] = aof.estimate(*true_c)
            out["theta_hat"][i] = th

        if lossy:
            x, tau = plant_step_lossy(x, tau, u, t, h, substeps, p, losses, data["disturbance"])
        else:
            x = plant_step(x, u, t, h, substeps, p, data["disturbance"])
        u_prev = u

    out["t"][n_valid:] = np.arange(n_valid, n) * h
    out["diverged_at"] = diverged_at
    out["n_valid"] = n_valid
    return out
