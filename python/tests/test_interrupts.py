"""Interrupts at random moments (issue 25.12): every command, one signal policy.

A harness starts a command, sends SIGINT after a random delay and checks the one guarantee: the
command ends with exit 130 and ONE line on stderr, no traceback, and its outputs are complete or
absent (a sweep: resumable, and --resume finishes it); if the command had already ended, its own
status. A command that goes on working after the signal and exits 0 swallowed it (a failure).

    FLEXJOINT_INTERRUPT_RUNS     number of runs (default 40, what CI runs)
    FLEXJOINT_INTERRUPT_SECONDS  delays are drawn uniformly from 0 .. this (default 3.0)
    FLEXJOINT_INTERRUPT_SEED     seed of the draws (default 25)

Two outcomes are allowed besides exit 130, both in the interpreter's start-up before the package's
first line runs (where the package cannot act): before Python has a SIGINT handler the signal ends
the process itself (returncode -2, nothing on stderr; a shell reports it as 130); after that and
before the package, Python's own KeyboardInterrupt traceback with no frame of flexjoint's (exit 1 or -2),
or Python's "Exception ignored" of it in an import-lock callback (the interrupt swallowed, the command
runs on). They are counted and printed, as is every outcome.
"""
from __future__ import annotations

import json
import os
import random
import shutil
import signal
import subprocess
import sys
import time
import zipfile
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

import corpus_fixtures

RUNS = int(os.environ.get("FLEXJOINT_INTERRUPT_RUNS", "40"))
SECONDS = float(os.environ.get("FLEXJOINT_INTERRUPT_SECONDS", "3.0"))
SEED = int(os.environ.get("FLEXJOINT_INTERRUPT_SEED", "25"))


def _png_complete(p: Path) -> bool:
    b = p.read_bytes()
    return b.startswith(b"\x89PNG\r\n\x1a\n") and b[-12:-4] == b"\x00\x00\x00\x00IEND"


def _no_temporaries(d: Path) -> list[str]:
    return [str(p) for p in d.rglob("*") if p.name.endswith(".tmp") or ".tmp." in p.name or ".partial-" in p.name]


def _check_simulate(d: Path) -> list[str]:
    bad = _no_temporaries(d)
    if (d / "run.npz").exists():
        with np.load(d / "run.npz") as z:
            for k in z.files:
                z[k]
    if (d / "run.png").exists() and not _png_complete(d / "run.png"):
        bad.append("run.png is not a complete PNG")
    return bad


def _check_fmu(d: Path) -> list[str]:
    bad = _no_temporaries(d)
    if (d / "x.fmu").exists():
        with zipfile.ZipFile(d / "x.fmu") as z:
            if z.testzip() is not None:
                bad.append("x.fmu is damaged")
    return bad


def _check_reproduce(d: Path) -> list[str]:
    bad = _no_temporaries(d)
    if (d / "rep").exists() and not ((d / "rep" / "report.md").exists() and (d / "rep" / "metrics.json").exists()):
        bad.append("rep/ exists but is not a complete reproduction")
    return bad


def _check_plots(d: Path) -> list[str]:
    bad = _no_temporaries(d)
    for p in (d / "out" / "plots").glob("*.png") if (d / "out" / "plots").is_dir() else []:
        if not _png_complete(p):
            bad.append(f"{p.name} is not a complete PNG")
    return bad


def _check_sweep(d: Path, cmd: list[str]) -> list[str]:
    """Absent, or resumable: --resume finishes it and every run is there once."""
    bad = _no_temporaries(d / "out") if (d / "out").exists() else []
    if not (d / "out").exists():
        return bad
    meta = json.loads((d / "out" / "sweep.json").read_text())
    r = subprocess.run(cmd + ["--resume", "--quiet"], capture_output=True, text=True, cwd=d, timeout=600)
    if r.returncode != 0:
        return bad + [f"--resume failed (exit {r.returncode}): {r.stderr.strip()[-300:]}"]
    from flexjoint.sweep import read_results
    runs = read_results(d / "out").column("run").to_pylist()
    if runs != list(range(meta["n_runs"])):
        bad.append(f"after --resume {len(runs)} runs of {meta['n_runs']}")
    return bad


def _commands(d: Path):
    py = [sys.executable, "-m", "flexjoint"]
    spec = d / "spec.toml"
    return {
        "simulate": (py + ["simulate", "--set", "simulation.duration=2000", "--set", "simulation.log_every=10",
                           "--set", "controller.filter_time_constants=[0.005,0.005,0.005]", "--out", "run.npz",
                           "--plot", "run.png"], _check_simulate),
        "check-gains": (py + ["check-gains"], _no_temporaries),
        "reproduce": (py + ["reproduce", "--out", "rep", "--duration", "1"], _check_reproduce),
        "export-fmu": (py + ["export-fmu", "--out", "x.fmu"], _check_fmu),
        "sweep": (py + ["sweep", str(spec), "--out", "out", "--workers", "2"], None),
        "sweep-dask-local": (py + ["sweep", str(spec), "--out", "out", "--workers", "2", "--scheduler", "dask-local"],
                             None),
        "sweep-plot": (py + ["sweep-plot", "out"], _check_plots),
    }


