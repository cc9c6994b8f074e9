"""Command line: ``flexjoint simulate`` (also ``python -m flexjoint simulate``).

Every subcommand runs inside one guard (`_guarded`): a failure is one line on
stderr naming the key or file, with a documented exit status (EXIT_STATUSES),
never a traceback; a closed stdout (``| head -1``) is handled quietly.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import warnings
from pathlib import Path

import numpy as np

from . import _interrupt, _lib
from ._io import check_output_file
from .config import Config, ConfigError, shipped_names

EXIT_OK, EXIT_INTERNAL, EXIT_BAD_INPUT, EXIT_UNSTABLE, EXIT_STOPPED, EXIT_INTERRUPTED = 0, 1, 2, 3, 4, 130
EXIT_STATUSES = (
    (EXIT_OK, "success"),
    (EXIT_INTERNAL, "internal error (a bug: please report it; FLEXJOINT_DEBUG=1 shows the traceback)"),
    (EXIT_BAD_INPUT, "bad input: configuration, option, file or output path (one line on stderr names it)"),
    (EXIT_UNSTABLE, "check-gains: the linearized closed loop is unstable; design: a target of the check is unmet"),
    (EXIT_STOPPED, "simulate: the run stopped (divergence or controller fault); --allow-stop makes it 0"),
    (EXIT_INTERRUPTED, "interrupted (Ctrl-C, SIGINT; SIGTERM: 143); a sweep keeps its finished runs for --resume"),
)


def exit_status_help() -> str:
    return "exit status:\n" + "\n".join(f"  {code:<4d} {what}" for code, what in EXIT_STATUSES)


class CliError(Exception):
    """A bad command-line input found before anything runs (exit 2)."""


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="flexjoint", description="flexible-joint robot control core",
                                epilog=exit_status_help(), formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--version", action="version", version=f"flexjoint {_lib.version()} (C ABI {_lib.ABI_VERSION}, "
                                                          f"library {_lib.lib._name})")
    sub = p.add_subparsers(dest="command", required=True)
    sub.add_parser("reproduce", help="reproduce the paper: figures, claims report, stability map "
                                     "(see flexjoint reproduce --help)", add_help=False)
    sub.add_parser("check-gains", help="theorem conditions and linearized stability margin of a configuration "
                                       "(see flexjoint check-gains --help)", add_help=False)
    sub.add_parser("design", help="a complete, checked configuration for a joint from its I, J, K, Mgl "
                                  "(see flexjoint design --help)", add_help=False)
    sub.add_parser("bench", help="time the core against the alternatives (see flexjoint bench --help)",
                   add_help=False)
    sub.add_parser("export-fmu", help="write an FMI 2.0 Co-Simulation FMU (see flexjoint export-fmu --help)",
                   add_help=False)
    sub.add_parser("export-c", help="a C header with a controller's computed data for firmware "
                                 "(see flexjoint export-c --help)", add_help=False)
    sub.add_parser("sweep", help="grid / Monte Carlo sweep of configuration keys (see flexjoint sweep --help)",
                   add_help=False)
    sub.add_parser("sweep-plot", help="pictures of a sweep directory (see flexjoint sweep-plot --help)",
                   add_help=False)
    sub.add_parser("identify", help="the joint's parameters, friction and intervals from a log "
                                    "(see flexjoint identify --help)", add_help=False)
    sub.add_parser("excite", help="a safe identification experiment for a joint known to +-50 %% "
                                  "(see flexjoint excite --help)", add_help=False)
    sub.add_parser("evaluate", help="issue 21's table: plant family x controllers x scenarios, ok / MISS per target "
                                    "(see flexjoint evaluate --help)", add_help=False)
    sub.add_parser("keys", help="the configuration keys: type, default, unit, range, meaning "
                                "(see flexjoint keys --help)", add_help=False)
    s = sub.add_parser("simulate", help="run one configuration (paper defaults) and save/plot it",
                       description="Run one closed-loop configuration. Without --config the paper's "
                                   "scenario with the printed ADSC gains is used (it diverges at t = 0.7 s: "
                                   "try --config recommended).",
                       epilog=f"shipped configurations (--config NAME): {', '.join(shipped_names())}\n\n"
                              + exit_status_help(),
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    s.add_argument("--config", help="TOML file, or the name of a shipped configuration: "
                                    + ", ".join(shipped_names()))
    s.add_argument("--set", dest="overrides", action="append", default=[], metavar="SECTION.KEY=VALUE",
                   help="override one key; the value is parsed as TOML (bare words are strings); repeatable")
    s.add_argument("--reference-file", metavar="FILE",
                   help="reference.kind = samples: y_d(t) from a CSV (header row) or .npz with columns t [s] and "
                        "y_d [rad], interpolated by a quintic spline (flexjoint.ReferenceSamples.from_file); it must "
                        "end at rest if simulation.duration goes past its last time")
    s.add_argument("--reference-columns", metavar="T,Y", default="t,y_d",
                   help="the two column names of --reference-file (default t,y_d)")
    s.add_argument("--out", help="write the run as .npz (atomically: a temporary file, then a rename)")
    s.add_argument("--plot", help="write a figure of the run (.png, .pdf, .svg, ...: any matplotlib format)")
    s.add_argument("--print-config", action="store_true", help="print the resolved configuration (JSON)")
    s.add_argument("--allow-stop", action="store_true",
                   help="exit 0 even if the run stops (divergence, controller fault); default exit 4")
    return p


def check_output_path(path: str, what: str, suffixes=None) -> Path:
    """Fail before the run if `path` cannot be written: its directory must
    exist and be writable, it must not be a directory, and its suffix must be
    one of `suffixes` (if given)."""
    p = Path(path)
    if p.is_dir():
        raise CliError(f"{what} {path!r} is a directory")
    check_output_file(p, what, CliError)   # /dev/full, a FIFO: not a file a rename can replace
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.is_dir():
        raise CliError(f"{what} {path!r}: directory {str(parent)!r} does not exist")
    if not os.access(parent, os.W_OK):
        raise CliError(f"{what} {path!r}: directory {str(parent)!r} is not writable")
    if suffixes is not None and p.suffix.lower().lstrip(".") not in suffixes:
        raise CliError(f"{what} {path!r}: unsupported format {p.suffix or '(none)'!r} "
                       f"(supported: {', '.join(sorted(suffixes))})")
    return p


def write_outputs(outputs) -> list:
    """Write each (option, path, write) whose path is not None; an OSError is a CliError naming the option
    and the path. Returns the paths written (excite, identify)."""
    wrote = []
    for option, path, write in outputs:
        if path is not None:
            try:
                write(path)
            except OSError as exc:
                raise CliError(f"{option} {str(path)!r}: cannot write it ({exc.strerror or exc})") from None
            wrote.append(path)
    return wrote


def plot_formats() -> set[str]:
    from matplotlib.figure import Figure
    return set(Figure().canvas.get_supported_filetypes())


def _summary(run) -> str:
    n = int(run["n_valid"])
    t, e, u = run["t"][:n], (run["x"][:n, 0] - run["y_ref"][:n]), run["u"][:n]
    cfg = json.loads(run["config"])
    lines = [f"controller {cfg['controller']['kind']}: {n} samples, t = 0 .. {t[-1] if n else 0:.3f} s"]
    if np.isfinite(run["diverged_at"]):
        why = run["stop_message"]
        if why.startswith("run stopped at t = "):
            why = why.split(": ", 1)[-1]
        lines.append(f"STOPPED at t = {float(run['diverged_at']):.6g} s: {why}")
    if n:
        lines.append(f"max |q1 - y_ref| = {np.abs(e).max():.4g} rad, final = {e[-1]:.3e} rad")
        lines.append(f"max |u| = {np.abs(u).max():.4g} N m")
        if cfg["controller"]["kind"] == "adsc":
            lines.append("theta_hat(end) = [" + ", ".join(f"{v:.4g}" for v in run["theta_hat"][n - 1]) + "]")
    return "\n".join(lines)


def cmd_simulate(args) -> int:
    from .api import simulate
    from .config import check_output_size
    cfg = Config.load(args.config, args.overrides)
    # Everything that can be checked is checked before the run.
    if args.out:
        check_output_path(args.out, "--out")
        if not args.out.endswith(".npz"):  # Run.save adds the suffix
            check_output_path(args.out + ".npz", "--out")
    if args.plot:
        check_output_path(args.plot, "--plot", plot_formats())
    check_output_size(cfg.data, cfg.n_samples)
    samples = None
    if args.reference_file is not None:
        from .trajectory import ReferenceSamples
        names = [c.strip() for c in args.reference_columns.split(",")]
        if len(names) != 2 or not all(names):
            raise CliError(f"--reference-columns {args.reference_columns!r}: expected two names T,Y (e.g. t,y_d)")
        samples = ReferenceSamples.from_file(args.reference_file, t=names[0], y=names[1])
        samples.check_end(cfg.data["simulation"]["duration"])
    elif args.reference_columns != "t,y_d":
        raise CliError("--reference-columns needs --reference-file")
    if args.print_config:
        print(json.dumps(cfg.data, indent=2))
    run = simulate(cfg, reference_samples=samples)
    # Files first: a closed stdout or an interrupt during the printing cannot lose them.
    wrote = []
    for option, path, write in (("--out", args.out, lambda p: run.save(p)),
                                ("--plot", args.plot, lambda p: (_plot(run, p), p)[1])):
        if path:
            try:
                wrote.append(write(path))
            except OSError as exc:   # a full disk: the file is not there (written atomically), say which
                raise CliError(f"{option} {path!r}: cannot write it ({exc.strerror or exc})") from None
    print(_summary(run))
    for path in wrote:
        print(f"wrote {path}")
    if run.diverged and not args.allow_stop:
        return EXIT_STOPPED
    return EXIT_OK


def _plot(run, path) -> None:
    from .report.plots import plot_run
    plot_run(run, path)


SUBCOMMANDS = {"reproduce": "flexjoint.report.reproduce", "bench": "flexjoint._bench", "check-gains": "flexjoint.report.theorem",
               "export-fmu": "flexjoint.integrations.fmi", "export-c": "flexjoint.integrations.export_c",
               "sweep": "flexjoint.sweep.cli",
               "sweep-plot": "flexjoint.sweep.plots", "keys": "flexjoint.keys",
               "design": "flexjoint.designer.cli", "identify": "flexjoint.identify.cli",
               "excite": "flexjoint.identify.excite", "evaluate": "flexjoint.report.evaluate"}


class _QuietStdout:
    """sys.stdout that turns a closed pipe (``| head -1``) into silence: the
    command goes on (its files are written) and exits with its own status."""

    def __init__(self, stream):
        self._stream = stream
        self.broken = False

    def _closed(self):
        self.broken = True
        try:  # later writes and the interpreter's final flush go nowhere
            fd = os.open(os.devnull, os.O_WRONLY)
            os.dup2(fd, self._stream.fileno())
            os.close(fd)
        except (OSError, ValueError, AttributeError):
            pass

    def write(self, text):
        if not self.broken:
            try:
                return self._stream.write(text)
            except BrokenPipeError:
                self._closed()
        return len(text)

    def flush(self):
        if not self.broken:
            try:
                self._stream.flush()
            except BrokenPipeError:
                self._closed()

    def __getattr__(self, name):
        return getattr(self._stream, name)


def _one_line(text) -> str:
    return " ".join(str(text).split())


def _usage_error(parser: argparse.ArgumentParser, message: str):
    """argparse's error() in one line (the usage is one --help away)."""
    print(f"{parser.prog}: {_one_line(message)} (see {parser.prog} --help)", file=sys.stderr)
    raise SystemExit(EXIT_BAD_INPUT)


