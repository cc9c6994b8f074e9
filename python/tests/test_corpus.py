"""The bad-input corpus: every file of python/tests/corpus/ is one case run
through the command line (a subprocess, as a user runs it), or, under
corpus/controller/ and corpus/fmu/, one call of the Python Controller or of
the FMU through FMPy's low-level API.

A command-line case is a TOML file (the configuration, passed as --config FILE)
whose leading comment lines starting with ``#!`` say what to run and expect:

    #! command: simulate        (default; or check-gains, reproduce, sweep, ...)
    #! config: file             (default: --config THIS_FILE; "positional": THIS_FILE as
                                 the first argument; "none": no configuration file)
    #! args: --set a.b=1 ...    (more arguments, shell-split)
    #! python: ARGS             (instead of -m flexjoint COMMAND: the interpreter with ARGS)
    #! env: NAME=VALUE ...      (environment changes; NAME= removes NAME)
    #! setup: NAME ARG ...      (corpus_fixtures.SETUPS[NAME](tmp, ARG, ...) first; repeatable)
    #! limit: fsize=BYTES       (RLIMIT_FSIZE of the command: the disk is full after BYTES)
    #! signal: INT at=loaded    (send SIGINT once the library is loaded; at=file:GLOB once a
                                 file exists; at=SECONDS after the start)
    #! timeout: SECONDS         (a hang guard: the command is killed after it and the case fails;
                                 default 300)
    #! exit: 2                  (expected exit status)
    #! stderr: fragment         (must appear in stderr; stdout: likewise for stdout)
    #! absent: PATH ...         (must not exist afterwards; globs allowed; repeatable)
    #! present: PATH ...        (must exist afterwards; repeatable)
    #! unchanged: PATH          (a file or folder the command must leave byte-identical)
    #! covers: surface:item ... (what the case exercises, for the completeness test)

Placeholders in args, env, setup, absent, present, unchanged: {tmp} (the case's fresh working
directory), {binary} (a file of non-UTF-8 bytes), {case} (this file), {libz} / {libm} (system
libraries), {fmu_binary} (the FMU binary), {library} (libflexjoint itself).

Every case must also exit without a traceback and, for a failure, with exactly
one line on stderr. Add a case: drop a file in the folder.
"""
from __future__ import annotations

import hashlib
import math
import os
import resource
import shlex
import signal
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

import corpus_fixtures

CORPUS = Path(__file__).resolve().parent / "corpus"
CALL_DIRS = ("controller", "fmu")
CASES = sorted(p for p in CORPUS.rglob("*.toml") if p.relative_to(CORPUS).parts[0] not in CALL_DIRS)
CONTROLLER_CASES = sorted((CORPUS / "controller").glob("*.toml"))
FMU_CASES = sorted((CORPUS / "fmu").glob("*.toml"))
REPEATED = ("absent", "present", "setup", "covers", "env")


def _id(p: Path) -> str:
    return str(p.relative_to(CORPUS).with_suffix(""))


def directives(path: Path) -> dict:
    d: dict = {"command": "simulate", "config": "file", "args": "", "exit": None}
    for k in REPEATED:
        d[k] = []
    for line in path.read_text(encoding="utf-8", errors="replace").splitlines():
        if line.startswith("#!"):
            key, _, value = line[2:].partition(":")
            key, value = key.strip(), value.strip()
            if key in REPEATED:
                d[key].append(value)
            else:
                d[key] = value
    return d


def _covered(cases) -> set[str]:
    out = set()
    for c in cases:
        for line in directives(c)["covers"]:
            out.update(line.split())
    return out


def _options(parser) -> set[str]:
    return {s for a in parser._actions for s in a.option_strings if s.startswith("--") and s != "--help"}


