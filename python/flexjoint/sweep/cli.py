"""``flexjoint sweep SPEC.toml --out DIR``: run a sweep from the command line.

Exit status: 0 done; 2 bad spec or option (one line naming the key), checked
before DIR is created; 130 the sweep was interrupted (Ctrl-C; SIGTERM: 143):
the finished runs are in DIR, rerun with --resume (flexjoint/_interrupt.py has
the policy every command shares).
"""
from __future__ import annotations

import argparse
import sys

from .. import _interrupt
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
    p.add_argument("--max-memory-bytes", type=int, default=None, metavar="BYTES",
                   help="the sweep-level memory budget, checked before anything runs "
                        "[default: the spec's options.max_memory_bytes, else 2 GiB]")
    p.add_argument("--quiet", action="store_true", help="no progress bar (it is off anyway when stderr is not a terminal)")
    return p


def main(argv=None) -> int:
    # SIGINT and SIGTERM (a scheduler's kill) stop cleanly through the command line's one signal policy
    # (flexjoint/_interrupt.py): the finished runs are kept, exit 130 / 143
    return _run(parser().parse_args(argv))


def _run(args) -> int:
    try:
        res = sweep(args.spec, args.out, workers=args.workers, scheduler=args.scheduler, address=args.address,
                    resume=args.resume, overwrite=args.overwrite, keep_trajectories=args.keep_trajectories,
                    quiet=True if args.quiet else None, batch_size=args.batch_size,
                    max_memory_bytes=args.max_memory_bytes)
    except SweepInterrupted as exc:
        print(f"flexjoint sweep: {exc}", file=sys.stderr)
        return _interrupt.status()
    except MemoryError:
        print("flexjoint sweep: out of memory: this machine has less free memory than the sweep's budget "
              "(options.max_memory_bytes, --max-memory-bytes) allows; lower it, or use fewer --workers",
              file=sys.stderr)
        return 2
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
