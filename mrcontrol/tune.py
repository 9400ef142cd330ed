"""Tuning the gains of one design: an objective over the study's scenarios and road realisations.

The objective and the constraints are expressions of scored quantities
(:mod:`mrcontrol.study.objectives`: ``a_w``, ``body_acceleration.rms``, ``ratio(tyre_deflection.rms)``,
sums and products of them; a constraint is ``EXPR <= NUMBER``). The value of an expression is
its mean over every scenario and every road realisation (seeds ``seed, seed + 1, ...``,
``[report] realisations`` of the file, as a report runs them): the expression is computed on each
run and the values are averaged. Each candidate is a variant of the study
(:meth:`~mrcontrol.study.Study.with_values`) scored against one baseline run per scenario and
realisation (:class:`~mrcontrol.study.candidates.Candidates`).

:func:`tune` minimises the objective over the bounds of the parameters with
:func:`scipy.optimize.differential_evolution` (a global method: the indices of on/off or
clipped laws are not smooth in the gains), each generation evaluated as one batch on an
executor, where a candidate that breaks a constraint scores ``PENALTY * (1 + violation)``;
then polishes the best point with bounded Powell, or with COBYLA, which keeps the
constraints as constraints, when there are some. The best feasible point scored wins.

Examples
--------
>>> parse_bound("c_sky=0:1e4", "skyhook")
Bound(name='designs.skyhook.c_sky', low=0.0, high=10000.0)
"""

from __future__ import annotations

import copy
import functools
import math
import os
import re
import time
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from . import params
from .errors import UserError
from .fileio import atomic_write
from .limits import TASK_BYTES, check_count
from .study import RunOptions, Study, load_study, pick_scenarios
from .study.candidates import Candidates, sampled_cars
from .study.kinds import KINDS
from .study.objectives import Constraint, Expression, parse_constraint, parse_objective
from .tables import Table

__all__ = ["EVALUATIONS", "PENALTY", "Bound", "TuneResult", "parse_bound", "relocated", "tune", "tuned_file"]

#: what an infeasible candidate scores, times (1 + its total violation)
PENALTY = 1e6
#: the default number of candidate evaluations of :func:`tune`
EVALUATIONS = 40

# -- bounds -----------------------------------------------------------------------------------------
_BOUNDS = re.compile(r"^\s*(?P<name>[^=\s]+)\s*=\s*(?P<low>[^:\s]+):(?P<high>[^:\s]+)\s*$")


@dataclass(frozen=True)
class Bound:
    """One tuned parameter: its dotted name in the design file and its range (the key's SI unit)."""

    name: str
    low: float
    high: float

    @property
    def key(self) -> str:
        """The key inside the design's table (``c_sky`` of ``designs.skyhook.c_sky``)."""
        return self.name.split(".", 2)[2]


def parse_bound(spec: str, design: str) -> Bound:
    """A :class:`Bound` from ``KEY=LOW:HIGH``; ``KEY`` is ``designs.DESIGN.KEY`` or the bare key.

    Examples
    --------
    >>> parse_bound("designs.skyhook.c_sky=500:10000", "skyhook")
    Bound(name='designs.skyhook.c_sky', low=500.0, high=10000.0)
    >>> parse_bound("alpha=0:1", "hybrid").name
    'designs.hybrid.alpha'
    """
    match = _BOUNDS.match(spec)
    if not match:
        raise UserError(f"{spec!r}: expected KEY=LOW:HIGH, e.g. designs.{design}.c_sky=500:10000", parameter="bounds")
    name = match["name"]
    if "." not in name:
        name = f"designs.{design}.{name}"
    parts = name.split(".")
    if len(parts) != 3 or parts[0] != "designs" or parts[1] != design or not re.fullmatch(r"[A-Za-z_]\w*", parts[2]):
        raise UserError(f"{spec!r}: expected a key of the tuned design, designs.{design}.KEY", parameter="bounds")
    values = []
    for what in ("low", "high"):
        try:
            value = float(match[what])
        except ValueError:
            value = math.nan
        if not math.isfinite(value):
            raise UserError(f"{spec!r}: {what.upper()} must be a number, got {match[what]!r}", parameter="bounds")
        values.append(value)
    if not values[0] < values[1]:
        raise UserError(f"{spec!r}: LOW must be below HIGH", parameter="bounds")
    return Bound(name, values[0], values[1])


