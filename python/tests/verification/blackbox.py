"""Issue 22's comparison: flexjoint.identify (grey box) against a black-box N4SID fit (the `nfoursid` package)
and against the aof controller's own estimator, on the logs of docs/identification.md, "Planning the
experiment" (flexjoint.excite's experiment played by verification/ident_logs.py's compiled rig: friction,
noise 1e-4 rad, 65536 counts/rev, 1 kHz; the core is not the simulator of the log).

    cd python/tests && python -m verification.blackbox table [DURATION]      # docs/identification.md's table
    cd python/tests && python -m verification.blackbox case paper|K400|horizontal [DURATION]

(a) grey box: flexjoint.identify(log) with its defaults (the first 70 % of the log; the last 30 % held out).
(b) N4SID (nfoursid.NFourSID, PO-MOESP with past inputs and outputs as instruments) of orders 2, 4, 6, input u,
    outputs both measured angles (q1, q2), on the same estimation part. nfoursid's SVD of the Hankel data is a
    full one (an N x N factor: 14 GB at 1 kHz for 42 s), and at 1 kHz a block of 20 rows spans 20 ms, far
    below the joint's periods: the data are decimated by 10 to 100 Hz (u: the mean over each 10 ms block,
    which is what the angle integrates; the angles: the sample at the block's start), the estimation part's
    means removed (the same shift applied to the held-out part), 20 block rows (0.2 s).
(c) the aof's estimator: the aof controller (python/flexjoint/configs/hardware.toml's gains, its PE reference
    sin t + 0.5 sin 2.3 t rad, parameter_ranges +-35 % around the truth, theta_hat(0) = theta of 0.75 x the
    truth) through flexjoint.Controller in closed loop on the same rig (the same friction,
    noise and quantizer; python/tests/verification/rig.py), as long as the log; its final theta_hat converted to
    (I, J, K, Mgl) by theta_to_physical (the aof's parametrization, aof.hpp: theta = [I + J, Mgl J / K, Mgl,
    I J / K]). The aof's model has no friction: it is validated with D = b1 = b2 = Fc = 0.

Every model is validated the same way on the same held-out windows (identify's: up to 4 windows of 5 s in the
last 30 %, each simulated freely from its own initial state fitted to that window with the model fixed; the
physical models by the core's plant as identify does, N4SID by its own state-space recursion); the figures are
taken on the samples of those windows at 100 Hz (every 10th, the N4SID model's rate), so all rows see the same
samples: NRMSE of q1 = ||q1 - q1sim|| / ||q1 - mean||, and Ljung's whiteness test of identify (portmanteau chi2
of the output error's autocorrelation over 25 lags = 0.25 s, 95 %) on the q1 output error.
"""
from __future__ import annotations

import math
import sys
import time

import numpy as np

from . import ident_logs as L

DECIMATE = 10            # 1 kHz -> 100 Hz for N4SID

ORDERS = (2, 4, 6)
KEYS = ("I", "J", "K", "Mgl", "D", "b1", "b2", "Fc")
CASES = {   # truth, torque limit (as tools/excite_e2e.py)
    "paper": (L.PAPER, 20.0),
    "K400": (L.ISSUE, 20.0),
    "horizontal": (L.HORIZONTAL, 2.0),
}


# -- the aof's parametrization (aof.hpp: theta = [I + J, Mgl J / K, Mgl, I J / K]) -----------------------------
def physical_to_theta(I, J, K, Mgl) -> np.ndarray:
    return np.array([I + J, Mgl * J / K, Mgl, I * J / K])


def theta_to_physical(theta) -> dict:
    """(I, J, K, Mgl) from the aof's theta. theta2 / theta3 = J / K, theta4 = I (J / K): I = theta4 theta3 /
    theta2, J = theta1 - I, K = J theta3 / theta2. Needs Mgl = theta3 > 0 and theta2 > 0: with Mgl = 0 (a
    horizontal joint) theta holds I + J and I J / K only, and I, J, K are not separable (ValueError)."""
    t1, t2, t3, t4 = (float(v) for v in theta)
    if not (t2 > 0.0 and t3 > 0.0):
        raise ValueError(f"theta = {[float(v) for v in theta]}: with Mgl J / K = {t2:g} and Mgl = {t3:g} the aof's "
                         f"theta gives "
                         f"I + J = {t1:g} and I J / K = {t4:g} only; I, J, K are not separable")
    I = t4 * t3 / t2
    J = t1 - I
    return {"I": I, "J": J, "K": J * t3 / t2, "Mgl": t3}


