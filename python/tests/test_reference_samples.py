"""reference.kind = "samples": y_d(t) from data through fj_sim_set_reference_samples (docs/trajectories.md).

The independent reference is scipy's BSpline (its own evaluation of the spline, not the library's sigma
basis nor ReferenceSamples.sample); the closed loop is the lqg baseline on the paper plant."""
import json
import subprocess
import sys

import numpy as np
import pytest

import flexjoint as fj
from flexjoint import ConfigError, ReferenceSamples

scipy_interp = pytest.importorskip("scipy.interpolate")


def p9(s):
    """The degree-9 rest-to-rest profile 0 -> 1 (y^(1..4) = 0 at both ends)."""
    s = np.clip(s, 0.0, 1.0)
    return s ** 5 * (126 - 420 * s + 540 * s ** 2 - 315 * s ** 3 + 70 * s ** 4)


def move_data(dt=0.02, T=2.0, hold_before=1.0, hold_after=1.5):
    t = np.arange(0.0, hold_before + T + hold_after + 1e-12, dt)
    return t, 0.8 * p9((t - hold_before) / T)


def lqg(duration):
    return {"simulation": {"duration": duration}, "plant": {"x0": [0.0, 0.0, 0.0, 0.0]},
            "controller": {"kind": "lqg"}}


def test_the_spline_is_scipys_and_the_run_follows_it():
    t, y = move_data()
    rs = ReferenceSamples.from_data(t, y)
    spl = scipy_interp.make_interp_spline(t, y, k=5)
    tt = np.linspace(0.0, t[-1], 977)[:-1]   # at the last break the hold begins (derivatives 0)
    want = np.stack([spl(tt, nu=m) for m in range(5)], axis=1)
    got = rs.sample(tt)
    peak = np.abs(want).max(axis=0)
    assert (np.abs(got - want).max(axis=0) <= 1e-9 * peak).all()
    assert np.allclose(rs.sample(t)[:, 0], y, atol=1e-12)   # it interpolates the data

    run = fj.simulate(lqg(t[-1]), reference_samples=rs)
    n = int(run["n_valid"])
    assert n == len(run["t"]) and not np.isfinite(run["diverged_at"])
    ts = run["t"][:n]
    assert np.abs(run["y_ref"][:n] - spl(np.minimum(ts, t[-1]))).max() <= 1e-9
    e = run["x"][:n, 0] - run["y_ref"][:n]
    assert np.abs(e).max() < 0.02          # lqg follows the 0.8 rad move (measured 1.6e-4 on a 1 rad move)
    assert np.abs(run["u"][:n]).max() <= 20.0
    ref = json.loads(run["config"])["reference"]
    assert ref["kind"] == "samples" and ref["samples"]["segments"] == rs.coefs.shape[0]


def test_past_the_last_sample_the_end_value_is_held():
    t, y = move_data(hold_after=0.5)
    rs = ReferenceSamples.from_data(t, y)
    run = fj.simulate(lqg(t[-1] + 1.0), reference_samples=rs)
    n = int(run["n_valid"])
    late = run["t"][:n] > t[-1]
    assert late.any() and np.abs(run["y_ref"][:n][late] - y[-1]).max() <= 1e-9


def test_a_simulation_replays_its_samples_after_reset_and_a_controller_change():
    t, y = move_data()
    rs = ReferenceSamples.from_data(t, y)
    with fj.Simulation(lqg(t[-1]), reference_samples=rs) as sim:
        a = sim.run(800)["y_ref"].copy()
        sim.reset()
        b = sim.run(800)["y_ref"].copy()
        sim.reset()
        sim.set_controller({"torque_limit": 15.0})
        c = sim.run(800)["y_ref"].copy()
    assert np.array_equal(a, b) and np.array_equal(a, c)
    assert np.abs(a - rs.sample(np.arange(800) * 1e-3)[:, 0]).max() <= 1e-9


