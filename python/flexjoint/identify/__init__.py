"""``flexjoint.identify``: the joint's physical parameters, friction and their uncertainty from a log
(issue 22, item 2; the method is in docs/identification.md).

>>> ident = flexjoint.identify("log.csv")          # columns t, u, q1 and/or q2 (s, N m, rad)
>>> ident.params["K"], ident.interval("K")
>>> open("plant.toml", "w").write(ident.to_toml())   # [plant] + [controller] parameter_ranges
"""
from __future__ import annotations

import math
import sys
import types
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import _fit, _log, _motor, _oe, _sim
from ._log import LogError, prepare, read

__all__ = ["Identification", "LogError", "identify", "load_log"]

# the keys of the plant issue (flexjoint's plant keys; the friction keys exist once that lands)
PLANT_KEYS = {"I": "I", "J": "J", "K": "K", "Mgl": "Mgl", "b1": "link_viscous_friction",
              "b2": "motor_viscous_friction", "Fc": "motor_coulomb_friction", "D": "transmission_damping"}
FRICTION = ("D", "b1", "b2", "Fc")
WHITE_LAGS = 25
WHITE_DECIMATION = 1.0   # one residual sample per 1 / bandwidth
Z95 = 1.959963984540054


def load_log(log, *, columns=None, resample: bool = False) -> _log.Log:
    """A Log from a path (CSV, .npz, Parquet), a mapping of arrays (t, u, q1 and/or q2) or a Log."""
    if isinstance(log, _log.Log):
        return log
    if isinstance(log, (str, Path)):
        cols, source = read(log, columns), str(log)
    elif hasattr(log, "keys"):
        names = _log._columns(columns)
        cols = {role: np.asarray(log[name], float).ravel() for role, name in names.items() if name in log}
        _log._require(cols, names, list(log.keys()), "<arrays>")
        source = "<arrays>"
    else:
        raise LogError(f"identify: log must be a path or a mapping of arrays, got {type(log).__name__}")
    lens = {role: len(v) for role, v in cols.items()}
    if len(set(lens.values())) != 1:
        raise LogError(f"log {source!r}: columns of different lengths {lens}")
    return prepare(cols, source=source, resample=resample)


