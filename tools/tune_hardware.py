"""Measure (and tune) the shipped hardware configuration: the adaptive
output-feedback controller (kind aof) on the issue-9 target list.

Not part of the test suite. Every figure comes from runs of the C++ core
through `flexjoint.simulate` (a few ms per 20 s run).

Scenario (issue 4/9): plant I = J = 1, K = 40, Mgl = 5, x(0) = [0.5, 0, 0, 0],
y_ref = sin t, dt = 1 ms, the controller reads only the quantized (65536
counts/rev) noisy (1e-4 rad) q1, |u| <= 20 N m, theta_hat(0) 50 % off theta
(0.5x and 1.5x; the controller starts from its projection onto the box),
controller.parameter_ranges +-35 % of nominal, 20 s.

Usage (from the repository root):

  export PYTHONPATH=python FLEXJOINT_LIBRARY=$PWD/build/dev/libflexjoint.so
  python -m tools.tune_hardware evaluate [CONFIG] [--json OUT] [--random N]
      # the target table of docs/hardware.md (default CONFIG: the shipped hardware.toml)
  python -m tools.tune_hardware sweep [CONFIG]   # bandwidth sweeps (gain reasoning)
  python -m tools.tune_hardware robustness [CONFIG]   # 40 noise-seed runs; 7 x 100 class runs (every
      # target; seeds 11-13 chose the shipped gains, 21-24 are held out); slower and larger disturbances

Targets (issue 9): see TARGETS below; "class" rows are the randomized scenario
class: references sum of 1-3 sines, amplitudes summing to <= 1.5 rad,
frequencies 0.2-3 rad/s, random phases; random noise seed; theta_hat(0) 0.5x
or 1.5x; random interior plant within +-30 %.
"""
from __future__ import annotations

import argparse
import copy
import itertools
import json
import math
import sys

import numpy as np

from flexjoint.api import simulate
from flexjoint.config import load_toml
from flexjoint.report.metrics import max_abs_error_after, rms_error_window, u_hf_rms
from flexjoint.report.reproduce import inverse_dynamics_peak

NOMINAL = dict(I=1.0, J=1.0, K=40.0, Mgl=5.0)
U_PHYSICAL = 2.17  # N m: steady peak of the inverse dynamics of sin t (issue 9)


def theta_of(p: dict) -> np.ndarray:
    return np.array([p["I"] + p["J"], p["Mgl"] * p["J"] / p["K"], p["Mgl"], p["I"] * p["J"] / p["K"]])


def base_config(path="hardware") -> dict:
    return load_toml(path)


def with_(cfg: dict, **sections) -> dict:
    """Deep copy of cfg with section keys replaced, e.g. with_(cfg, plant={"K": 30})."""
    out = copy.deepcopy(cfg)
    for sec, vals in sections.items():
        if sec == "plant_change":
            out["plant_change"] = vals
            continue
        out.setdefault(sec, {})
        for k, v in vals.items():
            if isinstance(v, dict) and isinstance(out[sec].get(k), dict):
                out[sec][k].update(v)
            else:
                out[sec][k] = v
    return out


def theta0_scaled(scale: float) -> list:
    return list(theta_of(NOMINAL) * scale)


def run_metrics(cfg: dict, t_track=2.5, t_sat=None, recover_from=None) -> dict:
    r = simulate(cfg)
    t, e, u = r.t, r.x[:, 0] - r.y_ref, r.u
    diverged = not math.isnan(r.diverged_at)
    out = {"diverged": diverged}
    if diverged:
        out.update(max_e=math.inf, rms=math.inf, u_hf=math.inf, u_peak=math.inf, sat_after=10**9)
        return out
    out["max_e"] = max_abs_error_after(t, e, t_track)
    out["rms"] = rms_error_window(t, e, 10.0, 20.0) if t[-1] >= 20.0 - 1e-9 else None
    out["u_hf"] = u_hf_rms(t, u) if t[-1] >= 19.5 else None
    out["u_peak"] = float(np.max(np.abs(u[t >= 10.0]))) if t[-1] > 10 else None
    ts = 3.0 if t_sat is None else t_sat
    out["sat_after"] = int(np.sum((r.flags & 1)[t >= ts] != 0))
    if recover_from is not None:
        out["max_e_recover"] = max_abs_error_after(t, e, recover_from)
    out["theta_hat"] = r.theta_hat
    out["t"] = t
    return out


