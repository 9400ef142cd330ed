"""A fair data-driven baseline for the damper models (issue 27 item 5): one split, one set of inputs, one score.

Dyke's ``ranran_50`` record (data/dyke_mr_damper_white_noise_0-50Hz.csv, 74 068 rows at 3005 Hz; data/README.md)
is split in time order 70/15/15 as the published dual-attention LSTM split it (its repository
``Abhay3757/PSO-Optimized-Dual-Attention-LSTM-for-MR-Damper-Force-Prediction``: 49.46 N rms on its last 15 %):
the first 70 % to fit, the next 15 % to choose (the network's epochs), the last 15 % to score. On it:

- **a feed-forward network** (scikit-learn's ``MLPRegressor``; no deep-learning framework) on the LSTM's inputs:
  displacement, actuator acceleration, voltage and velocity (``D, A, Y, V``) over a window of the last 20 samples,
  standardised on the fitting part; its epochs chosen by the error on the choosing part (the weights of the best
  epoch kept); and the same network without the actuator acceleration ``A``, which no car's ECU has;
- **the grey boxes** (``identify --residual N``, :mod:`mrcontrol.identify.residual`): the fitted modified Bouc-Wen
  model plus a residual network of 4, 8 or 16 ``tanh`` units of its stroke, velocity, lagged command and
  hysteretic state, fitted on the same first 70 %; the size to take is the one of least error on the choosing part;
- **the physical models** of ``mrcontrol identify``: the modified Bouc-Wen model with voltage dependence and the
  Bingham model, fitted on the first 70 % (``holdout = 0.3``, decimated to the fit's rate, as ``identify`` does),
  then run over the whole record from its start (a causal model: its state carried) and scored at the record's
  own samples of the last 15 %; and Spencer et al.'s (1997) published parameters, run the same way.

Each is scored by the rms and the nrmse (rms / std of the measured force) of the force error on the choosing and
the scoring parts. What is compared is what runs where: the physical models run inside the compiled closed loop
and its inverse map; the networks need the last 20 samples of four signals at 3 kHz, and have no state a
controller could invert.

    python benchmarks/identify_baselines.py [--json OUT] [--hidden 64,64] [--epochs 60]

The table of docs/dampers.md ("A fair data-driven baseline") was made with it. Needs scikit-learn
(``pip install -e ".[baselines]"``; not a dependency of the package).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from mrcontrol import identify, library
from mrcontrol.dampers import load_damper

RECORD = library.records.path("dyke_mr_damper_white_noise_0-50Hz")
#: the published LSTM's rms error on the last 15 % (its PERFORMANCE_COMPARISON.md)
LSTM_RMSE = 49.46
#: the time-ordered split: fit, choose, score
SPLIT = (0.70, 0.15, 0.15)
WINDOW = 20
#: the grey boxes' hidden units (the one of least error on the choosing part is the one to take)
GREY_BOX_UNITS = (4, 8, 16)


def _columns() -> dict[str, np.ndarray]:
    """The record's columns in SI (displacement m, velocity m/s; acceleration as printed, unscaled)."""
    names = Path(RECORD).read_text().splitlines()[0].replace('"', "").rstrip(",").split(",")
    table = np.genfromtxt(RECORD, delimiter=",", skip_header=1, usecols=[names.index(n) for n in
                                                                         ("t", "A", "D", "Y", "V", "F")])
    t, a, d, y, v, f = table.T
    return {"t": t, "A": a, "D": d / 100.0, "Y": y, "V": v / 100.0, "F": f}


def _parts(count: int) -> tuple[slice, slice, slice]:
    first = int(round(SPLIT[0] * count))
    second = first + int(round(SPLIT[1] * count))
    return slice(0, first), slice(first, second), slice(second, count)


def _errors(predicted: np.ndarray, measured: np.ndarray) -> dict:
    rmse = float(np.sqrt(np.mean((predicted - measured) ** 2)))
    return {"rmse": rmse, "nrmse": rmse / float(np.std(measured))}


