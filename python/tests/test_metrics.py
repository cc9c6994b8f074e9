"""Metric functions on signals with known answers."""
import json

import numpy as np
import pytest

from flexjoint.report.metrics import (chatter_rms, control_energy, moving_average, scenario_metrics, settling_time,
                               settling_time_all, window_max_abs)

T = np.arange(0, 10.0001, 1e-3)


def test_settling_time_of_exponential():
    err = 0.5 * np.exp(-2.0 * T)  # abs(err) <= 0.01 from t = ln(50)/2 = 1.956 s
    assert settling_time(T, err, 0.01) == pytest.approx(np.log(50) / 2, abs=1e-3)


def test_settling_time_edge_cases():
    assert settling_time(T, np.zeros_like(T), 0.01) == 0.0  # always inside
    assert settling_time(T, np.ones_like(T), 0.01) is None  # never
    e = np.zeros_like(T)
    e[5000] = 1.0  # one excursion at t = 5 s
    assert settling_time(T, e, 0.01) == pytest.approx(5.001)
    assert settling_time(T[:0], T[:0], 0.1) is None
    errs = np.stack([0.5 * np.exp(-2 * T), 0.5 * np.exp(-T)], axis=1)
    assert settling_time_all(T, errs, [0.01, 0.01]) == pytest.approx(np.log(50), abs=1e-3)


def test_control_energy_of_sine():
    # integral of sin^2 over [0, 2 pi] = pi
    t = np.linspace(0, 2 * np.pi, 100001)
    assert control_energy(t, np.sin(t)) == pytest.approx(np.pi, rel=1e-8)
    assert control_energy(t[:1], t[:1]) == 0.0


def test_window_max():
    assert window_max_abs(T, np.sin(T), 5.0, 10.0) == pytest.approx(1.0, abs=1e-6)
    assert window_max_abs(T, T, 5.0, 10.0) == pytest.approx(10.0)
    assert window_max_abs(T[:100], T[:100], 5.0, 10.0) is None


def test_moving_average_and_chatter():
    np.testing.assert_allclose(moving_average(np.ones(50), 7), np.ones(50))
    smooth = np.sin(T)
    assert chatter_rms(T, smooth) < 1e-4
    # a 250 Hz square wave of amplitude 0.3 on top: RMS of the high-frequency part ~0.3
    chattering = smooth + 0.3 * np.sign(np.sin(2 * np.pi * 250 * T + 0.1))
    assert chatter_rms(T, chattering) == pytest.approx(0.3, rel=0.05)


def _fake_run(e, u, kind="backstepping", stop=np.nan):
    n = len(T)
    x = np.zeros((n, 4))
    x[:, 0] = np.sin(T) + e
    x[:, 1] = np.cos(T) + 2.0 * np.exp(-T)
    cfg = {"reference": {"amplitudes": [1.0], "frequencies": [1.0], "phases": [0.0]},
           "controller": {"kind": kind}}
    return {"t": T, "x": x, "u": u, "y_ref": np.sin(T), "z_hat": np.zeros((n, 4)),
            "theta_hat": np.tile([2.2, 0.125, 5.0, 0.03], (n, 1)), "n_valid": n, "diverged_at": stop,
            "config": json.dumps(cfg)}


def test_scenario_metrics_known_signals():
    e = 0.5 * np.exp(-2 * T)
    u = np.where(T < 1, 10.0, np.sin(T))
    m = scenario_metrics(_fake_run(e, u))
    assert m["max_abs_position_error"] == pytest.approx(0.5)
    assert m["max_abs_velocity_error"] == pytest.approx(2.0)
    assert m["settling_time_position_0.01"] == pytest.approx(np.log(50) / 2, abs=1e-3)
    assert m["max_abs_u"] == 10.0
    assert m["max_abs_u_5_10"] == pytest.approx(1.0, abs=1e-6)
    assert m["diverged_at"] is None


def test_scenario_metrics_adsc_theta():
    m = scenario_metrics(_fake_run(0 * T, np.sin(T), kind="adsc"), theta_true=[2.0, 0.125, 5.0, 0.025])
    np.testing.assert_allclose(m["theta_error_final"], [0.1, 0.0, 0.0, 0.2], atol=1e-12)
    assert m["theta_settling_time_10pct"] is None  # theta4 is 20 % off forever


def test_stopped_run_has_no_settling():
    run = _fake_run(0 * T, np.sin(T), stop=3.0)
    m = scenario_metrics(run)
    assert m["settling_time_position_0.01"] is None and m["diverged_at"] == 3.0


def test_u_hf_rms_removes_the_slow_part_and_keeps_white_noise():
    import numpy as np
    from flexjoint.report import metrics
    t = np.arange(0, 20.001, 1e-3)
    slow = 2.16 * np.sin(t)
    assert metrics.u_hf_rms(t, slow) < 1e-4          # 1 rad/s is far below the 20 rad/s corner
    rng = np.random.default_rng(3)
    noise = 0.1 * rng.standard_normal(len(t))
    # white noise of std 0.1: the low-pass keeps only ~sqrt(20/(pi*1000)) of it, so the HF part is ~0.1
    assert abs(metrics.u_hf_rms(t, slow + noise) - 0.1) < 0.01
    fast = 0.5 * np.sin(200.0 * t)                   # 10x above the corner: passes almost unchanged
    assert abs(metrics.u_hf_rms(t, slow + fast) - 0.5 / np.sqrt(2)) < 0.01


def test_window_metrics():
    import numpy as np
    from flexjoint.report import metrics
    t = np.arange(0, 20.001, 1e-3)
    e = np.where(t < 5, 1.0, 1e-3 * np.sin(t))
    assert abs(metrics.rms_error_window(t, e, 10, 20) - 1e-3 / np.sqrt(2)) < 5e-5
    assert metrics.max_abs_error_after(t, e, 5.0) <= 1e-3
    assert metrics.max_abs_error_after(t, e, 30.0) is None