def surfaces() -> dict[str, set[str]]:
    """What each surface offers a user, read from the code: a new option, spec key, method or
    command without a corpus case fails test_corpus_is_complete."""
    import flexjoint
    from flexjoint import cli
    from flexjoint.designer import cli as design_cli
    from flexjoint.integrations import fmi
    from flexjoint.identify import cli as identify_cli, excite
    from flexjoint.report import evaluate as evaluate_cli
    from flexjoint.sweep import cli as sweep_cli, plots, results, spec
    out = {
        "design": _options(design_cli._parser()),
        "evaluate": _options(evaluate_cli._parser()),
        "identify": _options(identify_cli.parser()),
        "excite": _options(excite.parser()),
        "sweep": _options(sweep_cli.parser()),
        "sweep-plot": _options(plots.parser()) | {f"--kind={k}" for k in plots.KINDS},
        "export-fmu": _options(fmi.parser()) | {f"--what={k}" for k in fmi.MODELS},
        "spec": set(spec.SPEC_KEYS) - {"description", "name"} | {f"random.{k}" for k in spec.DISTRIBUTIONS}
        | {"random.n", "random.seed", "random.bounds", "grid.scale", "metrics.metric"}
        | {f"options.{k}" for k in spec.OPTION_KEYS},
        "sweep-folder": set(results.FOLDER_PARTS),
        # the methods of Controller and its bases (close comes from _lib.HandleOwner)
        "controller": {n for cls in flexjoint.Controller.__mro__[:-1] for n, v in vars(cls).items()
                       if not n.startswith("_") and (callable(v) or isinstance(v, property) and v.fset)}
        | {"__init__"},
        "fmu": set(FMU_CALLS),
        "library": {f"{var}:{cmd}" for var, cmds in LIBRARY_COMMANDS.items() for cmd in cmds},
        "interrupt": set(cli.SUBCOMMANDS) | {"simulate"},
        "files": {"config-fifo", "config-device", "spec-fifo", "spec-not-utf8", "out-device"},
    }
    return out


# The FMI calls a user makes with values of their own (FMPy's FMU2Slave names).
FMU_CALLS = ("instantiate", "setupExperiment", "enterInitializationMode", "setReal", "setInteger", "getReal",
             "getInteger", "doStep", "reset", "terminate")
# Each variable that names a file the package loads, with every command that loads it.
LIBRARY_COMMANDS = {"FLEXJOINT_LIBRARY": ("simulate", "check-gains", "bench", "sweep", "export-fmu", "import"),
                    "FLEXJOINT_FMU_BINARY": ("export-fmu",)}


def test_corpus_is_complete():
    from flexjoint.config import SCHEMA

    def leaves(schema, prefix=""):
        for k, spec in schema.items():
            full = f"{prefix}.{k}" if prefix else k
            if isinstance(spec, dict):
                yield from leaves(spec, full)
            else:
                yield full
    names = {p.stem for p in CASES if p.parent == CORPUS}
    for key in leaves(SCHEMA):  # every key has at least one bad-type or bad-choice case
        slug = key.replace(".", "_")
        assert {f"type_{slug}", f"choice_{slug}"} & names, f"no corpus case for {key}"
    for case in CASES + CONTROLLER_CASES + FMU_CASES:
        d = directives(case)
        assert d["exit"] is not None or {"raises", "result", "status", "after"} & set(d), f"{case.name}: no expectation"
        if d["exit"] is not None:
            assert "stderr" in d or "stdout" in d, f"{case.name}: no expectation"
    covered = _covered(CASES + CONTROLLER_CASES + FMU_CASES)
    missing = [f"{s}:{item}" for s, items in surfaces().items() for item in sorted(items) if f"{s}:{item}" not in covered]
    assert not missing, f"no corpus case covers {missing}"
    unknown = sorted(c for c in covered if c.split(":", 1)[0] not in surfaces()
                     or c.split(":", 1)[1] not in surfaces()[c.split(":", 1)[0]])
    assert not unknown, f"cases cover what no surface has (renamed?): {unknown}"