# -- logs -------------------------------------------------------------------------------------------------
def excite_log(truth: dict, torque_limit: float, duration: float = 60.0, seed: int = 1):
    """flexjoint.excite's experiment for the exact guess, played by ident_logs's compiled rig (as
    tools/excite_e2e.py does): dict t, u, q1, q2."""
    from flexjoint.identify import excite as E
    fr = {k: truth[k] for k in ("D", "b1", "b2", "Fc")}
    exp = E.excite(truth["I"], truth["J"], truth["K"], truth["Mgl"], torque_limit=torque_limit, duration=duration,
                   friction=fr)
    return L.play(truth, exp.u, exp.t, exp.dt, seed=seed)[0]


# -- the held-out windows and the common figures -----------------------------------------------------------------
class Holdout:
    """identify's split and held-out windows of a log, and the figures every model is judged by."""

    def __init__(self, log, holdout: float = 0.3, bandwidth: float | None = None, m: int | None = None):
        from flexjoint import identify as ident_mod
        from flexjoint.identify import _fit, _oe
        self.lg = ident_mod.load_log(log)
        lg = self.lg
        fc = bandwidth if bandwidth is not None else ident_mod._bandwidth(lg)
        self.f_top = 0.5 * fc      # the frequency below which 99.5 % of the torque's variance lies (identify's rule)
        self.F = _fit.Filtered(lg, fc, 2)
        idx = np.arange(lg.n)
        self.n_fit = int(round((1.0 - holdout) * lg.n))
        self.rows_hold = self.F.usable & (idx >= self.n_fit)
        fs = 1.0 / lg.dt
        self.wins = _oe.windows(self.rows_hold, int(round(ident_mod.OE_WINDOW * fs)), 4,
                                int(round(min(1.0, ident_mod.OE_SHORT) * fs)))
        self.set_rate(m if m is not None else DECIMATE)

    def set_rate(self, m: int):
        """The samples every model is judged on: every m-th of each held-out window."""
        self.m = int(m)
        self.take = [np.arange(0, b - a, self.m) for a, b in self.wins]

    def figures(self, meas_sim) -> dict:
        """meas_sim: per window (measured q1, simulated q1) at the 100 Hz samples; NRMSE and whiteness."""
        from flexjoint.identify import _whiteness
        m = np.concatenate([a for a, _ in meas_sim])
        s = np.concatenate([b for _, b in meas_sim])
        us = np.concatenate([self.lg.u[a:b][t] for (a, b), t in zip(self.wins, self.take)])
        nrmse = float(np.linalg.norm(m - s) / max(np.linalg.norm(m - m.mean()), 1e-300))
        w = _whiteness(m - s, us) if np.all(np.isfinite(s)) else {}
        return {"nrmse": nrmse if math.isfinite(nrmse) else math.inf, "chi2": w.get("auto_chi2", math.nan),
                "limit": w.get("auto_limit", math.nan), "white": bool(w.get("white", False))}

    def physical(self, p: dict) -> dict:
        """A physical model (I, J, K, Mgl, friction, offsets) through the core's plant, as identify validates."""
        from flexjoint.identify import _oe, _filtered_states
        full = {"D": 0.0, "b1": 0.0, "b2": 0.0, "Fc": 0.0, "c1": 0.0, "c2": 0.0}
        full.update(p)
        X = _filtered_states(self.F, self.lg, full, "both")
        model = _oe.OutputError(self.lg, "both", self.wins, [], full)
        m, z = _oe.fit_states(model, full, np.array([X[a] for a, _ in self.wins]))
        sims = m.simulate(full, m.states(z))
        pairs = []
        for (a, b), s, take in zip(self.wins, sims, self.take):
            q1s = s[: b - a][take] if s is not None else np.full(len(take), math.inf)
            pairs.append((self.lg.q1[a:b][take], q1s))
        return self.figures(pairs)


