"""``mrcontrol report DESIGN.toml --out DIR``: the design report of a study (docs/report.md)."""

from __future__ import annotations

import shlex
import time
from collections.abc import Callable
from dataclasses import replace

from . import add_compile_option, add_design_option, add_executor_option, compile_choice, print_warnings
from ..errors import UserError
from .guard import guarded
from .progress import Progress, add_quiet_option, add_yes_option, ci_limit

__all__ = ["add_parser", "command_line", "exported_designs", "run"]


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser(
        "report", help="write the design report of a design file",
        description="Run every design of a design file on its scenarios over several road realisations and "
                    "write DIR/report.md, report.html, results.json and the figures (PNG): natural frequencies, "
                    "scores and ratios to the baseline, ISO 2631 comfort, published against reproduced, the "
                    "spread over road realisations. DIR appears whole or not at all.")
    parser.add_argument("design", help="design file (TOML)")
    parser.add_argument("--out", dest="out_dir", required=True, metavar="DIR", help="folder to write (replaced whole)")
    parser.add_argument("--realisations", type=int, metavar="N",
                        help="road realisations per scenario, seeds seed .. seed+N-1 "
                             "(default: [report] realisations, else 1)")
    parser.add_argument("--scenario", action="append", metavar="NAME",
                        help="only this scenario (repeatable)")
    parser.add_argument("--duration", type=float, metavar="S", help="override every scenario's duration, s")
    parser.add_argument("--workers", type=int, metavar="N",
                        help="processes running the realisations (default: the number of CPUs; 1: in this process)")
    parser.add_argument("--export", action="append", nargs="?", const="", metavar="NAME", dest="exports",
                        help="add the section of exported designs: NAME's law exported as C (mrcontrol export "
                             "--check), its step time, code sizes and its C run in the loop against its CasADi law "
                             "(repeatable; --export alone: every causal design that drives an actuator; default: "
                             "[report] export)")
    add_executor_option(parser)
    add_compile_option(parser)
    add_design_option(parser)
    add_quiet_option(parser)
    add_yes_option(parser)
    parser.set_defaults(run=run)


def exported_designs(args, study) -> list[str] | None:
    """The designs ``--export`` names (``--export`` alone: every design that may export), or None without it."""
    if args.exports is None:
        return None
    from ..export import exportable

    named = [name for name in args.exports if name]
    return named + [name for name in exportable(study) if name not in named] if "" in args.exports else named


def command_line(args) -> str:
    """The command as the report shows it."""
    words = ["mrcontrol", "report", args.design, "--out", args.out_dir]
    if args.realisations is not None:
        words += ["--realisations", str(args.realisations)]
    for name in args.scenario or []:
        words += ["--scenario", name]
    for name in getattr(args, "designs", None) or []:
        words += ["--design", name]
    if args.duration is not None:
        words += ["--duration", f"{args.duration:g}"]
    if args.workers is not None:
        words += ["--workers", str(args.workers)]
    if args.executor != "local":
        words += ["--executor", args.executor]
    if args.no_compile:
        words.append("--no-compile")
    for name in getattr(args, "exports", None) or []:
        words += ["--export", name] if name else ["--export"]
    return shlex.join(words)


def run(args) -> int:
    from ..execution import executor_from
    from ..report import build_report, check_report_folder, write_report
    from ..study import RunOptions, load_study, pick_designs

    start = time.monotonic()
    check_report_folder(args.out_dir)  # before anything runs
    if args.workers is not None and args.workers < 1:
        raise UserError(f"--workers: expected a whole number >= 1, got {args.workers}")
    study = pick_designs(load_study(args.design), args.designs)
    options = RunOptions(compile=compile_choice(args), duration=args.duration, workers=args.workers,
                         progress=Progress(0, label="report", unit="runs", quiet=args.quiet, limit=ci_limit(args)))
    exports = exported_designs(args, study)
    exporter: Callable | None = None
    if exports or (exports is None and study.report.export):
        from ..export import export_figures

        exporter = export_figures   # the export application, handed to the report's (they import none of each other)
    with guarded("report", args.out_dir):   # a second report into the same folder meanwhile is refused
        with executor_from(args.executor, args.workers) as executor:
            report = build_report(study, args.realisations, args.scenario, command_line(args),
                                  replace(options, executor=executor), exports, exporter)
            print_warnings(report.evaluation)
            out = write_report(report, args.out_dir, executor)
    summary = report.summary()
    agreement = (f"published figures agreeing: {summary['agree']} of {summary['compared']}" if summary["compared"]
                 else "no published figures to compare")
    print(f"wrote {out}: report.md, report.html, results.json, {len(report.figures)} figures; {agreement}; "
          f"{time.monotonic() - start:.0f} s")
    return 0