# -- tuning ------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class TuneResult:
    """What :func:`tune` found (:meth:`to_json`: the JSON of ``mrcontrol tune --json``).

    It shows itself: in Jupyter the best point and the candidates scored (``_repr_html_``), :meth:`table` and
    :meth:`to_pandas` the candidates, :meth:`plot` the search.

    Attributes
    ----------
    design : str
    parameters : dict
        Dotted name -> the best value.
    objective : float
        Its value there.
    constraints : dict
        Each constraint's expression -> its value there.
    evaluations : int
        The candidates scored.
    seconds : float
    objective_text : str
        The objective's expression.
    feasible : bool
        Whether the best point meets every constraint.
    candidates : tuple of dict
        Every candidate scored, in the order scored: each parameter's value, ``objective``, each constraint's
        value and ``feasible`` (not compared: two equal results may have searched apart).

    Examples
    --------
    >>> result = TuneResult("skyhook", {"designs.skyhook.c_sky": 2000.0}, 0.5, {}, 2, 1.0, "a_w", True,
    ...                     ({"designs.skyhook.c_sky": 1000.0, "objective": 0.7, "feasible": True},
    ...                      {"designs.skyhook.c_sky": 2000.0, "objective": 0.5, "feasible": True}))
    >>> result.table().column("objective")
    [0.7, 0.5]
    >>> len(result.plot().axes)
    2
    """

    design: str
    parameters: dict
    objective: float
    constraints: dict
    evaluations: int
    seconds: float
    objective_text: str = ""
    feasible: bool = True
    candidates: tuple[dict, ...] = field(default=(), compare=False, repr=False)

    def to_json(self) -> dict:
        return {"design": self.design, "parameters": dict(self.parameters), "objective": self.objective,
                "constraints": dict(self.constraints), "evaluations": self.evaluations, "seconds": self.seconds}

    def table(self) -> Table:
        """The candidates scored, a :class:`~mrcontrol.tables.Table`: ``candidate`` (1, 2, ... in the order
        scored), each parameter, ``objective``, each constraint's expression and ``feasible``."""
        columns = ["candidate", *self.parameters, "objective", *self.constraints, "feasible"]
        rows = [{"candidate": number, **entry} for number, entry in enumerate(self.candidates, 1)]
        return Table.from_dicts(rows, columns, keys=1,
                                caption=f"{self.design}: the candidates scored, objective {self.objective_text}")

    def to_pandas(self):
        """:meth:`table` as a ``pandas.DataFrame`` (needs pandas)."""
        return self.table().to_pandas()

    def _repr_html_(self) -> str:
        best = [(name, value) for name, value in self.parameters.items()]
        best += [(f"objective {self.objective_text}".strip(), self.objective)]
        best += [(f"constraint {text}", value) for text, value in self.constraints.items()]
        best += [("feasible", self.feasible), ("evaluations", self.evaluations), ("seconds", self.seconds)]
        summary = Table(("tuned", "value"), tuple(best), keys=1, caption=f"{self.design} tuned")
        return summary.to_html() + ("\n" + self.table().to_html() if self.candidates else "")

    def plot(self, title: str = ""):
        """The search: each candidate's objective in the order scored (infeasible ones crossed) with the best
        feasible so far, and the objective against each parameter (the best starred); returns the
        ``matplotlib.figure.Figure``."""
        from matplotlib.figure import Figure

        from .plotting import line_styles

        names = list(self.parameters)
        figure = Figure(figsize=(4.0 * (1 + len(names)), 3.4), layout="constrained")
        axes = figure.subplots(1, 1 + len(names), squeeze=False)[0]
        style = line_styles(2)
        objective = [entry["objective"] for entry in self.candidates]
        feasible = [bool(entry["feasible"]) for entry in self.candidates]
        order = range(1, len(objective) + 1)
        for axis, x in zip(axes, [list(order)] + [[entry[n] for entry in self.candidates] for n in names]):
            axis.plot([v for v, ok in zip(x, feasible) if ok], [v for v, ok in zip(objective, feasible) if ok],
                      "o", markersize=3, color=style[0]["color"], label="feasible")
            axis.plot([v for v, ok in zip(x, feasible) if not ok], [v for v, ok in zip(objective, feasible) if not ok],
                      "x", markersize=4, color=style[1]["color"], label="infeasible")
            axis.set_ylabel(self.objective_text or "objective", fontsize=8)
            axis.grid(True, alpha=0.3)
        best, lowest = [], math.inf
        for value, ok in zip(objective, feasible):
            lowest = min(lowest, value) if ok and math.isfinite(value) else lowest
            best.append(lowest if math.isfinite(lowest) else math.nan)
        axes[0].step(list(order), best, where="post", color="k", linewidth=1, label="best feasible so far")
        axes[0].set_xlabel("candidate (in the order scored)")
        axes[0].legend(fontsize=7)
        for axis, name in zip(axes[1:], names):
            axis.plot([self.parameters[name]], [self.objective], "*", markersize=10, color="k", label="best")
            axis.set_xlabel(name, fontsize=8)
        figure.suptitle(title or f"{self.design} tuned", fontsize=10)
        return figure


