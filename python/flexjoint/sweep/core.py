"""`sweep(spec, out=...)`: run every run of a spec and collect the table."""
from __future__ import annotations

import os
import re
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping

from .. import _lib
from .._lib import FlexjointError
from ..config import ConfigError
from .results import ResultDir, rows_to_table
from .runner import DaskBackend, batches, default_batch_size, execute_threads, prepare
from .spec import SweepSpec, parse_spec

SCHEDULERS = ("threads", "dask-local", "dask")


class SweepInterrupted(Exception):
    """The sweep was stopped (Ctrl-C) before every run finished; the finished runs are saved."""

    def __init__(self, message: str, done: int, total: int):
        super().__init__(message)
        self.done, self.total = done, total


@dataclass
class SweepResult:
    """The outcome of a sweep: `table` (pyarrow.Table, one row per run, sorted
    by run), the spec, the directory (or None), and how it ran."""
    table: object
    spec: SweepSpec
    out: Path | None
    ran: int                  # runs executed by this call (the rest came from --resume)
    seconds: float
    scheduler: str
    workers: int
    info: dict = field(default_factory=dict)

    def column(self, name: str):
        """A column as a NumPy array."""
        return self.table.column(name).to_numpy(zero_copy_only=False)

    def to_pylist(self) -> list[dict]:
        return self.table.to_pylist()

    @property
    def n_runs(self) -> int:
        return self.table.num_rows

    def status_counts(self) -> dict[str, int]:
        out: dict[str, int] = {}
        for s in self.table.column("status").to_pylist():
            out[s] = out.get(s, 0) + 1
        return out


def default_workers() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover
        return max(1, os.cpu_count() or 1)


def _progress(total: int, initial: int, quiet: bool | None):
    disable = quiet if quiet is not None else not sys.stderr.isatty()
    if disable:
        return None
    try:
        from tqdm import tqdm
    except ImportError:
        return None
    return tqdm(total=total, initial=initial, unit="run", dynamic_ncols=True, smoothing=0.1, file=sys.stderr)


DEFAULT_MAX_MEMORY_BYTES = 2 * 2 ** 30
_ADDRESS_RE = re.compile(r"^(tcp|tls|ws|wss|ucx)://(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9_.-]+):(\d{1,5})$")


def check_address(address: str) -> None:
    """A Dask scheduler address as distributed takes it: tcp://HOST:PORT (or tls://, ws://, wss://, ucx://)."""
    m = _ADDRESS_RE.match(address) if isinstance(address, str) else None
    if not m or not 0 < int(m.group(3)) < 65536:
        raise ConfigError(f"--address {address!r}: expected tcp://HOST:PORT (or tls://, ws://, wss://, ucx://) "
                          "with a port 1..65535, e.g. tcp://127.0.0.1:8786")


def memory_estimate(spec: SweepSpec, *, scheduler: str, workers: int, in_memory: bool, resume: bool,
                    keep_trajectories: bool, chunk: int) -> dict[str, int]:
    """Bytes a sweep needs in this process (and, for dask-local, its worker processes on this machine),
    by part: the result table (in memory or merged from the chunks at the end), the rows not yet in a
    chunk, the run list of a resume, and each worker's run buffers (a run honours simulation.log_every)."""
    from ..config import ROW_BYTES
    from .runner import signals_for
    string_keys = sum(1 for c in _key_types(spec) if c == "string")
    numeric = 1 + len(spec.keys) - string_keys + len(spec.metrics) + 2          # run, keys, metrics, times
    arrow_row = 8 * numeric + 24 * string_keys + 2 * 24                          # + status and message strings
    py_row = 240 + 90 * (numeric + string_keys + 2)                             # a dict of Python objects
    parts = {"table": spec.n_runs * (py_row + 2 * arrow_row if in_memory else 3 * arrow_row),
             "pending rows": min(chunk, spec.n_runs) * py_row}
    if resume:
        parts["resume run list"] = spec.n_runs * 64
    rows, every = spec.max_kept_rows()
    fields = signals_for(spec, keep_trajectories)
    from ..api import _WIDTH, CHUNK_SAMPLES
    per_row = sum(8 * _WIDTH.get(f, 1) for f in fields) if every == 1 else ROW_BYTES
    per_run = rows * per_row + (CHUNK_SAMPLES * ROW_BYTES if every > 1 else 0)
    if keep_trajectories:
        per_run += rows * ROW_BYTES   # the copy written to trajectories/
    if scheduler != "dask":   # a remote cluster's memory is its own
        parts[f"run buffers ({workers} worker{'s' if workers > 1 else ''})"] = workers * per_run
    return parts