# -- N4SID ----------------------------------------------------------------------------------------------------
def decimated(lg, a: int, b: int, m: int):
    """u low-passed (zero phase, Butterworth 4 at 0.45 x the decimated rate: the anti-aliasing filter) and taken
    every m-th sample; the angles as measured, every m-th sample; over samples a..b."""
    from scipy.signal import butter, sosfiltfilt
    u = lg.u[a:b]
    if m > 1:
        sos = butter(4, 0.45 / (m * lg.dt), fs=1.0 / lg.dt, output="sos")
        u = sosfiltfilt(sos, u, padlen=min(len(u) - 1, 3 * m))
    return u[::m], np.column_stack([lg.q1[a:b:m], lg.q2[a:b:m]])


def _n4sid(u, Y, block_rows: int, orders):
    import pandas as pd
    from nfoursid.nfoursid import NFourSID
    um, ym = u.mean(), Y.mean(axis=0)
    df = pd.DataFrame({"u": u - um, "q1": Y[:, 0] - ym[0], "q2": Y[:, 1] - ym[1]})
    nf = NFourSID(df, output_columns=["q1", "q2"], input_columns=["u"], num_block_rows=block_rows)
    nf.subspace_identification()
    out = {}
    for order in orders:
        if order <= 2 * block_rows:
            ss, _ = nf.system_identification(rank=order)
            out[order] = (ss.a, ss.b, ss.c, ss.d, um, ym)
    return out


def ss_simulate(model, u, Y):
    """q1 of the model driven by u, from the initial state fitted (least squares, both angles) to Y."""
    A, B, C, D, um, ym = model
    n, nx = len(u), A.shape[0]
    Y0 = np.empty((n, 2))
    O = np.empty((n, 2, nx))
    x = np.zeros(nx)
    Ak = np.eye(nx)
    with np.errstate(all="ignore"):
        for k in range(n):
            Y0[k] = C @ x + D[:, 0] * (u[k] - um)
            O[k] = C @ Ak
            x = A @ x + B[:, 0] * (u[k] - um)
            Ak = A @ Ak
        r = (Y - ym - Y0).ravel()
        Om = O.reshape(-1, nx)
        if not (np.all(np.isfinite(Om)) and np.all(np.isfinite(r))):
            return np.full(n, math.inf)
        x0, *_ = np.linalg.lstsq(Om, r, rcond=None)
        ysim = Y0[:, 0] + O[:, 0, :] @ x0 + ym[0]
    return ysim if np.all(np.isfinite(ysim)) else np.full(n, math.inf)


def _nrmse(m, s):
    v = float(np.linalg.norm(m - s) / max(np.linalg.norm(m - m.mean()), 1e-300))
    return v if math.isfinite(v) else math.inf


RATE_FACTORS = (3.0, 4.0, 6.0)     # decimated rate / f_top
BLOCK_ROWS_GRID = (3, 4, 6, 8)


def n4sid_select(H, orders=ORDERS):
    """The black box's settings, chosen on the estimation part only (its first 80 % fits, its last 20 %
    validates, simulated from a fitted initial state): the decimated rate (RATE_FACTORS x f_top; one for all
    orders, so every model is judged on the same samples) and, per order, the block rows. Returns (m,
    {order: (block_rows, internal NRMSE)})."""
    lg, n_fit = H.lg, H.n_fit
    best = None
    for c in RATE_FACTORS:
        m = max(1, int(round(1.0 / (c * H.f_top * lg.dt))))
        cut = int(0.8 * n_fit)
        u_e, Y_e = decimated(lg, 0, cut, m)
        u_v, Y_v = decimated(lg, cut, n_fit, m)
        per = {}
        for br in BLOCK_ROWS_GRID:
            try:
                models = _n4sid(u_e, Y_e, br, orders)
            except (ValueError, np.linalg.LinAlgError):
                continue
            for order, model in models.items():
                e = _nrmse(Y_v[:, 0], ss_simulate(model, u_v, Y_v))
                if order not in per or e < per[order][1]:
                    per[order] = (br, e)
        score = np.median([per[o][1] for o in orders if o in per]) if per else math.inf
        if best is None or score < best[0]:
            best = (score, m, per)
    return best[1], best[2]


def n4sid_fit(H, order: int, block_rows: int):
    u, Y = decimated(H.lg, 0, H.n_fit, H.m)
    return _n4sid(u, Y, block_rows, [order])[order]


def n4sid_validate(H: Holdout, model) -> dict:
    pairs = []
    for (a, b), take in zip(H.wins, H.take):
        u, Y = decimated(H.lg, a, b, H.m)
        pairs.append((Y[:, 0], ss_simulate(model, u, Y)))
    return H.figures(pairs)