def _ranges(study: Study, design: str, bounds: Sequence[Bound | str]) -> list[Bound]:
    """The bounds of ``design`` checked: each key once, a key the design takes, both ends accepted."""
    if design not in study.designs:
        raise UserError(f"{study.file}: no design '{design}'; designs: {', '.join(study.designs)}")
    if design == study.baseline:
        raise UserError(f"{design} is the baseline of {study.file}; tune another design", parameter="design")
    ranges = [parse_bound(b, design) if isinstance(b, str) else b for b in bounds]
    if not ranges:
        raise UserError(f"give at least one KEY=LOW:HIGH of design '{design}'", parameter="bounds")
    if len({b.name for b in ranges}) != len(ranges):
        raise UserError("each key once", parameter="bounds")
    raw = study.document["designs"][design]
    takes = KINDS[raw["controller"]].keys
    for bound in ranges:
        if bound.key not in raw and bound.key not in takes:
            raise UserError(f"{bound.name}: design '{design}' of {study.file} ({raw['controller']}) has no "
                            f"'{bound.key}' (its controller takes: {', '.join(takes) or 'nothing'})",
                            parameter="bounds")
    for bound in ranges:  # the file takes both ends (a gain below zero, an alpha above 1...)
        for value in (bound.low, bound.high):
            try:
                study.with_values({bound.name: value})
            except UserError as error:
                raise UserError(f"{bound.name}={bound.low:g}:{bound.high:g}: {error}", parameter="bounds") from None
    return ranges


@dataclass
class _Scores:
    """Every candidate point scored so far: ``point -> (penalised objective, figures)``."""

    study: Study
    design: str
    ranges: list[Bound]
    goal: Expression
    limits: list[Constraint]
    candidates: Candidates
    budget: int
    progress: Callable[[int, int], None] | None = None
    memo: dict[tuple, tuple[float, dict]] = field(default_factory=dict)

    def key(self, x) -> tuple:
        """A point of the search, clipped to the bounds."""
        return tuple(float(v) for v in np.clip(np.asarray(x, dtype=float), [b.low for b in self.ranges],
                                               [b.high for b in self.ranges]))

    def score(self, points: Sequence[tuple]) -> None:
        """Score the points not yet scored, as one batch."""
        fresh = [p for p in dict.fromkeys(points) if p not in self.memo]
        if not fresh:
            return
        settings = [{b.name: v for b, v in zip(self.ranges, p)} for p in fresh]
        batch = [(self.study.with_values(values), self.design) for values in settings]
        for point, runs in zip(fresh, self.candidates.runs(batch, settings)):
            value = self.candidates.aggregate(self.goal, runs)
            sides = {limit.text: self.candidates.aggregate(limit.expression, runs) for limit in self.limits}
            violation = sum(limit.violation(sides[limit.text]) for limit in self.limits)
            penalised = value if violation == 0 and math.isfinite(value) else PENALTY * (1 + violation)
            self.memo[point] = (penalised, {"objective": value, "constraints": sides, "feasible": violation == 0})
        if self.progress:
            self.progress(min(len(self.memo), self.budget), self.budget)

    def penalised(self, x) -> float:
        """The penalised objective at ``x``."""
        point = self.key(x)
        self.score([point])
        return self.memo[point][0]

    def scored(self) -> tuple[dict, ...]:
        """Every point scored, in the order scored: :attr:`TuneResult.candidates`."""
        return tuple({**dict(zip([b.name for b in self.ranges], point)), "objective": figures["objective"],
                      **figures["constraints"], "feasible": figures["feasible"]}
                     for point, (_, figures) in self.memo.items())

    def batch(self, func, xs) -> list[float]:
        """differential_evolution's ``workers``: one batch per generation."""
        points = [self.key(x) for x in xs]
        self.score(points)
        return [self.memo[p][0] for p in points]


