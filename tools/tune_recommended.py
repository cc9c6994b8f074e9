"""Search for, and measure, the recommended ADSC configuration of issue 4.

Not part of the test suite. Everything it reports comes from runs of the C++
core through `flexjoint.simulate` (5-10 ms per 20 s run).

Scenario (fixed, see SCENARIO below): paper plant I = J = 1, K = 40, Mgl = 5,
x(0) = [0.5, 0, 0, 0], y_ref = sin t, dt = 1 ms, the controller reads only the
quantized (65536 counts/rev) noisy (1e-4 rad) q1, torque limit 20 N m,
theta_hat(0) 50 % off theta = [2, 0.125, 5, 0.025] in every component (1.5x
or 0.5x), theta bounds 0.5x..2x theta, 20 s.

Tuned (controller/reference keys only): observer_gains k (four real poles
-p * sp^{-1.5, -0.5, 0.5, 1.5}), surface_gains l1..l4, filter_time_constants
tau2..tau4, adaptation_gains Lambda, leakage eta, reference.transition_time;
kfilter_init = "rest", robust_term = 0.

Method:
  1. screen: linearized margin at the origin (flexjoint.report.linearization.max_real_eigenvalue,
     theta frozen) must be < -0.2 1/s, else the candidate is rejected unrun;
  2. differential evolution (scipy, 2 worker processes) on SCORE over the
     search scenarios SEARCH_SCENARIOS (both theta0 signs, PE reference,
     disturbance, payload, three 30 %-off plants, 500 Hz, 2 kHz);
  3. coordinate descent from the best point (log steps 0.3 -> 0.15 -> 0.075);
  4. `evaluate`: every target for both theta0 signs, all 16 +-30 % corners
     of (I, J, K, Mgl) plus K = 28 / Mgl = 6.5, and 5 noise seeds.

Usage (from the repository root):

  export PYTHONPATH=python FLEXJOINT_LIBRARY=$PWD/build/libflexjoint.so
  python -m tools.tune_recommended search --generations 60 --out /tmp/tune.json   # ~15-30 min
  python -m tools.tune_recommended refine --start /tmp/tune.json --out /tmp/tune2.json
  python -m tools.tune_recommended evaluate python/flexjoint/configs/recommended.toml \\
      --json /tmp/recommended_eval.json       # the tables of docs/recommended.md

The score is a sum of log-hinge violations (log(max(value/target, 1)),
weighted), with targets tightened by a margin (0.8x) so the shipped point
has room for other noise seeds; plus soft terms for the steady input peak
and the input's high-frequency RMS.
"""
from __future__ import annotations

import argparse
import copy
import itertools
import json
import math
import multiprocessing as mp
import sys
import time
from pathlib import Path

import numpy as np

from flexjoint.api import simulate, x_to_z
from flexjoint.config import Config, load_toml
from flexjoint.report.linearization import max_real_eigenvalue
from flexjoint.report.metrics import chatter_rms, moving_average, settling_time, settling_time_all

# ----------------------------------------------------------------------------- scenario
NOMINAL = dict(I=1.0, J=1.0, K=40.0, Mgl=5.0)
THETA = np.array([2.0, 0.125, 5.0, 0.025])          # [I+J, Mgl J/K, Mgl, I J/K]
PE_REF = {"amplitudes": [1.0, 0.5], "frequencies": [1.0, 2.3], "phases": [0.0, 0.0]}
U_PHYS_PEAK = 2.165   # N m, inverse dynamics for q1 = sin t (max over a period)


def theta_of(I, J, K, Mgl):
    return np.array([I + J, Mgl * J / K, Mgl, I * J / K])


def scenario_base(sign: float = 1.5, seed: int = 1) -> dict:
    """The fixed scenario of issue 4 (no gains)."""
    return {
        "simulation": {"duration": 20.0, "dt": 1e-3},
        "plant": {**NOMINAL, "x0": [0.5, 0.0, 0.0, 0.0], "encoder_counts_per_rev": 65536,
                  "measurement_noise_std": 1e-4, "noise_seed": seed},
        "reference": {"amplitudes": [1.0], "frequencies": [1.0], "phases": [0.0]},
        "controller": {"kind": "adsc", "torque_limit": 20.0, "theta0": (sign * THETA).tolist(),
                       "theta_bounds": [[0.5 * v, 2.0 * v] for v in THETA], "kfilter_init": "rest",
                       "robust_term": 0.0},
    }


