"""Report section "controllers under realistic sensing" (issue 9): the paper's ADSC as shipped
(configs/recommended.toml), the adaptive hardware controller (configs/hardware.toml, when the
package ships it) and the known-model baseline lqg (configs/lqg.toml), side by side on the
issue's target scenarios, one table, a tradeoff figure and a 16-corner figure.

Every scenario is derived from each controller's shipped configuration by the same code
(`scenarios`): the plant section stays the nominal model the controller is configured with, and
a true plant off nominal is applied as a plant change at t = 0 (so lqg keeps its nominal model and
the adaptive controllers keep their nominal-derived bounds). Metrics are the ones of
flexjoint.report.metrics (max_abs_error_after, rms_error_window, u_hf_rms).

The corner, random-interior and tradeoff studies are sweep specs shipped in the package
(flexjoint/sweep/specs/realistic_{corners,interior,tradeoff}_<prefix>.toml), run here through
`flexjoint.sweep` with the section's duration and the controller's configuration as base, so a
user reruns or extends them with `flexjoint sweep realistic_corners_lqg --out DIR`.
"""
from __future__ import annotations

import copy
import itertools
import math
import time
from pathlib import Path

import numpy as np

from ..api import simulate
from ..config import SHIPPED, Config
from .metrics import max_abs_error_after, rms_error_window, u_hf_rms
from ..sweep import spec_data
from ..sweep.core import run_rows

CONTROLLERS = (("recommended", "paper ADSC (recommended)"), ("hardware", "adaptive (hardware)"),
               ("lqg", "known model (lqg)"))
PE_REFERENCE = {"amplitudes": [1.0, 0.5], "frequencies": [1.0, 2.3], "phases": [0.0, 0.0]}
CORNER_SPREAD = 0.3
N_RANDOM = 100
RANDOM_SEED = 9
RANDOM_DURATION = 10.0   # the random interior points are run for 10 s (max abs e judged over 5..10 s)
SWEEP_FACTORS = (0.5, 0.7, 0.85, 1.0, 1.2, 1.45, 1.7)
PHYSICAL_PEAK = 2.17     # N m, inverse dynamics of sin t on the nominal plant (steady_input_peak)
PARAMS = ("I", "J", "K", "Mgl")


def shipped_configs() -> dict:
    """{prefix: resolved config} for the controllers whose configuration is shipped."""
    out = {}
    for prefix, _ in CONTROLLERS:
        path = SHIPPED / f"{prefix}.toml"
        if path.exists():
            out[prefix] = Config.load(path).data
    return out


def _variant(base: dict, **changes) -> dict:
    d = copy.deepcopy(base)
    for path, value in changes.items():
        section, key = path.split("__")
        d[section][key] = value
    return d


def corners():
    """The 16 corners of I, J, K, Mgl at +-30 %, in the order (I, J, K, Mgl) of itertools.product."""
    return list(itertools.product((1 - CORNER_SPREAD, 1 + CORNER_SPREAD), repeat=4))


def study_spec(study: str, prefix: str, base: dict | None = None, duration: float | None = None) -> dict:
    """The shipped sweep spec realistic_<study>_<prefix> (study: corners, interior, tradeoff) as a
    mapping; with `base` (a configuration mapping) and `duration` substituted when given."""
    d = spec_data(f"realistic_{study}_{prefix}")
    if base is not None:
        d["base"] = copy.deepcopy(base)
    if duration is not None:
        d.setdefault("set", {})["simulation.duration"] = float(duration)
    return d


def _rows(spec: dict) -> list[dict]:
    return run_rows(spec)   # threads, in memory: no pyarrow needed


def _num(v):
    """A metric cell: None for NaN (a stopped run, or a window the run does not reach)."""
    return None if v is None or (isinstance(v, float) and math.isnan(v)) else v


def _factors(rows: list[dict], base: dict) -> list[list[float]]:
    nominal = [base["plant"][k] for k in PARAMS]
    return [[round(float(r[f"plant_change[0].{k}"]) / nominal[i], 12) for i, k in enumerate(PARAMS)] for r in rows]


