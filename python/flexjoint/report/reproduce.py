"""`flexjoint reproduce`: the paper's figures, a claim-by-claim report and the
stability map, from runs of the C++ core (every number in the report comes
from this run).

Scenarios (ids as in metrics.json):
  fig4_observer          open loop, u = sin t, K-filters with the true parameters
  fig6_backstepping      backstepping, full state, known parameters, c = [10 9 6 4]
  fig7_dsc_paper         DSC with the printed tau = 0.2 s
  fig7_dsc_corrected     DSC with the largest tau of TAU_LADDER that works
  fig8_adsc_paper        ADSC with K-filters and the printed gains (eta = 0, theta_hat(0) = 0)
  fig8_adsc_corrected    ADSC with the largest tau of TAU_LADDER that works
  backstepping_param_error  backstepping whose model is 30 % off (K, Mgl) the plant

"Works" (for the corrected tau): the run does not diverge and abs(q1 - y_d)
settles within 0.01 rad in the first half of the run. Only tau is changed: it is the one
printed value the stability map shows to be out of range.
"""
from __future__ import annotations

import argparse
import copy
import json
import math
import platform
import shutil
import sys
import time
from pathlib import Path

import numpy as np

from .. import __version__
from ..api import canonical_params, simulate, x_to_z
from .claims import TOLERANCE, build_claims
from ..config import Config, defaults
from .metrics import DEFINITIONS, practical_metrics, scenario_metrics, u_hf_rms
from .theorem import theorem_conditions

TAU_LADDER = (0.2, 0.1, 0.05, 0.02, 0.01, 0.005, 0.002, 0.001)
PRINTED_TAU = 0.2


def _cfg(duration: float, **controller) -> dict:
    d = defaults()
    d["simulation"]["duration"] = duration
    d["controller"].update(controller)
    return d


def theta_of(plant: dict) -> list[float]:
    a1, a2, a3, b0 = canonical_params(plant["I"], plant["J"], plant["K"], plant["Mgl"])
    return [a1 / b0, a2 / b0, a3 / b0, 1.0 / b0]


def inverse_dynamics_peak(plant: dict, amplitudes, frequencies, phases, t: np.ndarray) -> float:
    """Peak over the samples t of the torque that makes q1 follow sum_i A_i sin(w_i t + phi_i) exactly
    (inverse dynamics of eq. 1): u = J q2'' + I q1'' + Mgl sin q1, q2 = q1 + (I q1'' + Mgl sin q1)/K."""
    terms = list(zip(amplitudes, frequencies, phases))
    q = sum(a * np.sin(w * t + f) for a, w, f in terms)
    qd = sum(a * w * np.cos(w * t + f) for a, w, f in terms)
    qdd = sum(-a * w ** 2 * np.sin(w * t + f) for a, w, f in terms)
    q4 = sum(a * w ** 4 * np.sin(w * t + f) for a, w, f in terms)
    sin_dd = -np.sin(q) * qd ** 2 + np.cos(q) * qdd
    q2dd = qdd + (plant["I"] * q4 + plant["Mgl"] * sin_dd) / plant["K"]
    u = plant["J"] * q2dd + plant["I"] * qdd + plant["Mgl"] * np.sin(q)
    return float(np.abs(u).max())


def steady_input_peak(plant: dict, amplitude: float = 1.0, omega: float = 1.0) -> float:
    """Peak torque that makes q1 follow A sin(w t) exactly, over one period (inverse_dynamics_peak)."""
    return inverse_dynamics_peak(plant, [amplitude], [omega], [0.0], np.linspace(0.0, 2 * np.pi / omega, 4001))


def _a0(k) -> np.ndarray:
    a = np.diag([1.0, 1.0, 1.0], 1)
    a[:, 0] = -np.asarray(k, dtype=float)
    return a


def _error_matrix(c) -> np.ndarray:
    """M of backstepping's e' = M e: -c on the diagonal, +1 above, -1 below."""
    return -np.diag(np.asarray(c, dtype=float)) + np.diag([1.0] * 3, 1) - np.diag([1.0] * 3, -1)


def _slowest(m: np.ndarray) -> float:
    return float(np.max(np.linalg.eigvals(m).real))


def _works(run) -> tuple[bool, dict]:
    m = scenario_metrics(run)
    settle = m["settling_time_position_0.01"]
    return bool(m["diverged_at"] is None and settle is not None and settle <= 0.5 * run["t"][-1]), m


