"""``mrcontrol road KIND [OPTIONS] --out FILE.csv``: realise a road and write it as CSV."""

from __future__ import annotations

import argparse
import math
import sys


from . import print_json
from ..errors import UserError
from ..indices import rms
from ..limits import check_bytes
from ..roads.profile import BYTES_PER_SAMPLE
from ..params import Section
from ..roads import (
    BUMP_PRESETS,
    ISO8608_CLASSES,
    POWER_LAW_PRESETS,
    SHAPING_FILTER_PRESETS,
    road_from_section,
    time_grid,
    wheel_delays,
    write_csv,
)
from ..roads.analytic import BUMP_SHAPES
from ..roads.checks import road_warnings

__all__ = ["DEFAULT_WHEELBASE", "add_parser", "road_table", "run"]

#: Seed 001: a1 + a2 = 1.30 + 1.22 m, the default wheelbase.
DEFAULT_WHEELBASE = 2.52


def _number(kind: str, test, text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and test(value)):
        raise argparse.ArgumentTypeError(f"expected {kind}, got {text!r}")
    return value


def _positive(text: str) -> float:
    return _number("a positive number", lambda x: x > 0, text)


def _finite(text: str) -> float:
    return _number("a number", lambda x: True, text)


def _nonnegative(text: str) -> float:
    return _number("a number >= 0", lambda x: x >= 0, text)


def _count(text: str) -> int:
    if not text.isdigit() or int(text) < 1:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 1, got {text!r}")
    return int(text)


def _seed(text: str) -> int:
    if not text.isdigit():
        raise argparse.ArgumentTypeError(f"expected a whole number >= 0, got {text!r}")
    return int(text)


def _names(text: str) -> tuple[str, ...]:
    names = tuple(name.strip() for name in text.split(","))
    if not all(names) or len(set(names)) != len(names) or "time" in names:
        raise argparse.ArgumentTypeError(f"expected distinct names separated by commas (not 'time'), got {text!r}")
    return names


def _common(parser: argparse.ArgumentParser) -> None:
    group = parser.add_argument_group("run")
    group.add_argument("--out", required=True, metavar="FILE.csv", help="the CSV file to write")
    group.add_argument("--speed", type=_positive, default=20.0, metavar="M/S",
                       help="forward speed in m/s (default 20, seed 001)")
    group.add_argument("--duration", type=_positive, default=10.0, metavar="S", help="length in s (default 10)")
    group.add_argument("--sample-rate", type=_positive, default=1000.0, metavar="HZ",
                       help="samples per second (default 1000)")
    group.add_argument("--seed", type=_seed, default=0, metavar="N", help="seed of a random road (default 0)")
    group.add_argument("--wheels", type=_count, default=2, metavar="N",
                       help="wheels in a row, front to rear, evenly spread over the wheelbase (default 2)")
    group.add_argument("--wheelbase", type=_positive, default=DEFAULT_WHEELBASE, metavar="M",
                       help=f"front to rear axle in m (default {DEFAULT_WHEELBASE}, seed 001)")
    group.add_argument("--wheel-names", type=_names, metavar="A,B",
                       help="column names (default front,rear for two wheels, wheel_1..n otherwise)")
    group.add_argument("--model", metavar="VEHICLE.toml",
                       help="the vehicle that will read the road: one column per corner, named as its corners, "
                            "each lagging by its distance behind the front axle (instead of --wheels, "
                            "--wheelbase and --wheel-names)")
    group.add_argument("--json", action="store_true", help="print a summary as JSON")