def random_points(base: dict | None = None, prefix: str = "recommended"):
    """The random interior points (factors of the nominal I, J, K, Mgl) of the shipped interior spec,
    in run order: the spec's seeded samples (flexjoint.sweep's per-run generator)."""
    from ..sweep import parse_spec
    base = shipped_configs()[prefix] if base is None else base
    spec = parse_spec(study_spec("interior", prefix, base))
    nominal = [base["plant"][k] for k in PARAMS]
    return np.array([[spec.values(r)[f"plant_change[0].{k}"] / nominal[i] for i, k in enumerate(PARAMS)]
                     for r in range(spec.n_runs)])


def _theta_other_side(base: dict):
    """theta_hat(0) mirrored about the true theta (1.5x <-> 0.5x), for the adaptive kinds."""
    ctrl = base["controller"]
    if ctrl["kind"] == "lqg" or not any(ctrl.get("theta0", [0.0])):
        return None
    p = base["plant"]
    b0 = p["K"] / (p["I"] * p["J"])
    theta = [p["K"] * (p["I"] + p["J"]) / (p["I"] * p["J"]) / b0, p["Mgl"] / p["I"] / b0,
             p["K"] * p["Mgl"] / (p["I"] * p["J"]) / b0, 1.0 / b0]
    return _variant(base, controller__theta0=[2 * th - t0 for th, t0 in zip(theta, ctrl["theta0"])])


def scenarios(base: dict, duration: float) -> dict:
    """{name: (description, config, judged-after time [s])} of one controller."""
    b = _variant(base, simulation__duration=duration)
    out = {"nominal": ("sin t, quantized noisy q1, |u| <= 20 N m", b, 2.5)}
    other = _theta_other_side(b)
    if other is not None:
        out["theta0_other_side"] = ("theta_hat(0) on the other side of theta", other, 2.5)
    out["disturbance"] = ("disturbance 0.5 sin 3t N m", _variant(b, disturbance__kind="sine", disturbance__amplitude=0.5,
                                                                disturbance__frequency=3.0), 2.5)
    tp = min(10.0, 0.5 * duration)  # at 10 s; in a shorter run (reproduce --duration) at its middle
    out["payload"] = (f"payload Mgl 5 -> 7.5 at t = {tp:g} s", {**copy.deepcopy(b), "plant_change": [{"t": tp, "Mgl": 7.5}]},
                      tp + 2.0)
    out["pe"] = ("y_d = sin t + 0.5 sin 2.3 t", _variant(b, reference__amplitudes=PE_REFERENCE["amplitudes"],
                                                        reference__frequencies=PE_REFERENCE["frequencies"],
                                                        reference__phases=PE_REFERENCE["phases"]), 2.5)
    out["500hz"] = ("sampling at 500 Hz", _variant(b, simulation__dt=2e-3), 2.5)
    out["2khz"] = ("sampling at 2 kHz", _variant(b, simulation__dt=5e-4), 2.5)
    return out


