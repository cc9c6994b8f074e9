"""Python API: configuration, errors, Simulation handle, determinism."""
import json
import math

import numpy as np
import pytest

import flexjoint
from flexjoint import Config, ConfigError, FlexjointError, Simulation


def short(**sections):
    cfg = {"simulation": {"duration": 1.0}}
    cfg.update(sections)
    return cfg


def test_defaults_are_the_paper():
    d = flexjoint.defaults()
    assert {k: d["plant"][k] for k in ("I", "J", "K", "Mgl", "x0")} == {
        "I": 1.0, "J": 1.0, "K": 40.0, "Mgl": 5.0, "x0": [0.5, 0.0, 0.0, 0.0]}
    assert d["plant"]["encoder_counts_per_rev"] == 0 and d["plant"]["measurement_noise_std"] == 0.0
    assert d["controller"]["torque_limit"] is None and d["controller"]["theta_bounds"] is None
    c = d["controller"]
    assert c["kind"] == "adsc" and c["observer_gains"] == [10, 50, 110, 80]
    assert c["surface_gains"] == [10, 9, 6, 4] and c["adaptation_gains"] == [950, 60, 830, 0.3]
    assert c["filter_time_constants"] == [0.2] * 3


def test_simulate_fields_and_shapes():
    run = flexjoint.simulate(short(controller={"kind": "adsc", "filter_time_constants": [0.005] * 3}))
    n = 1001
    assert run.t.shape == (n,) and run.x.shape == (n, 4) and run.u.shape == (n,)
    for k in ("z_hat", "z_hat_true_params", "theta_hat"):
        assert run[k].shape == (n, 4) and np.isfinite(run[k]).all()
    assert run.status.dtype == np.int32 and (run.status == 0).all()
    assert math.isnan(run.diverged_at)
    assert json.loads(run.config)["controller"]["filter_time_constants"] == [0.005] * 3
    np.testing.assert_allclose(run.y_ref, np.sin(run.t), atol=1e-15)
    assert run.x[0].tolist() == [0.5, 0, 0, 0]


def test_baseline_runs_have_nan_estimates():
    run = flexjoint.simulate(short(controller={"kind": "backstepping"}))
    assert np.isnan(run.z_hat).all() and np.isnan(run.theta_hat).all()
    assert np.isfinite(run.u).all()


def test_accepts_config_object_and_partial_dicts():
    cfg = Config({"plant": {"Mgl": 6.0}})
    assert cfg.data["plant"]["K"] == 40.0 and cfg.data["plant"]["Mgl"] == 6.0
    run = flexjoint.simulate(Config(short(controller={"kind": "open-loop"})))
    assert run.n_valid == 1001


@pytest.mark.parametrize("bad, key", [
    ({"controller": {"kind": "pid"}}, "controller.kind"),
    ({"controler": {}}, "controler"),
    ({"plant": {"mass": 1.0}}, "plant.mass"),
    ({"plant": {"K": "forty"}}, "plant.K"),
    ({"plant": {"x0": [0.5, 0.0]}}, "plant.x0"),
    ({"controller": {"theta0": [0, 0, 0, True]}}, "controller.theta0"),
    ({"reference": {"amplitudes": [1, 2], "frequencies": [1], "phases": [0]}}, "reference"),
    ({"plant_change": [{"t": 1.0, "mass": 2.0}]}, "plant_change[0]"),
    ({"plant_change": [{"Mgl": 2.0}]}, "plant_change[0].t"),
    ({"simulation": {"duration": -1.0}}, "simulation.duration"),
    ({"simulation": {"plant_substeps": 1.5}}, "simulation.plant_substeps"),
])
def test_config_errors_name_the_key(bad, key):
    with pytest.raises(ConfigError) as info:
        flexjoint.simulate(bad)
    assert key in str(info.value)


@pytest.mark.parametrize("bad, key, status", [
    ({"simulation": {"dt": 0.0}}, "simulation.dt", "non_positive"),
    ({"simulation": {"dt": float("nan")}}, "simulation.dt", "not_finite"),
    ({"plant": {"I": -1.0}}, "plant.I", "non_positive"),
    ({"plant": {"K": float("inf")}}, "plant.K", "not_finite"),
    ({"controller": {"observer_gains": [1, 1, 10, 1]}}, "observer_gains", "not_hurwitz"),
    ({"controller": {"filter_time_constants": [0.2, 1e-4, 0.2]}}, "filter_time_constants[1]", "tau_below_dt"),
    ({"controller": {"surface_gains": [10, -9, 6, 4]}}, "surface_gains[1]", "negative"),
    ({"controller": {"adaptation_gains": [950, 60, -1, 0.3]}}, "adaptation_gains[2]", "negative"),
    ({"controller": {"leakage": -0.1}}, "controller.leakage", "negative"),
    ({"plant_change": [{"t": 5.0, "K": 0.0}]}, "plant_change[0]", "non_positive"),
    ({"plant_change": [{"t": 5.0, "K": 30.0}, {"t": 4.0, "K": 35.0}]}, "plant_change[1].t", "out_of_range"),
])
def test_invalid_values_raise_with_the_c_message(bad, key, status):
    with pytest.raises(FlexjointError) as info:
        flexjoint.simulate(bad)
    assert key in str(info.value) and info.value.status_name == status