def apply_gains(cfg: dict, gains: dict) -> dict:
    cfg = copy.deepcopy(cfg)
    for key, value in gains.items():
        if key == "transition_time":
            cfg["reference"]["transition_time"] = float(value)
        else:
            cfg["controller"][key] = value
    return cfg


def variant(cfg: dict, name: str) -> dict:
    """One scenario variant of a full configuration (gains included)."""
    c = copy.deepcopy(cfg)
    if name.startswith("pe"):
        c["reference"].update(copy.deepcopy(PE_REF))
    elif name == "dist":
        c["disturbance"] = {"kind": "sine", "amplitude": 0.5, "frequency": 3.0}
    elif name == "payload":
        c["plant_change"] = [{"t": 10.0, "Mgl": 7.5}]
    elif name == "dt2ms":
        c["simulation"]["dt"] = 2e-3
    elif name == "dt05ms":
        c["simulation"]["dt"] = 5e-4
    elif name.startswith("plant:"):        # plant:I,J,K,Mgl (true plant; bounds/theta0 stay nominal)
        I, J, K, Mgl = (float(v) for v in name[6:].split(","))
        c["plant"].update(I=I, J=J, K=K, Mgl=Mgl)
    elif name in ("nom",):
        pass
    else:
        raise ValueError(name)
    return c


HEAVY_SOFT = "plant:1.3,1.3,28,6.5"
LIGHT_STIFF = "plant:0.7,0.7,52,3.5"
K28 = "plant:1,1,28,6.5"
# (variant, theta0 sign)
# LIGHT_STIFF (b0 = 106, 2.65x nominal, theta4 below its bound) is left to the evaluation: no point of the
# first search survived it, and it dominated the score.
SEARCH_SCENARIOS = [("nom", 1.5), ("nom", 0.5), ("pe", 1.5), ("pe", 0.5), ("dist", 1.5), ("payload", 1.5),
                    (K28, 1.5), (HEAVY_SOFT, 1.5), ("dt2ms", 1.5), ("dt05ms", 1.5)]


# ----------------------------------------------------------------------------- metrics
def measure(run, cfg: dict) -> dict:
    """Every target quantity of one run."""
    n = int(run["n_valid"])
    out = {"diverged": n < len(run["t"])}
    if out["diverged"]:
        out["diverged_at"] = float(run["diverged_at"])
        return out
    t, x, u, yd = run["t"], run["x"], run["u"], run["y_ref"]
    e = x[:, 0] - yd
    late = t >= 2.5 - 1e-12
    win = t >= 10.0 - 1e-12
    out["emax_after_2_5"] = float(np.abs(e[late]).max())
    out["settle_0_01"] = settling_time(t, e, 0.01)
    out["rms_10_20"] = float(np.sqrt(np.mean(e[win] ** 2)))
    if cfg.get("plant_change"):
        before = late & (t < 10.0)
        after = t >= 12.0 - 1e-12
        out["emax_2_5_to_10"] = float(np.abs(e[before]).max())
        out["emax_after_12"] = float(np.abs(e[after]).max())
        s = settling_time(t[t >= 10.0], e[t >= 10.0], 0.01)
        out["recovered_at"] = s
    sat = (run["flags"] & 1) != 0
    out["sat_fraction"] = float(sat.mean())
    out["sat_samples_after_2_5"] = int(sat[late].sum())
    out["sat_samples_after_1"] = int(sat[t >= 1.0].sum())
    out["last_saturated_at"] = float(t[sat][-1]) if sat.any() else None
    out["umax"] = float(np.abs(u).max())
    out["umax_10_20"] = float(np.abs(u[win]).max())
    dt = float(t[1] - t[0])
    out["umax_10_20_avg20ms"] = float(np.abs(moving_average(u, int(round(0.02 / dt)))[win]).max())
    out["u_hf_rms"] = chatter_rms(t, u)
    p = cfg["plant"]
    th = theta_of(p["I"], p["J"], p["K"], p["Mgl"])
    rel = (run["theta_hat"] - th) / np.abs(th)
    out["theta_t10"] = settling_time_all(t, rel, [0.1] * 4)
    out["theta_maxrel_after_10"] = float(np.abs(rel[win]).max())
    out["theta_rel_end"] = rel[-1].tolist()
    out["projection_fraction"] = float(np.mean((run["flags"] & 2) != 0))
    z = x_to_z(x, p["I"], p["J"], p["K"], p["Mgl"])
    span = z.max(axis=0) - z.min(axis=0)
    zr = np.abs(z - run["z_hat"]) / span
    out["z_after_4"] = float(zr[t >= 4.0].max())
    out["z_after_4_each"] = zr[t >= 4.0].max(axis=0).tolist()
    out["z_t5"] = settling_time_all(t, z - run["z_hat"], 0.05 * span)
    return out


