"""MuJoCo plant (flexjoint.integrations.mujoco): the MJCF dynamics are eq. (1),
the sampled MuJoCo trajectory matches flexjoint.simulate, and the ADSC tracks
the MuJoCo joint."""
import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

import flexjoint  # noqa: E402
from flexjoint import ConfigError  # noqa: E402
from verification import reference  # noqa: E402
from flexjoint.integrations import mujoco as fjm  # noqa: E402

PLANTS = [dict(I=1.0, J=1.0, K=40.0, Mgl=5.0), dict(I=0.3, J=2.5, K=120.0, Mgl=11.0),
          dict(I=2.0, J=0.05, K=7.0, Mgl=0.0)]


@pytest.mark.parametrize("p", PLANTS)
def test_mjcf_dynamics_are_eq1(p):
    """qacc of the compiled model = the independent reference's plant_rhs at
    random states and inputs (so the mass matrix is diag(I, J), gravity gives
    Mgl sin q1 and the tendon K (q1 - q2))."""
    model, data = fjm.load_model({"plant": p})
    rng = np.random.default_rng(3)
    for _ in range(50):
        x = rng.uniform(-3, 3, 4)
        u = rng.uniform(-20, 20)
        data.qpos[:] = x[[0, 2]]
        data.qvel[:] = x[[1, 3]]
        data.ctrl[0] = u
        mujoco.mj_forward(model, data)
        dx = reference.plant_rhs(0.0, x, u, 0.0, **p)
        np.testing.assert_allclose(data.qacc, dx[[1, 3]], rtol=1e-12, atol=1e-12 * (1 + np.abs(dx).max()))


def test_keyframe_is_x0():
    plant = fjm.MujocoPlant({"plant": {"x0": [0.3, -0.2, 0.1, 0.4]}})
    assert plant.x.tolist() == [0.3, -0.2, 0.1, 0.4] and plant.y == 0.3
    plant.step(1.0)
    plant.reset()
    assert plant.x.tolist() == [0.3, -0.2, 0.1, 0.4] and plant.time == 0.0


def test_reference_signal():
    """y_d = sin t and its derivatives; scalars for a scalar t; the start-up
    transition starts at y0 with zero slope."""
    yd = fjm.reference_signal(None, 0.5)
    assert all(isinstance(v, float) for v in yd)
    np.testing.assert_allclose(yd, [np.sin(0.5), np.cos(0.5), -np.sin(0.5), -np.cos(0.5), np.sin(0.5)], atol=1e-15)
    cfg = {"reference": {"transition_time": 0.3}}
    y0, y0_dot = fjm.reference_signal(cfg, 0.0, y0=0.5)[:2]
    assert abs(y0 - 0.5) < 1e-15 and abs(y0_dot) < 1e-15
    late = fjm.reference_signal(cfg, np.array([20.0]), y0=0.5)[0]
    assert abs(late[0] - np.sin(20.0)) < 1e-12


def _open_loop(p, duration=10.0, substeps=1):
    return {"plant": dict(p), "simulation": {"duration": duration, "plant_substeps": substeps},
            "controller": {"kind": "open-loop",
                           "open_loop_input": {"amplitudes": [1.0, 3.0], "frequencies": [1.0, 7.0],
                                               "phases": [0.0, 0.5]}}}


@pytest.mark.parametrize("p", PLANTS[:2])
def test_open_loop_rk4_matches_simulate_to_rounding(p):
    """MuJoCo's RK4 with timestep dt / plant_substeps is the scheme of
    flexjoint.simulate's plant (classic RK4, u held): the trajectories agree to
    rounding. Measured: 1.4e-14 rad for the paper plant over 10 s; tolerance 1e-11
    (relative to the state's range)."""
    for substeps in (1, 4):
        cfg = _open_loop(p, substeps=substeps)
        run = flexjoint.simulate(cfg)
        x = fjm.run_open_loop(cfg, run.u)
        scale = np.abs(run.x).max(axis=0)
        assert np.all(np.abs(x - run.x).max(axis=0) <= 1e-11 * scale)


def test_open_loop_euler_converges_first_order():
    """With MuJoCo's default semi-implicit Euler the difference to the exact ZOH
    trajectory (flexjoint.simulate with 64 RK4 sub-steps, 1e-9 from exact) is
    the integrator's O(h) error: measured max abs(q1 - q1_ref) over 10 s
    1.70e-3 rad at h = 1 ms, 8.3e-4 at 0.5 ms, 4.1e-4 at 0.25 ms, 2.1e-4 at
    0.125 ms. Asserted: below 2.5e-3 h / 1 ms and halving (ratio 1.8-2.2) with h."""
    cfg = _open_loop(PLANTS[0], substeps=64)
    ref = flexjoint.simulate(cfg)
    errs = []
    for h in (1e-3, 5e-4, 2.5e-4, 1.25e-4):
        x = fjm.run_open_loop(cfg, ref.u, timestep=h, integrator="Euler")
        errs.append(np.abs(x[:, 0] - ref.x[:, 0]).max())
        assert errs[-1] < 2.5e-3 * h / 1e-3
    ratios = np.array(errs[:-1]) / np.array(errs[1:])
    assert np.all((ratios > 1.8) & (ratios < 2.2)), (errs, ratios)


