"""``mrcontrol simulate DESIGN.toml``: score every design of a study on its scenarios."""

from __future__ import annotations

from . import add_compile_option, compile_choice, print_json, print_warnings


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser(
        "simulate", help="simulate a design file and score its designs",
        description="Run every design of a design file on its scenarios and print rms, max and d_rms of "
                    "each scored signal with the ratios to the baseline design (same road realisation).")
    parser.add_argument("design", help="design file (TOML)")
    parser.add_argument("--scenario", action="append", metavar="NAME", help="only this scenario (repeatable)")
    parser.add_argument("--duration", type=float, metavar="S", help="override every scenario's duration, s")
    parser.add_argument("--seed", type=int, metavar="N", help="override every scenario's road seed")
    parser.add_argument("--road-file", metavar="FILE.csv",
                        help="replace each scenario's road by a measured profile (time, one column per wheel)")
    parser.add_argument("--json", action="store_true", help="print JSON")
    add_compile_option(parser)
    parser.set_defaults(run=run)


def run(args) -> int:
    from ..designs import format_table, load_study, pick_scenarios

    study = load_study(args.design).with_overrides(args.duration, args.seed, args.road_file, compile_choice(args))
    results = study.evaluate(pick_scenarios(study, args.scenario))
    print_warnings(results)
    if args.json:
        print_json(results.to_json())
    else:
        print(format_table(results))
    return 0