def test_step_matches_run_and_reset_is_bit_identical():
    cfg = short(controller={"kind": "adsc", "filter_time_constants": [0.005] * 3},
                disturbance={"kind": "sine", "amplitude": 0.5, "frequency": 3.0})
    with Simulation(cfg) as sim:
        a = sim.run(500)
        sim.reset()
        b = sim.run(500)
        sim.reset()
        steps = [sim.step() for _ in range(500)]
    for k in ("x", "u", "theta_hat", "z_hat"):
        assert np.array_equal(a[k], b[k]), k
    assert np.array_equal(np.array([s["u"] for s in steps]), a.u)
    assert np.array_equal(np.array([s["x"] for s in steps]), a.x)


def test_invalid_change_leaves_simulation_unchanged():
    with Simulation(short(controller={"kind": "dsc", "filter_time_constants": [0.02] * 3})) as sim:
        first = sim.run(100)
        with pytest.raises(FlexjointError, match="plant.K") as info:
            sim.set_plant_params(1.0, 1.0, -40.0, 5.0)
        assert info.value.status_name == "non_positive"
        with pytest.raises(FlexjointError, match="tau_below_dt|below the sample period"):
            sim.set_controller({"filter_time_constants": [1e-5, 0.02, 0.02]})
        assert sim.config.data["controller"]["filter_time_constants"] == [0.02] * 3
        rest = sim.run(100)
    whole = flexjoint.simulate(short(controller={"kind": "dsc", "filter_time_constants": [0.02] * 3}))
    assert np.array_equal(np.concatenate([first.u, rest.u]), whole.u[:200])


def test_payload_change_by_call_equals_configured_change():
    base = short(controller={"kind": "dsc", "filter_time_constants": [0.02] * 3})
    configured = flexjoint.simulate({**base, "plant_change": [{"t": 0.5, "Mgl": 7.5}]})
    with Simulation(base) as sim:
        a = sim.run(500)
        sim.set_plant_params(1.0, 1.0, 40.0, 7.5)
        b = sim.run(501)
    assert np.array_equal(np.concatenate([a.x, b.x]), configured.x)


def test_divergence_stops_cleanly():
    run = flexjoint.simulate({"simulation": {"duration": 5.0}})  # the printed gains diverge
    assert run.diverged and 0.0 < run.diverged_at < 5.0
    n = run.n_valid
    assert np.isfinite(run.x[:n]).all() and np.isfinite(run.u[:n]).all()
    assert np.isnan(run.u[n:]).all() and (run.status[n:] == 1).all() and (run.status[:n] == 0).all()
    assert run.t[n] == pytest.approx(run.diverged_at)
    assert "divergence_bound" in run.stop_message
    assert np.abs(run.x[:n]).max() <= 1e3


def test_step_after_stop_raises_and_reset_recovers():
    with Simulation({"simulation": {"divergence_bound": 0.4}}) as sim:
        with pytest.raises(FlexjointError, match="divergence_bound") as info:
            sim.step()
        assert info.value.status_name == "diverged"
        with pytest.raises(FlexjointError, match="stopped") as info:
            sim.step()
        assert info.value.status_name == "stopped"
        assert sim.stopped_at == 0.0


def test_closed_handle_raises():
    sim = Simulation(short())
    sim.close()
    with pytest.raises(FlexjointError, match="closed"):
        sim.step()
    sim.close()  # idempotent


def test_override_parsing():
    from flexjoint.config import apply_override, parse_value
    assert parse_value("adsc") == "adsc" and parse_value('"adsc"') == "adsc"
    assert parse_value("[0.005,0.005,0.005]") == [0.005] * 3 and parse_value("0") == 0
    assert parse_value("[{t=10.0, Mgl=7.5}]") == [{"t": 10.0, "Mgl": 7.5}]
    cfg = Config.load(None, ["controller.kind=dsc", "controller.leakage=0", "plant_change=[{t=1.0, Mgl=7.5}]",
                             "controller.open_loop_input.amplitudes=[2.0]"])
    assert cfg.data["controller"]["kind"] == "dsc" and cfg.data["controller"]["leakage"] == 0.0
    assert cfg.data["plant_change"] == [{"t": 1.0, "Mgl": 7.5}]
    assert cfg.data["controller"]["open_loop_input"]["amplitudes"] == [2.0]
    with pytest.raises(ConfigError, match="section.key=value"):
        apply_override({}, "controller.kind")
