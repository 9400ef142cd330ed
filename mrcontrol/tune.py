"""Tuning the gains of one design: an objective over the study's scenarios and road realisations.

An objective (or a constraint's left side) is an expression of scored quantities:

* ``SIGNAL.INDEX``: an index of a scored signal (``body_acceleration.rms``,
  ``tyre_deflection.max``, ``suspension_deflection.d_rms``) or an ISO 2631-1 figure of a
  comfort signal (``body_acceleration.a_w``, ``.vdv``, ``.mtvv``, ``.crest_factor``);
* ``a_w``, ``vdv``, ``mtvv``, ``crest_factor`` alone: that figure of the study's first
  comfort signal (``[scoring] comfort``);
* ``ratio(EXPR)``: ``EXPR`` of the design over ``EXPR`` of the baseline design, on the
  same road realisation;
* numbers, ``+ - * /``, unary minus and brackets.

A constraint is ``EXPR <= NUMBER`` (or ``<``, ``>=``, ``>``). The text is parsed with
Python's :mod:`ast` and only those forms are accepted; nothing is evaluated as Python.

The value of an expression is its mean over every scenario and every road realisation
(seeds ``seed, seed + 1, ...``, ``[report] realisations`` of the file, as a report runs
them): the expression is computed on each run and the values are averaged.

:func:`tune` minimises the objective over the bounds of the parameters with
:func:`scipy.optimize.differential_evolution` (a global method: the indices of on/off or
clipped laws are not smooth in the gains), each generation evaluated as one batch on an
executor, where a candidate that breaks a constraint scores ``PENALTY * (1 + violation)``;
then polishes the best point with bounded Powell, or with COBYLA, which keeps the
constraints as constraints, when there are some. The best feasible point scored wins.

Examples
--------
>>> objective = parse_objective("body_acceleration.rms + 0.5 * tyre_deflection.rms")
>>> objective.quantities()
(('body_acceleration', 'rms'), ('tyre_deflection', 'rms'))
>>> run = {"design": {"body_acceleration": {"rms": 2.0}, "tyre_deflection": {"rms": 0.004}}}
>>> objective.value(run)
2.002
>>> parse_constraint("ratio(tyre_deflection.rms) <= 1.05").bound
1.05
>>> parse_objective("open(1)")
Traceback (most recent call last):
...
mrcontrol.errors.UserError: objective: 'open(1)': a call of 'open'; the only function is ratio(EXPR)
"""

from __future__ import annotations

import ast
import copy
import functools
import inspect
import math
import operator
import os
import re
import time
import uuid
import warnings
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import Executor
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import NoReturn

import numpy as np

from . import execution, params
from .controllers import REGISTRY
from .designs import Study, load_study, pick_scenarios
from .errors import UserError
from .fileio import atomic_write
from .indices import COMFORT_INDEX_NAMES, COMFORT_NUMBER_NAMES, INDEX_NAMES
from .limits import TASK_BYTES, check_count
from .results import DesignResult

#: the indices a name ``SIGNAL.INDEX`` may end with (not the band: it is a word)
QUANTITY_INDICES = INDEX_NAMES + COMFORT_NUMBER_NAMES
#: what an infeasible candidate scores, times (1 + its total violation)
PENALTY = 1e6
#: the default number of candidate evaluations of :func:`tune`
EVALUATIONS = 40

_OPERATORS = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/"}
_COMPARISONS = {ast.LtE: ("<=", operator.le), ast.Lt: ("<", operator.lt),
                ast.GtE: (">=", operator.ge), ast.Gt: (">", operator.gt)}


