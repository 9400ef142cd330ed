"""``mrcontrol identify DATA.csv --model MODEL --columns ...``: fit a damper model to measured records.

The model, driven by the measured displacement and command, is fitted to the measured
force (CasADi + IPOPT, mrcontrol.identify); the last ``--holdout`` fraction of each record
is not fitted and is scored apart, or (``--split``) the half-cycles of the stroke above a
frequency or an amplitude. ``--validate`` records are scored, never fitted, each apart.
``--out`` writes a damper parameter file that ``mrcontrol damper``, ``simulate`` and
``report`` read like the others.
"""

from __future__ import annotations

import datetime
import shlex
from pathlib import Path

from . import print_json
from ..errors import UserError
from .sweep import check_output

__all__ = ["FIT_RATE", "MODELS", "add_parser", "command_line", "run"]

# The parser is built without CasADi (`mrcontrol --help` stays light): these mirror mrcontrol.identify's
# FITTED and FIT_RATE (tests/test_identify.py checks that they agree).
MODELS = ("bingham", "bouc_wen", "modified_bouc_wen_current", "modified_bouc_wen_voltage")
FIT_RATE = 1000.0


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser(
        "identify", help="fit a damper model to measured records (displacement, command, force)",
        description="Fit the parameters of a damper model to one or more measured records by minimising the "
                    "error of the force simulated from the measured displacement and command (CasADi, IPOPT). "
                    "Prints the parameters, the fit and held-out errors (rmse in N, nrmse = rmse / std of the "
                    "measured force) and the time taken.")
    parser.add_argument("data", nargs="+", help="CSV record(s): a header row of column names, then numbers")
    parser.add_argument("--model", required=True, choices=MODELS,
                        help="the damper model to fit (a 'model =' of the damper files)")
    parser.add_argument("--columns", required=True, metavar="SPEC",
                        help="QUANTITY=COLUMN[:UNIT],... for time, displacement, command and force, e.g. "
                             "time=t,displacement=D:cm,command=Y,force=F (no unit: SI; the command: the model's unit)")
    parser.add_argument("--velocity", metavar="COLUMN[:UNIT]",
                        help="the stroke velocity column (default: the derivative of the displacement)")
    parser.add_argument("--holdout", type=float, default=None, metavar="FRACTION",
                        help="the last fraction of each record, not fitted, scored apart (default 0.3; "
                             "not with --split)")
    parser.add_argument("--split", metavar="band[:HZ]|amplitude[:M]",
                        help="fit the samples of the stroke's half-cycles (between two reversals) below HZ (their "
                             "frequency, 1 / twice their duration) or M (their amplitude, half their range, in m) "
                             "and score the others, instead of --holdout (default threshold: the samples' median)")
    parser.add_argument("--validate", action="append", default=[], metavar="FILE.csv",
                        help="a record scored with the fitted damper, never fitted (the same --columns; "
                             "repeatable: each is reported apart)")
    parser.add_argument("--initial", choices=("estimated", "rest"), default="estimated",
                        help="the validation records' initial y - x of the modified Bouc-Wen model: estimated on "
                             "each record by least squares (default) or at rest")
    parser.add_argument("--bootstrap", type=int, default=0, metavar="N",
                        help="refit N block-bootstrap resamples for parameter intervals, written in --out's notes "
                             "where [uncertainty] from_standard_errors reads them (default 0: none)")
    parser.add_argument("--blocks", type=int, default=None, metavar="N",
                        help="the bootstrap's contiguous blocks per record (default 20)")
    parser.add_argument("--residual", type=int, default=0, metavar="N",
                        help="the grey box: after the physical fit, fit a network of N tanh units of the stroke, "
                             "velocity, command and the model's bounded states to its force error on the same "
                             "samples, and score the sum beside it; --out writes it (model = 'grey_box', "
                             "docs/dampers.md)")
    parser.add_argument("--start", metavar="DAMPER.toml",
                        help="damper file to start from (default: the model's file in models/dampers/, "
                             "spencer1997.toml for modified_bouc_wen_voltage; docs/dampers.md)")
    parser.add_argument("--starts", type=int, default=1, metavar="N",
                        help="starts tried (the start, then N-1 with the Bouc-Wen shape and time constant drawn "
                             "within a factor 3); the best fit is kept (default 1)")
    parser.add_argument("--rate", type=float, default=FIT_RATE, metavar="HZ",
                        help=f"sample rate the records are decimated to (default {FIT_RATE:g} Hz)")
    parser.add_argument("--out", metavar="DAMPER.toml", help="write the fitted damper parameter file")
    parser.add_argument("--plot", metavar="FIT.png",
                        help="draw the measured and fitted force against displacement and velocity (held-out part)")
    parser.add_argument("--json", action="store_true", help="print JSON")
    parser.set_defaults(run=run)