def run_measure(cfg: dict) -> dict:
    try:
        return measure(simulate(cfg), cfg)
    except Exception as exc:  # invalid gains (e.g. tau < dt): treated as a failure
        return {"diverged": True, "diverged_at": 0.0, "error": str(exc)}


# ----------------------------------------------------------------------------- parametrization
#   0 ln p, 1 ln sp, 2..5 ln l, 6..8 ln tau, 9..12 log10 Lambda, 13 log10 eta, 14 T
BOUNDS = ([(math.log(2.0), math.log(40.0)), (0.0, math.log(2.5))] + [(math.log(0.3), math.log(300.0))] * 4 +
          [(math.log(2e-3), math.log(0.15))] * 3 + [(0.0, 7.0)] * 3 + [(-4.0, 3.0)] + [(-8.0, -1.0)] +
          [(0.05, 0.6)])
ETA_OFF = -6.0   # log10 eta below this: eta = 0


def observer_gains(p: float, sp: float) -> list[float]:
    poles = -p * sp ** np.array([-1.5, -0.5, 0.5, 1.5])
    return [float(v) for v in np.poly(poles)[1:].real]


def gains_from_vector(x) -> dict:
    x = np.asarray(x, dtype=float)
    return {
        "observer_gains": observer_gains(math.exp(x[0]), math.exp(x[1])),
        "surface_gains": [float(v) for v in np.exp(x[2:6])],
        "filter_time_constants": [float(v) for v in np.exp(x[6:9])],
        "adaptation_gains": [float(v) for v in 10.0 ** x[9:13]],
        "leakage": 0.0 if x[13] < ETA_OFF else float(10.0 ** x[13]),
        "transition_time": float(x[14]),
    }


def margin(gains: dict, plant=NOMINAL) -> float:
    return max_real_eigenvalue("adsc", **plant, k=gains["observer_gains"], l=gains["surface_gains"],
                               tau=list(gains["filter_time_constants"]))


# ----------------------------------------------------------------------------- score
def L(v, target):
    if v is None:
        return 5.0
    return math.log(max(v / target, 1.0))


MARGIN = 0.8


def scenario_penalty(name: str, m: dict) -> float:
    if m["diverged"]:
        return 60.0 - 2.0 * m.get("diverged_at", 0.0)
    s = 0.0
    if name == "payload":
        s += 3 * L(max(m["emax_2_5_to_10"], m["emax_after_12"]), MARGIN * 0.01)
    else:
        s += 3 * L(m["emax_after_2_5"], MARGIN * 0.01)
    s += math.log1p(m["sat_samples_after_2_5"])
    if name == "nom":
        s += 3 * L(m["rms_10_20"], MARGIN * 0.002)
        s += 1.5 * L(m["z_after_4"], MARGIN * 0.05)
        s += 1.0 * L(m["umax_10_20"], 1.2 * U_PHYS_PEAK)
        s += 0.3 * math.log(max(m["u_hf_rms"], 0.05))
    if name == "pe":
        s += 1.5 * L(m["theta_maxrel_after_10"], MARGIN * 0.1)
        s += 1.5 * L(m["z_after_4"], MARGIN * 0.05)
    return s


def score_vector(x, scenarios=SEARCH_SCENARIOS, seed=1, detail=False):
    return score_gains(gains_from_vector(x), scenarios, seed, detail)


def score_gains(gains: dict, scenarios=SEARCH_SCENARIOS, seed=1, detail=False):
    try:
        mr = margin(gains)
    except Exception:
        mr = 1e3
    if not np.isfinite(mr) or mr > -0.2:
        return (1000.0 + min(mr, 100.0)) if not detail else {"margin": mr, "score": 1000.0 + min(mr, 100.0)}
    total, parts = 0.0, {}
    for i, (name, sign) in enumerate(scenarios):
        cfg = variant(apply_gains(scenario_base(sign, seed), gains), name)
        m = run_measure(cfg)
        pen = scenario_penalty(name, m)
        parts[f"{name}@{sign}"] = (pen, m)
        total += pen
        if i == 0 and pen > 15.0 and not detail:   # hopeless at nominal: skip the rest
            return total + 15.0 * (len(scenarios) - 1)
    if detail:
        return {"margin": mr, "score": total, "parts": parts, "gains": gains}
    return total


