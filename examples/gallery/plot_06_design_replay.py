"""
The firmware loop: ``flexjoint design``, then ``Controller.replay`` of a logged run
=======================================================================================

A firmware runs the controller alone: every period it reads the encoder, calls ``fj_ctrl_step`` once
and applies the torque (examples/c/firmware.c, plain C99, no heap; docs/cortex-m.md for the float
build). That C program cannot run in this gallery (it needs a compiler, and the Cortex-M build a
target); what can run is the same controller through the same C API:

1. ``flexjoint.design`` (``flexjoint design --I 0.8 --J 0.4 --K 4000 --Mgl 8``) chooses the kind and
   every gain for a joint from its four parameters and checks them over the uncertainty box; its
   TOML is the configuration the firmware is built with (the keys of ``fj_config``);
2. a run of that configuration is "logged" (``flexjoint.simulate``: the reading y_meas, the
   reference and the torque u the loop applied);
3. ``Controller.replay`` runs the logged readings through a fresh controller in one C call (n calls
   of ``fj_ctrl_step``): what the firmware would have commanded. It gives back the logged u.
"""
import matplotlib.pyplot as plt
import numpy as np

import flexjoint

design = flexjoint.design(0.8, 0.4, 4000.0, 8.0, n_random=2)
print(design.table())
toml = design.to_toml()
body = toml[toml.index("[simulation]"):]
print("\nthe configuration a firmware build would use (the design's TOML, without its comments):\n")
print(body)

# log a run: the design's configuration, the reference without the start-up transition (so that the
# reference the controller read is y_d itself, with its derivatives in closed form)
cfg = flexjoint.Config(design.config.data)
cfg.data["reference"]["transition_time"] = 0.0
cfg.data["simulation"]["duration"] = 6.0
log = flexjoint.simulate(cfg)
t = log.t
ref = cfg.data["reference"]
yd = np.zeros((5, t.size))
for a, w, p in zip(ref["amplitudes"], ref["frequencies"], ref["phases"]):
    s, c = a * np.sin(w * t + p), a * np.cos(w * t + p)
    for j, v in enumerate((s, c, -s, -c, s)):
        yd[j] += w ** j * v
with flexjoint.Controller(cfg) as ctrl:
    again = ctrl.replay(log.y_meas, *yd)
du = np.abs(again["u"] - log.u)
print(f"{design.kind}: replay of {t.size} logged samples: max |u_replay - u_logged| = {du.max():.3g} N m "
      f"(max |u| = {np.abs(log.u).max():.3g} N m)")

fig, ax = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
ax[0].plot(t, yd[0], "k--", lw=1, label="y_ref")
ax[0].plot(t, log.y_meas, lw=1.2, label="y_meas (logged)")
ax[0].set_ylabel("rad")
ax[0].legend(loc="upper right")
ax[0].set_title(f"a designed {design.kind} controller: logged run and its replay")
ax[1].plot(t, log.u, lw=1.5, label="u logged")
ax[1].plot(t, again["u"], ":", lw=1.5, label="u replayed")
ax[1].set_ylabel("u [N m]")
ax[1].legend(loc="upper right")
ax[2].plot(t, du, lw=1)
ax[2].set_ylabel("|u_replay - u_logged| [N m]")
ax[2].set_xlabel("t [s]")
fig.tight_layout()