def scenarios(cfg: dict, scale: float) -> dict:
    """The issue's named scenarios for theta_hat(0) = scale x theta."""
    c0 = with_(cfg, controller={"theta0": theta0_scaled(scale)})
    return {
        "nominal": (c0, {}),
        "disturbance": (with_(c0, disturbance={"kind": "sine", "amplitude": 0.5, "frequency": 3.0}), {}),
        "payload": (with_(c0, plant_change=[{"t": 10.0, "Mgl": 7.5}]), {"recover_from": 12.0}),
        "pe": (with_(c0, reference={"amplitudes": [1.0, 0.5], "frequencies": [1.0, 2.3], "phases": [0.0, 0.0]}), {}),
        "dt_500Hz": (with_(c0, simulation={"dt": 0.002}), {}),
        "dt_2kHz": (with_(c0, simulation={"dt": 0.0005}), {}),
    }


def corners():
    for signs in itertools.product((-1, 1), repeat=4):
        yield {k: NOMINAL[k] * (1 + 0.3 * s) for k, s in zip(("I", "J", "K", "Mgl"), signs)}


def interior(n: int, seed: int = 2026):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        f = rng.uniform(-0.3, 0.3, 4)
        yield {k: NOMINAL[k] * (1 + fk) for k, fk in zip(("I", "J", "K", "Mgl"), f)}


def plant_run(cfg: dict, p: dict) -> dict:
    c = with_(cfg, plant=dict(p), controller={"theta0": theta0_scaled(1.0)})
    return run_metrics(c, t_track=5.0, t_sat=3.0)


def physical_peak(p: dict, ref: dict, t0: float = 10.0, t1: float = 20.0, n: int = 20001) -> float:
    """Peak over [t0, t1] of the torque tracking the reference needs on plant p (the inverse dynamics
    of eq. 1, reproduce.inverse_dynamics_peak)."""
    return inverse_dynamics_peak(p, ref["amplitudes"], ref["frequencies"], ref["phases"], np.linspace(t0, t1, n))


def class_run(c: dict, meta: dict) -> dict:
    """One class run with every target's figure (u peak against the run's own physical peak)."""
    res = run_metrics(c)
    return dict(meta, diverged=res["diverged"], max_e=res["max_e"], rms=res["rms"], u_hf=res["u_hf"],
                sat_after=res["sat_after"], u_peak=res["u_peak"], u_physical=physical_peak(meta["p"], c["reference"]))


def class_counts(cls: list) -> dict:
    """Per target, how many class runs miss it, and the worst figure. The u peak row is judged on
    every run and, apart, on the runs whose physical peak is >= 1 N m: 10 % of a 0.1 N m peak is
    below the torque band that the encoder noise leaves on u at any usable bandwidth."""
    ok = [r for r in cls if not r["diverged"]]
    ratio = [abs(r["u_peak"] / r["u_physical"] - 1) for r in ok]
    big = [q for r, q in zip(ok, ratio) if r["u_physical"] >= 1.0]
    return dict(n=len(cls), diverged=len(cls) - len(ok),
                max_e=sum(r["max_e"] > 0.01 for r in ok), worst_max_e=max((r["max_e"] for r in ok), default=math.inf),
                rms=sum(r["rms"] > 2e-4 for r in ok), worst_rms=max((r["rms"] for r in ok), default=math.inf),
                u_hf=sum(r["u_hf"] > 0.1 for r in ok), worst_u_hf=max((r["u_hf"] for r in ok), default=math.inf),
                u_peak=sum(q > 0.1 for q in ratio), worst_u_peak=max(ratio, default=math.inf),
                n_big=len(big), u_peak_big=sum(q > 0.1 for q in big), worst_u_peak_big=max(big, default=0.0),
                worst_u_excess=max((r["u_peak"] - r["u_physical"] for r in ok), default=math.inf))


