"""`sweep(spec, out=...)`: run every run of a spec and collect the table."""
from __future__ import annotations

import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping

from .. import _lib
from .._lib import FlexjointError
from ..config import ConfigError
from .results import ResultDir, rows_to_table
from .runner import batches, default_batch_size, execute_dask, execute_threads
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


def sweep(spec: Mapping | str | Path | SweepSpec, out: str | Path | None = None, *, workers: int | None = None,
          scheduler: str = "threads", address: str | None = None, resume: bool = False, overwrite: bool = False,
          keep_trajectories: bool = False, quiet: bool | None = None, batch_size: int | None = None,
          chunk_rows: int | None = None, flush_seconds: float = 2.0) -> SweepResult:
    """Run a sweep (a spec mapping, a TOML path, a shipped spec name or a
    SweepSpec). With `out`, rows go to out/ in Parquet chunks as runs finish and
    to out/results.parquet at the end; `resume` skips the runs already there.
    Without `out` the table stays in memory (no resume, no trajectories).

    scheduler: "threads" (default; `workers` threads, default the cores),
    "dask-local" (a distributed.LocalCluster of `workers` processes) or "dask"
    (the scheduler at `address`, tcp://HOST:PORT). The table is the same,
    bit for bit, whatever the scheduler and worker count.

    Raises ConfigError (SpecError) for a bad spec or option, naming the key;
    SweepInterrupted on Ctrl-C (finished runs are kept in `out`)."""
    s = parse_spec(spec)
    if scheduler not in SCHEDULERS:
        raise ConfigError(f"--scheduler: expected one of {', '.join(SCHEDULERS)}, got {scheduler!r}")
    if scheduler == "dask" and not address:
        raise ConfigError("--scheduler dask needs --address tcp://HOST:PORT (or use --scheduler dask-local)")
    if address and scheduler != "dask":
        raise ConfigError("--address applies to --scheduler dask only")
    workers = default_workers() if workers is None else workers
    if not isinstance(workers, int) or workers < 1:
        raise ConfigError(f"--workers: expected an integer >= 1, got {workers!r}")
    if out is None and (resume or keep_trajectories):
        raise ConfigError("--resume and --keep-trajectories need an output directory (--out)")
    for name, v in (("--batch-size", batch_size), ("--chunk-rows", chunk_rows)):
        if v is not None and (not isinstance(v, int) or v < 1):
            raise ConfigError(f"{name}: expected an integer >= 1, got {v!r}")

    rd = ResultDir(out, s) if out is not None else None
    done = rd.prepare(resume, overwrite) if rd else set()
    todo = [r for r in range(s.n_runs) if r not in done]
    per_worker = 8 if scheduler != "threads" else 16
    bs = batch_size or s.batch_size or default_batch_size(len(todo), workers, per_worker,
                                                          1000 if scheduler != "threads" else 256)
    tasks = list(batches(todo, bs))
    chunk = chunk_rows or s.chunk_rows or 2000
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
    info: dict = {"batch_size": bs, "tasks": len(tasks)}
    try:
        if scheduler == "threads":
            execute_threads(s, tasks, workers, keep_trajectories, on_done)
        else:
            info.update(execute_dask(s, tasks, keep_trajectories, on_done,
                                     address=address if scheduler == "dask" else None, workers=workers))
    except KeyboardInterrupt:
        flush()
        if bar is not None:
            bar.close()
        n_done = len(done) + state["ran"]
        where = f"; the finished runs are in {out}: rerun with --resume to finish" if rd else ""
        raise SweepInterrupted(f"sweep interrupted after {n_done} of {s.n_runs} runs{where}", n_done,
                               s.n_runs) from None
    except BaseException:
        flush()
        if bar is not None:
            bar.close()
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

