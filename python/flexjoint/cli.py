"""Command line: ``flexjoint simulate`` (also ``python -m flexjoint simulate``)."""
from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from . import _lib
from .config import Config, ConfigError


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="flexjoint", description="flexible-joint robot control core")
    sub = p.add_subparsers(dest="command", required=True)
    sub.add_parser("reproduce", help="reproduce the paper: figures, claims report, stability map "
                                     "(see flexjoint reproduce --help)", add_help=False)
    sub.add_parser("check-gains", help="theorem conditions and linearized stability margin of a configuration "
                                       "(see flexjoint check-gains --help)", add_help=False)
    sub.add_parser("bench", help="time the core against the alternatives (see flexjoint bench --help)",
                   add_help=False)
    sub.add_parser("sweep", help="grid / Monte Carlo sweep of configuration keys (see flexjoint sweep --help)",
                   add_help=False)
    sub.add_parser("sweep-plot", help="pictures of a sweep directory (see flexjoint sweep-plot --help)",
                   add_help=False)
    s = sub.add_parser("simulate", help="run one configuration (paper defaults) and save/plot it",
                       description="Run one closed-loop configuration. Without --config the paper's "
                                   "scenario with the printed ADSC gains is used.")
    s.add_argument("--config", help="TOML file, or the name of a shipped configuration")
    s.add_argument("--set", dest="overrides", action="append", default=[], metavar="SECTION.KEY=VALUE",
                   help="override one key; the value is parsed as TOML (bare words are strings); repeatable")
    s.add_argument("--out", help="write the run as .npz")
    s.add_argument("--plot", help="write a figure of the run (.png)")
    s.add_argument("--print-config", action="store_true", help="print the resolved configuration (JSON)")
    return p


def _summary(run) -> str:
    n = int(run["n_valid"])
    t, e, u = run["t"][:n], (run["x"][:n, 0] - run["y_ref"][:n]), run["u"][:n]
    cfg = json.loads(run["config"])
    lines = [f"controller {cfg['controller']['kind']}: {n} samples, t = 0 .. {t[-1] if n else 0:.3f} s"]
    if np.isfinite(run["diverged_at"]):
        lines.append(f"STOPPED at t = {run['diverged_at']:.4f} s: {run['stop_message']}")
    if n:
        lines.append(f"max |q1 - y_ref| = {np.abs(e).max():.4g} rad, final = {e[-1]:.3e} rad")
        lines.append(f"max |u| = {np.abs(u).max():.4g} N m")
        if cfg["controller"]["kind"] == "adsc":
            lines.append("theta_hat(end) = [" + ", ".join(f"{v:.4g}" for v in run["theta_hat"][n - 1]) + "]")
    return "\n".join(lines)


def cmd_simulate(args) -> int:
    from .api import simulate
    cfg = Config.load(args.config, args.overrides)
    if args.print_config:
        print(json.dumps(cfg.data, indent=2))
    run = simulate(cfg)
    print(_summary(run))
    if args.out:
        run.save(args.out)
        print(f"wrote {args.out}")
    if args.plot:
        from .plots import plot_run
        plot_run(run, args.plot)
        print(f"wrote {args.plot}")
    return 0


SUBCOMMANDS = {"reproduce": "flexjoint.reproduce", "bench": "flexjoint.bench", "check-gains": "flexjoint.theorem"}
SUBCOMMANDS.update({"sweep": "flexjoint.sweep.cli", "sweep-plot": "flexjoint.sweep.plots"})


def _guarded(fn, *args) -> int:
    """Run a command; configuration and library errors become exit status 2 with the message."""
    try:
        return fn(*args)
    except ConfigError as exc:
        print(f"flexjoint: configuration error: {exc}", file=sys.stderr)
        return 2
    except _lib.FlexjointError as exc:
        print(f"flexjoint: error ({exc.status_name}): {exc}", file=sys.stderr)
        return 2


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] in SUBCOMMANDS:
        import importlib
        return _guarded(lambda rest: importlib.import_module(SUBCOMMANDS[argv[0]]).main(rest), argv[1:])
    args = _parser().parse_args(argv)
    return _guarded(cmd_simulate, args)
