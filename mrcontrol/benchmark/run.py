"""Running the benchmark of controllers: each family tuned on the training roads, scored on held-out ones.

For each vehicle of the suite (:mod:`mrcontrol.benchmark.suite`) and each family:

1. **Does it apply?** The suite may say it does not (``skip``); else the family's design is built on the vehicle
   and run for a moment on each road (loops on CasADi's virtual machine): a design the vehicle cannot take (a law
   of signals it has not, a damper it does not carry) is refused there, and the cell says the refusal.
2. **Tuned** by :func:`mrcontrol.tune.tune` over its free gains, with the protocol's objective and constraints,
   on the training seeds of every random road, with the same number of evaluations as every other family. The
   candidates run on CasADi's virtual machine (CHOICE: a candidate's gains are constants of its loop, so a
   compiled candidate is a C compile for a handful of runs; on the quick suite, measured from an empty cache,
   the tunes took 52 s instead of 223 s, the whole run 146 s instead of 323 s), compiled on a vehicle whose
   suite says ``tune_compiled = true`` (where a candidate's runs cost more than its compile: long, fast-sampled
   records).
3. **Scored** with the tuned gains on every road: each held-out seed of a random road, and once a deterministic
   road (a bump), every design of the vehicle on the same road realisation (:meth:`Study.evaluate`: the baseline,
   the bound and every family side by side), one task per realisation on the run options' executor.

The figures of a cell are the a_w ratio to the baseline (the vehicle's first comfort signal), the worst tyre's
deflection-rms ratio and the achieved fraction of the bound, each as its mean, spread (the sample standard
deviation) and range over the realisations.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from .. import execution
from ..check import COMFORT_COMPARED
from ..errors import UserError
from ..indices import INDEX_NAMES
from ..results import ScenarioResult
from ..study import RunOptions, Study
from ..tune import Bound, TuneResult, tune
from .leaderboard import Leaderboard
from .suite import BASELINE, Suite, SuiteVehicle

__all__ = ["CHECK_DURATION", "Cell", "Statistics", "refusal", "run_benchmark", "score_realisation"]

#: s: how long each family runs on each road to see whether the vehicle takes it (before any tuning)
CHECK_DURATION = 0.05

#: ``stage(label, total, unit) -> progress(done, total)``: what the command line shows of each stage
Stages = Callable[[str, int, str], Callable[[int, int], None] | None]


@dataclass(frozen=True)
class Statistics:
    """A figure over the realisations of a road: mean, sample standard deviation, lowest, highest, count."""

    mean: float
    std: float
    low: float
    high: float
    count: int

    @classmethod
    def of(cls, values: list[float]) -> Statistics | None:
        """Of ``values`` (``None`` where there are none)."""
        if not values:
            return None
        array = np.asarray(values, float)
        return cls(float(array.mean()), float(array.std(ddof=1)) if len(array) > 1 else 0.0,
                   float(array.min()), float(array.max()), len(array))

    def to_json(self) -> dict:
        return {"mean": self.mean, "std": self.std, "min": self.low, "max": self.high, "count": self.count}


@dataclass(frozen=True)
class Cell:
    """One family on one vehicle: why it does not apply, or its tuned gains and its figures on each road."""

    vehicle: str
    family: str
    reason: str | None = None
    sample_rate: float | None = None
    gains: dict | None = None
    #: the tuned gains within the protocol's ``edge`` of an end of their range
    at_edge: tuple[str, ...] = ()
    tuning: TuneResult | None = None
    #: road -> {"a_w_ratio", "tyre_ratio", "achieved_fraction"} -> Statistics (or None)
    roads: dict | None = None

    @property
    def applies(self) -> bool:
        return self.reason is None

    def to_json(self) -> dict:
        entry: dict = {"vehicle": self.vehicle, "family": self.family, "applies": self.applies,
                       "reason": self.reason}
        if self.applies:
            entry["sample_rate"] = self.sample_rate
            entry["gains"] = dict(self.gains or {})
            entry["at_edge"] = list(self.at_edge)
            entry["tuning"] = None if self.tuning is None else {
                "objective": self.tuning.objective, "constraints": dict(self.tuning.constraints),
                "feasible": self.tuning.feasible, "evaluations": self.tuning.evaluations,
                "seconds": self.tuning.seconds}
            entry["roads"] = {road: {name: None if value is None else value.to_json()
                                     for name, value in figures.items()}
                              for road, figures in (self.roads or {}).items()}
        return entry


def score_realisation(study: Study, road: str, offset: int, options: RunOptions) -> ScenarioResult:
    """Every design of ``study`` on ``road`` with its seed moved by ``offset``: the task each worker runs."""
    cache = execution.loop_cache(("benchmark", str(study.file), study.digest()))
    return study.with_seed_offset(offset, (road,)).evaluate([road], cache, None, options).scenarios[0]


def _requires(table: dict, families: list[str]) -> list[str]:
    """The families a family's design runs with (a bound's warm start)."""
    start = table.get("warm_start")
    return [start] if isinstance(start, str) and start in families else []


def refusal(suite: Suite, vehicle: SuiteVehicle, family: str, families: list[str]) -> str | None:
    """Why ``family`` does not apply to ``vehicle`` (the suite's word, or the refusal of its design), or None.

    Its design is built on the vehicle and run for :data:`CHECK_DURATION` on each road (loops on CasADi's virtual
    machine), after the designs it starts from (a bound's warm start); ``families`` are the suite's.

    Examples
    --------
    >>> from mrcontrol.benchmark import read_suite
    >>> suite = read_suite("benchmarks/suite.toml")
    >>> refusal(suite, suite.vehicles["shen_quarter"], "mr_lqg", list(suite.families))[:35]
    'designed for the seat half car of s'
    """
    skipped = vehicle.skipped(family)
    if skipped is not None:
        return skipped
    table = suite.design_table(vehicle.name, family)
    needed = _requires(table, families)
    for other in needed:
        why = refusal(suite, vehicle, other, families)
        if why is not None:
            return f"it starts from {other}, which does not apply ({why})"
    try:
        study = Study.from_document(suite.document(vehicle.name, needed + [family]), vehicle.file)
        moment = RunOptions(compile=False, duration=CHECK_DURATION)
        loops: dict = {}   # each loop built once, for every road
        for road in study.scenarios:
            if family in study.designs_on(road):
                study.run(study.scenarios[road], family, loops, None, moment)
    except UserError as error:
        return str(error).replace(f"{vehicle.file}: ", "")
    return None


def _edges(result: TuneResult, bounds: list[Bound], edge: float) -> tuple[str, ...]:
    found = []
    for bound in bounds:
        value = result.parameters[bound.name]
        if min(value - bound.low, bound.high - value) <= edge * (bound.high - bound.low):
            found.append(bound.key)
    return tuple(found)


def _figures(study: Study, vehicle: SuiteVehicle, family: str, runs: list[ScenarioResult]) -> dict:
    """The statistics of ``family`` over ``runs`` (one road's realisations)."""
    signal = study.comfort[0]
    ratios, tyres, fractions = [], [], []
    for run in runs:
        design, baseline = run.design(family), run.design(BASELINE)
        ratios.append(design.comfort[signal].a_w / baseline.comfort[signal].a_w)
        tyres.append(max(design.signals[tyre].ratios.rms for tyre in vehicle.tyres))
        if design.achieved_fraction is not None:
            fractions.append(design.achieved_fraction)
    return {"a_w_ratio": Statistics.of(ratios), "tyre_ratio": Statistics.of(tyres),
            "achieved_fraction": Statistics.of(fractions) if len(fractions) == len(runs) else None}


def _mean_result(name: str, runs: list[ScenarioResult]) -> dict:
    """One road's evaluation for the CI gate (:mod:`mrcontrol.check`): each design's indices, comfort figures and
    achieved fraction averaged over the realisations."""
    designs = []
    for entry in runs[0].designs:
        found = [run.design(entry.name) for run in runs]
        indices = {s: {index: float(np.mean([getattr(d.signals[s].indices, index) for d in found]))
                       for index in INDEX_NAMES} for s in entry.signals}
        comfort = {s: {index: float(np.mean([getattr(d.comfort[s], index) for d in found]))
                       for index in COMFORT_COMPARED} for s in entry.comfort}
        fractions = [d.achieved_fraction for d in found]
        design: dict = {"name": entry.name, "indices": indices, "comfort": comfort}
        if all(f is not None for f in fractions):
            design["achieved_fraction"] = float(np.mean([f for f in fractions if f is not None]))
        designs.append(design)
    return {"name": name, "designs": designs}


def _vehicle(suite: Suite, vehicle: SuiteVehicle, families: list[str], evaluations: int, options: RunOptions,
             stage: Stages) -> tuple[list[Cell], dict, list[dict]]:
    """The cells of ``vehicle``, its tuned document's values and its roads' mean evaluations."""
    protocol = suite.protocol
    reasons = {family: refusal(suite, vehicle, family, families) for family in families}
    applying = [family for family in families if reasons[family] is None]
    study = Study.from_document(suite.document(vehicle.name, applying), vehicle.file)
    train = [road for road, scenario in study.scenarios.items() if scenario.random]
    constraints = protocol.constraints_for(vehicle.tyres)
    tuned: dict[str, float] = {}
    results: dict[str, TuneResult] = {}
    ranges: dict[str, list[Bound]] = {}
    for family in applying:
        gains = suite.families[family].gains
        if not gains or not train:
            continue
        bounds = [Bound(f"designs.{family}.{gain.key}", gain.low, gain.high) for gain in gains]
        progress = stage(f"{vehicle.name}: tune {family}", evaluations, "candidates")
        result = tune(study, family, bounds, protocol.objective, constraints, train, evaluations=evaluations,
                      realisations=len(protocol.train_seeds), seed=protocol.seed,
                      options=replace(options, progress=None,
                                      compile=options.compile if vehicle.tune_compiled else False),
                      progress=progress)
        results[family], ranges[family] = result, bounds
        tuned.update(result.parameters)
    scored = study.with_values(tuned).with_overrides(seed=protocol.test_seeds[0])
    tasks = [(road, offset) for road, scenario in scored.scenarios.items()
             for offset in range(len(protocol.test_seeds) if scenario.random else 1)]
    worker = options.for_tasks()
    found = execution.run_tasks(score_realisation, [(scored, road, offset, worker) for road, offset in tasks],
                                options.executor, stage(f"{vehicle.name}: score", len(tasks), "runs"), options.journal)
    by_road: dict[str, list[ScenarioResult]] = {}
    for (road, _), entry in zip(tasks, found):
        by_road.setdefault(road, []).append(entry)
    cells = []
    for family in families:
        if reasons[family] is not None:
            cells.append(Cell(vehicle.name, family, reasons[family]))
            continue
        tuning = results.get(family)
        cells.append(Cell(vehicle.name, family, None, 1.0 / scored.designs[family].sample_time,
                          dict(tuning.parameters) if tuning else {},
                          _edges(tuning, ranges[family], protocol.edge) if tuning else (), tuning,
                          {road: _figures(scored, vehicle, family, runs) for road, runs in by_road.items()}))
    evaluations_of = [_mean_result(f"{vehicle.name}/{road}", runs) for road, runs in by_road.items()]
    return cells, tuned, evaluations_of


def run_benchmark(suite: Suite, quick: bool = False, options: RunOptions | None = None,
                  stage: Stages | None = None, command: str = "", vehicles: list[str] | None = None) -> Leaderboard:
    """Tune and score every family of ``suite`` on every vehicle (``quick``: the vehicles and families marked
    ``quick``, with ``quick_evaluations``; ``vehicles``: only these, in the suite's order).

    ``options``: how and where the runs are made (each tune's generations and each road's realisations are
    batches on its executor); ``stage(label, total, unit)`` gives the progress callback of each stage (a tune, a
    vehicle's scoring); ``command`` is what the leaderboard says made it.
    """
    options = options or RunOptions()
    stage = stage or (lambda label, total, unit: None)
    unknown = [name for name in vehicles or () if name not in suite.vehicles]
    if unknown:
        raise UserError(f"{suite.file}: no vehicle '{unknown[0]}'; vehicles: {', '.join(suite.vehicles)}",
                        parameter="vehicles")
    chosen = [v for v in suite.vehicles.values() if (v.quick or not quick) and (not vehicles or v.name in vehicles)]
    families = [name for name, family in suite.families.items() if family.quick or not quick]
    if not chosen:
        raise UserError(f"{suite.file}: no vehicle of {', '.join(vehicles or suite.vehicles)} is marked quick = true",
                        parameter="quick")
    evaluations = suite.protocol.quick_evaluations if quick else suite.protocol.evaluations
    start = time.perf_counter()
    cells: dict[tuple[str, str], Cell] = {}
    tuned, scenarios = {}, []
    for vehicle in chosen:
        found, values, evaluated = _vehicle(suite, vehicle, families, evaluations, options, stage)
        cells.update({(cell.vehicle, cell.family): cell for cell in found})
        tuned[vehicle.name] = values
        scenarios += evaluated
    seconds = time.perf_counter() - start
    return Leaderboard(suite, quick, evaluations, tuple(v.name for v in chosen), tuple(families), cells, tuned,
                       tuple(scenarios), seconds, command)