def run_metrics(cfg: dict, t_after: float) -> dict:
    """The issue-9 metrics of one run."""
    run = simulate(Config(cfg))
    n = int(run["n_valid"])
    t, e, u = run["t"][:n], run["x"][:n, 0] - run["y_ref"][:n], run["u"][:n]
    stopped = n < len(run["t"])
    flags = run["flags"][:n]
    late = t >= 3.0
    m = {
        "max_abs_error_after": None if stopped else max_abs_error_after(t, e, t_after),
        "judged_after_s": t_after,
        "rms_error_10_20": None if stopped else rms_error_window(t, e, 10.0, 20.0),
        "u_hf_rms": None if stopped else u_hf_rms(t, u),
        "steady_input_peak_10_20": None if stopped or t[-1] < 10.0 else float(np.abs(u[t >= 10.0]).max()),
        "max_abs_u": float(np.abs(u).max()) if n else None,
        "nonfinite_u": int(np.sum(~np.isfinite(u))),
        "saturated_samples_after_3s": int(np.sum((flags[late] & 1) != 0)),
        "diverged_at": float(run["diverged_at"]) if stopped else None,
    }
    if cfg["controller"]["kind"] != "lqg" and np.all(np.isfinite(run["theta_hat"][:n])) and n:
        p = dict(cfg["plant"])
        for ch in cfg.get("plant_change", []):
            if ch["t"] <= 0.0:
                p.update({k: v for k, v in ch.items() if k != "t"})
        b0 = p["K"] / (p["I"] * p["J"])
        theta = np.array([p["K"] * (p["I"] + p["J"]) / (p["I"] * p["J"]), p["Mgl"] / p["I"],
                          p["K"] * p["Mgl"] / (p["I"] * p["J"]), 1.0]) / b0
        rel = np.abs(run["theta_hat"][:n] - theta) / np.abs(theta)
        inside = np.all(rel <= 0.1, axis=1)
        m["theta_within_10pct_from"] = (None if not inside[-1] else
                                        float(t[np.nonzero(~inside)[0][-1] + 1]) if (~inside).any() else 0.0)
    m["_run"] = run
    return m


def _uncertainty(prefix: str, base: dict, duration: float, study: str) -> dict:
    """The corner or interior study: the shipped spec run with this base and duration."""
    rows = _rows(study_spec(study, prefix, base, duration))
    errs = [_num(r["max_abs_error"]) for r in rows]
    diverged = [not math.isnan(r["diverged_at"]) for r in rows]
    sat = [int(r["saturated_samples"]) if _num(r["saturated_samples"]) is not None else 0 for r in rows]
    ok = [not d and e is not None and e <= 0.01 and n == 0 for d, e, n in zip(diverged, errs, sat)]
    return {"factors": _factors(rows, base),
            "max_abs_error_after_5s": errs,
            "diverged": diverged,
            "saturated_samples_after_3s": sat,
            "n_ok": int(sum(ok)), "n": len(rows),
            "worst_max_abs_error_after_5s": (None if any(e is None for e in errs) else float(max(errs))),
            "duration_s": duration, "spec": f"realistic_{study}_{prefix}"}


def knob_name(kind: str) -> str:
    if kind == "adsc":
        return "filter constants tau / s"
    if kind == "aof":
        return "aof: identified_bandwidth and identified_observer_bandwidth x s"
    return f"{kind}: bandwidth and observer_bandwidth x s"


def tradeoff(base: dict, duration: float, prefix: str = "recommended") -> dict:
    """The shipped tradeoff spec of `prefix` with this base: one point per knob value, labelled by
    the factor s (the knob's value over the base's; for the ADSC filter constants, base over value)."""
    spec = study_spec("tradeoff", prefix, base, duration)
    first = next(iter(spec["zip"]))
    rows = _rows(spec)
    from ..sweep import parse_spec
    key = parse_spec(spec).zipped[0][0]
    base_value = key.get(Config(base).data)
    pts = []
    for r in rows:
        v = float(r[first])
        s = base_value / v if base["controller"]["kind"] == "adsc" else v / base_value
        if r["status"] == "config_error":
            pts.append({"factor": round(s, 6), "error": r["message"]})
            continue
        pts.append({"factor": round(s, 6), "rms_error_10_20": _num(r["rms_error"]), "u_hf_rms": _num(r["u_hf_rms"]),
                    "max_abs_error_after_2_5s": _num(r["max_abs_error"]),
                    "diverged_at": None if math.isnan(r["diverged_at"]) else float(r["diverged_at"])})
    return {"knob": knob_name(base["controller"]["kind"]), "points": pts, "spec": f"realistic_tradeoff_{prefix}"}