def _key_types(spec: SweepSpec) -> list[str]:
    from .results import schema
    try:
        import pyarrow as pa
    except ImportError:
        return ["float"] * len(spec.keys)
    sch = schema(spec)
    return ["string" if pa.types.is_string(sch.field(k).type) else "number" for k in spec.keys]


def check_memory(spec: SweepSpec, budget: int, **kw) -> int:
    """Refuse, before anything runs or is written, a sweep that would need more than `budget` bytes."""
    from ..config import _human_bytes
    parts = memory_estimate(spec, **kw)
    need = sum(parts.values())
    if need > budget:
        detail = ", ".join(f"{k} {_human_bytes(v)}" for k, v in parts.items() if v)
        raise ConfigError(f"the sweep would need about {_human_bytes(need)} of memory ({spec.n_runs} runs: {detail}), "
                          f"more than options.max_memory_bytes = {_human_bytes(budget)}: sweep fewer runs (split "
                          "it into several sweeps), keep fewer samples per run (simulation.log_every), or raise "
                          "options.max_memory_bytes (--max-memory-bytes)", _lib.ERR_OUT_OF_RANGE)
    return need


def sweep(spec: Mapping | str | Path | SweepSpec, out: str | Path | None = None, *, workers: int | None = None,
          scheduler: str = "threads", address: str | None = None, resume: bool = False, overwrite: bool = False,
          keep_trajectories: bool = False, quiet: bool | None = None, batch_size: int | None = None,
          chunk_rows: int | None = None, flush_seconds: float = 2.0,
          max_memory_bytes: int | None = None) -> SweepResult:
    """Run a sweep (a spec mapping, a TOML path, a shipped spec name or a
    SweepSpec). With `out`, rows go to out/ in Parquet chunks as runs finish and
    to out/results.parquet at the end; `resume` skips the runs already there.
    Without `out` the table stays in memory (no resume, no trajectories).

    scheduler: "threads" (default; `workers` threads, default the cores),
    "dask-local" (a distributed.LocalCluster of `workers` processes) or "dask"
    (the scheduler at `address`, tcp://HOST:PORT). The table is the same,
    bit for bit, whatever the scheduler and worker count.

    Every check is made before `out` is created: the spec, the options, the sweep-level memory
    budget (`max_memory_bytes`, else the spec's options.max_memory_bytes, else 2 GiB), the
    scheduler (connected or started), a damaged folder to resume. A failure after that which left
    no finished run removes what this call created; finished runs stay for `resume`.

    Raises ConfigError (SpecError) for a bad spec or option, naming the key;
    SweepInterrupted on Ctrl-C (finished runs are kept in `out`)."""
    s = parse_spec(spec)
    if scheduler not in SCHEDULERS:
        raise ConfigError(f"--scheduler: expected one of {', '.join(SCHEDULERS)}, got {scheduler!r}")
    if scheduler == "dask" and not address:
        raise ConfigError("--scheduler dask needs --address tcp://HOST:PORT (or use --scheduler dask-local)")
    if address and scheduler != "dask":
        raise ConfigError("--address applies to --scheduler dask only")
    if address:
        check_address(address)
    workers = default_workers() if workers is None else workers
    if not isinstance(workers, int) or isinstance(workers, bool) or workers < 1:
        raise ConfigError(f"--workers: expected an integer >= 1, got {workers!r}")
    if out is None and (resume or keep_trajectories):
        raise ConfigError("--resume and --keep-trajectories need an output directory (--out)")
    for name, v in (("--batch-size", batch_size), ("--chunk-rows", chunk_rows),
                    ("--max-memory-bytes", max_memory_bytes)):
        if v is not None and (not isinstance(v, int) or isinstance(v, bool) or v < 1):
            raise ConfigError(f"{name}: expected an integer >= 1, got {v!r}")
    chunk = chunk_rows or s.chunk_rows or 2000
    budget = max_memory_bytes or s.max_memory_bytes or DEFAULT_MAX_MEMORY_BYTES
    check_memory(s, budget, scheduler=scheduler, workers=workers, in_memory=out is None, resume=resume,
                 keep_trajectories=keep_trajectories, chunk=chunk)
    for r in sorted({0, s.n_runs - 1}):   # the first and last run's set-up (draws, conversion) work
        prepare(s, r)

    backend = None
    if scheduler != "threads":   # connected (or started) before --out is created
        backend = DaskBackend(s, address if scheduler == "dask" else None, workers)
    try:
        return _run(s, out, backend, workers=workers, scheduler=scheduler, resume=resume, overwrite=overwrite,
                    keep_trajectories=keep_trajectories, quiet=quiet, batch_size=batch_size, chunk=chunk,
                    flush_seconds=flush_seconds)
    finally:
        if backend is not None:
            backend.close()