def search_tau(kind: str, duration: float) -> tuple[float | None, list[dict]]:
    """Largest tau of TAU_LADDER (all three filters equal) that works."""
    rows, best = [], None
    for tau in TAU_LADDER:
        run = simulate(_cfg(duration, kind=kind, filter_time_constants=[tau] * 3))
        ok, m = _works(run)
        rows.append(dict(tau=tau, works=ok, diverged_at=m["diverged_at"],
                         settling_time=m["settling_time_position_0.01"],
                         max_abs_u=m["max_abs_u"]))
        if ok and best is None:
            best = tau
    return best, rows


def stability_map(dt: float, n: int = 90) -> dict:
    """max Re(eig) of the linearized closed loops against tau, and the critical taus."""
    from scipy.optimize import brentq

    from .linearization import max_real_eigenvalue
    p = dict(I=1.0, J=1.0, K=40.0, Mgl=5.0)
    c = defaults()["controller"]

    def dsc(tau):
        return max_real_eigenvalue("dsc", **p, c=c["surface_gains"], tau=tau)

    def adsc(tau):
        return max_real_eigenvalue("adsc", **p, k=c["observer_gains"], l=c["surface_gains"],
                                   tau=[tau] * 3)

    taus = np.geomspace(dt, 0.3, n)
    out = {"tau": taus.tolist()}
    crit = {}
    for name, f in (("dsc", dsc), ("adsc", adsc)):
        vals = np.array([f(tau) for tau in taus])
        out[name] = vals.tolist()
        crossing = np.nonzero((vals[:-1] < 0) & (vals[1:] >= 0))[0]
        crit[name] = float(brentq(f, taus[crossing[0]], taus[crossing[0] + 1], xtol=1e-7)) if crossing.size else None
        out[f"{name}_at_printed_tau"] = f(PRINTED_TAU)
    out["critical"] = crit
    return out


PE_REFERENCE = {"amplitudes": [1.0, 0.5], "frequencies": [1.0, 2.3], "phases": [0.0, 0.0]}


def recommended_scenarios(base: dict) -> dict:
    """(description, configuration, payload-change time) of each recommended_* scenario."""
    def variant(**changes):
        d = copy.deepcopy(base)
        for path, value in changes.items():
            section, key = path.split("__")
            d[section][key] = value
        return d

    nominal = {k: base["plant"][k] for k in ("I", "J", "K", "Mgl")}
    theta0 = base["controller"]["theta0"]
    # at 10 s; in a shorter run (reproduce --duration) at its middle, so that it happens
    t_payload = min(10.0, 0.5 * base["simulation"]["duration"])
    theta = theta_of(nominal)
    other = [2 * th - t0 for th, t0 in zip(theta, theta0)]  # 1.5x <-> 0.5x
    out = {
        "recommended_nominal": ("sin t, quantized noisy q1, limit 20 N m, theta_hat(0) as shipped", base, None),
        "recommended_theta0_other_side": ("theta_hat(0) mirrored to the other side of theta",
                                          variant(controller__theta0=other), None),
        "recommended_pe": ("y_d = sin t + 0.5 sin 2.3 t (persistent excitation)",
                           variant(reference__amplitudes=PE_REFERENCE["amplitudes"],
                                   reference__frequencies=PE_REFERENCE["frequencies"],
                                   reference__phases=PE_REFERENCE["phases"]), None),
        "recommended_disturbance": ("disturbance 0.5 sin 3t N m",
                                    variant(disturbance__kind="sine", disturbance__amplitude=0.5,
                                            disturbance__frequency=3.0), None),
        "recommended_payload": (f"payload change Mgl 5 -> 7.5 at t = {t_payload:g} s",
                                {**copy.deepcopy(base), "plant_change": [{"t": t_payload, "Mgl": 7.5}]}, t_payload),
        "recommended_params_heavy_soft": ("true plant I, J, Mgl +30 %, K -30 % (bounds from nominal)",
                                          variant(plant__I=1.3 * nominal["I"], plant__J=1.3 * nominal["J"],
                                                  plant__K=0.7 * nominal["K"], plant__Mgl=1.3 * nominal["Mgl"]),
                                          None),
        "recommended_params_light_stiff": ("true plant I, J, Mgl -30 %, K +30 % (bounds from nominal)",
                                           variant(plant__I=0.7 * nominal["I"], plant__J=0.7 * nominal["J"],
                                                   plant__K=1.3 * nominal["K"], plant__Mgl=0.7 * nominal["Mgl"]),
                                           None),
        "recommended_500hz": ("sampling at 500 Hz (dt = 2 ms)", variant(simulation__dt=2e-3), None),
        "recommended_2khz": ("sampling at 2 kHz (dt = 0.5 ms)", variant(simulation__dt=5e-4), None),
    }
    return out


