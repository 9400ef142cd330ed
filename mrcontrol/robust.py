"""Every design on sampled cars: robustness statistics and Sobol sensitivity (``mrcontrol robust``).

A design file's ``[uncertainty]`` (:mod:`mrcontrol.study.uncertainty`) gives the spread of model and
damper parameters. :func:`robust` draws ``samples`` cars from it (``sobol``, ``lhs`` or ``random``
points of the unit hypercube through each parameter's inverse distribution function, seeded), runs
every design on every car on the same road realisations, the baseline too, so that the ratios stay
paired by car and road (:func:`mrcontrol.study.robustness.run_cars`), and gives each car's figures
and, per design and index, the mean, standard deviation, 5th and 95th percentiles, worst case and
probability of beating the baseline across the cars.

The controllers are designed on the nominal car and keep that design on every sampled car (a
design with ``redesign = true`` is designed again on each). A clairvoyant bound is solved on every
sampled car only with ``bounds=True`` (each design's achieved fraction then pairs it with its own
car's bound); without, the bounds are left out.

``sobol=True`` draws Saltelli's design instead (``samples`` base points: ``samples (d + 2)`` cars
for ``d`` parameters, :func:`mrcontrol.study.uncertainty.sobol_design`) and gives each design's
first-order and total Sobol indices of its headline figure (the first comfort signal's a_w ratio,
else the first scored signal's rms ratio; :func:`mrcontrol.study.robustness.headline`) with respect
to each uncertain parameter; the statistics are then those of the ``2 samples`` independent cars
(Saltelli's ``A`` and ``B``).

Examples
--------
>>> from mrcontrol.study import load_study
>>> robust(load_study("designs/benchmark_quarter_skyhook.toml"), 4)
Traceback (most recent call last):
...
mrcontrol.errors.UserError: designs/benchmark_quarter_skyhook.toml has no [uncertainty]: nothing to sample ...
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

from .errors import UserError
from .limits import TASK_BYTES, check_count
from .study import RunOptions, Study, pick_scenarios
from .study.robustness import STATISTICS, headline, most_influential, run_cars, sensitivity, statistics
from .study.uncertainty import METHODS, sobol_design, unit_samples
from .tables import write_rows

__all__ = ["RobustResult", "format_summary", "robust", "rows_of", "write_table"]


@dataclass(frozen=True)
class RobustResult:
    """What :func:`robust` found (:meth:`to_json`: ``mrcontrol robust --json``)."""

    file: str
    baseline: str
    scenarios: tuple[str, ...]
    keys: tuple[str, ...]
    #: each car: key -> value
    cars: tuple[dict, ...]
    #: each car: scenario -> design -> {"indices": signal -> index -> value, "achieved_fraction": ...}
    figures: tuple[dict, ...]
    method: str
    seed: int
    realisations: int
    headline: tuple[str, str]
    #: scenario -> design -> signal -> index -> statistics
    summary: dict
    #: scenario -> design -> key -> {"first": S_i, "total": ST_i} (with sobol)
    sensitivity: dict = field(default_factory=dict)
    seconds: float = 0.0

    def to_json(self) -> dict:
        samples = [{"parameters": dict(car), "scenario": scenario,
                    "designs": [{"name": name, "indices": entry["indices"],
                                 **({"achieved_fraction": entry["achieved_fraction"]}
                                    if entry["achieved_fraction"] is not None else {})}
                                for name, entry in figures[scenario].items()]}
                   for car, figures in zip(self.cars, self.figures) for scenario in self.scenarios]
        summary = {"method": self.method, "seed": self.seed, "samples": len(self.cars),
                   "realisations": self.realisations, "baseline": self.baseline,
                   "headline": f"{self.headline[0]}.{self.headline[1]}",
                   "scenarios": [{"name": scenario,
                                  "designs": [{"name": design, "indices": indices,
                                               **({"sensitivity": self.sensitivity[scenario][design]}
                                                  if self.sensitivity else {}),
                                               **({"most_influential": self.most_influential(scenario, design)}
                                                  if self.sensitivity else {})}
                                              for design, indices in self.summary[scenario].items()]}
                                 for scenario in self.scenarios]}
        return {"file": self.file, "samples": samples, "summary": summary, "seconds": self.seconds}

    def most_influential(self, scenario: str, design: str) -> str | None:
        """The uncertain parameter of the highest total Sobol index of ``design``'s headline figure."""
        return most_influential(self.sensitivity.get(scenario, {}).get(design, {}))

    def headline_values(self, scenario: str, design: str) -> list[float]:
        """The headline figure of ``design`` on each car."""
        signal, index = self.headline
        return [figures[scenario][design]["indices"][signal][index] for figures in self.figures]


def _summary(study: Study, figures: Sequence[dict], scenarios: Sequence[str]) -> dict:
    summary: dict = {}
    for scenario in scenarios:
        summary[scenario] = {}
        for design, entry in figures[0][scenario].items():
            table: dict = {}
            for signal, indices in entry["indices"].items():
                table[signal] = {index: statistics([car[scenario][design]["indices"][signal][index] for car in figures],
                                                   ratio=index.endswith("_ratio"))
                                 for index in indices}
            if entry["achieved_fraction"] is not None or any(car[scenario][design]["achieved_fraction"] is not None
                                                             for car in figures):
                values = [car[scenario][design]["achieved_fraction"] for car in figures]
                table["achieved_fraction"] = {k: v for k, v in statistics(values).items() if k != "p_beats_baseline"}
            summary[scenario][design] = table
    return summary


