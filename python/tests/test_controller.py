"""flexjoint.Controller: the controller alone around a plant of our own.

The plant here is flexjoint.model.plant_step_zoh (also verification.reference.plant_step_zoh:
RK4 with the torque held over each 1 ms sample, written from the plant
equation, not from the C++), so agreement with flexjoint.simulate shows that the component, fed
a user's measurements, commands what the library's own closed loop does.
"""
import math

import numpy as np
import pytest

import flexjoint
from flexjoint import _lib
from flexjoint.config import Config, load_toml
from verification import reference

CORRECTED = {"controller": {"filter_time_constants": [0.005] * 3}}


def _run_own_loop(cfg: dict, duration: float):
    config = Config(cfg)
    p = config.data["plant"]
    dt = config.data["simulation"]["dt"]
    n = int(round(duration / dt)) + 1
    x = list(p["x0"])
    xs, us = [], []
    with flexjoint.Controller(config) as ctrl:
        for k in range(n):
            t = k * dt
            xs.append(x)
            derivs = [math.sin(t), math.cos(t), -math.sin(t), -math.cos(t), math.sin(t)]
            if ctrl.reads_full_state:
                u = ctrl.step_state(x, derivs)
            elif ctrl.reference_order > 1:  # lqg reads y_d .. y_d''''
                u = ctrl.step(x[0], *derivs)
            else:
                u = ctrl.step(x[0], math.sin(t), math.cos(t))
            assert ctrl.status == _lib.OK
            us.append(u)
            x = reference.plant_step_zoh(x, u, dt, p["I"], p["J"], p["K"], p["Mgl"])
    return np.array(xs), np.array(us)


def _recommended_without_sensor_model():
    cfg = load_toml("recommended")
    cfg["plant"].update(encoder_counts_per_rev=0, measurement_noise_std=0.0)
    cfg["reference"]["transition_time"] = 0.0  # our loop feeds y_d = sin t itself
    return cfg


@pytest.mark.parametrize("cfg, u_rtol", [
    (CORRECTED, 1e-12),
    (_recommended_without_sensor_model(), 1e-9),
    ({"controller": {"kind": "dsc", "filter_time_constants": [0.01] * 3}}, 1e-12),
    ({"controller": {"kind": "backstepping"}}, 1e-12),
    ({"controller": {"kind": "lqg", "torque_limit": 20.0}}, 1e-9),
], ids=["adsc", "adsc-recommended", "dsc", "backstepping", "lqg"])
def test_controller_around_the_reference_plant_matches_simulate(cfg, u_rtol):
    # Same trajectory to 1e-12 of each state's peak (two independent RK4s differ by
    # rounding only). u: 1e-12 of its peak, except with the torque limit, whose
    # anti-windup switch (adaptation pauses after a clamped sample) amplifies rounding.
    duration = 4.0
    xs, us = _run_own_loop(cfg, duration)
    run = flexjoint.simulate({**cfg, "simulation": {"duration": duration}})
    assert not run.diverged
    peak = np.abs(run.x).max(axis=0)
    assert (np.abs(xs - run.x) <= 1e-12 * peak).all(), np.abs(xs - run.x).max(axis=0) / peak
    np.testing.assert_allclose(us, run.u, rtol=0, atol=u_rtol * np.abs(run.u).max())