def _recommended_targets(m: dict) -> list[dict]:
    def row(target, threshold, measured, ok, scenario):
        return dict(target=target, threshold=threshold, measured=measured,
                    met=None if ok is None else bool(ok), scenario=scenario)

    def le(v, lim):
        return v is not None and v <= lim

    n, pe = m["recommended_nominal"], m["recommended_pe"]
    rows = [
        row("abs(q1 - y_ref) <= 0.01 rad for t >= 2.5 s", 0.01, n["max_abs_error_after_2_5s"],
            le(n["max_abs_error_after_2_5s"], 0.01), "recommended_nominal"),
        row("RMS(q1 - y_ref) over 10..20 s <= 0.002 rad", 0.002, n["rms_error_10_20"], le(n["rms_error_10_20"], 0.002),
            "recommended_nominal"),
        row("abs(u) <= 20 N m always, no non-finite value", 20.0, n["max_abs_u"],
            le(n["max_abs_u"], 20.0) and n["nonfinite_u"] == 0, "recommended_nominal"),
        row("steady input (10..20 s) close to the physical need (2.16 N m peak)", 2.16, n["steady_input_peak_10_20"],
            n["steady_input_peak_10_20"] is not None and abs(n["steady_input_peak_10_20"] - 2.16) <= 0.25 * 2.16,
            "recommended_nominal"),
        row("input high-frequency RMS (reported)", None, n["u_chatter_rms"], None, "recommended_nominal"),
        row("theta_hat within 10 % of theta by 10 s (PE reference)", 10.0, pe.get("theta_settling_time_10pct"),
            le(pe.get("theta_settling_time_10pct"), 10.0), "recommended_pe"),
        row("z_hat (estimated parameters) within 5 % of the range of z after 4 s", 4.0,
            n.get("state_estimate_settling_time_5pct"), le(n.get("state_estimate_settling_time_5pct"), 4.0),
            "recommended_nominal"),
        row("same, PE reference", 4.0, pe.get("state_estimate_settling_time_5pct"),
            le(pe.get("state_estimate_settling_time_5pct"), 4.0), "recommended_pe"),
        row("theta_hat(0) on the other side: within 0.01 rad for t >= 2.5 s", 0.01,
            m["recommended_theta0_other_side"]["max_abs_error_after_2_5s"],
            le(m["recommended_theta0_other_side"]["max_abs_error_after_2_5s"], 0.01), "recommended_theta0_other_side"),
        row("disturbance 0.5 sin 3t: within 0.01 rad for t >= 2.5 s", 0.01,
            m["recommended_disturbance"]["max_abs_error_after_2_5s"],
            le(m["recommended_disturbance"]["max_abs_error_after_2_5s"], 0.01), "recommended_disturbance"),
        row("payload Mgl 5 -> 7.5 at 10 s: back within 0.01 rad by 12 s", 12.0,
            m["recommended_payload"].get("recovered_at"), le(m["recommended_payload"].get("recovered_at"), 12.0),
            "recommended_payload"),
    ]
    for sid, what in (("recommended_params_heavy_soft", "plant 30 % off (heavy, soft)"),
                      ("recommended_params_light_stiff", "plant 30 % off (light, stiff)"),
                      ("recommended_500hz", "500 Hz"), ("recommended_2khz", "2 kHz")):
        v = m[sid]["max_abs_error_after_2_5s"]
        rows.append(row(f"{what}: within 0.01 rad for t >= 2.5 s", 0.01, v, le(v, 0.01), sid))
    return rows


def run_recommended(duration: float, log=print, config_path=None) -> dict | None:
    """The recommended_* scenarios and their targets; None if the shipped
    configuration is missing."""
    from ..config import SHIPPED
    path = Path(config_path) if config_path else SHIPPED / "recommended.toml"
    if not path.exists():
        log("no shipped recommended configuration: section skipped")
        return None
    base = Config.load(path).data
    base["simulation"]["duration"] = duration
    scen = recommended_scenarios(base)
    metrics, runs = {}, {}
    for i, (sid, (what, cfg, recover)) in enumerate(scen.items(), 1):
        t0 = time.perf_counter()
        c = Config(cfg)
        run = simulate(c)
        runs[sid] = run
        p = c.data["plant"]
        n = max(run["n_valid"], 1)
        z = x_to_z(run["x"][:n], p["I"], p["J"], p["K"], p["Mgl"])
        z_full = np.full_like(run["x"], np.nan)
        z_full[:n] = z
        m = practical_metrics(run, recover_from=recover)
        full = scenario_metrics(run, theta_true=theta_of(p), z_true=z_full)
        for key in ("theta_settling_time_10pct", "theta_error_final", "state_estimate_settling_time_5pct",
                    "settling_time_position_0.01"):
            m[key] = full.get(key)
        m["description"] = what
        metrics[sid] = m
        _progress(i, len(scen), sid, what, run, time.perf_counter() - t0, log)
    return {"scenarios": metrics, "targets": _recommended_targets(metrics), "config": base, "runs": runs}