# The last line each command prints when its work is done.
DONE = {"simulate": "wrote run.png", "check-gains": "Sampling: dt", "reproduce": "claims:", "export-fmu": "wrote x.fmu",
        "sweep": "wrote out/results.parquet", "sweep-plot": "wrote out/plots/"}


def _one(name: str, delay: float, d: Path) -> tuple[str, str]:
    """(outcome, detail): interrupted, finished (ended before the signal), early (killed by the signal
    before the interpreter had a handler), or fail."""
    d.mkdir(parents=True)
    if name.startswith("sweep"):
        corpus_fixtures.spec_file(d, "slow")
    if name == "sweep-plot":
        corpus_fixtures.sweep_dir(d, "tiny")
    cmd, check = _commands(d)[name]
    done = DONE[name.split("-dask")[0]]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=d,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    time.sleep(delay)
    sent = proc.poll() is None
    if sent:
        proc.send_signal(signal.SIGINT)
    t_sent = time.monotonic()
    out, err = proc.communicate(timeout=600)
    lag = time.monotonic() - t_sent
    rc = proc.returncode
    lines = err.strip().splitlines()
    if "Traceback" in err:
        if sent and rc in (1, -signal.SIGINT) and err.rstrip().endswith("KeyboardInterrupt") \
                and "flexjoint" not in err:
            # raised in the interpreter's start-up, before the package's first line ran (no frame of
            # flexjoint's): outside what the package can handle, counted
            return "before the package", f"exit {rc}"
        head = err.split("\nKeyboardInterrupt")[0]
        if sent and err.startswith("Exception ignored in") and "\nKeyboardInterrupt" in err and "flexjoint" not in head:
            # Python's own unraisable hook ignored it in an import-lock callback before the package's first
            # line installed the policy (which would have raised it again): swallowed by the interpreter
            return "before the package (swallowed)", f"exit {rc}"
        return "fail", f"traceback (exit {rc}): {err[-400:]}"
    if not sent:
        if rc not in (0, 3):
            return "fail", f"ended by itself with exit {rc}: {err[-300:]}"
        outcome = "finished"
    elif rc == 130:
        if len(lines) != 1 or not ("interrupted" in lines[0] or "--resume" in lines[0]):
            return "fail", f"exit 130 but stderr {lines!r}"
        outcome = "interrupted"
    elif rc == -signal.SIGINT and not err.strip():
        outcome = "early"   # before the interpreter had a SIGINT handler
    elif rc in (0, 3) and lag < 1.0 and done in out:
        outcome = "finished"   # its work was done (its last line printed) when the signal came: it changes nothing
    else:
        return "fail", f"exit {rc} {lag:.2f} s after the signal (swallowed?); stderr {lines[-3:]!r}"
    bad = _check_sweep(d, cmd) if check is None else check(d)
    if bad:
        return "fail", f"{outcome}, but the outputs: {bad}"
    return outcome, f"exit {rc}"


def test_sigint_at_random_moments(tmp_path):
    pytest.importorskip("pyarrow")
    rng = random.Random(SEED)
    names = list(_commands(tmp_path).keys())
    corpus_fixtures._built("tiny")
    outcomes, failures, per = Counter(), [], Counter()
    t0 = time.monotonic()
    try:
        for i in range(RUNS):
            name = names[i % len(names)]
            delay = rng.uniform(0.0, SECONDS)
            outcome, detail = _one(name, delay, tmp_path / f"run-{i:04d}")
            outcomes[outcome] += 1
            per[(name, outcome)] += 1
            if outcome == "fail":
                failures.append(f"{name} after {delay:.3f} s: {detail}")
            shutil.rmtree(tmp_path / f"run-{i:04d}", ignore_errors=True)
    finally:
        corpus_fixtures.cleanup()
    print(f"\n{RUNS} interrupts in {time.monotonic() - t0:.0f} s (delays 0..{SECONDS:g} s, seed {SEED}): "
          + ", ".join(f"{k} {v}" for k, v in sorted(outcomes.items())))
    for (name, outcome), v in sorted(per.items()):
        print(f"  {name:18s} {outcome:12s} {v}")
    assert not failures, "\n".join(failures)
    assert outcomes["interrupted"] >= RUNS // 2, outcomes   # most signals must land while a command works
