"""Property tests (hypothesis) of the C core through the Python API:
x -> z -> x round trip, validate-then-commit, bit-identical reruns, and
"finite inputs inside the validated ranges give a finite u or a named stop"."""
import ctypes

import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, assume, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

import flexjoint  # noqa: E402
from flexjoint import _lib, api  # noqa: E402
from flexjoint.config import Config  # noqa: E402

SETTINGS = settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
pos = st.floats(min_value=1e-2, max_value=1e2, allow_nan=False)
state = st.floats(min_value=-1e3, max_value=1e3, allow_nan=False)


@SETTINGS
@given(I=pos, J=pos, K=pos, Mgl=st.floats(min_value=0.0, max_value=50.0), x=st.lists(state, min_size=4, max_size=4))
def test_x_to_z_to_x_round_trip(I, J, K, Mgl, x):
    z = flexjoint.x_to_z(np.array([x]), I, J, K, Mgl)
    back = flexjoint.z_to_x(z, I, J, K, Mgl)
    scale = max(1.0, np.abs(x).max()) * max(I, J, 1.0 / I, 1.0 / J)
    assert np.all(np.isfinite(z))
    np.testing.assert_allclose(back[0], x, rtol=0, atol=1e-11 * scale)


@st.composite
def valid_configs(draw):
    """Configurations inside the validated ranges (any kind, any gains)."""
    kind = draw(st.sampled_from(["open-loop", "backstepping", "dsc", "adsc"]))
    dt = draw(st.sampled_from([1e-3, 5e-4, 2e-3]))
    ks = draw(st.lists(st.floats(0.5, 20.0), min_size=4, max_size=4))
    # Hurwitz observer polynomial: (s + p1)...(s + p4) with p_i > 0.
    poly = np.poly(-np.array(ks))[1:]
    cfg = {
        "simulation": {"duration": 0.5, "dt": dt, "plant_substeps": draw(st.integers(1, 4)),
                       "divergence_bound": draw(st.sampled_from([1e2, 1e3, 1e6]))},
        "plant": {"I": draw(st.floats(0.1, 10.0)), "J": draw(st.floats(0.1, 10.0)), "K": draw(st.floats(1.0, 500.0)),
                  "Mgl": draw(st.floats(0.0, 20.0)), "x0": draw(st.lists(st.floats(-2.0, 2.0), min_size=4, max_size=4)),
                  "encoder_counts_per_rev": draw(st.sampled_from([0, 1024, 65536])),
                  "measurement_noise_std": draw(st.sampled_from([0.0, 1e-4, 1e-2])),
                  "noise_seed": draw(st.integers(0, 2 ** 64 - 1)), "measurement_delay": draw(st.integers(0, 1))},
        "reference": {"amplitudes": [draw(st.floats(-2.0, 2.0))], "frequencies": [draw(st.floats(0.0, 50.0))],
                      "phases": [draw(st.floats(-3.0, 3.0))], "transition_time": draw(st.sampled_from([0.0, 0.3]))},
        "controller": {
            "kind": kind, "observer_gains": [float(v) for v in poly],
            "surface_gains": draw(st.lists(st.floats(0.0, 50.0), min_size=4, max_size=4)),
            "filter_time_constants": draw(st.lists(st.floats(dt, 0.5), min_size=3, max_size=3)),
            "adaptation_gains": draw(st.lists(st.floats(0.0, 1e4), min_size=4, max_size=4)),
            "leakage": draw(st.floats(0.0, 1.0)), "theta0": draw(st.lists(st.floats(-5.0, 5.0), min_size=4, max_size=4)),
            "robust_term": draw(st.floats(-1.0, 1.0)),
            "torque_limit": draw(st.sampled_from([None, 10.0, 1e3])),
            "kfilter_init": draw(st.sampled_from(["zero", "rest"]))},
    }
    return cfg


def _raw(run):
    return {k: run[k].tobytes() for k in api.RUN_FIELDS}


@SETTINGS
@given(cfg=valid_configs())
def test_finite_inputs_give_finite_u_or_a_named_stop(cfg):
    run = flexjoint.simulate(cfg)
    n = run.n_valid
    assert np.all(np.isfinite(run.u[:n])) and np.all(np.isfinite(run.x[:n]))
    assert np.all(run.status[:n] == _lib.OK)
    if n < run.t.size:
        code = int(run.status[n])
        assert code in (_lib.DIVERGED, _lib.CONTROLLER_FAULT)
        assert np.all(run.status[n:] == code) and np.all(np.isnan(run.u[n:]))
        assert run.stop_message and np.isfinite(run.diverged_at)
    else:
        assert np.isnan(run.diverged_at)


@SETTINGS
@given(cfg=valid_configs())
def test_reruns_and_reset_are_bit_identical(cfg):
    a, b = flexjoint.simulate(cfg), flexjoint.simulate(cfg)
    assert _raw(a) == _raw(b)
    with api.Simulation(cfg) as sim:
        first = _raw(sim.run(100))
        sim.reset()
        assert _raw(sim.run(100)) == first