def robust(study: Study, samples: int, method: str = "sobol", seed: int = 0, scenarios: Sequence[str] | None = None,
           *, realisations: int = 1, bounds: bool = False, sobol: bool = False, designs: Sequence[str] | None = None,
           options: RunOptions | None = None) -> RobustResult:
    """Run every design of ``study`` on ``samples`` cars drawn from its ``[uncertainty]`` (module docstring).

    Parameters
    ----------
    study : Study
        With an ``[uncertainty]``.
    samples : int
        Sampled cars (with ``sobol``: Saltelli's base points, ``samples (d + 2)`` cars).
    method : {"sobol", "lhs", "random"}
        How the unit hypercube is sampled.
    seed : int
        Of the sampling (the same seed gives the same cars).
    scenarios : sequence of str, optional
        Default: all.
    realisations : int
        Road realisations per scenario (seeds ``seed, seed + 1, ...`` of each scenario), the same on
        every car.
    bounds : bool
        Solve the study's clairvoyant bounds on every car (default: leave them out).
    sobol : bool
        Give the Sobol indices of each design's headline figure.
    designs : sequence of str, optional
        Only these (and the baseline).
    options : RunOptions, optional
        ``compile``, ``duration``, the ``executor`` every car and realisation runs on, ``progress``.
    """
    started = time.monotonic()
    options = options or RunOptions()
    if not study.uncertainty:
        raise UserError(f"{study.file} has no [uncertainty]: nothing to sample (docs/robustness.md)")
    if method not in METHODS:
        raise UserError(f"expected one of {', '.join(METHODS)}, got {method!r}", parameter="method")
    check_count("sampled cars", samples, TASK_BYTES, parameter="samples")
    chosen = tuple(pick_scenarios(study, list(scenarios) if scenarios else None))
    kept = [name for name in study.designs if study.designs[name].runner.is_law] if not bounds else None
    if designs:
        for name in designs:
            if name not in study.designs:
                raise UserError(f"{study.file}: no design '{name}'; designs: {', '.join(study.designs)}")
        kept = [name for name in designs if bounds or study.designs[name].runner.is_law]
    if kept is not None:
        study = study.only(kept)
        if not bounds:
            leftover = study.bounds()
            if leftover:
                raise UserError(f"{study.file}: design '{leftover[0]}' is a bound that another design needs; "
                                f"give --bounds", parameter="bounds")
    dimension = len(study.uncertainty.parameters)
    points = sobol_design(samples, dimension, method, seed) if sobol else unit_samples(samples, dimension, method, seed)
    check_count("sampled cars", len(points), TASK_BYTES, parameter="samples")
    cars = study.uncertainty.values(points)
    for car in cars:   # every car made before anything runs: a bad sample is said at once
        study.with_sample(car)
    figures = run_cars(study, cars, chosen, realisations, options)
    independent = figures[: 2 * samples] if sobol else figures
    result = RobustResult(str(study.file), study.baseline, chosen, study.uncertainty.keys, tuple(cars),
                          tuple(figures), method, seed, realisations, headline(study),
                          _summary(study, independent, chosen))
    found = sensitivity(figures, study.uncertainty.keys, result.headline, chosen) if sobol else {}
    return replace(result, sensitivity=found, seconds=time.monotonic() - started)


def rows_of(result: RobustResult) -> list[dict]:
    """One row per car, scenario and design: ``sample``, each uncertain parameter, ``scenario``, ``design``,
    then ``<signal>.<index>`` of every figure and ``achieved_fraction``."""
    rows = []
    for number, (car, figures) in enumerate(zip(result.cars, result.figures)):
        for scenario in result.scenarios:
            for design, entry in figures[scenario].items():
                row: dict = {"sample": number, **car, "scenario": scenario, "design": design}
                for signal, indices in entry["indices"].items():
                    row.update({f"{signal}.{index}": value for index, value in indices.items()})
                if entry["achieved_fraction"] is not None:
                    row["achieved_fraction"] = entry["achieved_fraction"]
                rows.append(row)
    return rows


def write_table(result: RobustResult, path: str | Path) -> None:
    """:func:`rows_of` as CSV, or as Parquet for a ``.parquet`` path (the same columns; needs pyarrow,
    :func:`mrcontrol.tables.write_rows`), written whole or not at all."""
    write_rows(rows_of(result), path)


def format_summary(result: RobustResult) -> str:
    """The statistics of each design's rms and a_w ratios as text: one table per scenario."""
    lines = []
    for scenario in result.scenarios:
        lines.append(f"scenario {scenario}: {len(result.cars)} cars ({result.method}, seed {result.seed}), "
                     f"ratios to {result.baseline} on the same car and road")
        lines.append(f"{'design':<16} {'ratio':<34} " + " ".join(f"{name:>9}" for name in STATISTICS))
        for design, table in result.summary[scenario].items():
            if design == result.baseline:
                continue
            for signal, indices in table.items():
                if signal == "achieved_fraction":
                    continue
                for index, stats in indices.items():
                    if index not in ("rms_ratio", "a_w_ratio"):   # --json and --out have every index
                        continue
                    cells = " ".join(f"{stats[name]:>9.4f}" if stats[name] is not None else f"{'-':>9}"
                                     for name in STATISTICS)
                    lines.append(f"{design:<16} {signal + '.' + index:<34} {cells}")
            if result.sensitivity:
                found = result.sensitivity[scenario][design]
                text = ", ".join(f"{key} S={v['first']:.3f} ST={v['total']:.3f}" for key, v in found.items())
                lines.append(f"{design:<16} Sobol indices of {result.headline[0]}.{result.headline[1]}: {text}")
        lines.append("")
    return "\n".join(lines)