def test_rough_or_bad_samples_are_refused_with_the_librarys_words():
    t, y = move_data()
    rs = ReferenceSamples.from_data(t, y)
    rough = rs.coefs.copy()
    rough[40, 2] += 1e-3
    with pytest.raises(ConfigError, match=r"y_d\^\(2\) jumps by .* at t = .* \(from segment 39 to 40 of"):
        fj.simulate(lqg(1.0), reference_samples=ReferenceSamples(rs.breaks, rough))
    b = rs.breaks.copy()
    b[5] = b[4]
    with pytest.raises(ConfigError, match=r"the breaks must increase \(breaks\[4\]"):
        fj.simulate(lqg(1.0), reference_samples=ReferenceSamples(b, rs.coefs))
    with pytest.raises(ConfigError, match=r"coefs must have shape"):
        ReferenceSamples(rs.breaks, rs.coefs[:-1])
    with pytest.raises(ConfigError, match=r"coefs must have shape"):
        ReferenceSamples([0.0, 1.0], np.zeros((1, 11)))
    with pytest.raises(ConfigError, match=r"at least 6 samples"):
        ReferenceSamples.from_data([0, 1, 2], [0, 0, 0])
    with pytest.raises(ConfigError, match=r"t must increase strictly \(t\[2\]"):
        ReferenceSamples.from_data([0, 1, 2, 2, 3, 4, 5], np.zeros(7))
    with pytest.raises(ConfigError, match=r"y_d\[3\] is not finite"):
        ReferenceSamples.from_data(np.arange(8.0), [0, 0, 0, np.nan, 0, 0, 0, 0])
    with pytest.raises(ConfigError, match="reference_samples must be a flexjoint.ReferenceSamples"):
        fj.simulate(lqg(1.0), reference_samples=(t, y))
    with pytest.raises(ConfigError, match="reference_samples given with reference.kind = moves"):
        fj.simulate({"reference": {"kind": "moves", "move_targets": [1.0], "move_durations": [1.0]}},
                    reference_samples=rs)
    with pytest.raises(ConfigError, match=r"attach them with fj_sim_set_reference_samples .*reference_samples="):
        fj.Config({"reference": {"kind": "samples"}})


def test_a_run_past_data_that_do_not_end_at_rest_is_refused():
    t, y = move_data(hold_after=0.0)                  # ends at the move's end: at rest
    moving = t < 2.5                                   # cut in the middle of the move
    rs = ReferenceSamples.from_data(t[moving], y[moving])
    with pytest.raises(ConfigError, match=r"reference samples end at t = 2.48 s with \|y_d\^\(\d\)\| = .*end the data at rest"):
        fj.simulate(lqg(3.0), reference_samples=rs)
    run = fj.simulate(lqg(2.48), reference_samples=rs)  # up to the last sample: nothing is held
    assert int(run["n_valid"]) == len(run["t"])
    t2, y2 = move_data(dt=0.001, hold_after=1.0)         # dense data with a hold: within end_tolerance
    m, jump, rel = ReferenceSamples.from_data(t2, y2).end_jump()
    assert rel < 1e-3


def test_files_csv_and_npz(tmp_path):
    t, y = move_data()
    csv = tmp_path / "ref.csv"
    np.savetxt(csv, np.c_[t, y, -y], delimiter=",", header="time,y_d,other", comments="")
    npz = tmp_path / "ref.npz"
    np.savez(npz, t=t, y_d=y)
    a = ReferenceSamples.from_file(csv, t="time")
    b = ReferenceSamples.from_file(npz)
    assert np.allclose(a.coefs, b.coefs, rtol=0, atol=1e-12) and np.array_equal(a.breaks, b.breaks)
    with pytest.raises(ConfigError, match=r"no column 't' \(it has time, y_d, other\)"):
        ReferenceSamples.from_file(csv)
    with pytest.raises(ConfigError, match=r"no array 'y' \(it has t, y_d\)"):
        ReferenceSamples.from_file(npz, y="y")
    bad = tmp_path / "bad.csv"
    bad.write_text("t,y_d\n0,0\n0.1,x\n")
    with pytest.raises(ConfigError, match=r"line 3: column 'y_d': not a number \('x'\)"):
        ReferenceSamples.from_file(bad)
    with pytest.raises(ConfigError, match="No such file"):
        ReferenceSamples.from_file(tmp_path / "missing.csv")


def _cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "flexjoint", "simulate", *args], cwd=cwd, capture_output=True,
                          text=True, timeout=300)


