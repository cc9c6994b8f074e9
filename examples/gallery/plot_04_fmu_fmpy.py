"""
An FMU exported and run in FMPy
===================================

``flexjoint export-fmu`` (``flexjoint.integrations.fmi.export_fmu`` from Python) writes an FMI 2.0
Co-Simulation FMU of the closed loop (docs/interop.md): the model description generated from the key
table, every key a parameter, and the FMU binary built with the library. Here the recommended
configuration is exported to a temporary folder, FMPy's ``simulate_fmu`` runs it, and the result is
compared with ``flexjoint.simulate`` of the same configuration, sample by sample.

Needs FMPy (``pip install 'flexjoint[fmi]'``) and the FMU binary ``flexjoint_fmu.so`` (installed with
the package, or ``FLEXJOINT_FMU_BINARY``, or the build beside ``FLEXJOINT_LIBRARY``); without either
this page says so and shows no figure.
"""
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

import flexjoint
from flexjoint.integrations import fmi

try:
    import fmpy
except ImportError as exc:   # the extra is not installed where the site was built
    fmpy = None
    print(f"skipped: the fmi extra (FMPy) is not installed ({exc})")
binary = None
if fmpy is not None:
    try:
        binary = fmi.binary_path()
    except flexjoint.FlexjointError as exc:   # a site built without the FMU target
        print(f"skipped: no FMU binary ({exc})")

if binary is not None:
    cfg = flexjoint.Config.load("recommended", ["simulation.duration=5.0"])
    dt = cfg.data["simulation"]["dt"]
    with tempfile.TemporaryDirectory() as tmp:
        path = fmi.export_fmu(Path(tmp) / "flexjoint_closed_loop.fmu", "closed-loop", cfg)
        print(f"exported {path.name} ({path.stat().st_size / 1e3:.0f} kB), binary {binary.name}")
        res = fmpy.simulate_fmu(str(path), stop_time=5.0, output_interval=dt, step_size=dt,
                                output=["q1", "u", "y_ref"])
    run = flexjoint.simulate(cfg)
    n = min(len(res), len(run.t))
    dq = np.abs(res["q1"][:n] - run.x[:n, 0]).max()
    du = np.abs(res["u"][:n] - run.u[:n]).max()
    print(f"FMPy {fmpy.__version__}: {len(res)} samples; FMU vs flexjoint.simulate: max |dq1| = {dq:.3g} rad, "
          f"max |du| = {du:.3g} N m")

    fig, ax = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
    ax[0].plot(res["time"], res["y_ref"], "k--", lw=1, label="y_ref")
    ax[0].plot(res["time"], res["q1"], lw=1.2, label="q1 (FMU in FMPy)")
    ax[0].plot(run.t, run.x[:, 0], ":", lw=1.5, label="q1 (flexjoint.simulate)")
    ax[0].set_ylabel("rad")
    ax[0].legend(loc="upper right")
    ax[0].set_title("the closed-loop FMU in FMPy and flexjoint.simulate")
    ax[1].plot(res["time"], res["u"], lw=1)
    ax[1].set_ylabel("u [N m]")
    ax[1].set_xlabel("t [s]")
    fig.tight_layout()
