"""flexjoint.sweep: spec format, expansion, metrics against direct runs, Parquet results,
resume after a kill, trajectories, schedulers (threads, dask-local, dask at an address),
CLI errors and pictures. Small sizes (short runs) so it stays within the CI budget."""
from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

import flexjoint
from flexjoint.report import metrics as M
from flexjoint.config import Config

pa = pytest.importorskip("pyarrow")
from flexjoint.sweep import SpecError, parse_spec, read_results  # noqa: E402

ISSUE_SPEC = textwrap.dedent('''\
    base = "recommended"                  # a shipped configuration name or a TOML path
    [set]                                 # overrides of the base
    "simulation.duration" = 20.0
    [grid]                                # every combination of these values
    "plant.K" = [28.0, 40.0, 52.0]
    "controller.filter_time_constants[0]" = [0.005, 0.01]
    [random]                              # seeded samples, crossed with the grid
    n = 100
    seed = 1
    "plant.Mgl" = { uniform = [3.5, 6.5] }
    [metrics]
    max_abs_error = { after = 2.5 }       # max |q1 - y_ref| for t >= after
    rms_error = { from = 10.0, to = 20.0 }
    u_hf_rms = { from = 10.0, to = 19.5 }
    ''')


def small_spec(**extra) -> dict:
    """2 x 2 grid x 3 samples of 1.5 s runs of the recommended configuration."""
    spec = {
        "base": "recommended",
        "set": {"simulation.duration": 1.5},
        "grid": {"plant.K": [30.0, 50.0], "controller.surface_gains[0]": [1.0, 2.5]},
        "random": {"n": 3, "seed": 7, "plant.Mgl": {"uniform": [3.5, 6.5]},
                   "plant.noise_seed": {"integers": [1, 1000]}},
        "metrics": {"max_abs_error": {"after": 0.5}, "rms_error": {"from": 0.5, "to": 1.5},
                    "u_hf_rms": {"from": 0.5, "to": 1.4}, "max_abs_u": {}, "saturated_fraction": {},
                    "settling_time": {"tol": 0.05}, "theta_error_end": {},
                    "late_error": {"metric": "max_abs_error", "after": 1.0}},
    }
    spec.update(extra)
    return spec


def same_tables(a, b) -> None:
    """Bit-identical except wall_time."""
    names = [n for n in a.column_names if n != "wall_time"]
    assert names == [n for n in b.column_names if n != "wall_time"]
    for n in names:
        x, y = a.column(n).to_pylist(), b.column(n).to_pylist()
        for u, v in zip(x, y):
            assert (u == v) or (isinstance(u, float) and math.isnan(u) and math.isnan(v)), (n, u, v)
        assert len(x) == len(y)


# -- spec ------------------------------------------------------------------------------------------
def test_issue_spec_verbatim(tmp_path):
    p = tmp_path / "spec.toml"
    p.write_text(ISSUE_SPEC)
    s = parse_spec(p)
    assert s.n_runs == 3 * 2 * 100
    assert s.keys == ["plant.K", "controller.filter_time_constants[0]", "plant.Mgl"]
    v = s.values(0)
    assert v["plant.K"] == 28.0 and v["controller.filter_time_constants[0]"] == 0.005
    assert 3.5 <= v["plant.Mgl"] <= 6.5
    # grid-major: run 100 is the next grid point with the same sample 0
    v100 = s.values(100)
    assert v100["controller.filter_time_constants[0]"] == 0.01 and v100["plant.Mgl"] == v["plant.Mgl"]
    assert s.values(599)["plant.K"] == 52.0
    # the indexed key changes only its item; the others keep the shipped values
    base = Config.load("recommended").data["controller"]["filter_time_constants"]
    cfg = s.config(1).data
    assert cfg["controller"]["filter_time_constants"] == [0.005] + base[1:]
    assert cfg["simulation"]["duration"] == 20.0
    assert cfg["plant"]["Mgl"] == v_mgl(s, 1)
    # samples are seeded: a new parse draws the same values, another seed others
    assert [parse_spec(p).values(r) for r in range(5)] == [s.values(r) for r in range(5)]
    other = parse_spec({**tomllib_load(p), "random": {"n": 100, "seed": 2, "plant.Mgl": {"uniform": [3.5, 6.5]}}})
    assert other.values(0)["plant.Mgl"] != v["plant.Mgl"]


def v_mgl(s, r):
    return s.values(r)["plant.Mgl"]


