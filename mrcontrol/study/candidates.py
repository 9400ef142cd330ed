"""Scoring candidates: designs that differ in a few values, each on the same roads as one baseline run.

A tune's candidates and a front's points are variants of one study
(:meth:`~mrcontrol.study.Study.with_values`, :meth:`~mrcontrol.study.Study.with_design`), each
scored by one of its designs on the scenarios and road realisations chosen. :class:`Candidates`
runs the baseline once per scenario and realisation (kept for every later batch: a tune's
generations) and each candidate's design alone (a bound with the warm start it needs), every run
a task on the run options' executor; each candidate's
runs pair its quantities with the baseline's of the same road (``{"design": ..., "baseline": ...}``,
what :meth:`mrcontrol.study.objectives.Expression.value` reads).

Examples
--------
>>> from mrcontrol.study import load_study
>>> study = load_study("designs/benchmark_quarter_skyhook.toml")
>>> candidates = Candidates(study, ("iso_c_20",), 1, RunOptions(duration=0.2, compile=False))
>>> runs, baseline = candidates.runs([(study.with_values({"designs.skyhook.sample_rate": 500.0}), "skyhook"),
...                                  (study, "passive")])
>>> sorted(runs[0]), runs[0]["baseline"] == baseline[0]["design"] == baseline[0]["baseline"]
(['baseline', 'design'], True)
"""

from __future__ import annotations

import uuid
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from .. import execution
from ..errors import UserError
from ..limits import TASK_BYTES, check_count
from .objectives import Expression
from .options import RunOptions
from .scoring import check_baseline, design_figures
from .study import Study

__all__ = ["Candidates", "quantities", "sampled_cars", "score_run"]


def quantities(indices: Mapping[str, Mapping[str, float]], comfort: Mapping) -> dict:
    """signal -> index -> value of one run: its indices and its comfort figures."""
    table: dict[str, dict[str, object]] = {name: dict(values) for name, values in indices.items()}
    for name, figures in comfort.items():
        table.setdefault(name, {}).update(figures.to_json())
    return table


def score_run(study: Study, design: str, scenario: str, offset: int, scope: str, key: Mapping,
              options: RunOptions) -> dict:
    """The quantities of ``design`` on ``scenario`` with its road seed moved by ``offset`` (the task a
    worker runs); the baseline's run is checked as :meth:`Study.evaluate` checks it.

    The closed loops are kept in the worker (:func:`mrcontrol.execution.loop_cache`) under ``scope``
    and ``key``, the dotted names and values that make this candidate's design.
    """
    moved = study.with_seed_offset(offset, (scenario,)).with_overrides(duration=options.duration)
    response = moved.run(moved.scenarios[scenario], design, execution.loop_cache(scope, key), {}, options)
    indices, comfort = design_figures(moved, design, scenario, response)
    if design == moved.baseline:
        check_baseline(moved, moved.scenarios[scenario], indices,
                       [f"scenario '{scenario}': {note}" for note in response.notes])
    return quantities(indices, comfort)


