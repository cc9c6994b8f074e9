"""The plant with losses and encoders, through the plant-only C API (fj_plant_*, flexjoint.simulate_plant)
and the closed loop: Coulomb friction against an event-driven SciPy reference, delay, motor encoder,
bit-identity with fj_sim, the handle table and bad input."""
import ctypes
import math

import numpy as np
import pytest

import flexjoint
from flexjoint import _lib
from flexjoint.config import ConfigError, to_c_struct, resolve

from verification import friction

PAPER = {"I": 1.0, "J": 1.0, "K": 40.0, "Mgl": 5.0}


def coulomb_case(substeps):
    fc = 0.5
    cfg = {"simulation": {"plant_substeps": substeps}, "plant": {"x0": [0.0, 0.0, 0.0, 0.0],
                                                                  "motor_coulomb_friction": fc}}
    t = np.arange(3000) * 1e-3
    u = 1.5 * np.sin(3.0 * t)
    return cfg, u, dict(PAPER, b1=0.0, b2=0.0, D=0.0, Fc=fc)


@pytest.fixture(scope="module")
def coulomb_reference():
    cfg, u, p = coulomb_case(1)
    return friction.simulate(p, u, [0.0, 0.0, 0.0, 0.0], 1e-3)


def test_coulomb_against_event_driven_reference(coulomb_reference):
    """Max |q2 error| over 3 s of stick-slip (u = 1.5 sin 3t, Fc = 0.5): first order in h, measured
    (docs/plant.md): 9.7e-5 rad at 1 substep, 4.8e-5 at 2, 2.5e-5 at 4, 1.2e-5 at 8 (halving with each
    doubling). The bounds: 1.5x the measured figure at 1 substep, and the convergence itself."""
    errors = {}
    for m in (1, 2, 4, 8):
        cfg, u, _ = coulomb_case(m)
        run = flexjoint.simulate_plant(cfg, u)
        errors[m] = float(np.max(np.abs(run.x[:, 2] - coulomb_reference[:-1, 2])))
    print("coulomb max |q2 error| by substeps:", errors)
    assert errors[1] < 1.5e-4
    assert errors[8] < errors[1] / 4  # converges (first order: 8x measured)
    # the stick phases are real: the reference has them, and the plant sits still in them
    cfg, u, _ = coulomb_case(1)
    run = flexjoint.simulate_plant(cfg, u)
    assert np.sum(run.x[:, 3] == 0.0) > 50


def test_defaults_bit_identical_to_fj_sim_open_loop():
    """fj_plant with the open-loop torques of a closed-loop fj_sim run gives its x and y_meas bit for bit."""
    cfg = {"controller": {"kind": "open-loop"}, "plant": {"encoder_counts_per_rev": 4096,
                                                          "measurement_noise_std": 1e-3, "measurement_delay": 3},
           "simulation": {"duration": 2.0}}
    run = flexjoint.simulate(cfg)
    prun = flexjoint.simulate_plant(cfg, run.u)
    np.testing.assert_array_equal(prun.x, run.x)
    np.testing.assert_array_equal(prun.y, run.y_meas)
    assert np.all(np.isnan(prun.y_motor)) and np.all(np.isnan(run.y_motor))


def test_lossy_plant_matches_fj_sim_too():
    cfg = {"controller": {"kind": "open-loop"}, "simulation": {"duration": 1.0, "plant_substeps": 2},
           "plant": {"link_viscous_friction": 0.1, "motor_viscous_friction": 0.2, "motor_coulomb_friction": 0.3,
                     "transmission_damping": 0.05, "torque_lag": 0.002, "sensors": "both"}}
    run = flexjoint.simulate(cfg)
    prun = flexjoint.simulate_plant(cfg, run.u)
    np.testing.assert_array_equal(prun.x, run.x)
    np.testing.assert_array_equal(prun.y_motor, run.y_motor)
    assert np.all(np.isfinite(run.tau))