@dataclass
class Identification:
    params: dict
    se: dict
    cov: np.ndarray
    free: list
    sensors: str
    dt: float
    bandwidth: float
    notes: list = field(default_factory=list)
    not_identifiable: dict = field(default_factory=dict)   # parameter or combination -> why
    singular_values: np.ndarray | None = None
    weakest: str = ""
    nrmse: float = math.nan
    whiteness: dict = field(default_factory=dict)
    validation: dict = field(default_factory=dict)         # t, measured, simulated (held-out)
    fit_seconds: float = math.nan
    method: str = "equation-error"                         # or "output-error" (docs/identification.md)

    def interval(self, name: str, level: float = 0.95) -> tuple[float, float]:
        z = Z95 if level == 0.95 else _z(level)
        v, s = self.params[name], self.se.get(name, 0.0)
        return v - z * s, v + z * s

    @property
    def angle(self) -> str:
        """The angle of the held-out NRMSE: q1, or q2 where the motor angle is the only one measured."""
        return "q2" if self.sensors == "motor" else "q1"

    @property
    def white(self) -> bool:
        return bool(self.whiteness.get("white", False))

    def plant(self) -> dict:
        """The [plant] table: I, J, K, Mgl and the friction keys."""
        out = {PLANT_KEYS[k]: float(self.params[k]) for k in ("I", "J", "K", "Mgl")}
        out["Mgl"] = max(out["Mgl"], 0.0)
        for k in FRICTION:
            if k in self.params:
                out[PLANT_KEYS[k]] = max(float(self.params[k]), 0.0)
        return out

    def parameter_ranges(self) -> dict:
        out = {}
        for k in ("I", "J", "K", "Mgl"):
            lo, hi = self.interval(k)
            lo = max(lo, 0.0) if k == "Mgl" else max(lo, 1e-3 * self.params[k])
            out[k] = [float(lo), float(max(hi, lo))]
        return out

    def to_toml(self) -> str:
        from ..config import SCHEMA
        known = set(SCHEMA.get("plant", {}))
        how = ("output error through the core's plant" if self.method == "output-error"
               else "an instrumental-variable fit of the linearized transfer function u -> q2" if self.sensors == "motor"
               else "equation error on filtered signals")
        lines = [f"# flexjoint identify: the plant identified from a log ({how},",
                 f"# sensors = {self.sensors}, bandwidth {self.bandwidth:.4g} Hz); 95 % intervals from the standard errors.",
                 f"# method = {self.method}",
                 f"# held-out NRMSE of the simulated {'motor' if self.angle == 'q2' else 'link'} angle: "
                 f"{100 * self.nrmse:.3g} %; residuals white at 95 %: "
                 f"{'yes' if self.white else 'NO'}", "", "[plant]"]
        later = []
        for key, value in self.plant().items():
            if key in known:
                lines.append(f"{key} = {value!r}")
            else:
                later.append(f"# {key} = {value!r}   (not a key of this flexjoint's plant yet)")
        lines += later
        rng = self.parameter_ranges()
        q = self.params
        theta = [q["I"] + q["J"], max(q["Mgl"], 0.0) * q["J"] / q["K"], max(q["Mgl"], 0.0), q["I"] * q["J"] / q["K"]]
        lines += ["", "[controller]", "# the adaptive controllers' initial estimate theta = [I + J, Mgl J / K, Mgl, I J / K]",
                  "theta0 = [" + ", ".join(repr(float(v)) for v in theta) + "]",
                  "parameter_ranges = { " + ", ".join(f"{k} = [{v[0]!r}, {v[1]!r}]"
                                                                     for k, v in rng.items()) + " }"]
        return "\n".join(lines) + "\n"

    def summary(self) -> str:
        rows = [f"identified from {self.sensors} angle(s), dt = {self.dt:.6g} s, filter bandwidth {self.bandwidth:.4g} Hz"
                f" ({self.fit_seconds:.2f} s)", f"method: {self.method}"]
        for note in self.notes:
            rows.append(f"note: {note}")
        rows.append(f"{'param':>6} {'estimate':>13} {'std err':>11} {'95 % interval':>29}")
        for k in _fit.PHYS:
            if k in self.params:
                lo, hi = self.interval(k)
                tag = "" if k in self.free else "   (fixed)"
                rows.append(f"{k:>6} {self.params[k]:13.6g} {self.se.get(k, 0.0):11.3g}   [{lo:12.6g}, {hi:12.6g}]{tag}")
        if self.singular_values is not None:
            sv = self.singular_values
            rows.append("relative sensitivity singular values: " + " ".join(f"{v:.2g}" for v in sv / sv[0])
                        + f"; weakest direction: {self.weakest}")
        for what, why in self.not_identifiable.items():
            rows.append(f"not identifiable: {what}: {why}")
        w = self.whiteness
        rows.append(f"held-out NRMSE (simulated vs measured {self.angle}): {100 * self.nrmse:.3g} %")
        if w:
            rows.append(f"whiteness (held-out {w.get('residual', 'equation residual')}, {w['lags']} lags, N = {w['n']}): autocorrelation "
                        f"chi2 = {w['auto_chi2']:.3g} (95 % limit {w['auto_limit']:.3g}), input cross-correlation "
                        f"max |r| = {w['cross_max']:.3g} (limit {w['cross_limit']:.3g}): "
                        + ("white" if w["white"] else "NOT white: the model misses an effect (unmodelled dynamics?)"))
        return "\n".join(rows)

    def plot(self, path) -> None:
        from matplotlib.figure import Figure
        fig = Figure(figsize=(9, 8))
        ax1, ax2, ax3 = fig.subplots(3, 1)
        v = self.validation
        if v:
            ax1.plot(v["t"], v["measured"], lw=0.8, label="measured")
            ax1.plot(v["t"], v["simulated"], lw=0.8, ls="--", label="simulated (identified model)")
            ax1.set_ylabel(f"{self.angle} [rad]")
            ax1.legend(loc="upper right")
            ax1.set_title(f"held-out data, NRMSE {100 * self.nrmse:.3g} %")
            ax2.plot(v["t"], v["measured"] - v["simulated"], lw=0.6)
            ax2.set_ylabel("residual [rad]")
            ax2.set_xlabel("t [s]")
        names = [k for k in self.free if self.params[k] != 0 and k not in ("c1", "c2")]   # offsets: absolute, in the summary
        rel = [self.params[k] for k in names]
        err = [Z95 * self.se[k] for k in names]
        ax3.errorbar(range(len(names)), np.ones(len(names)), yerr=np.abs(np.divide(err, rel)), fmt="o")
        ax3.set_xticks(range(len(names)), [f"{k}\n{self.params[k]:.4g}" for k in names])
        ax3.set_ylabel("estimate / value (95 %)")
        fig.tight_layout()
        fig.savefig(path)


def _z(level):
    from scipy.stats import norm
    return float(norm.ppf(0.5 + level / 2))


