"""The known-model baseline (controller kind "lqg"): the C++ trajectory equals the independent
NumPy/SciPy reference of the same sampled algorithm (verification.lqg, gains from SciPy's DARE
solver and pole placement, not from the C++) to ~1e-9; qualitative properties on the issue-4
scenario; configuration errors name the key."""
import math

import numpy as np
import pytest

import flexjoint
from flexjoint.report import metrics
from verification.lqg import design
from verification.lqg.sampled import simulate_lqg_sampled

ISSUE4 = {
    "plant": {"x0": [0.5, 0.0, 0.0, 0.0], "encoder_counts_per_rev": 65536, "measurement_noise_std": 1e-4},
    "controller": {"kind": "lqg", "torque_limit": 20.0},
}

CASES = {
    "issue4-startup": dict(ISSUE4, simulation={"duration": 3.0}),
    "disturbance-payload-transition": {
        "simulation": {"duration": 3.0, "plant_substeps": 2},
        "plant": {"encoder_counts_per_rev": 4096, "measurement_noise_std": 1e-3, "noise_seed": 7},
        "reference": {"amplitudes": [1.0, 0.5], "frequencies": [1.0, 2.3], "phases": [0.0, 0.3],
                      "transition_time": 0.3},
        "disturbance": {"kind": "sine", "amplitude": 0.5, "frequency": 3.0},
        "plant_change": [{"t": 1.5, "Mgl": 7.5}],
        "controller": {"kind": "lqg", "bandwidth": 20.0, "observer_bandwidth": 40.0, "torque_limit": 8.0},
    },
    "no-limit-500Hz": {"simulation": {"duration": 3.0, "dt": 2e-3},
                       "controller": {"kind": "lqg", "bandwidth": 8.0, "observer_bandwidth": 25.0}},
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_cpp_equals_the_numpy_reference(name):
    cfg = CASES[name]
    run = flexjoint.simulate(cfg)
    ref = simulate_lqg_sampled(cfg)
    assert ref["n_valid"] == len(run.t) and np.isnan(run.diverged_at)
    scale = max(1.0, float(np.abs(ref["x"]).max()))
    assert np.abs(run.x - ref["x"]).max() <= 1e-9 * scale
    assert np.abs(run.u - ref["u"]).max() <= 1e-8 * max(1.0, float(np.abs(ref["u"]).max()))
    np.testing.assert_array_equal(run.flags, ref["flags"])
    np.testing.assert_allclose(run.y_meas, ref["y_meas"], rtol=0, atol=1e-9)


def test_design_is_stable_and_places_the_poles():
    for dt in (5e-4, 1e-3, 2e-3):
        for w, wo in ((5.0, 14.0), (12.0, 14.0), (20.0, 60.0), (40.0, 120.0)):
            d = design(dt, 1.0, 1.0, 40.0, 5.0, w, wo)
            for rung in range(len(d.feedback)):
                assert np.abs(d.closed_loop_eigenvalues(rung)).max() < 1.0
            # the plant poles sit on the Butterworth circle of radius w
            acl = d.phi[:4, :4] - np.outer(d.gu[:4], d.feedback[0])
            np.testing.assert_allclose(np.abs(np.log(np.linalg.eigvals(acl))) / dt, w, rtol=1e-6)
            # the Kalman filter's poles approach the Butterworth radius wo
            obs = (np.eye(5) - np.outer(d.kalman, np.eye(5)[0])) @ d.phi
            radius = np.abs(np.log(np.linalg.eigvals(obs))) / dt
            assert np.all(np.abs(radius / wo - 1.0) < 0.35), radius


def test_issue4_scenario_tracks_with_bounded_input_and_no_nan():
    run = flexjoint.simulate(dict(ISSUE4))
    assert np.isnan(run.diverged_at)
    assert np.all(np.isfinite(run.u)) and np.abs(run.u).max() <= 20.0
    e = run.x[:, 0] - run.y_ref
    assert metrics.max_abs_error_after(run.t, e, 2.5) < 0.01
    assert metrics.rms_error_window(run.t, e, 10.0, 20.0) < 2e-4
    # the limit is hit only during the start from the unknown x(0)
    sat = (run.flags & flexjoint._lib.FLAG_SATURATED) != 0
    assert not sat[run.t >= 3.0].any()
    assert np.all(np.isfinite(run.z_hat))


def test_shipped_config_runs():
    cfg = flexjoint.Config.load("lqg")
    assert cfg.data["controller"]["kind"] == "lqg"
    run = flexjoint.simulate(cfg)
    assert np.isnan(run.diverged_at)


@pytest.mark.parametrize("key, value, words", [
    ("bandwidth", 0.0, "controller.bandwidth must be > 0"),
    ("bandwidth", 5000.0, "controller.bandwidth = 5000 rad/s is above 1/dt"),
    ("observer_bandwidth", -1.0, "controller.observer_bandwidth must be > 0"),
    ("observer_bandwidth", math.inf, "controller.observer_bandwidth must be finite"),
])
def test_bad_values_are_rejected_with_the_key(key, value, words):
    with pytest.raises(flexjoint.FlexjointError, match=words.replace("(", r"\(")):
        flexjoint.simulate({"controller": {"kind": "lqg", key: value}, "simulation": {"duration": 0.1}})


def test_bandwidth_type_error_names_the_key():
    with pytest.raises(flexjoint.ConfigError, match="controller.bandwidth"):
        flexjoint.simulate({"controller": {"kind": "lqg", "bandwidth": "fast"}})


def test_check_gains_reports_the_lqg_design():
    from flexjoint.report.theorem import check_gains
    r = check_gains(flexjoint.Config.load("lqg"))
    assert r["max_real_eigenvalue"] < 0
    text = " ".join(r["explanations"])
    assert "Butterworth circle of radius 12" in text and "stable" in text
