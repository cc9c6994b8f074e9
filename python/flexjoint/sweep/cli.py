"""``flexjoint sweep SPEC.toml --out DIR``: run a sweep from the command line.

Exit status: 0 done; 2 bad spec or option (one line naming the key); 4 the
sweep was interrupted (the finished runs are in DIR: rerun with --resume).
"""
from __future__ import annotations

import argparse
import signal
import sys
import threading

from .._lib import FlexjointError
from .core import SCHEDULERS, SweepInterrupted, default_workers, sweep
from .spec import shipped_specs


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2 (argparse's own status for usage errors)
        self.exit(2, f"flexjoint sweep: {message}\n")


def parser() -> argparse.ArgumentParser:
    p = _Parser(prog="flexjoint sweep",
                description="Run a grid and/or seeded Monte Carlo sweep of configuration keys; one row per run "
                            "in DIR/results.parquet. SPEC is a TOML file or the name of a shipped spec ("
                            + ", ".join(shipped_specs()) + ").")
    p.add_argument("spec", metavar="SPEC", help="sweep spec (TOML path or shipped name)")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    p.add_argument("--workers", type=int, default=None,
                   help=f"threads (or LocalCluster processes) [default: the cores, {default_workers()} here]")
    p.add_argument("--scheduler", choices=SCHEDULERS, default="threads",
                   help="threads (default), dask-local (a distributed.LocalCluster) or dask (--address)")
    p.add_argument("--address", help="tcp://HOST:PORT of a running Dask scheduler (--scheduler dask)")
    p.add_argument("--resume", action="store_true", help="skip the runs already in DIR (after an interrupt)")
    p.add_argument("--overwrite", action="store_true", help="replace a sweep already in DIR")
    p.add_argument("--keep-trajectories", action="store_true", help="also save each run's signals (DIR/trajectories/run-N.npz)")
    p.add_argument("--batch-size", type=int, default=None, help="runs per task [default: automatic]")
    p.add_argument("--quiet", action="store_true", help="no progress bar (it is off anyway when stderr is not a terminal)")
    return p


def _stop(signum, frame):
    raise KeyboardInterrupt


def main(argv=None) -> int:
    args = parser().parse_args(argv)
    previous = None
    if threading.current_thread() is threading.main_thread():
        previous = signal.signal(signal.SIGTERM, _stop)   # a scheduler's kill stops cleanly too: exit 4
    try:
        return _run(args)
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


def _run(args) -> int:
    try:
        res = sweep(args.spec, args.out, workers=args.workers, scheduler=args.scheduler, address=args.address,
                    resume=args.resume, overwrite=args.overwrite, keep_trajectories=args.keep_trajectories,
                    quiet=True if args.quiet else None, batch_size=args.batch_size)
    except SweepInterrupted as exc:
        print(f"flexjoint sweep: stopped: {exc}", file=sys.stderr)
        return 4
    except FlexjointError as exc:
        print(f"flexjoint sweep: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"flexjoint sweep: {exc.strerror or exc}: {exc.filename or args.out}", file=sys.stderr)
        return 2
    counts = ", ".join(f"{v} {k}" for k, v in sorted(res.status_counts().items()))
    rate = res.ran / res.seconds if res.seconds > 0 else float("nan")
    print(f"{res.n_runs} runs ({counts}); ran {res.ran} in {res.seconds:.2f} s ({rate:.0f} runs/s, "
          f"{res.scheduler}, {res.workers} workers); wrote {res.out / 'results.parquet'}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