def command_line(args) -> str:
    """The command as the written file records it."""
    words = ["mrcontrol", "identify", *args.data, "--model", args.model, "--columns", args.columns]
    if args.velocity:
        words += ["--velocity", args.velocity]
    if args.split:
        words += ["--split", args.split]
    else:
        words += ["--holdout", f"{_holdout(args):g}"]
    for path in args.validate:
        words += ["--validate", path]
    if args.validate and args.initial != "estimated":
        words += ["--initial", args.initial]
    if args.bootstrap:
        words += ["--bootstrap", str(args.bootstrap)]
    if args.blocks is not None:
        words += ["--blocks", str(args.blocks)]
    if args.residual:
        words += ["--residual", str(args.residual)]
    for option in ("start", "out", "plot"):
        if getattr(args, option):
            words += [f"--{option}", getattr(args, option)]
    if args.starts != 1:
        words += ["--starts", str(args.starts)]
    if args.rate != FIT_RATE:
        words += ["--rate", f"{args.rate:g}"]
    return shlex.join(words)


def _holdout(args) -> float:
    """``--holdout`` (0.3 if not given; 0 with ``--split``)."""
    if args.holdout is None:
        return 0.0 if args.split else 0.3
    return args.holdout


def run(args) -> int:
    from .. import identify
    from ..dampers import MODELS as DAMPER_MODELS, load_damper

    if args.residual < 0:
        raise UserError(f"--residual: expected a number of hidden units (0: none), got {args.residual}")
    if args.split and args.holdout is not None:
        raise UserError("--split: scores the split's upper part, give either --split or --holdout")
    if args.out:
        check_output("--out", args.out)    # before the fit runs
    if args.plot:
        check_output("--plot", args.plot, figure=True)
    split = identify.parse_split(args.split) if args.split else None
    columns = identify.parse_columns(args.columns, args.velocity)
    command_unit = DAMPER_MODELS[args.model][2]
    records = [identify.read_record(path, columns, command_unit) for path in args.data]
    checks = [identify.read_record(path, columns, command_unit, varying_command=False) for path in args.validate]
    start = load_damper(args.start) if args.start else None
    if start is not None and start.name != args.model:
        raise UserError(f"--start: {args.start} is a '{start.name}' damper, expected model '{args.model}'")
    result = identify.identify(records, args.model, start=start, holdout=_holdout(args), rate=args.rate,
                               starts=args.starts, split=split, bootstrap=args.bootstrap, blocks=args.blocks)
    scores = identify.validate(result, checks, rate=args.rate, initial=args.initial)
    grey = _grey_box(result, checks, args) if args.residual else None
    if args.out:
        date = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC")
        source = ("Identified by mrcontrol identify on " + date + " from "
                  + "; ".join(args.data) + ". Command: "
                  + command_line(args))
        identify.write_damper_file(args.out, result, source, command_line(args), date, scores, grey)
    if args.plot:
        title = f"{args.model} fitted to {', '.join(Path(p).name for p in args.data)}"
        if result.split is not None:
            part = result.split
            value, unit = (part["threshold"] * 1e3, "mm") if part["unit"] == "m" else (part["threshold"], "Hz")
            title += f"\nscored, not fitted: the half-cycles at or above {value:.4g} {unit} ({part['quantity']})"
        predictions = {"fitted": result.evaluation.predicted}
        if grey is not None:
            predictions["grey box"] = grey.evaluation.predicted
        identify.draw_loops(args.plot, result.records, predictions, result.damper,
                            result.holdout, title=title, scored=result.masks[1] if result.split is not None else None,
                            validation=scores)
    if args.json:
        print_json({**result.to_json(), "validation": [score.to_json() for score in scores],
                    **({"residual": grey.to_json()} if grey is not None else {})})
        return 0
    print(_table(result, scores, grey))
    if args.out:
        print(f"wrote {args.out}")
    return 0


