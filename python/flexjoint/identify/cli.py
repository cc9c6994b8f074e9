"""``flexjoint identify LOG --out plant.toml``: the joint's parameters from a logged experiment.

Exit status 0 (identified; a warning on stderr if the held-out residuals are not white), 2 (bad input: the
file, an option or data that cannot identify the joint, one line on stderr), 130 (interrupted)."""
from __future__ import annotations

import argparse
import os
import tempfile
from pathlib import Path

from ..cli import CliError, check_output_path, exit_status_help, plot_formats, write_outputs


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="flexjoint identify",
        description="Identify I, J, K, Mgl, the friction and their 95 % intervals from a log (CSV with header "
                    "t,u,q1[,q2] in s, N m, rad; .npz; .parquet) and write them as a configuration fragment "
                    "([plant] and [controller] parameter_ranges). Method: docs/identification.md.",
        epilog=exit_status_help(), formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("log", help="the log: .csv (header row), .npz or .parquet")
    p.add_argument("--out", help="write the identified plant as TOML (loadable by simulate --config)")
    p.add_argument("--plot", help="figure: measured vs simulated on the held-out part, residuals, intervals")
    p.add_argument("--sensors", choices=("link", "motor", "both"), help="which measured angle(s) to use "
                   "(default: what the log has)")
    p.add_argument("--columns", help="column names: ROLE=NAME,... with ROLE one of t, u, q1, q2 (e.g. q1=theta)")
    p.add_argument("--holdout", type=float, default=0.3, help="trailing fraction kept for validation (default 0.3)")
    p.add_argument("--bandwidth", type=float, help="filter bandwidth in Hz (default: from the torque's spectrum)")
    p.add_argument("--resample", action="store_true", help="resample an uneven time base (linear interpolation) "
                   "instead of refusing it")
    p.add_argument("--no-offsets", action="store_true", help="do not estimate the encoder offsets")
    p.add_argument("--method", choices=("auto", "equation-error", "output-error"), default="auto",
                   help="equation error on filtered signals, that fit refined by output error through the core's "
                        "plant, or auto (default: the refinement where it simulates the held-out data better)")
    return p


def _write_atomic(path: Path, text: str) -> None:
    fd, tmp = tempfile.mkstemp(dir=str(path.parent) or ".", prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def main(argv=None) -> int:
    from . import LogError, identify
    args = parser().parse_args(argv)
    out = check_output_path(args.out, "--out", {"toml"}) if args.out else None
    plot = check_output_path(args.plot, "--plot", plot_formats()) if args.plot else None
    if not Path(args.log).exists():
        raise CliError(f"log {args.log!r}: no such file")
    try:
        ident = identify(args.log, angles=args.sensors, columns=args.columns, holdout=args.holdout,
                         bandwidth=args.bandwidth, offsets=not args.no_offsets, resample=args.resample, method=args.method)
    except LogError as exc:
        raise CliError(str(exc)) from None
    wrote = write_outputs((("--out", out, lambda p: _write_atomic(p, ident.to_toml())),
                           ("--plot", plot, lambda p: ident.plot(p))))
    print(ident.summary())
    for path in wrote:
        print(f"wrote {path}")
    if ident.whiteness and not ident.white:
        import warnings
        warnings.warn("the held-out residuals are not white: the model misses an effect of this joint "
                      "(a second resonance, backlash, a torque lag?); the estimates may be biased")
    return 0
