"""``mrcontrol pareto DESIGN.toml --axes EXPR,EXPR --out FRONT.csv [--plot FILE.png]``: trade-off fronts."""

from __future__ import annotations

from . import compile_choice
from .guard import add_resume_option, guarded, run_identity
from .progress import Progress, add_yes_option, ci_limit
from .sweep import check_output
from .tune import add_candidate_options

__all__ = ["add_parser", "run"]


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser(
        "pareto", help="the fronts of two objectives for every design family of a study",
        description="Score each tunable design family (skyhook c_sky, groundhook c_ground, hybrid alpha, the MPC's "
                    "acceleration weight), the passive family (the MR damper at a constant command, lowest to "
                    "highest) and every other design on two expressions (both minimised, averaged over the "
                    "scenarios and road realisations); the CSV flags the non-dominated points (docs/tuning.md).")
    parser.add_argument("design_file", metavar="DESIGN.toml", help="design file (TOML)")
    parser.add_argument("--axes", required=True, metavar="EXPR,EXPR",
                        help="x and y, e.g. a_w,ratio(tyre_deflection.rms)")
    parser.add_argument("--design", metavar="NAME", help="only this design, over the grid of its --param")
    parser.add_argument("--param", dest="parameters", action="append", default=[], metavar="KEY=LOW:HIGH:COUNT",
                        help="with --design: a key of it and its values, as mrcontrol sweep takes them; repeatable")
    parser.add_argument("--out", required=True, metavar="FRONT.csv",
                        help="the CSV to write (.parquet: Parquet, the same columns; needs pyarrow)")
    parser.add_argument("--plot", metavar="FILE.png", help="draw the fronts")
    add_candidate_options(parser)
    add_resume_option(parser)
    add_yes_option(parser)
    parser.set_defaults(run=run)


def run(args) -> int:
    from ..execution import executor_from
    from ..fileio import written_together
    from ..pareto import pareto, parse_axes, plot, write_table
    from ..study import RunOptions, load_study

    check_output("--out", args.out, table=True)
    if args.plot:
        check_output("--plot", args.plot, figure=True)
    axes = parse_axes(args.axes)
    study = load_study(args.design_file)
    progress = Progress(0, label="pareto", unit="runs", quiet=args.quiet, limit=ci_limit(args))
    compiles = RunOptions(compile=compile_choice(args)).compiles(study.compile)
    with guarded("pareto", args.out, run_identity("pareto", args, study, compiles), args.resume, "runs") as journal:
        with executor_from(args.executor, args.workers) as executor:
            options = RunOptions(compile=compile_choice(args), duration=args.duration, executor=executor,
                                 progress=progress, journal=journal)
            points = pareto(study, [a.text for a in axes], args.design, args.parameters, args.scenario,
                            realisations=args.realisations, options=options, robust=args.robust,
                            quantile=args.quantile)
        names = [a.text for a in axes]
        with written_together():   # the CSV and its figure, or neither (a full disk on the figure)
            write_table(points, names, args.out)
            if args.plot:
                plot(points, names, args.plot, title=study.meta.name)
    print(f"{len(points)} points ({sum(p.front for p in points)} on their family's front, "
          f"{sum(p.overall for p in points)} on the overall front) written to {args.out}"
          + (f", figure {args.plot}" if args.plot else ""))
    return 0