def _polish(scores: _Scores, best: tuple, left: int) -> None:
    """Polish ``best`` with the evaluations ``left``: COBYLA where there are constraints (it keeps them as
    constraints: a penalty's cliff stalls a line search), else bounded Powell; both on ``[0, 1]``."""
    from scipy import optimize

    ranges, limits = scores.ranges, scores.limits
    dimension = len(ranges)
    low = np.array([b.low for b in ranges])
    span = np.array([b.high for b in ranges]) - low

    def point_of(u) -> tuple:
        return scores.key(low + np.clip(np.asarray(u, dtype=float), 0.0, 1.0) * span)

    start = (np.array(best) - low) / span
    if left >= dimension + 2 and limits:  # COBYLA needs n + 2 to start
        def plain(u) -> float:
            point = point_of(u)
            scores.score([point])
            return scores.memo[point][1]["objective"]

        def margin(u, limit: Constraint) -> float:
            point = point_of(u)
            scores.score([point])
            side = scores.memo[point][1]["constraints"][limit.text]
            return limit.bound - side if limit.symbol in ("<", "<=") else side - limit.bound

        rules = [{"type": "ineq", "fun": functools.partial(margin, limit=limit)} for limit in limits]
        rules += [{"type": "ineq", "fun": lambda u, i=i: u[i]} for i in range(dimension)]
        rules += [{"type": "ineq", "fun": lambda u, i=i: 1.0 - u[i]} for i in range(dimension)]
        optimize.minimize(plain, start, method="COBYLA", constraints=rules,
                          options={"maxiter": left, "rhobeg": 0.1, "tol": 1e-5})
    elif left > 0:
        optimize.minimize(lambda u: scores.penalised(low + np.clip(u, 0.0, 1.0) * span), start, method="Powell",
                          bounds=[(0.0, 1.0)] * dimension, options={"maxfev": left, "xtol": 1e-4, "ftol": 1e-7})