def class_lines(k: dict, label: str) -> list:
    """Markdown rows (target, measured, limit, ok) of class_counts."""
    n = k["n"]
    return [
        (f"{label}: diverged / max abs(e) after 2.5 s > 0.01", f"{k['diverged']} / {k['max_e']} of {n} "
         f"(worst {_fmt(k['worst_max_e'])} rad)", "0 / 0", k["diverged"] == 0 and k["max_e"] == 0),
        (f"{label}: RMS e over 10-20 s > 2e-4 rad", f"{k['rms']} of {n} (worst {_fmt(k['worst_rms'])} rad)", "0",
         k["rms"] == 0),
        (f"{label}: u HF RMS > 0.1 N m", f"{k['u_hf']} of {n} (worst {_fmt(k['worst_u_hf'])} N m)", "0",
         k["u_hf"] == 0),
        (f"{label}: steady u peak outside +-10 % of the run's physical peak", f"{k['u_peak']} of {n} "
         f"(worst {_fmt(100 * k['worst_u_peak'])} %; worst excess {_fmt(k['worst_u_excess'])} N m)", "0",
         k["u_peak"] == 0),
        (f"{label}, physical peak >= 1 N m: steady u peak outside +-10 %", f"{k['u_peak_big']} of {k['n_big']} "
         f"(worst {_fmt(100 * k['worst_u_peak_big'])} %)", "0", k["u_peak_big"] == 0),
    ]


def random_class(cfg: dict, n: int, seed: int = 7):
    """The randomized scenario class (see module doc)."""
    rng = np.random.default_rng(seed)
    for i in range(n):
        m = int(rng.integers(1, 4))
        amps = rng.dirichlet(np.ones(m)) * rng.uniform(0.3, 1.5)
        freqs = rng.uniform(0.2, 3.0, m)
        phases = rng.uniform(0, 2 * math.pi, m)
        f = rng.uniform(-0.3, 0.3, 4)
        p = {k: NOMINAL[k] * (1 + fk) for k, fk in zip(("I", "J", "K", "Mgl"), f)}
        scale = float(rng.choice([0.5, 1.5]))
        c = with_(cfg, plant=dict(p, noise_seed=int(rng.integers(1, 2**31))),
                  reference={"amplitudes": amps.tolist(), "frequencies": freqs.tolist(), "phases": phases.tolist()},
                  controller={"theta0": list(theta_of(p) * scale)})
        yield c, dict(p=p, amps=amps.tolist(), freqs=freqs.tolist(), scale=scale)


def theta_error_at(res: dict, theta_true: np.ndarray, t_from: float = 10.0) -> np.ndarray:
    """max over t >= t_from of abs(theta_hat_i / theta_i - 1)."""
    th = res["theta_hat"][res["t"] >= t_from]
    return np.max(np.abs(th / theta_true - 1.0), axis=0)


def identifiable_error(res: dict, theta_true: np.ndarray, t_from: float = 10.0) -> dict:
    """Errors of the combinations the data determine (see docs/hardware.md)."""
    th = res["theta_hat"][res["t"] >= t_from]
    comb = {"theta1+theta2": (th[:, 0] + th[:, 1], theta_true[0] + theta_true[1]),
            "theta3": (th[:, 2], theta_true[2]),
            "theta4": (th[:, 3], theta_true[3])}
    return {k: float(np.max(np.abs(v / tv - 1.0))) for k, (v, tv) in comb.items()}


def evaluate(cfg: dict, n_random: int = 100, n_class: int = 30) -> dict:
    rows = {}
    th_nom = theta_of(NOMINAL)
    for scale in (0.5, 1.5):
        for name, (c, kw) in scenarios(cfg, scale).items():
            res = run_metrics(c, **kw)
            row = {k: v for k, v in res.items() if k not in ("theta_hat", "t")}
            if name == "pe" and not res["diverged"]:
                row["theta_err_after_10s"] = theta_error_at(res, th_nom).tolist()
                row["identifiable_err_after_10s"] = identifiable_error(res, th_nom)
            if name == "payload" and not res["diverged"]:
                row["theta_err_after_10s"] = theta_error_at(res, theta_of(dict(NOMINAL, Mgl=7.5)), 15.0).tolist()
            rows[f"{name}_{scale}x"] = row
    seeds = []
    for seed in range(2, 7):
        c = with_(cfg, plant={"noise_seed": seed}, controller={"theta0": theta0_scaled(0.5)})
        res = run_metrics(c)
        seeds.append({k: res[k] for k in ("max_e", "rms", "u_hf")})
    rows["seeds_2_6"] = seeds

    def plant_summary(ps):
        out = []
        for p in ps:
            res = plant_run(cfg, p)
            out.append({"p": p, "diverged": res["diverged"], "max_e": res["max_e"], "sat_after": res["sat_after"],
                        "rms": res["rms"], "u_hf": res["u_hf"]})
        return out

    rows["corners"] = plant_summary(list(corners()))
    rows["interior"] = plant_summary(list(interior(n_random)))
    rows["class"] = [class_run(c, meta) for c, meta in random_class(cfg, n_class)]
    return rows