def _guarded(fn, *args) -> int:
    """Run a command: every failure becomes one line on stderr and an exit
    status of EXIT_STATUSES, never a traceback."""
    stdout = sys.stdout
    sys.stdout = _QuietStdout(stdout)
    show = warnings.showwarning
    warnings.showwarning = lambda message, category, *rest, **kw: print(
        f"flexjoint: warning: {_one_line(message)}", file=sys.stderr)
    usage_error = argparse.ArgumentParser.error
    argparse.ArgumentParser.error = _usage_error  # every subcommand's parser: one line, exit 2
    try:
        status = fn(*args)
        sys.stdout.flush()
        return status
    except SystemExit:
        raise
    except BaseException as exc:  # noqa: BLE001 - every failure becomes one line and a documented status
        if isinstance(exc, KeyboardInterrupt) or _interrupt.interrupted():
            # also an error that a library raised because of the interrupt (e.g. an ImportError of NumPy's)
            print(_interrupt.message(), file=sys.stderr)
            return _interrupt.status()
        return _failure(exc)
    finally:
        sys.stdout = stdout
        warnings.showwarning = show
        argparse.ArgumentParser.error = usage_error


def _failure(exc: BaseException) -> int:
    """The one line and exit status of a failure of a command."""
    try:
        raise exc
    except ConfigError as exc:
        print(f"flexjoint: configuration error: {_one_line(exc)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except _lib.FlexjointError as exc:
        print(f"flexjoint: error ({exc.status_name}): {_one_line(exc)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except CliError as exc:
        print(f"flexjoint: {_one_line(exc)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except MemoryError:
        print("flexjoint: out of memory: shorten simulation.duration or raise simulation.log_every",
              file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as exc:
        where = f" {exc.filename!r}" if getattr(exc, "filename", None) else ""
        print(f"flexjoint: cannot access{where}: {_one_line(exc.strerror or exc)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except Exception as exc:  # noqa: BLE001 - the last line of defence: never a traceback
        if os.environ.get("FLEXJOINT_DEBUG"):
            raise
        print(f"flexjoint: internal error ({type(exc).__name__}: {_one_line(exc)}); please report it "
              "(FLEXJOINT_DEBUG=1 shows the traceback)", file=sys.stderr)
        return EXIT_INTERNAL


def main(argv=None) -> int:
    """Run one command; its exit status. On the command line (flexjoint/_interrupt.py) an interrupt at
    any moment is exit 130 and one line on stderr, also one that a library swallowed."""
    try:
        argv = list(sys.argv[1:] if argv is None else argv)
        if argv and argv[0] in SUBCOMMANDS:
            import importlib
            status = _guarded(lambda rest: importlib.import_module(SUBCOMMANDS[argv[0]]).main(rest), argv[1:])
        else:
            status = _guarded(lambda: cmd_simulate(_parser().parse_args(argv)))
    except KeyboardInterrupt:   # between two statements of the guard itself
        print(_interrupt.message(), file=sys.stderr)
        status = _interrupt.status()
    return _interrupt.finish(status)