def _whiteness(e: np.ndarray, u: np.ndarray, lags: int = WHITE_LAGS) -> dict:
    """Ljung's tests: the residual autocorrelation (portmanteau chi2 over 1..lags) and the
    residual-input cross-correlation (|r_eu(k)| against 1.96 sqrt(P / N), P = sum r_ee r_uu)."""
    from scipy.stats import chi2
    e = e - e.mean()
    u = u - u.mean()
    n = len(e)
    lags = max(3, min(lags, n // 8))
    if n < 24 or not np.any(e) or not np.any(u):
        return {}

    def xc(a, b, k):
        return float(np.dot(a[: n - k], b[k:]) / n) if k >= 0 else float(np.dot(a[-k:], b[: n + k]) / n)
    see, suu = xc(e, e, 0), xc(u, u, 0)
    ree = np.array([xc(e, e, k) / see for k in range(lags + 1)])
    ruu = np.array([xc(u, u, k) / suu for k in range(lags + 1)])
    reu = np.array([xc(e, u, k) / math.sqrt(see * suu) for k in range(-lags, lags + 1)])
    q = n * float(np.sum(ree[1:] ** 2))
    limit = float(chi2.ppf(0.95, lags))
    P = 1.0 + 2.0 * float(np.sum(ree[1:] * ruu[1:]))
    cross_limit = Z95 * math.sqrt(max(P, 1e-12) / n)
    cross_max = float(np.max(np.abs(reu)))
    # the cross-correlation test at 95 % over 2 lags + 1 lags: Bonferroni-corrected
    from scipy.stats import norm
    zb = float(norm.ppf(1 - 0.025 / (2 * lags + 1)))
    cross_limit_b = zb * math.sqrt(max(P, 1e-12) / n)
    return {"lags": lags, "n": n, "auto_chi2": q, "auto_limit": limit, "auto": q <= limit,
            "cross_max": cross_max, "cross_limit": cross_limit_b, "cross": cross_max <= cross_limit_b,
            "white": q <= limit and cross_max <= cross_limit_b, "ree": ree, "reu": reu,
            "cross_limit_single": cross_limit}


EXCITATION = {
    "I": "torque content around the joint's resonance (the link inertia is seen where the spring works)",
    "J": "torque content at and above the resonance",
    "K": "torque content around the resonance",
    "Mgl": "link motion large enough for the gravity torque",
}


def identify(log, *, angles=None, columns=None, fit=None, holdout: float = 0.3, bandwidth: float | None = None,
             offsets: bool = True, resample: bool = False, block_seconds: float = 0.5,
             method: str = "auto") -> Identification:
    """Identify I, J, K, Mgl, the friction (D, b1, b2, Fc) and the encoder offsets from a log.

    log: a path (CSV with header t,u,q1[,q2]; .npz; .parquet), a mapping of arrays or a Log.
    angles: "link" (q1), "motor" (q2) or "both"; default: what the log has.
    fit: the friction terms to estimate (subset of D, b1, b2, Fc; default all that the sensors give);
    holdout: the trailing fraction of the log kept for validation (0 < holdout < 0.9).
    bandwidth: the filter bandwidth in Hz (default: twice the torque's 99.5 % power frequency, at most fs / 20).
    method: "equation-error" (the filtered-equation fit only), "output-error" (that fit refined by output error
    through the core's plant) or "auto" (the default: the output-error refinement, kept where it simulates the
    held-out data better than the equation-error fit; otherwise the equation-error result, with a note). With the
    motor angle only (angles = "motor") the "equation-error" fit is the instrumental-variable fit of the linearized
    transfer function u -> q2 (identify/_motor.py), and c1 (and c2 without gravity) is listed as not identifiable."""
    import time
    t0 = time.perf_counter()
    if not 0.0 < float(holdout) < 0.9:
        raise LogError(f"holdout {holdout!r}: need 0 < holdout < 0.9 (the fraction of the log kept for validation)")
    if method not in ("auto", "equation-error", "output-error"):
        raise LogError(f"method {method!r}: one of auto, equation-error, output-error")
    fit_default = fit is None
    lg = load_log(log, columns=columns, resample=resample)
    have = "both" if lg.q1 is not None and lg.q2 is not None else ("link" if lg.q1 is not None else "motor")
    sensors = angles or have
    if sensors not in ("link", "motor", "both"):
        raise LogError(f"angles {sensors!r}: one of link, motor, both")
    if sensors == "both" and have != "both" or sensors == "link" and lg.q1 is None or sensors == "motor" and lg.q2 is None:
        raise LogError(f"angles = {sensors}: the log {lg.source!r} has only the {have} angle")
    if sensors == "link":
        lg.q2 = None
    if sensors == "motor":
        lg.q1 = None
    notes = list(lg.notes)
    fc = float(bandwidth) if bandwidth is not None else _bandwidth(lg)
    # no excitation: say which
    uu = lg.u[np.isfinite(lg.u)]
    if uu.size == 0 or float(np.ptp(uu)) <= 1e-12 * max(1.0, float(np.max(np.abs(uu)))):
        raise LogError(f"log {lg.source!r}: no excitation: the torque u is constant; the log needs a torque that varies "
                       "(a multisine or chirp around a hold, see flexjoint excite) with content around the resonance")
    q1 = lg.q1 if lg.q1 is not None else lg.q2
    qq = q1[np.isfinite(q1)]
    quantum = max(lg.quantum.values(), default=0.0)
    if float(np.ptp(qq)) <= max(20 * quantum, 1e-6):
        raise LogError(f"log {lg.source!r}: no excitation: the measured angle moves by {float(np.ptp(qq)):.3g} rad only "
                       "(a few encoder counts); the log needs motion of the joint")
    allowed = ("D", "b1", "b2", "Fc") if sensors in ("both", "motor") else ("b1", "b2", "Fc")
    fit = list(allowed) if fit is None else list(fit)
    for k in fit:
        if k not in ("D", "b1", "b2", "Fc"):
            raise LogError(f"fit: unknown term {k!r} (the friction terms are D, b1, b2, Fc)")
        if k not in allowed:
            raise LogError(f"fit: {k} is not identifiable from the {sensors} angle alone (see docs/identification.md)")
    if sensors == "link" and "D" not in fit:
        notes.append("link angle only: the transmission damping D is taken as 0 (the link-only equation is written "
                     "for D = 0)")
    try:
        F = _fit.Filtered(lg, fc, 2 if sensors == "both" else 4)
    except ValueError as exc:
        raise LogError(f"bandwidth: {exc}") from None
    idx = np.arange(lg.n)
    n_fit = int(round((1.0 - holdout) * lg.n))
    rows_fit = F.usable & (idx < n_fit)
    rows_hold = F.usable & (idx >= n_fit)
    if rows_fit.sum() < 10 * F.edge:
        raise LogError(f"log {lg.source!r}: too few usable samples for the fit ({int(rows_fit.sum())} after drop-outs, "
                       f"clipping and the filter's edges; need {10 * F.edge}); a longer log or fewer drop-outs")
    res = _solve(F, lg, sensors, rows_fit, fit, offsets, notes)
    p, se, cov, free, Jr, r, P = res
    oe = None
    if method != "equation-error":
        oe = _output_error(F, lg, sensors, p, se, free, rows_fit, rows_hold, fit_default, notes, method)
    if oe is not None:
        p, se, cov, free, Jr = oe["p"], oe["se"], oe["cov"], oe["free"], oe["J"]
    ident = Identification(params=p, se=se, cov=cov, free=free, sensors=sensors, dt=lg.dt, bandwidth=fc, notes=notes,
                           method="output-error" if oe is not None else "equation-error")
    # identifiability: singular values of the relative sensitivity
    scale = np.array([1e-3 if k in ("c1", "c2") else max(abs(p[k]), 1e-12) for k in free])
    # singular values of Jr * scale from its n x n Gram matrix (row chunks: small products only)
    M = np.zeros((len(free), len(free)))
    for a in range(0, len(Jr), 2000):
        Bc = Jr[a:a + 2000] * scale
        M += Bc.T @ Bc
    ev, V = np.linalg.eigh(M)
    sv, vt = np.sqrt(np.maximum(ev[::-1], 0.0)), V[:, ::-1].T
    ident.singular_values = sv
    v = vt[-1]
    big = np.argsort(-np.abs(v))[:3]
    ident.weakest = " ".join(f"{v[i]:+.2f} d{free[i]}/{free[i]}" for i in big if abs(v[i]) > 0.05)
    for k in ("I", "J", "K"):
        if k in free and se[k] > 0.3 * abs(p[k]):
            raise LogError(f"log {lg.source!r}: the log does not determine {k} (relative standard error "
                           f"{se[k] / max(abs(p[k]), 1e-300):.2g}): it needs {EXCITATION[k]}")
    for k in FRICTION + ("Mgl",):
        if k in free and se[k] > 0.5 * abs(p[k]) and se[k] > 0:
            ident.not_identifiable[k] = (f"not determined by this log (estimate {p[k]:.3g} +- {Z95 * se[k]:.2g}); "
                                         "it is consistent with 0" if abs(p[k]) < Z95 * se[k] else "weakly determined")
    if sensors == "link":
        if "D" in free:
            ident.not_identifiable["c2"] = "with the link angle only the motor encoder offset does not enter"
        else:
            ident.not_identifiable["c2, D"] = "with the link angle only the motor encoder offset and D do not enter"
    if sensors == "motor":
        ident.not_identifiable["c1"] = ("with the motor angle only the link encoder offset does not enter (q1 is not "
                                        "measured; c1 only shifts the measured link angle)")
        if "c2" not in free:
            ident.not_identifiable["c2"] = ("with the motor angle only and no gravity torque (Mgl not distinguishable "
                                            "from 0) the motor encoder offset is not separable from the initial state")
    if oe is not None:
        ident.validation, ident.nrmse, ident.whiteness = oe["validation"], oe["nrmse"], oe["whiteness"]
    elif sensors == "motor":
        val = _oe_validate(F, lg, sensors, p, rows_hold)
        if val is not None:
            ident.validation, ident.nrmse, ident.whiteness = val["validation"], val["nrmse"], val["whiteness"]
    else:
        _validate(ident, F, lg, P, sensors, rows_hold, n_fit)
    ident.fit_seconds = time.perf_counter() - t0
    return ident


def _solve(F, lg, sensors, rows, fit, offsets, notes):
    if sensors == "motor":
        p, se, cov, free, Jr, note = _motor.start(F, lg, rows, fit, offsets)
        notes.append(note)
        if "c2" in free and p["Mgl"] <= 3 * se["Mgl"]:
            keep = [i for i, k in enumerate(free) if k != "c2"]
            free = [free[i] for i in keep]
            cov, Jr = cov[np.ix_(keep, keep)], Jr[:, keep]
            p["c2"], se["c2"] = 0.0, 0.0
            notes.append("Mgl is not distinguishable from 0 (a horizontal joint?): with the motor angle only the motor "
                         "encoder's zero c2 is not identifiable and is fixed at 0")
        return p, se, cov, free, Jr, None, None
    fixed = {"D": 0.0, "b1": 0.0, "b2": 0.0, "Fc": 0.0, "c1": 0.0, "c2": 0.0}
    P = _fit.Problem(F, lg, sensors, rows, [], fixed, 1e-3)
    if sensors == "both":
        L, M = _fit.linear_start_both(P)
        z = np.zeros(len(P.U))
        keep = [True] * 6 + [k in fit for k in ("D", "b1", "b2", "Fc")]
        if not offsets:
            keep[4] = keep[5] = False
        A = np.vstack([L, M])[:, keep]
        y = np.concatenate([z, P.U])
        th = np.linalg.lstsq(A, y, rcond=None)[0]
        r = A @ th - y
        n = len(z)
        s1, s2 = np.std(r[:n]) or 1.0, np.std(r[n:]) or 1.0
        w = np.concatenate([np.full(n, 1 / s1), np.full(n, 1 / s2)])
        th = np.linalg.lstsq(A * w[:, None], y * w, rcond=None)[0]
        full = np.zeros(10)
        full[np.array(keep)] = th
        I, J, K, gs, gc, e, D, b1, b2, Fc = full
        Mgl, c1 = math.hypot(gs, gc), math.atan2(gc, gs)
        P.scale_link, P.scale_motor = s1, s2
        start = {"I": I, "J": J, "K": K, "Mgl": Mgl, "c1": c1, "D": D, "b1": b1, "b2": b2, "Fc": Fc,
                 "c2": c1 - e / K}
        free = ["I", "J", "K", "Mgl"] + (["c1", "c2"] if offsets else []) + [k for k in ("D", "b1", "b2", "Fc") if k in fit]
    else:
        A = _fit.linear_start_link(P)
        keep = [True] * 4 + [True, offsets, True, offsets, "b2" in fit, offsets and "b2" in fit, "Fc" in fit]
        A = A[:, keep]
        th_k = np.linalg.lstsq(A, P.U, rcond=None)[0]
        th = np.zeros(11)
        th[np.array(keep)] = th_k
        a, bIJK, c3, e1, gs, gc, g2s, g2c, g1s, g1c, Fc = th
        m2 = gs * gs + gc * gc
        Mgl = math.sqrt(m2)
        r = A @ th_k - P.U
        s = float(np.std(r)) or 1.0
        # Mgl must be determined for I, J, K to be separable with the link angle only
        cov_lin = np.linalg.pinv(A.T @ A) * s * s
        se_gs = math.sqrt(max(cov_lin[4, 4], 0.0)) * 10   # filtered residuals are correlated: a loose bound
        if Mgl < 3 * se_gs or Mgl <= 0:
            raise LogError(f"log {lg.source!r}: with the link angle only and no gravity torque (Mgl = {Mgl:.3g}, "
                           f"not distinguishable from 0) I, J and K are not separately identifiable: the log gives "
                           f"I + J = {a:.6g} and I J / K = {bIJK:.6g} only; log the motor angle q2 too (angles = both)")
        JK = (g2s * gs + g2c * gc) / m2
        I = bIJK / JK
        J = a - I
        K = J / JK
        b2 = K * (g1s * gs + g1c * gc) / m2
        b1 = e1 - b2
        c1 = math.atan2(-gc, gs) if offsets else 0.0
        P.scale_motor = s
        start = {"I": I, "J": J, "K": K, "Mgl": Mgl, "c1": c1, "D": 0.0, "b1": b1, "b2": b2, "Fc": Fc, "c2": 0.0}
        free = ["I", "J", "K", "Mgl"] + (["c1"] if offsets else []) + [k for k in ("b1", "b2", "Fc") if k in fit]
    for k, v in start.items():
        if not math.isfinite(v):
            raise LogError(f"log {lg.source!r}: the log does not determine the parameters (the linear estimate of {k} "
                           "is not finite): it needs a torque with content around the resonance and link motion")
    if sensors == "both" and offsets and start["Mgl"] < 1e-9:
        free.remove("c1")
    P.free = free
    P.fixed = {k: v for k, v in start.items() if k not in free}
    x0 = np.array([start[k] for k in free])
    x, _ = P.solve(x0)
    if sensors == "link" and "Fc" in free:
        # the sign of the motor velocity from the model, then solve again (twice is enough)
        for _ in range(2):
            p = P.params(x)
            P.SG = _link_sign(F, lg, p, rows, P.vc)
            x, _ = P.solve(x)
    p = P.params(x)
    if sensors == "both" and "c1" in free and abs(p["Mgl"]) > 0:
        pass
    Jr = P.jac(x)
    r = P.residual(x)
    nb = max(int(round(0.5 / lg.dt)), 4 * F.edge)
    t_rows = np.flatnonzero(rows)
    block = t_rows // nb
    if sensors == "both":
        block = np.concatenate([block, block])
    cov = _fit.block_cov(Jr, r, block)
    se = {k: float(math.sqrt(max(cov[i, i], 0.0))) for i, k in enumerate(free)}
    for k in p:
        se.setdefault(k, 0.0)
    if sensors == "both" and "c1" in free and p["Mgl"] < 3 * se["Mgl"]:
        notes.append("Mgl is not distinguishable from 0 (a horizontal joint?): the link encoder's zero c1 is not "
                     "identifiable and is fixed at 0")
    return p, se, cov, free, Jr, r, P


OE_WINDOW = 5.0       # s: the output-error windows (multiple shooting; docs/identification.md)
OE_WINDOWS = 6        # at most this many over the fitted part (the cost and memory are bounded)
OE_SHORT = 1.0        # s: the first pass's windows (brings a biased equation-error start close)
OE_BLOCK = 0.25       # s: residual blocks of the sandwich covariance
OE_GAIN = 0.9         # auto: output error replaces equation error where it simulates the held-out data this much better


def _filtered_states(F, lg, p, sensors):
    """[q1, q1', q2, q2'] in the plant's (true) coordinates from the filtered log, per sample."""
    if sensors == "motor":
        return _motor.filtered_states(F, lg, p)
    q1f = F.lp(lg.q1)
    v1 = F.d(q1f, 1)
    if sensors == "both":
        q2f = F.lp(lg.q2) - p["c2"]
        v2 = F.d(F.lp(lg.q2), 1)
    else:
        sf, cf = F.lp(np.sin(lg.q1)), F.lp(np.cos(lg.q1))
        G = p["Mgl"] * (math.cos(p["c1"]) * sf - math.sin(p["c1"]) * cf)
        G1 = p["Mgl"] * (math.cos(p["c1"]) * F.d(sf, 1) - math.sin(p["c1"]) * F.d(cf, 1))
        q2f = q1f + (p["I"] * F.d(q1f, 2) + G + p["b1"] * v1) / p["K"] - p["c1"]
        v2 = v1 + (p["I"] * F.d(q1f, 3) + G1 + p["b1"] * F.d(q1f, 2)) / p["K"]
    return np.column_stack([q1f - p["c1"], v1, q2f, v2])


def _oe_validate(F, lg, sensors, p, rows_hold):
    """The held-out windows simulated by the core's plant with p, each from its own fitted initial state:
    (nrmse of q1, validation dict, whiteness dict) or None."""
    fs = 1.0 / lg.dt
    wins = _oe.windows(rows_hold, int(round(OE_WINDOW * fs)), 4, int(round(min(1.0, OE_SHORT) * fs)))
    if not wins:
        return None
    X = _filtered_states(F, lg, p, sensors)
    model = _oe.OutputError(lg, sensors, wins, [], p)
    m, z = _oe.fit_states(model, p, np.array([X[a] for a, _ in wins]))
    sims = m.simulate(p, m.states(z))
    if any(s is None for s in sims):
        return {"nrmse": math.inf, "validation": {}, "whiteness": {}}
    ts, meas, sim, e1, e2, us = [], [], [], [], [], []
    for (a, b), s in zip(wins, sims):
        n = b - a
        ts.append(lg.t[a:b])
        us.append(lg.u[a:b])
        if sensors in ("both", "link"):
            meas.append(lg.q1[a:b])
            sim.append(s[:n])
            e1.append(lg.q1[a:b] - s[:n])
        if sensors == "both":
            e2.append(lg.q2[a:b] - s[n:])
        if sensors == "motor":      # the motor angle is the one measured: its NRMSE and its residual
            meas.append(lg.q2[a:b])
            sim.append(s[:n])
            e2.append(lg.q2[a:b] - s[:n])
    mm, ss = np.concatenate(meas), np.concatenate(sim)
    nrmse = float(np.linalg.norm(mm - ss) / max(np.linalg.norm(mm - mm.mean()), 1e-300))
    u = np.concatenate(us)
    tests = {"link": _whiteness(np.concatenate(e1), u)} if e1 else {}
    if e2:
        tests["motor"] = _whiteness(np.concatenate(e2), u)
    tests = {k: v for k, v in tests.items() if v}
    w = {}
    if tests:
        worst = max(tests, key=lambda k: tests[k]["auto_chi2"] / tests[k]["auto_limit"])
        w = dict(tests[worst])
        w["equation"] = worst
        w["residual"] = "output error, measured - simulated angle"
        w["white"] = all(v["white"] for v in tests.values())
        w["by_equation"] = {k: (v["auto_chi2"], v["auto_limit"], v["cross_max"], v["cross_limit"]) for k, v in tests.items()}
    return {"nrmse": nrmse if math.isfinite(nrmse) else math.inf,
            "validation": {"t": np.concatenate(ts), "measured": mm, "simulated": ss}, "whiteness": w}


def _output_error(F, lg, sensors, p_ee, se_ee, free_ee, rows_fit, rows_hold, fit_default, notes, method):
    """The output-error refinement of the equation-error estimate p_ee (docs/identification.md): a dict
    (p, se, cov, free, J, nrmse, validation, whiteness) or None where the equation-error result is kept."""
    fs = 1.0 / lg.dt
    free = [k for k in _oe.GLOBAL if k in free_ee]
    if sensors == "link" and fit_default and "D" not in free:
        free.append("D")      # D enters the simulated link angle (not the link-only equation)
    if "c1" in free and p_ee["Mgl"] < 3 * se_ee.get("Mgl", 0.0):
        free.remove("c1")     # no gravity: c1 and the windows' states are not separable
    p = dict(p_ee)
    uscale = float(np.nanstd(lg.u)) or 1.0
    vscale = 1e-2 * math.sqrt(abs(p["K"] * p["J"]))

    def scale_of(k, v):
        if k in ("c1", "c2"):
            return 1e-3
        if k in ("D", "b1", "b2"):
            return max(abs(v), vscale)
        if k == "Fc":
            return max(abs(v), 1e-2 * uscale)
        if k == "Mgl":
            return max(abs(v), 1e-3)
        return max(abs(v), 1e-9)

    def lower_of(k, v):
        if k in ("c1", "c2"):
            return -np.inf
        if k in ("I", "J", "K"):
            return 1e-6 * abs(v)
        return 0.0
    if any(p[k] <= 0 for k in ("I", "J", "K")):
        notes.append("output-error refinement not run (the equation-error start has a non-positive I, J or K)")
        return None
    res = model = None
    for length, count in ((OE_SHORT, OE_WINDOWS), (OE_WINDOW, OE_WINDOWS)):
        wins = _oe.windows(rows_fit, int(round(length * fs)), count, int(round(min(1.0, length) * fs)))
        if not wins:
            notes.append("output-error refinement not run (no window of the fitted part without drop-outs)")
            return None
        X = _filtered_states(F, lg, p, sensors)
        fixed = {k: v for k, v in p.items() if k not in free}
        model = _oe.OutputError(lg, sensors, wins, free, fixed)
        g0 = np.array([p[k] for k in free])
        gscale = np.array([scale_of(k, v) for k, v in zip(free, g0)])
        lo = np.array([lower_of(k, v) for k, v in zip(free, g0)])
        x0 = np.array([X[a] for a, _ in wins]).ravel()
        if not np.all(np.isfinite(x0)):
            return None
        z0 = np.concatenate([np.maximum(g0, lo), x0])
        sc = np.concatenate([gscale, np.tile([1e-2, 1e-1, 1e-2, 1e-1], len(wins))])
        lower = np.concatenate([lo, np.full(x0.size, -np.inf)])
        res = model.solve(z0, lower, np.full(z0.size, np.inf), sc)
        p = model.params(res.x)
    r, blocks = res.fun, res.jac
    if not np.all(np.isfinite(r)) or np.any(np.abs(r) >= _oe.BIG):
        notes.append("output-error refinement failed (the simulation left the plant's valid range); "
                     "the equation-error result is kept")
        return None
    cov_full = model.covariance(res.x, blocks, r, max(int(round(OE_BLOCK * fs)), 1))
    ng = len(free)
    cov = cov_full[:ng, :ng]
    se = {k: float(math.sqrt(max(cov[i, i], 0.0))) for i, k in enumerate(free)}
    Jg = np.vstack([B[:, :ng] for B in blocks])
    for k in p:
        se.setdefault(k, 0.0)
    val = _oe_validate(F, lg, sensors, p, rows_hold)
    if val is None:
        notes.append("output-error refinement: no held-out window to validate it on; kept (not validated)")
        val = {"nrmse": math.nan, "validation": {}, "whiteness": {}}
    elif method == "auto":
        ee = _oe_validate(F, lg, sensors, p_ee, rows_hold)
        if ee is not None and not val["nrmse"] < OE_GAIN * ee["nrmse"]:
            worse = val["nrmse"] > ee["nrmse"]
            notes.append(f"output-error refinement: held-out NRMSE {100 * val['nrmse']:.3g} % against {100 * ee['nrmse']:.3g} % "
                         "of the equation-error fit " + ("(worse; a closed-loop log?)" if worse else
                                                         f"(not {100 * (1 - OE_GAIN):.0f} % better)")
                         + ": the equation-error result is kept")
            return None
    notes.append(f"output error through the core's plant on {len(wins)} window(s) of {OE_WINDOW:g} s of the fitted part "
                 f"({res.nfev} evaluations), from the equation-error start")
    return {"p": p, "se": se, "cov": cov, "free": free, "J": Jg, **val}


def _bandwidth(lg) -> float:
    """The default filter bandwidth: twice the frequency below which 99.5 % of the torque's variance lies
    (the angles carry only noise above the excitation; the noise of the differentiated angles grows as
    the bandwidth^(k + 1/2), and noise in the regressors biases the estimates towards 0), at most fs / 20."""
    u = lg.u[np.isfinite(lg.u)]
    u = u - u.mean()
    spec = np.abs(np.fft.rfft(u)) ** 2
    f = np.fft.rfftfreq(len(u), lg.dt)
    c = np.cumsum(spec[1:]) / max(spec[1:].sum(), 1e-300)
    f995 = float(f[1:][min(np.searchsorted(c, 0.995), len(c) - 1)])
    return float(min(max(2.0 * f995, 20.0 / (len(u) * lg.dt)), 0.05 / lg.dt))


def _link_sign(F, lg, p, rows, vc):
    q1f = F.lp(lg.q1)
    sf, cf = F.lp(np.sin(lg.q1)), F.lp(np.cos(lg.q1))
    G1 = p["Mgl"] * (math.cos(p["c1"]) * F.d(sf, 1) - math.sin(p["c1"]) * F.d(cf, 1))
    v = F.d(q1f, 1) + (p["I"] * F.d(q1f, 3) + G1 + p["b1"] * F.d(q1f, 2)) / p["K"]
    return F.lp(np.tanh(np.nan_to_num(v) / vc))[rows]


def _validate(ident, F, lg, P, sensors, rows_hold, n_fit):
    """Held-out: the model simulated from the logged torque (each finite segment from its filtered
    initial state) against the measured link angle; whiteness of the equation residual there."""
    p = ident.params
    q1f = F.lp(lg.q1)
    v1 = F.d(q1f, 1)
    if sensors == "both":
        q2f = F.lp(lg.q2)
        v2 = F.d(q2f, 1)
    else:
        sf, cf = F.lp(np.sin(lg.q1)), F.lp(np.cos(lg.q1))
        G = p["Mgl"] * (math.cos(p["c1"]) * sf - math.sin(p["c1"]) * cf)
        G1 = p["Mgl"] * (math.cos(p["c1"]) * F.d(sf, 1) - math.sin(p["c1"]) * F.d(cf, 1))
        q2f = q1f + (p["I"] * F.d(q1f, 2) + G + p["b1"] * v1) / p["K"]
        v2 = v1 + (p["I"] * F.d(q1f, 3) + G1 + p["b1"] * F.d(q1f, 2)) / p["K"]
    ts, ms, ss = [], [], []
    for a, b in F.segs:
        a = max(a, n_fit) + F.edge
        b = b - F.edge
        if b - a < 2 * F.edge:
            continue
        x0 = [q1f[a], v1[a], q2f[a], v2[a]]
        xs = _sim.simulate(p, lg.u[a:b], lg.dt, x0)
        ts.append(lg.t[a:b])
        ms.append(lg.q1[a:b])
        ss.append(xs[:, 0])
    if ts:
        t, m, s = np.concatenate(ts), np.concatenate(ms), np.concatenate(ss)
        ident.validation = {"t": t, "measured": m, "simulated": s}
        ident.nrmse = float(np.linalg.norm(m - s) / max(np.linalg.norm(m - m.mean()), 1e-300))
        if not math.isfinite(ident.nrmse):
            ident.nrmse = math.inf
    if rows_hold.sum() > 4 * F.edge:
        Ph = _fit.Problem(F, lg, sensors, rows_hold, P.free, P.fixed, 1e-3)
        Ph.scale_link, Ph.scale_motor = P.scale_link, P.scale_motor
        if sensors == "link" and "Fc" in P.free:
            Ph.SG = _link_sign(F, lg, p, rows_hold, P.vc)
        x = np.array([p[k] for k in P.free])
        r = Ph.residual(x)
        # the filter's correlation removed by taking one sample per filter memory (fs / fc)
        m = max(int(round(WHITE_DECIMATION / (F.fc * lg.dt))), 1)
        u = Ph.U
        keep = np.flatnonzero(rows_hold)
        take = (keep - keep[0]) % m == 0
        tests = {}
        if sensors == "both":   # each equation: the link one sees what acts on the link (a second mode)
            nh = len(r) // 2
            tests["link"], tests["motor"] = _whiteness(r[:nh][take], u[take]), _whiteness(r[nh:][take], u[take])
        else:
            tests["motor"] = _whiteness(r[take], u[take])
        tests = {k: v for k, v in tests.items() if v}
        if tests:
            worst = max(tests, key=lambda k: tests[k]["auto_chi2"] / tests[k]["auto_limit"])
            w = dict(tests[worst])
            w["equation"] = worst
            w["white"] = all(v["white"] for v in tests.values())
            w["by_equation"] = {k: (v["auto_chi2"], v["auto_limit"], v["cross_max"], v["cross_limit"]) for k, v in tests.items()}
            ident.whiteness = w


class _CallableModule(types.ModuleType):
    """``flexjoint.identify(log, ...)`` calls :func:`identify` (the module is the function's namespace too,
    as ``flexjoint.sweep``)."""

    def __call__(self, log, **options) -> Identification:
        return identify(log, **options)


sys.modules[__name__].__class__ = _CallableModule