# -- expressions ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class Expression:
    """A parsed objective: a tree of numbers, quantities, operators and ``ratio``.

    ``node`` is a nested tuple: ``("number", x)``, ``("quantity", signal, index)`` (signal
    ``None``: the study's first comfort signal), ``("ratio", node)``, ``("neg", node)``,
    ``(operator symbol, left, right)``.
    """

    text: str
    node: tuple

    def quantities(self) -> tuple[tuple[str | None, str], ...]:
        """Every ``(signal, index)`` the expression reads, in the order written."""
        found: list = []

        def walk(node):
            if node[0] == "quantity":
                if node[1:] not in found:
                    found.append(node[1:])
            elif node[0] != "number":
                for child in node[1:]:
                    walk(child)
        walk(self.node)
        return tuple(found)

    def value(self, run: Mapping, comfort_signal: str | None = None) -> float:
        """The expression on one run: ``run["design"]`` and ``run["baseline"]`` map
        signal -> index -> value (the baseline is needed only by ``ratio``)."""

        def of(node, side: str) -> float:
            kind = node[0]
            if kind == "number":
                return node[1]
            if kind == "quantity":
                signal = node[1] or comfort_signal
                return float(run[side][signal][node[2]])
            if kind == "ratio":
                below = of(node[1], "baseline")
                return of(node[1], side) / below if below != 0 else math.inf
            if kind == "neg":
                return -of(node[1], side)
            left, right = of(node[1], side), of(node[2], side)
            if kind == "/" and right == 0:
                return math.inf
            return {"+": operator.add, "-": operator.sub, "*": operator.mul, "/": operator.truediv}[kind](left, right)

        return of(self.node, "design")

    def check(self, study: Study, what: str) -> None:
        """Raise a :class:`UserError` naming what ``study`` does not score (``what``: the parameter)."""
        for signal, index in self.quantities():
            comfort_index = index in COMFORT_INDEX_NAMES
            if signal is None:
                if not study.comfort:
                    raise UserError(f"{self.text!r}: '{index}' is the comfort figure of [scoring] comfort, "
                                    f"which {study.file} does not set", parameter=what)
                continue
            known = study.comfort if comfort_index else study.signals
            if signal not in known:
                table = "comfort" if comfort_index else "signals"
                raise UserError(f"{self.text!r}: {study.file} [scoring] {table} has no {signal!r} "
                                f"({', '.join(known) or 'none'})", parameter=what)


@dataclass(frozen=True)
class Constraint:
    """``expression OP bound``; :meth:`violation` is how far a value is on the wrong side."""

    text: str
    expression: Expression
    symbol: str
    bound: float

    def holds(self, value: float) -> bool:
        """Whether ``value`` of the left side meets the constraint."""
        compare = {"<=": operator.le, "<": operator.lt, ">=": operator.ge, ">": operator.gt}[self.symbol]
        return compare(value, self.bound)

    def violation(self, value: float) -> float:
        """0 where it holds, else the distance to the bound relative to it (or absolute at 0)."""
        if self.holds(value):
            return 0.0
        if not math.isfinite(value):
            return 1e6
        return abs(value - self.bound) / (abs(self.bound) or 1.0)


def _fail(what: str, text: str, message: str) -> NoReturn:
    raise UserError(f"{text!r}: {message}", parameter=what)


def _has_ratio(node: tuple) -> bool:
    if node[0] == "ratio":
        return True
    return node[0] not in ("number", "quantity") and any(_has_ratio(child) for child in node[1:])