def _grey_box(result, checks, args):
    """The residual fitted on ``result``'s physical model, scored on its samples and the validation records."""
    import dataclasses

    from .. import identify

    fit = identify.fit_residual(result.damper, list(result.records), list(result.masks[0]), args.residual,
                                offsets=result.offsets, substeps=result.substeps)
    predicted = tuple(identify.simulate(fit.damper, record, result.substeps, offset)
                      for record, offset in zip(result.records, result.offsets))
    evaluation = identify.score(list(result.records), predicted, masks=(list(result.masks[0]), list(result.masks[1])))
    grey = dataclasses.replace(result, damper=fit.damper)
    validation = tuple(identify.validate(grey, checks, rate=args.rate, initial=args.initial))
    return identify.GreyBox(fit, evaluation, validation)


def _table(result, scores=(), grey=None) -> str:
    from .. import identify

    evaluation = result.evaluation
    lines = [f"{result.model}: {sum(len(r) for r in result.records)} samples at {result.rate:.0f} Hz, "
             f"{result.iterations} IPOPT iterations, {result.seconds:.1f} s"]
    if result.split is not None:
        lines.append(f"held out: {identify.held_out_text(result)}")
    boot = result.bootstrap
    lines.append(f"{'parameter':>16} {'value':>14} {'std error':>12}" + (f" {'bootstrap':>12} {'interval':>27}"
                                                                          if boot else "") + "  unit")
    for name, value in result.parameters.items():
        unit = identify.parameter_unit(result.damper, name)
        error = f"{result.standard_errors[name]:>12.4g}" if name in result.fitted else f"{'held':>12}"
        if boot:
            low, high = boot.intervals[name] if name in result.fitted else (None, None)
            error += (f" {boot.standard_errors[name]:>12.4g} {f'[{low:.4g}, {high:.4g}]':>27}" if low is not None
                      else f" {'':>12} {'':>27}")
        lines.append(f"{name:>16} {value:>14.6g} {error}  {unit}")
    lines.append(f"{'':>16} {'rmse [N]':>14} {'nrmse':>12} {'pre-yield rmse [N]':>19}")
    lines += _error_lines(evaluation, scores)
    if grey is not None:
        fit = grey.fit
        lines.append(f"grey box: the model above plus {fit.hidden} tanh units of {', '.join(fit.inputs)} "
                     f"({fit.evaluations} evaluations, {fit.seconds:.1f} s; at most "
                     f"{fit.network.residual_bound():.4g} N added)")
        lines += _error_lines(grey.evaluation, grey.validation)
    return "\n".join(lines)


def _error_lines(evaluation, scores) -> list[str]:
    """The fit, held-out and pre-yield errors of a fit's evaluation, then each validation record's."""
    from .. import identify

    lines = [f"{label:>16} {errors.rmse:>14.2f} {errors.nrmse:>12.4f}"
             for label, errors in (("fit", evaluation.fit), ("holdout", evaluation.holdout),
                                   (f"pre-yield (<{identify.PREYIELD_VELOCITY:g} m/s)", evaluation.preyield))]
    return lines + [f"{'validation':>16} {score.errors.rmse:>14.2f} {score.errors.nrmse:>12.4f} "
                    f"{score.preyield.rmse:>19.2f}  {score.file} (not fitted)" for score in scores]
