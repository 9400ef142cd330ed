"""``mrcontrol tune DESIGN.toml --design NAME --param KEY=LOW:HIGH --objective EXPR``: tune a design's gains."""

from __future__ import annotations

import os

from . import add_compile_option, add_executor_option, compile_choice, print_json
from .progress import Progress, add_quiet_option

__all__ = ["add_candidate_options", "add_parser", "run"]
from .sweep import check_output, duration_type, workers_type


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser(
        "tune", help="find the gains of one design that minimise an objective",
        description="Minimise an objective of the scored indices (body_acceleration.rms, a_w, weighted sums, "
                    "ratio(...) to the baseline) over the study's scenarios and road realisations, under "
                    "constraints such as 'ratio(tyre_deflection.rms) <= 1.05': differential evolution over the "
                    "bounds, then a bounded Powell polish (docs/tuning.md).")
    parser.add_argument("design_file", metavar="DESIGN.toml", help="design file (TOML)")
    parser.add_argument("--design", required=True, metavar="NAME", help="the design to tune")
    parser.add_argument("--param", dest="bounds", action="append", required=True, metavar="KEY=LOW:HIGH",
                        help="a key of the design and its range, in the key's SI unit "
                             "(designs.skyhook.c_sky=500:10000, or c_sky=500:10000); repeatable")
    parser.add_argument("--objective", default="a_w", metavar="EXPR",
                        help="what to minimise (default a_w, of the study's comfort signal)")
    parser.add_argument("--constraint", dest="constraints", action="append", default=[], metavar="EXPR",
                        help="EXPR <= NUMBER (or <, >=, >), averaged as the objective; repeatable")
    # the default is tune.EVALUATIONS, not imported here so that --help stays fast
    parser.add_argument("--evaluations", type=workers_type, default=40, metavar="N",
                        help="candidates to score (default 40)")
    parser.add_argument("--seed", type=int, default=0, help="of the global search (default 0)")
    parser.add_argument("--out", metavar="TUNED.toml", help="write the tuned design file")
    parser.add_argument("--json", action="store_true", help="print the result as JSON")
    add_candidate_options(parser)
    parser.set_defaults(run=run)


def add_candidate_options(parser) -> None:
    """What scores the candidates of ``tune`` and ``pareto``: scenarios, realisations, duration,
    where they run, compiled or not, progress."""
    parser.add_argument("--scenario", action="append", metavar="NAME", help="only this scenario (repeatable)")
    parser.add_argument("--realisations", type=workers_type, metavar="N",
                        help="road realisations per scenario (default: the file's [report] realisations)")
    parser.add_argument("--duration", type=duration_type, metavar="S", help="override every scenario's duration, s")
    parser.add_argument("--robust", type=workers_type, metavar="N",
                        help="score every candidate on N cars sampled from the file's [uncertainty] "
                             "(docs/robustness.md)")
    parser.add_argument("--quantile", type=float, metavar="Q",
                        help="with --robust: that quantile of the cars (0.95) instead of their mean")
    parser.add_argument("--workers", type=workers_type, default=os.cpu_count() or 1, metavar="N",
                        help="processes (default: the CPU count; 1 runs here)")
    add_executor_option(parser)
    add_compile_option(parser)
    add_quiet_option(parser)


def run(args) -> int:
    from ..errors import UserError
    from ..execution import executor_from
    from ..study import RunOptions, load_study
    from ..tune import tune, tuned_file

    if args.out:
        check_output("--out", args.out)  # before anything runs
    study = load_study(args.design_file)
    progress = Progress(args.evaluations, label="tune", unit="candidates", quiet=args.quiet)
    with executor_from(args.executor, args.workers) as executor:
        options = RunOptions(compile=compile_choice(args), duration=args.duration, executor=executor)
        result = tune(study, args.design, args.bounds, args.objective, args.constraints, args.scenario,
                      evaluations=args.evaluations, realisations=args.realisations, seed=args.seed, options=options,
                      progress=progress, robust=args.robust, quantile=args.quantile)
    if not result.feasible:
        raise UserError(f"tune: no candidate met every constraint ({', '.join(args.constraints)}) within the "
                        f"bounds; the least violating: " + ", ".join(f"{k} = {v:.6g}" for k, v in
                                                                   result.constraints.items()))
    if args.out:
        values = ", ".join(f"{name} = {value:.6g}" for name, value in result.parameters.items())
        tuned_file(study.file, args.design, result.parameters, args.out,
                   note=f"tuned by mrcontrol tune: {values} minimise {result.objective_text} "
                        f"= {result.objective:.6g} ({result.evaluations} evaluations"
                        + (f"; over {args.robust} sampled cars, their "
                           + ("mean" if args.quantile is None else f"{args.quantile:g} quantile")
                           if args.robust else "") + ")")
    if args.json:
        print_json(result.to_json())
    else:
        for name, value in result.parameters.items():
            print(f"{name} = {value:.6g}")
        print(f"{result.objective_text} = {result.objective:.6g}")
        for text, value in result.constraints.items():
            print(f"{text}: {value:.6g}")
        print(f"{result.evaluations} evaluations, {result.seconds:.1f} s"
              + (f"; tuned design written to {args.out}" if args.out else ""))
    return 0