def _node(tree, what: str, text: str) -> tuple:
    if isinstance(tree, ast.Constant):
        if isinstance(tree.value, bool) or not isinstance(tree.value, (int, float)):
            _fail(what, text, f"{tree.value!r} is not a number")
        return ("number", float(tree.value))
    if isinstance(tree, ast.Name):
        if tree.id not in COMFORT_NUMBER_NAMES:
            _fail(what, text, f"unknown name {tree.id!r}; expected SIGNAL.INDEX ({', '.join(QUANTITY_INDICES)}), "
                              f"or {', '.join(COMFORT_NUMBER_NAMES)} of the comfort signal")
        return ("quantity", None, tree.id)
    if isinstance(tree, ast.Attribute):
        if not isinstance(tree.value, ast.Name):
            _fail(what, text, "expected SIGNAL.INDEX, e.g. body_acceleration.rms")
        if tree.attr not in QUANTITY_INDICES:
            _fail(what, text, f"unknown index {tree.attr!r} of {tree.value.id!r}; expected one of "
                              f"{', '.join(QUANTITY_INDICES)}")
        return ("quantity", tree.value.id, tree.attr)
    if isinstance(tree, ast.Call):
        name = tree.func.id if isinstance(tree.func, ast.Name) else ast.unparse(tree.func)
        if name != "ratio":
            _fail(what, text, f"a call of {name!r}; the only function is ratio(EXPR)")
        if len(tree.args) != 1 or tree.keywords:
            _fail(what, text, "ratio takes one expression, ratio(EXPR)")
        inner = _node(tree.args[0], what, text)
        if _has_ratio(inner):
            _fail(what, text, "ratio(...) inside ratio(...)")
        return ("ratio", inner)
    if isinstance(tree, ast.UnaryOp) and isinstance(tree.op, (ast.USub, ast.UAdd)):
        inner = _node(tree.operand, what, text)
        return ("neg", inner) if isinstance(tree.op, ast.USub) else inner
    if isinstance(tree, ast.BinOp) and type(tree.op) in _OPERATORS:
        symbol = _OPERATORS[type(tree.op)]
        return (symbol, _node(tree.left, what, text), _node(tree.right, what, text))
    _fail(what, text, f"'{ast.unparse(tree)}' is not allowed: only numbers, SIGNAL.INDEX, a_w/vdv/mtvv/"
                      f"crest_factor, ratio(EXPR), + - * / and brackets")


def _parse(text: str, what: str):
    if not isinstance(text, str) or not text.strip():
        raise UserError(f"expected an expression such as body_acceleration.rms, got {text!r}", parameter=what)
    if len(text) > 1000:
        raise UserError("the expression is longer than 1000 characters", parameter=what)
    try:
        return ast.parse(text.strip(), mode="eval").body
    except SyntaxError as error:
        raise UserError(f"{text!r}: not an expression ({error.msg})", parameter=what) from None


def parse_objective(text: str, what: str = "objective") -> Expression:
    """An :class:`Expression` from text (see the module docstring).

    Raises
    ------
    UserError
        Anything but the forms of the language, in one line naming the expression.
    """
    tree = _parse(text, what)
    if isinstance(tree, ast.Compare):
        _fail(what, text, "a comparison; an objective is an expression to minimise (constraints compare)")
    return Expression(text.strip(), _node(tree, what, text))


def parse_constraint(text: str) -> Constraint:
    """A :class:`Constraint` from ``EXPR <= NUMBER`` (or ``<``, ``>=``, ``>``).

    Examples
    --------
    >>> parse_constraint("suspension_deflection.max < 0.05").symbol
    '<'
    >>> parse_constraint("a_w")
    Traceback (most recent call last):
    ...
    mrcontrol.errors.UserError: constraints: 'a_w': expected EXPR <= NUMBER (or <, >=, >)
    """
    tree = _parse(text, "constraints")
    if not (isinstance(tree, ast.Compare) and len(tree.ops) == 1 and type(tree.ops[0]) in _COMPARISONS):
        _fail("constraints", text, "expected EXPR <= NUMBER (or <, >=, >)")
    bound = _node(tree.comparators[0], "constraints", text)
    if bound[0] == "neg" and bound[1][0] == "number":
        bound = ("number", -bound[1][1])
    if bound[0] != "number":
        _fail("constraints", text, "the right side must be a number")
    left = Expression(ast.unparse(tree.left), _node(tree.left, "constraints", text))
    return Constraint(text.strip(), left, _COMPARISONS[type(tree.ops[0])][0], bound[1])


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


# -- evaluating candidates ---------------------------------------------------------------------------
def _scored(scored: DesignResult) -> dict:
    """signal -> index -> value of one design's result (its indices and comfort figures)."""
    table: dict[str, dict[str, object]] = {name: dict(signal.indices.to_json())
                                           for name, signal in scored.signals.items()}
    for name, figures in scored.comfort.items():
        table.setdefault(name, {}).update(figures.to_json())
    return table


