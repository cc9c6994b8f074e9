"""`flexjoint design --I .. --J .. --K .. --Mgl .. --out my_joint.toml`: a complete, checked configuration
for a joint (docs/design.md). Always checks; exit 0 when every target is met, 3 with one line per unmet
target (stderr), 2 for bad input (one line)."""
from __future__ import annotations

import argparse
import math
import sys
import time

EXIT_UNMET = 3


def _parser() -> argparse.ArgumentParser:
    from ..cli import exit_status_help
    p = argparse.ArgumentParser(
        prog="flexjoint design",
        description="Design a controller for a joint from its I, J, K, Mgl (plus uncertainty, sensor, torque "
                    "limit, dt, friction), check it over the uncertainty box (16 corners + random points, the "
                    "friction given, an idle start of 3 s, a 1 rad move) and write the configuration. Exit 3 "
                    "(the file is still written) when the check finds a target unmet, one line per target; the "
                    "rules are in docs/design.md.",
        epilog=exit_status_help(),
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--plant", help="a TOML file whose [plant] section gives I, J, K, Mgl (and the sensor, and "
                                   "the friction keys); the options below override it. Its [controller] "
                                   "parameter_ranges (what flexjoint identify writes: the 95 %% intervals), when "
                                   "present, is the box instead of +-uncertainty")
    for k, what in (("I", "link inertia [kg m^2]"), ("J", "motor inertia [kg m^2]"),
                    ("K", "joint stiffness [N m/rad]"), ("Mgl", "gravity torque [N m]")):
        p.add_argument(f"--{k}", dest=k, type=float, help=what)
    p.add_argument("--uncertainty", type=float, default=None,
                   help="relative half-width of controller.parameter_ranges (default 0.3; given explicitly, it "
                        "overrides the --plant file's parameter_ranges)")
    p.add_argument("--encoder-counts-per-rev", type=int, default=None, help="default 65536")
    p.add_argument("--measurement-noise-std", type=float, default=None, help="rad; default 1e-4")
    p.add_argument("--torque-limit", type=float, default=20.0, help="N m; default 20")
    p.add_argument("--dt", type=float, default=0.001, help="sample period [s]; default 0.001")
    p.add_argument("--kind", default="auto", choices=("auto", "aof", "dob"), help="default auto (docs/design.md)")
    p.add_argument("--friction-motor-viscous", type=float, help="N m s/rad")
    p.add_argument("--friction-motor-coulomb", type=float, help="N m")
    p.add_argument("--friction-link-viscous", type=float, help="N m s/rad")
    p.add_argument("--transmission-damping", type=float, help="N m s/rad")
    p.add_argument("--random-points", type=int, default=8, help="random points of the box in the check (default 8)")
    p.add_argument("--out", required=True, help="the configuration to write (.toml)")
    return p


def plant_from_options(args) -> tuple[dict, dict, int, float]:
    """(plant {I, J, K, Mgl, ...}, friction keys, encoder counts, noise std) from --plant FILE and the
    --I/--J/--K/--Mgl, --friction-*, --transmission-damping, --encoder-counts-per-rev and
    --measurement-noise-std options (an option overrides the file); shared by design and excite."""
    from ..cli import CliError
    from ..config import load_toml
    plant, friction = {}, {}
    if args.plant:
        data = load_toml(args.plant)
        if not isinstance(data.get("plant"), dict):
            raise CliError(f"--plant {args.plant!r}: no [plant] section")
        plant = dict(data["plant"])
        for k in ("motor_viscous_friction", "motor_coulomb_friction", "link_viscous_friction",
                  "transmission_damping"):
            if k in plant:
                friction[k] = plant[k]
    for k in ("I", "J", "K", "Mgl"):
        if getattr(args, k) is not None:
            plant[k] = getattr(args, k)
        if k not in plant:
            raise CliError(f"--{k} is required (or a --plant file with plant.{k})")
    for opt, key in (("friction_motor_viscous", "motor_viscous_friction"),
                     ("friction_motor_coulomb", "motor_coulomb_friction"),
                     ("friction_link_viscous", "link_viscous_friction"),
                     ("transmission_damping", "transmission_damping")):
        if getattr(args, opt) is not None:
            friction[key] = getattr(args, opt)
    counts = args.encoder_counts_per_rev if args.encoder_counts_per_rev is not None \
        else plant.get("encoder_counts_per_rev", 65536)
    noise = args.measurement_noise_std if args.measurement_noise_std is not None \
        else plant.get("measurement_noise_std", 1e-4)
    return plant, friction, counts, noise


def ranges_from_plant_file(args):
    """The --plant file's [controller] parameter_ranges (None: no file or no such key)."""
    from ..cli import CliError
    from ..config import load_toml
    if not args.plant:
        return None
    ctrl = load_toml(args.plant).get("controller")
    if ctrl is None:
        return None
    if not isinstance(ctrl, dict):
        raise CliError(f"--plant {args.plant!r}: controller is not a table")
    return ctrl.get("parameter_ranges")


def main(argv=None) -> int:
    from ..cli import CliError, check_output_path
    from . import design
    args = _parser().parse_args(argv)
    out = check_output_path(args.out, "--out", {"toml"})
    plant, friction, counts, noise = plant_from_options(args)
    if args.random_points < 0 or args.random_points > 1000:
        raise CliError(f"--random-points must be in 0..1000, got {args.random_points}")
    for name, v in (("--uncertainty", args.uncertainty), ("--torque-limit", args.torque_limit), ("--dt", args.dt)):
        if v is not None and not math.isfinite(v):
            raise CliError(f"{name} must be finite, got {v}")
    file_ranges = ranges_from_plant_file(args)
    ranges = file_ranges if args.uncertainty is None else None   # --uncertainty given: it overrides the file
    t0 = time.monotonic()
    d = design(plant["I"], plant["J"], plant["K"], plant["Mgl"], uncertainty=args.uncertainty,
               parameter_ranges=ranges,
               encoder_counts_per_rev=counts, measurement_noise_std=noise, torque_limit=args.torque_limit,
               dt=args.dt, kind=args.kind, friction=friction or None, check=True, n_random=args.random_points)
    if ranges is not None:
        d.reasons.insert(0, f"box: {args.plant}'s [controller] parameter_ranges (e.g. flexjoint identify's 95 % "
                            f"intervals), not +-uncertainty; --uncertainty overrides it")
    elif file_ranges is not None:
        d.reasons.insert(0, f"box: +-{args.uncertainty:g} as --uncertainty asks (it overrides "
                            f"{args.plant}'s [controller] parameter_ranges)")
    if d.config is None:   # the rules cannot serve this plant: nothing to write
        for line in d.unmet:
            print(f"flexjoint design: not met: {line}", file=sys.stderr)
        return EXIT_UNMET
    d.save(out)
    print(d.table())
    print(f"wrote {out} ({time.monotonic() - t0:.1f} s)")
    if d.unmet:
        for line in d.unmet:
            print(f"flexjoint design: not met: {line}", file=sys.stderr)
        return EXIT_UNMET
    return 0