def run_section(duration: float = 20.0, log=print, configs: dict | None = None) -> dict | None:
    """Every run of the section. Returns {"controllers": {prefix: label}, "scenarios": {id: metrics},
    "uncertainty": {prefix: {"corners": .., "random": ..}}, "tradeoff": {prefix: ..}, "table": rows,
    "runs": {id: run}} or None when no controller configuration is shipped."""
    configs = shipped_configs() if configs is None else configs
    if not configs:
        return None
    t_start = time.perf_counter()
    labels = dict(CONTROLLERS)
    out = {"controllers": {p: labels.get(p, p) for p in configs}, "scenarios": {}, "uncertainty": {},
           "tradeoff": {}, "runs": {},
           "notes": {"random": f"{N_RANDOM} points uniform in +-{CORNER_SPREAD:.0%} (seed {RANDOM_SEED}), "
                               f"{RANDOM_DURATION:g} s runs (coarse: max abs e judged over 5..{RANDOM_DURATION:g} s)"}}
    for prefix, base in configs.items():
        t0 = time.perf_counter()
        for name, (what, cfg, after) in scenarios(base, duration).items():
            m = run_metrics(cfg, after)
            sid = f"{prefix}_{name}"
            out["runs"][sid] = m.pop("_run")
            m["description"] = what
            out["scenarios"][sid] = m
        corner = _uncertainty(prefix, base, duration, "corners")
        rand = _uncertainty(prefix, base, min(duration, RANDOM_DURATION), "interior")
        out["uncertainty"][prefix] = {"corners": corner, "random": rand}
        out["scenarios"][f"{prefix}_corners"] = {k: v for k, v in corner.items()}
        out["scenarios"][f"{prefix}_corners"]["description"] = "true plant at the 16 corners of +-30 %"
        out["scenarios"][f"{prefix}_random_interior"] = {k: v for k, v in rand.items()}
        out["scenarios"][f"{prefix}_random_interior"]["description"] = out["notes"]["random"]
        out["tradeoff"][prefix] = tradeoff(base, duration, prefix)
        log(f"  {prefix}: {len(out['scenarios'])} scenario entries so far ({time.perf_counter() - t0:.1f} s)")
    out["table"] = table_rows(out)
    out["wall_time_s"] = round(time.perf_counter() - t_start, 2)
    return out


# ---- the table --------------------------------------------------------------------------------
def _cell(m, key):
    if m is None:
        return None
    if m.get("diverged_at") is not None:
        return "diverged"
    return m.get(key)


def table_rows(section: dict) -> list[dict]:
    """One row per (scenario, metric): {"scenario", "metric", "target", "values": {prefix: value}}.
    Values are read from section["scenarios"] only."""
    s = section["scenarios"]
    prefixes = list(section["controllers"])
    rows = []

    def add(scenario, metric, target, fn):
        rows.append({"scenario": scenario, "metric": metric, "target": target,
                     "values": {p: fn(p) for p in prefixes}})

    def get(p, name):
        return s.get(f"{p}_{name}")

    add("nominal", "max abs(e) for t >= 2.5 s [rad]", "<= 0.01", lambda p: _cell(get(p, "nominal"), "max_abs_error_after"))
    add("nominal", "RMS(e) over 10..20 s [rad]", "<= 2e-4", lambda p: _cell(get(p, "nominal"), "rms_error_10_20"))
    add("nominal", "u HF RMS over 10..19.5 s [N m]", "<= 0.1", lambda p: _cell(get(p, "nominal"), "u_hf_rms"))
    add("nominal", "steady u peak over 10..20 s [N m]", f"{PHYSICAL_PEAK} +- 10 %",
        lambda p: _cell(get(p, "nominal"), "steady_input_peak_10_20"))
    add("theta_hat(0) other side", "max abs(e) for t >= 2.5 s [rad]", "<= 0.01",
        lambda p: _cell(get(p, "theta0_other_side"), "max_abs_error_after") if get(p, "theta0_other_side") else "n/a")
    add("disturbance 0.5 sin 3t", "max abs(e) for t >= 2.5 s [rad]", "<= 0.01",
        lambda p: _cell(get(p, "disturbance"), "max_abs_error_after"))
    add("payload Mgl 5 -> 7.5 at 10 s", "max abs(e) for t >= 12 s [rad]", "<= 0.01",
        lambda p: _cell(get(p, "payload"), "max_abs_error_after"))
    add("16 corners +-30 %", "corners with max abs(e) <= 0.01 after 5 s, no saturation after 3 s", "16 of 16",
        lambda p: f"{get(p, 'corners')['n_ok']} of {get(p, 'corners')['n']}")
    add("16 corners +-30 %", "worst max abs(e) after 5 s [rad]", "<= 0.01",
        lambda p: get(p, "corners")["worst_max_abs_error_after_5s"] if not any(get(p, "corners")["diverged"])
        else f"{sum(get(p, 'corners')['diverged'])} diverged")
    add(f"{N_RANDOM} random interior points", "points meeting the corner criterion", f"{N_RANDOM} of {N_RANDOM}",
        lambda p: f"{get(p, 'random_interior')['n_ok']} of {get(p, 'random_interior')['n']}")
    add("PE reference", "max abs(e) for t >= 2.5 s [rad]", "<= 0.01", lambda p: _cell(get(p, "pe"), "max_abs_error_after"))
    add("PE reference", "theta_hat within 10 % of theta from [s]", "<= 10",
        lambda p: "n/a (known model)" if p == "lqg" else
        (_cell(get(p, "pe"), "theta_within_10pct_from") if get(p, "pe").get("theta_within_10pct_from") is not None
         else "never"))
    add("500 Hz", "max abs(e) for t >= 2.5 s [rad]", "<= 0.01", lambda p: _cell(get(p, "500hz"), "max_abs_error_after"))
    add("2 kHz", "max abs(e) for t >= 2.5 s [rad]", "<= 0.01", lambda p: _cell(get(p, "2khz"), "max_abs_error_after"))
    return rows