def _fmt(v):
    if v is None:
        return "-"
    if isinstance(v, bool):
        return str(v)
    if isinstance(v, (int,)):
        return str(v)
    if isinstance(v, float):
        return "inf" if math.isinf(v) else f"{v:.3g}"
    return str(v)


def table(rows: dict) -> str:
    """Markdown target table (docs/hardware.md)."""
    lines = []

    def add(target, value, limit, ok):
        lines.append(f"| {target} | {value} | {limit} | {'**met**' if ok else '**not met**'} |")

    lines.append("| target | measured | limit | verdict |")
    lines.append("|---|---|---|---|")
    for s in ("0.5x", "1.5x"):
        r = rows[f"nominal_{s}"]
        add(f"nominal, theta_hat(0) {s}: max abs(e), t >= 2.5 s", _fmt(r["max_e"]) + " rad", "0.01 rad",
            r["max_e"] <= 0.01)
        add(f"nominal {s}: RMS e over 10-20 s", _fmt(r["rms"]) + " rad", "2e-4 rad", r["rms"] <= 2e-4)
        add(f"nominal {s}: u HF RMS (10-19.5 s)", _fmt(r["u_hf"]) + " N m", "0.1 N m", r["u_hf"] <= 0.1)
        add(f"nominal {s}: steady u peak (10-20 s)", _fmt(r["u_peak"]) + " N m", f"{U_PHYSICAL} +-10 %",
            abs(r["u_peak"] / U_PHYSICAL - 1) <= 0.1)
        r = rows[f"disturbance_{s}"]
        add(f"disturbance 0.5 sin 3t {s}: max abs(e), t >= 2.5 s", _fmt(r["max_e"]) + " rad", "0.01 rad",
            r["max_e"] <= 0.01)
        r = rows[f"payload_{s}"]
        v = r.get("max_e_recover", math.inf)
        add(f"payload Mgl 5 -> 7.5 at 10 s {s}: max abs(e), t >= 12 s", _fmt(v) + " rad", "0.01 rad", v <= 0.01)
        for name in ("dt_500Hz", "dt_2kHz"):
            r = rows[f"{name}_{s}"]
            add(f"{name.replace('dt_', '')} {s}: max abs(e), t >= 2.5 s", _fmt(r["max_e"]) + " rad", "0.01 rad",
                r["max_e"] <= 0.01)
        r = rows[f"pe_{s}"]
        if "theta_err_after_10s" in r:
            te = r["theta_err_after_10s"]
            add(f"PE sin t + 0.5 sin 2.3t {s}: max abs(theta_hat_i/theta_i - 1), t >= 10 s",
                "[" + ", ".join(_fmt(x) for x in te) + "]", "0.1 each", max(te) <= 0.1)
            ie = r["identifiable_err_after_10s"]
            add(f"PE {s}: identifiable combinations (theta1 + theta2, theta3, theta4), t >= 10 s",
                "[" + ", ".join(_fmt(x) for x in ie.values()) + "]", "0.1 each", max(ie.values()) <= 0.1)
            add(f"PE {s}: max abs(e), t >= 2.5 s", _fmt(r["max_e"]) + " rad", "0.01 rad", r["max_e"] <= 0.01)
        else:
            add(f"PE {s}", "diverged", "-", False)
    sd = rows["seeds_2_6"]
    add("noise seeds 2-6 (0.5x): worst max abs(e) / RMS / u HF",
        f"{_fmt(max(x['max_e'] for x in sd))} rad / {_fmt(max(x['rms'] for x in sd))} rad / "
        f"{_fmt(max(x['u_hf'] for x in sd))} N m", "0.01 / 2e-4 / 0.1",
        max(x["max_e"] for x in sd) <= 0.01 and max(x["rms"] for x in sd) <= 2e-4
        and max(x["u_hf"] for x in sd) <= 0.1)
    for name in ("corners", "interior"):
        rs = rows[name]
        ndiv = sum(r["diverged"] for r in rs)
        nbad = sum((not r["diverged"]) and r["max_e"] > 0.01 for r in rs)
        nsat = sum((not r["diverged"]) and r["sat_after"] > 0 for r in rs)
        worst = max(r["max_e"] for r in rs)
        add(f"{len(rs)} {'corners' if name == 'corners' else 'random interior points'} of +-30 %: "
            "diverged / max abs(e) after 5 s > 0.01 / saturated after 3 s",
            f"{ndiv} / {nbad} / {nsat} (worst max abs(e) {_fmt(worst)} rad)", "0 / 0 / 0",
            ndiv == 0 and nbad == 0 and nsat == 0)
    for row in class_lines(class_counts(rows["class"]), f"randomized class ({len(rows['class'])} runs)"):
        add(*row)
    return "\n".join(lines)