def test_command_line_reference_file(tmp_path):
    t, y = move_data()
    csv = tmp_path / "ref.csv"
    np.savetxt(csv, np.c_[t, y], delimiter=",", header="t,y_d", comments="")
    ok = _cli("--config", "lqg", "--set", "plant.x0=[0.0, 0.0, 0.0, 0.0]", "--set", f"simulation.duration={t[-1]}",
              "--reference-file", str(csv), "--out", str(tmp_path / "run.npz"), cwd=tmp_path)
    assert ok.returncode == 0, ok.stderr
    with np.load(tmp_path / "run.npz") as z:
        assert json.loads(str(z["config"]))["reference"]["kind"] == "samples"
    for args, words in ((("--reference-file", str(tmp_path / "nope.csv")), "No such file"),
                        (("--reference-file", str(csv), "--reference-columns", "t"), "expected two names"),
                        (("--reference-columns", "a,b"), "--reference-columns needs --reference-file"),
                        (("--reference-file", str(csv), "--set", "simulation.duration=3"), None)):
        r = _cli("--config", "lqg", *args, cwd=tmp_path)
        if words is None:            # 3 s < the data's end: fine
            assert r.returncode == 0, r.stderr
            continue
        assert r.returncode == 2 and words in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr


def test_a_sweep_runs_every_row_on_the_samples(tmp_path):
    """[reference_samples] in a sweep spec: each row is the run simulate gives with the same samples (both
    the batch path and the log_every > 1 path), the fingerprint holds the samples, bad tables name the key."""
    from flexjoint.report import metrics as M
    from flexjoint.sweep.spec import SpecError, parse_spec
    t, y = move_data()
    csv = tmp_path / "ref.csv"
    np.savetxt(csv, np.c_[t, y], delimiter=",", header="t,y_d", comments="")
    (tmp_path / "spec.toml").write_text(
        'base = "lqg"\n[set]\n"plant.x0" = [0.0, 0.0, 0.0, 0.0]\n"simulation.duration" = 4.0\n'
        '[grid]\n"simulation.log_every" = [1, 4]\n"plant.K" = { scale = [0.9, 1.1] }\n'
        '[reference_samples]\nfile = "ref.csv"\n[metrics]\nmax_abs_error = {}\n')
    spec = parse_spec(tmp_path / "spec.toml")
    samples = ReferenceSamples.from_file(csv)
    rows = fj.sweep(spec, quiet=True).to_pylist()
    assert len(rows) == 4
    for r, row in enumerate(rows):
        assert row["status"] == "ok", row["message"]
        run = fj.simulate(spec.config(r), reference_samples=samples)
        assert np.allclose(run["y_ref"], samples.sample(run["t"], 0)[:, 0], rtol=0, atol=1e-12)
        assert row["max_abs_error"] == M.max_abs_error_after(run["t"], run["x"][:, 0] - run["y_ref"], 0.0)
    plain = parse_spec({k: v for k, v in spec.source.items() if k != "reference_samples"} | {"base": "lqg"})
    assert plain.fingerprint() != spec.fingerprint()
    np.savetxt(csv, np.c_[t, 0.5 * y], delimiter=",", header="t,y_d", comments="")
    assert parse_spec(tmp_path / "spec.toml").fingerprint() != spec.fingerprint()   # a changed file: another sweep
    base = {"base": "lqg", "metrics": {"max_abs_error": {}}}
    for table, words in (({"file": 3}, "reference_samples.file: expected the path"),
                         ({"file": str(csv), "col": "t"}, "unknown key reference_samples.'col'"),
                         ({"file": str(tmp_path / "nope.csv")}, "reference_samples: .*No such file"),
                         ({"file": str(csv), "y": "q"}, r"no column 'q'")):
        with pytest.raises(SpecError, match=words):
            parse_spec({**base, "reference_samples": table})
    with pytest.raises(SpecError, match="must keep reference.kind"):
        parse_spec({**base, "set": {"reference.max_velocity": 1.0, "reference.kind": "moves",
                            "reference.move_targets": [1.0]},
                    "reference_samples": {"file": str(csv)}})
    short = tmp_path / "short.csv"   # data that stop mid-move, with a swept duration past their end
    np.savetxt(short, np.c_[t[t <= 2.0], y[t <= 2.0]], delimiter=",", header="t,y_d", comments="")
    with pytest.raises(SpecError, match="reference_samples: reference samples end at"):
        parse_spec({**base, "set": {"simulation.duration": 1.5}, "grid": {"simulation.duration": [1.0, 3.0]},
                    "reference_samples": {"file": str(short)}})