def test_disturbance_second_order():
    """A sine disturbance d = 2 sin(5 t) on the motor: MujocoPlant applies it as
    qfrc_applied = -d at the middle of each MuJoCo step (MuJoCo holds it over
    the step), simulate at the RK4 stage times: measured max abs(x - x_simulate)
    over 5 s 1.26e-6 at 1 ms, 3.15e-7 at 0.5 ms, 7.9e-8 at 0.25 ms (ratio 4.0,
    O(h^2)). Asserted: below 2e-6 and ratios in [3.5, 4.5]."""
    errs = []
    for substeps in (1, 2, 4):
        cfg = {"controller": {"kind": "open-loop"}, "simulation": {"duration": 5.0, "plant_substeps": substeps},
               "disturbance": {"kind": "sine", "amplitude": 2.0, "frequency": 5.0}}
        run = flexjoint.simulate(cfg)
        errs.append(np.abs(fjm.run_open_loop(cfg, run.u) - run.x).max())
    assert errs[0] < 2e-6
    ratios = np.array(errs[:-1]) / np.array(errs[1:])
    assert np.all((ratios > 3.5) & (ratios < 4.5)), (errs, ratios)


def test_model_xml_rejects_bad_input_naming_the_key():
    with pytest.raises(ConfigError, match=r"plant\.K"):
        fjm.model_xml({"plant": {"K": -1.0}})
    with pytest.raises(ConfigError, match=r"plant\.Mgl"):
        fjm.model_xml({"plant": {"Mgl": -1.0}})
    with pytest.raises(ConfigError, match="divide simulation.dt"):
        fjm.model_xml(timestep=3e-4)
    with pytest.raises(ConfigError, match="integrator"):
        fjm.model_xml(integrator="Verlet")
    plant = fjm.MujocoPlant()
    x = plant.x
    with pytest.raises(ValueError, match="not finite"):
        plant.step(float("nan"))
    assert plant.x.tolist() == x.tolist()


CORRECTED_ADSC = {"controller": {"kind": "adsc", "filter_time_constants": [0.005] * 3}}


@pytest.mark.parametrize("config", ["recommended", "corrected"])
def test_adsc_tracks_the_mujoco_joint(config):
    """flexjoint.Controller (ADSC, only q1 measured, parameters unknown) in the
    loop with the MuJoCo model at 1 kHz: within 0.01 rad of y_ref after 3 s,
    every u finite (measured over 10 s: 7.6e-3 rad recommended, 1.9e-3
    corrected). 'recommended' is the shipped practical configuration
    (torque limit 20 N m, theta_hat(0) 50 % off, encoder quantization and
    measurement noise applied to the q1 read from MuJoCo), 'corrected' the
    paper's gains with tau = 5 ms."""
    cfg = flexjoint.Config.load("recommended") if config == "recommended" else flexjoint.Config(CORRECTED_ADSC)
    run = fjm.run_closed_loop(cfg, duration=10.0)
    assert np.all(np.isfinite(run["u"])) and np.all(np.isfinite(run["x"]))
    e = np.abs(run["x"][:, 0] - run["y_ref"])
    assert e[run["t"] >= 3.0].max() < 0.01, e[run["t"] >= 3.0].max()


@pytest.mark.parametrize("config", ["recommended", "corrected"])
def test_closed_loop_matches_simulate(config):
    """The same closed loop through flexjoint.simulate (its own RK4 plant) and
    through MuJoCo's RK4 with the controller's reference and the measurement
    model applied by run_closed_loop (recommended: encoder quantization, noise,
    start-up transition, torque limit): the same trajectory to rounding, since the
    controller is the same C code and the plants the same scheme. Measured over
    5 s: x 2.8e-14 (recommended), 6.1e-12 (corrected, whose first samples
    command 2.4e4 N m); u 1.4e-13 / 8.1e-14 of max abs(u). Tolerance: x 1e-9,
    u 1e-12 max abs(u)."""
    cfg = flexjoint.Config.load("recommended") if config == "recommended" else flexjoint.Config(CORRECTED_ADSC)
    data = cfg.to_dict()
    data["simulation"]["duration"] = 5.0
    cfg = flexjoint.Config(data)
    run = flexjoint.simulate(cfg)
    mj = fjm.run_closed_loop(cfg)
    np.testing.assert_allclose(mj["x"], run.x, rtol=0, atol=1e-9)
    np.testing.assert_allclose(mj["u"], run.u, rtol=0, atol=1e-12 * np.abs(run.u).max())
    np.testing.assert_allclose(mj["y_meas"], run.y_meas, rtol=0, atol=1e-9)
    np.testing.assert_allclose(mj["y_ref"], run.y_ref, rtol=0, atol=1e-15)


EXAMPLE = __import__("pathlib").Path(__file__).resolve().parents[2] / "examples" / "mujoco" / "flexjoint_mujoco.py"


def test_example_writes_the_model_and_rejects_bad_input(tmp_path):
    """The example script: --xml writes an MJCF that MuJoCo loads; a bad key is
    one line on stderr and exit status 2, no traceback."""
    import subprocess
    import sys
    xml = tmp_path / "flexjoint.xml"
    ok = subprocess.run([sys.executable, str(EXAMPLE), "--xml", str(xml), "--set", "plant.K=55"],
                        capture_output=True, text=True)
    assert ok.returncode == 0, ok.stderr
    model = mujoco.MjModel.from_xml_path(str(xml))
    assert model.tendon_stiffness[0] == 55.0 and model.nu == 1
    bad = subprocess.run([sys.executable, str(EXAMPLE), "--set", "controller.kind=pid", "--out", str(tmp_path / "x.png")],
                         capture_output=True, text=True)
    assert bad.returncode == 2 and "controller.kind" in bad.stderr
    assert "Traceback" not in bad.stderr and len(bad.stderr.strip().splitlines()) == 1
