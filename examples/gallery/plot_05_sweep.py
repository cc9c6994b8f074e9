"""
A small sweep: the DSC filter bandwidth against measurement noise
=====================================================================

``flexjoint.sweep`` runs a grid of configurations (a spec: a base configuration, axes of keys and
the metrics of each run; the README's section on sweeps) on threads, every run in the library, one
row per run. ``flexjoint.sweep(spec)`` gives a pyarrow table (the ``sweep`` extra) and writes Parquet
with ``out=``; ``flexjoint.sweep.run_rows(spec)``, used here, gives the same rows, bit for bit, as a
list of dicts, in memory and without pyarrow. Here the recommended ADSC with its three filter time constants scaled together by
0.7 .. 1.4, crossed with two levels of measurement noise: ten runs of 8 s, in memory (no output
folder). Wide filters (small scale) pass more of the noise to u; with the larger noise, narrower
filters track better too. (Further out, at 0.5 and 2, this 8 s run loses the track: rms errors of
1-5 rad; the shipped spec ``tradeoff_filter_bandwidth`` covers 0.25 .. 4 over 20 s.)
"""
import time

import matplotlib.pyplot as plt
import numpy as np

import flexjoint

tau = np.array([0.0111021, 0.017592, 0.0109256])   # the recommended configuration's tau2..tau4 [s]
scales = [0.7, 0.85, 1.0, 1.2, 1.4]
spec = {
    "description": "gallery: filter bandwidth x noise",
    "base": "recommended",
    "set": {"simulation.duration": 8.0},
    "zip": {f"controller.filter_time_constants[{i}]": [float(s * tau[i]) for s in scales] for i in range(3)},
    "grid": {"plant.measurement_noise_std": [1e-4, 1e-3]},
    "metrics": {"rms_error": {"from": 4.0, "to": 8.0}, "u_hf_rms": {"from": 4.0, "to": 7.5}},
}
t0 = time.perf_counter()
rows = flexjoint.sweep.run_rows(spec, workers=2)          # two threads
print(f"{len(rows)} runs in {time.perf_counter() - t0:.2f} s on 2 threads; status: "
      f"{sorted({r['status'] for r in rows})}")

fig, ax = plt.subplots(1, 2, figsize=(9, 4))
for noise in (1e-4, 1e-3):
    sel = [r for r in rows if r["plant.measurement_noise_std"] == noise]
    s = [r["controller.filter_time_constants[0]"] / tau[0] for r in sel]
    ax[0].semilogy(s, [r["rms_error"] for r in sel], "o-", label=f"noise {noise:g} rad")
    ax[1].semilogy(s, [r["u_hf_rms"] for r in sel], "o-", label=f"noise {noise:g} rad")
    for r, si in zip(sel, s):
        print(f"noise {noise:g} rad, filters x {si:.2g}: rms error {r['rms_error']:.3g} rad, "
              f"u high-frequency rms {r['u_hf_rms']:.3g} N m")
for a, name in zip(ax, ("rms(q1 - y_ref) 4..8 s [rad]", "high-frequency rms(u) [N m]")):
    a.set_xscale("log", base=2)
    a.set_xticks(sorted(set(s)), [f"{v:.2g}" for v in sorted(set(s))])  # the swept scales, readable
    a.xaxis.set_minor_locator(plt.NullLocator())
    a.set_xlabel("filter time constants / recommended")
    a.set_title(name)
    a.legend()
fig.tight_layout()
