"""Every design on sampled cars: the runs, their figures per car, and the statistics across the cars.

What ``mrcontrol robust`` and a design report's robustness section share. :func:`run_cars` runs
the study on each sampled car of its ``[uncertainty]`` (:meth:`~mrcontrol.study.Study.with_sample`:
the designs keep the nominal car, but those that ``redesign``), every car on the same road
realisations (the scenarios' seeds ``seed, seed + 1, ...``), the baseline too, so that every ratio
pairs a design with the baseline on the same car and road. Each task is one car and realisation
(:meth:`~mrcontrol.study.Study.evaluate`) on the run options' executor; the closed loops are kept
in the workers (:func:`mrcontrol.execution.loop_cache`), one per design for every car: a sampled
car changes the loop's inputs, not the loop (:mod:`mrcontrol.closedloop.equations`).

A car's figures (:func:`car_figures`) are, per scenario and design, each scored signal's ``rms``,
``max``, ``d_rms``, their ``_ratio`` to the baseline, each comfort signal's ``a_w``, ``vdv``,
``mtvv``, ``crest_factor`` and their ratios, and with a bound the ``achieved_fraction`` of the bound
of that car; each the mean over the realisations. :func:`statistics` gives, across the cars, the
mean, the standard deviation, the 5th and 95th percentiles, the worst (the highest: every index is
lower for a better car) and, for a ratio, the probability that the design beats the baseline
(the ratio below 1).

Examples
--------
>>> statistics([0.9, 1.1, 0.8, 1.0], ratio=True)["p_beats_baseline"]
0.5
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from .. import execution
from ..results import Evaluation
from .options import RunOptions
from .study import Study
from .uncertainty import sobol_indices

__all__ = ["STATISTICS", "car_figures", "headline", "most_influential", "run_car", "run_cars", "sensitivity",
           "statistics"]

#: what :func:`statistics` gives of each quantity
STATISTICS = ("mean", "std", "p5", "p95", "worst", "p_beats_baseline")


def headline(study: Study) -> tuple[str, str]:
    """The headline figure of a study's designs, ``(signal, index)``: the first comfort signal's
    ``a_w_ratio`` where the study scores comfort, else the first scored signal's ``rms_ratio``."""
    return (study.comfort[0], "a_w_ratio") if study.comfort else (study.signals[0], "rms_ratio")


def sensitivity(figures: Sequence[dict], keys: Sequence[str], figure: tuple[str, str],
                scenarios: Sequence[str]) -> dict[str, dict[str, dict[str, dict[str, float]]]]:
    """The first-order and total Sobol indices of each design's ``figure`` (``(signal, index)``, the
    :func:`headline`) with respect to each uncertain parameter, from the figures of the cars of
    Saltelli's design (:func:`~mrcontrol.study.uncertainty.sobol_design`, in its order):
    scenario -> design -> key -> ``{"first": S_i, "total": ST_i}``."""
    signal, index = figure
    found: dict = {}
    for scenario in scenarios:
        found[scenario] = {}
        for design in figures[0][scenario]:
            values = [car[scenario][design]["indices"][signal][index] for car in figures]
            first, total = sobol_indices(values, len(keys))
            found[scenario][design] = {key: {"first": float(f), "total": float(t)}
                                       for key, f, t in zip(keys, first, total)}
    return found


def most_influential(table: Mapping[str, Mapping[str, float]]) -> str | None:
    """The key of the highest total Sobol index in ``table`` (key -> ``{"first", "total"}``, one design's
    :func:`sensitivity`), or None where no parameter moves the figure.

    >>> most_influential({"model.body.mass": {"first": 0.1, "total": 0.2},
    ...                   "dampers.wheel.alpha_b": {"first": 0.7, "total": 0.8}})
    'dampers.wheel.alpha_b'
    """
    if not table or not any(entry["total"] > 0 for entry in table.values()):
        return None
    return max(table, key=lambda key: table[key]["total"])


