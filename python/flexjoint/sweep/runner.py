"""Running the runs of a sweep: one run (`run_one`), a task of many runs
(`run_task`, what a thread or a Dask worker executes) and the backends.

A run is one ``fj_sim_create`` + ``fj_sim_run`` batch call into output buffers
that each thread allocates once and reuses (only the signals the metrics need,
all of them with ``keep_trajectories``); ctypes releases the GIL for the call,
so threads run the C core in parallel.
"""
from __future__ import annotations

import itertools
import json
import math
import os
import threading
import time
from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor, wait
from typing import Callable, Iterable, Iterator

import numpy as np

from .. import _lib
from ..api import RUN_FIELDS, _INT_FIELDS, install_reference_samples
from ..config import ConfigError, check_output_size, sample_count, to_c_struct
from .metrics import RunView, evaluate, needed_signals
from .spec import SweepSpec

_WIDTH = {"x": 4, "z_hat": 4, "z_hat_true_params": 4, "theta_hat": 4}
STATUS_TEXT = {_lib.OK: "ok", _lib.DIVERGED: "diverged", _lib.CONTROLLER_FAULT: "controller_fault"}
STATUS_TEXT.update({getattr(_lib, "MEASUREMENT_REJECTED", 3): "measurement_rejected"})


def _quiet_resource_tracker() -> None:
    """On the command line an interrupt ends the process through os._exit (flexjoint/_interrupt.py); the
    semaphores of the LocalCluster's processes are then unlinked by multiprocessing's resource tracker,
    which says so on stderr ("There appear to be 12 leaked semaphore objects", a UserWarning of its own
    process, found by test_interrupts after "flexjoint: interrupted"). The clean-up is the tracker's job;
    its message is silenced for the tracker this process starts (it inherits the environment). Imported
    as a library, flexjoint leaves the environment alone."""
    from .. import _interrupt
    if not _interrupt.command_line():
        return
    rule = "ignore:resource_tracker:UserWarning"
    current = os.environ.get("PYTHONWARNINGS", "")
    if rule not in current.split(","):
        os.environ["PYTHONWARNINGS"] = f"{current},{rule}" if current else rule


class _Buffers:
    """Output arrays for runs of up to n samples (reused run after run)."""

    def __init__(self, fields: Iterable[str], n: int):
        self.n = n
        self.arrays = {}
        self.struct = _lib.RunBuffers()
        for name in fields:
            shape = (n, _WIDTH[name]) if name in _WIDTH else (n,)
            a = np.zeros(shape, dtype=np.int32 if name in _INT_FIELDS else np.float64)  # zeros: prefaulted
            self.arrays[name] = a
            setattr(self.struct, name, _lib.array_ptr(a, _lib.c_int32 if name in _INT_FIELDS else _lib.c_double))
            setattr(self.struct, name + "_len", a.size)


_local = threading.local()


def _buffers(fields: tuple[str, ...], n: int) -> _Buffers:
    cache = getattr(_local, "buffers", None)
    if cache is None:
        cache = _local.buffers = {}
    b = cache.get(fields)
    if b is None or b.n < n:
        b = cache[fields] = _Buffers(fields, n)
    return b


def signals_for(spec: SweepSpec, keep_trajectories: bool) -> tuple[str, ...]:
    if keep_trajectories:
        return RUN_FIELDS
    need = {"t", "x", "u", "y_ref"} | needed_signals(spec.metrics)
    return tuple(f for f in RUN_FIELDS if f in need)


def prepare(spec: SweepSpec, run: int):
    """The Python half of a run: (row with the swept values, resolved configuration, C struct or the
    error message, seconds spent)."""
    t0 = time.perf_counter()
    values = spec.values(run)
    row = {"run": run, **values}
    try:
        data = spec.resolved(values)
        check_output_size(data, sample_count(data))   # simulation.max_output_bytes, before any allocation
        c = to_c_struct(data)
    except ConfigError as exc:
        return row, None, str(exc), time.perf_counter() - t0
    return row, data, c, time.perf_counter() - t0


