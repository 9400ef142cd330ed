"""``mrcontrol bench``: the speed benchmark of the closed-loop evaluator (:mod:`mrcontrol.speed`)."""

from __future__ import annotations

from . import add_compile_option, compile_choice, print_json
from .progress import add_quiet_option
from ..errors import UserError

__all__ = ["add_parser", "run"]


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser(
        "bench", help="speed of the closed-loop evaluator against python-control and scipy",
        description="Wall time per 10-s run of designs/benchmark_quarter_skyhook.toml (built once, median of "
                    "several runs), the same loop through python-control and scipy, their ratios, the flexible "
                    "half car of seed 001 per simulated second on RK4 and on the exponential integrator against "
                    "the quarter car, and the throughput of a batch of runs over all cores.")
    parser.add_argument("--repeats", type=int, default=20, help="runs whose median is reported (default 20)")
    parser.add_argument("--batch", type=int, default=1000, metavar="RUNS",
                        help="runs in the batch over all cores (default 1000; 0 skips it)")
    parser.add_argument("--no-reference", action="store_true", help="skip python-control and scipy (slow)")
    parser.add_argument("--json", action="store_true", help="print JSON")
    add_compile_option(parser)
    add_quiet_option(parser)
    parser.set_defaults(run=run)


def run(args) -> int:
    from ..limits import TASK_BYTES, check_count

    if args.repeats < 1 or args.batch < 0:
        raise UserError("--repeats must be at least 1 and --batch at least 0")
    check_count("--repeats", args.repeats, TASK_BYTES)
    check_count("--batch", args.batch, TASK_BYTES, minimum=0)
    from .. import speed as benchmark

    result = benchmark.run(repeats=args.repeats, batch_runs=args.batch, reference=not args.no_reference,
                           compile=compile_choice(args), quiet=args.quiet)
    if args.json:
        print_json(result)
    else:
        print(benchmark.format_result(result))
    return 0