def tomllib_load(p):
    import tomllib
    with open(p, "rb") as fh:
        return tomllib.load(fh)


def test_star_index_sets_every_item():
    s = parse_spec({"grid": {"controller.filter_time_constants[*]": [0.01, 0.05]},
                    "metrics": {"max_abs_error": True}})
    assert s.config(1).data["controller"]["filter_time_constants"] == [0.05, 0.05, 0.05]
    with pytest.raises(SpecError, match="also swept"):
        parse_spec({"grid": {"controller.filter_time_constants[*]": [0.01],
                             "controller.filter_time_constants[1]": [0.02]}, "metrics": {"max_abs_error": True}})


def test_distributions_and_zip():
    s = parse_spec({"base": "recommended",
                    "zip": {"controller.filter_time_constants[0]": [0.01, 0.02],
                            "controller.filter_time_constants[1]": [0.015, 0.03]},
                    "random": {"n": 400, "seed": 3, "plant.K": {"log_uniform": [20.0, 80.0]},
                               "plant.I": {"normal": [1.0, 0.2], "bounds": [0.8, 1.1]},
                               "plant.noise_seed": {"integers": [5, 9]},
                               "controller.kind": {"choice": ["adsc", "dsc"]}},
                    "metrics": {"max_abs_error": True}})
    assert s.n_runs == 800
    vals = [s.values(r) for r in range(400)]
    K = np.array([v["plant.K"] for v in vals])
    I = np.array([v["plant.I"] for v in vals])
    assert K.min() >= 20 and K.max() <= 80 and abs(np.median(np.log(K)) - np.log(40)) < 0.15
    assert I.min() >= 0.8 and I.max() <= 1.1
    assert {v["plant.noise_seed"] for v in vals} == {5, 6, 7, 8, 9}
    assert {v["controller.kind"] for v in vals} == {"adsc", "dsc"}
    assert s.values(0)["controller.filter_time_constants[1]"] == 0.015
    # the fast per-run resolution equals the full one
    for r in (0, 1, 17, 399, 400, 799):
        assert s.resolved(s.values(r)) == s.config(r).data
    assert s.values(400)["controller.filter_time_constants[0]"] == 0.02
    assert s.values(400)["controller.filter_time_constants[1]"] == 0.03


@pytest.mark.parametrize("change, words", [
    ({"grid": {"plant.Q": [1.0]}}, "plant.Q"),
    ({"grid": {"plant.K": []}}, "grid.'plant.K'"),
    ({"grid": {"plant.K": [40.0, "x"]}}, "plant.K"),
    ({"grid": {"plant.K[0]": [40.0]}}, "plant.K[0]"),
    ({"grid": {"controller.surface_gains[4]": [1.0]}}, "controller.surface_gains[4]"),
    ({"grid": {"plant": [1.0]}}, "'plant'"),
    ({"grid": {"plant.K": [-1.0]}}, "plant.K"),
    ({"random": {"n": 0}}, "random.n"),
    ({"random": {"n": 3, "plant.K": {"uniform": [50.0, 30.0]}}}, "plant.K"),
    ({"random": {"n": 3, "plant.K": {"log_uniform": [0.0, 30.0]}}}, "plant.K"),
    ({"random": {"n": 3, "plant.K": {"gauss": [1.0, 2.0]}}}, "plant.K"),
    ({"random": {"n": 3, "seed": 1}, "grid": {"plant.K": [40.0]}, "zip": {"plant.K": [40.0]}}, "plant.K"),
    ({"metrics": {"max_abs_error": {"afterr": 1.0}}}, "metrics.max_abs_error"),
    ({"metrics": {"nope": {}}}, "metrics.nope"),
    ({"metrics": {}}, "metrics"),
    ({"metrics": {"rms_error": {"from": 3.0, "to": 1.0}}}, "metrics.rms_error"),
    ({"base": "no-such-config"}, "base"),
    ({"grids": {}}, "grids"),
    ({"grid": {"plant_change[1].K": [40.0]}}, "plant_change[1].K"),          # the base has no change 0
    ({"grid": {"plant_change[0].Q": [40.0]}}, "plant_change[0].Q"),
    ({"grid": {"plant_change[0].K": [-4.0]}}, "plant_change[0].K"),          # the library rejects K < 0
    ({"grid": {"plant.K": {"scale": []}}}, "grid.'plant.K'"),
    ({"grid": {"plant.K": {"scale": [1.0], "x": 1}}}, "grid.'plant.K'"),
    ({"zip": {"controller.filter_time_constants[*]": {"scale": [1.0]}}}, "filter_time_constants[*]"),
    ({"set": {"simulation.durationn": 1.0}}, "simulation.durationn"),
])
def test_bad_spec_names_the_key(change, words):
    spec = {"base": "recommended", "metrics": {"max_abs_error": {}}}
    spec.update(change)
    with pytest.raises(SpecError) as exc:
        parse_spec(spec)
    assert words in str(exc.value)