# -- the aof's estimator in closed loop -------------------------------------------------------------------------
AOF_START = 0.75    # theta_hat(0) = theta of 0.75 x the truth (inside the +-35 % box around the truth)


def aof_estimate(truth: dict, torque_limit: float, duration: float = 60.0, seed: int = 1, spread: float = 0.35,
                 start: float = AOF_START):
    """The aof controller (hardware.toml's gains) in closed loop on the rig; returns (final theta_hat, max |e|
    over the last half, max |u|)."""
    import flexjoint
    from flexjoint.config import load_toml
    from .rig import Rig, RigParams
    cfg = load_toml("hardware")
    p4 = {k: truth[k] for k in ("I", "J", "K", "Mgl")}
    cfg["plant"].update(p4)
    cfg["plant"]["x0"] = [0.0, 0.0, 0.0, 0.0]
    c = cfg["controller"]
    c["torque_limit"] = torque_limit
    c["parameter_ranges"] = {k: [v * (1 - spread), v * (1 + spread)] for k, v in p4.items()}
    c["theta0"] = physical_to_theta(**{k: start * v for k, v in p4.items()}).tolist()
    ctrl = flexjoint.Controller(cfg)
    dt = cfg["simulation"]["dt"]
    rig = Rig(RigParams(I=truth["I"], J=truth["J"], K=truth["K"], Mgl=truth["Mgl"], D=truth["D"], b1=truth["b1"],
                        b2=truth["b2"], Fc=truth["Fc"]), seed=seed)
    n = int(round(duration / dt))
    w = np.array([1.0, 2.3])
    a = np.array([1.0, 0.5])
    emax = umax = 0.0
    for k in range(n):
        t = k * dt
        s, co = np.sin(w * t), np.cos(w * t)
        yd = [float(a @ s), float(a @ (w * co)), float(-a @ (w ** 2 * s)), float(-a @ (w ** 3 * co)),
              float(a @ (w ** 4 * s))]
        y = rig.measure()
        u = ctrl.step(y, *yd)
        rig.step(u, dt)
        umax = max(umax, abs(u))
        if k >= n // 2:
            emax = max(emax, abs(rig.x[0] - yd[0]))
    return ctrl.theta_hat, emax, umax


# -- one case -------------------------------------------------------------------------------------------------
def errors(p: dict, truth: dict) -> dict:
    return {k: (100.0 * (p[k] / truth[k] - 1.0) if truth[k] else p[k]) for k in KEYS if k in p}


def run_case(name: str, duration: float = 60.0, seed: int = 1, orders=ORDERS, log=None, aof: bool = True,
             method: str = "auto", grey: bool = True) -> list:
    """Rows: dict(model, nrmse, chi2, limit, white, errors, note, wall). method: identify's."""
    from flexjoint.identify import LogError, identify
    truth, limit = CASES[name]
    if log is None:
        log = excite_log(truth, limit, duration, seed)
    H = Holdout(log)
    t0 = time.perf_counter()
    m, per = n4sid_select(H, ORDERS)   # the rate: chosen for all orders, whichever rows run
    H.set_rate(m)
    t_sel = time.perf_counter() - t0
    rows = []
    t0 = time.perf_counter()
    try:
        if not grey:
            raise LogError("not run")
        r = identify(log, method=method)
        f = H.physical(r.params)
        rows.append(dict(model=f"grey box ({r.method})", errors=errors(r.params, truth), note=f"identify's own NRMSE "
                         f"(1 kHz) {100 * r.nrmse:.2f} %", wall=time.perf_counter() - t0, **f))
    except LogError as exc:
        rows.append(dict(model="grey box", nrmse=math.nan, chi2=math.nan, limit=math.nan, white=False, errors={},
                         note=f"refused: {exc}", wall=time.perf_counter() - t0))
    for order in orders:
        t0 = time.perf_counter()
        try:
            if order not in per:
                raise ValueError("no block-row setting gave a model")
            br, e_int = per[order]
            model = n4sid_fit(H, order, br)
            f = n4sid_validate(H, model)
            rho = float(np.max(np.abs(np.linalg.eigvals(model[0]))))
            wall = time.perf_counter() - t0 + t_sel / len(ORDERS)
            rows.append(dict(model=f"N4SID order {order}", errors={}, wall=wall,
                             note=f"{1 / (m * H.lg.dt):.3g} Hz, {br} block rows (internal NRMSE {100 * e_int:.2f} %), "
                                  f"max abs eig(A) {rho:.4f}", **f))
        except (ValueError, np.linalg.LinAlgError) as exc:
            rows.append(dict(model=f"N4SID order {order}", nrmse=math.nan, chi2=math.nan, limit=math.nan,
                             white=False, errors={}, note=f"failed: {exc}", wall=time.perf_counter() - t0))
    if aof:
        for label, plant in (("aof estimator", truth),
                             ("aof estimator, rig without friction (its best case)",
                              dict(truth, D=0.0, b1=0.0, b2=0.0, Fc=0.0))):
            rows.append(_aof_row(label, H, truth, plant, limit, duration, seed))
    return rows


