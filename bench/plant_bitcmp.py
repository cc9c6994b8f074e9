"""Bit-identity of the defaults: simulate a few shipped configurations and save x, u, y_meas, theta_hat, z_hat
(run it with a base library and with this one, then compare the two npz files with np.array_equal).
    PYTHONPATH=python FLEXJOINT_LIBRARY=build/dev/libflexjoint.so python bench/plant_bitcmp.py out.npz
"""
import sys, numpy as np, flexjoint
out = sys.argv[1]
cfgs = {"default": {"simulation": {"duration": 5.0}},
        "recommended": "recommended", "hardware": "hardware", "lqg": "lqg",
        "open-noise-delay1": {"controller": {"kind": "open-loop"}, "simulation": {"duration": 5.0, "plant_substeps": 3},
                              "plant": {"encoder_counts_per_rev": 4096, "measurement_noise_std": 1e-3, "measurement_delay": 1},
                              "disturbance": {"kind": "sine", "amplitude": 0.5, "frequency": 3.0}}}
res = {}
for name, c in cfgs.items():
    cfg = flexjoint.Config.load(c).to_dict() if isinstance(c, str) else c
    if isinstance(c, str):
        cfg["simulation"]["duration"] = 5.0
    r = flexjoint.simulate(cfg)
    for k in ("x", "u", "y_meas", "theta_hat", "z_hat"):
        res[f"{name}.{k}"] = np.asarray(r[k])
np.savez(out, **res)
