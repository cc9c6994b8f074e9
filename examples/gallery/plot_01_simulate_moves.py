"""
A closed loop with ``flexjoint.simulate``: ADSC and LQG on a move
=====================================================================

``flexjoint.simulate`` runs the plant (eq. 1) and the controller in the library, one C call for the
whole run. The reference is a move (``reference.kind = "moves"``, docs/trajectories.md): from rest,
the joint at rest at 0 (``plant.x0``), after an idle start of 1 s, to 1 rad and back with the degree-9 rest-to-rest profile, each move
limited to 2 rad/s. The shipped configurations ``recommended`` (the practical ADSC) and ``lqg`` run
the same move on the same plant, with the measurement noise and the encoder of the configuration.

What it shows (the numbers printed below are this build's): lqg, which reads y_d and its derivatives
up to the 4th (the flatness feedforward), follows the move within a fraction of a milliradian; the
recommended ADSC, tuned on the paper's sine references and reading only y_d and y_d', leaves about
0.15 rad during the moves and reaches the torque limit. (``flexjoint design``, the last example,
chooses a controller for a joint and checks it on a move.)
"""
import matplotlib.pyplot as plt
import numpy as np

import flexjoint

moves = {"reference.kind": '"moves"', "reference.start": "0.0", "reference.initial_hold": "1.0",
         "reference.move_targets": "[1.0, 0.0]", "reference.move_dwells": "[1.0, 1.0]",
         "reference.max_velocity": "2.0", "simulation.duration": "6.0", "plant.x0": "[0.0, 0.0, 0.0, 0.0]"}
runs = {}
for name in ("recommended", "lqg"):
    cfg = flexjoint.Config.load(name, [f"{k}={v}" for k, v in moves.items()])
    runs[name] = (cfg.data["controller"]["kind"], flexjoint.simulate(cfg))

fig, ax = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
first = runs["recommended"][1]
ax[0].plot(first.t, first.y_ref, "k--", lw=1, label="y_ref (moves)")
for name, (kind, run) in runs.items():
    e = run.x[:, 0] - run.y_ref
    print(f"{name:12s} ({kind}): max |q1 - y_ref| = {np.abs(e).max():.3g} rad, "
          f"max |u| = {np.abs(run.u).max():.3g} N m")
    ax[0].plot(run.t, run.x[:, 0], lw=1.2, label=f"q1, {name}")
    ax[1].plot(run.t, e, lw=1, label=name)
    ax[2].plot(run.t, run.u, lw=1, label=name)
ax[0].set_ylabel("rad")
ax[0].legend(loc="upper right")
ax[1].set_ylabel("q1 - y_ref [rad]")
ax[1].legend(loc="upper right")
ax[2].set_ylabel("u [N m]")
ax[2].set_xlabel("t [s]")
ax[0].set_title("flexjoint.simulate: a move, two controllers")
fig.tight_layout()