def _aof_row(label, H, truth, plant, limit, duration, seed) -> dict:
    """The aof in closed loop on `plant` (the rig), its theta_hat as (I, J, K, Mgl), validated on H."""
    t0 = time.perf_counter()
    theta, emax, umax = aof_estimate(plant, limit, duration, seed)
    note = (f"closed loop max abs(e) (2nd half) {emax:.2g} rad, max abs(u) {umax:.3g} N m; theta_hat ["
            + ", ".join(f"{v:.4g}" for v in theta) + "]")
    try:
        p = theta_to_physical(theta)
    except ValueError:
        th = physical_to_theta(truth["I"], truth["J"], truth["K"], truth["Mgl"])
        return dict(model=label, nrmse=math.nan, chi2=math.nan, limit=math.nan, white=False, errors={},
                    wall=time.perf_counter() - t0, note=f"{note}: I + J {100 * (theta[0] / th[0] - 1):+.1f} %, "
                    f"I J / K {100 * (theta[3] / th[3] - 1):+.1f} % (Mgl = 0: I, J, K not separable from theta)")
    if min(p["I"], p["J"], p["K"]) <= 0.0:   # not a plant: the core's plant refuses it
        return dict(model=label, nrmse=math.inf, chi2=math.nan, limit=math.nan, white=False,
                    errors=errors(p, truth), wall=time.perf_counter() - t0,
                    note=note + "; not a plant (I, J or K <= 0): not simulated")
    f = H.physical(p)
    return dict(model=label, errors=errors(p, truth), note=note, wall=time.perf_counter() - t0, **f)


def fmt_rows(name: str, rows: list) -> list:
    out = []
    for r in rows:
        e = r["errors"]
        errs = " | ".join((f"{e[k]:+.2g} (abs)" if CASES[name][0][k] == 0 else f"{e[k]:+.1f}") if k in e else "-"
                          for k in KEYS)
        chi = ("-" if not math.isfinite(r["chi2"])
               else f"{r['chi2']:.3g} / {r['limit']:.3g}{'' if r['white'] else ' NOT'}")
        nr = "-" if not math.isfinite(r["nrmse"]) and not r["nrmse"] == math.inf else f"{100 * r['nrmse']:.2f}"
        out.append(f"| {name} | {r['model']} | {nr} | {chi} | {errs} | {r['note']} | {r['wall']:.1f} s |")
    return out


HEADER = ("| plant | model | held-out NRMSE q1 % | whiteness chi2 / limit | " + " | ".join(f"{k} %" for k in KEYS)
          + " | note | wall |")


def table(duration: float = 60.0, names=tuple(CASES)):
    print(HEADER)
    print("|" + "---|" * (6 + len(KEYS)))
    for name in names:
        for line in fmt_rows(name, run_case(name, duration)):
            print(line, flush=True)


if __name__ == "__main__":
    what = sys.argv[1] if len(sys.argv) > 1 else "table"
    if what == "aof":     # the aof rows only (and the N4SID rate they are judged at), every plant
        dur = float(sys.argv[2]) if len(sys.argv) > 2 else 60.0
        print(HEADER)
        for name in CASES:
            for line in fmt_rows(name, run_case(name, dur, orders=(), grey=False)[1:]):
                print(line, flush=True)
    elif what == "case":
        dur = float(sys.argv[3]) if len(sys.argv) > 3 else 60.0
        print(HEADER)
        for line in fmt_rows(sys.argv[2], run_case(sys.argv[2], dur)):
            print(line)
    else:
        table(float(sys.argv[2]) if len(sys.argv) > 2 else 60.0)
