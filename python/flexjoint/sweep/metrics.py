"""The metrics a sweep can record: each one a function of `flexjoint.report.metrics`
with its arguments (names, defaults) as the spec's ``[metrics]`` table gives them.

A run that stopped (diverged, controller fault) gets NaN in every metric
column: its ``status`` and ``diverged_at`` say what happened. A metric whose
window holds no sample is NaN too.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Mapping

import numpy as np

from ..report import metrics as M
from ..config import ConfigError

INF = math.inf


@dataclass
class RunView:
    """The signals a metric may use, valid rows only (before any stop)."""
    t: np.ndarray
    e: np.ndarray          # q1 - y_ref
    u: np.ndarray
    flags: np.ndarray | None
    theta_hat: np.ndarray | None
    config: Mapping        # resolved configuration


def _theta_true(cfg: Mapping) -> np.ndarray:
    p = dict(cfg["plant"])
    for ch in cfg.get("plant_change", []):   # the plant at the end of the run
        p.update({k: v for k, v in ch.items() if k != "t"})
    return M.theta_of_params(p["I"], p["J"], p["K"], p["Mgl"])


def _window(t, t0, t1):
    return (t >= t0 - 1e-12) & (t <= t1 + 1e-12)


def _max_abs_u(r: RunView, **a):
    return M.window_max_abs(r.t, r.u, a["from"], a["to"])


def _theta_error(r: RunView, **a):
    if r.config["controller"]["kind"] != "adsc" or r.theta_hat is None or not len(r.t):
        return None
    return M.theta_error_at_end(r.theta_hat[-1], _theta_true(r.config), a["component"])


@dataclass(frozen=True)
class Metric:
    fn: Callable
    defaults: dict
    needs: tuple        # extra signals: "flags", "theta_hat"
    doc: str


METRICS: dict[str, Metric] = {
    "max_abs_error": Metric(lambda r, **a: M.max_abs_error_after(r.t, r.e, a["after"]), {"after": 0.0}, (),
                            "max |q1 - y_ref| for t >= after [rad]"),
    "rms_error": Metric(lambda r, **a: M.rms_error_window(r.t, r.e, a["from"], a["to"]),
                        {"from": 0.0, "to": INF}, (), "RMS of q1 - y_ref over from <= t <= to [rad]"),
    "final_abs_error": Metric(lambda r, **a: float(abs(r.e[-1])) if len(r.e) else None, {}, (),
                              "|q1 - y_ref| at the last sample [rad]"),
    "settling_time": Metric(lambda r, **a: M.settling_time_after(r.t, r.e, a["tol"], a["after"]),
                            {"tol": 0.01, "after": 0.0}, (),
                            "time after which |q1 - y_ref| stays <= tol (t >= after) [s]; NaN if never"),
    "u_hf_rms": Metric(lambda r, **a: M.u_hf_rms(r.t, r.u, a["from"], a["to"], a["wc"]),
                       {"from": 10.0, "to": 19.5, "wc": 20.0}, (),
                       "RMS over [from, to] of u minus its zero-phase low-pass at wc rad/s [N m]"),
    "u_chatter_rms": Metric(lambda r, **a: M.chatter_rms(r.t, r.u, a["window"], a["from"]),
                            {"window": 0.02, "from": 1.0}, (),
                            "RMS of u minus its centred moving average over window s, t >= from [N m]"),
    "max_abs_u": Metric(_max_abs_u, {"from": 0.0, "to": INF}, (), "peak |u| over from <= t <= to [N m]"),
    "control_energy": Metric(lambda r, **a: M.control_energy(r.t, r.u), {}, (), "integral of u^2 dt"),
    "saturated_fraction": Metric(lambda r, **a: M.saturated_fraction_after(r.t, r.flags, a["after"]),
                                 {"after": 0.0}, ("flags",),
                                 "fraction of samples (t >= after) with u clamped to the torque limit"),
    "saturated_samples": Metric(lambda r, **a: int(np.sum((r.flags[r.t >= a["after"] - 1e-12] & 1) != 0)),
                                {"after": 0.0}, ("flags",),
                                "number of samples (t >= after) with u clamped to the torque limit"),
    "projection_fraction": Metric(lambda r, **a: float(np.mean((r.flags[r.t >= a["after"] - 1e-12] & 2) != 0))
                                  if np.any(r.t >= a["after"] - 1e-12) else None, {"after": 0.0}, ("flags",),
                                  "fraction of samples (t >= after) at which the projection clamped theta_hat"),
    "theta_error_end": Metric(_theta_error, {"component": None}, ("theta_hat",),
                              "ADSC: |theta_hat_i(end) - theta_i|/|theta_i|, largest i or `component`"),
}


def check_args(metric: str, args: Mapping, where: str) -> None:
    m = METRICS[metric]
    for k, v in args.items():
        if k not in m.defaults:
            known = ", ".join(m.defaults) or "none"
            raise ConfigError(f"{where}: unknown argument {k!r} of {metric} (arguments: {known})")
        if k == "component":
            if not isinstance(v, int) or isinstance(v, bool) or not 0 <= v < 4:
                raise ConfigError(f"{where}.component: expected 0..3, got {v!r}")
            continue
        if not isinstance(v, (int, float)) or isinstance(v, bool) or math.isnan(v):
            raise ConfigError(f"{where}.{k}: expected a number, got {v!r}")
        if k in ("tol", "window", "wc") and not v > 0:
            raise ConfigError(f"{where}.{k}: must be > 0, got {v!r}")
    full = {**m.defaults, **args}
    if "from" in full and "to" in full and not full["from"] <= full["to"]:
        raise ConfigError(f"{where}: needs from <= to, got from = {full['from']}, to = {full['to']}")


def needed_signals(metric_specs) -> set[str]:
    out: set[str] = set()
    for ms in metric_specs:
        out.update(METRICS[ms.metric].needs)
    return out


def evaluate(metric_specs, view: RunView | None) -> dict[str, float]:
    """Every metric column of one run; `view` None (a stopped run): all NaN."""
    out = {}
    for ms in metric_specs:
        if view is None:
            out[ms.column] = math.nan
            continue
        m = METRICS[ms.metric]
        v = m.fn(view, **{**m.defaults, **ms.args})
        out[ms.column] = math.nan if v is None else float(v)
    return out
