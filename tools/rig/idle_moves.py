"""The aof's hardware configuration on the rig (RK4 with 4 substeps, 65536-count encoder, 1e-4 rad noise):
idle starts of 0 / 3 / 10 s, then three fastest moves (50 % of the limit), plants off nominal, friction,
an infeasible move (docs/hardware.md, "Idle starts ..."). One JSON line per case.

    python -m tools.rig.idle_moves [all|idle|friction|infeasible]
"""
import json
import sys
import warnings

import numpy as np

from .moves import PL, fastest_T, hw_cfg, metrics_moves
from .plant import Moves, fj_controller, plant_vec, run

warnings.filterwarnings("ignore")
q = PL["paper"]; nomv = plant_vec(1, 1, 40, 5); T = fastest_T(nomv, 1.0, 10.0)
def go(truth, ref, dur, cfg=None):
    cfg = cfg or hw_cfg(q, 20, unc=0.35)
    st = fj_controller(cfg)
    r = run(st, truth, ref, dur, limit=20)
    return metrics_moves(r, ref, 20)
rows = []
corners = {"nominal": (1, 1, 1, 1), "K x0.7": (1, 1, 0.7, 1), "K x1.3": (1, 1, 1.3, 1),
           "heavy-soft": (1.3, 1.3, 0.7, 1.3), "light-stiff": (0.7, 0.7, 1.3, 0.7)}
which = sys.argv[1] if len(sys.argv) > 1 else "all"
if which in ("all", "idle"):
    for idle in (0.0, 3.0, 10.0):
        for name, (fI, fJ, fK, fM) in corners.items():
            truth = plant_vec(fI, fJ, 40 * fK, 5 * fM)
            ref = Moves(0.0, [1.0, 0.0, 1.0], [T, T, T], [idle, 3.0, 3.0, 3.0])
            m = go(truth, ref, idle + 3 * T + 9)
            print(json.dumps({"case": f"idle {idle:g} s, {name}", **{k: (round(v, 4) if isinstance(v, float) else v) for k, v in m.items()}}), flush=True)
if which in ("all", "friction"):
    for lab, kw in (("Coulomb 0.2 N m", dict(Fc=0.2, vc=1e-3)), ("motor viscous 0.1", dict(b2=0.1)), ("Coulomb 0.2 + viscous 0.1", dict(Fc=0.2, b2=0.1))):
        truth = plant_vec(1, 1, 40, 5, **kw)
        ref = Moves(0.0, [1.0, 0.0, 1.0], [T, T, T], [3.0, 3.0, 3.0, 3.0])
        m = go(truth, ref, 3 + 3 * T + 9)
        print(json.dumps({"case": f"idle 3 s, {lab}", **{k: (round(v, 4) if isinstance(v, float) else v) for k, v in m.items()}}), flush=True)
if which in ("all", "infeasible"):
    truth = plant_vec(1, 1, 40, 5)
    ref = Moves(0.0, [1.0, 0.0], [0.5, T], [3.0, 6.0, 4.0])
    cfg = hw_cfg(q, 20, unc=0.35); st = fj_controller(cfg)
    r = run(st, truth, ref, 3 + 0.5 + 6 + T + 4, limit=20)
    m = metrics_moves(r, ref, 20)
    t = r["t"]; e = r["x"][:, 0] - r["yd"][:, 0]
    w2 = t >= 3 + 0.5 + 6  # the second (feasible) move and after
    print(json.dumps({"case": "infeasible 0->1 rad in 0.5 s after 3 s idle, then a feasible move back",
                      "lost": m.get("lost"), "max_e_second_move_on": round(float(np.max(np.abs(e[w2]))), 4),
                      "e_final": round(float(abs(e[-1])), 5), "residual": m.get("residual")}), flush=True)
