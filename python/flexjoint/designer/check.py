"""The check of `flexjoint.design`: the designed controller (`flexjoint.Controller`, the core's
controller component, one sample at a time) against a plant of its own, vectorized over the runs:

    I q1'' + Mgl sin q1 + K (q1 - q2) + D (q1' - q2') + b1 q1'            = 0
    J q2'' + K (q2 - q1) + D (q2' - q1') + b2 q2' + Fc tanh(q2' / v_c)    = tau
    T tau' = u - tau          (first-order torque lag, exact over each RK4 sub-step; T = 0: tau = u)

classic RK4 with 4 sub-steps per sample, u held over the sample; the reading q1 plus Gaussian noise,
quantized to the encoder's counts, delayed by a whole number of samples. v_c = 1e-2 rad/s (the dob's
coulomb_velocity default; 1e-3 needs 8 RK4 sub-steps per sample on a 0.3 kg m^2 motor and 4x the time).

Scenario of each run (issue 21): at rest at 0 for `idle` s, then the fastest degree-9 move 0 -> 1 rad for
50 % of the torque limit on the nominal plant, then `dwell` s at rest. Runs: the 16 corners of the
uncertainty box (or of the per-parameter ranges given), `n_random` points inside it (seeded) and the
nominal plant, each without friction and with every friction level given. Figures per run: max |e| during the move, the residual max |e| from
0.5 s after arrival to the end, u HF RMS over the same window (`report.metrics.u_hf_rms`'s filter), the
samples at the torque limit after 0.5 s, the share of samples with theta_hat on a bound, faults, a
non-finite value, a lost link (|e| > 0.5 rad).
"""
from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import numpy as np

from . import rules

LOST_LINK = 0.5   # rad


@dataclass
class RunFigures:
    label: str
    plant: dict
    friction: dict
    max_e_move: float
    residual: float
    u_hf: float
    saturated: int
    on_bound: float
    faults: int
    finite: bool
    lost: bool


@dataclass
class CheckResult:
    runs: list = field(default_factory=list)
    move_time: float = math.nan
    targets: dict = field(default_factory=dict)

    def worst(self, attr: str, friction: bool | None = None, interior: bool = False) -> float:
        """The worst figure over the runs (friction None: all; True / False: with / without; interior:
        the nominal and the random points only, where the truth lies inside the box)."""
        vals = [getattr(r, attr) for r in self.runs if (friction is None or bool(r.friction) == friction)
                and not (interior and r.label.startswith("corner"))]
        vals = [v for v in vals if v is not None and not (isinstance(v, float) and math.isnan(v))]
        return max(vals) if vals else math.nan


def _points(I, J, K, Mgl, u, n_random, seed, ranges=None):
    if ranges is not None:
        return _points_of_box(I, J, K, Mgl, ranges, n_random, seed)
    pts = [("nominal", dict(I=I, J=J, K=K, Mgl=Mgl))]
    for signs in itertools.product((-1, 1), repeat=4):
        p = dict(I=I * (1 + signs[0] * u), J=J * (1 + signs[1] * u), K=K * (1 + signs[2] * u),
                 Mgl=Mgl * (1 + signs[3] * u))
        pts.append(("corner " + "".join("+" if s > 0 else "-" for s in signs), p))
    rng = np.random.default_rng(seed)
    for k in range(n_random):
        f = 1 + u * rng.uniform(-1, 1, 4)
        pts.append((f"random {k}", dict(I=I * f[0], J=J * f[1], K=K * f[2], Mgl=Mgl * f[3])))
    return pts


def _points_of_box(I, J, K, Mgl, ranges, n_random, seed):
    """The nominal, the 16 corners of a per-parameter box {I: [lo, hi], ...} (labels as _points': - for lo,
    + for hi) and n_random points uniform in it (seeded)."""
    names = ("I", "J", "K", "Mgl")
    pts = [("nominal", dict(I=I, J=J, K=K, Mgl=Mgl))]
    for signs in itertools.product((-1, 1), repeat=4):
        p = {k: ranges[k][0] if s < 0 else ranges[k][1] for k, s in zip(names, signs)}
        pts.append(("corner " + "".join("+" if s > 0 else "-" for s in signs), p))
    rng = np.random.default_rng(seed)
    lo = np.array([ranges[k][0] for k in names])
    hi = np.array([ranges[k][1] for k in names])
    for k in range(n_random):
        f = rng.uniform(0, 1, 4)
        pts.append((f"random {k}", dict(zip(names, (lo + f * (hi - lo)).tolist()))))
    return pts


def _uhf(u: np.ndarray, dt: float, i0: int, wc: float = 20.0) -> float:
    from scipy import signal
    if not np.all(np.isfinite(u)) or i0 >= len(u) - 16:
        return math.nan
    sos = signal.butter(2, wc / (2 * math.pi), fs=1 / dt, output="sos")
    hf = u - signal.sosfiltfilt(sos, u)
    return float(np.sqrt(np.mean(hf[i0:] ** 2)))