@dataclass(frozen=True)
class Candidates:
    """Scores candidates of ``study`` on ``scenarios``, ``realisations`` road realisations each
    (seeds ``seed, seed + 1, ...``; a scenario the seed does not change runs once and stands for
    every realisation), with ``options`` (its executor and progress: every run a task)."""

    study: Study
    scenarios: tuple[str, ...]
    realisations: int
    options: RunOptions = field(default_factory=RunOptions)
    #: what the workers keep these candidates' loops under (one per tune or front)
    scope: str = field(default_factory=lambda: uuid.uuid4().hex)
    #: the baseline's quantities by ``(car, scenario, offset)``, run once for every batch of candidates
    baseline_runs: dict = field(default_factory=dict, compare=False, repr=False)
    #: sampled cars (``[uncertainty]`` key -> value, :meth:`Study.with_sample`) every candidate runs on, each
    #: with its own baseline run; none: the nominal car
    cars: tuple[dict, ...] = ()
    #: with cars: ``None`` scores the mean over the cars, a number that quantile of the cars' values
    quantile: float | None = None

    @property
    def comfort_signal(self) -> str | None:
        """The study's first comfort signal (what ``a_w`` alone reads)."""
        return self.study.comfort[0] if self.study.comfort else None

    def _offsets(self, scenario: str) -> range:
        return range(self.realisations if self.study.scenarios[scenario].random else 1)

    def runs(self, candidates: Sequence[tuple[Study, str]], keys: Sequence[Mapping] | None = None) -> list[list[dict]]:
        """Each candidate's runs (scenario by scenario, realisation by realisation), each
        ``{"design": quantities, "baseline": the baseline's on the same road}``.

        ``candidates``: ``(study, design)``, the variant and its design to score (``(self.study,
        baseline)``: the baseline itself, whose runs are the baseline's, run once like the rest);
        ``keys[i]``: the ``designs.NAME.KEY -> value`` that make candidate ``i``'s design differ from
        the others' (default: a digest of its whole study, so nothing is shared).
        """
        worker = self.options.for_tasks()
        cars: tuple[dict | None, ...] = self.cars or (None,)

        def on(study: Study, car: int) -> Study:   # the study on the sampled car number ``car``
            values = cars[car]
            return study if values is None else study.with_sample(values)

        baseline = self.study.only(())
        arguments: list[tuple] = []
        owners: list[tuple[object, int, str, int]] = []
        for car in range(len(cars)):
            for scenario in self.scenarios:
                for offset in self._offsets(scenario):
                    if (car, scenario, offset) not in self.baseline_runs:
                        arguments.append((on(baseline, car), baseline.baseline, scenario, offset, self.scope, {},
                                          worker))
                        owners.append(("baseline", car, scenario, offset))
        for number, (study, design) in enumerate(candidates):
            if study is self.study and design == self.study.baseline:
                continue
            key = dict(keys[number]) if keys is not None else {"study": study.digest()}
            alone = study.only((design,))
            for car in range(len(cars)):
                for scenario in self.scenarios:
                    for offset in self._offsets(scenario):
                        arguments.append((on(alone, car), design, scenario, offset, self.scope, key, worker))
                        owners.append((number, car, scenario, offset))
        found = dict(zip(owners, execution.run_tasks(score_run, arguments, self.options.executor,
                                                     self.options.progress, self.options.journal)))
        self.baseline_runs.update({tuple(road): run for (owner, *road), run in found.items() if owner == "baseline"})
        found.update({("baseline", *road): run for road, run in self.baseline_runs.items()})
        runs: list[list[dict]] = [[] for _ in candidates]
        for number, (study, design) in enumerate(candidates):
            own = "baseline" if study is self.study and design == self.study.baseline else number
            for car in range(len(cars)):   # car by car: each car's runs side by side (aggregate)
                for scenario in self.scenarios:
                    times = 1 if self.study.scenarios[scenario].random else self.realisations
                    for offset in self._offsets(scenario):
                        run = {"design": found[(own, car, scenario, offset)],
                               "baseline": found[("baseline", car, scenario, offset)]}
                        runs[number] += [run] * times
        return runs

    def mean(self, expression: Expression, runs: Sequence[dict]) -> float:
        """The mean of ``expression`` over ``runs``."""
        return float(np.mean([expression.value(run, self.comfort_signal) for run in runs]))

    def aggregate(self, expression: Expression, runs: Sequence[dict]) -> float:
        """``expression`` over a candidate's ``runs`` (:meth:`runs`): its mean over each car's runs, then
        the mean over the cars, or their :attr:`quantile` (without cars: the mean over the runs)."""
        values = np.array([expression.value(run, self.comfort_signal) for run in runs], float)
        if not self.cars:
            return float(np.mean(values))
        per_car = values.reshape(len(self.cars), -1).mean(axis=1)
        if self.quantile is None:
            return float(np.mean(per_car))
        return float(np.quantile(per_car, self.quantile))


def sampled_cars(study: Study, robust: int | None, quantile: float | None, seed: int) -> tuple[dict, ...]:
    """The cars ``robust`` of the study's ``[uncertainty]`` (scrambled Sobol' points of ``seed``) that a
    tune's or a front's candidates are scored on (``--robust N``; none without), ``quantile`` checked."""
    if quantile is not None and robust is None:
        raise UserError("a quantile of the sampled cars needs --robust N", parameter="quantile")
    if quantile is not None and not 0 <= quantile <= 1:
        raise UserError(f"expected a number from 0 to 1, got {quantile}", parameter="quantile")
    if robust is None:
        return ()
    check_count("sampled cars", robust, TASK_BYTES, parameter="robust")
    return tuple(study.uncertainty.cars(robust, "sobol", seed))