def execute(spec: SweepSpec, prepared, keep_trajectories: bool = False) -> tuple[dict, dict | None]:
    """The C half of a run (handle, batch call into this thread's buffers) and its metrics."""
    row, data, c, spent = prepared
    t0 = time.perf_counter() - spent
    if data is None:
        return _failed(spec, row, "config_error", c, t0), None
    n = int(round(data["simulation"]["duration"] / data["simulation"]["dt"])) + 1   # = Config.n_samples
    if data["simulation"]["log_every"] > 1:
        return _execute_strided(spec, row, data, n, keep_trajectories, t0)
    buf = _buffers(signals_for(spec, keep_trajectories), n)
    status, handle, message = _lib.create(_lib.fj_sim_create, c.buffer, _lib.SimHandle)
    if status != _lib.OK:
        return _failed(spec, row, "config_error", message, t0), None
    if spec.reference_samples is not None:   # [reference_samples]: installed as Simulation does
        status = install_reference_samples(handle, spec.reference_samples)
        if status != _lib.OK:
            message = (_lib.fj_sim_last_error(handle) or b"").decode() or _lib.status_string(status)
            _lib.fj_sim_destroy(handle)
            return _failed(spec, row, "config_error", message, t0), None
    try:
        status, n_valid = _lib.call_out(_lib.fj_sim_run, handle, n, *_lib.struct_args(buf.struct), ctype=_lib.c_size_t)
        _, stop = _lib.call_out(_lib.fj_sim_stopped_at, handle)
        message = (_lib.fj_sim_last_error(handle) or b"").decode() if status != _lib.OK else ""
    finally:
        _lib.fj_sim_destroy(handle)
    if status < 0:
        return _failed(spec, row, "error", message or _lib.status_string(status), t0), None
    nv = int(n_valid)
    a = buf.arrays
    stopped = status != _lib.OK
    view = None
    if not stopped:
        view = RunView(t=a["t"][:nv], e=a["x"][:nv, 0] - a["y_ref"][:nv], u=a["u"][:nv],
                       flags=a["flags"][:nv] if "flags" in a else None,
                       theta_hat=a["theta_hat"][:nv] if "theta_hat" in a else None, config=data)
    row.update(evaluate(spec.metrics, view))
    row["status"] = STATUS_TEXT.get(status, str(status))
    row["diverged_at"] = float(stop) if stopped else math.nan
    row["message"] = message
    traj = None
    if keep_trajectories:
        traj = {k: v[:n].copy() for k, v in a.items()}
        traj.update(n_valid=nv, diverged_at=row["diverged_at"], config=json.dumps(data, sort_keys=True))
    row["wall_time"] = time.perf_counter() - t0
    return row, traj


def _execute_strided(spec: SweepSpec, row: dict, data: dict, n: int, keep: bool, t0: float):
    """A run with simulation.log_every = L > 1: as flexjoint.simulate runs it (Simulation.run steps it in
    chunks and keeps samples 0, L, 2L, ...), so memory is the kept rows, not every sample, and the metrics
    are those of simulate's output."""
    from ..api import Simulation
    from ..config import Config
    try:
        sim = Simulation(Config(data), reference_samples=spec.reference_samples)
    except ConfigError as exc:
        return _failed(spec, row, "config_error", str(exc), t0), None
    with sim:
        run = sim.run(n)
    nv = int(run["n_valid"])
    stopped = not math.isnan(run["diverged_at"])
    view = None if stopped else RunView(t=run["t"][:nv], e=run["x"][:nv, 0] - run["y_ref"][:nv], u=run["u"][:nv],
                                        flags=run["flags"][:nv], theta_hat=run["theta_hat"][:nv], config=data)
    row.update(evaluate(spec.metrics, view))
    if not stopped:
        status = _lib.OK
    elif nv < len(run["status"]):   # the kept rows from the stop on hold its status
        status = int(run["status"][nv])
    else:   # the stop came after the last kept sample: the C message says which stop it was
        status = _lib.CONTROLLER_FAULT if "controller" in run["stop_message"] else _lib.DIVERGED
    row["status"] = STATUS_TEXT.get(status, str(status))
    row["diverged_at"] = float(run["diverged_at"]) if stopped else math.nan
    row["message"] = run["stop_message"]
    traj = None
    if keep:
        traj = {k: np.asarray(run[k]) for k in RUN_FIELDS}
        traj.update(n_valid=nv, diverged_at=row["diverged_at"], config=json.dumps(data, sort_keys=True))
    row["wall_time"] = time.perf_counter() - t0
    return row, traj


def run_one(spec: SweepSpec, run: int, keep_trajectories: bool = False) -> tuple[dict, dict | None]:
    """One run: (row, trajectory arrays or None). Never raises for a bad
    combination of values: the row's status is then "config_error" and its
    message says why."""
    return execute(spec, prepare(spec, run), keep_trajectories)


def _failed(spec: SweepSpec, row: dict, status: str, message: str, t0: float) -> dict:
    row.update(evaluate(spec.metrics, None))
    row.update(status=status, diverged_at=math.nan, message=message, wall_time=time.perf_counter() - t0)
    return row


def run_task(spec: SweepSpec, runs: list[int], keep_trajectories: bool = False) -> list[tuple[dict, dict | None]]:
    """A task: several runs, in order (what a worker executes). The Python set-up of every run of the
    task is done first, in one tight loop (its code and data stay in cache, instead of being evicted
    by each 20001-sample run in between), then the runs."""
    prepared = [prepare(spec, r) for r in runs]
    return [execute(spec, p, keep_trajectories) for p in prepared]


def batches(runs: list[int], size: int) -> Iterator[list[int]]:
    for i in range(0, len(runs), size):
        yield runs[i:i + size]


