"""``mrcontrol benchmark [SUITE] [--quick] [--out DIR]``: the benchmark of controllers (docs/benchmark.md)."""

from __future__ import annotations

import os
import shlex
import sys

from . import add_compile_option, add_executor_option, compile_choice
from .guard import add_resume_option, guarded, run_identity
from .progress import Progress, add_quiet_option
from .sweep import workers_type

__all__ = ["DEFAULT_SUITE", "add_parser", "run"]

#: the suite run without SUITE
DEFAULT_SUITE = "benchmarks/suite.toml"


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser(
        "benchmark", help="tune every controller family on every vehicle and score it on held-out roads",
        description="Every family of the suite (its free gains tuned by mrcontrol tune, the same number of "
                    "evaluations for each, on the training road seeds) scored on the held-out seeds and the "
                    "bump of every vehicle: DIR/leaderboard.md, .html, .json (what mrcontrol check gates), .csv, "
                    ".parquet (with pyarrow) and DIR/designs/VEHICLE.toml, the tuned designs that simulate reads. "
                    "DIR appears whole or not at all (docs/benchmark.md).")
    parser.add_argument("suite", nargs="?", default=DEFAULT_SUITE, metavar="SUITE",
                        help=f"the suite file (TOML; default {DEFAULT_SUITE})")
    parser.add_argument("--quick", action="store_true",
                        help="the vehicles and families marked quick, with the protocol's quick_evaluations (CI)")
    parser.add_argument("--out", required=True, metavar="DIR", help="folder to write (replaced whole)")
    parser.add_argument("--vehicle", dest="vehicles", action="append", metavar="NAME",
                        help="only this vehicle of the suite (repeatable)")
    parser.add_argument("--workers", type=workers_type, default=os.cpu_count() or 1, metavar="N",
                        help="processes (default: the CPU count; 1 runs here)")
    add_executor_option(parser)
    add_compile_option(parser)
    add_resume_option(parser)
    add_quiet_option(parser)
    parser.set_defaults(run=run)


def run(args) -> int:
    from ..benchmark import check_leaderboard_folder, read_suite, run_benchmark
    from ..execution import executor_from
    from ..study import RunOptions

    out = check_leaderboard_folder(args.out)   # before anything runs
    suite = read_suite(args.suite)
    command = shlex.join(["mrcontrol", "benchmark", args.suite] + (["--quick"] if args.quick else [])
                         + [word for name in args.vehicles or () for word in ("--vehicle", name)]
                         + ["--out", args.out])

    def stage(label: str, total: int, unit: str):
        return Progress(total, label=label, unit=unit, quiet=args.quiet)

    identity = run_identity("benchmark", args, suite, RunOptions(compile=compile_choice(args)).compiles(None))
    with guarded("benchmark", args.out, identity, args.resume, "runs") as journal, \
            executor_from(args.executor, args.workers) as executor:
        options = RunOptions(compile=compile_choice(args), executor=executor, journal=journal)
        leaderboard = run_benchmark(suite, args.quick, options, stage, command, args.vehicles)
        for line in leaderboard.write(out):
            print(f"mrcontrol benchmark: {line}", file=sys.stderr)
    print(f"{len(leaderboard.families)} families on {len(leaderboard.vehicles)} vehicles in "
          f"{leaderboard.seconds:.0f} s: {out / 'leaderboard.md'}")
    return 0
