"""``mrcontrol simulate DESIGN.toml``: score every design of a study on its scenarios."""

from __future__ import annotations

from . import add_compile_option, add_design_option, compile_choice, print_json, print_warnings
from .progress import PROGRESS_AFTER, Progress, add_quiet_option
from ..errors import UserError
from ..fileio import atomic_write, check_output_file

__all__ = ["add_parser", "format_agreement", "format_table", "run", "write_signals"]


def write_signals(response, names: list[str], path) -> None:
    """``time,<names>`` of ``response`` as CSV at ``path``, whole or not at all (numbers in the
    shortest form that reads back to the same float)."""
    names = list(dict.fromkeys(names))
    columns = [response.time] + [response[name] for name in names]  # an unknown name: one line listing them
    with atomic_write(path) as stream:
        stream.write(",".join(["time", *names]) + "\n")
        for row in zip(*(column.tolist() for column in columns)):
            stream.write(",".join(map(repr, row)) + "\n")


def format_table(results) -> str:
    """The scores of an :class:`~mrcontrol.results.Evaluation` as text: one table per scenario, ratios
    to the baseline beside the values, and each design's share of the bound where the study has one."""
    lines = []
    for scenario in results.scenarios:
        lines.append(f"scenario {scenario.name} (ratios to {results.baseline})")
        header = f"{'design':<16} {'signal':<30} {'rms':>11} {'max':>11} {'d_rms':>11}   ratio rms / max / d_rms"
        lines.append(header)
        for design in scenario.designs:
            for signal in design.signals.values():
                values, ratio = signal.indices, signal.ratios
                lines.append(f"{design.name:<16} {signal.name:<30} {values.rms:>11.4g} {values.max:>11.4g} "
                             f"{values.d_rms:>11.4g}   {ratio.rms:.3f} / {ratio.max:.3f} / {ratio.d_rms:.3f}")
        for design in scenario.designs:
            if design.bound is not None:
                fraction = design.bound.achieved_fraction
                lines.append(f"{design.name:<16} objective of bound '{design.bound.bound}' "
                             f"{design.bound.objective:.4g}, "
                             f"achieved fraction {'-' if fraction is None else format(fraction, '.3f')}")
        lines.append("")
    return "\n".join(lines)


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
    parser.add_argument("--signals-out", metavar="FILE.csv",
                        help="write the recorded signals of one run as CSV, time,<signal>,... (the input of "
                             "mrcontrol comfort): the run of --signals-design on the first scenario")
    parser.add_argument("--signals-design", metavar="NAME",
                        help="the design whose run --signals-out writes (default: the first that is not the baseline)")
    parser.add_argument("--signal", action="append", metavar="NAME", dest="signals",
                        help="a signal --signals-out writes (repeatable; default: the scored and comfort signals)")
    parser.add_argument("--sil", metavar="DIR",
                        help="software in the loop: every design that DIR holds an export of (mrcontrol export; "
                             "DIR one export, or a folder of them) runs its exported C in place of its CasADi law; "
                             "the CasADi laws run too, and how far each index moved is said (--json: key 'sil')")
    add_compile_option(parser)
    add_design_option(parser)
    add_quiet_option(parser)
    parser.set_defaults(run=run)


def run(args) -> int:
    from dataclasses import replace

    from ..study import RunOptions, load_study, pick_designs, pick_scenarios
    from ..study.sil import agreement, with_exports

    if args.signals_out is not None:
        try:
            check_output_file(args.signals_out)  # before anything runs
        except UserError as error:
            raise UserError(f"--signals-out {error}") from None
    elif args.signals_design is not None or args.signals:
        raise UserError("--signals-design and --signal choose what --signals-out writes; give --signals-out FILE.csv")
    study = pick_designs(load_study(args.design).with_overrides(args.duration, args.seed, args.road_file),
                         args.designs)
    if args.sil is not None:
        study = with_exports(study, args.sil)
    scenarios = pick_scenarios(study, args.scenario)
    responses: dict | None = {} if args.signals_out is not None else None
    if responses is not None:
        present = study.designs_on(scenarios[0])
        design = args.signals_design or next((d for d in present if d != study.baseline), study.baseline)
        if design not in present:
            raise UserError(f"--signals-design: no design '{design}' runs on scenario {scenarios[0]} of "
                            f"{study.file}; designs: {', '.join(present)}")
    # a simulation of a few seconds says nothing; a longer one (a clairvoyant bound) its progress
    progress = Progress(0, label="simulate", unit="runs", quiet=args.quiet, after=PROGRESS_AFTER)
    options = RunOptions(compile=compile_choice(args), progress=progress)
    results = study.evaluate(scenarios, responses=responses, options=options)
    # the designs run from their export (--sil, or their sil key): their CasADi laws run too, to compare
    agreed = agreement(study, scenarios, replace(options, progress=None), results)
    print_warnings(results)
    if responses is not None:
        write_signals(responses[(scenarios[0], design)], args.signals or list(study.signals + study.comfort),
                      args.signals_out)
    if args.json:
        print_json({**results.to_json(), **({"sil": agreed} if agreed else {})})
    else:
        print(format_table(results))
        if agreed:
            print(format_agreement(agreed))
    return 0


def format_agreement(agreed: dict) -> str:
    """Each design run from its export (:func:`mrcontrol.study.sil.agreement`): how far its indices moved."""
    lines = ["software in the loop (each design's exported C in place of its CasADi law):"]
    for design, found in agreed.items():
        verdict = (("within" if found["agrees"] else "NOT within") + f" {found['tolerance']:g}"
                   if found["tolerance"] is not None else "single precision: reported")
        lines.append(f"{design:<16} {found['precision']} precision, {found['export']}: largest relative move of an "
                     f"index from the CasADi law's {found['largest_relative']:.3g} ({verdict})")
    return "\n".join(lines)