def default_batch_size(n_todo: int, workers: int, per_worker_tasks: int = 16, cap: int = 256) -> int:
    """Enough tasks to balance the load (per_worker_tasks per worker), few
    enough that scheduling is cheap next to running."""
    return max(1, min(cap, math.ceil(n_todo / max(1, workers * per_worker_tasks))))


Results = Callable[[list[tuple[dict, dict | None]]], None]


def execute_threads(spec: SweepSpec, tasks: list[list[int]], workers: int, keep: bool, on_done: Results) -> None:
    """Tasks on a thread pool, at most 4 per worker in flight; on_done gets each
    task's results in the calling thread as it finishes."""
    if workers == 1:
        for task in tasks:
            on_done(run_task(spec, task, keep))
        return
    it = iter(tasks)
    with ThreadPoolExecutor(max_workers=workers, thread_name_prefix="flexjoint-sweep") as pool:
        pending = set()
        try:
            for task in it:
                pending.add(pool.submit(run_task, spec, task, keep))
                if len(pending) >= 4 * workers:
                    break
            while pending:
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                for f in done:
                    on_done(f.result())
                for task in it:
                    pending.add(pool.submit(run_task, spec, task, keep))
                    if len(pending) >= 4 * workers:
                        break
        except BaseException:
            for f in pending:
                f.cancel()
            raise


def _warm_up(spec: SweepSpec) -> None:
    """Run on each Dask worker once: the imports and the library load a first run would pay."""
    from . import metrics as _m  # noqa: F401
    if any(m.metric == "u_hf_rms" for m in spec.metrics):
        import scipy.signal  # noqa: F401
    _lib.version()


class DaskBackend:
    """A Dask distributed cluster for a sweep: `address` (tcp://HOST:PORT) of a running scheduler, or
    None for a LocalCluster of `workers` processes (one thread each). Opened (connected, started)
    before the output folder is created, so an unreachable scheduler leaves nothing behind."""

    def __init__(self, spec: SweepSpec, address: str | None, workers: int):
        try:
            from distributed import Client, LocalCluster
        except ImportError:
            raise ConfigError("--scheduler dask needs the distributed package: pip install 'flexjoint[dask]'") from None
        self.spec = spec
        self.cluster = None
        self.t_start = time.perf_counter()
        if address is None:
            import dask
            # tasks go to the workers as soon as they are submitted (queued there), not one at a time as
            # workers free up: no scheduler round trip between two tasks of a worker
            # and no statistical profiler (a thread that takes the GIL every 10 ms to walk the compute thread's stack)
            with dask.config.set({"distributed.scheduler.worker-saturation": math.inf,
                                  "distributed.worker.profile.enabled": False,
                                  "distributed.admin.system-monitor.gil.enabled": False}):
                # the workers load the very library this process loaded (whichever flexjoint package their
                # inherited sys.path finds first)
                lib_path = os.environ.get("FLEXJOINT_LIBRARY") or getattr(_lib.lib, "_name", None)
                _quiet_resource_tracker()
                self.cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                            dashboard_address=None, silence_logs=40,
                                            env={"FLEXJOINT_LIBRARY": lib_path} if lib_path else {})
            try:
                self.client = Client(self.cluster)
            except BaseException:
                self.cluster.close()
                raise
        else:
            try:
                self.client = Client(address, timeout=10)
            except (OSError, TimeoutError, ValueError) as exc:
                raise ConfigError(f"--address {address}: cannot reach a Dask scheduler "
                                  f"({' '.join(str(exc).split())})") from None

    def close(self) -> None:
        try:
            self.client.close()
        finally:
            if self.cluster is not None:
                self.cluster.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def run(self, tasks: Iterable[list[int]], keep: bool, on_done: Results) -> dict:
        """Run the tasks; facts about the cluster used."""
        from distributed import as_completed
        client, spec = self.client, self.spec
        info = {"scheduler": client.scheduler.address, "workers": len(client.scheduler_info()["workers"])}
        spec_f = client.scatter(spec, broadcast=True)
        client.run(_warm_up, spec)   # imports and buffers on every worker, before the clock of the first task
        info["startup_seconds"] = time.perf_counter() - self.t_start   # cluster start / connect + scatter + warm-up
        window = 8 * max(1, info["workers"])
        it = iter(tasks)
        futures = [client.submit(run_task, spec_f, t, keep, pure=False) for t in itertools.islice(it, window)]
        ac = as_completed(futures)
        try:
            for f in ac:
                on_done(f.result())
                f.release()
                nxt = next(it, None)
                if nxt is not None:
                    ac.add(client.submit(run_task, spec_f, nxt, keep, pure=False))
        except BaseException:
            client.cancel(list(ac.futures) if hasattr(ac, "futures") else [])
            raise
        return info


def execute_dask(spec: SweepSpec, tasks: list[list[int]], keep: bool, on_done: Results, *, address: str | None,
                 workers: int, log=None) -> dict:
    """Tasks on a Dask distributed cluster (see DaskBackend); facts about the cluster used."""
    with DaskBackend(spec, address, workers) as backend:
        return backend.run(tasks, keep, on_done)
