"""Issue 10: one validation path, no truncation, NumPy values, the memory
guard and log_every, atomic output, plausibility checks, first contact."""
import json
import os
import subprocess
import sys
import textwrap
import warnings

import numpy as np
import pytest

import flexjoint
from flexjoint import _lib, api
from flexjoint.report.claims import build_claims
from flexjoint.config import ROW_BYTES, Config, ConfigError, ConfigWarning, resolve

STABLE = {"controller": {"kind": "adsc", "filter_time_constants": [0.005] * 3}, "simulation": {"duration": 1.0}}


def cli(*args, **kw):
    return subprocess.run([sys.executable, "-m", "flexjoint", *args], capture_output=True, text=True, timeout=300,
                          **kw)


def _same(a, b):
    """Bit-identical arrays (NaN equal to NaN)."""
    return a.shape == b.shape and a.dtype == b.dtype and a.tobytes() == b.tobytes()


# ---- one validation path ------------------------------------------------------------
@pytest.mark.parametrize("key,value", [("plant.encoder_counts_per_rev", 4294968320),
                                       ("plant.encoder_counts_per_rev", 2 ** 31),
                                       ("plant.encoder_counts_per_rev", 2 ** 32 - 1),
                                       ("simulation.plant_substeps", 4294967297),
                                       ("plant.measurement_delay", -2 ** 31 - 1),
                                       ("plant.noise_seed", 2 ** 64),
                                       ("plant.noise_seed", -1)])
def test_integers_are_range_checked_never_truncated(key, value):
    section, name = key.split(".")
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")) as exc:
        Config({section: {name: value}})
    assert exc.value.status == _lib.ERR_OUT_OF_RANGE


def test_integer_limits_that_fit_reach_the_c_validation():
    c = Config({"plant": {"noise_seed": 2 ** 64 - 1}}).to_c()
    assert c["plant.noise_seed"] == 2 ** 64 - 1
    with pytest.raises(ConfigError, match="plant_substeps") as exc:  # fits int32: the C range check speaks
        Config({"simulation": {"plant_substeps": 2 ** 31 - 1}})
    assert exc.value.status == _lib.ERR_OUT_OF_RANGE


def test_numpy_scalars_and_arrays_are_accepted_and_equal_to_plain_values():
    plain = flexjoint.simulate(STABLE)
    np_cfg = {"controller": {"kind": np.str_("adsc"), "filter_time_constants": np.full(3, 0.005)},
              "simulation": {"duration": np.float32(1.0), "plant_substeps": np.int64(1), "log_every": np.uint8(1)},
              "plant": {"x0": np.array([0.5, 0, 0, 0], dtype=np.float32), "K": np.int16(40)},
              "reference": {"amplitudes": np.array(1.0), "frequencies": [np.float16(1.0)], "phases": (0.0,)}}
    run = flexjoint.simulate(np_cfg)
    for name in api.RUN_FIELDS:
        assert _same(plain[name], run[name]), name
    with pytest.raises(ConfigError, match="plant.K"):
        Config({"plant": {"K": np.bool_(True)}})


def test_huge_values_are_config_errors_not_overflow():
    with pytest.raises(ConfigError, match="plant.K"):
        Config({"plant": {"K": 10 ** 400}})
    with pytest.raises(ConfigError, match="simulation.dt"):
        Config({"simulation": {"dt": 1e-320}})


def test_every_number_reaches_the_c_validation():
    # Python has no value checks of its own for these: the C messages come through Config.
    for cfg, key, status in (({"controller": {"filter_time_constants": [1e-4, 0.2, 0.2]}}, "filter_time_constants[0]",
                              _lib.ERR_TAU_BELOW_DT),
                             ({"plant": {"K": -40}}, "plant.K", _lib.ERR_NON_POSITIVE),
                             ({"plant": {"I": 0}}, "plant.I", _lib.ERR_NON_POSITIVE),
                             ({"controller": {"observer_gains": [1, -2, 3, 4]}}, "observer_gains", _lib.ERR_NOT_HURWITZ)):
        with pytest.raises(ConfigError, match=key.replace(".", r"\.").replace("[", r"\[")) as exc:
            Config(cfg)
        assert exc.value.status == status