def test_true_plant_keys_and_scaled_values():
    """plant_change[i].X sets the true plant from a plant change (the controller keeps the plant
    section as its nominal model); { scale = [...] } is the base value times each factor."""
    spec = parse_spec({"base": "lqg", "set": {"simulation.duration": 0.5},
                       "grid": {"plant_change[0].K": {"scale": [0.7, 1.3]}, "plant_change[0].t": [0.0, 0.2]},
                       "zip": {"controller.bandwidth": {"scale": [0.5, 2.0]}},
                       "metrics": {"max_abs_error": {}}})
    assert spec.grid[0][1] == [0.7 * 40.0, 1.3 * 40.0] and spec.zipped[0][1] == [6.0, 24.0]
    d = spec.config(7).data   # K 1.3x, t = 0.2, bandwidth 2x
    assert d["plant_change"] == [{"t": 0.2, "I": 1.0, "J": 1.0, "K": 52.0, "Mgl": 5.0}] and d["plant"]["K"] == 40.0
    assert d["controller"]["bandwidth"] == 24.0
    from flexjoint.config import SHIPPED
    assert Config.load(SHIPPED / "lqg.toml").data["plant_change"] == []   # the shipped base is not modified
    assert spec.config(0).data["plant_change"][0]["K"] == 28.0 and spec.config(0).data["plant_change"][0]["t"] == 0.0
    # the row's run is the run simulate gives for that configuration
    row = flexjoint.sweep(spec, quiet=True).to_pylist()[7]
    run = flexjoint.simulate(spec.config(7))
    assert row["max_abs_error"] == M.max_abs_error_after(run["t"], run["x"][:, 0] - run["y_ref"], 0.0)
    # an existing change is edited in place; a field it does not set reads as the plant's value
    s2 = parse_spec({"base": "recommended", "set": {"simulation.duration": 0.5, "plant_change[0].t": 0.25,
                                                       "plant_change[1].t": 0.4},
                     "grid": {"plant_change[0].Mgl": {"scale": [2.0]}, "plant_change[1].I": [1.2]},
                     "metrics": {"max_abs_error": {}}})
    assert s2.config(0).data["plant_change"] == [{"t": 0.25, "I": 1.0, "J": 1.0, "K": 40.0, "Mgl": 10.0},
                                                 {"t": 0.4, "I": 1.2, "J": 1.0, "K": 40.0, "Mgl": 5.0}]
    with pytest.raises(SpecError, match=r"plant_change\[1\]\.I"):
        parse_spec({"base": "recommended", "grid": {"plant_change[1].I": [1.2]}, "metrics": {"max_abs_error": {}}})


def test_run_rows_needs_no_pyarrow(monkeypatch):
    """flexjoint reproduce runs its shipped studies through run_rows: the same rows as sweep(), and
    no pyarrow (the sweep extra) needed."""
    spec = small_spec(random={"n": 2, "seed": 3, "plant.Mgl": {"uniform": [3.5, 6.5]}})
    pytest.importorskip("pyarrow")
    expected = flexjoint.sweep(spec, quiet=True).to_pylist()
    monkeypatch.setitem(sys.modules, "pyarrow", None)          # import pyarrow now fails
    monkeypatch.setitem(sys.modules, "pyarrow.parquet", None)
    with pytest.raises(Exception, match="pyarrow"):
        flexjoint.sweep(spec, quiet=True)
    rows = flexjoint.sweep.run_rows(spec, workers=2)
    assert len(rows) == len(expected) == 8
    for a, b in zip(rows, expected):
        for k, v in b.items():
            if k == "wall_time":
                continue
            assert a[k] == v or (isinstance(v, float) and math.isnan(v) and math.isnan(a[k])), (k, a[k], v)