@pytest.mark.parametrize("n", [0, 1, 2, 7, 16])
def test_delay_n(n):
    base = {"plant": {"encoder_counts_per_rev": 65536, "measurement_noise_std": 1e-4, "sensors": "both"}}
    u = np.sin(np.arange(200) * 0.01)
    ref = flexjoint.simulate_plant(base, u)
    cfg = {"plant": dict(base["plant"], measurement_delay=n)}
    run = flexjoint.simulate_plant(cfg, u)
    idx = np.maximum(np.arange(200) - n, 0)  # the first n samples read sample 0's value
    np.testing.assert_array_equal(run.y, ref.y[idx])
    np.testing.assert_array_equal(run.y_motor, ref.y_motor[idx])
    np.testing.assert_array_equal(run.x, ref.x)


def test_motor_encoder_is_q2_quantized():
    cfg = {"plant": {"encoder_counts_per_rev": 65536, "sensors": "motor"}}
    run = flexjoint.simulate_plant(cfg, np.full(300, 2.0))
    delta = 2 * math.pi / 65536
    np.testing.assert_array_equal(run.y_motor, np.floor(run.x[:, 2] / delta + 0.5) * delta)
    assert np.all(np.isnan(run.y))


def _dob(sensor, sensors, K=4000.0):
    return {"simulation": {"duration": 2.0},
            "plant": {"I": 0.8, "J": 0.4, "K": K, "Mgl": 8.0, "measurement_noise_std": 1e-4,
                      "encoder_counts_per_rev": 65536, "sensors": sensors},
            "controller": {"kind": "dob", "torque_limit": 20.0, "dob": {"sensor": sensor},
                           "parameter_ranges": {"I": [0.56, 1.04], "J": [0.28, 0.52], "K": [0.7 * K, 1.3 * K],
                                                "Mgl": [5.6, 10.4]}},
            "reference": {"amplitudes": [0.5], "frequencies": [1.0], "phases": [0.0]}}


def test_sensor_validation_messages():
    with pytest.raises(ConfigError, match="controller.kind = aof reads the link angle q1, but plant.sensors = motor"):
        flexjoint.Config({"plant": {"sensors": "motor"}, "controller": {"kind": "aof"}})
    with pytest.raises(ConfigError, match="controller.dob.sensor = motor reads the motor angle q2, but plant.sensors"):
        flexjoint.Config(_dob("motor", "link"))
    with pytest.raises(ConfigError, match="controller.kind = dob reads the link angle q1, but plant.sensors = motor"):
        flexjoint.Config(_dob("link", "motor"))
    flexjoint.Config(_dob("motor", "both"))
    flexjoint.Config(_dob("link", "both"))


def test_dob_motor_sensor_closed_loop_runs():
    run = flexjoint.simulate(_dob("motor", "motor"))
    assert np.all(np.asarray(run.status) == 0)
    assert np.all(np.isfinite(run.u)) and np.all(np.isfinite(run.y_motor)) and np.all(np.isnan(run.y_meas))


def _plant_handle(cfg=None):
    c = to_c_struct(resolve(cfg))
    h = _lib.PlantHandle()
    err = ctypes.create_string_buffer(256)
    assert _lib.fj_plant_create(c.buffer, _lib.CONFIG_SIZE, ctypes.byref(h), err, 256) == _lib.OK, err.value
    return h


def test_handle_table():
    h = _plant_handle()
    assert _lib.fj_plant_destroy(h) == _lib.OK
    assert _lib.fj_plant_destroy(h) == _lib.ERR_BAD_HANDLE
    assert _lib.fj_plant_reset(h, None, 0) == _lib.ERR_BAD_HANDLE
    assert b"not a live plant handle" in _lib.fj_plant_last_error(h)
    assert _lib.fj_plant_destroy(None) == _lib.OK
    # a simulation's handle is not a plant's
    s = flexjoint.Simulation()
    assert _lib.fj_plant_reset(s.handle, None, 0) == _lib.ERR_BAD_HANDLE
    s.close()