# ---- command-line cases --------------------------------------------------------------------------------
def _placeholders(tmp: Path, case: Path) -> dict:
    return {"tmp": tmp, "binary": tmp / "binary.toml", "case": case, "libz": corpus_fixtures.system_library("z"),
            "libm": corpus_fixtures.system_library("m"), "fmu_binary": corpus_fixtures.fmu_binary(),
            "library": _library()}


def _library() -> str:
    from flexjoint import _lib
    return str(_lib.LIBRARY_PATH)


def _tree(path: Path) -> str:
    """A digest of a file or folder (names and bytes)."""
    h = hashlib.sha256()
    if path.is_file():
        h.update(path.read_bytes())
    elif path.is_dir():
        for p in sorted(path.rglob("*")):
            h.update(str(p.relative_to(path)).encode())
            if p.is_file():
                h.update(p.read_bytes())
    else:
        h.update(b"<missing>")
    return h.hexdigest()


def _has_library(pid: int) -> bool:
    try:
        return "libflexjoint" in Path(f"/proc/{pid}/maps").read_text()
    except OSError:
        return False


class _Result:
    def __init__(self, returncode, stdout, stderr, checks, expect=None):
        self.returncode, self.stdout, self.stderr, self.checks = returncode, stdout, stderr, checks
        self.expect = expect or {}   # the stdout / stderr fragments, placeholders filled in


def _run(case: Path, tmp: Path) -> _Result:
    d = directives(case)
    tmp.mkdir(parents=True, exist_ok=True)
    ph = _placeholders(tmp, case)
    ph["binary"].write_bytes(bytes(range(128, 256)) * 4)
    fmt = lambda s: s.format(**ph)  # noqa: E731
    for line in d["setup"]:
        name, *args = shlex.split(fmt(line))
        corpus_fixtures.SETUPS[name](tmp, *args)
    extra = [fmt(a) for a in shlex.split(d["args"])]
    cmd = [sys.executable, "-m", "flexjoint"] + ([d["command"]] if d["command"] != "none" else [])
    if "python" in d:   # the interpreter with other arguments (e.g. -c "import flexjoint")
        cmd = [sys.executable] + [fmt(a) for a in shlex.split(d["python"])]
    if d["config"] == "file":
        cmd += ["--config", str(case)]
    elif d["config"] == "positional":
        cmd += [str(case)]
    env = dict(os.environ)
    for line in d["env"]:
        for item in shlex.split(fmt(line)):
            k, _, v = item.partition("=")
            if v:
                env[k] = v
            else:
                env.pop(k, None)
    unchanged = {p: _tree(Path(p)) for p in ([fmt(d["unchanged"])] if "unchanged" in d else [])}
    limit = d.get("limit")

    def preexec():
        # SIGINT default (a background CI shell starts its jobs with SIGINT ignored)
        signal.signal(signal.SIGINT, signal.SIG_DFL)
        if limit:
            what, _, n = limit.partition("=")
            assert what == "fsize"
            resource.setrlimit(resource.RLIMIT_FSIZE, (int(n), int(n)))

    timeout = float(d.get("timeout", 300))
    t0 = time.monotonic()
    proc = subprocess.Popen(cmd + extra, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp, env=env,
                            preexec_fn=preexec)
    checks = []
    if "signal" in d:
        name, _, when = d["signal"].partition(" at=")
        sig = getattr(signal, "SIG" + name.strip())
        while proc.poll() is None and time.monotonic() - t0 < timeout:
            if when == "loaded" and _has_library(proc.pid):
                break
            if when.startswith("file:") and list(tmp.glob(fmt(when[5:]).replace(str(tmp) + "/", ""))):
                break
            if when.replace(".", "").isdigit() and time.monotonic() - t0 >= float(when):
                break
            time.sleep(0.002)
        if proc.poll() is None:
            proc.send_signal(sig)
        else:
            checks.append(f"the command ended (exit {proc.returncode}) before the signal could be sent")
    try:
        out, err = proc.communicate(timeout=max(1.0, timeout - (time.monotonic() - t0)))
    except subprocess.TimeoutExpired:
        proc.kill()
        out, err = proc.communicate()
        return _Result("timeout", out, err, checks + [f"did not end within {timeout:g} s"])
    expect = {k: fmt(d[k]) for k in ("stdout", "stderr") if k in d}
    for line in d["absent"]:
        for p in shlex.split(fmt(line)):
            hits = list(tmp.glob(os.path.relpath(p, tmp))) if p.startswith(str(tmp)) else \
                ([Path(p)] if Path(p).exists() else [])
            checks += [f"{h} exists" for h in hits]
    for line in d["present"]:
        for p in shlex.split(fmt(line)):
            if not Path(p).exists():
                checks.append(f"{p} is missing")
    for p, digest in unchanged.items():
        if _tree(Path(p)) != digest:
            checks.append(f"{p} was changed")
    return _Result(proc.returncode, out, err, checks, expect)


