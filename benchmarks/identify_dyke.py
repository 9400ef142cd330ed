"""Dyke's measured MR-damper record: the fits of mrcontrol identify beside Spencer et al.'s 1997 parameters.

Fits the modified Bouc-Wen (Spencer) model and the Bingham model to
data/dyke_mr_damper_white_noise_0-50Hz.csv (S. J. Dyke, NEES-2012-1158, DOI 10.4231/D3V11VM6X; data/README.md),
the last 30 % held out, and scores Spencer et al.'s (1997) own 14 parameters (models/dampers/spencer1997.toml)
on the same decimated record: fit and held-out rmse and nrmse, the pre-yield (|v| < 2 cm/s, held-out) error,
the time of each fit. Draws the loops of docs/figures/identify_dyke_loops.png. The numbers of docs/dampers.md
("Identification from measured records") come from

    python benchmarks/identify_dyke.py [--starts N] [--json] [--figure docs/figures/identify_dyke_loops.png]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from mrcontrol import identify
from mrcontrol.dampers import load_damper

ROOT = Path(__file__).resolve().parents[1]
RECORD = ROOT / "data/dyke_mr_damper_white_noise_0-50Hz.csv"
SPENCER_1997 = ROOT / "models/dampers/spencer1997.toml"
COLUMNS = "time=t,displacement=D:cm,command=Y,force=F"
#: The neural-network fit of the same record (for comparison only): a dual-attention LSTM, rms error 49.46 N
#: (R^2 0.9496), repository Abhay3757/PSO-Optimized-Dual-Attention-LSTM-for-MR-Damper-Force-Prediction,
#: PERFORMANCE_COMPARISON.md.
NEURAL_NETWORK_RMSE = 49.46


def run(starts: int = 1, figure: str | None = None) -> dict:
    columns = identify.parse_columns(COLUMNS, velocity="V:cm/s")
    record = identify.read_record(RECORD, columns, "V")
    rows, fits = [], {}
    for model in ("modified_bouc_wen_voltage", "bingham"):
        result = identify.identify([record], model, starts=starts)
        fits[model] = result
        rows.append({"label": f"{model}, fitted", **_errors(result.evaluation), "seconds": result.seconds,
                     "iterations": result.iterations, "substeps": result.substeps,
                     "substep_check": result.substep_check, "parameters": result.parameters,
                     "standard_errors": result.standard_errors})
    decimated = list(fits["modified_bouc_wen_voltage"].records)
    published = load_damper(SPENCER_1997)
    evaluation = identify.evaluate(published, decimated, 0.3)
    rows.append({"label": "Spencer et al. (1997) parameters", **_errors(evaluation), "seconds": None})
    if figure:
        spencer, bingham = fits["modified_bouc_wen_voltage"], fits["bingham"]
        identify.draw_loops(figure, decimated, {
            f"Spencer model, fitted\n(held-out rmse {spencer.evaluation.holdout.rmse:.0f} N)":
                spencer.evaluation.predicted,
            f"Bingham, fitted\n(held-out rmse {bingham.evaluation.holdout.rmse:.0f} N)": bingham.evaluation.predicted,
            f"Spencer et al. 1997\n(held-out rmse {evaluation.holdout.rmse:.0f} N)": evaluation.predicted,
        }, spencer.damper, 0.3, title="Dyke's record (NEES-2012-1158): measured and modelled force, "
                                      "one colour per command level", seconds=1.0)
    return {"record": str(RECORD.relative_to(ROOT)), "samples": len(record), "rate": fits["bingham"].rate,
            "holdout": 0.3, "preyield_velocity": identify.PREYIELD_VELOCITY,
            "neural_network_rmse": NEURAL_NETWORK_RMSE, "rows": rows}


def _errors(evaluation: identify.FitEvaluation) -> dict:
    return {"fit": evaluation.fit.to_json(), "holdout": evaluation.holdout.to_json(),
            "preyield": evaluation.preyield.to_json()}


def format_result(result: dict) -> str:
    lines = [f"{result['record']}: {result['samples']} rows, fitted at {result['rate']:.0f} Hz, last "
             f"{result['holdout']:g} held out; pre-yield: held-out samples with "
             f"|v| < {result['preyield_velocity']} m/s",
             "| model | fit rmse [N] | fit nrmse | held-out rmse [N] | held-out nrmse | pre-yield rmse [N] "
             "| time [s] |",
             "|---|---|---|---|---|---|---|"]
    for row in result["rows"]:
        seconds = f"{row['seconds']:.1f}" if row["seconds"] is not None else "–"
        lines.append(f"| {row['label']} | {row['fit']['rmse']:.1f} | {row['fit']['nrmse']:.3f} | "
                     f"{row['holdout']['rmse']:.1f} | {row['holdout']['nrmse']:.3f} | {row['preyield']['rmse']:.1f} | "
                     f"{seconds} |")
    lines.append(f"| neural network (dual-attention LSTM, published) | | | {result['neural_network_rmse']} | | | |")
    for row in result["rows"]:
        if "parameters" in row:
            lines.append(f"{row['label']}: " + ", ".join(f"{k} {v:.4g}" for k, v in row["parameters"].items())
                         + f"; substeps {row['substeps']}, substep check {row['substep_check']:.1e}, "
                           f"{row['iterations']} iterations")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--starts", type=int, default=1)
    parser.add_argument("--figure", help="write the loops figure (PNG)")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    result = run(args.starts, args.figure)
    print(json.dumps(result, indent=2) if args.json else format_result(result))


if __name__ == "__main__":
    main()
