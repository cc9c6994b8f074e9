"""FMI 2.0 Co-Simulation export (flexjoint export-fmu), checked with FMPy:
the FMU validates, reproduces flexjoint.simulate sample for sample, refuses bad
parameters in fmi2EnterInitializationMode with the C message in the FMI
logger, and its variables are the TOML schema's keys."""
import copy
import ctypes
import math
import subprocess
import sys
import zipfile

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")
from fmpy.validation import validate_fmu  # noqa: E402

import flexjoint  # noqa: E402
from flexjoint import config as fjconfig  # noqa: E402
from flexjoint.integrations import fmi  # noqa: E402

FAST = {"controller": {"filter_time_constants": [0.005] * 3}}  # the printed 0.2 s diverges
CONFIGS = {
    "adsc": FAST,
    "adsc-practical": {"controller": {"filter_time_constants": [0.01] * 3, "torque_limit": 8.0,
                                      "parameter_ranges": {"I": [0.5, 2], "J": [0.5, 2], "K": [20, 80],
                                                           "Mgl": [2, 10]},
                                      "kfilter_init": "rest", "theta0": [1.0, 0.06, 2.5, 0.0125]},
                       "reference": {"amplitudes": [0.8, 0.2], "frequencies": [1.0, 3.0], "phases": [0.0, 0.5],
                                     "transition_time": 0.5},
                       "plant": {"encoder_counts_per_rev": 4096, "measurement_noise_std": 1e-4,
                                 "noise_seed": 7, "measurement_delay": 1},
                       "disturbance": {"kind": "step", "amplitude": 0.5, "step_time": 1.0}},
    "dsc": {"controller": {"kind": "dsc", "filter_time_constants": [0.02] * 3}},
    "backstepping": {"controller": {"kind": "backstepping"}, "simulation": {"plant_substeps": 4}},
    "open-loop": {"controller": {"kind": "open-loop"}, "disturbance": {"kind": "sine", "amplitude": 0.3,
                                                                        "frequency": 2.0}},
}
OUTPUTS = ["q1", "q1_dot", "q2", "q2_dot", "u", "y_ref", "y_meas"] + [f"theta_hat[{i}]" for i in range(1, 5)] \
    + [f"z_hat[{i}]" for i in range(1, 5)]
# Tolerance of the FMU against flexjoint.simulate: the same C code runs the
# same samples, so the trajectories agree to the last bit; 1e-12 leaves room
# for nothing but a different compiler's contraction of the same expressions.
TOL = 1e-12


def _with(cfg, duration=2.0):
    c = copy.deepcopy(cfg)
    c.setdefault("simulation", {})["duration"] = duration
    return c


@pytest.fixture(scope="module")
def fmu_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("fmu")


def _export(fmu_dir, name, cfg):
    return str(fmi.export_fmu(fmu_dir / f"{name}.fmu", "closed-loop", cfg))


def _reference_columns(run, n):
    cols = {"q1": run["x"][:n, 0], "q1_dot": run["x"][:n, 1], "q2": run["x"][:n, 2], "q2_dot": run["x"][:n, 3],
            "u": run["u"][:n], "y_ref": run["y_ref"][:n], "y_meas": run["y_meas"][:n]}
    for i in range(4):
        cols[f"theta_hat[{i + 1}]"] = run["theta_hat"][:n, i]
        cols[f"z_hat[{i + 1}]"] = run["z_hat"][:n, i]
    return cols


def _assert_same(result, run):
    n = len(result)
    assert n == run["t"].size
    np.testing.assert_allclose(result["time"], run["t"], rtol=0, atol=1e-9)
    ref = _reference_columns(run, n)
    for name in OUTPUTS:
        a, b = result[name], ref[name]
        assert np.array_equal(np.isnan(a), np.isnan(b)), name
        ok = ~np.isnan(a)
        if ok.any():
            assert np.max(np.abs(a[ok] - b[ok])) <= TOL * max(1.0, np.max(np.abs(b[ok]))), name


@pytest.mark.parametrize("name", sorted(CONFIGS))
def test_fmu_validates_and_reproduces_simulate(fmu_dir, name):
    cfg = _with(CONFIGS[name])
    path = _export(fmu_dir, name, cfg)
    assert validate_fmu(path) == []
    # DefaultExperiment: 0 .. duration; every sample (FMPy would thin a long run's output)
    result = fmpy.simulate_fmu(path, output_interval=cfg.get("simulation", {}).get("dt", 1e-3), output=OUTPUTS)
    _assert_same(result, flexjoint.simulate(cfg))


