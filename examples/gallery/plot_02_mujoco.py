"""
``flexjoint.Controller`` stepped against a MuJoCo model
===========================================================

``flexjoint.integrations.mujoco`` writes an MJCF model of the flexible joint from the configuration
(link and rotor on hinges, a fixed tendon of stiffness K, the link's mass and centre of mass giving
Mgl, gravity on). ``MujocoPlant`` steps it over one control period with u held; here the loop is
written out: per sample, read q1, step ``flexjoint.Controller`` (the recommended ADSC) with the
reference, apply u. The reference is y_d = 0.5 (1 - cos t) rad from rest.

Needs the ``mujoco`` extra (``pip install 'flexjoint[mujoco]'``); without it this page says so and
shows no figure. examples/mujoco/flexjoint_mujoco.py is the command-line version.
"""
import matplotlib.pyplot as plt
import numpy as np

import flexjoint

try:
    import mujoco
    from flexjoint.integrations import mujoco as fjm
except ImportError as exc:   # the extra is not installed where the site was built
    fjm = None
    print(f"skipped: the mujoco extra is not installed ({exc})")

if fjm is not None:
    cfg = flexjoint.Config.load("recommended", ["plant.x0=[0.0, 0.0, 0.0, 0.0]", "simulation.duration=6.0"])
    dt = cfg.data["simulation"]["dt"]
    t = np.arange(int(round(6.0 / dt)) + 1) * dt
    y_ref, y_ref_dot = 0.5 * (1 - np.cos(t)), 0.5 * np.sin(t)
    plant = fjm.MujocoPlant(cfg)                       # MuJoCo, RK4, one step per period
    q1, u = np.empty_like(t), np.empty_like(t)
    with flexjoint.Controller(cfg) as ctrl:
        for k in range(len(t)):
            q1[k] = plant.x[0]                         # the reading (exact here: no encoder model)
            u[k] = ctrl.step(q1[k], y_ref[k], y_ref_dot[k])
            plant.step(u[k])                           # u held over one period
    e = q1 - y_ref
    print(f"MuJoCo {mujoco.__version__}: max |q1 - y_ref| after 3 s = {np.abs(e[t >= 3]).max():.3g} rad, "
          f"max |u| = {np.abs(u).max():.3g} N m")

    fig, ax = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
    ax[0].plot(t, y_ref, "k--", lw=1, label="y_ref")
    ax[0].plot(t, q1, lw=1.2, label="q1 (MuJoCo)")
    ax[0].set_ylabel("rad")
    ax[0].legend(loc="upper right")
    ax[0].set_title("flexjoint.Controller (ADSC) on the MuJoCo flexible joint")
    ax[1].plot(t, u, lw=1)
    ax[1].set_ylabel("u [N m]")
    ax[1].set_xlabel("t [s]")
    fig.tight_layout()