# ----------------------------------------------------------------------------- search
def _initial_population(n, rng, seeds):
    lo = np.array([b[0] for b in BOUNDS])
    hi = np.array([b[1] for b in BOUNDS])
    pop = lo + (hi - lo) * rng.random((n, len(BOUNDS)))
    for i, s in enumerate(seeds[: n // 3]):
        pop[i] = np.clip(np.asarray(s) + rng.normal(0, 0.1, len(BOUNDS)) * (i > 0), lo, hi)
    for i in range(len(seeds), n // 3):
        base = np.asarray(seeds[i % len(seeds)])
        pop[i] = np.clip(base + rng.normal(0, 0.25, len(BOUNDS)), lo, hi)
    return pop


def vector_from_gains(g: dict) -> np.ndarray | None:
    """Inverse of gains_from_vector where the observer is of the parametrized
    form (p, sp); None otherwise."""
    poles = np.sort(-np.roots([1.0] + list(g["observer_gains"])).real)
    if np.any(poles <= 0):
        return None
    p = float(np.exp(np.mean(np.log(poles))))
    sp = float(np.exp(np.mean(np.diff(np.log(poles)))))
    return np.array([math.log(p), math.log(max(sp, 1.0))] + list(np.log(g["surface_gains"])) +
                    list(np.log(g["filter_time_constants"])) + list(np.log10(g["adaptation_gains"])) +
                    [ETA_OFF - 1 if g.get("leakage", 0.0) <= 0 else math.log10(g["leakage"]),
                     g.get("transition_time", 0.3)])


# Starting points: hand-found regions (see docs/recommended.md): a fast observer, moderate l, tau 10-40 ms.
SEEDS = [
    # stage-1 result (first search, all scenarios) and the frozen-theta design (DE on the tracking/noise
    # trade-off with Lambda = 0, both theta0 signs) with its adaptation gains from a 5-D DE
    [2.8841, 0.4566, 1.2868, 1.5493, 1.4541, 1.3426, -4.5384, -3.5929, -3.929, 3.0346, 0.4814, 3.479, -1.7508,
     -6.2066, 0.4744],
    [2.8779, 0.5892, 1.324, 1.5222, 1.6186, 1.5341, -4.1476, -4.2095, -3.9203, 2.615, 0.9839, 4.1415, -2.5592,
     -5.8542, 0.427],
]


NOMINAL_SCENARIOS = [("nom", 0.5), ("nom", 1.5)]


def _score_nominal(x):
    return score_vector(x, scenarios=NOMINAL_SCENARIOS)


def cmd_search(args):
    from scipy.optimize import differential_evolution
    rng = np.random.default_rng(args.seed)
    npop = args.popsize * len(BOUNDS)
    seeds = [json.loads(Path(p).read_text())["x"] for p in args.init] + SEEDS
    init = _initial_population(npop, rng, seeds)
    f_score = score_vector if args.scenarios == "all" else _score_nominal
    best = {"f": math.inf}
    t0 = time.time()

    def cb(xk, convergence=None):
        f = f_score(xk)
        if f < best["f"]:
            best.update(f=f, x=list(map(float, xk)))
            Path(args.out).write_text(json.dumps({"x": best["x"], "score": f,
                                                  "gains": gains_from_vector(xk)}, indent=1))
        print(f"[{time.time() - t0:7.1f} s] best score {f:.3f}", flush=True)

    with mp.Pool(args.workers) as pool:
        res = differential_evolution(f_score, BOUNDS, init=init, maxiter=args.generations,
                                     workers=pool.map, updating="deferred", seed=args.seed, polish=False,
                                     tol=1e-9, mutation=(0.5, 1.0), recombination=0.7, callback=cb)
    cb(res.x)
    print(json.dumps(gains_from_vector(best["x"]), indent=1))


def _eval_many(xs, pool):
    return pool.map(score_vector, xs)


def cmd_refine(args):
    start = json.loads(Path(args.start).read_text())
    x = np.array(start["x"], dtype=float)
    lo = np.array([b[0] for b in BOUNDS])
    hi = np.array([b[1] for b in BOUNDS])
    with mp.Pool(args.workers) as pool:
        f = score_vector(x)
        print(f"start score {f:.3f}", flush=True)
        for step in args.steps:
            improved = True
            while improved:
                improved = False
                for i in range(len(x)):
                    width = hi[i] - lo[i]
                    s = step * (1.0 if i < 9 or i == 13 else 2.0) if i != 14 else step * 0.3
                    cands = [np.clip(x + d * s * np.eye(len(x))[i], lo, hi) for d in (-1.0, 1.0)]
                    fs = _eval_many(cands, pool)
                    j = int(np.argmin(fs))
                    if fs[j] < f - 1e-6:
                        x, f = cands[j], fs[j]
                        improved = True
                        print(f"step {step}: coord {i} -> {x[i]:.4f}, score {f:.4f}", flush=True)
                        Path(args.out).write_text(json.dumps({"x": list(map(float, x)), "score": f,
                                                              "gains": gains_from_vector(x)}, indent=1))
    print(json.dumps(gains_from_vector(x), indent=1))


# ----------------------------------------------------------------------------- evaluation
def config_gains(path) -> tuple[dict, dict]:
    """(full resolved configuration, tunable gains) of a TOML file."""
    data = Config.load(path).data
    c = data["controller"]
    gains = {k: c[k] for k in ("observer_gains", "surface_gains", "filter_time_constants", "adaptation_gains",
                               "leakage", "kfilter_init", "robust_term")}
    gains["transition_time"] = data["reference"]["transition_time"]
    return data, gains


def _config_for(data: dict, name: str, sign: float, seed: int) -> dict:
    cfg = copy.deepcopy(data)
    cfg["controller"]["theta0"] = (sign * THETA).tolist()
    cfg["plant"]["noise_seed"] = seed
    return variant(cfg, name)


def _job(args):
    data, name, sign, seed = args
    cfg = _config_for(data, name, sign, seed)
    return (name, sign, seed), run_measure(cfg)


CORNERS = [f"plant:{I:g},{J:g},{K:g},{M:g}" for I, J, K, M in
           itertools.product((0.7, 1.3), (0.7, 1.3), (28.0, 52.0), (3.5, 6.5))]


def evaluate(data: dict, workers: int = 2, seeds=(1, 2, 3, 4, 5)) -> dict:
    jobs = []
    for sign in (1.5, 0.5):
        for name in ["nom", "pe", "dist", "payload", "dt2ms", "dt05ms", K28] + CORNERS:
            jobs.append((data, name, sign, 1))
        for seed in seeds[1:]:
            for name in ("nom", "pe", "dist", "payload", "dt2ms", "dt05ms", K28):
                jobs.append((data, name, sign, seed))
    with mp.Pool(workers) as pool:
        res = pool.map(_job, jobs)
    return {f"{n}@{s}#{seed}": m for (n, s, seed), m in res}


def _fmt(v, nd=4):
    if v is None:
        return "never"
    if isinstance(v, bool):
        return str(v)
    if isinstance(v, (int,)):
        return str(v)
    return f"{v:.{nd}g}"


def target_rows(R: dict, sign: float, seed: int = 1) -> list[tuple]:
    """(target, measured, met) for one theta0 sign."""
    g = lambda name: R[f"{name}@{sign}#{seed}"]
    rows = []

    def ok(m, key, lim):
        return (not m["diverged"]) and m.get(key) is not None and m[key] <= lim

    def val(m, key):
        return "diverged at %.3g s" % m["diverged_at"] if m["diverged"] else _fmt(m.get(key))

    n, pe = g("nom"), g("pe")
    rows.append(("1a abs(e) <= 0.01 rad for t >= 2.5 s (sin t)", val(n, "emax_after_2_5"),
                 ok(n, "emax_after_2_5", 0.01)))
    rows.append(("1b RMS(e) over 10..20 s <= 0.002 rad", val(n, "rms_10_20"), ok(n, "rms_10_20", 0.002)))
    if not n["diverged"]:
        rows.append(("2a abs(u) <= 20 N m; saturated fraction; last saturated sample",
                     f"max {n['umax']:.3g}; {100 * n['sat_fraction']:.2f} %; last at "
                     f"{_fmt(n['last_saturated_at'])} s; {n['sat_samples_after_2_5']} samples after 2.5 s",
                     n["umax"] <= 20.0 + 1e-9 and n["sat_samples_after_2_5"] == 0))
        rows.append(("2b steady input peak 10..20 s vs 2.16 N m (within 25 %)",
                     f"raw {n['umax_10_20']:.3g}; 20 ms average {n['umax_10_20_avg20ms']:.3g}",
                     abs(n["umax_10_20"] - U_PHYS_PEAK) <= 0.25 * U_PHYS_PEAK))
        rows.append(("2c input high-frequency RMS, t >= 1 s (reported)", f"{n['u_hf_rms']:.3g} N m", None))
    if not pe["diverged"]:
        rows.append(("3 theta_hat within 10 % of theta by 10 s (PE), time reached",
                     f"{_fmt(pe['theta_t10'])} s; max rel. error after 10 s {pe['theta_maxrel_after_10']:.3g}; "
                     f"end [{', '.join(f'{v:+.3f}' for v in pe['theta_rel_end'])}]",
                     pe["theta_t10"] is not None and pe["theta_t10"] <= 10.0))
    for m, what in ((n, "sin t"), (pe, "PE")):
        if not m["diverged"]:
            rows.append((f"4 z_hat within 5 % of range(z) for t >= 4 s ({what})",
                         f"max {m['z_after_4']:.3g} of range (per component "
                         f"[{', '.join(f'{v:.3f}' for v in m['z_after_4_each'])}]); reached at {_fmt(m['z_t5'])} s",
                         m["z_after_4"] <= 0.05))
    d = g("dist")
    rows.append(("5a disturbance 0.5 sin 3t: abs(e) <= 0.01 for t >= 2.5 s", val(d, "emax_after_2_5"),
                 ok(d, "emax_after_2_5", 0.01)))
    p = g("payload")
    if p["diverged"]:
        rows.append(("5b payload Mgl 5 -> 7.5 at 10 s: within 0.01 by 12 s", val(p, "emax_after_12"), False))
    else:
        rows.append(("5b payload Mgl 5 -> 7.5 at 10 s: within 0.01 by 12 s",
                     f"max after 12 s {p['emax_after_12']:.3g}; back within at {_fmt(p['recovered_at'])} s",
                     p["emax_after_12"] <= 0.01 and p["emax_2_5_to_10"] <= 0.01))
    worst, wname = None, None
    for name in [K28] + CORNERS:
        m = g(name)
        v = math.inf if m["diverged"] else m["emax_after_2_5"]
        if worst is None or v > worst:
            worst, wname = v, name
    n_ok = sum(1 for name in [K28] + CORNERS if ok(g(name), "emax_after_2_5", 0.01))
    m28 = g(K28)
    rows.append(("5c plant K = 28, Mgl = 6.5: abs(e) <= 0.01 for t >= 2.5 s", val(m28, "emax_after_2_5"),
                 ok(m28, "emax_after_2_5", 0.01)))
    rows.append(("5c worst of 16 +-30 % corners of (I, J, K, Mgl)",
                 f"{'diverged' if worst == math.inf else _fmt(worst)} at {wname[6:]} (I,J,K,Mgl); "
                 f"{n_ok}/17 plants meet 0.01", worst <= 0.01))
    for name, what in (("dt2ms", "500 Hz"), ("dt05ms", "2 kHz")):
        m = g(name)
        rows.append((f"5d {what}: abs(e) <= 0.01 for t >= 2.5 s", val(m, "emax_after_2_5"),
                     ok(m, "emax_after_2_5", 0.01)))
    return rows


def seed_table(R: dict, sign: float, seeds=(1, 2, 3, 4, 5)) -> list[tuple]:
    rows = []
    for key, what, scen in (("emax_after_2_5", "max abs(e), t >= 2.5 s", "nom"),
                            ("rms_10_20", "RMS(e) 10..20 s", "nom"),
                            ("umax_10_20", "max abs(u) 10..20 s", "nom"),
                            ("u_hf_rms", "u high-frequency RMS", "nom"),
                            ("sat_samples_after_2_5", "saturated samples after 2.5 s", "nom"),
                            ("z_after_4", "z_hat error / range, t >= 4 s", "nom"),
                            ("theta_maxrel_after_10", "PE: max theta rel. error after 10 s", "pe"),
                            ("theta_t10", "PE: theta within 10 % from", "pe"),
                            ("emax_after_2_5", "disturbance: max abs(e), t >= 2.5 s", "dist"),
                            ("emax_after_12", "payload: max abs(e), t >= 12 s", "payload"),
                            ("emax_after_2_5", "500 Hz: max abs(e), t >= 2.5 s", "dt2ms"),
                            ("emax_after_2_5", "2 kHz: max abs(e), t >= 2.5 s", "dt05ms"),
                            ("emax_after_2_5", "K=28, Mgl=6.5: max abs(e), t >= 2.5 s", K28)):
        vals = []
        for s in seeds:
            m = R[f"{scen}@{sign}#{s}"]
            vals.append(None if m["diverged"] else m.get(key))
        num = [v for v in vals if v is not None]
        rows.append((what, ", ".join(_fmt(v) for v in vals),
                     f"{_fmt(min(num))} .. {_fmt(max(num))}" if num else "-"))
    return rows


def cmd_evaluate(args):
    data, gains = config_gains(args.config)
    mr = margin(gains)
    print(f"linearized margin at the origin (theta frozen): max Re eig = {mr:.4f} 1/s")
    for name in ("nom", "pe"):
        pass
    t0 = time.time()
    R = evaluate(data, workers=args.workers)
    print(f"({len(R)} runs in {time.time() - t0:.1f} s)")
    for sign in (1.5, 0.5):
        print(f"\n### theta_hat(0) = {sign} x theta\n")
        print("| target | measured | met |\n|---|---|---|")
        for t, v, okv in target_rows(R, sign):
            print(f"| {t} | {v} | {'reported' if okv is None else ('met' if okv else 'NOT met')} |")
    for sign in (1.5, 0.5):
        print(f"\n### noise seeds 1..5, theta_hat(0) = {sign} x theta\n")
        print("| quantity | seeds 1, 2, 3, 4, 5 | range |\n|---|---|---|")
        for what, vals, rng in seed_table(R, sign):
            print(f"| {what} | {vals} | {rng} |")
    print("\n### 30 % corners (seed 1), max abs(e) for t >= 2.5 s\n")
    print("| I, J, K, Mgl | theta0 1.5x | theta0 0.5x |\n|---|---|---|")
    for name in [K28] + CORNERS:
        cells = []
        for sign in (1.5, 0.5):
            m = R[f"{name}@{sign}#1"]
            cells.append("diverged" if m["diverged"] else _fmt(m["emax_after_2_5"]))
        print(f"| {name[6:]} | {cells[0]} | {cells[1]} |")
    if args.json:
        Path(args.json).write_text(json.dumps({"margin": mr, "results": R}, indent=1, default=float))
        print(f"\nwrote {args.json}")


SENS_SCENARIOS = [("nom", 1.5), ("nom", 0.5), ("pe", 1.5), ("payload", 1.5)]


def _sens_job(args):
    gains, base_data, label = args
    out = {"label": label}
    try:
        out["margin"] = margin(gains)
    except Exception:
        out["margin"] = float("nan")
    for name, sign in SENS_SCENARIOS:
        cfg = copy.deepcopy(base_data)
        cfg = apply_gains(cfg, gains)
        cfg["controller"]["theta0"] = (sign * THETA).tolist()
        out[f"{name}@{sign}"] = run_measure(variant(cfg, name))
    return out


def sensitivity_variants(gains: dict):
    """One-at-a-time changes around a configuration: (label, gains)."""
    out = [("chosen", gains)]

    def changed(key, i, factor):
        g = copy.deepcopy(gains)
        if i is None:
            g[key] = g[key] * factor
        else:
            g[key] = list(g[key])
            g[key][i] = g[key][i] * factor
        return g

    for i in range(4):
        for f in (0.5, 2.0):
            out.append((f"l{i + 1} x{f:g}", changed("surface_gains", i, f)))
    for i in range(3):
        for f in (0.5, 2.0):
            g = changed("filter_time_constants", i, f)
            g["filter_time_constants"][i] = max(g["filter_time_constants"][i], 2e-3)
            out.append((f"tau{i + 2} x{f:g}", g))
    for f in (0.5, 2.0):
        g = copy.deepcopy(gains)
        poles = np.roots([1.0] + list(gains["observer_gains"]))
        g["observer_gains"] = [float(v) for v in np.poly(poles * f)[1:].real]
        out.append((f"observer poles x{f:g}", g))
    for i in range(4):
        for f in (0.1, 10.0):
            out.append((f"Lambda{i + 1} x{f:g}", changed("adaptation_gains", i, f)))
    for f in (0.1, 10.0):
        g = copy.deepcopy(gains)
        g["adaptation_gains"] = [v * f for v in gains["adaptation_gains"]]
        out.append((f"Lambda (all) x{f:g}", g))
    for eta in (1e-4, 1e-2):
        g = copy.deepcopy(gains)
        g["leakage"] = eta
        out.append((f"eta = {eta:g}", g))
    for T_ in (0.0, 0.2, 0.8):
        g = copy.deepcopy(gains)
        g["transition_time"] = T_
        out.append((f"transition_time = {T_:g}", g))
    g = copy.deepcopy(gains)
    g["kfilter_init"] = "zero"
    out.append(("kfilter_init = zero", g))
    return out


def cmd_sensitivity(args):
    data, gains = config_gains(args.config)
    jobs = [(g, data, label) for label, g in sensitivity_variants(gains)]
    with mp.Pool(args.workers) as pool:
        res = pool.map(_sens_job, jobs)
    print("| change | margin | 1.5x: max e after 2.5 s / RMS 10-20 / u HF RMS / max u 10-20 / sat after 2.5 s "
          "| 0.5x: max e / RMS | PE 1.5x: theta max rel. err after 10 s / max e | payload: max e after 12 s |")
    print("|---|---|---|---|---|---|")

    def cell(m, keys):
        if m["diverged"]:
            return f"diverged at {m['diverged_at']:.3g} s"
        return " / ".join(_fmt(m.get(k), 3) for k in keys)

    for r in res:
        print(f"| {r['label']} | {r['margin']:.3g} | "
              f"{cell(r['nom@1.5'], ['emax_after_2_5', 'rms_10_20', 'u_hf_rms', 'umax_10_20', 'sat_samples_after_2_5'])} | "
              f"{cell(r['nom@0.5'], ['emax_after_2_5', 'rms_10_20'])} | "
              f"{cell(r['pe@1.5'], ['theta_maxrel_after_10', 'emax_after_2_5'])} | "
              f"{cell(r['payload@1.5'], ['emax_after_12'])} |")
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=1, default=float))


def cmd_score(args):
    """Score breakdown of a configuration or a search result (debugging)."""
    if args.config.endswith(".json"):
        gains = gains_from_vector(json.loads(Path(args.config).read_text())["x"])
    else:
        gains = config_gains(args.config)[1]
    d = score_gains(gains, detail=True)
    print(f"margin {d['margin']:.3f}, score {d['score']:.3f}")
    for k, (pen, m) in d.get("parts", {}).items():
        brief = {q: m.get(q) for q in ("emax_after_2_5", "rms_10_20", "umax_10_20", "u_hf_rms",
                                       "sat_samples_after_2_5", "theta_maxrel_after_10", "z_after_4",
                                       "emax_after_12", "diverged_at")}
        print(f"{k:28s} {pen:7.3f} " + ", ".join(f"{q}={_fmt(v)}" for q, v in brief.items() if v is not None))
    print(json.dumps(d.get("gains"), indent=1))


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m tools.tune_recommended", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    s = sub.add_parser("search", help="differential evolution over the gains")
    s.add_argument("--generations", type=int, default=60)
    s.add_argument("--popsize", type=int, default=8, help="population = popsize x 15 dimensions")
    s.add_argument("--seed", type=int, default=1)
    s.add_argument("--workers", type=int, default=2)
    s.add_argument("--out", default="tune_search.json")
    s.add_argument("--scenarios", choices=("all", "nominal"), default="all",
                   help="all: SEARCH_SCENARIOS; nominal: y_ref = sin t with both theta0 signs only")
    s.add_argument("--init", nargs="*", default=[], help="search JSON files whose x seed the population")
    r = sub.add_parser("refine", help="coordinate descent from a search result")
    r.add_argument("--start", required=True)
    r.add_argument("--out", default="tune_refined.json")
    r.add_argument("--steps", type=float, nargs="+", default=[0.3, 0.15, 0.075])
    r.add_argument("--workers", type=int, default=2)
    e = sub.add_parser("evaluate", help="every target of a TOML configuration, both theta0 signs, 5 seeds")
    e.add_argument("config")
    e.add_argument("--workers", type=int, default=2)
    e.add_argument("--json")
    c = sub.add_parser("score", help="score breakdown of a TOML configuration or a search JSON")
    c.add_argument("config")
    v = sub.add_parser("sensitivity", help="one-at-a-time gain changes around a TOML configuration")
    v.add_argument("config")
    v.add_argument("--workers", type=int, default=2)
    v.add_argument("--json")
    args = ap.parse_args(argv)
    {"search": cmd_search, "refine": cmd_refine, "evaluate": cmd_evaluate, "score": cmd_score,
     "sensitivity": cmd_sensitivity}[args.cmd](args)
    return 0


if __name__ == "__main__":
    sys.exit(main())