def sweep(cfg: dict) -> str:
    """RMS e and u HF of the nominal 0.5x run as each bandwidth is scaled."""
    lines = ["| knob | value | max abs(e) [rad] | RMS e [rad] | u HF [N m] | corners ok |", "|---|---|---|---|---|---|"]
    for key in ("bandwidth", "observer_bandwidth", "identified_bandwidth", "identified_observer_bandwidth",
                "regressor_bandwidth", "forgetting_time", "dead_zone"):
        v0 = cfg["controller"]["aof"][key]
        for f in (0.5, 0.75, 1.0, 1.5, 2.0):
            c = with_(cfg, controller={"aof": {key: v0 * f}, "theta0": theta0_scaled(0.5)})
            try:
                r = run_metrics(c)
            except Exception as exc:  # invalid (e.g. above Nyquist)
                lines.append(f"| {key} | {v0 * f:.4g} | {exc} | | | |")
                continue
            ok = 0
            for p in corners():
                rr = plant_run(with_(cfg, controller={"aof": {key: v0 * f}}), p)
                ok += (not rr["diverged"]) and rr["max_e"] <= 0.01 and rr["sat_after"] == 0
            lines.append(f"| {key} | {v0 * f:.4g} | {_fmt(r['max_e'])} | {_fmt(r['rms'])} | {_fmt(r['u_hf'])} | "
                         f"{ok}/16 |")
    return "\n".join(lines)


TUNING_CLASS_SEEDS = (11, 12, 13)  # the class seeds the shipped gains were chosen on
HOLDOUT_CLASS_SEEDS = (21, 22, 23, 24)  # never used for a choice: they check that the choice generalizes


def disturbed_run(cfg: dict, amplitude: float, frequency: float, scale: float) -> dict:
    """run_metrics of cfg under d = amplitude sin(frequency t) [N m], theta_hat(0) = scale x theta."""
    return run_metrics(with_(cfg, controller={"theta0": theta0_scaled(scale)},
                             disturbance={"kind": "sine", "amplitude": amplitude, "frequency": frequency}))


def slow_disturbances(cfg: dict, frequencies=(0.5, 1.0, 3.0), amplitude: float = 0.5) -> list:
    """Beyond the target table: disturbance amplitude sin(w t) at each w, theta_hat(0) 0.5x / 1.5x;
    per w the worst max abs(e) after 2.5 s and u HF over the two runs."""
    out = []
    for w in frequencies:
        rs = [disturbed_run(cfg, amplitude, w, s) for s in (0.5, 1.5)]
        out.append(dict(frequency=w, max_e=max(r["max_e"] for r in rs), u_hf=max(r["u_hf"] for r in rs)))
    return out


def large_disturbances(cfg: dict, amplitudes=(1.0, 1.5), frequencies=(3.5, 4.0, 4.5, 5.0, 5.5, 6.0, 7.0)) -> dict:
    """Beyond the target table: disturbances of 2-3x the issue's amplitude between its frequency and the
    loop's, theta_hat(0) 0.5x / 1.5x; per amplitude the runs that saturate after 3 s (limit cycles or a
    lost link) and the worst max abs(e) after 2.5 s."""
    out = {}
    for a in amplitudes:
        rs = [(w, s, disturbed_run(cfg, a, w, s)) for w in frequencies for s in (0.5, 1.5)]
        out[a] = dict(n=len(rs), saturating=[(w, s, r["max_e"]) for w, s, r in rs if r["diverged"] or r["sat_after"] > 0],
                      worst=max(r["max_e"] for _, _, r in rs))
    return out


