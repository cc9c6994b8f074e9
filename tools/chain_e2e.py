"""Issue 22's end-to-end target, measured (docs/identification.md, "End to end"): for a plant of issue 21's
family with friction as the truth and a guess of it that is off,

    flexjoint.excite (on the guess)  ->  verification/ident_logs.py's compiled rig plays the experiment on the
    TRUE plant (not the core; noise 1e-4 rad, 65536 counts/rev, both angles)  ->  flexjoint.identify  ->
    flexjoint.design(nominal = the identified plant, parameter_ranges = the identified 95 % intervals)  ->
    closed loop on the TRUE plant in flexjoint evaluate's scenarios (report/evaluate.py's run_one, its
    figures and its ok / MISS marks against issue 21's targets)

against the same loop for design with uncertainty 0.3 around the true plant (what `flexjoint evaluate`
measures, here on the true nominal point only: the chain's truth is one point) and around the identified
plant (the identified nominal, the box not used). The truth's friction is evaluate's (friction_of: motor
viscous 0.5, Coulomb 5 % of the limit, link viscous 0.1), so the log and the "+fr" scenarios have the same
plant; the friction-free scenarios run the same I, J, K, Mgl without friction (as evaluate). The core's
plant is the true plant in every scenario; MuJoCo (evaluate's model) too where evaluate runs it (paper and
K400, its four scenarios) when MuJoCo is installed.

    PYTHONPATH=python:python/tests python tools/chain_e2e.py [--plant NAME ...] [--scale S ...]
        [--duration 60] [--quick] [--no-mujoco] [--out chain.md]
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path


_ROOT = Path(__file__).resolve().parents[1]
for _p in (_ROOT / "python", _ROOT / "python" / "tests"):
    if str(_p) not in sys.path:
        sys.path.insert(0, str(_p))

from flexjoint.report import evaluate as EV  # noqa: E402

PARAMS = ("I", "J", "K", "Mgl")
# identify's names (b1 link viscous, b2 motor viscous, Fc motor Coulomb) of evaluate's friction keys
RIG_FRICTION = {"link_viscous_friction": "b1", "motor_viscous_friction": "b2", "motor_coulomb_friction": "Fc"}


def truth_of(name: str) -> tuple[EV.Plant, dict]:
    """(the family member, the rig's truth {I, J, K, Mgl, D, b1, b2, Fc}: evaluate's friction, D = 0)."""
    plant = EV.FAMILY[name]
    t = dict(plant.params, D=0.0)
    for k, v in EV.friction_of(plant).items():
        t[RIG_FRICTION[k]] = v
    return plant, t


def rig_log(truth: dict, exp, seed: int = 1, noise: float = 1e-4, counts: int = 65536) -> dict:
    """The experiment's torque played on the truth by the compiled rig (verification/ident_logs.play)."""
    from verification import ident_logs as L
    return L.play(truth, exp.u, exp.t, exp.dt, seed=seed, noise=noise, counts=counts)[0]


@dataclass
class Chain:
    plant: str
    scale: float
    truth: dict
    ident: object = None
    nominal: dict = field(default_factory=dict)       # the identified I, J, K, Mgl (identify's [plant])
    ranges: dict = field(default_factory=dict)        # the identified parameter_ranges
    friction: dict = field(default_factory=dict)      # the identified friction (plant keys)
    designs: dict = field(default_factory=dict)       # label -> flexjoint.Design
    seconds: dict = field(default_factory=dict)
    error: str = ""

    def covered(self) -> dict:
        """Parameter -> whether the identified range holds the truth."""
        return {k: self.ranges[k][0] <= self.truth[k] <= self.ranges[k][1] for k in PARAMS}


def identify_chain(name: str, scale: float, *, duration: float = 60.0, seed: int = 1) -> Chain:
    """excite on the guess (truth x scale, friction x scale) -> rig on the truth -> identify -> designs."""
    from flexjoint.designer import design
    from flexjoint.identify import excite as E, identify
    plant, truth = truth_of(name)
    ch = Chain(plant=name, scale=scale, truth=truth)
    guess = {k: truth[k] * scale for k in PARAMS}
    fr_guess = {k: truth[k] * scale for k in ("D", "b1", "b2", "Fc")}
    t0 = time.perf_counter()
    exp = E.excite(guess["I"], guess["J"], guess["K"], guess["Mgl"], torque_limit=plant.torque_limit,
                   duration=duration, friction=fr_guess)
    t1 = time.perf_counter()
    log = rig_log(truth, exp, seed=seed)
    ident = identify(log)
    t2 = time.perf_counter()
    ch.ident = ident
    p = ident.plant()
    ch.nominal = {k: float(p[k]) for k in PARAMS}
    ch.ranges = ident.parameter_ranges()
    ch.friction = {k: float(p[k]) for k in RIG_FRICTION if k in p}
    ch.seconds.update(excite=t1 - t0, identify=t2 - t1)
    lim = plant.torque_limit
    n = ch.nominal
    ch.designs["chain"] = design(n["I"], n["J"], n["K"], n["Mgl"], parameter_ranges=ch.ranges, torque_limit=lim,
                                 friction=ch.friction or None, check=False)
    ch.designs["ident +-30 %"] = design(n["I"], n["J"], n["K"], n["Mgl"], uncertainty=0.3, torque_limit=lim,
                                        friction=ch.friction or None, check=False)
    ch.seconds["design"] = time.perf_counter() - t2
    return ch