@pytest.fixture(scope="module")
def results(tmp_path_factory, request):
    """All selected cases at once, a few subprocesses in parallel (each is mostly interpreter start-up)."""
    base = tmp_path_factory.mktemp("corpus")
    selected = [c for c in CASES if any(getattr(item, "callspec", None) and item.callspec.params.get("case") == c
                                        for item in request.session.items)] or CASES
    for c in selected:   # the shared sweep folders are built once, in this process, before the threads
        for line in directives(c)["setup"]:
            name, *args = shlex.split(line)
            if name == "sweep_dir":
                corpus_fixtures._built(args[0], len(args) > 2 and args[2] == "unfinished")
    try:
        with ThreadPoolExecutor(max_workers=4) as pool:
            futures = {c: pool.submit(_run, c, base / _id(c)) for c in selected}
            yield {c: f.result() for c, f in futures.items()}
    finally:
        corpus_fixtures.cleanup()


@pytest.mark.parametrize("case", CASES, ids=[_id(c) for c in CASES])
def test_case(case, results):
    d = directives(case)
    r = results[case]
    where = f"{case.name}: exit {r.returncode}\nstdout: {r.stdout[-500:]}\nstderr: {r.stderr[-1000:]}"
    assert not r.checks, f"{r.checks}\n{where}"
    assert r.returncode == int(d["exit"]), where
    assert "Traceback" not in r.stderr, where
    for k in ("stdout", "stderr"):
        if k in d:
            assert r.expect.get(k, d[k]) in getattr(r, k), where
    if r.returncode in (2, 130):
        assert len(r.stderr.strip().splitlines()) == 1, where


# ---- Controller calls ----------------------------------------------------------------------------------
def _call_env():
    import flexjoint
    return {"np": np, "math": math, "inf": math.inf, "nan": math.nan, "Config": flexjoint.Config,
            "Controller": flexjoint.Controller}


def _snapshot(ctrl):
    return (ctrl.state.tobytes(), ctrl.u, ctrl.status, ctrl.flags, ctrl.theta_hat.tobytes(), ctrl.z_hat.tobytes(),
            ctrl.kind, ctrl.reference_order, ctrl.config.to_json())


@pytest.mark.parametrize("case", CONTROLLER_CASES, ids=[_id(c) for c in CONTROLLER_CASES])
def test_controller_case(case):
    """``#! call: EXPR`` on a Controller of this file's configuration (``ctrl``) after ``#! before: EXPR``
    (default: five steps); ``#! raises: NAME`` and ``#! match: WORDS`` expect an exception (of
    flexjoint's) whose message has the words, and the controller must be exactly as it was; ``#! result:
    EXPR`` (with ``r`` the call's value) must hold otherwise."""
    import flexjoint
    d = directives(case)
    text = case.read_text()
    cfg = flexjoint.Config(__import__("tomllib").loads(text))
    env = _call_env()
    with flexjoint.Controller(cfg) as ctrl:
        env["ctrl"] = ctrl
        exec(d.get("before", "for k in range(5): ctrl.step(0.5 - 1e-4 * k, 0.0, 1.0)"
                   if not ctrl.reads_full_state else
                   "for k in range(5): ctrl.step_state([0.5, 0, 0, 0], [0.0, 1.0, 0.0, -1.0, 0.0])"), env)
        before = _snapshot(ctrl)
        if "raises" in d:
            with pytest.raises(getattr(flexjoint, d["raises"])) as info:
                eval(d["call"], env)
            assert type(info.value).__module__.startswith("flexjoint"), type(info.value)
            assert d.get("match", "") in str(info.value), str(info.value)
            assert _snapshot(ctrl) == before, "a refused call changed the controller"
        else:
            env["r"] = eval(d["call"], env)
            assert eval(d["result"], env), f"{d['result']} with r = {env['r']!r}"