def _fmt(v):
    if v is None:
        return "-"
    if isinstance(v, str):
        return v
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, (int, np.integer)):
        return str(v)
    if v == 0 or not math.isfinite(v):
        return f"{v:g}"
    return f"{v:.3g}" if 1e-3 <= abs(v) < 1e4 else f"{v:.2e}"


def render(section: dict) -> list[str]:
    """Markdown lines of the section."""
    prefixes = list(section["controllers"])
    names = [section["controllers"][p] for p in prefixes]
    out = ["", "## Controllers under realistic sensing", "",
           "Issue-4 scenario for every controller: paper plant, x(0) = [0.5, 0, 0, 0] unknown to the controller, "
           "1 kHz, only q1 measured (65536 counts/rev, noise std 1e-4 rad), |u| <= 20 N m, y_d = sin t, 20 s; each "
           "controller from its shipped configuration (`flexjoint simulate --config "
           + "|".join(prefixes) + "`), every variant derived by the same code. A true plant off nominal is a plant "
           "change at t = 0: the controller keeps its nominal model / nominal-derived bounds. Scenario ids in "
           "metrics.json: `<controller>_<scenario>`. " + section["notes"]["random"] + ". "
           f"Section wall time {section['wall_time_s']} s.", "",
           "| scenario | metric | target | " + " | ".join(names) + " |", "|---|---|---|" + "---|" * len(names)]
    for r in section["table"]:
        out.append(f"| {r['scenario']} | {r['metric']} | {r['target']} | "
                   + " | ".join(_fmt(r["values"][p]) for p in prefixes) + " |")
    if "hardware" not in prefixes:
        out += ["", "The adaptive hardware controller's configuration (configs/hardware.toml) is not in this package: "
                    "its column is absent."]
    out += ["", "Tradeoff: each controller's bandwidth knob swept by the factors "
            f"{list(SWEEP_FACTORS)} (" + "; ".join(f"{section['controllers'][p]}: {section['tradeoff'][p]['knob']}"
                                                   for p in prefixes) + "), nominal scenario.", "",
            "![tradeoff](realistic_tradeoff.png)", "", "![corners](realistic_corners.png)", ""]
    return out


def figures(section: dict, out_dir: Path) -> None:
    from . import figures as F
    F.tradeoff_figure(section, out_dir / "realistic_tradeoff.png")
    F.corners_figure(section, corners(), out_dir / "realistic_corners.png")