def test_plausibility_nyquist_and_plant_change_times():
    for cfg, key in (({"reference": {"frequencies": [3200.0]}}, "reference.frequencies[0]"),
                     ({"disturbance": {"kind": "sine", "amplitude": 1.0, "frequency": -3200.0}}, "disturbance.frequency"),
                     ({"controller": {"kind": "open-loop", "open_loop_input": {"frequencies": [1e4]}}},
                      "controller.open_loop_input.frequencies[0]")):
        with pytest.raises(ConfigError, match=key.replace(".", r"\.").replace("[", r"\[")) as exc:
            Config(cfg)
        assert "Nyquist" in str(exc.value) and exc.value.status == _lib.ERR_OUT_OF_RANGE
    Config({"reference": {"frequencies": [3141.0]}})  # just below pi/dt: accepted
    Config({"simulation": {"dt": 1e-4}, "reference": {"frequencies": [3200.0]}})  # same, faster sampling
    with pytest.raises(ConfigError, match=r"plant_change\[0\]\.t must be >= 0"):
        Config({"plant_change": [{"t": -1.0, "K": 30.0}]})
    with pytest.warns(ConfigWarning, match=r"plant_change\[0\]\.t = 30 s is after the end"):
        Config({"plant_change": [{"t": 30.0, "K": 30.0}]})


# ---- memory guard and log_every ----------------------------------------------------------
def test_output_size_is_refused_before_allocation_with_advice():
    with pytest.raises(ConfigError, match="log_every") as exc:
        flexjoint.simulate({"simulation": {"dt": 1e-9}})
    assert "TiB" in str(exc.value) and "max_output_bytes" in str(exc.value)
    with api.Simulation(STABLE) as sim:
        with pytest.raises(ConfigError, match="max_output_bytes"):
            sim.run(10 ** 12)
        assert sim.time == 0.0  # nothing ran
    small = {"simulation": {"duration": 1.0, "max_output_bytes": 1000 * ROW_BYTES}}
    with pytest.raises(ConfigError, match="log_every = 2 or more"):
        flexjoint.simulate(small)
    small["simulation"]["log_every"] = 2
    assert flexjoint.simulate(small).t.size == 501