def _progress(i, total, sid, what, run, seconds, log):
    d = float(run["diverged_at"])
    status = f"diverged at t = {d:.3f} s" if np.isfinite(d) else "ran to the end"
    log(f"[{i}/{total}] {sid}: {what}: {status} ({seconds * 1e3:.0f} ms)")


def run_reproduction(out_dir: Path, duration: float = 20.0, log=print) -> dict:
    out_dir.mkdir(parents=True, exist_ok=True)
    from . import figures
    start = time.perf_counter()
    plant = defaults()["plant"]
    theta = theta_of(plant)
    dt = defaults()["simulation"]["dt"]

    log("searching the corrected filter constant (largest tau that works) ...")
    dsc_tau, dsc_ladder = search_tau("dsc", duration)
    adsc_tau, adsc_ladder = search_tau("adsc", duration)
    log(f"  DSC: tau = {dsc_tau}, ADSC: tau = {adsc_tau}")

    scen = {
        "fig4_observer": ("open loop, u = sin t, known parameters", _cfg(duration, kind="open-loop")),
        "fig6_backstepping": ("backstepping, c = [10 9 6 4]", _cfg(duration, kind="backstepping")),
        "fig7_dsc_paper": ("DSC, printed tau = 0.2 s", _cfg(duration, kind="dsc")),
        "fig7_dsc_corrected": (f"DSC, tau = {dsc_tau} s", _cfg(duration, kind="dsc",
                                                                filter_time_constants=[dsc_tau or dt] * 3)),
        "fig8_adsc_paper": ("ADSC, printed gains, tau = 0.2 s", _cfg(duration, kind="adsc")),
        "fig8_adsc_corrected": (f"ADSC, tau = {adsc_tau} s", _cfg(duration, kind="adsc",
                                                                  filter_time_constants=[adsc_tau or dt] * 3)),
        "backstepping_param_error": ("backstepping, plant K and Mgl 30 % off the model",
                                     {**_cfg(duration, kind="backstepping"),
                                      "plant_change": [{"t": 0.0, "K": 0.7 * plant["K"],
                                                        "Mgl": 1.3 * plant["Mgl"]}]}),
    }
    runs, metrics = {}, {}
    for i, (sid, (what, cfg)) in enumerate(scen.items(), 1):
        t0 = time.perf_counter()
        run = simulate(Config(cfg))
        runs[sid] = run
        z_true = x_to_z(run["x"][: max(run["n_valid"], 1)], plant["I"], plant["J"], plant["K"], plant["Mgl"])
        z_full = np.full_like(run["x"], np.nan)
        z_full[: len(z_true)] = z_true
        metrics[sid] = scenario_metrics(run, theta_true=theta, z_true=z_full)
        metrics[sid]["description"] = what
        _progress(i, len(scen), sid, what, run, time.perf_counter() - t0, log)

    log("stability map (linearized closed loops) ...")
    stab = stability_map(dt)
    stab["dsc_critical_tau"] = stab["critical"]["dsc"]
    stab["adsc_critical_tau"] = stab["critical"]["adsc"]
    stab["dsc_diverged_at_printed"] = metrics["fig7_dsc_paper"]["diverged_at"]
    stab["adsc_diverged_at_printed"] = metrics["fig8_adsc_paper"]["diverged_at"]
    stab["ladder"] = {"dsc": dsc_ladder, "adsc": adsc_ladder}
    theorem = theorem_conditions(defaults()["controller"], plant)
    log("recommended configuration ...")
    recommended = run_recommended(duration, log)
    log("controllers under realistic sensing ...")
    from . import realistic
    sensing = realistic.run_section(duration, log)

    result = {
        "scenarios": metrics,
        "stability": stab,
        "corrected": {"dsc_tau": dsc_tau, "adsc_tau": adsc_tau, "ladder": list(TAU_LADDER),
                      "rule": "largest tau of the ladder whose run does not diverge and settles within 0.01 rad in the first half of the run"},
        "physics": {"steady_input_peak": steady_input_peak(plant), "theta_true": theta,
                    "observer_slowest_pole": _slowest(_a0(defaults()["controller"]["observer_gains"])),
                    "backstepping_slowest_mode": _slowest(_error_matrix(defaults()["controller"]["surface_gains"]))},
        "theorem_conditions": theorem,
        "definitions": DEFINITIONS,
        "verdict_tolerance": TOLERANCE,
    }
    if recommended is not None:
        result["recommended"] = {"targets": recommended["targets"], "config": recommended["config"]}
        metrics.update(recommended["scenarios"])
    result["duration_s"] = duration
    if sensing is not None:
        # ids <controller>_<scenario>; recommended_* entries of the same run gain the new metrics
        for sid, m in sensing["scenarios"].items():
            if sid in metrics:
                metrics[sid].update({k: v for k, v in m.items() if k != "description"})
            else:
                metrics[sid] = m
        result["realistic"] = {k: sensing[k] for k in ("controllers", "uncertainty", "tradeoff", "table", "notes",
                                                       "wall_time_s")}
        result["realistic"]["ids"] = sorted(sensing["scenarios"])
    result["claims"] = build_claims(result)

    log("figures ...")
    z4 = x_to_z(runs["fig4_observer"]["x"], plant["I"], plant["J"], plant["K"], plant["Mgl"])
    figures.observer_figures(runs["fig4_observer"], z4, out_dir / "fig4_observer.png", out_dir / "fig5_observer_error.png",
                             caption="K-filters k = [10 50 110 80] started at zero, true parameters, u = sin t held over "
                                     "each 1 ms sample. Fig. 4: dashed = the true canonical state z = T x; Fig. 5: dashed = zero.")
    figures.tracking_figure(runs["fig6_backstepping"], out_dir / "fig6_backstepping.png",
                            "Fig. 6: backstepping (inversion control), no uncertainty",
                            caption="Full state, known parameters, c = [10 9 6 4], analytic virtual-control "
                                    "derivatives. Dashed: the reference.")
    for sid, label in (("fig7_dsc_paper", "printed tau = 0.2 s"), ("fig7_dsc_corrected", f"corrected: tau = {dsc_tau} s")):
        cap = ("Full state, known parameters, c = [10 9 6 4]. " + (
            f"Printed gains: the loop diverges (t = {metrics[sid]['diverged_at']:.3g} s); shown up to the stop."
            if metrics[sid]["diverged_at"] is not None else
            f"Change from the paper: tau 0.2 -> {dsc_tau} s (largest of {list(TAU_LADDER)} that works)."))
        figures.tracking_figure(runs[sid], out_dir / f"{sid}.png", f"Fig. 7: dynamic surface control, {label}",
                                caption=cap, zoom=(5.0, 10.0))
    for sid, label in (("fig8_adsc_paper", "printed gains"), ("fig8_adsc_corrected", f"corrected: tau = {adsc_tau} s")):
        div = metrics[sid]["diverged_at"]
        cap = ("Only q1 measured, parameters unknown (theta_hat(0) = 0, eta = 0), k = [10 50 110 80], "
               "l = [10 9 6 4], Lambda = diag(950 60 830 0.3). " + (
                   f"Printed tau = 0.2 s: the loop diverges (t = {div:.3g} s); shown up to the stop." if div is not None
                   else f"Change from the paper: tau 0.2 -> {adsc_tau} s (largest of {list(TAU_LADDER)} that works)."))
        figures.tracking_figure(runs[sid], out_dir / f"{sid}.png", f"Fig. 8: ADSC with K-filters, {label}",
                                caption=cap, velocity=False)
        figures.theta_figure(runs[sid], theta, out_dir / f"{sid.replace('fig8', 'fig9')}.png",
                             f"Fig. 9: parameter estimates, {label}", caption=cap)
    figures.stability_figure(np.array(stab["tau"]), np.array(stab["dsc"]), np.array(stab["adsc"]),
                             stab["critical"], PRINTED_TAU, dt, out_dir / "stability_map.png",
                             caption="Printed gains (c = l = [10 9 6 4], k = [10 50 110 80]); the three filter "
                                     "constants equal. Positive: the origin is unstable.")

    if recommended is not None:
        rec = recommended["runs"]["recommended_nominal"]
        n_rec = int(rec["n_valid"])
        hf = u_hf_rms(rec["t"][:n_rec], rec["u"][:n_rec])
        band = (f"The dense band on u (HF RMS {hf:.2g} N m over 10-19.5 s) is the encoder noise passed to u by the "
                "three DSC filter derivatives (gain about theta_hat4 l1 / (tau2 tau3 tau4)); its slow part is the "
                "2.17 N m that tracking sin t needs. " if hf is not None else "")
        cap_theta = ("Recommended configuration: quantized noisy q1, torque limit 20 N m, theta_hat(0) 50 % off, "
                     "projection on 0.5x..2x theta; see docs/recommended.md.")
        cap = cap_theta + " " + band
        figures.tracking_figure(recommended["runs"]["recommended_nominal"], out_dir / "fig8_recommended.png",
                                "Recommended ADSC: tracking and input (y_d = sin t)", caption=cap, velocity=False)
        figures.theta_figure(recommended["runs"]["recommended_pe"], theta, out_dir / "fig9_recommended_pe.png",
                             "Recommended ADSC: estimates with y_d = sin t + 0.5 sin 2.3 t", caption=cap_theta)

    if sensing is not None:
        realistic.figures(sensing, out_dir)

    result["generated"] = {"flexjoint": __version__, "python": platform.python_version(),
                           "date": time.strftime("%Y-%m-%d %H:%M:%S"), "duration_s": duration,
                           "wall_time_s": round(time.perf_counter() - start, 2)}
    (out_dir / "metrics.json").write_text(json.dumps(_jsonable(result), indent=2))
    (out_dir / "report.md").write_text(render_report(result))
    log(f"wrote {out_dir / 'report.md'}, {out_dir / 'metrics.json'} and the figures "
        f"({result['generated']['wall_time_s']} s)")
    return result