def _run(s: SweepSpec, out, backend, *, workers, scheduler, resume, overwrite, keep_trajectories, quiet,
         batch_size, chunk, flush_seconds) -> SweepResult:
    rd = ResultDir(out, s) if out is not None else None
    done = rd.prepare(resume, overwrite) if rd else set()
    n_todo = s.n_runs - len(done)
    todo = range(s.n_runs) if not done else [r for r in range(s.n_runs) if r not in done]
    per_worker = 8 if scheduler != "threads" else 16
    bs = batch_size or s.batch_size or default_batch_size(n_todo, workers, per_worker,
                                                          1000 if scheduler != "threads" else 256)
    tasks = batches(todo, bs)   # lazily: a long sweep builds no list of every task
    rows: list[dict] = []           # all rows (in memory when out is None)
    pending: list[dict] = []        # rows not yet in a chunk file
    state = {"ran": 0, "last_flush": time.monotonic()}
    bar = _progress(s.n_runs, len(done), quiet)

    def flush():
        if rd is not None and pending:
            rd.write_chunk(pending)
            pending.clear()
        state["last_flush"] = time.monotonic()

    def on_done(results):
        for row, traj in results:
            if rd is None:
                rows.append(row)
            else:
                pending.append(row)
                if traj is not None:
                    rd.write_trajectory(row["run"], traj, {k: row[k] for k in s.keys})
        state["ran"] += len(results)
        if len(pending) >= chunk or time.monotonic() - state["last_flush"] >= flush_seconds:
            flush()
        if bar is not None:
            bar.update(len(results))

    t0 = time.perf_counter()
    info: dict = {"batch_size": bs, "tasks": -(-n_todo // bs)}
    try:
        if backend is None:
            execute_threads(s, tasks, workers, keep_trajectories, on_done)
        else:
            info.update(backend.run(tasks, keep_trajectories, on_done))
    except KeyboardInterrupt:
        _close_after_failure(rd, flush, bar)
        n_done = len(done) + (rd.wrote if rd is not None else 0)
        if rd is not None and n_done:
            where = f"; the finished runs are in {out}: rerun with --resume to finish"
        else:
            where = f"; no run had finished, {out} is as it was" if rd is not None else ""
        raise SweepInterrupted(f"sweep interrupted after {n_done} of {s.n_runs} runs{where}", n_done,
                               s.n_runs) from None
    except BaseException:
        _close_after_failure(rd, flush, bar)
        raise
    flush()
    if bar is not None:
        bar.close()
    seconds = time.perf_counter() - t0
    if rd is not None:
        table = rd.finalize()
    else:
        rows.sort(key=lambda r: r["run"])
        table = rows_to_table(s, rows)
    if table.num_rows != s.n_runs:  # every run must be there exactly once (a lost task is a bug, say so)
        raise FlexjointError(f"sweep: {table.num_rows} rows for {s.n_runs} runs (runs lost by the scheduler)",
                             _lib.ERR_INTERNAL)
    return SweepResult(table=table, spec=s, out=Path(out) if out is not None else None, ran=state["ran"],
                       seconds=seconds, scheduler=scheduler, workers=workers, info=info)


def _close_after_failure(rd, flush, bar) -> None:
    """Keep what finished (a chunk of the pending rows), close the bar; a folder this call created and
    wrote no run to is removed again (the same command then runs as if nothing happened)."""
    try:
        flush()
    except Exception:  # noqa: BLE001 - e.g. the full disk that stopped the sweep: the pending rows are lost
        pass
    finally:
        if bar is not None:
            bar.close()
        if rd is not None:
            rd.discard()


def run_rows(spec: Mapping | str | Path | SweepSpec, *, workers: int | None = None) -> list[dict]:
    """The rows of a sweep (dicts as in the table, sorted by run), run on `workers` threads
    and kept in memory: no output directory, no progress bar, and no pyarrow needed (what
    `flexjoint reproduce` uses for its shipped studies, so that it runs without the sweep
    extra). Same rows, bit for bit, as ``sweep(spec).to_pylist()``."""
    s = parse_spec(spec)
    workers = default_workers() if workers is None else workers
    if not isinstance(workers, int) or workers < 1:
        raise ConfigError(f"--workers: expected an integer >= 1, got {workers!r}")
    runs = list(range(s.n_runs))
    tasks = list(batches(runs, default_batch_size(len(runs), workers, 16, 256)))
    rows: list[dict] = []
    execute_threads(s, tasks, workers, False, lambda results: rows.extend(row for row, _ in results))
    rows.sort(key=lambda r: r["run"])
    if len(rows) != s.n_runs:
        raise FlexjointError(f"sweep: {len(rows)} rows for {s.n_runs} runs (runs lost)", _lib.ERR_INTERNAL)
    return rows

