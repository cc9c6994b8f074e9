"""The C++ loop is the algorithm its headers document: the NumPy
re-implementation (python/tests/verification/sampled.py) of the same sampled-data algorithm
gives the same trajectory to ~1e-9 (floating-point rounding only)."""
import numpy as np
import pytest

import flexjoint
from verification.sampled import simulate_sampled

CASES = {
    "open-loop": {"controller": {"kind": "open-loop"}},
    "backstepping": {"controller": {"kind": "backstepping"}},
    "dsc": {"controller": {"kind": "dsc", "filter_time_constants": [0.02, 0.03, 0.05]}},
    "adsc": {"controller": {"kind": "adsc", "filter_time_constants": [0.005] * 3}},
    "adsc-everything": {
        "controller": {"kind": "adsc", "filter_time_constants": [0.006, 0.005, 0.005], "leakage": 0.01,
                       "theta0": [1.0, 0.1, 4.0, 0.02], "robust_term": 0.05},
        "reference": {"amplitudes": [1.0, 0.5], "frequencies": [1.0, 2.3], "phases": [0.0, 0.3]},
        "disturbance": {"kind": "sine", "amplitude": 0.5, "frequency": 3.0},
        "plant_change": [{"t": 3.0, "Mgl": 7.5}, {"t": 6.0, "K": 35.0, "J": 1.2}],
        "simulation": {"plant_substeps": 3},
    },
    "adsc-practical": {
        "controller": {"kind": "adsc", "filter_time_constants": [0.005] * 3, "torque_limit": 20.0,
                       "theta0": [3.0, 0.1875, 7.5, 0.0375], "kfilter_init": "rest",
                       "theta_bounds": [[1.0, 4.0], [0.0625, 0.25], [2.5, 10.0], [0.0125, 0.05]]},
        "plant": {"encoder_counts_per_rev": 65536, "measurement_noise_std": 1e-4, "noise_seed": 42,
                  "measurement_delay": 1},
        "reference": {"transition_time": 0.3},
    },
    "dsc-limited": {"controller": {"kind": "dsc", "filter_time_constants": [0.01] * 3, "torque_limit": 30.0},
                    "reference": {"transition_time": 0.2}},
    "backstepping-transition": {"controller": {"kind": "backstepping"}, "reference": {"transition_time": 0.2},
                                "plant": {"encoder_counts_per_rev": 4096}},
    "dsc-losses": {"controller": {"kind": "dsc", "filter_time_constants": [0.01] * 3},
                   "plant": {"link_viscous_friction": 0.1, "motor_viscous_friction": 0.2,
                             "transmission_damping": 0.3, "torque_lag": 0.002, "motor_coulomb_friction": 0.3,
                             "measurement_delay": 3, "encoder_counts_per_rev": 65536},
                   "simulation": {"plant_substeps": 2}},
    "dsc-step-disturbance": {"controller": {"kind": "dsc", "filter_time_constants": [0.01] * 3},
                             "disturbance": {"kind": "step", "amplitude": 1.0, "step_time": 2.0005},
                             "simulation": {"dt": 2e-3}},
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_numpy_mirror_matches_cpp(name):
    cfg = {**CASES[name]}
    cfg["simulation"] = {**cfg.get("simulation", {}), "duration": 8.0}
    a = flexjoint.simulate(cfg)
    b = simulate_sampled(cfg)
    assert a.n_valid == b["n_valid"] == len(a.t)
    # Rounding differences (~1e-16) are amplified by the closed loop's gains;
    # the tolerance is relative to each signal's magnitude.
    np.testing.assert_array_equal(a.flags, b["flags"])
    for key in ("x", "u", "y_meas", "z_hat", "z_hat_true_params", "theta_hat"):
        ca, cb = a[key], b[key]
        if np.isnan(ca).all():
            assert np.isnan(cb).all(), key
            continue
        scale = 1.0 + np.abs(cb).max(axis=0)
        assert np.all(np.abs(ca - cb).max(axis=0) <= 1e-9 * scale), (key, np.abs(ca - cb).max(axis=0) / scale)
    np.testing.assert_array_equal(a.t, b["t"])


def test_numpy_mirror_matches_cpp_divergence():
    # The printed design diverges; both stop at the same sample.
    cfg = {"simulation": {"duration": 3.0}}
    a = flexjoint.simulate(cfg)
    b = simulate_sampled(cfg)
    assert a.n_valid == b["n_valid"] < len(a.t)
    assert a.diverged_at == b["diverged_at"]
    n = a.n_valid - 200  # compare well before the blow-up
    np.testing.assert_allclose(a.x[:n], b["x"][:n], rtol=1e-7, atol=1e-9)
