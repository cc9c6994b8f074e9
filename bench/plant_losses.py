"""Step cost of fj_sim_run with and without the plant's losses (friction, damping, torque lag;
docs/plant.md): medians of repeated 20 s runs (20,001 samples, one Simulation.run = one fj_sim_run
call each, every signal recorded), per configuration, side by side. A timing on a shared machine:
read the ratio, not the absolute numbers.

    PYTHONPATH=python FLEXJOINT_LIBRARY=build/dev/libflexjoint.so python bench/plant_losses.py [--repeats 15]
"""
from __future__ import annotations

import argparse
import json
import statistics
import time

import flexjoint

LOSSES = {"link_viscous_friction": 0.1, "motor_viscous_friction": 0.1, "motor_coulomb_friction": 0.2,
          "transmission_damping": 0.05, "torque_lag": 0.001}
CASES = {
    "open-loop": {"controller": {"kind": "open-loop"}},
    "hardware": "hardware",
}


def _config(base, losses: bool, substeps: int) -> dict:
    cfg = flexjoint.Config.load(base).to_dict() if isinstance(base, str) else flexjoint.Config(base).to_dict()
    cfg["simulation"]["plant_substeps"] = substeps
    if losses:
        cfg["plant"].update(LOSSES)
    return cfg


def _median_ns_per_step(cfg: dict, repeats: int) -> float:
    with flexjoint.Simulation(cfg) as sim:
        n = 20001
        times = []
        for _ in range(repeats + 2):
            sim.reset()
            t0 = time.perf_counter_ns()
            sim.run(n)
            times.append((time.perf_counter_ns() - t0) / n)
        return statistics.median(times[2:])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=15)
    args = ap.parse_args(argv)
    rows = []
    for name, base in CASES.items():
        for substeps in (1, 4):
            plain = _median_ns_per_step(_config(base, False, substeps), args.repeats)
            lossy = _median_ns_per_step(_config(base, True, substeps), args.repeats)
            rows.append({"case": name, "plant_substeps": substeps, "ns_per_step_plain": plain,
                         "ns_per_step_losses": lossy, "ratio": lossy / plain})
    print("| case | substeps | ns/step, no losses | ns/step, losses | ratio |\n|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['case']} | {r['plant_substeps']} | {r['ns_per_step_plain']:.0f} | {r['ns_per_step_losses']:.0f} "
              f"| {r['ratio']:.2f} |")
    print(json.dumps(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