def test_start_values_set_through_fmi_reproduce_the_changed_config(fmu_dir):
    path = _export(fmu_dir, "base", _with(FAST))
    changed = {"plant.Mgl": 7.5, "plant.x0[1]": -0.3, "controller.kind": 2, "controller.torque_limit": 6.0,
               "reference.amplitudes[2]": 0.25, "reference.frequencies[2]": 2.5,
               "controller.filter_time_constants[1]": 0.02, "controller.filter_time_constants[2]": 0.02,
               "controller.filter_time_constants[3]": 0.02}
    result = fmpy.simulate_fmu(path, start_values=changed, output_interval=1e-3, output=OUTPUTS)
    cfg = _with({"plant": {"Mgl": 7.5, "x0": [-0.3, 0, 0, 0]},
                 "controller": {"kind": "dsc", "torque_limit": 6.0, "filter_time_constants": [0.02] * 3},
                 "reference": {"amplitudes": [1.0, 0.25], "frequencies": [1.0, 2.5], "phases": [0.0, 0.0]}})
    _assert_same(result, flexjoint.simulate(cfg))


def test_coarser_communication_step_samples_the_same_trajectory(fmu_dir):
    cfg = _with(FAST)
    path = _export(fmu_dir, "coarse", cfg)
    result = fmpy.simulate_fmu(path, output_interval=0.05, output=["q1", "u"])
    run = flexjoint.simulate(cfg)
    idx = np.rint(result["time"] / 1e-3).astype(int)
    assert np.max(np.abs(result["q1"] - run["x"][idx, 0])) <= TOL
    assert np.max(np.abs(result["u"] - run["u"][idx])) <= TOL


class _Log:
    def __init__(self):
        self.messages = []

    def __call__(self, component, instance, status, category, message):
        self.messages.append((status, category.decode(), message.decode()))


def _instantiate(path, log):
    md = fmpy.read_model_description(path)
    unzipped = fmpy.extract(path)
    fmu = fmpy.fmi2.FMU2Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=md.coSimulation.modelIdentifier,
                              instanceName="t")
    fmu.instantiate(loggingOn=True, callbacks=None)
    return md, fmu


@pytest.mark.parametrize("key, value, words", [
    ("plant.K", -1.0, "plant.K (stiffness) must be > 0 (got -1)"),
    ("controller.filter_time_constants[1]", 1e-4, "is below the sample period dt = 0.001 s"),
    ("simulation.dt", math.nan, "simulation.dt"),
    ("controller.observer_gains[1]", -10.0, "Hurwitz"),
])
def test_bad_parameter_fails_enter_initialization_with_the_c_message(fmu_dir, key, value, words):
    path = _export(fmu_dir, "bad", _with(FAST))
    log = _Log()
    with pytest.raises(Exception) as info:
        fmpy.simulate_fmu(path, start_values={key: value}, logger=log)
    assert "fmi2EnterInitializationMode" in str(info.value)
    errors = [m for s, c, m in log.messages if s == 3]  # fmi2Error
    assert errors and words.lower() in errors[0].lower(), log.messages
    # the same words as the C library says through flexjoint.simulate
    if key == "plant.K":
        with pytest.raises(flexjoint.FlexjointError, match=r"plant\.K \(stiffness\) must be > 0"):
            flexjoint.simulate({"plant": {"K": value}})


def test_divergence_stops_do_step_with_the_message_not_a_crash(fmu_dir):
    path = _export(fmu_dir, "diverging", _with({}, duration=5.0))  # the printed tau = 0.2 s diverges
    log = _Log()
    with pytest.raises(Exception, match="fmi2DoStep"):
        fmpy.simulate_fmu(path, logger=log)
    assert any("the loop stopped at t" in m and "diverged" in m for _, _, m in log.messages), log.messages


def test_step_that_is_not_a_whole_number_of_samples_is_refused(fmu_dir):
    path = _export(fmu_dir, "step", _with(FAST))
    log = _Log()
    with pytest.raises(Exception, match="fmi2DoStep"):
        fmpy.simulate_fmu(path, output_interval=0.0015, logger=log)
    assert any("whole number of samples" in m for _, _, m in log.messages)