def network(columns: dict, inputs: tuple[str, ...], hidden: tuple[int, ...], epochs: int, seed: int = 0) -> dict:
    """The windowed feed-forward network on ``inputs``, fitted on the first 70 %, its epoch chosen on the next 15 %."""
    from sklearn.neural_network import MLPRegressor

    signals = np.column_stack([columns[name] for name in inputs])
    count = len(signals)
    fit, choose, score = _parts(count)
    mean, spread = signals[fit].mean(axis=0), signals[fit].std(axis=0)
    scaled = (signals - mean) / spread
    # row k: the inputs at samples k - WINDOW + 1 .. k (the first WINDOW - 1 rows have no full window: dropped)
    windows = np.lib.stride_tricks.sliding_window_view(scaled, (WINDOW, len(inputs)))[:, 0].reshape(
        count - WINDOW + 1, -1)
    force = columns["F"][WINDOW - 1:]
    force_mean, force_spread = force[: fit.stop - WINDOW + 1].mean(), force[: fit.stop - WINDOW + 1].std()
    rows = {name: slice(max(0, part.start - WINDOW + 1), part.stop - WINDOW + 1)
            for name, part in (("fit", fit), ("choose", choose), ("score", score))}
    model = MLPRegressor(hidden_layer_sizes=hidden, alpha=1e-4, batch_size=256, learning_rate_init=1e-3,
                         random_state=seed, max_iter=1, warm_start=True, shuffle=True)
    target = (force - force_mean) / force_spread
    best, kept, started = np.inf, None, time.perf_counter()
    import warnings

    from sklearn.exceptions import ConvergenceWarning

    for _ in range(epochs):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ConvergenceWarning)
            model.fit(windows[rows["fit"]], target[rows["fit"]])
        chosen = _errors(model.predict(windows[rows["choose"]]) * force_spread + force_mean,
                         force[rows["choose"]])["rmse"]
        if chosen < best:
            best, kept = chosen, ([w.copy() for w in model.coefs_], [b.copy() for b in model.intercepts_])
    model.coefs_, model.intercepts_ = kept
    predicted = model.predict(windows) * force_spread + force_mean
    return {"label": f"feed-forward network {hidden}, inputs {', '.join(inputs)} x {WINDOW} samples",
            "choose": _errors(predicted[rows["choose"]], force[rows["choose"]]),
            "score": _errors(predicted[rows["score"]], force[rows["score"]]), "seconds": time.perf_counter() - started,
            "parameters": int(sum(w.size for w in model.coefs_) + sum(b.size for b in model.intercepts_))}


def physical(columns: dict) -> list[dict]:
    """The identified models, fitted on the first 70 %, and Spencer et al.'s 1997 parameters, run over the whole
    record and scored at its samples of the two other parts."""
    parsed = identify.parse_columns("time=t,displacement=D:cm,command=Y,force=F", velocity="V:cm/s")
    record = identify.read_record(RECORD, parsed, "V")
    _, choose, score = _parts(len(record.time))
    rows = []
    dampers = []
    offsets = {}
    for model in ("modified_bouc_wen_voltage", "bingham"):
        result = identify.identify([record], model, holdout=1.0 - SPLIT[0])
        dampers.append((f"{model}, fitted on the first 70 %", result.damper, result.seconds))
        offsets[id(result.damper)] = result.offsets[0]
        if model != "modified_bouc_wen_voltage":
            continue
        for hidden in GREY_BOX_UNITS:   # the grey box: the same physical fit plus a residual on the same samples
            fit = identify.fit_residual(result.damper, list(result.records), list(result.masks[0]), hidden,
                                        offsets=result.offsets, substeps=result.substeps)
            dampers.append((f"grey box: {model} + {hidden} tanh units of {', '.join(fit.inputs)}, fitted on the "
                            f"first 70 % ({hidden * (len(fit.inputs) + 2) + 1} weights)", fit.damper,
                            result.seconds + fit.seconds))
            offsets[id(fit.damper)] = result.offsets[0]
    dampers.append(("modified Bouc-Wen, Spencer et al. (1997) parameters",
                    load_damper(library.dampers.path("spencer1997")), None))
    for label, damper, seconds in dampers:
        predicted = identify.simulate(damper, record, offset=offsets.get(id(damper), 0.0))
        rows.append({"label": label, "choose": _errors(predicted[choose], record.force[choose]),
                     "score": _errors(predicted[score], record.force[score]), "seconds": seconds})
    return rows


def run(hidden: tuple[int, ...], epochs: int) -> dict:
    columns = _columns()
    rows = physical(columns)
    rows.append(network(columns, ("D", "A", "Y", "V"), hidden, epochs))
    rows.append(network(columns, ("D", "Y", "V"), hidden, epochs))
    return {"record": "data/dyke_mr_damper_white_noise_0-50Hz.csv", "samples": len(columns["t"]), "split": SPLIT,
            "window": WINDOW, "lstm_rmse": LSTM_RMSE, "rows": rows}


def format_result(result: dict) -> str:
    lines = [f"{result['record']}: {result['samples']} rows; split {result['split']} in time order "
             "(fit, choose, score)",
             "| model | choose rmse [N] | choose nrmse | score rmse [N] | score nrmse | time [s] |",
             "|---|---|---|---|---|---|"]
    for row in result["rows"]:
        seconds = f"{row['seconds']:.0f}" if row.get("seconds") is not None else "-"
        lines.append(f"| {row['label']} | {row['choose']['rmse']:.1f} | {row['choose']['nrmse']:.3f} | "
                     f"{row['score']['rmse']:.1f} | {row['score']['nrmse']:.3f} | {seconds} |")
    lines.append(f"| dual-attention LSTM (published, its own run) | | | {result['lstm_rmse']} | | |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", help="write the results here")
    parser.add_argument("--hidden", default="64,64", help="the network's hidden layers (default 64,64)")
    parser.add_argument("--epochs", type=int, default=60, help="epochs, the best on the choosing part kept")
    args = parser.parse_args()
    result = run(tuple(int(n) for n in args.hidden.split(",")), args.epochs)
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=2))
    print(format_result(result))


if __name__ == "__main__":
    main()