def _jsonable(v):
    if isinstance(v, dict):
        return {k: _jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_jsonable(x) for x in v]
    if isinstance(v, (np.floating, float)):
        return None if not math.isfinite(float(v)) else float(v)
    if isinstance(v, np.integer):
        return int(v)
    return v


def _f(v, unit="", digits=3):
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_f(x, digits=digits) for x in v) + "]"
    if isinstance(v, (int, float)):
        s = f"{v:.{digits}g}"
        return f"{s} {unit}".strip()
    return str(v)


def claims_table(claims: list[dict]) -> str:
    lines = ["| claim | paper's figure | paper | measured | verdict | why |", "|---|---|---|---|---|---|"]
    for c in claims:
        lines.append(f"| {c['claim']} | {c['figure']} | {_f(c['paper'], c['unit'])} | {_f(c['measured'], c['unit'])} "
                     f"| **{c['verdict']}** | {c['why']} |")
    return "\n".join(lines)


SCENARIO_COLUMNS = ("max_abs_position_error", "max_abs_position_error_second_half", "max_abs_velocity_error", "settling_time_position_0.01", "max_abs_u",
                    "max_abs_u_5_10", "control_energy", "u_chatter_rms", "diverged_at")


def render_report(r: dict) -> str:
    s, stab, corr = r["scenarios"], r["stability"], r["corrected"]
    out = ["# Reproduction of the paper", "",
           f"Generated by `python -m flexjoint reproduce` (flexjoint {r['generated']['flexjoint']}, "
           f"{r['generated']['date']}, {r['generated']['duration_s']:g} s runs at dt = 1 ms, "
           f"wall-clock time of this whole run, every scenario and figure: {r['generated']['wall_time_s']} s). "
           "Every number below comes from this run.", "",
           "## Claims", "",
           f"Verdicts: `reproduced` when the measured value meets the paper's within {TOLERANCE:.0%} "
           "(at most / about / at least, as the claim reads), `not reproduced` otherwise or when the "
           "measurement does not exist (diverged, never settles), `not measurable` when the claim is too vague "
           "or structural.", "", claims_table(r["claims"]), "",
           "## Scenarios", "",
           "| scenario | " + " | ".join(SCENARIO_COLUMNS) + " |",
           "|---|" + "---|" * len(SCENARIO_COLUMNS)]
    sensing_ids = set(r.get("realistic", {}).get("ids", ()))
    for sid, m in s.items():
        if sid in sensing_ids:
            continue  # in the "controllers under realistic sensing" table
        out.append(f"| `{sid}` ({m['description']}) | " + " | ".join(_f(m.get(c)) for c in SCENARIO_COLUMNS) + " |")
    out += ["", "Observer (`fig4_observer`): settling (1 %) "
            f"{_f(s['fig4_observer'].get('observer_settling_time_1pct'), 's')}, max abs(z~i) "
            f"{_f(s['fig4_observer'].get('observer_max_abs_error'))}, after 1 s "
            f"{_f(s['fig4_observer'].get('observer_max_abs_error_after_1s'))}.", ""]
    for sid in ("fig8_adsc_paper", "fig8_adsc_corrected"):
        m = s[sid]
        out.append(f"ADSC `{sid}`: theta_error_final {_f(m.get('theta_error_final'))}, theta within 10 % from "
                   f"{_f(m.get('theta_settling_time_10pct'), 's')}, state estimate within 5 % from "
                   f"{_f(m.get('state_estimate_settling_time_5pct'), 's')} (true theta = "
                   f"{_f(r['physics']['theta_true'])}).")
    out += ["", f"Physical need: following y_d = sin t exactly takes a peak torque of "
            f"{_f(r['physics']['steady_input_peak'], 'N m')} (inverse dynamics of eq. 1).", "",
            "### Metric definitions", ""]
    out += [f"- `{k}`: {v}" for k, v in r["definitions"].items()]
    out += ["", "## Corrected gains", "",
            f"Rule: {corr['rule']}; only the filter constant (all three equal) is changed, since the stability map "
            "shows the printed tau = 0.2 s outside the stable range. Ladder searched: "
            f"{_f(corr['ladder'])} s.", "",
            "| tau [s] | DSC works | DSC diverged at [s] | DSC settling [s] | ADSC works | ADSC diverged at [s] | "
            "ADSC settling [s] | ADSC max abs(u) [N m] |", "|---|---|---|---|---|---|---|---|"]
    for d, a in zip(stab["ladder"]["dsc"], stab["ladder"]["adsc"]):
        out.append(f"| {d['tau']:g} | {_f(d['works'])} | {_f(d['diverged_at'])} | {_f(d['settling_time'])} | "
                   f"{_f(a['works'])} | {_f(a['diverged_at'])} | {_f(a['settling_time'])} | {_f(a['max_abs_u'])} |")
    out += ["", f"Chosen: DSC tau = {_f(corr['dsc_tau'], 's')}, ADSC tau = {_f(corr['adsc_tau'], 's')}.", "",
            "## Stability map", "",
            "Largest real part of the eigenvalues of the continuous closed loop linearized about the origin "
            "(y_d = 0; ADSC with theta_hat frozen at the true theta), the three filter constants equal, "
            "from dt to 0.3 s (![stability map](stability_map.png)).", "",
            f"- DSC: critical tau = {_f(stab['dsc_critical_tau'], 's', 4)}; at the printed tau = 0.2 s, max Re = "
            f"{_f(stab['dsc_at_printed_tau'], '1/s')}; the full nonlinear run diverges at "
            f"{_f(stab['dsc_diverged_at_printed'], 's')}.",
            f"- ADSC: critical tau = {_f(stab['adsc_critical_tau'], 's', 4)}; at the printed tau, max Re = "
            f"{_f(stab['adsc_at_printed_tau'], '1/s')}; the full nonlinear adaptive run diverges at "
            f"{_f(stab['adsc_diverged_at_printed'], 's')}. With adaptation on, the nonlinear run already diverges "
            "for taus the frozen-theta linearization calls stable (see the ladder above): the linearization is "
            "a necessary condition, not a sufficient one.", "",
            "### The paper's theorem conditions at the printed gains", "",
            "| condition | value | required (kappa -> 0) | holds | note |", "|---|---|---|---|---|"]
    for c in r["theorem_conditions"]:
        holds = {True: "yes", False: "**no**", None: "unknown"}[c["holds"]]
        out.append(f"| {c['condition']} | {_f(c['value'])} | {_f(c['required'])} | {holds} | {c['note']} |")
    if "recommended" in r:
        out += ["", "## Recommended configuration", "",
                "`flexjoint simulate --config recommended` (python/flexjoint/configs/recommended.toml; the reasoning "
                "for each gain is in docs/recommended.md). Paper plant, x(0) = [0.5, 0, 0, 0], controller at 1 kHz "
                "reading only the quantized (65536 counts/rev) noisy (std 1e-4 rad) q1, torque limit 20 N m, "
                "theta_hat(0) 50 % off theta, bounds 0.5x..2x of theta.", "",
                "| target | measured | met | scenario |", "|---|---|---|---|"]
        for t in r["recommended"]["targets"]:
            met = {True: "yes", False: "**no**", None: "reported"}[t["met"]]
            out.append(f"| {t['target']} | {_f(t['measured'], digits=4)} | {met} | `{t['scenario']}` |")
        cols = ("max_abs_error_after_2_5s", "rms_error_10_20", "max_abs_u", "steady_input_peak_10_20", "u_chatter_rms",
                "saturated_fraction", "last_saturated_at", "projection_active_fraction", "theta_settling_time_10pct",
                "state_estimate_settling_time_5pct", "recovered_at", "diverged_at")
        out += ["", "| scenario | " + " | ".join(cols) + " |", "|---|" + "---|" * len(cols)]
        for sid, m in s.items():
            if sid.startswith("recommended_") and "max_abs_error_after_2_5s" in m:
                out.append(f"| `{sid}` ({m['description']}) | " + " | ".join(_f(m.get(c)) for c in cols) + " |")
        out += ["", "![recommended](fig8_recommended.png)", "", "![recommended, PE](fig9_recommended_pe.png)"]
    if "realistic" in r:
        from . import realistic
        out += realistic.render(r["realistic"])
    out += ["", "## Figures", ""]
    for name, caption in (("fig4_observer", "Fig. 4: observer states"), ("fig5_observer_error", "Fig. 5: observer errors"),
                          ("fig6_backstepping", "Fig. 6: backstepping"), ("fig7_dsc_paper", "Fig. 7: DSC, printed tau"),
                          ("fig7_dsc_corrected", "Fig. 7: DSC, corrected tau"),
                          ("fig8_adsc_paper", "Fig. 8: ADSC, printed gains"),
                          ("fig8_adsc_corrected", "Fig. 8: ADSC, corrected tau"),
                          ("fig9_adsc_paper", "Fig. 9: estimates, printed gains"),
                          ("fig9_adsc_corrected", "Fig. 9: estimates, corrected tau"),
                          ("stability_map", "Stability map")):
        out.append(f"- {caption}: ![{caption}]({name}.png)")
    return "\n".join(out) + "\n"