def test_cli_bad_spec_exit_2_one_line(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text('base = "recommended"\n[grid]\n"controller.surface_gains[7]" = [1.0]\n[metrics]\nmax_abs_error = {}\n')
    r = subprocess.run([sys.executable, "-m", "flexjoint", "sweep", str(p), "--out", str(tmp_path / "o")],
                       capture_output=True, text=True)
    assert r.returncode == 2
    assert r.stderr.count("\n") == 1 and "controller.surface_gains[7]" in r.stderr and "Traceback" not in r.stderr
    r = subprocess.run([sys.executable, "-m", "flexjoint", "sweep", str(tmp_path / "missing.toml"), "--out",
                        str(tmp_path / "o")], capture_output=True, text=True)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "not found" in r.stderr


# -- runs --------------------------------------------------------------------------------------------
def test_metrics_match_direct_runs():
    """Every row equals the flexjoint.report.metrics functions applied to flexjoint.simulate of its configuration."""
    spec = parse_spec(small_spec())
    res = flexjoint.sweep(spec, quiet=True, workers=2)
    assert res.n_runs == 12 and res.column("run").tolist() == list(range(12))
    for row in res.to_pylist():
        cfg = spec.config(row["run"])
        run = flexjoint.simulate(cfg)
        assert row["status"] == "ok" and math.isnan(row["diverged_at"]) and row["wall_time"] > 0
        for k in spec.keys:
            assert row[k] == spec.values(row["run"])[k]
        t, e, u = run.t, run.x[:, 0] - run.y_ref, run.u
        assert row["max_abs_error"] == M.max_abs_error_after(t, e, 0.5)
        assert row["late_error"] == M.max_abs_error_after(t, e, 1.0)
        assert row["rms_error"] == M.rms_error_window(t, e, 0.5, 1.5)
        assert row["u_hf_rms"] == M.u_hf_rms(t, u, 0.5, 1.4)
        assert row["max_abs_u"] == float(np.abs(u).max())
        assert row["saturated_fraction"] == float(np.mean((run.flags & 1) != 0))
        st = M.settling_time(t, e, 0.05)
        assert (math.isnan(row["settling_time"]) and st is None) or row["settling_time"] == st
        p = cfg.data["plant"]
        theta = np.array([p["I"] + p["J"], p["Mgl"] * p["J"] / p["K"], p["Mgl"], p["I"] * p["J"] / p["K"]])
        assert row["theta_error_end"] == pytest.approx(float(np.max(np.abs(run.theta_hat[-1] - theta) / theta)),
                                                       rel=1e-15)


def test_diverged_runs_are_rows_not_errors():
    # backstepping with the paper's gains and a far too slow filter: the state leaves the bound
    spec = {"set": {"simulation.duration": 3.0, "simulation.divergence_bound": 50.0, "controller.kind": "dsc"},
            "grid": {"controller.filter_time_constants[0]": [0.002, 2.0]},
            "metrics": {"max_abs_error": {}, "max_abs_u": {}}}
    res = flexjoint.sweep(spec, quiet=True, workers=1)
    rows = res.to_pylist()
    statuses = [r["status"] for r in rows]
    assert "diverged" in statuses, rows
    for r in rows:
        if r["status"] == "diverged":
            assert 0 < r["diverged_at"] <= 3.0 and math.isnan(r["max_abs_error"]) and math.isnan(r["max_abs_u"])
            direct = flexjoint.simulate(parse_spec(spec).config(r["run"]))
            assert direct.diverged_at == r["diverged_at"]


def test_same_table_whatever_workers(tmp_path):
    spec = small_spec()
    one = flexjoint.sweep(spec, tmp_path / "w1", workers=1, quiet=True, batch_size=5)
    two = flexjoint.sweep(spec, tmp_path / "w2", workers=2, quiet=True, batch_size=1)  # 12 tasks > the window of 8
    assert two.info["tasks"] == 12
    mem = flexjoint.sweep(spec, workers=2, quiet=True)
    same_tables(one.table, two.table)
    same_tables(one.table, mem.table)
    same_tables(one.table, read_results(tmp_path / "w2"))
    assert not list((tmp_path / "w2" / "chunks").glob("*.parquet"))  # merged into results.parquet


def test_dask_local_same_table(tmp_path):
    pytest.importorskip("distributed")
    spec = small_spec()
    spec["random"]["n"] = 5
    ref = flexjoint.sweep(spec, workers=1, quiet=True)
    res = flexjoint.sweep(spec, tmp_path / "d", scheduler="dask-local", workers=2, quiet=True, batch_size=1)
    assert res.info["workers"] == 2 and res.info["tasks"] == 20   # more tasks than the submission window (16)
    same_tables(ref.table, res.table)


def test_dask_at_an_address(tmp_path):
    distributed = pytest.importorskip("distributed")
    spec = small_spec(random={"n": 1, "seed": 7, "plant.Mgl": {"uniform": [3.5, 6.5]}})
    ref = flexjoint.sweep(spec, workers=1, quiet=True)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False, protocol="tcp", host="127.0.0.1",
                                  dashboard_address=None) as cluster:
        res = flexjoint.sweep(spec, scheduler="dask", address=cluster.scheduler_address, quiet=True)
    assert res.info["scheduler"].startswith("tcp://127.0.0.1:")
    same_tables(ref.table, res.table)
    with pytest.raises(flexjoint.ConfigError, match="--address"):
        flexjoint.sweep(spec, scheduler="dask", quiet=True)


