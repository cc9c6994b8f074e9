"""
python-control: the margins of the linearized loop
======================================================

``flexjoint.control`` (= ``flexjoint.integrations.control``) gives the configured controller and the
sampled plant as discrete-time ``control.NonlinearIOSystem`` objects whose state is the library's own
(docs/integrations.md). Linearized about rest (y_ref = 0), the loop broken at the torque u gives the
loop transfer L(z) = -C(z) P(z) (C: y -> u of the controller, P: u -> q1 of the plant), and with it
the gain and phase margins (red: the plant's undamped modes), here for the DSC baseline (full state: C reads q1, q1', q2, q2') at
1 kHz. The linearization is finite differences of the real library step, not a model of it.

Needs the ``control`` extra (``pip install 'flexjoint[control]'``); without it this page says so and
shows no figure.
"""
import matplotlib.pyplot as plt
import numpy as np

try:
    import control
    import flexjoint.control as fjc
except ImportError as exc:   # the extra is not installed where the site was built
    control = None
    print(f"skipped: the control extra (python-control) is not installed ({exc})")

if control is not None:
    cfg = {"controller": {"kind": "dsc", "filter_time_constants": [0.02] * 3}, "plant": {"x0": [0.0] * 4}}
    plant = fjc.plant_system(cfg)
    ctrl = fjc.controller_system(cfg)
    n_in = len(fjc.controller_inputs(cfg))
    print("controller inputs:", fjc.controller_inputs(cfg))
    # the controller at rest: a few steps with zero readings and reference (its filters settle at 0)
    xc = np.array(ctrl.x0, dtype=float)
    zero = np.zeros(n_in)
    for _ in range(3):
        xc = ctrl.dynamics(0.0, xc, zero)
    C = control.linearize(ctrl, xc, zero)                 # inputs: the state (4) and the reference
    P = control.linearize(plant, np.zeros(4), [0.0])      # input u, outputs the state
    # break the loop at u: u -> plant state -> controller's state inputs -> -u
    Cx = control.ss(C.A, C.B[:, :4], C.C, C.D[:, :4], C.dt)
    L = -control.series(P, Cx)                             # -C(z) P(z), one input, one output
    # The plant has no damping: linearized about rest its two modes are on the unit circle (eig of P.A),
    # where L(e^{jwT}) is infinite. The margins are read on the frequency response above them.
    w_modes = np.abs(np.angle(P.poles())) / C.dt
    print("open-loop plant modes [rad/s]:", np.round(np.unique(np.round(w_modes, 6)), 3))
    w = np.logspace(np.log10(1.5 * w_modes.max()), np.log10(0.999 * np.pi / C.dt), 3000)
    gm, pm, _, wpc, wgc, _ = control.stability_margins(control.frd(L, w))
    gm_text = (f"gain margin {20 * np.log10(gm):.1f} dB at {wpc:.3g} rad/s" if np.isfinite(gm) else
               "no phase crossover below the Nyquist frequency (gain margin infinite)")
    print(f"above {1.5 * w_modes.max():.3g} rad/s: phase margin {pm:.1f} deg at {wgc:.3g} rad/s, {gm_text}")
    cl = control.feedback(P, Cx, sign=+1)                  # the closed loop's linearization, for comparison
    lam = np.linalg.eigvals(cl.A)
    lam = lam[(np.abs(lam) > 1e-9) & (np.abs(lam - 1) > 1e-9)]   # the discrete entries (0) and constants (1)
    print(f"closed loop: max |eig| = {np.abs(lam).max():.6f} (< 1: stable), "
          f"slowest mode s = {np.log(lam[np.argmax(np.abs(lam))].astype(complex)) / C.dt:.3g} 1/s")

    w = np.logspace(-1, np.log10(0.999 * np.pi / C.dt), 600)
    resp = control.frequency_response(L, w)
    mag, phase = np.abs(resp.complex), np.angle(resp.complex, deg=True)
    fig, ax = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    ax[0].loglog(w, mag)
    ax[0].axhline(1.0, color="0.5", lw=0.8, ls=":")
    ax[0].set_ylabel("|L|")
    ax[0].set_title(f"loop at u, DSC, linearized: phase margin {pm:.1f} deg at {wgc:.3g} rad/s")
    for a in ax:
        for wm in w_modes:
            a.axvline(wm, color="r", lw=0.6, ls=":")
    ax[1].semilogx(w, phase, ".", ms=1.5)
    ax[1].axhline(-180.0, color="0.5", lw=0.8, ls=":")
    ax[1].set_ylabel("phase [deg]")
    ax[1].set_xlabel("omega [rad/s]")
    fig.tight_layout()