def _set(path: str, value):
    """A setter of one key (or element) of a C fj_config through the library's key API."""
    def setter(c):
        k, size = path.encode(), _lib.CONFIG_SIZE
        status = (_lib.fj_config_set_int(c.buffer, size, k, value) if isinstance(value, int)
                  else _lib.fj_config_set_double(c.buffer, size, k, value))
        assert status == _lib.OK, (path, status)
    return setter


BAD_FIELDS = [  # (setter on the C struct, what it breaks)
    (_set("simulation.dt", -1.0), "dt"),
    (_set("simulation.plant_substeps", 0), "plant_substeps"),
    (_set("plant.K", float("nan")), "K"),
    (_set("plant.I", 0.0), "I"),
    (_set("controller.observer_gains[2]", -1.0), "observer_gains"),
    (_set("controller.filter_time_constants[0]", 1e-9), "tau"),
    (_set("controller.kind", 17), "kind"),
    (_set("reference.n_terms", 99), "n_terms"),
    (_set("plant_change.count", -3), "n_plant_changes"),
    (_set("disturbance.kind", -1), "disturbance"),
    (_set("reference.frequencies[0]", 1e6), "nyquist"),
]


@SETTINGS
@given(cfg=valid_configs(), bad=st.sampled_from(BAD_FIELDS), warmup=st.integers(0, 50))
def test_rejected_configure_changes_nothing(cfg, bad, warmup):
    """A configure (or setter) that fails validation leaves the next 100 steps
    bit-identical to never having called it."""
    kind = cfg["controller"]["kind"]
    # Each kind validates the fields it uses: k is unused by the baselines, tau by backstepping and open loop.
    assume(not (bad[1] == "observer_gains" and kind in ("backstepping", "dsc")))
    assume(not (bad[1] == "tau" and kind in ("backstepping", "open-loop")))
    with api.Simulation(cfg) as a, api.Simulation(cfg) as b:
        a.run(warmup)
        b.run(warmup)
        assume(np.isnan(a.stopped_at))  # a stopped run refuses to run: nothing to compare
        broken = Config(cfg).to_c()
        bad[0](broken)
        status = _lib.fj_sim_configure(a.handle, broken.buffer, _lib.CONFIG_SIZE)
        assert status < 0, bad[1]
        assert _lib.fj_sim_last_error(a.handle)
        params = np.array([1.0, -1.0, 40.0, 5.0])
        assert _lib.fj_sim_set_plant_params(a.handle, api._ptr(params), 4) < 0
        if bad[1] in ("observer_gains", "tau", "kind"):  # the same controller error through set_controller
            assert _lib.fj_sim_set_controller(a.handle, broken.buffer, _lib.CONFIG_SIZE) < 0
        assert _raw(a.run(100)) == _raw(b.run(100))


# ---- issue 25: the sweep and Controller.replay ------------------------------------------------------------------
SWEEP_SETTINGS = settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                                  HealthCheck.function_scoped_fixture])
METRIC_CHOICES = {"max_abs_error": {"after": 0.05}, "rms_error": {"from": 0.0, "to": 0.2}, "max_abs_u": {},
                  "final_abs_error": {}, "settling_time": {"tol": 0.2}, "saturated_fraction": {},
                  "late": {"metric": "max_abs_error", "after": 0.1}}


@st.composite
def sweep_specs(draw):
    """Small sweep specs of any shape: grid axes, a zip group, random draws of every distribution."""
    spec = {"base": "recommended", "set": {"simulation.duration": 0.2, "plant.measurement_noise_std": 1e-4},
            "metrics": {k: METRIC_CHOICES[k] for k in draw(st.lists(st.sampled_from(sorted(METRIC_CHOICES)),
                                                                      min_size=1, max_size=3, unique=True))}}
    grid = {}
    if draw(st.booleans()):
        grid["plant.K"] = draw(st.lists(st.floats(20.0, 60.0), min_size=1, max_size=3, unique=True))
    if draw(st.booleans()):
        grid["controller.kind"] = draw(st.lists(st.sampled_from(["dsc", "adsc", "lqg"]), min_size=1, max_size=2,
                                                unique=True))
    if grid:
        spec["grid"] = grid
    if draw(st.booleans()):
        spec["zip"] = {"plant.I": [0.8, 1.2], "plant.J": [1.1, 0.9]}
    rnd = {}
    for key, dist in (("plant.Mgl", {"uniform": [3.0, 7.0]}), ("plant.noise_seed", {"integers": [0, 2 ** 64 - 1]}),
                      ("controller.aof.bandwidth", {"log_uniform": [3.0, 8.0]}),
                      ("plant.x0[0]", {"normal": [0.3, 0.1], "bounds": [0.0, 0.6]}),
                      ("reference.amplitudes[0]", {"choice": [0.5, 1.0]})):
        if draw(st.booleans()):
            rnd[key] = dist
    if rnd or not grid:
        spec["random"] = {"n": draw(st.integers(1, 4)), "seed": draw(st.integers(0, 2 ** 32)), **rnd}
    return spec