def evaluate_task(study: Study, scenario: str, offset: int, scope: str, key: Mapping) -> dict:
    """One scenario and road realisation of a candidate: its scored quantities and the baseline's
    (the task a worker runs).

    The closed loops are kept in the worker (:func:`mrcontrol.execution.loop_cache`) under
    ``scope`` and ``key``, the dotted names and values that make this candidate's design: the
    baseline's loop is built once for every candidate, as a sweep's is.
    """
    nominal = study.scenarios[scenario]
    moved = replace(study, scenarios={scenario: replace(nominal, seed=nominal.seed + offset)})
    (entry,) = moved.evaluate([scenario], execution.loop_cache(scope, key)).scenarios
    designs = [name for name in study.designs if name != study.baseline]
    design = designs[0] if designs else study.baseline
    return {"design": _scored(entry.design(design)), "baseline": _scored(entry.design(study.baseline))}


@dataclass(frozen=True)
class Evaluator:
    """Scores candidate studies of one design on the scenarios and realisations chosen.

    ``studies`` are whole :class:`Study` objects (one design and the baseline), so that a
    design that no file names (the MR damper at a constant command) is scored the same way.
    """

    scenarios: tuple[str, ...]
    realisations: int
    comfort_signal: str | None
    executor: Executor | None = None
    progress: Callable[[int, int], None] | None = None
    #: what the workers keep this evaluator's loops under (one per tune or pareto)
    scope: str = field(default_factory=lambda: uuid.uuid4().hex)

    def runs(self, studies: Sequence[Study], keys: Sequence[Mapping] | None = None) -> list[list[dict]]:
        """Each study's runs (scenario by scenario, realisation by realisation).

        ``keys[i]``: the ``designs.NAME.KEY -> value`` that make study ``i``'s design differ from
        the others' (default: a digest of the whole study, so nothing is shared).
        """
        from .report import is_random, study_digest

        arguments, owners = [], []
        for number, study in enumerate(studies):
            key = dict(keys[number]) if keys is not None else {"study": study_digest(study)}
            for scenario in self.scenarios:
                # a scenario the seed does not change (a bump, a deterministic road) runs once and
                # stands for every realisation
                random = is_random(study.scenarios[scenario])
                for offset in range(self.realisations if random else 1):
                    arguments.append((study, scenario, offset, self.scope, key))
                    owners.append((number, 1 if random else self.realisations))
        results = execution.run_tasks(evaluate_task, arguments, self.executor, self.progress)
        runs: list[list[dict]] = [[] for _ in studies]
        for (number, times), result in zip(owners, results):
            runs[number] += [result] * times
        return runs

    def mean(self, expression: Expression, runs: Sequence[dict]) -> float:
        """The mean of ``expression`` over ``runs``."""
        return float(np.mean([expression.value(run, self.comfort_signal) for run in runs]))


def candidate_study(path: str | Path, design: str, overrides: Mapping, duration: float | None = None,
                    compile: bool | None = None) -> Study:
    """The study of ``path`` with ``overrides``, keeping only ``design`` and the baseline."""
    study = load_study(path, dict(overrides)).with_overrides(duration=duration, compile=compile)
    kept = {design, study.baseline}
    return replace(study, designs={name: d for name, d in study.designs.items() if name in kept})


# -- tuning ------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class TuneResult:
    """What :func:`tune` found (:meth:`to_json`: the JSON of ``mrcontrol tune --json``)."""

    design: str
    parameters: dict
    objective: float
    constraints: dict
    evaluations: int
    seconds: float
    objective_text: str = ""
    feasible: bool = True

    def to_json(self) -> dict:
        return {"design": self.design, "parameters": dict(self.parameters), "objective": self.objective,
                "constraints": dict(self.constraints), "evaluations": self.evaluations, "seconds": self.seconds}