def robustness(cfg: dict, class_seeds=TUNING_CLASS_SEEDS + HOLDOUT_CLASS_SEEDS, n_class: int = 100) -> str:
    """Beyond the target table: noise seeds 7-26 at both signs of theta_hat(0) (40 nominal runs),
    n_class further randomized class runs per seed (class_seeds: the tuning seeds and the held-out
    ones), the class totals over each group, disturbances 0.5 sin(w t) at slower w than the target
    row's, and disturbances of 1.0 and 1.5 N m at 3.5-7 rad/s."""
    res = []
    for seed in range(7, 27):
        for s in (0.5, 1.5):
            c = with_(cfg, plant={"noise_seed": seed}, controller={"theta0": theta0_scaled(s)})
            r = run_metrics(c)
            res.append((r["max_e"], r["rms"], r["u_hf"], r["u_peak"]))
    a = np.array(res)
    lines = [f"noise seeds 7-26 x theta_hat(0) 0.5x / 1.5x (40 runs): worst max abs(e) after 2.5 s {_fmt(a[:, 0].max())} rad; "
             f"RMS median {_fmt(float(np.median(a[:, 1])))}, worst {_fmt(a[:, 1].max())} rad "
             f"({int((a[:, 1] > 2e-4).sum())} above 2e-4); u HF worst {_fmt(a[:, 2].max())} N m; "
             f"u peak median {_fmt(float(np.median(a[:, 3])))}, worst {_fmt(a[:, 3].max())} N m "
             f"({int((np.abs(a[:, 3] / U_PHYSICAL - 1) > 0.1).sum())} outside 2.17 +-10 %)"]
    groups = {}
    for seed in class_seeds:
        cls = [class_run(c, meta) for c, meta in random_class(cfg, n_class, seed)]
        groups.setdefault("held out" if seed in HOLDOUT_CLASS_SEEDS else "tuning", []).extend(cls)
        lines.append(f"class seed {seed}{' (held out)' if seed in HOLDOUT_CLASS_SEEDS else ''}:")
        lines += [f"  {target}: {value} -> {'met' if ok else 'NOT MET'}"
                  for target, value, _, ok in class_lines(class_counts(cls), f"{n_class} runs")]
        for i, r in enumerate(cls):
            if r["diverged"] or r["max_e"] > 0.01 or r["rms"] > 2e-4 or r["u_hf"] > 0.1:
                p = r["p"]
                lines.append(f"  #{i}: max abs(e) {_fmt(r['max_e'])} rad, RMS {_fmt(r['rms'])} rad, u HF "
                             f"{_fmt(r['u_hf'])} N m (I {p['I']:.2f}, J {p['J']:.2f}, K {p['K']:.1f}, "
                             f"Mgl {p['Mgl']:.2f}, {r['scale']}x, amplitudes {[round(a, 2) for a in r['amps']]}, "
                             f"frequencies {[round(w, 2) for w in r['freqs']]})")
    for name, cls in groups.items():
        lines.append(f"class total, {name} seeds:")
        lines += [f"  {target}: {value} -> {'met' if ok else 'NOT MET'}"
                  for target, value, _, ok in class_lines(class_counts(cls), f"{len(cls)} runs")]
    for d in slow_disturbances(cfg):
        lines.append(f"disturbance 0.5 sin({d['frequency']:g} t), theta_hat(0) 0.5x / 1.5x: worst max abs(e) after "
                     f"2.5 s {_fmt(d['max_e'])} rad ({'within' if d['max_e'] <= 0.01 else 'ABOVE'} 0.01), "
                     f"u HF {_fmt(d['u_hf'])} N m")
    for a, d in large_disturbances(cfg).items():
        lines.append(f"disturbance {a:g} sin(w t), w = 3.5-7 rad/s, theta_hat(0) 0.5x / 1.5x: {len(d['saturating'])} of "
                     f"{d['n']} runs saturate after 3 s"
                     + "".join(f"; {w:g} rad/s {s}x: {_fmt(e)} rad" for w, s, e in d["saturating"])
                     + f" (worst max abs(e) after 2.5 s {_fmt(d['worst'])} rad)")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m tools.tune_hardware")
    sub = ap.add_subparsers(dest="cmd", required=True)
    e = sub.add_parser("evaluate")
    e.add_argument("config", nargs="?", default="hardware")
    e.add_argument("--json")
    e.add_argument("--random", type=int, default=100)
    e.add_argument("--class-runs", type=int, default=30)
    s = sub.add_parser("sweep")
    s.add_argument("config", nargs="?", default="hardware")
    r = sub.add_parser("robustness")
    r.add_argument("config", nargs="?", default="hardware")
    a = ap.parse_args(argv)
    cfg = base_config(a.config)
    if a.cmd == "evaluate":
        rows = evaluate(cfg, a.random, a.class_runs)
        print(table(rows))
        if a.json:
            with open(a.json, "w") as fh:
                json.dump(rows, fh, indent=1, default=float)
    elif a.cmd == "robustness":
        print(robustness(cfg))
    else:
        print(sweep(cfg))
    return 0


if __name__ == "__main__":
    sys.exit(main())
