"""``mrcontrol sweep DESIGN.toml --param NAME=START:STOP:COUNT [--param ...] --out FILE.csv``: parameter sweeps."""

from __future__ import annotations

import argparse
import os
from dataclasses import replace

from . import add_compile_option, add_executor_option, compile_choice
from ..errors import UserError
from ..indices import COMFORT_NUMBER_NAMES, INDEX_NAMES
from .guard import add_resume_option, guarded, run_identity
from .progress import Progress, add_quiet_option, add_yes_option, ci_limit

__all__ = ["PLOT_INDICES", "add_parser", "check_output", "duration_type", "run", "workers_type"]

#: the quantities --plot-index may name
PLOT_INDICES = INDEX_NAMES + tuple(f"{index}_ratio" for index in INDEX_NAMES) + COMFORT_NUMBER_NAMES


def workers_type(text: str) -> int:
    if not text.isdigit() or int(text) < 1:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 1, got {text!r}")
    return int(text)


def duration_type(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = -1.0
    if not value > 0:
        raise argparse.ArgumentTypeError(f"expected a positive number of seconds, got {text!r}")
    return value


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser(
        "sweep", help="run a design file over a grid of parameter values",
        description="Vary model, damper, design or scenario parameters of a design file by their dotted names "
                    "(designs.skyhook.c_sky, scenarios.highway.speed, model.corners.front.suspension_stiffness, "
                    "dampers.corners.command_max; "
                    "'*' for every table at that place that holds the key: scenarios.*.speed); several --param "
                    "make a grid. "
                    "One CSV row per grid point, scenario and design: the parameter values, each scored "
                    "signal's rms/max/d_rms and ratios to the baseline, ISO 2631-1 a_w/vdv/mtvv/band.")
    parser.add_argument("design", help="design file (TOML)")
    parser.add_argument("--param", dest="grid", action="append", required=True, metavar="NAME=START:STOP:COUNT",
                        help="COUNT values from START to STOP, or a list V1,V2,..., in the key's SI unit or "
                             "in a unit written after them ('scenarios.*.speed=20:80:7 km/h', "
                             "'designs.mpc_passive.horizon=1,5,20'); repeatable (a grid)")
    parser.add_argument("--scenario", action="append", metavar="NAME", help="only this scenario (repeatable)")
    parser.add_argument("--design", dest="designs", action="append", metavar="NAME",
                        help="only this design (repeatable; the baseline always runs, for the ratios)")
    parser.add_argument("--duration", type=duration_type, metavar="S", help="override every scenario's duration, s")
    parser.add_argument("--out", required=True, metavar="FILE.csv",
                        help="the CSV to write (.parquet: Parquet, the same columns; needs pyarrow)")
    parser.add_argument("--plot", metavar="FILE.png", help="draw each quantity against the first parameter")
    parser.add_argument("--plot-index", dest="indices", action="append", choices=PLOT_INDICES, metavar="INDEX",
                        help=f"the quantities to plot (repeatable; default rms and a_w): {', '.join(PLOT_INDICES)}")
    parser.add_argument("--plot-signal", action="append", metavar="SIGNAL",
                        help="plot only this scored signal (repeatable; default: all)")
    parser.add_argument("--workers", type=workers_type, default=os.cpu_count() or 1, metavar="N",
                        help="processes (default: the CPU count; 1 runs here, one point after another)")
    add_executor_option(parser)
    add_compile_option(parser)
    add_quiet_option(parser)
    add_resume_option(parser)
    add_yes_option(parser)
    parser.set_defaults(run=run)


def check_output(option: str, path: str, figure: bool = False, table: bool = False) -> None:
    """``path`` of ``option`` checked as a file to write (a figure: its suffix a format too; a table: a ``.parquet``
    one needs pyarrow), before anything runs."""
    from ..fileio import check_output_file, figure_format
    from ..tables import check_table_path

    try:
        check_output_file(path)
        if figure:
            figure_format(path)
        if table:
            check_table_path(path, parameter=None)
    except UserError as error:
        raise UserError(f"{option} {error}") from None


def run(args) -> int:
    from ..execution import executor_from
    from ..fileio import written_together
    from ..study import RunOptions, load_study
    from ..study.grid import parse_parameter
    from ..sweep import grid_points, plot, prepare, quantity_names, run_tasks, write_table

    check_output("--out", args.out, table=True)
    if args.plot:
        check_output("--plot", args.plot, figure=True)
    parameters = [parse_parameter(spec) for spec in args.grid]
    study = load_study(args.design)
    options = RunOptions(compile=compile_choice(args), duration=args.duration)
    tasks = prepare(study, parameters, args.scenario, args.designs, options)
    indices = tuple(args.indices or ("rms", "a_w"))
    if args.plot:
        wanted = [name for name in quantity_names(study) if name.rsplit(".", 1)[1] in indices
                  and (args.plot_signal is None or name.rsplit(".", 1)[0] in args.plot_signal)]
        if not wanted:
            raise UserError(f"--plot: {study.file} scores no {'/'.join(indices)} of "
                            f"{', '.join(args.plot_signal or study.signals + study.comfort)}")
    identity = run_identity("sweep", args, study, options.compiles(study.compile))
    with guarded("sweep", args.out, identity, args.resume, "points") as journal:
        progress = Progress(len(tasks), quiet=args.quiet, limit=ci_limit(args))
        with executor_from(args.executor, min(args.workers, len(tasks))) as executor:
            rows = run_tasks(tasks, replace(options, executor=executor, progress=progress, journal=journal))
        with written_together():   # the CSV and its figure, or neither (a full disk on the figure)
            write_table(rows, args.out)
            if args.plot:
                plot(rows, parameters, args.plot, indices, title=study.meta.name, signals=args.plot_signal)
    print(f"{len(rows)} rows ({grid_points(tasks)} grid points) written to {args.out}"
          + (f", figure {args.plot}" if args.plot else ""))
    return 0