def rk4_sample(rhs, x, tau, u, h: float, substeps: int, lag=None):
    """One sample of the plant: `substeps` classic RK4 steps of length h of x' = rhs(x, tau) with u held.

    lag: None (tau = u), or (exp(-h / 2T), exp(-h / T)) of the first-order torque lag T tau' = u - tau,
    solved exactly over each sub-step (tau at its start, middle and end). Returns (x, tau) at the end of
    the sample. Shared by run_check and tools/dob_search.py."""
    for _ in range(substeps):
        if lag is not None:
            a_half, a_full = lag
            t0, tm, t1 = tau, u + (tau - u) * a_half, u + (tau - u) * a_full
        else:
            t0 = tm = t1 = u
        k1 = rhs(x, t0)
        k2 = rhs(x + 0.5 * h * k1, tm)
        k3 = rhs(x + 0.5 * h * k2, tm)
        k4 = rhs(x + h * k3, t1)
        x = x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        tau = t1
    return x, tau


def run_check(config: dict, nominal: dict, *, uncertainty: float | None, frictions=(), n_random: int = 8,
              idle: float = 3.0, dwell: float = 2.5, lag: float = 1e-3, delay: int = 2, seed: int = 1,
              workers: int = 1, ranges: dict | None = None) -> CheckResult:
    """Simulate the designed configuration `config` (a resolved mapping) on the scenario above; the runs
    are split over `workers` processes (1: in this one). The box: +-uncertainty around the nominal, or
    `ranges` ({I: [lo, hi], J, K, Mgl}, e.g. the identified intervals) when given."""
    dt = float(config["simulation"]["dt"])
    limit = float(config["controller"]["torque_limit"])
    I0, J0, K0, M0 = (nominal[k] for k in ("I", "J", "K", "Mgl"))
    T = rules.fastest_move(I0, J0, K0, M0, 0.5 * limit)
    res = CheckResult(move_time=T)
    if not math.isfinite(T):
        return res
    cases = []
    for fr in [{}] + [dict(f) for f in frictions if f]:
        for label, p in _points(I0, J0, K0, M0, uncertainty, n_random, seed, ranges):
            cases.append((label, p, fr))
    args = dict(idle=idle, dwell=dwell, lag=lag, delay=delay, T=T)
    if workers > 1 and len(cases) > 4:
        import concurrent.futures as cf
        import multiprocessing as mp
        chunks = [cases[i::workers] for i in range(workers)]
        with cf.ProcessPoolExecutor(workers, mp_context=mp.get_context("spawn")) as ex:
            parts = list(ex.map(_run_cases, [config] * workers, chunks, [args] * workers,
                                [seed + 1000 + i for i in range(workers)]))
        runs = [r for part in parts for r in part]
        rank = {(c[0], tuple(sorted(c[2].items()))): i for i, c in enumerate(cases)}
        runs.sort(key=lambda r: rank[(r.label, tuple(sorted(r.friction.items())))])
        res.runs = runs
    else:
        res.runs = _run_cases(config, cases, args, seed + 1000)
    return res