def test_keep_trajectories(tmp_path):
    spec = small_spec(random={"n": 1, "seed": 7, "plant.Mgl": {"uniform": [3.5, 6.5]}})
    res = flexjoint.sweep(spec, tmp_path / "t", workers=2, quiet=True, keep_trajectories=True)
    files = sorted((tmp_path / "t" / "trajectories").glob("run-*.npz"))
    assert len(files) == res.n_runs == 4
    s = parse_spec(spec)
    for f in files:
        r = int(f.stem.split("-")[1])
        data = np.load(f)
        direct = flexjoint.simulate(s.config(r))
        for k in ("t", "x", "u", "y_ref", "theta_hat", "flags", "z_hat"):
            np.testing.assert_array_equal(data[k], direct[k])


def test_out_dir_rules(tmp_path):
    spec = small_spec(random={"n": 1, "seed": 7, "plant.Mgl": {"uniform": [3.5, 6.5]}})
    flexjoint.sweep(spec, tmp_path / "a", quiet=True)
    with pytest.raises(flexjoint.ConfigError, match="--resume"):
        flexjoint.sweep(spec, tmp_path / "a", quiet=True)
    res = flexjoint.sweep(spec, tmp_path / "a", quiet=True, resume=True)   # complete: nothing to run
    assert res.ran == 0 and res.n_runs == 4
    other = small_spec(random={"n": 2, "seed": 7, "plant.Mgl": {"uniform": [3.5, 6.5]}})
    with pytest.raises(flexjoint.ConfigError, match="different sweep"):
        flexjoint.sweep(other, tmp_path / "a", quiet=True, resume=True)
    assert flexjoint.sweep(other, tmp_path / "a", quiet=True, overwrite=True).n_runs == 8
    (tmp_path / "b").mkdir()
    (tmp_path / "b" / "notes.txt").write_text("mine")
    with pytest.raises(flexjoint.ConfigError, match="not empty"):
        flexjoint.sweep(spec, tmp_path / "b", quiet=True)