README_BEGIN, README_END = "<!-- reproduction:begin -->", "<!-- reproduction:end -->"


def update_readme(readme: Path, result: dict, out_dir: Path, figures_dir: Path) -> None:
    """Put the claims table of this run and two figures into the README."""
    figures_dir.mkdir(parents=True, exist_ok=True)
    for name in ("fig8_adsc_corrected", "stability_map"):
        shutil.copyfile(out_dir / f"{name}.png", figures_dir / f"{name}.png")
    for name in ("realistic_tradeoff", "realistic_corners"):  # shown by the README's lqg section
        if (out_dir / f"{name}.png").exists():
            shutil.copyfile(out_dir / f"{name}.png", figures_dir / f"{name}.png")
    rel = figures_dir.relative_to(readme.parent)
    block = "\n".join([README_BEGIN, "",
                       f"Last run: {result['generated']['date']} (wall-clock time of that whole `flexjoint reproduce` "
                       f"run, every scenario and figure: {result['generated']['wall_time_s']} s; your run's "
                       "report.md gives its own). "
                       f"Corrected filter constants: DSC tau = {result['corrected']['dsc_tau']} s, ADSC tau = "
                       f"{result['corrected']['adsc_tau']} s; critical tau (linearized): DSC "
                       f"{_f(result['stability']['dsc_critical_tau'], 's')}, ADSC "
                       f"{_f(result['stability']['adsc_critical_tau'], 's')}.", "",
                       claims_table(result["claims"]), "",
                       f"![ADSC, corrected tau]({rel}/fig8_adsc_corrected.png)", "",
                       f"![stability map]({rel}/stability_map.png)", "", README_END])
    text = readme.read_text()
    if README_BEGIN in text and README_END in text:
        a, b = text.index(README_BEGIN), text.index(README_END) + len(README_END)
        text = text[:a] + block + text[b:]
    else:
        text = text.rstrip() + "\n\n" + block + "\n"
    readme.write_text(text)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="flexjoint reproduce", description="reproduce the paper: figures + report")
    p.add_argument("--out", default="reproduction", help="output directory (default reproduction/)")
    p.add_argument("--duration", type=float, default=20.0, help="run length [s] (default 20, as the paper)")
    p.add_argument("--readme", help="also update this README's reproduction section (and docs/figures)")
    args = p.parse_args(argv)
    if not (math.isfinite(args.duration) and args.duration > 0):
        from ..config import ConfigError
        raise ConfigError(f"--duration must be a finite number of seconds > 0 (got {args.duration:g})")
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        from ..cli import CliError
        raise CliError(f"--out {str(out)!r} exists and is not a directory")
    if not (out.parent if str(out.parent) else Path(".")).is_dir():
        from ..cli import CliError
        raise CliError(f"--out {str(out)!r}: directory {str(out.parent)!r} does not exist")
    from .._io import staged_directory
    # written into a staging folder beside --out and moved in at the end: an interrupt or an error
    # leaves --out as it was (no half-written reproduction)
    with staged_directory(out) as stage:
        result = run_reproduction(stage, duration=args.duration,
                                  log=lambda s: print(s.replace(str(stage), str(out)), flush=True))
    if args.readme:
        readme = Path(args.readme)
        update_readme(readme, result, out, readme.parent / "docs" / "figures")
        print(f"updated {readme}")
    n = {v: sum(c["verdict"] == v for c in result["claims"]) for v in ("reproduced", "not reproduced", "not measurable")}
    print(f"claims: {n['reproduced']} reproduced, {n['not reproduced']} not reproduced, "
          f"{n['not measurable']} not measurable")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