def reference_design(name: str):
    """evaluate's design at the true nominal, uncertainty 0.3, the friction levels as design's friction
    (what evaluate gives its dob; the kind design recommends)."""
    from flexjoint.designer import design
    plant = EV.FAMILY[name]
    return design(plant.I, plant.J, plant.K, plant.Mgl, uncertainty=0.3, torque_limit=plant.torque_limit,
                  friction=EV.friction_of(plant), check=False)


def closed_loop(cfg, name: str, label: str, scenarios, *, mujoco: bool, baseline: dict, progress=None) -> list:
    """evaluate.run_one of `cfg` on the TRUE plant (its nominal) in each scenario (and in MuJoCo where
    evaluate runs it); ratio to lqg-exact from `baseline` {(scenario, simulator): error}."""
    plant = EV.FAMILY[name]
    runs = []
    for s in scenarios:
        sc = EV.SCENARIOS[s] if s in EV.SCENARIOS else EV.QUICK_SCENARIOS[s]
        sims = ["core"] + (["mujoco"] if mujoco and name in EV.MUJOCO_PLANTS and s in EV.MUJOCO_SCENARIOS else [])
        for sim in sims:
            r = EV.run_one(cfg, plant, sc, plant.params, simulator=sim, controller=label, point="nominal")
            b = baseline.get((s, sim), math.nan)
            r.ratio = r.error / b if math.isfinite(b) and b > 0 and not math.isnan(r.error) else math.nan
            runs.append(r)
            if progress:
                progress(r)
    return runs


def lqg_baseline(name: str, scenarios, *, mujoco: bool) -> tuple[dict, list]:
    cfg, _ = EV.controller_config(EV.BASELINE, EV.FAMILY[name])
    runs = closed_loop(cfg, name, "lqg-exact", scenarios, mujoco=mujoco, baseline={})
    return {(r.scenario, r.simulator): r.error for r in runs}, runs


def row_cells(runs) -> dict:
    """evaluate's cells (ok / MISS against issue 21's targets) of one (controller, scenario, simulator)."""
    r0 = runs[0]
    return EV.Row(r0.plant, r0.controller, r0.scenario, r0.simulator, runs=list(runs)).cells()


COLUMNS = [c for c in EV.COLUMNS if c[0] != "points"]


def misses(runs) -> int:
    return sum(1 for r in runs for v in row_cells([r]).values() if v.endswith("MISS"))


def oks(runs) -> int:
    return sum(1 for r in runs for v in row_cells([r]).values() if v.endswith(" ok"))


def _dob(d) -> str:
    if d.kind != "dob" or d.config is None:
        return "-"
    g = d.config.data["controller"]["dob"]
    return f"{float(g['bandwidth']):.3g}, {float(g['damping']):.3g}, {d.scales.get('dob_margin', math.nan):+.3g}"