def _figures(evaluation: Evaluation) -> dict[str, dict[str, dict]]:
    """scenario -> design -> ``{"indices": signal -> index -> value, "achieved_fraction": ...}`` of one run."""
    found: dict[str, dict[str, dict]] = {}
    for scenario in evaluation.scenarios:
        baseline = scenario.design(evaluation.baseline)
        designs = found[scenario.name] = {}
        for design in scenario.designs:
            table: dict[str, dict[str, float]] = {}
            for signal in design.signals.values():
                values, ratios = signal.indices.to_json(), signal.ratios.to_json()
                table[signal.name] = {**values, **{f"{index}_ratio": ratios[index] for index in values}}
            for name, figures in design.comfort.items():
                own, base = figures.to_json(), baseline.comfort[name].to_json()
                entry = table.setdefault(name, {})
                for index, value in own.items():
                    if isinstance(value, (int, float)) and not isinstance(value, bool) and index != "duration":
                        entry[index] = float(value)
                        reference = float(base[index])  # type: ignore[arg-type]
                        entry[f"{index}_ratio"] = float(value) / reference if reference else math.nan
            fraction = design.bound.achieved_fraction if design.bound is not None else None
            designs[design.name] = {"indices": table, "achieved_fraction": fraction}
    return found


def run_car(study: Study, values: Mapping[str, float], offset: int, scenarios: tuple[str, ...], scope: str,
            options: RunOptions) -> dict:
    """One sampled car (``values``: key of ``[uncertainty]`` -> value) on road realisation ``offset``:
    :func:`_figures` of its evaluation (the task a worker runs)."""
    car = study.with_sample(dict(values)).with_seed_offset(offset)
    evaluation = car.evaluate(list(scenarios), cache=execution.loop_cache(scope), options=options)
    return _figures(evaluation)


def _mean(runs: Sequence[dict]) -> dict:
    """The mean over realisations of each figure of one car, scenario and design."""
    first = runs[0]
    indices = {signal: {index: float(np.mean([run["indices"][signal][index] for run in runs]))
                        for index in table} for signal, table in first["indices"].items()}
    fractions = [run["achieved_fraction"] for run in runs]
    fraction = None if any(f is None for f in fractions) else float(np.mean(fractions))
    return {"indices": indices, "achieved_fraction": fraction}


def car_figures(runs: Sequence[dict], scenarios: Sequence[str]) -> dict[str, dict[str, dict]]:
    """scenario -> design -> the mean over realisations (``runs``: :func:`run_car` of one car, realisation by
    realisation) of each figure."""
    return {scenario: {design: _mean([run[scenario][design] for run in runs]) for design in runs[0][scenario]}
            for scenario in scenarios}


def run_cars(study: Study, cars: Sequence[Mapping[str, float]], scenarios: Sequence[str] | None = None,
             realisations: int = 1, options: RunOptions | None = None, scope: str | None = None
             ) -> list[dict[str, dict[str, dict]]]:
    """Every design of ``study`` on each of ``cars``, on ``realisations`` road realisations of each scenario
    (default all): per car, :func:`car_figures`. Every car and realisation is a task on ``options``' executor;
    the loops are kept in each worker under ``scope`` (default: the study's file and digest)."""
    options = options or RunOptions()
    chosen = tuple(scenarios or study.scenarios)
    scope = scope or f"robust:{study.file}:{study.digest()}"
    worker = options.for_tasks()
    counts = {name: realisations if study.scenarios[name].random else 1 for name in chosen}
    offsets = range(max(counts.values()) if counts else 1)
    arguments = [(study, dict(car), offset, tuple(n for n in chosen if offset < counts[n]), scope, worker)
                 for car in cars for offset in offsets]
    results = execution.run_tasks(run_car, arguments, options.executor, options.progress, options.journal)
    per_car = []
    for number in range(len(cars)):
        runs = results[number * len(offsets): (number + 1) * len(offsets)]
        per_car.append({name: car_figures([run for run in runs if name in run], [name])[name] for name in chosen})
    return per_car


def statistics(values: Sequence[float], ratio: bool = False) -> dict[str, float | None]:
    """:data:`STATISTICS` of ``values`` across the cars (``p_beats_baseline`` of a ratio only: the
    share below 1; the standard deviation of the cars, ``ddof = 1``; percentiles linear between cars)."""
    array = np.asarray([v for v in values if v is not None], float)
    if not array.size:
        return dict.fromkeys(STATISTICS)
    found: dict[str, float | None] = {
        "mean": float(np.mean(array)), "std": float(np.std(array, ddof=1)) if array.size > 1 else 0.0,
        "p5": float(np.percentile(array, 5)), "p95": float(np.percentile(array, 95)), "worst": float(np.max(array)),
        "p_beats_baseline": float(np.mean(array < 1.0)) if ratio else None}
    return found