# ---- FMU calls through FMPy's low-level API ---------------------------------------------------------------
@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    pytest.importorskip("fmpy")
    from flexjoint.integrations import fmi
    d = tmp_path_factory.mktemp("fmus")
    cfg = {"controller": {"filter_time_constants": [0.005] * 3}, "simulation": {"duration": 2.0}}
    return {what: str(fmi.export_fmu(d / f"{what}.fmu", what, cfg)) for what in fmi.MODELS}


class _FmuLog:
    def __init__(self):
        self.messages = []

    def __call__(self, env, name, status, category, message):
        self.messages.append(message.decode(errors="replace"))


@pytest.mark.parametrize("case", FMU_CASES, ids=[_id(c) for c in FMU_CASES])
def test_fmu_case(case, fmus):
    """``#! what: closed-loop|controller``; ``#! before: EXPR`` (default: instantiate, set up, initialize);
    ``#! call: EXPR`` on ``fmu`` (an fmpy.fmi2.FMU2Slave, ``vr`` the value references by name);
    ``#! status: error`` expects fmpy's exception naming the call, ``#! log: WORDS`` in the FMU's log;
    ``#! after: EXPR`` must hold afterwards (e.g. the instance did not advance and still works)."""
    import fmpy
    import fmpy.fmi2
    d = directives(case)
    path = fmus[d.get("what", "closed-loop")]
    md = fmpy.read_model_description(path)
    log = _FmuLog()
    fmu = fmpy.fmi2.FMU2Slave(guid=md.guid, unzipDirectory=fmpy.extract(path),
                              modelIdentifier=md.coSimulation.modelIdentifier, instanceName="corpus")
    callbacks = fmpy.fmi2.fmi2CallbackFunctions()
    callbacks.logger = fmpy.fmi2.fmi2CallbackLoggerTYPE(log)
    callbacks.allocateMemory = fmpy.fmi2.fmi2CallbackAllocateMemoryTYPE(fmpy.fmi2.calloc)
    callbacks.freeMemory = fmpy.fmi2.fmi2CallbackFreeMemoryTYPE(fmpy.fmi2.free)
    env = {"fmu": fmu, "vr": {v.name: v.valueReference for v in md.modelVariables}, "math": math, "inf": math.inf,
           "nan": math.nan, "callbacks": callbacks, "log": log}
    exec(d.get("before", "fmu.instantiate(callbacks=callbacks, loggingOn=True)\nfmu.setupExperiment(startTime=0.0)\n"
                         "fmu.enterInitializationMode()\nfmu.exitInitializationMode()").replace("; ", "\n"), env)
    try:
        if d.get("status") == "error":
            with pytest.raises(Exception) as info:
                eval(d["call"], env)
            assert d["call"].split("(")[0].split(".")[-1].lower() in str(info.value).lower(), str(info.value)
        else:
            env["r"] = eval(d["call"], env)
        if "log" in d:
            assert any(d["log"] in m for m in log.messages), log.messages
        if "after" in d:
            assert eval(d["after"], env), d["after"]
    finally:
        try:
            fmu.freeInstance()
        except Exception:  # noqa: BLE001 - freed by the case itself
            pass