def _same_rows(a, b):
    assert a.column_names == b.column_names
    for name in a.column_names:
        if name == "wall_time":
            continue
        x, y = a.column(name).to_pylist(), b.column(name).to_pylist()
        assert all(u == v or (isinstance(u, float) and u != u and v != v) for u, v in zip(x, y)), name
        assert len(x) == len(y)


class _Killed(BaseException):
    """Stands for a kill: nothing runs after it (no clean-up code catches a BaseException of its own)."""


@SWEEP_SETTINGS
@given(spec=sweep_specs(), kill_after=st.integers(0, 6))
def test_sweep_specs_that_parse_run_bit_identically(spec, kill_after, tmp_path_factory, monkeypatch):
    """Any spec that parses runs to the same table on 1 and 2 workers, and after a kill at a random chunk
    --resume completes it to that table too."""
    pytest.importorskip("pyarrow")
    from flexjoint.sweep import parse_spec, read_results, results
    try:
        parsed = parse_spec(spec)
    except flexjoint.ConfigError:
        assume(False)
    one = flexjoint.sweep(parsed, workers=1, quiet=True)
    two = flexjoint.sweep(parsed, workers=2, quiet=True, batch_size=1)
    _same_rows(one.table, two.table)
    assume(parsed.n_runs > 1)
    out = tmp_path_factory.mktemp("kill") / "out"
    real = results.ResultDir.write_chunk
    written = []

    def write_then_die(self, rows):
        if len(written) > kill_after % (parsed.n_runs - 1):   # dead: the clean-up's own flush writes nothing either
            raise _Killed
        real(self, rows)
        written.append(len(rows))
        if len(written) > kill_after % (parsed.n_runs - 1):
            raise _Killed
    monkeypatch.setattr(results.ResultDir, "write_chunk", write_then_die)
    with pytest.raises(_Killed):
        flexjoint.sweep(parsed, out, workers=1, quiet=True, chunk_rows=1, batch_size=1)
    monkeypatch.setattr(results.ResultDir, "write_chunk", real)
    partial = read_results(out)
    assert partial.num_rows == sum(written) < parsed.n_runs
    resumed = flexjoint.sweep(parsed, out, workers=2, quiet=True, resume=True)
    assert resumed.ran == parsed.n_runs - partial.num_rows
    _same_rows(one.table, resumed.table)


@st.composite
def replay_inputs(draw):
    kind = draw(st.sampled_from(["adsc", "lqg", "dsc", "backstepping"]))
    n = draw(st.integers(1, 400))
    seed = draw(st.integers(0, 2 ** 32 - 1))
    rng = np.random.default_rng(seed)
    t = np.arange(n) * 1e-3
    y = 0.5 * np.cos(t) + np.cumsum(rng.normal(0, 1e-4, n))
    for _ in range(draw(st.integers(0, 4))):   # faults of a reading: NaN, inf, a jump
        y[rng.integers(0, n)] = rng.choice([np.nan, np.inf, 5.0])
    return kind, t, y, seed


@SETTINGS
@given(inp=replay_inputs())
def test_replay_equals_a_loop_of_step(inp):
    """Controller.replay (one C call) gives, bit for bit, what a loop of step gives, for every output and
    the state afterwards, faults of the reading included; replay_state likewise for the full-state kinds."""
    kind, t, y, seed = inp
    cfg = {"controller": {"kind": kind, "filter_time_constants": [0.02] * 3}}
    a, b = flexjoint.Controller(cfg), flexjoint.Controller(cfg)
    refs = np.column_stack([np.sin(t), np.cos(t), -np.sin(t), -np.cos(t), np.sin(t)])
    order = a.reference_order
    names = ("u", "status", "flags", "theta_hat", "z_hat", "surfaces")
    loop = {k: [] for k in names}
    if a.reads_full_state:
        x = np.column_stack([y, np.cos(t), y, np.cos(t)])
        got = a.replay_state(x, refs[:, :order + 1])
        for k in range(t.size):
            b.step_state(x[k], refs[k, :order + 1])
            for name in names:
                loop[name].append(getattr(b, name))
    else:
        got = a.replay(y, *refs[:, :max(2, order + 1)].T)
        for k in range(t.size):
            b.step(y[k], *refs[k, :max(2, order + 1)])
            for name in names:
                loop[name].append(getattr(b, name))
    for name in names:
        want = np.array(loop[name])
        assert got[name].tobytes() == want.astype(got[name].dtype).tobytes(), (name, seed)
    assert a.state.tobytes() == b.state.tobytes()
    a.close()
    b.close()