def tune(study: Study, design: str, bounds: Sequence[Bound | str], objective: str = "a_w",
         constraints: Sequence[str] = (), scenarios: Sequence[str] | None = None, *,
         evaluations: int = EVALUATIONS, realisations: int | None = None, seed: int = 0,
         options: RunOptions | None = None, progress: Callable[[int, int], None] | None = None,
         robust: int | None = None, quantile: float | None = None) -> TuneResult:
    """Minimise ``objective`` over the ``bounds`` of ``design``'s parameters.

    Parameters
    ----------
    study : Study
        The study (:func:`mrcontrol.study.load_study`).
    design : str
        The design to tune (not the baseline).
    bounds : sequence of Bound or str
        The parameters and their ranges (``"designs.skyhook.c_sky=500:10000"``).
    objective : str
        The expression to minimise (:mod:`mrcontrol.study.objectives`), averaged over scenarios and
        realisations.
    constraints : sequence of str
        ``EXPR <= NUMBER`` and the like, each averaged the same way.
    scenarios : sequence of str, optional
        The scenarios (default: all).
    evaluations : int
        The budget of candidates: about 3/4 to the global search, the rest to the polish.
    realisations : int, optional
        Road realisations per scenario (default: the file's ``[report] realisations``).
    seed : int
        Of the global search (the same seed gives the same result).
    options : RunOptions, optional
        How the runs are made: ``duration``, ``compile``, the ``executor`` each batch of candidates
        runs on (default here).
    progress : callable, optional
        ``progress(done, total)`` after each batch: the candidates scored, of the budget.
    robust : int, optional
        Score every candidate on this many cars sampled from the file's ``[uncertainty]`` (scrambled
        Sobol' points of ``seed``; each with its own baseline run): the objective and each constraint
        are the mean over the cars of their value on each car (docs/robustness.md).
    quantile : float, optional
        With ``robust``: that quantile of the cars' values instead of their mean (0.95: the 95th
        percentile car).

    Examples
    --------
    >>> from mrcontrol.study import load_study
    >>> result = tune(load_study("designs/benchmark_quarter_skyhook.toml"), "skyhook", [], "a_w")
    Traceback (most recent call last):
    ...
    mrcontrol.errors.UserError: bounds: give at least one KEY=LOW:HIGH of design 'skyhook'
    """
    from scipy import optimize

    started = time.monotonic()
    ranges = _ranges(study, design, bounds)
    check_count("", evaluations, TASK_BYTES, minimum=2, parameter="evaluations")
    goal = parse_objective(objective)
    limits = [parse_constraint(text) for text in constraints]
    goal.check(study, "objective")
    for limit in limits:
        limit.expression.check(study, "constraints")
    chosen = tuple(pick_scenarios(study, list(scenarios) if scenarios else None))
    cars = sampled_cars(study, robust, quantile, seed)
    candidates = Candidates(study, chosen, study.report.realisations_or(realisations),
                            replace(options or RunOptions(), progress=None), cars=cars, quantile=quantile)
    scores = _Scores(study, design, ranges, goal, limits, candidates, evaluations, progress)
    dimension = len(ranges)
    population = max(5 * dimension, evaluations // 3)
    global_budget = max(population, int(evaluations * 0.75))
    generations = max(0, global_budget // population - 1)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        found = optimize.differential_evolution(
            scores.penalised, [(b.low, b.high) for b in ranges], popsize=max(1, math.ceil(population / dimension)),
            maxiter=generations, init="latinhypercube", seed=seed, polish=False, tol=0.0, updating="deferred",
            workers=scores.batch)
    _polish(scores, scores.key(found.x), evaluations - len(scores.memo))
    best = min(scores.memo, key=lambda p: scores.memo[p][0])  # the best of every point scored
    score_of = scores.memo[best][1]
    return TuneResult(design, {b.name: v for b, v in zip(ranges, best)}, score_of["objective"],
                      score_of["constraints"], len(scores.memo), time.monotonic() - started, goal.text,
                      score_of["feasible"], scores.scored())


# -- the tuned design file ----------------------------------------------------------------------------
def _moved(value: str, source: Path, target: Path) -> str:
    absolute = (source / value).resolve()
    if os.path.commonpath([absolute, target]) == os.path.commonpath([absolute, Path(absolute.anchor)]):
        return absolute.as_posix()  # nothing in common but the root: the absolute path reads better
    return Path(os.path.relpath(absolute, target)).as_posix()


def relocated(document: dict, source: Path, target: Path) -> dict:
    """A copy of design ``document`` read from folder ``source`` with every relative path (``model``, ``[dampers]``,
    ``design_model``, a scenario's ``model`` and a CSV road's ``file``) rewritten for a file in folder ``target``."""
    data = copy.deepcopy(document)
    if isinstance(data.get("model"), str):
        data["model"] = _moved(data["model"], source, target)
    for site, value in list(data.get("dampers", {}).items()):
        if isinstance(value, str):
            data["dampers"][site] = _moved(value, source, target)
    for table in data.get("designs", {}).values():
        if isinstance(table, dict) and isinstance(table.get("design_model"), str):
            table["design_model"] = _moved(table["design_model"], source, target)
    for table in data.get("scenarios", {}).values():
        if not isinstance(table, dict):
            continue
        if isinstance(table.get("model"), str):
            table["model"] = _moved(table["model"], source, target)
        road = table.get("road")
        if isinstance(road, dict) and isinstance(road.get("file"), str):
            road["file"] = _moved(road["file"], source, target)
    return data


def tuned_file(path: str | Path, design: str, parameters: Mapping[str, float], out: str | Path,
               note: str = "") -> None:
    """Write the design file ``path`` with ``parameters`` set in ``design``'s table to ``out``.

    Every relative path (``model``, ``[dampers]``, ``design_model``, a scenario's ``model``
    and a CSV road's ``file``) is rewritten for ``out``'s folder, so that ``simulate`` and
    ``report`` read the new file unchanged; ``note`` joins ``[meta] notes``. Written whole
    or not at all (TOML by tomli-w; the comments of the original are not kept).
    """
    import tomli_w

    path, out = Path(path), Path(out)
    if not out.resolve().parent.is_dir():
        raise UserError(f"{out}: no folder {out.resolve().parent}", parameter="out")
    data = relocated(params.read_toml(path), path.resolve().parent, out.resolve().parent)
    for name, value in parameters.items():
        key = name.split(".", 2)[2] if name.startswith(f"designs.{design}.") else name
        data["designs"][design][key] = float(value)
    if note:
        meta = data.setdefault("meta", {})
        notes = meta.get("notes", [])
        meta["notes"] = ([notes] if isinstance(notes, str) else list(notes)) + [note]
    text = tomli_w.dumps(data)
    header = f"# Written by mrcontrol tune from {path.name}; {note}\n" if note else ""
    with atomic_write(out) as stream:
        stream.write(header + text)
    load_study(out)  # what simulate and report will read
