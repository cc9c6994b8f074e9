"""flexjoint's controller driving a MuJoCo model of the flexible joint.

The MJCF model is generated from the configuration
(flexjoint.integrations.mujoco.model_xml: link and rotor on hinges, a fixed
tendon of stiffness K, link mass and centre of mass giving Mgl, gravity on);
MuJoCo steps it at 1 kHz (RK4, one step per control period unless --timestep
says otherwise) while flexjoint.Controller reads q1 and returns the torque,
held over the period. Plots the tracking and the torque.

    python examples/mujoco/flexjoint_mujoco.py                      # recommended config, plot
    python examples/mujoco/flexjoint_mujoco.py --config my.toml --out run.png
    python examples/mujoco/flexjoint_mujoco.py --xml model.xml      # just write the MJCF

Needs `pip install 'flexjoint[mujoco]'`.
"""
from __future__ import annotations

import argparse
import sys

import numpy as np


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--config", default="recommended",
                    help="TOML file or shipped name (default: recommended, the practical ADSC configuration)")
    ap.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE", help="override a key")
    ap.add_argument("--duration", type=float, default=None, help="s (default: simulation.duration)")
    ap.add_argument("--integrator", default="RK4", help="MuJoCo integrator: RK4, Euler, implicit, implicitfast")
    ap.add_argument("--timestep", type=float, default=None,
                    help="MuJoCo step [s], a divisor of simulation.dt (default dt / plant_substeps)")
    ap.add_argument("--out", default="mujoco_tracking.png", help="figure (png/pdf/svg)")
    ap.add_argument("--npz", default=None, help="also save the arrays")
    ap.add_argument("--xml", default=None, help="write the MJCF model to this file and exit")
    args = ap.parse_args(argv)

    try:
        import flexjoint
        from flexjoint.integrations import mujoco as fjm
    except ImportError as exc:
        print(f"flexjoint_mujoco: {exc}", file=sys.stderr)
        return 2
    try:
        cfg = flexjoint.Config.load(args.config, args.set)
        if args.xml:
            with open(args.xml, "w") as fh:
                fh.write(fjm.model_xml(cfg, timestep=args.timestep, integrator=args.integrator))
            print(f"wrote {args.xml}")
            return 0
        run = fjm.run_closed_loop(cfg, duration=args.duration, timestep=args.timestep,
                                  integrator=args.integrator)
    except (flexjoint.FlexjointError, ValueError, OSError) as exc:
        print(f"flexjoint_mujoco: {exc}", file=sys.stderr)
        return 2

    t, q1, u, yd = run["t"], run["x"][:, 0], run["u"], run["y_ref"]
    e = q1 - yd
    late = t >= 3.0
    print(f"{cfg.data['controller']['kind']} on MuJoCo ({args.integrator}), {t[-1]:g} s at "
          f"{1.0 / cfg.data['simulation']['dt']:g} Hz: max abs(q1 - y_ref) after 3 s = "
          f"{np.abs(e[late]).max() if late.any() else float('nan'):.3g} rad, max abs(u) = {np.abs(u).max():.3g} N m, "
          f"rejected readings: {int(np.count_nonzero(run['status'] > 0))}")
    if args.npz:
        np.savez(args.npz, **run)

    import matplotlib
    matplotlib.use("Agg")            # the figure goes to a file
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
    ax[0].plot(t, yd, "k--", lw=1, label="y_ref")
    if np.any(run["y_ref_controller"] != yd):
        ax[0].plot(t, run["y_ref_controller"], "g:", lw=1, label="controller's reference (start-up transition)")
    ax[0].plot(t, q1, lw=1.2, label="q1 (MuJoCo)")
    ax[0].set_ylabel("rad")
    ax[0].legend(loc="upper right")
    ax[0].set_title("flexjoint.Controller on the MuJoCo flexible joint")
    ax[1].semilogy(t, np.maximum(np.abs(e), 1e-9), lw=1)
    ax[1].axhline(0.01, color="r", lw=0.8, ls=":", label="0.01 rad")
    ax[1].axvline(3.0, color="0.5", lw=0.8, ls=":")
    ax[1].set_ylabel("abs(q1 - y_ref) [rad]")
    ax[1].legend(loc="upper right")
    ax[2].plot(t, u, lw=1)
    ax[2].set_ylabel("u [N m]")
    ax[2].set_xlabel("t [s]")
    fig.tight_layout()
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
