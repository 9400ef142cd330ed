"""``mrcontrol robust DESIGN.toml --samples N``: every design on cars sampled from the file's ``[uncertainty]``."""

from __future__ import annotations

import os
from contextlib import nullcontext

from . import add_compile_option, add_executor_option, compile_choice, print_json
from .guard import add_resume_option, guarded, run_identity
from .progress import Progress, add_quiet_option, add_yes_option, ci_limit
from .sweep import check_output, duration_type, workers_type

__all__ = ["add_parser", "run"]


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser(
        "robust", help="score every design on cars sampled from the file's [uncertainty]",
        description="Draw cars from the distributions of the design file's [uncertainty] (model and damper "
                    "parameters), run every design (designed on the nominal car, unless it says redesign = true) "
                    "and the baseline on every car on the same road realisations, and give per design and index "
                    "the mean, standard deviation, 5th and 95th percentiles, worst case and probability of "
                    "beating the baseline (docs/robustness.md).")
    parser.add_argument("design", metavar="DESIGN.toml", help="design file (TOML) with an [uncertainty] table")
    parser.add_argument("--samples", type=workers_type, required=True, metavar="N",
                        help="sampled cars (with --sobol: Saltelli's base points, N (d + 2) cars for d parameters)")
    parser.add_argument("--method", choices=("sobol", "lhs", "random"), default="sobol",
                        help="how the parameters are sampled (default sobol: scrambled Sobol' points)")
    parser.add_argument("--seed", type=int, default=0, help="of the sampling (default 0)")
    parser.add_argument("--realisations", type=workers_type, default=1, metavar="N",
                        help="road realisations per scenario, the same on every car (default 1)")
    parser.add_argument("--bounds", action="store_true",
                        help="solve the clairvoyant bounds on every car (default: left out)")
    parser.add_argument("--sobol", action="store_true",
                        help="first-order and total Sobol indices of each design's headline ratio")
    parser.add_argument("--instruments", metavar="FILE.toml",
                        help="the [sensors] and [actuator] of this file in place of the design file's own")
    parser.add_argument("--ideal", action="store_true", help="ideal sensors and drivers: leave [sensors] and "
                                                            "[actuator] out")
    parser.add_argument("--scenario", action="append", metavar="NAME", help="only this scenario (repeatable)")
    parser.add_argument("--design", dest="designs", action="append", metavar="NAME",
                        help="only this design (repeatable; the baseline always runs, for the ratios)")
    parser.add_argument("--duration", type=duration_type, metavar="S", help="override every scenario's duration, s")
    parser.add_argument("--out", metavar="FILE.csv", help="one row per car, scenario and design (.csv, or .parquet "
                                                          "with pyarrow)")
    parser.add_argument("--json", action="store_true", help="print every car's figures and the summary as JSON")
    parser.add_argument("--workers", type=workers_type, default=os.cpu_count() or 1, metavar="N",
                        help="processes (default: the CPU count; 1 runs here)")
    add_executor_option(parser)
    add_compile_option(parser)
    add_quiet_option(parser)
    add_resume_option(parser)
    add_yes_option(parser)
    parser.set_defaults(run=run)


def run(args) -> int:
    from ..errors import UserError
    from ..execution import executor_from
    from ..robust import format_summary, robust, write_table
    from ..study import RunOptions, load_study

    if args.out:
        check_output("--out", args.out, table=True)   # a .parquet without pyarrow: said before anything runs
        if not args.out.endswith((".csv", ".parquet")):
            raise UserError(f"--out: expected a .csv or .parquet file, got {args.out}")
    if args.ideal and args.instruments:
        raise UserError("--ideal leaves the sensors and drivers out; --instruments puts others in: give one")
    study = load_study(args.design)
    if args.instruments:
        study = study.with_instruments(args.instruments)
    if args.ideal:
        study = study.without_instruments()
    if args.resume and not args.out:
        raise UserError("--resume: give --out FILE: the journal of finished runs is kept beside it")
    progress = Progress(0, label="robust", unit="car runs", quiet=args.quiet, limit=ci_limit(args))
    compiles = RunOptions(compile=compile_choice(args)).compiles(study.compile)
    identity = run_identity("robust", args, study, compiles) if args.out else None
    with guarded("robust", args.out, identity, args.resume, "car runs") if args.out else nullcontext() as journal:
        with executor_from(args.executor, args.workers) as executor:
            options = RunOptions(compile=compile_choice(args), duration=args.duration, executor=executor,
                                 progress=progress, journal=journal)
            result = robust(study, args.samples, args.method, args.seed, args.scenario,
                            realisations=args.realisations, bounds=args.bounds, sobol=args.sobol, designs=args.designs,
                            options=options)
        if args.out:
            write_table(result, args.out)
    if args.json:
        print_json(result.to_json())
    else:
        print(format_summary(result))
        print(f"{len(result.cars)} cars, {result.seconds:.1f} s"
              + (f"; table written to {args.out}" if args.out else ""))
    return 0
