"""``mrcontrol damper-score DAMPER.toml RECORD.csv [...] --columns ...``: a damper file scored on measured records.

Any damper parameter file (identified or published), driven by each record's measured
displacement and command, is simulated over the whole record and its force scored against
the measured one: rmse (N), nrmse (rmse / std of the measured force) and the pre-yield rmse
(stroke velocity below 2 cm/s), each record apart. Nothing of the damper is fitted; the
initial ``y - x`` of a modified Bouc-Wen model is estimated on each record unless
``--initial rest`` (mrcontrol.identify.validate). The records are read as ``mrcontrol
identify`` reads them (the same ``--columns`` and ``--velocity``) and decimated to the same
rate, so that the file ``identify --out`` wrote scores here what ``identify --validate`` said.
"""

from __future__ import annotations

from . import print_json
from .identify import FIT_RATE

__all__ = ["add_parser", "run"]


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser(
        "damper-score", help="score a damper file on measured records (rmse, nrmse, pre-yield rmse)",
        description="Simulate a damper parameter file along measured records of displacement, command and force "
                    "and score its force: rmse in N, nrmse = rmse / std of the measured force, and the rmse of the "
                    "pre-yield samples (|v| < 2 cm/s), each record apart. Nothing is fitted.")
    parser.add_argument("damper", help="damper parameter file (TOML, models/dampers/ or written by identify --out)")
    parser.add_argument("data", nargs="+", help="CSV record(s): a header row of column names, then numbers")
    parser.add_argument("--columns", required=True, metavar="SPEC",
                        help="QUANTITY=COLUMN[:UNIT],... for time, displacement, command and force, as identify "
                             "takes them, e.g. time=t,displacement=D:cm,command=Y,force=F")
    parser.add_argument("--velocity", metavar="COLUMN[:UNIT]",
                        help="the stroke velocity column (default: the derivative of the displacement)")
    parser.add_argument("--rate", type=float, default=FIT_RATE, metavar="HZ",
                        help=f"sample rate the records are decimated to (default {FIT_RATE:g} Hz, identify's)")
    parser.add_argument("--initial", choices=("estimated", "rest"), default="estimated",
                        help="the initial y - x of a modified Bouc-Wen model: estimated on each record by least "
                             "squares (default) or at rest")
    parser.add_argument("--split", metavar="band[:HZ]|amplitude[:M]",
                        help="score only the half-cycles of the stroke at or above HZ or M (identify --split's "
                             "scored part), the initial y - x estimated on those below")
    parser.add_argument("--json", action="store_true", help="print JSON")
    parser.set_defaults(run=run)


def run(args) -> int:
    from .. import identify
    from ..dampers import load_damper

    damper = load_damper(args.damper)
    columns = identify.parse_columns(args.columns, args.velocity)
    records = [identify.read_record(path, columns, damper.command_unit, varying_command=False) for path in args.data]
    split = identify.parse_split(args.split) if args.split else None
    scores = [identify.score_record(damper, record, args.rate, initial=args.initial, split=split)
              for record in records]
    if args.json:
        print_json({"damper": args.damper, "model": damper.name, "records": [score.to_json() for score in scores]})
        return 0
    print(f"{args.damper} ({damper.name}), not fitted; pre-yield: |v| < {identify.PREYIELD_VELOCITY:g} m/s")
    if split is not None:
        print(f"scored: the half-cycles at or above the split ({args.split}); 'below': those under it")
    print(f"{'rmse [N]':>10} {'nrmse':>8} {'pre-yield rmse [N]':>19} {'samples':>8} {'rate [Hz]':>10}  record")
    for score in scores:
        print(f"{score.errors.rmse:>10.2f} {score.errors.nrmse:>8.4f} {score.preyield.rmse:>19.2f} "
              f"{score.errors.samples:>8} {score.rate:>10.1f}  {score.file}")
        if score.split is not None and score.lower is not None:
            print(f"{score.lower.rmse:>10.2f} {score.lower.nrmse:>8.4f} {'':>19} {score.lower.samples:>8} "
                  f"{'':>10}  below {score.split['threshold']:.4g} {score.split['unit']} (the split's lower part)")
    return 0
