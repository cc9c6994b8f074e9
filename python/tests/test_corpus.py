"""The bad-input corpus: every file of python/tests/corpus/ is one case run
through the command line (a subprocess, as a user runs it).

A case is a TOML file (the configuration, passed as --config FILE) whose
leading comment lines starting with ``#!`` say what to run and expect:

    #! command: simulate        (default; or check-gains, reproduce, ...)
    #! config: file             (default: --config THIS_FILE; "positional": THIS_FILE as
                                 the first argument; "none": no configuration file)
    #! args: --set a.b=1 ...    (more arguments, shell-split; {tmp} is a fresh
                                 directory, {binary} a file of non-UTF-8 bytes)
    #! exit: 2                  (expected exit status)
    #! stderr: fragment         (must appear in stderr; stdout: likewise for stdout)

Every case must also exit without a traceback and, for a failure, with exactly
one line on stderr. Add a case: drop a file in the folder.
"""
import shlex
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

CORPUS = Path(__file__).resolve().parent / "corpus"
CASES = sorted(CORPUS.glob("*.toml"))


def directives(path: Path) -> dict:
    d = {"command": "simulate", "config": "file", "args": "", "exit": None}
    for line in path.read_text(encoding="utf-8", errors="replace").splitlines():
        if line.startswith("#!"):
            key, _, value = line[2:].partition(":")
            d[key.strip()] = value.strip()
    return d


def test_corpus_is_complete():
    from flexjoint.config import SCHEMA

    def leaves(schema, prefix=""):
        for k, spec in schema.items():
            full = f"{prefix}.{k}" if prefix else k
            if isinstance(spec, dict):
                yield from leaves(spec, full)
            else:
                yield full
    names = {p.stem for p in CASES}
    for key in leaves(SCHEMA):  # every key has at least one bad-type or bad-choice case
        slug = key.replace(".", "_")
        assert {f"type_{slug}", f"choice_{slug}"} & names, f"no corpus case for {key}"
    for case in CASES:
        d = directives(case)
        assert d["exit"] is not None and ("stderr" in d or "stdout" in d), f"{case.name}: no expectation"


def _run(case: Path, tmp: Path) -> subprocess.CompletedProcess:
    d = directives(case)
    tmp.mkdir(parents=True, exist_ok=True)
    binary = tmp / "binary.toml"
    binary.write_bytes(bytes(range(128, 256)) * 4)
    extra = [a.format(tmp=tmp, binary=binary) for a in shlex.split(d["args"])]
    cmd = [sys.executable, "-m", "flexjoint", d["command"]]
    if d["config"] == "file":
        cmd += ["--config", str(case)]
    elif d["config"] == "positional":
        cmd += [str(case)]
    return subprocess.run(cmd + extra, capture_output=True, text=True, timeout=300, cwd=tmp)


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    """All cases at once, a few subprocesses in parallel (each is mostly interpreter start-up)."""
    base = tmp_path_factory.mktemp("corpus")
    with ThreadPoolExecutor(max_workers=4) as pool:
        futures = {c: pool.submit(_run, c, base / c.stem) for c in CASES}
        return {c: f.result() for c, f in futures.items()}


@pytest.mark.parametrize("case", CASES, ids=[c.stem for c in CASES])
def test_case(case, results):
    d = directives(case)
    r = results[case]
    where = f"{case.name}: exit {r.returncode}\nstdout: {r.stdout[-500:]}\nstderr: {r.stderr[-1000:]}"
    assert r.returncode == int(d["exit"]), where
    assert "Traceback" not in r.stderr, where
    if "stderr" in d:
        assert d["stderr"] in r.stderr, where
    if "stdout" in d:
        assert d["stdout"] in r.stdout, where
    if r.returncode == 2:
        assert len(r.stderr.strip().splitlines()) == 1, where