def test_lengths_and_non_finite_u_change_nothing():
    with flexjoint.Plant({}) as p:
        before = p.state()
        with pytest.raises(flexjoint.FlexjointError, match=r"u\[2\] = nan is not finite"):
            p.run([0.0, 1.0, float("nan"), 0.0])
        np.testing.assert_array_equal(p.state()[0], before[0])
        assert p.state()[1] == before[1]
        u = np.zeros(10)
        x = np.zeros(4 * 9)
        dp = ctypes.POINTER(ctypes.c_double)
        st = _lib.fj_plant_run(p.handle, 10, u.ctypes.data_as(dp), 10, x.ctypes.data_as(dp), x.size, None, 0, None, 0)
        assert st == _lib.ERR_BAD_LENGTH
        assert "x holds 36 values, 10 samples need 40" in _lib.fj_plant_last_error(p.handle).decode()
        st = _lib.fj_plant_run(p.handle, 10, u.ctypes.data_as(dp), 9, None, 0, None, 0, None, 0)
        assert st == _lib.ERR_BAD_LENGTH
        st = _lib.fj_plant_run(p.handle, 10, u.ctypes.data_as(dp), 10, None, 5, None, 0, None, 0)
        assert st == _lib.ERR_NULL_POINTER
        assert np.all(x == 0.0)
        with pytest.raises(flexjoint.FlexjointError, match="x0 must hold 4 values"):
            p.reset([1.0, 2.0])
        with pytest.raises(flexjoint.FlexjointError, match="must be finite"):
            p.reset([1.0, 2.0, math.inf, 0.0])


def test_bad_plant_key_is_config_error():
    with pytest.raises(ConfigError, match=r"plant.motor_coulomb_friction must be >= 0 \(got -1\)"):
        flexjoint.simulate_plant({"plant": {"motor_coulomb_friction": -1.0}}, [0.0])
    with pytest.raises(ConfigError, match="plant.torque_lag = 1e-05 s is below the RK4 stability limit"):
        flexjoint.simulate_plant({"plant": {"torque_lag": 1e-5}}, [0.0])


def test_divergence_fills_nan_and_stops():
    with flexjoint.Plant({"simulation": {"divergence_bound": 2.0}, "plant": {"x0": [0, 0, 0, 0]}}) as p:
        with pytest.raises(flexjoint.FlexjointError, match="divergence_bound"):
            p.run(np.full(3000, 20.0))
        with pytest.raises(flexjoint.FlexjointError, match="diverged; call fj_plant_reset"):
            p.run([0.0])
        p.reset()
        assert p.run([0.0]).x.shape == (1, 4)


def test_reset_continues_and_restarts():
    with flexjoint.Plant({"plant": {"torque_lag": 0.01}}) as p:
        a = p.run(np.ones(50))
        b = p.run(np.ones(50))
        assert b.t[0] == pytest.approx(50e-3)
        p.reset()
        c = p.run(np.ones(100))
        np.testing.assert_array_equal(c.x, np.vstack([a.x, b.x]))
        x, _ = p.state()
        assert 0.0 < x[4] < 1.0  # the lag state
        p.reset([0.5, 0, 0, 0, 1.0])
        assert p.state()[0][4] == 1.0


def test_hardware_config_with_friction_closed_loop_smoke():
    cfg = flexjoint.Config.load("hardware").to_dict()
    cfg["plant"]["motor_coulomb_friction"] = 0.2
    cfg["plant"]["motor_viscous_friction"] = 0.1
    cfg["simulation"]["duration"] = 5.0
    run = flexjoint.simulate(cfg)
    assert run.t.size == 5001
    for name in ("x", "u", "y_meas", "tau"):
        assert np.all(np.isfinite(getattr(run, name))), name


def test_sweep_over_coulomb_friction():
    spec = {"base": "recommended", "set": {"simulation.duration": 0.5},
            "grid": {"plant.motor_coulomb_friction": [0.0, 0.2]}, "metrics": {"max_abs_error": {"after": 0.3}}}
    res = flexjoint.sweep(spec, quiet=True, workers=1)
    errors = [row["max_abs_error"] for row in res.to_pylist()]
    assert len(errors) == 2 and all(math.isfinite(e) for e in errors) and errors[0] != errors[1]