def _run_cases(config: dict, cases: list, args: dict, seed: int) -> list:
    from .. import _lib
    from ..config import Config, theta_bounds_from_ranges
    from ..controller import Controller

    idle, dwell, lag, delay, T = (args[k] for k in ("idle", "dwell", "lag", "delay", "T"))
    dt = float(config["simulation"]["dt"])
    limit = float(config["controller"]["torque_limit"])
    counts = int(config["plant"]["encoder_counts_per_rev"])
    noise = float(config["plant"]["measurement_noise_std"])
    n = int(round((idle + T + dwell) / dt))
    t = np.arange(n) * dt
    yd = rules.poly9(0.0, 1.0, T, t - idle)
    moving = (t >= idle) & (t < idle + T)
    i_res = int(math.ceil((idle + T + 0.5) / dt))

    N = len(cases)
    P = {k: np.array([c[1][k] for c in cases]) for k in ("I", "J", "K", "Mgl")}
    b1 = np.array([c[2].get("link_viscous_friction", 0.0) for c in cases])
    b2 = np.array([c[2].get("motor_viscous_friction", 0.0) for c in cases])
    Fc = np.array([c[2].get("motor_coulomb_friction", 0.0) for c in cases])
    D = np.array([c[2].get("transmission_damping", 0.0) for c in cases])
    vc = 1e-2   # the Coulomb tanh regularization [rad/s] (the dob's coulomb_velocity default)
    iI, iJ, Kp, Mp = 1.0 / P["I"], 1.0 / P["J"], P["K"], P["Mgl"]
    has_fc = bool(np.any(Fc))
    # RK4 sub-steps: the fastest mode (the resonance at the stiffest point, the Coulomb slope Fc / (v_c J))
    # times the sub-step within 1 (RK4 is stable to 2.8 and accurate to ~1e-4 per step there)
    w_fast = float(np.max(np.sqrt(Kp * (iI + iJ))))
    if has_fc:
        w_fast = max(w_fast, float(np.max(Fc * iJ / vc)))
    substeps = max(1, int(math.ceil(w_fast * dt / 0.5)))

    def rhs(x, tau):
        spring = Kp * (x[0] - x[2]) + D * (x[1] - x[3])
        fr = b2 * x[3] + (Fc * np.tanh(x[3] / vc) if has_fc else 0.0)
        out = np.empty_like(x)
        out[0] = x[1]
        out[1] = -(Mp * np.sin(x[0]) + spring + b1 * x[1]) * iI
        out[2] = x[3]
        out[3] = (tau + spring - fr) * iJ
        return out

    cfg = Config(config)
    ctrls = [Controller(cfg) for _ in range(N)]
    order = ctrls[0].reference_order
    # the controller component's C call directly (Controller.step checks each argument; these are ours)
    inp = _lib.CtrlInput()      # one input for every controller: the reference is the same, y is set per run
    outs = [_lib.CtrlOutput() for _ in ctrls]
    steps = [_lib.bind_ctrl_step(c.handle, inp, o) for c, o in zip(ctrls, outs)]
    lo, hi = (np.array(v) for v in zip(*theta_bounds_from_ranges(config["controller"]["parameter_ranges"])))
    tol = 1e-9 * np.maximum(np.abs(hi), 1e-12)
    lo_t, hi_t = (lo + tol).tolist(), (hi - tol).tolist()
    # a component whose range is a point (Mgl = 0: theta2 = theta3 = 0) is fixed, not "on a bound"
    free = [j for j in range(4) if hi[j] > lo[j]]
    rng = np.random.default_rng(seed)
    x = np.zeros((4, N))
    tau = np.zeros(N)
    ring = np.zeros((delay + 1, N))
    q = 2 * math.pi / counts if counts > 0 else 0.0
    h = dt / substeps
    E = np.empty((n, N))
    U = np.empty((n, N))
    on_bound = [0] * N
    samples_bound = 0
    faults = [0] * N
    live = list(range(N))
    a_half, a_full = (math.exp(-0.5 * h / lag), math.exp(-h / lag)) if lag > 0 else (0.0, 0.0)
    ul = [0.0] * N
    u = np.zeros(N)
    noise_all = noise * rng.standard_normal((n, N)) if noise > 0 else np.zeros((n, N))
    refs = np.zeros((n, 5))
    refs[:, :order + 1] = yd[:, :order + 1]
    refs = refs.tolist()
    for k in range(n):
        E[k] = x[0] - yd[k, 0]
        a = x[0] + noise_all[k]
        if q > 0:
            a = np.floor(a / q + 0.5) * q
        ring[k % (delay + 1)] = a
        ys = (ring[(k - delay) % (delay + 1)] if k >= delay else ring[0]).tolist()
        inp.y_ref[:] = refs[k]
        count_bound = k % 10 == 0
        samples_bound += count_bound
        for i in live:
            inp.y = ys[i]
            if steps[i]() < 0:
                faults[i] += 1
                continue
            o = outs[i]
            ul[i] = o.u
            if o.status:
                faults[i] += 1
            if count_bound:
                th = o.theta_hat
                if any(th[j] <= lo_t[j] or th[j] >= hi_t[j] for j in free):
                    on_bound[i] += 1
        u = np.array(ul)
        x, tau = rk4_sample(rhs, x, tau, u, h, substeps, (a_half, a_full) if lag > 0 else None)
        U[k] = u
        if k % 50 == 0:
            bad = ~np.isfinite(x).all(axis=0) | (np.abs(x[0] - yd[k, 0]) > 10.0)
            if bad.any():
                dead = set(np.flatnonzero(bad).tolist())
                live = [i for i in live if i not in dead]
                x[:, bad] = 0.0
                for i in dead:
                    ul[i] = math.nan
    for c in ctrls:
        c.close()
    i_sat = int(0.5 / dt)
    live_set = set(live)
    runs = []
    for i, (label, p, fr) in enumerate(cases):
        e, uu = E[:, i], U[:, i]
        finite = bool(i in live_set and np.all(np.isfinite(e)) and np.all(np.isfinite(uu)))
        runs.append(RunFigures(
            label=label, plant=p, friction=fr,
            max_e_move=float(np.max(np.abs(e[moving]))) if finite else math.inf,
            residual=float(np.max(np.abs(e[i_res:]))) if finite else math.inf,
            u_hf=_uhf(uu, dt, i_res) if finite else math.inf,
            saturated=int(np.sum(np.abs(uu[i_sat:]) >= limit * (1 - 1e-9))),
            on_bound=float(on_bound[i] / max(samples_bound, 1)), faults=int(faults[i]), finite=finite,
            lost=(not finite) or bool(np.max(np.abs(e)) > LOST_LINK)))
    return runs