def _band(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--band", type=_nonnegative, nargs=2, metavar=("LOW", "HIGH"),
                        help="spatial frequencies realised, cycles/m")


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser(
        "road", help="realise a road profile and write it as CSV",
        description="Realise a road under each wheel (the rear ones see the front profile delayed by "
                    "their distance / speed) and write time,<one column per wheel> as CSV. "
                    "Formulas and sources: docs/roads.md.")
    kinds = parser.add_subparsers(dest="kind", required=True, metavar="KIND", parser_class=type(parser))

    shaping = kinds.add_parser("shaping_filter", help="first-order shaping filter of seed 001")
    shaping.add_argument("--preset", choices=tuple(SHAPING_FILTER_PRESETS), help="paved or asphalt road")
    shaping.add_argument("--coefficient", type=_positive, metavar="1/M", help="a in 1/m")
    shaping.add_argument("--variance", type=_positive, metavar="M^2", help="sigma^2 in m^2")
    _band(shaping)

    iso = kinds.add_parser("iso8608", help="ISO 8608 road class A..H")
    iso.add_argument("--class", dest="road_class", required=True, choices=tuple(ISO8608_CLASSES),
                     help="road class")
    _band(iso)

    power = kinds.add_parser("power_law", help="PSD C_r / n^w of seed 004")
    power.add_argument("--preset", choices=tuple(POWER_LAW_PRESETS), help="road of seed 004")
    power.add_argument("--roughness", type=_positive, metavar="M^3", help="C_r, the PSD at 1 cycle/m, in m^3")
    power.add_argument("--waviness", type=_positive, metavar="W", help="w (default 2.1)")
    _band(power)

    bump = kinds.add_parser("bump", help="one bump (half sine of seed 001, 1 - cos)")
    bump.add_argument("--preset", choices=tuple(BUMP_PRESETS), help="the bump of seed 001 or 002")
    bump.add_argument("--shape", choices=BUMP_SHAPES, help="profile of the bump")
    bump.add_argument("--height", type=_finite, metavar="M", help="peak in m")
    bump.add_argument("--width", type=_positive, metavar="M", help="length along the road in m")
    bump.add_argument("--start", type=_finite, metavar="S", help="time the front wheel reaches it, s (default 0.5)")

    deterministic = kinds.add_parser("deterministic_000", help="the road of seed 000, Eq. 3.10")
    deterministic.add_argument("--amplitude", type=_finite, metavar="M", help="A in m (default 0.05)")
    deterministic.add_argument("--delayed", action="store_true",
                               help="delay the rear wheels (the paper has the same road under both)")

    from_file = kinds.add_parser("csv", help="a CSV road resampled onto the grid")
    from_file.add_argument("--file", required=True, metavar="IN.csv", help="time,<one column per wheel>")

    for sub in kinds.choices.values():
        _common(sub)
        sub.set_defaults(run=run)


#: Command-line option (argparse dest) -> key of a design file's road table.
_KEYS = {"preset": "preset", "coefficient": "coefficient", "variance": "variance", "band": "band",
         "road_class": "class", "roughness": "roughness", "waviness": "waviness", "shape": "shape",
         "height": "height", "width": "width", "start": "start", "amplitude": "amplitude", "file": "file"}


def road_table(args) -> dict:
    """The design-file table the options describe (``kind`` and the options given)."""
    table = {"kind": args.kind}
    for dest, key in _KEYS.items():
        value = getattr(args, dest, None)
        if value is not None:
            table[key] = list(value) if isinstance(value, tuple | list) else value
    if getattr(args, "delayed", False):
        table["in_phase"] = False
    return table


def run(args) -> int:
    from ..fileio import check_output_file

    try:
        check_output_file(args.out)  # before anything runs
    except UserError as error:
        raise UserError(f"--out {error}") from None
    road = road_from_section(Section(road_table(args), "options"))
    time = time_grid(args.duration, args.sample_rate)
    if args.model is not None:
        from ..vehicles import load_vehicle

        corners = load_vehicle(args.model).parameters.corners
        front = max(c.x for c in corners)
        delays = tuple((front - c.x) / args.speed for c in corners)
        names = tuple(c.name for c in corners)
    else:
        check_bytes(f"--wheels {args.wheels} of {time.size} samples", args.wheels * time.size * BYTES_PER_SAMPLE)
        delays = wheel_delays(args.wheels, args.wheelbase, args.speed)
        names = args.wheel_names
        if names is not None and len(names) != args.wheels:
            raise UserError(f"--wheel-names: {len(names)} names for {args.wheels} wheels")
    profile = road.realise(time, speed=args.speed, wheel_delays=delays, seed=args.seed, wheel_names=names)
    warnings = road_warnings(road, profile, args.speed, delays)
    for warning in warnings:
        print(f"mrcontrol road: warning: {warning}", file=sys.stderr)
    write_csv(profile, args.out)
    rms_m = {name: rms(row) for name, row in zip(profile.wheel_names, profile.displacement)}
    if args.json:
        print_json({"file": str(args.out), "kind": args.kind, "samples": int(time.size),
                    "wheel_delays_s": list(delays), "rms_m": rms_m, **({"warnings": warnings} if warnings else {})})
    else:
        print(f"{args.out}: {time.size} samples x {profile.wheels} wheels, rms "
              + ", ".join(f"{name} {value * 1e3:.3g} mm" for name, value in rms_m.items()))
    return 0