def test_foreign_guid_is_refused_at_instantiate(fmu_dir, tmp_path):
    path = _export(fmu_dir, "guid", _with(FAST))
    bad = tmp_path / "bad_guid.fmu"
    with zipfile.ZipFile(path) as zin, zipfile.ZipFile(bad, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "modelDescription.xml":
                data = data.replace(b'guid="{flexjoint-', b'guid="{other-')
            zout.writestr(item, data)
    log = _Log()
    with pytest.raises(Exception):
        fmpy.simulate_fmu(str(bad), logger=log, validate=False)
    assert any("does not match this binary" in m for _, _, m in log.messages)


def test_variables_are_the_schema_keys_and_a_drift_is_an_error(monkeypatch, tmp_path):
    md = fmpy.read_model_description(_export(tmp_path, "md", _with(FAST)))
    params = {v.name: v for v in md.modelVariables if v.causality == "parameter"}
    # every schema leaf is there (lists element-wise), with its start value
    data = flexjoint.Config(_with(FAST)).data
    for v in fmi.schema_variables(data):
        assert v["name"] in params
        start = params[v["name"]].start
        if v["type"] == "real":
            assert float(start) == v["start"] or (math.isinf(v["start"]) and float(start) == v["start"])
        else:
            assert int(start) == v["start"]
    assert float(params["controller.filter_time_constants[2]"].start) == 0.005
    assert md.defaultExperiment.stopTime == "2.0" and md.defaultExperiment.stepSize == "0.001"
    # a key added to the schema but not to the binary is refused
    schema = copy.deepcopy(fjconfig.SCHEMA)
    schema["plant"]["friction"] = (0.0, "float")
    monkeypatch.setattr(fmi, "SCHEMA", schema)
    with pytest.raises(fmi.FmuTableMismatch, match="only in the schema: \\['plant.friction'\\]"):
        fmi.model_description("closed-loop", flexjoint.Config(FAST))


def test_binary_exports_only_fmi_and_describe():
    lib = ctypes.CDLL(str(fmi.binary_path()))
    assert hasattr(lib, "fmi2DoStep") and hasattr(lib, "flexjoint_fmu_describe")
    assert not hasattr(lib, "fj_sim_create")  # the embedded C API stays private


def test_cli_export_fmu(tmp_path):
    out = tmp_path / "cli.fmu"
    cmd = [sys.executable, "-m", "flexjoint", "export-fmu", "--what", "closed-loop", "--set",
           "controller.kind=\"dsc\"", "--set", "controller.filter_time_constants=[0.02, 0.02, 0.02]",
           "--out", str(out)]
    r = subprocess.run(cmd, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "wrote" in r.stdout and validate_fmu(str(out)) == []
    bad = subprocess.run(cmd[:-2] + ["--set", "plant.K=-1", "--out", str(tmp_path / "x.fmu")],
                         capture_output=True, text=True)
    assert bad.returncode == 2 and "plant.K (stiffness) must be > 0" in bad.stderr
    assert len(bad.stderr.strip().splitlines()) == 1 and "Traceback" not in bad.stderr
    pc = subprocess.run(cmd[:-2] + ["--set", "plant_change=[{t=1.0, Mgl=7.5}]", "--out", str(tmp_path / "y.fmu")],
                        capture_output=True, text=True)
    assert pc.returncode == 2 and "plant_change" in pc.stderr
    ctrl = [sys.executable, "-m", "flexjoint", "export-fmu", "--what", "controller", "--out", str(tmp_path / "c.fmu")]
    ok = subprocess.run(ctrl + ["--set", "controller.filter_time_constants=[0.005, 0.005, 0.005]"],
                        capture_output=True, text=True)
    assert ok.returncode == 0 and validate_fmu(str(tmp_path / "c.fmu")) == [], ok.stderr
    ol = subprocess.run(ctrl + ["--set", "controller.kind=\"open-loop\""], capture_output=True, text=True)
    assert ol.returncode == 2 and len(ol.stderr.strip().splitlines()) == 1 and "Traceback" not in ol.stderr


# ---- the controller FMU (fj_ctrl) ----------------------------------------------
from verification import reference  # noqa: E402

# Replay tolerance (relative to max(1, |signal|)): the FMU computes u with the
# same C code as flexjoint.simulate; the reference derivatives come from Python
# (reference.desired) instead of the C sine sum, which may differ in the last
# bits. Measured: 0 (bit-identical). Co-simulation with the Python RK4 plant:
# COSIM_TOL, measured 2.2e-14 (x) and 4.9e-14 (u) over 2 s.
CTRL_TOL = 1e-12
COSIM_TOL = 1e-11


class _CtrlFmu:
    def __init__(self, path, start=None, log=None):
        md = fmpy.read_model_description(path)
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.fmu = fmpy.fmi2.FMU2Slave(guid=md.guid, unzipDirectory=fmpy.extract(path),
                                       modelIdentifier=md.coSimulation.modelIdentifier, instanceName="ctrl")
        callbacks = None
        if log is not None:
            callbacks = fmpy.fmi2.fmi2CallbackFunctions()
            callbacks.logger = fmpy.fmi2.fmi2CallbackLoggerTYPE(
                lambda env, name, status, cat, msg: log(env, name, status, cat, msg))
            callbacks.allocateMemory = fmpy.fmi2.fmi2CallbackAllocateMemoryTYPE(fmpy.fmi2.calloc)
            callbacks.freeMemory = fmpy.fmi2.fmi2CallbackFreeMemoryTYPE(fmpy.fmi2.free)
        self.fmu.instantiate(callbacks=callbacks, loggingOn=True)
        self.fmu.setupExperiment(startTime=0.0)
        for name, value in (start or {}).items():
            self.fmu.setReal([self.vr[name]], [value])
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()
        self.t = 0.0

    def set(self, **inputs):
        self.fmu.setReal([self.vr[k] for k in inputs], list(inputs.values()))

    def get(self, *names):
        return self.fmu.getReal([self.vr[n] for n in names])

    def step(self, dt):
        self.fmu.doStep(self.t, dt)
        self.t += dt

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


REF_NAMES = ("y_ref", "y_ref_dot", "y_ref_ddot", "y_ref_d3", "y_ref_d4")


def _refs(cfg_data, t):
    r = cfg_data["reference"]
    return reference.desired(t, r["amplitudes"], r["frequencies"], r["phases"])


def _close(a, b):
    a, b = np.asarray(a), np.asarray(b)
    assert np.array_equal(np.isnan(a), np.isnan(b))
    ok = ~np.isnan(b)
    if not ok.any():
        return 0.0
    return np.max(np.abs(a[ok] - b[ok])) / max(1.0, np.max(np.abs(b[ok])))


@pytest.mark.parametrize("name, extra", [
    ("adsc", {"controller": {"filter_time_constants": [0.005] * 3}}),
    ("adsc-practical", {"controller": {"filter_time_constants": [0.01] * 3, "torque_limit": 8.0,
                                       "parameter_ranges": {"I": [0.5, 2], "J": [0.5, 2], "K": [20, 80],
                                                            "Mgl": [2, 10]}, "kfilter_init": "rest",
                                       "theta0": [1.0, 0.06, 2.5, 0.0125]},
                        "plant": {"encoder_counts_per_rev": 4096, "measurement_noise_std": 1e-4,
                                  "measurement_delay": 1}}),
    ("dsc", {"controller": {"kind": "dsc", "filter_time_constants": [0.02] * 3}}),
    ("backstepping", {"controller": {"kind": "backstepping"}}),
])
def test_controller_fmu_replays_the_closed_loop_torque(tmp_path, name, extra):
    """Fed the closed loop's measurements, the controller FMU gives its u (and estimates) sample for sample."""
    cfg = _with(extra)
    run = flexjoint.simulate(cfg)
    path = str(fmi.export_fmu(tmp_path / f"{name}.fmu", "controller", cfg))
    assert validate_fmu(path) == []
    data = flexjoint.Config(cfg).data
    fmu = _CtrlFmu(path)
    n = run["t"].size
    refs = _refs(data, run["t"])
    u, th = np.empty(n), np.empty((n, 4))
    full_state = data["controller"]["kind"] != "adsc"
    for k in range(n):
        inputs = dict(zip(REF_NAMES, refs[:, k]))
        if full_state:
            inputs.update(zip(("q1", "q1_dot", "q2", "q2_dot"), run["x"][k]))
        else:
            inputs["y"] = run["y_meas"][k]
        fmu.set(**inputs)
        u[k], *th[k] = fmu.get("u", "theta_hat[1]", "theta_hat[2]", "theta_hat[3]", "theta_hat[4]")
        fmu.step(1e-3)
    fmu.close()
    assert _close(u, run["u"]) <= CTRL_TOL
    assert _close(th, run["theta_hat"]) <= CTRL_TOL


def test_controller_fmu_against_the_reference_plant_gives_the_closed_loop_trajectory(tmp_path):
    """Co-simulation: the controller FMU and the reference plant (reference.plant_rhs, RK4 over each
    sample with u held) reproduce flexjoint.simulate's trajectory."""
    cfg = _with({"controller": {"filter_time_constants": [0.005] * 3}})
    run = flexjoint.simulate(cfg)
    data = flexjoint.Config(cfg).data
    p = data["plant"]
    args = (0.0, p["I"], p["J"], p["K"], p["Mgl"])
    fmu = _CtrlFmu(str(fmi.export_fmu(tmp_path / "c.fmu", "controller", cfg)))
    dt, n = 1e-3, run["t"].size
    x = np.array(p["x0"], float)
    xs, us = np.empty((n, 4)), np.empty(n)
    for k in range(n):
        t = k * dt
        xs[k] = x
        fmu.set(y=x[0], **dict(zip(REF_NAMES, _refs(data, t))))
        (u,) = fmu.get("u")
        us[k] = u
        f = lambda tt, xx: reference.plant_rhs(tt, xx, u, *args)  # noqa: E731
        k1 = f(t, x)
        k2 = f(t + dt / 2, x + dt / 2 * k1)
        k3 = f(t + dt / 2, x + dt / 2 * k2)
        k4 = f(t + dt, x + dt * k3)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        fmu.step(dt)
    fmu.close()
    assert _close(xs, run["x"]) <= COSIM_TOL
    assert _close(us, run["u"]) <= COSIM_TOL


def test_controller_fmu_recomputes_when_an_input_changes_and_holds_over_long_steps(tmp_path):
    cfg = _with({"controller": {"filter_time_constants": [0.005] * 3}})
    path = str(fmi.export_fmu(tmp_path / "c.fmu", "controller", cfg))
    a, b = _CtrlFmu(path), _CtrlFmu(path)
    a.set(y=0.3, y_ref=0.0, y_ref_dot=1.0)
    a.get("u")                      # computed for y = 0.3 ...
    a.set(y=0.5)                    # ... then the input changes before the step
    b.set(y=0.5, y_ref=0.0, y_ref_dot=1.0)
    assert a.get("u", "theta_hat[1]") == b.get("u", "theta_hat[1]")
    a.step(1e-3)
    b.step(1e-3)
    a.set(y=0.49)
    b.set(y=0.49)
    assert a.get("u", "z_hat[1]") == b.get("u", "z_hat[1]")
    # one step of 5 samples = 5 steps of one sample with the inputs held
    a.step(5e-3)
    for _ in range(5):
        b.step(1e-3)
    assert a.get("u", "theta_hat[3]") == b.get("u", "theta_hat[3]")
    a.close()
    b.close()


def test_controller_fmu_bad_inputs_and_parameters_are_reported_not_crashes(tmp_path):
    cfg = _with({"controller": {"filter_time_constants": [0.005] * 3}})
    path = str(fmi.export_fmu(tmp_path / "c.fmu", "controller", cfg))
    log = _Log()
    fmu = _CtrlFmu(path, log=log)
    fmu.set(y=0.5, y_ref=0.0, y_ref_dot=1.0)
    (u0,) = fmu.get("u")
    fmu.step(1e-3)
    fmu.set(y=math.nan)                      # a non-finite reading is rejected: u held, status 3
    (u1,) = fmu.get("u")
    status = fmu.fmu.getInteger([fmu.vr["status"]])[0]
    assert u1 == u0 and status == 3
    fmu.set(y=0.5, y_ref_dot=math.inf)       # a non-finite reference is refused with the message
    with pytest.raises(Exception, match="fmi2GetReal"):
        fmu.get("u")
    assert any("controller step rejected" in m for _, _, m in log.messages), log.messages
    fmu.fmu.freeInstance()
    # a kind fj_ctrl does not run, and a bad gain: fmi2EnterInitializationMode fails with the C message
    for key, value, words in (("controller.kind", 0, "controller.kind"),
                              ("controller.observer_gains[2]", -1.0, "hurwitz")):
        log = _Log()
        with pytest.raises(Exception, match="fmi2EnterInitializationMode"):
            fmpy.simulate_fmu(path, start_values={key: value}, logger=log)
        errors = [m for s, c, m in log.messages if s == 3]
        assert errors and words in errors[0].lower(), log.messages
