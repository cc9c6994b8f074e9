"""The figures of docs/identification.md's output-error table (issue 22 item 2): equation error against the
output-error refinement on logs of plants simulated independently of the core (ident_logs.py), both angles
and the link angle only, and the 95 % interval coverage over noise seeds.

    cd python/tests && python -m verification.oe_table table            # the table (about 5 min on a loaded machine)
    cd python/tests && python -m verification.oe_table coverage 20      # coverage over seeds 1..20 (K400, 20 s; `coverage 20 core`: the core's plant;
                                                                        #  `coverage 10 paper motor`: the motor angle only)
    cd python/tests && python -m verification.oe_table fc0              # the friction-law check: Fc = 0, and the core's plant
    cd python/tests && python -m verification.oe_table motor [20 60]    # the motor angle alone (both methods)
"""
from __future__ import annotations

import sys
import time

import numpy as np

from flexjoint.identify import LogError, identify

from . import ident_logs as L

CASES = {
    "paper": (L.PAPER, dict()),
    "K400": (L.ISSUE, dict(amp=2.0, f_hi=15.0)),
    "horizontal": (L.HORIZONTAL, dict()),
}
KEYS = ("I", "J", "K", "Mgl", "D", "b1", "b2", "Fc")


def _row(name, truth, dur, sensors, method, log):
    t0 = time.perf_counter()
    try:
        r = identify(log, angles=sensors, method=method)
    except LogError as exc:
        return f"| {name} | {dur:g} s | {sensors} | {method} | refused: {exc} |"
    wall = time.perf_counter() - t0
    errs = []
    for k in KEYS:
        if k not in r.params or (k not in r.free):
            errs.append("-")
        elif truth[k] == 0:
            errs.append(f"{r.params[k]:.2g} (abs)")
        else:
            errs.append(f"{100 * (r.params[k] / truth[k] - 1):+.1f}")
    w = r.whiteness
    white = (f"{w['auto_chi2']:.3g}/{w['auto_limit']:.3g}" + ("" if w.get("white") else " NOT")) if w else "-"
    return (f"| {name} | {dur:g} s | {sensors} | {r.method} | " + " | ".join(errs)
            + f" | {100 * r.nrmse:.2f} | {white} | {wall:.1f} s |")


def table(durations=(20.0, 60.0)):
    print("| plant | log | angles | method | " + " | ".join(f"{k} %" for k in KEYS)
          + " | held-out NRMSE % | whiteness chi2/limit | wall |")
    print("|" + "---|" * (8 + len(KEYS)))
    for name, (truth, kw) in CASES.items():
        for dur in durations:
            log = L.make_log(truth, duration=dur, seed=1, **kw)
            for sensors in ("both", "link"):
                for method in ("equation-error", "auto"):
                    print(_row(name, truth, dur, sensors, method, log), flush=True)


def motor(durations=(20.0, 60.0)):
    """The motor angle alone: the linear (IV transfer-function) start and auto (its output-error refinement)."""
    print("| plant | log | angles | method | " + " | ".join(f"{k} %" for k in KEYS)
          + " | held-out NRMSE % (q2) | whiteness chi2/limit | wall |")
    print("|" + "---|" * (8 + len(KEYS)))
    for name, (truth, kw) in CASES.items():
        for dur in durations:
            log = L.make_log(truth, duration=dur, seed=1, **kw)
            for method in ("equation-error", "auto"):
                print(_row(name, truth, dur, "motor", method, log), flush=True)


def coverage(n, case="K400", dur=20.0, sensors="both"):
    if case == "core":     # the core's own plant: the model is exactly right
        truth = dict(L.ISSUE, Fc=0.3)
    else:
        truth, kw = CASES[case]
    hits = {k: 0 for k in KEYS}
    done = 0
    for seed in range(1, n + 1):
        log = core_log(truth, dur, seed) if case == "core" else L.make_log(truth, duration=dur, seed=seed, **kw)
        try:
            r = identify(log, angles=sensors)
        except LogError as exc:
            print(f"seed {seed}: refused: {exc}", flush=True)
            continue
        done += 1
        inside = []
        for k in KEYS:
            if k in r.free:
                lo, hi = r.interval(k)
                ok = lo <= truth[k] <= hi
                hits[k] += ok
                inside.append(f"{k}{'' if ok else '!'}")
        print(f"seed {seed}: {r.method} " + " ".join(inside), flush=True)
    print(f"coverage of the 95 % intervals over {done} seeds ({case}, {dur:g} s, {sensors}): "
          + ", ".join(f"{k} {hits[k]}/{done}" for k in KEYS))


def core_log(p, duration, seed):
    """A log of the core's own plant (fj_plant: exact stick-slip Coulomb friction), encoders as the issue's."""
    import flexjoint
    t = np.arange(int(round(duration / 1e-3))) * 1e-3
    u = L.multisine(t, 2.0, 0.1, 15.0, seed=seed + 1000)
    cfg = {"plant": {"I": p["I"], "J": p["J"], "K": p["K"], "Mgl": p["Mgl"], "x0": [0.0, 0.0, 0.0, 0.0],
                     "transmission_damping": p["D"], "link_viscous_friction": p["b1"],
                     "motor_viscous_friction": p["b2"], "motor_coulomb_friction": p["Fc"], "sensors": "both",
                     "encoder_counts_per_rev": 65536, "measurement_noise_std": 1e-4, "noise_seed": seed},
           "simulation": {"dt": 1e-3, "plant_substeps": 4}}
    run = flexjoint.simulate_plant(cfg, u)
    return {"t": t, "u": u, "q1": run.y, "q2": run.y_motor}


def fc0():
    """Output error where the friction law is the core's: the generator without Coulomb friction, and the
    core's own plant with it."""
    print("| log | angles | method | " + " | ".join(f"{k} %" for k in KEYS)
          + " | held-out NRMSE % | whiteness chi2/limit | wall |")
    for name in ("paper", "K400"):
        truth, kw = CASES[name]
        truth = dict(truth, Fc=0.0)
        print(_row(f"{name} Fc = 0", truth, 20.0, "both", "output-error", L.make_log(truth, duration=20.0, seed=1, **kw)))
    truth = dict(L.ISSUE, Fc=0.3)
    print(_row("K400 core plant", truth, 20.0, "both", "auto", core_log(truth, 20.0, 4)))


if __name__ == "__main__":
    what = sys.argv[1] if len(sys.argv) > 1 else "table"
    if what == "coverage":
        coverage(int(sys.argv[2]) if len(sys.argv) > 2 else 50, *(sys.argv[3:4] or ["K400"]),
                 sensors=sys.argv[4] if len(sys.argv) > 4 else "both")
    elif what == "fc0":
        fc0()
    elif what == "motor":
        motor(tuple(float(v) for v in sys.argv[2:]) or (20.0, 60.0))
    else:
        table()