@pytest.mark.parametrize("every,chunk", [(1, 65536), (10, 65536), (7, 37), (1000, 999), (3, 3), (5000, 7)])
def test_log_every_keeps_every_nth_sample_bit_identically(monkeypatch, every, chunk):
    monkeypatch.setattr(api, "CHUNK_SAMPLES", chunk)
    full = flexjoint.simulate(STABLE)
    cfg = json.loads(json.dumps(STABLE))
    cfg["simulation"]["log_every"] = every
    kept = flexjoint.simulate(cfg)
    for name in api.RUN_FIELDS:
        assert _same(full[name][::every], kept[name]), name
    assert kept.n_valid == kept.t.size == -(-full.t.size // every)


@pytest.mark.parametrize("every,chunk", [(7, 37), (10, 65536), (1, 65536), (100, 50), (3000, 64)])
def test_log_every_after_a_stop_matches_the_full_run(monkeypatch, every, chunk):
    monkeypatch.setattr(api, "CHUNK_SAMPLES", chunk)
    diverging = {"simulation": {"duration": 3.0}}
    full = flexjoint.simulate(diverging)
    assert full.diverged
    cfg = {"simulation": {"duration": 3.0, "log_every": every}}
    kept = flexjoint.simulate(cfg)
    for name in api.RUN_FIELDS:
        assert _same(full[name][::every], kept[name]), name
    assert kept.n_valid == -(-full.n_valid // every)
    assert kept.diverged_at == full.diverged_at


@pytest.mark.skipif("asan" in os.environ.get("LD_PRELOAD", ""),  # libasan (GCC) or libclang_rt.asan (clang)
                    reason="peak RSS is meaningless under AddressSanitizer (shadow memory, quarantine)")
def test_long_run_with_log_every_has_bounded_peak_rss(tmp_path):
    # 2e6 samples: the full log would take 2e6 * 168 B = 336 MB; with log_every = 1000
    # the run must stay under 200 MB peak (the whole interpreter, NumPy included).
    script = textwrap.dedent("""
        import resource, flexjoint
        run = flexjoint.simulate({"simulation": {"duration": 2000.0, "log_every": 1000},
                                  "controller": {"kind": "dsc", "filter_time_constants": [0.005] * 3}})
        assert run.t.size == 2001 and not run.diverged, (run.t.size, run.diverged_at)
        # VmHWM: this process's own peak RSS [kB]. ru_maxrss keeps the parent's RSS at fork across
        # exec (pytest's, hundreds of MB late in the suite), so it measured the runner, not the run.
        print([line.split()[1] for line in open("/proc/self/status") if line.startswith("VmHWM:")][0])
    """)
    r = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    peak_mb = int(r.stdout.split()[-1]) / 1024
    assert peak_mb < 200, f"peak RSS {peak_mb:.0f} MB"


# ---- output files --------------------------------------------------------------------
def test_save_is_atomic_and_adds_the_suffix(tmp_path):
    run = flexjoint.simulate({"simulation": {"duration": 0.1}})
    path = run.save(tmp_path / "r")
    assert path == tmp_path / "r.npz" and np.load(path)["t"].size == 101
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.npz"]  # no temporary left
    with pytest.raises(FileNotFoundError):
        run.save(tmp_path / "missing" / "r.npz")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.npz"]


def test_closed_stdout_is_quiet_and_keeps_the_file(tmp_path):
    out = tmp_path / "p.npz"
    cmd = (f"{sys.executable} -m flexjoint simulate --config recommended --set simulation.duration=0.5 "
           f"--print-config --out {out} | head -1; exit ${{PIPESTATUS[0]}}")
    r = subprocess.run(["bash", "-c", cmd], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0 and r.stdout.strip() == "{" and r.stderr == "", (r.returncode, r.stderr)
    assert np.load(out)["t"].size == 501


def test_outputs_are_checked_before_the_run(tmp_path):
    for args, words in ((["--plot", str(tmp_path / "x.foo")], "unsupported format '.foo'"),
                        (["--out", "/nonexistent/x.npz"], "'/nonexistent' does not exist"),
                        (["--out", str(tmp_path)], "is a directory"),
                        (["--set", "simulation.duration=1e9"], "log_every")):
        r = cli("simulate", *args)
        assert r.returncode == 2 and words in r.stderr and r.stdout == "", (args, r.stderr)
        assert len(r.stderr.strip().splitlines()) == 1


# ---- reproduce, check-gains, first contact ----------------------------------------------
def test_short_runs_make_claims_not_measurable():
    rows = build_claims({"duration_s": 0.001, "scenarios": {}})
    assert {r["verdict"] for r in rows} == {"not measurable"}
    assert "needs at least" in rows[0]["why"]


def test_reproduce_rejects_a_non_positive_duration(tmp_path):
    r = cli("reproduce", "--duration", "0", "--out", str(tmp_path / "r"))
    assert r.returncode == 2 and "--duration" in r.stderr and not (tmp_path / "r").exists()


def test_check_gains_validates_through_c_first():
    for s, key in (("plant.I=0", "plant.I"), ("plant.K=nan", "plant.K"), ("plant.K=-40", "plant.K"),
                   ("controller.filter_time_constants=[1e-4,1e-4,1e-4]", "filter_time_constants[0]"),
                   ("controller.observer_gains=[1,1,1,-1]", "observer_gains")):
        r = cli("check-gains", "--set", s)
        assert r.returncode == 2 and key in r.stderr and "Traceback" not in r.stderr, (s, r.stderr)


def test_first_contact():
    r = cli("--version")
    assert r.returncode == 0 and r.stdout.startswith(f"flexjoint {flexjoint.__version__}")
    r = cli("simulate", "--help")
    assert r.returncode == 0 and "recommended" in r.stdout and "exit status" in r.stdout and "4" in r.stdout
    r = cli("check-gains", "--help")
    assert r.returncode == 0 and "override one key" in r.stdout and "exit status" in r.stdout


def test_every_help_page_prints(capsys):
    """flexjoint --help and every subcommand's --help exit 0 with their text (a stray "%" in a help
    string made argparse's formatting fail: `flexjoint --help` was an internal error until 2026-12-21)."""
    from flexjoint import cli as cli_mod

    def status(args):
        try:
            return cli_mod.main(args)
        except SystemExit as e:  # argparse's --help
            return e.code
    assert status(["--help"]) == 0
    out = capsys.readouterr().out
    for name in ["simulate", "check-gains", *cli_mod.SUBCOMMANDS]:
        assert name in out, name
    for name in ["simulate", *cli_mod.SUBCOMMANDS]:
        assert status([name, "--help"]) == 0, name
        captured = capsys.readouterr()
        assert "usage:" in captured.out and "internal error" not in captured.err, (name, captured.err)


def test_internal_errors_are_one_line(monkeypatch, capsys):
    from flexjoint import cli as cli_mod

    def boom(args):
        raise RuntimeError("unexpected\nsecond line")
    monkeypatch.setattr(cli_mod, "cmd_simulate", boom)
    assert cli_mod.main(["simulate"]) == cli_mod.EXIT_INTERNAL
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "internal error (RuntimeError: unexpected second line)" in err


def test_resolve_does_not_warn_for_a_plain_config():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        resolve({"plant_change": [{"t": 10.0, "Mgl": 7.5}]})
    assert os.environ.get("MPLBACKEND") == "Agg"


def test_a_reference_that_overflows_is_a_controller_fault_not_a_rejection():
    # Found by the C API fuzzer: derivatives of y_d that overflow to inf made fj_sim_step return
    # FJ_ERR_NOT_FINITE (negative: "rejected, nothing changed") although the run had stopped.
    run = flexjoint.simulate({"controller": {"kind": "backstepping"}, "simulation": {"duration": 0.01},
                              "reference": {"amplitudes": [1e300], "frequencies": [3000.0]}})
    assert run.n_valid == 0 and int(run.status[0]) == _lib.CONTROLLER_FAULT and run.diverged_at == 0.0
    with pytest.raises(ConfigError, match=r"reference\.transition_time = 1e-05 s must be 0 \(none\) or at least"):
        Config({"reference": {"transition_time": 1e-5}})


# ---- issue 25: the surfaces added since (sweep, Controller, threads, interrupts) ----------------------------------
@pytest.mark.skipif("asan" in os.environ.get("LD_PRELOAD", ""),  # libasan (GCC) or libclang_rt.asan (clang)
                    reason="peak RSS is meaningless under AddressSanitizer (shadow memory, quarantine)")
def test_sweep_honours_log_every_peak_rss(tmp_path):
    """Issue 25.7: a sweep ignored simulation.log_every (a 5e4 s run with log_every = 1000 peaked at 3.55 GB in
    `sweep --workers 1`). 5e6 samples here: the signals a metric reads would take 280 MB per run unthinned;
    with log_every = 1000 the whole sweep process stays under 300 MB peak (pyarrow and NumPy included)."""
    pytest.importorskip("pyarrow")
    spec = tmp_path / "long.toml"
    spec.write_text('base = "recommended"\n[set]\n"simulation.duration" = 5000.0\n"simulation.log_every" = 1000\n'
                    '[grid]\n"plant.K" = [40.0]\n[metrics]\nmax_abs_error = { after = 10.0 }\n')
    script = textwrap.dedent(f"""
        import sys
        from flexjoint.cli import main
        rc = main(["sweep", {str(spec)!r}, "--out", {str(tmp_path / 'out')!r}, "--workers", "1", "--quiet"])
        print([line.split()[1] for line in open("/proc/self/status") if line.startswith("VmHWM:")][0])
        sys.exit(rc)
    """)
    r = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    peak_mb = int(r.stdout.split()[-1]) / 1024
    assert peak_mb < 300, f"peak RSS {peak_mb:.0f} MB"
    from flexjoint.sweep import read_results
    row = read_results(tmp_path / "out").to_pylist()[0]
    run = flexjoint.simulate({"controller": {"kind": "adsc"}, **flexjoint.Config.load("recommended").to_dict(),
                              "simulation": {**flexjoint.Config.load("recommended").data["simulation"],
                                             "duration": 5000.0, "log_every": 1000}, "plant":
                              {**flexjoint.Config.load("recommended").data["plant"], "K": 40.0}})
    e = run.x[:, 0] - run.y_ref
    assert row["max_abs_error"] == float(np.abs(e[run.t >= 10.0 - 1e-12]).max())   # simulate's kept samples


def test_sweep_with_log_every_keeps_simulates_trajectories(tmp_path):
    """A thinned run in a sweep is flexjoint.simulate's run: trajectories and metrics, also after a stop."""
    pytest.importorskip("pyarrow")
    from flexjoint.sweep import parse_spec
    spec = {"set": {"simulation.duration": 3.0, "simulation.log_every": 7},   # the paper's gains: tau 0.2 diverges
            "grid": {"controller.filter_time_constants[*]": [0.005, 0.2], "controller.kind": ["adsc", "dsc"]},
            "metrics": {"max_abs_error": {"after": 0.5}, "max_abs_u": {}, "saturated_fraction": {}}}
    res = flexjoint.sweep(spec, tmp_path / "t", workers=2, quiet=True, keep_trajectories=True)
    s = parse_spec(spec)
    assert "diverged" in res.status_counts()   # tau = 0.2 s with the printed gains: a stop among them
    for row in res.to_pylist():
        direct = flexjoint.simulate(s.config(row["run"]))
        data = np.load(tmp_path / "t" / "trajectories" / f"run-{row['run']:07d}.npz")
        for k in api.RUN_FIELDS:
            assert _same(data[k], direct[k]), (row["run"], k)
        assert row["status"] == ("ok" if not direct.diverged else "diverged")


def test_sweep_failure_before_the_first_run_leaves_nothing(tmp_path, monkeypatch):
    """Issue 25.6: an error found after --out was created left sweep.json and an empty chunks/, and the same
    command then failed with "already holds a sweep". Now what the call created goes again."""
    pytest.importorskip("pyarrow")
    from flexjoint.sweep import runner
    spec = {"base": "recommended", "set": {"simulation.duration": 0.3}, "grid": {"plant.K": [30.0, 40.0]},
            "metrics": {"max_abs_error": {}}}
    real = runner.run_task

    def broken(*a, **kw):
        raise MemoryError
    monkeypatch.setattr(runner, "run_task", broken)
    with pytest.raises(MemoryError):
        flexjoint.sweep(spec, tmp_path / "out", workers=1, quiet=True)
    assert not (tmp_path / "out").exists()
    (tmp_path / "mine").mkdir()        # a folder of the user's: it stays, emptied of what the sweep made
    with pytest.raises(MemoryError):
        flexjoint.sweep(spec, tmp_path / "mine", workers=1, quiet=True)
    assert (tmp_path / "mine").is_dir() and not list((tmp_path / "mine").iterdir())
    from flexjoint.sweep import cli as sweep_cli   # the command line: one line, exit 2, advice that applies
    spec_file = tmp_path / "s.toml"
    spec_file.write_text('base = "recommended"\n[set]\n"simulation.duration" = 0.3\n[grid]\n"plant.K" = [30.0]\n'
                         '[metrics]\nmax_abs_error = {}\n')
    assert sweep_cli.main([str(spec_file), "--out", str(tmp_path / "cli"), "--quiet"]) == 2
    assert not (tmp_path / "cli").exists()
    monkeypatch.setattr(runner, "run_task", real)
    assert flexjoint.sweep(spec, tmp_path / "out", workers=1, quiet=True).n_runs == 2   # the same command runs


def test_distinct_controllers_and_simulations_run_in_parallel_threads_bit_identically():
    """What the docstrings promise: distinct Controller / Simulation objects in different threads at once
    (the C calls release the GIL) give what each gives alone, bit for bit."""
    import threading
    cfgs = [{"controller": {"kind": k, "filter_time_constants": [0.01] * 3}} for k in ("adsc", "dsc", "lqg", "adsc")]
    t = np.arange(20000) * 1e-3

    def ctrl_seq(cfg):
        with flexjoint.Controller(cfg) as c:
            if c.reads_full_state:
                x = np.column_stack([0.5 * np.cos(t), -0.5 * np.sin(t), 0.5 * np.cos(t), -0.5 * np.sin(t)])
                out = c.replay_state(x, np.column_stack([np.sin(t), np.cos(t)]))
            else:
                d = [np.sin(t), np.cos(t), -np.sin(t), -np.cos(t), np.sin(t)][:max(2, c.reference_order + 1)]
                out = c.replay(0.5 * np.cos(t), *d)
            us = [c.step(0.4, 0.0, 1.0, *([0.0] * max(0, c.reference_order - 1))) if not c.reads_full_state
                  else c.step_state([0.4, 0, 0, 0], [0.0, 1.0]) for _ in range(200)]
            return out["u"].tobytes() + np.array(us).tobytes() + c.state.tobytes()

    def sim_seq(cfg):
        with flexjoint.Simulation({**cfg, "simulation": {"duration": 5.0}}) as s:
            return s.run(5001)["x"].tobytes()
    jobs = [(ctrl_seq, c) for c in cfgs] + [(sim_seq, c) for c in cfgs[:2]]
    alone = [fn(c) for fn, c in jobs]
    got = [None] * len(jobs)

    def work(i):
        got[i] = jobs[i][0](jobs[i][1])
    threads = [threading.Thread(target=work, args=(i,)) for i in range(len(jobs))]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert got == alone


_INTERRUPT_PRELUDE = """
import os, signal, sys, time
from flexjoint import _interrupt
_interrupt.install()          # what the command line does at the package's first line
"""


def test_an_interrupt_swallowed_by_a_finalizer_is_delivered_again():
    """Issue 25.12: twice in ~24 tries an interrupt was swallowed and the command ran to completion (exit 0).
    A KeyboardInterrupt raised inside a finalizer is "ignored" by Python; the policy delivers it again."""
    script = _INTERRUPT_PRELUDE + textwrap.dedent("""
        class Slow:
            def __del__(self):
                os.kill(os.getpid(), signal.SIGINT)   # the signal lands while a finalizer runs
                time.sleep(0.5)
        try:
            Slow()
            time.sleep(10)
            print("swallowed")
            sys.exit(0)
        except KeyboardInterrupt:
            sys.stderr.write(_interrupt.message() + "\\n")
            sys.exit(_interrupt.status())
    """)
    r = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60)
    assert r.returncode == 130 and "swallowed" not in r.stdout, (r.returncode, r.stdout, r.stderr)
    assert r.stderr.strip() == "flexjoint: interrupted" and "Traceback" not in r.stderr


def test_a_command_that_returns_after_an_interrupt_still_exits_130():
    script = _INTERRUPT_PRELUDE + textwrap.dedent("""
        try:
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(10)
        except KeyboardInterrupt:
            pass                   # library code that swallows it
        sys.exit(_interrupt.finish(0))
    """)
    r = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60)
    assert r.returncode == 130 and r.stderr.strip() == "flexjoint: interrupted", (r.returncode, r.stderr)


def test_a_second_signal_during_the_clean_up_ends_at_once():
    script = _INTERRUPT_PRELUDE + textwrap.dedent("""
        try:
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(10)
        except KeyboardInterrupt:
            os.kill(os.getpid(), signal.SIGTERM)   # a clean-up that hangs, and the user presses again
            time.sleep(10)
            print("not reached")
    """)
    t0 = __import__("time").monotonic()
    r = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60)
    assert r.returncode == 130 and "not reached" not in r.stdout, (r.returncode, r.stdout, r.stderr)
    assert r.stderr.strip() == "flexjoint: interrupted"
    assert __import__("time").monotonic() - t0 < 9   # not the 10 s sleep: ended by the second signal


def test_the_policy_is_not_installed_when_imported_as_a_library():
    r = subprocess.run([sys.executable, "-c", "import signal, flexjoint; "
                        "print(signal.getsignal(signal.SIGINT) is signal.default_int_handler, "
                        "signal.getsignal(signal.SIGTERM) == signal.SIG_DFL, flexjoint._interrupt.installed())"],
                       capture_output=True, text=True, timeout=60)
    assert r.stdout.split() == ["True", "True", "False"], r.stdout + r.stderr
    from flexjoint import _interrupt
    import sys as _s
    for argv, cli in ((["python", "-m", "flexjoint", "simulate"], True), (["python", "-m", "flexjoint.sweep.cli"], True),
                      (["python", "-m", "pytest"], False), (["python", "-c", "import flexjoint"], False),
                      (["python", "-X", "dev", "-m", "flexjoint"], True), (["python", "script.py"], False)):
        old = _s.orig_argv
        try:
            _s.orig_argv = argv
            assert _interrupt.command_line() is cli, argv
        finally:
            _s.orig_argv = old