def markdown(chains: list, refs: dict, loops: dict, header=()) -> str:
    """The tables of docs/identification.md's "End to end" section."""
    L = list(header) + ([""] if header else [])
    L.append("| plant (guess) | identified I / J / K / Mgl (error) | 95 % box (half-width) | truth in the box | "
             "kind (box) | kind (+-30 %) | dob w_c [rad/s], damping, worst corner max Re(s) [1/s] (box / +-30 %) | "
             "excite / identify [s] |")
    L.append("|---|---|---|---|---|---|---|---|")
    for ch in chains:
        if ch.error:
            L.append(f"| {ch.plant} (x{ch.scale:g}) | failed: {ch.error} | | | | | | |")
            continue
        err = " / ".join(f"{100 * (ch.nominal[k] / ch.truth[k] - 1):+.2g} %" if ch.truth[k] else
                         f"{ch.nominal[k]:.2g} abs" for k in PARAMS)
        hw = " / ".join(f"{100 * (ch.ranges[k][1] - ch.ranges[k][0]) / 2 / ch.nominal[k]:.2g} %" if ch.nominal[k] > 0
                        else f"[{ch.ranges[k][0]:.2g}, {ch.ranges[k][1]:.2g}]" for k in PARAMS)
        cov = ch.covered()
        inside = "yes" if all(cov.values()) else "NO: " + ", ".join(k for k, v in cov.items() if not v)
        L.append(f"| {ch.plant} (x{ch.scale:g}) | {err} | {hw} | {inside} | {ch.designs['chain'].kind} | "
                 f"{ch.designs['ident +-30 %'].kind} | {_dob(ch.designs['chain'])} / "
                 f"{_dob(ch.designs['ident +-30 %'])} | "
                 f"{ch.seconds['excite']:.1f} / {ch.seconds['identify']:.1f} |")
    L.append("")
    for name in dict.fromkeys(ch.plant for ch in chains):
        L.append(f"#### {name}")
        L.append("")
        L.append("| controller | scenario | sim | " + " | ".join(h for _, h in COLUMNS) + " |")
        L.append("|" + "---|" * (3 + len(COLUMNS)))
        for label, runs in loops.get(name, {}).items():
            for r in runs:
                c = row_cells([r])
                L.append(f"| {label} | {r.scenario} | {r.simulator} | " + " | ".join(c[k] for k, _ in COLUMNS) + " |")
        L.append("")
        L.append("| controller | cells ok | cells MISS | lost links | faults + non-finite |")
        L.append("|---|---|---|---|---|")
        for label, runs in loops.get(name, {}).items():
            L.append(f"| {label} | {oks(runs)} | {misses(runs)} | {sum(r.lost for r in runs)} | "
                     f"{sum(r.faults + r.nonfinite for r in runs)} |")
        L.append("")
    return "\n".join(L) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="tools/chain_e2e.py", description=__doc__.split("\n\n")[0])
    ap.add_argument("--plant", action="append", default=None, choices=list(EV.FAMILY))
    ap.add_argument("--scale", action="append", type=float, default=None,
                    help="guess = truth x scale (default 1.3, 0.8)")
    ap.add_argument("--duration", type=float, default=60.0, help="the experiment [s] (default 60)")
    ap.add_argument("--quick", action="store_true", help="evaluate's quick scenarios (idle 0 and 3 s)")
    ap.add_argument("--no-mujoco", action="store_true")
    ap.add_argument("--out", help="write the tables (.md)")
    a = ap.parse_args(argv)
    names = a.plant or list(EV.FAMILY)
    scales = a.scale or [1.3, 0.8]
    scen = list(EV.QUICK_SCENARIOS if a.quick else EV.SCENARIOS)
    mujoco = not a.no_mujoco
    if mujoco:
        try:
            import mujoco as _m  # noqa: F401
        except ImportError:
            mujoco = False
    t_start = time.perf_counter()
    chains, refs, loops = [], {}, {}
    for name in names:
        base, lq = lqg_baseline(name, [s for s in scen if "+fr" in s], mujoco=mujoco)
        ref = reference_design(name)
        refs[name] = ref
        loops[name] = {}
        loops[name][f"design +-30 % at the truth ({ref.kind})"] = closed_loop(ref.config, name, "ref", scen,
                                                                            mujoco=mujoco, baseline=base)
        for s in scales:
            try:
                ch = identify_chain(name, s, duration=a.duration)
            except Exception as exc:   # a chain that breaks is a row of the table, with the reason
                ch = Chain(plant=name, scale=s, truth=truth_of(name)[1], error=f"{type(exc).__name__}: {exc}")
                chains.append(ch)
                print(f"{name} x{s:g}: {ch.error}", file=sys.stderr, flush=True)
                continue
            chains.append(ch)
            for label, d in ch.designs.items():
                if d.config is None:
                    print(f"{name} x{s:g} {label}: no configuration ({'; '.join(d.unmet)})", file=sys.stderr)
                    continue
                key = f"x{s:g} {label} ({d.kind})"
                loops[name][key] = closed_loop(d.config, name, key, scen, mujoco=mujoco, baseline=base)
            print(f"{name} x{s:g}: identified {ch.nominal}, ranges {ch.ranges}, covered {ch.covered()}; "
                  f"{time.perf_counter() - t_start:.0f} s", file=sys.stderr, flush=True)
        loops[name]["lqg-exact (ratio baseline)"] = lq
    cmd = "python tools/chain_e2e.py " + " ".join(argv if argv is not None else sys.argv[1:])
    from flexjoint import _lib
    text = markdown(chains, refs, loops, header=[
        f"`{cmd.strip()}` ({time.strftime('%Y-%m-%d %H:%M', time.gmtime())} UTC, library {_lib.version()}, "
        f"{time.perf_counter() - t_start:.0f} s wall time, one process)"])
    print(text, end="")
    if a.out:
        Path(a.out).write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
