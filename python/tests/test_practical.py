"""Issue 4 features from Python: torque limit, projection, measurement
realism, start-up transition; qualitative properties under noise."""
import numpy as np
import pytest

import flexjoint
from flexjoint import ConfigError, FlexjointError
from flexjoint.config import theta_bounds_from_ranges

THETA = np.array([2.0, 0.125, 5.0, 0.025])


def practical(**controller):
    return {"simulation": {"duration": 6.0},
            "plant": {"encoder_counts_per_rev": 65536, "measurement_noise_std": 1e-4, "noise_seed": 3},
            "reference": {"transition_time": 0.3},
            "controller": {"kind": "adsc", "filter_time_constants": [0.005] * 3, "torque_limit": 20.0,
                           "theta0": list(1.5 * THETA), "theta_bounds": [[0.5 * v, 2.0 * v] for v in THETA],
                           **controller}}


def test_limit_and_bounds_hold_and_nothing_is_nan_under_noise():
    run = flexjoint.simulate(practical())
    n = run.n_valid
    assert n == len(run.t)
    assert np.isfinite(run.u).all() and np.abs(run.u).max() <= 20.0
    assert np.all(run.theta_hat >= 0.5 * THETA) and np.all(run.theta_hat <= 2.0 * THETA)
    sat = (run.flags & 1) != 0
    assert sat.any()  # tau = 5 ms amplifies the noise into the limit: the test exercises it
    assert np.all(np.abs(run.u[sat]) == 20.0) and np.all(np.abs(run.u[~sat]) < 20.0)
    assert ((run.flags & 2) != 0).any()


def test_measurement_is_quantized_noisy_and_seeded():
    cfg = practical()
    a = flexjoint.simulate(cfg)
    delta = 2 * np.pi / 65536
    np.testing.assert_allclose(np.remainder(a.y_meas / delta + 0.5, 1.0) - 0.5, 0.0, atol=1e-6)
    resid = a.y_meas - a.x[:, 0]
    assert 0.5e-4 < resid.std() < 2e-4  # noise 1e-4 plus quantization (delta/sqrt(12) = 2.8e-5)
    b = flexjoint.simulate(cfg)
    assert np.array_equal(a.u, b.u)
    cfg["plant"]["noise_seed"] = 4
    c = flexjoint.simulate(cfg)
    assert not np.array_equal(a.y_meas, c.y_meas)


def test_one_sample_delay():
    cfg = {"simulation": {"duration": 0.1}, "controller": {"kind": "open-loop"}, "plant": {"measurement_delay": 1}}
    run = flexjoint.simulate(cfg)
    np.testing.assert_array_equal(run.y_meas[1:], run.x[:-1, 0])


def test_transition_removes_the_start_up_spike():
    raw = flexjoint.simulate({"simulation": {"duration": 0.5},
                              "controller": {"filter_time_constants": [0.005] * 3}})
    shaped = flexjoint.simulate({"simulation": {"duration": 0.5}, "reference": {"transition_time": 0.3},
                                 "controller": {"filter_time_constants": [0.005] * 3, "kfilter_init": "rest"}})
    assert np.abs(raw.u).max() > 1e4
    assert np.abs(shaped.u).max() < np.abs(raw.u).max() / 10
    np.testing.assert_allclose(shaped.y_ref, np.sin(shaped.t))  # the log keeps the user's reference


def test_parameter_ranges_give_theta_bounds():
    ranges = {"I": [0.5, 2.0], "J": [0.5, 2.0], "K": [20.0, 80.0], "Mgl": [2.5, 10.0]}
    b = theta_bounds_from_ranges(ranges)
    # theta = [I + J, Mgl J / K, Mgl, I J / K]: sample the box and check every theta lies inside
    rng = np.random.default_rng(0)
    for _ in range(200):
        I, J, K, M = (rng.uniform(*ranges[k]) for k in ("I", "J", "K", "Mgl"))
        a1, a2, a3, b0 = flexjoint.canonical_params(I, J, K, M)
        th = [a1 / b0, a2 / b0, a3 / b0, 1 / b0]
        for i in range(4):
            assert b[i][0] - 1e-12 <= th[i] <= b[i][1] + 1e-12
    cfg = practical(theta_bounds=None, parameter_ranges=ranges)
    run = flexjoint.simulate(cfg)
    assert np.all(run.theta_hat >= np.array(b)[:, 0] - 1e-15)


@pytest.mark.parametrize("controller, key", [
    ({"torque_limit": -1.0}, "controller.torque_limit"),
    ({"theta_bounds": [[1, 2], [0, 1], [0, 10]]}, "controller.theta_bounds"),
    ({"theta_bounds": [[1, 4], [0.1, 0.2], [1, 10], [0.0, 0.1]]}, "theta_bounds[3]"),
    ({"theta_bounds": [[1, 4], [0.1, 0.2], [1, 10], [0.04, 0.1]]}, "controller.theta0[3]"),
    ({"kfilter_init": "warm"}, "controller.kfilter_init"),
    ({"parameter_ranges": {"I": [1, 2], "J": [1, 2], "K": [-1, 50], "Mgl": [1, 6]}}, "parameter_ranges.K"),
])
def test_bad_practical_options_name_the_key(controller, key):
    with pytest.raises(FlexjointError) as info:
        flexjoint.simulate(practical(**controller))
    assert key in str(info.value)


def test_bad_measurement_options():
    with pytest.raises(FlexjointError, match="measurement_delay"):
        flexjoint.simulate({"plant": {"measurement_delay": 17}})
    with pytest.raises(FlexjointError, match="encoder_counts_per_rev"):
        flexjoint.simulate({"plant": {"encoder_counts_per_rev": -1}})
    with pytest.raises(ConfigError, match="noise_seed"):
        flexjoint.simulate({"plant": {"noise_seed": -1}})