def test_replay_of_a_logged_run_reproduces_u():
    cfg = {**CORRECTED, "simulation": {"duration": 5.0},
           "plant": {"encoder_counts_per_rev": 65536, "measurement_noise_std": 1e-4, "noise_seed": 4}}
    run = flexjoint.simulate(cfg)
    t = run.t
    with flexjoint.Controller(cfg) as ctrl:
        out = ctrl.replay(run.y_meas, np.sin(t), np.cos(t))
        assert set(out) == set(flexjoint.controller.REPLAY_FIELDS)
        np.testing.assert_allclose(out["u"], run.u, rtol=0, atol=1e-12 * np.abs(run.u).max())
        np.testing.assert_allclose(out["theta_hat"], run.theta_hat, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(out["z_hat"], run.z_hat, rtol=1e-12, atol=1e-9)
        assert (out["status"] == 0).all() and (out["flags"] == run.flags).all()
        assert ctrl.u == out["u"][-1]


def test_replay_state_for_the_baselines():
    cfg = {"controller": {"kind": "backstepping"}, "simulation": {"duration": 2.0}}
    run = flexjoint.simulate(cfg)
    t = run.t
    derivs = np.column_stack([np.sin(t), np.cos(t), -np.sin(t), -np.cos(t), np.sin(t)])
    with flexjoint.Controller(cfg) as ctrl:
        assert ctrl.reference_order == 4
        out = ctrl.replay_state(run.x, derivs)
        np.testing.assert_allclose(out["u"], run.u, rtol=0, atol=1e-12 * np.abs(run.u).max())
        with pytest.raises(flexjoint.FlexjointError, match="full state"):
            ctrl.replay(run.y_meas, np.sin(t), np.cos(t))
        with pytest.raises(flexjoint.FlexjointError, match="needs 4..4"):
            ctrl.replay_state(run.x, derivs[:, :2])
        with pytest.raises(flexjoint.FlexjointError, match="full state"):
            ctrl.step(0.1, 0.0, 1.0)


def test_rejected_readings_do_not_raise_and_hold_u():
    with flexjoint.Controller(CORRECTED) as ctrl:
        u0 = ctrl.step(0.5, 0.0, 1.0)
        assert ctrl.status == _lib.OK
        for bad in (math.nan, math.inf, 0.5 + 10.0):
            assert ctrl.step(bad, 0.001, 1.0) == u0
            assert ctrl.status == _lib.MEASUREMENT_REJECTED
            assert ctrl.status_name == "measurement_rejected"
            assert ctrl.flags & _lib.FLAG_REJECTED
        ctrl.step(0.5005, 0.002, 1.0)
        assert ctrl.status == _lib.OK
        with pytest.raises(flexjoint.FlexjointError, match="y_ref"):
            ctrl.step(0.5, math.nan, 1.0)
        # a replay with NaN readings does not raise either
        out = ctrl.replay([0.5, math.nan, 0.5], [0.0, 0.0, 0.0], [1.0, 1.0, 1.0])
        assert list(out["status"]) == [0, _lib.MEASUREMENT_REJECTED, 0]
        assert np.isfinite(out["u"]).all()


def test_state_round_trip_continues_bit_identically():
    with flexjoint.Controller(CORRECTED) as a, flexjoint.Controller(CORRECTED) as b:
        t = np.arange(3000) * 1e-3
        y = 0.5 * np.cos(t)
        a.replay(y[:1000], np.sin(t[:1000]), np.cos(t[:1000]))
        b.state = a.state
        assert np.array_equal(a.state, b.state)
        ra = a.replay(y[1000:], np.sin(t[1000:]), np.cos(t[1000:]))
        rb = b.replay(y[1000:], np.sin(t[1000:]), np.cos(t[1000:]))
        assert np.array_equal(ra["u"], rb["u"])
        with pytest.raises(flexjoint.FlexjointError, match="expected 57 values"):
            b.state = a.state[:-1]
        bad = a.state
        bad[5] = math.nan
        with pytest.raises(flexjoint.FlexjointError, match="not finite"):
            b.state = bad


def test_configure_is_validate_then_commit():
    with flexjoint.Controller(CORRECTED) as ctrl:
        ctrl.replay(np.full(100, 0.4), np.zeros(100), np.ones(100))
        before = ctrl.state
        with pytest.raises(flexjoint.ConfigError, match=r"controller.filter_time_constants\[1\]"):
            ctrl.configure({"controller": {"filter_time_constants": [0.005, 1e-4, 0.005]}})
        with pytest.raises(flexjoint.ConfigError, match="controller.max_velocity"):
            ctrl.configure({"controller": {"max_velocity": 0.0}})
        assert np.array_equal(ctrl.state, before)
        assert ctrl.config.data["controller"]["filter_time_constants"] == [0.005] * 3
        ctrl.configure({"controller": {"surface_gains": [12.0, 9.0, 6.0, 4.0]}})
        assert np.array_equal(ctrl.state, before)  # same kind: states kept
        ctrl.configure({"controller": {"kind": "dsc", "filter_time_constants": [0.01] * 3}})
        assert ctrl.reads_full_state and ctrl.kind == "dsc"
        ctrl.reset()
        assert ctrl.u == 0.0


def test_bad_configuration_and_lifecycle():
    with pytest.raises(flexjoint.ConfigError, match="open-loop is a simulation mode"):
        flexjoint.Controller({"controller": {"kind": "open-loop"}})
    with pytest.raises(flexjoint.ConfigError, match="controller.max_rejections"):
        flexjoint.Controller({"controller": {"max_rejections": 0}})
    ctrl = flexjoint.Controller(CORRECTED)
    assert "adsc" in repr(ctrl)
    ctrl.close()
    ctrl.close()
    with pytest.raises(flexjoint.FlexjointError, match="closed"):
        ctrl.step(0.1, 0.0, 0.0)


def test_status_table_is_the_c_library_s():
    # One source of truth: the C library names every code; the Python table must agree.
    names = {}
    for code in range(-200, 201):
        name = _lib.fj_status_name(code)
        if name is not None:
            names[code] = name.decode()
    assert names == _lib.STATUS_NAMES
    for code, name in names.items():
        assert getattr(_lib, ("ERR_" if code < 0 else "") + name.upper()) == code