def tune(path: str | Path, design: str, bounds: Sequence[Bound | str], objective: str = "a_w",
         constraints: Sequence[str] = (), scenarios: Sequence[str] | None = None, *,
         executor: Executor | None = None, evaluations: int = EVALUATIONS, realisations: int | None = None,
         duration: float | None = None, seed: int = 0, compile: bool | None = None,
         progress: Callable[[int, int], None] | None = None) -> TuneResult:
    """Minimise ``objective`` over the ``bounds`` of ``design``'s parameters.

    Parameters
    ----------
    path : path-like
        The design file.
    design : str
        The design to tune (not the baseline).
    bounds : sequence of Bound or str
        The parameters and their ranges (``"designs.skyhook.c_sky=500:10000"``).
    objective : str
        The expression to minimise (module docstring), averaged over scenarios and realisations.
    constraints : sequence of str
        ``EXPR <= NUMBER`` and the like, each averaged the same way.
    scenarios : sequence of str, optional
        The scenarios (default: all).
    executor : concurrent.futures.Executor, optional
        Where the runs of each batch of candidates go (default: here).
    evaluations : int
        The budget of candidates: about 3/4 to the global search, the rest to the polish.
    realisations : int, optional
        Road realisations per scenario (default: the file's ``[report] realisations``).
    duration : float, optional
        Every scenario's duration, s.
    seed : int
        Of the global search (the same seed gives the same result).
    compile : bool, optional
        Compile the closed loops (default: the file's choice).
    progress : callable, optional
        ``progress(done, total)`` after each batch: the candidates scored, of the budget.

    Examples
    --------
    >>> result = tune("designs/benchmark_quarter_skyhook.toml", "skyhook", [], "a_w")
    Traceback (most recent call last):
    ...
    mrcontrol.errors.UserError: bounds: give at least one KEY=LOW:HIGH of design 'skyhook'
    """
    from scipy import optimize

    started = time.monotonic()
    path = Path(path)
    base = load_study(path).with_overrides(duration=duration)
    if design not in base.designs:
        raise UserError(f"{path}: no design '{design}'; designs: {', '.join(base.designs)}")
    if design == base.baseline:
        raise UserError(f"{design} is the baseline of {path}; tune another design", parameter="design")
    ranges = [parse_bound(b, design) if isinstance(b, str) else b for b in bounds]
    if not ranges:
        raise UserError(f"give at least one KEY=LOW:HIGH of design '{design}'", parameter="bounds")
    if len({b.name for b in ranges}) != len(ranges):
        raise UserError("each key once", parameter="bounds")
    check_count("", evaluations, TASK_BYTES, minimum=2, parameter="evaluations")
    raw = params.read_toml(path)["designs"][design]
    takes = [name for name in inspect.signature(REGISTRY[raw["controller"]]).parameters]
    for bound in ranges:
        if bound.key not in raw and bound.key not in takes:
            raise UserError(f"{bound.name}: design '{design}' of {path} ({raw['controller']}) has no "
                            f"'{bound.key}' (its controller takes: {', '.join(takes) or 'nothing'})",
                            parameter="bounds")
    goal = parse_objective(objective)
    limits = [parse_constraint(text) for text in constraints]
    goal.check(base, "objective")
    for limit in limits:
        limit.expression.check(base, "constraints")
    chosen = tuple(pick_scenarios(base, list(scenarios) if scenarios else None))
    evaluator = Evaluator(chosen, base.report.realisations_or(realisations), base.comfort[0] if base.comfort else None,
                          executor)
    for bound in ranges:  # the file takes both ends (a gain below zero, an alpha above 1...)
        for value in (bound.low, bound.high):
            try:
                load_study(path, {bound.name: value})
            except UserError as error:
                raise UserError(f"{bound.name}={bound.low:g}:{bound.high:g}: {error}", parameter="bounds") from None

    memo: dict[tuple, tuple[float, dict]] = {}

    def score(points: Sequence[tuple]) -> None:
        fresh = [p for p in dict.fromkeys(points) if p not in memo]
        if not fresh:
            return
        studies = [candidate_study(path, design, {b.name: v for b, v in zip(ranges, p)}, duration, compile)
                   for p in fresh]
        keys = [{b.name: v for b, v in zip(ranges, p)} for p in fresh]
        for point, runs in zip(fresh, evaluator.runs(studies, keys)):
            value = evaluator.mean(goal, runs)
            sides = {limit.text: evaluator.mean(limit.expression, runs) for limit in limits}
            violation = sum(limit.violation(sides[limit.text]) for limit in limits)
            penalised = value if violation == 0 and math.isfinite(value) else PENALTY * (1 + violation)
            memo[point] = (penalised, {"objective": value, "constraints": sides, "feasible": violation == 0})
        if progress:
            progress(min(len(memo), evaluations), evaluations)

    def key(x) -> tuple:
        return tuple(float(v) for v in np.clip(np.asarray(x, dtype=float), [b.low for b in ranges],
                                               [b.high for b in ranges]))

    def function(x) -> float:
        point = key(x)
        score([point])
        return memo[point][0]

    def batch(func, xs):  # differential_evolution's "workers": one batch per generation
        points = [key(x) for x in xs]
        score(points)
        return [memo[p][0] for p in points]

    dimension = len(ranges)
    population = max(5 * dimension, evaluations // 3)
    global_budget = max(population, int(evaluations * 0.75))
    generations = max(0, global_budget // population - 1)
    box = [(b.low, b.high) for b in ranges]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        found = optimize.differential_evolution(
            function, box, popsize=max(1, math.ceil(population / dimension)), maxiter=generations,
            init="latinhypercube", seed=seed, polish=False, tol=0.0, updating="deferred", workers=batch)
    left = evaluations - len(memo)
    best = key(found.x)
    low = np.array([b.low for b in ranges])
    span = np.array([b.high for b in ranges]) - low

    def point_of(u) -> tuple:  # the polish works on [0, 1] per parameter
        return key(low + np.clip(np.asarray(u, dtype=float), 0.0, 1.0) * span)

    start = (np.array(best) - low) / span
    if left >= dimension + 2 and limits:  # COBYLA needs n + 2 to start
        # COBYLA keeps the constraints as constraints (a penalty's cliff stalls a line search)
        def plain(u) -> float:
            point = point_of(u)
            score([point])
            return memo[point][1]["objective"]

        def margin(u, limit: Constraint) -> float:
            point = point_of(u)
            score([point])
            side = memo[point][1]["constraints"][limit.text]
            return limit.bound - side if limit.symbol in ("<", "<=") else side - limit.bound

        rules = [{"type": "ineq", "fun": functools.partial(margin, limit=limit)} for limit in limits]
        rules += [{"type": "ineq", "fun": lambda u, i=i: u[i]} for i in range(dimension)]
        rules += [{"type": "ineq", "fun": lambda u, i=i: 1.0 - u[i]} for i in range(dimension)]
        optimize.minimize(plain, start, method="COBYLA", constraints=rules,
                          options={"maxiter": left, "rhobeg": 0.1, "tol": 1e-5})
    elif left > 0:
        optimize.minimize(lambda u: function(low + np.clip(u, 0.0, 1.0) * span), start, method="Powell",
                          bounds=[(0.0, 1.0)] * dimension, options={"maxfev": left, "xtol": 1e-4, "ftol": 1e-7})
    best = min(memo, key=lambda p: memo[p][0])  # the best of every point scored
    score_of = memo[best][1]
    return TuneResult(design, {b.name: v for b, v in zip(ranges, best)}, score_of["objective"],
                      score_of["constraints"], len(memo), time.monotonic() - started, goal.text,
                      score_of["feasible"])


# -- the tuned design file ----------------------------------------------------------------------------
def _moved(value: str, source: Path, target: Path) -> str:
    absolute = (source / value).resolve()
    if os.path.commonpath([absolute, target]) == os.path.commonpath([absolute, Path(absolute.anchor)]):
        return absolute.as_posix()  # nothing in common but the root: the absolute path reads better
    return Path(os.path.relpath(absolute, target)).as_posix()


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
    data = copy.deepcopy(params.read_toml(path))
    source, target = path.resolve().parent, out.resolve().parent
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