def _spec_file(tmp_path, n) -> Path:
    p = tmp_path / "resume.toml"
    p.write_text(textwrap.dedent(f'''\
        base = "recommended"
        [set]
        "simulation.duration" = 2.0
        [grid]
        "plant.K" = [30.0, 50.0]
        [random]
        n = {n}
        seed = 11
        "plant.Mgl" = {{ uniform = [3.5, 6.5] }}
        [metrics]
        max_abs_error = {{ after = 1.0 }}
        u_hf_rms = {{ from = 1.0, to = 1.9 }}
        [options]
        chunk_rows = 4
        batch_size = 1
        '''))
    return p


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGINT, signal.SIGTERM])
def test_resume_after_kill(tmp_path, sig):
    """Kill a sweep halfway (SIGKILL: no clean-up at all; SIGINT, SIGTERM: exit 130 / 143, the command line's
    signal policy); --resume finishes it with only the missing runs, and the table equals an uninterrupted sweep's."""
    spec = _spec_file(tmp_path, 60)
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "flexjoint", "sweep", str(spec), "--out", str(out), "--workers", "1"]
    # SIGINT default in the child (a background CI shell starts its jobs with SIGINT ignored, and Python then
    # installs no KeyboardInterrupt handler)
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and len(list((out / "chunks").glob("part-*.parquet"))) < 3:
        time.sleep(0.05)
    assert proc.poll() is None, "the sweep finished before it could be interrupted"
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    if sig in (signal.SIGINT, signal.SIGTERM):
        assert proc.returncode == 128 + sig, err
        assert "--resume" in err and err.count("\n") == 1
    else:
        assert proc.returncode == -signal.SIGKILL
    partial = read_results(out)
    assert 0 < partial.num_rows < 120
    r = subprocess.run(cmd + ["--resume"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert f"ran {120 - partial.num_rows} in" in r.stdout
    full = read_results(out)
    assert full.column("run").to_pylist() == list(range(120))
    ref = flexjoint.sweep(parse_spec(spec), workers=2, quiet=True)
    same_tables(ref.table, full)


# -- pictures and shipped specs ----------------------------------------------------------------------------
def test_sweep_plot(tmp_path):
    pytest.importorskip("matplotlib")
    spec = small_spec()
    flexjoint.sweep(spec, tmp_path / "p", quiet=True)
    r = subprocess.run([sys.executable, "-m", "flexjoint", "sweep-plot", str(tmp_path / "p"), "--metric",
                        "max_abs_error", "--threshold", "0.05"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    made = sorted(p.name for p in (tmp_path / "p" / "plots").glob("*.png"))
    assert made == ["cdf_max_abs_error.png", "heatmap_max_abs_error.png", "region_max_abs_error.png"]
    for p in (tmp_path / "p" / "plots").glob("*.png"):
        assert p.stat().st_size > 10_000
    r = subprocess.run([sys.executable, "-m", "flexjoint", "sweep-plot", str(tmp_path / "p"), "--metric", "nope"],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "nope" in r.stderr and r.stderr.count("\n") == 1
    r = subprocess.run([sys.executable, "-m", "flexjoint", "sweep-plot", str(tmp_path / "none")],
                       capture_output=True, text=True)
    assert r.returncode == 2 and r.stderr.count("\n") == 1


def test_shipped_specs_parse_and_run_from_python(tmp_path):
    names = flexjoint.sweep.shipped_specs()
    assert {"corners_recommended", "interior_recommended", "tradeoff_filter_bandwidth", "stability_tau_l1"} <= set(names)
    corners = parse_spec("corners_recommended")
    assert corners.n_grid == 16
    pts = {tuple(corners.values(r)[k] for k in ("plant.I", "plant.J", "plant.K", "plant.Mgl"))
           for r in range(corners.n_runs)}
    assert len(pts) == 16
    for n in names:
        assert parse_spec(flexjoint.sweep.spec_path(n)).n_runs > 0
    # what `flexjoint reproduce` does: a shipped spec, shortened, through the Python API
    data = flexjoint.sweep.spec_data("tradeoff_filter_bandwidth")
    assert data == tomllib_load(flexjoint.sweep.spec_path("tradeoff_filter_bandwidth"))
    data["set"] = {"simulation.duration": 0.5}
    data["random"]["n"] = 1
    data["metrics"] = {"max_abs_error": {"after": 0.2}, "max_abs_u": {}}
    res = flexjoint.sweep(data, tmp_path / "trade", quiet=True)
    assert res.n_runs == 9 and set(res.status_counts()) <= {"ok", "diverged"}
    from flexjoint.sweep.plots import plot_dir
    made = plot_dir(tmp_path / "trade", "max_abs_u")   # one (zipped) grid axis: the metric against it
    assert [p.name for p in made] == ["line_max_abs_u.png"] and made[0].stat().st_size > 10_000


def test_batch_call_releases_the_gil():
    """While one thread is inside fj_sim_run (a 100 s run), another thread keeps executing Python: the
    ctypes call releases the GIL, which is what lets the thread pool run the core on every core."""
    import threading

    from flexjoint.sweep.runner import run_one
    spec = parse_spec({"set": {"simulation.duration": 100.0, "controller.filter_time_constants[*]": 0.005},
                       "grid": {"plant.K": [40.0]}, "metrics": {"max_abs_u": {}}})
    counter = [0]
    inside = {}
    stop = threading.Event()

    def spin():
        while not stop.is_set():
            counter[0] += 1

    from flexjoint import _lib
    real_run = _lib.fj_sim_run

    def timed_run(*a):
        inside["before"] = counter[0]
        st = real_run(*a)
        inside["after"] = counter[0]
        return st

    t = threading.Thread(target=spin)
    t.start()
    try:
        _lib.fj_sim_run = timed_run
        row, _ = run_one(spec, 0)
    finally:
        _lib.fj_sim_run = real_run
        stop.set()
        t.join()
    assert row["status"] == "ok"
    # with the GIL held during the call the other thread could not count at all while it runs
    assert inside["after"] - inside["before"] > 1000, inside
