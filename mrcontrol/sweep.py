"""Parameter sweeps of a design file: every grid point, scenario and design, scored.

A sweep varies parameters of a design file by their dotted names, the names
:func:`mrcontrol.designs.load_study` takes as overrides: ``designs.skyhook.c_sky``,
``scenarios.highway_80.speed``, ``model.corners.front.suspension_stiffness`` (every
vehicle file of the study), ``dampers.corners.command_max`` (the damper file named at
``dampers.corners``), ``sample_rate``. A ``*`` in a name stands for every table at
that place that holds the key (``scenarios.*.speed``, ``model.corners.*.tyre_stiffness``,
``designs.*.c_sky``), all set to the same value. Several parameters make a grid: their product.

Each grid point loads the study with its overrides and scores it
(:meth:`mrcontrol.designs.Study.evaluate`): one row per grid point, scenario and
design, with the parameter values, each scored signal's ``rms``, ``max``, ``d_rms``
and their ratios to the baseline design, and, for the comfort signals, the ISO 2631-1
``a_w``, ``vdv``, ``mtvv``, ``crest_factor`` and ``band``. Columns are named
``<signal>.<index>``, ratios ``<signal>.<index>_ratio``.

Grid points run on any :class:`concurrent.futures.Executor` (one task per point), or
in this process without one. A closed loop is built once per worker and reused for
every grid point that changes only scenario keys (road, speed, seed, duration); a
change of a model, damper or design key builds that design's loop anew (the loops
of the other designs are kept).

Examples
--------
>>> parameter = parse_parameter("designs.skyhook.c_sky=5000:20000:4")
>>> parameter.name, parameter.values
('designs.skyhook.c_sky', (5000, 10000, 15000, 20000))
>>> parse_parameter("designs.skyhook.c_sky=5e3:2e4:3").values
(5000.0, 12500.0, 20000.0)
>>> parse_parameter("scenarios.*.speed=20:80:4 km/h").setting(20.0)
{'value': 20.0, 'unit': 'km/h'}
"""

from __future__ import annotations

import csv
import itertools
import math
import re
import uuid
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import Executor
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from . import execution, params
from .designs import load_study, pick_scenarios
from .errors import UserError
from .fileio import atomic_write
from .indices import COMFORT_INDEX_NAMES, INDEX_NAMES
from .limits import TASK_BYTES, check_count
from .results import Evaluation

#: The columns of the ratios of a scored signal's indices (``INDEX_NAMES``) to the baseline design's.
RATIO_INDICES = tuple(f"{index}_ratio" for index in INDEX_NAMES)
#: Where a swept name may start: the keys of a design file that the study reads and checks.
SWEPT_TABLES = ("model", "dampers", "designs", "scenarios", "sample_rate")

_SYNTAX = re.compile(r"^\s*(?P<name>[^=\s]+)\s*=\s*(?P<start>[^:\s]+):(?P<stop>[^:\s]+):(?P<count>[^:\s]+)"
                     r"(?:\s+(?P<unit>\S.*?))?\s*$")
#: ``NAME=V1,V2,...`` (a list of values, e.g. the horizons 1,5,20)
_LIST = re.compile(r"^\s*(?P<name>[^=\s]+)\s*=\s*(?P<values>[^:,\s]+(?:,[^:,\s]+)+)(?:\s+(?P<unit>\S.*?))?\s*$")
_NAME = re.compile(r"^[A-Za-z_][\w-]*$")


@dataclass(frozen=True)
class Parameter:
    """One swept parameter: a dotted name and its values, in the file's unit or in ``unit``.

    Attributes
    ----------
    name : str
        Dotted name in the design file (``*`` for every table at that place).
    values : tuple of float or int
        The values, in order.
    unit : str
        ``""``: the values are in the unit the key is read in (SI); else a unit of
        :data:`mrcontrol.params.UNITS` (``km/h``, ``kN/m``...), written as ``{value, unit}``.
    """

    name: str
    values: tuple
    unit: str = ""

    @property
    def column(self) -> str:
        """The CSV column: the name, with the unit in brackets when one is given."""
        return f"{self.name} [{self.unit}]" if self.unit else self.name

    def setting(self, value):
        """What the design file gets for ``value``: the number, or ``{value, unit}``."""
        return {"value": value, "unit": self.unit} if self.unit else value


def _number(text: str, what: str, spec: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not math.isfinite(value):
        raise UserError(f"{spec!r}: {what} must be a number, got {text!r}", parameter="grid")
    return value


def parse_parameter(spec: str) -> Parameter:
    """A :class:`Parameter` from ``NAME=START:STOP:COUNT`` or ``NAME=V1,V2,...`` (optionally
    followed by a unit).

    ``COUNT`` values spaced evenly from ``START`` to ``STOP``, or the listed values; whole
    numbers when they are all written as integers (seeds, horizons).

    Raises
    ------
    UserError
        A malformed name, range or value, or ``COUNT`` below 1.

    Examples
    --------
    >>> parse_parameter("designs.mpc_passive.horizon=1,5,20").values
    (1, 5, 20)
    """
    listed = _LIST.match(spec)
    match = listed or _SYNTAX.match(spec)
    if not match:
        raise UserError(f"{spec!r}: expected NAME=START:STOP:COUNT [UNIT] or NAME=V1,V2,... [UNIT], "
                        f"e.g. designs.skyhook.c_sky=5000:20000:7", parameter="grid")
    name = match["name"]
    if not all(part == "*" or _NAME.match(part) for part in name.split(".")):
        raise UserError(f"{spec!r}: expected a dotted name such as scenarios.highway.speed, got {name!r}",
                        parameter="grid")
    if listed:
        texts = match["values"].split(",")
        values = tuple(_number(text, "every value", spec) for text in texts)
        if all(re.fullmatch(r"[+-]?\d+", text) for text in texts):
            values = tuple(int(v) for v in values)
        return Parameter(name, values, (match["unit"] or "").strip())
    start = _number(match["start"], "START", spec)
    stop = _number(match["stop"], "STOP", spec)
    if not re.fullmatch(r"\d+", match["count"]) or int(match["count"]) < 1:
        raise UserError(f"{spec!r}: COUNT must be a whole number >= 1, got {match['count']!r}", parameter="grid")
    count = check_count(f"{name} COUNT", int(match["count"]), TASK_BYTES, parameter="grid")
    spaced = np.linspace(start, stop, count)
    whole = all(re.fullmatch(r"[+-]?\d+", match[k]) for k in ("start", "stop"))
    if whole and np.all(spaced == np.round(spaced)):
        values = tuple(int(v) for v in np.round(spaced))
    else:
        values = tuple(float(v) for v in spaced)
    return Parameter(name, values, (match["unit"] or "").strip())


def _as_parameters(grid) -> list[Parameter]:
    if isinstance(grid, Mapping):
        return [Parameter(name, tuple(values)) for name, values in grid.items()]
    return [parse_parameter(item) if isinstance(item, str) else item for item in grid]


def expand_name(name: str, design: dict, model: dict) -> list[str]:
    """Every concrete dotted name ``name`` stands for.

    A ``*`` stands for every table at its place that holds the rest of the name
    (``designs.*.c_sky``: the designs that have a ``c_sky``). ``design`` and ``model``
    are the raw tables of the design file and of its vehicle file (for ``model.`` names).

    Examples
    --------
    >>> expand_name("designs.*.c_sky", {"designs": {"a": {"c_sky": 1.0}, "b": {}}}, {})
    ['designs.a.c_sky']
    """
    parts = name.split(".")
    if "*" not in parts:
        return [name]
    if parts[-1] == "*":
        raise UserError(f"{name}: '*' stands for tables; the last part must be a key", parameter="grid")
    if parts[0] == "dampers":
        raise UserError(f"{name}: name the site of a damper key (dampers.corners.command_max); "
                        f"'*' is not taken there", parameter="grid")
    start = 1 if parts[0] == "model" else 0

    def matches(node, rest: list[str]) -> list[list[str]]:
        if len(rest) == 1:
            return [rest] if rest[0] in node else []
        keys = [k for k, v in node.items() if isinstance(v, dict)] if rest[0] == "*" else [rest[0]]
        found = []
        for key in keys:
            child = node.get(key)
            if isinstance(child, dict):
                found += [[key] + tail for tail in matches(child, rest[1:])]
        return found

    found = matches(model if start else design, parts[start:])
    if not found:
        raise UserError(f"{name}: no table of the {'vehicle' if start else 'design'} file matches "
                        f"(a '*' matches the tables that hold the key '{parts[-1]}')", parameter="grid")
    return [".".join(parts[:start] + tail) for tail in found]


# -- running one grid point -----------------------------------------------------
@dataclass(frozen=True)
class Task:
    """One grid point to run: everything a worker needs, picklable."""

    path: str
    point: dict            # column -> value, as the CSV shows it
    overrides: dict        # concrete dotted name -> value for load_study
    scenarios: tuple[str, ...]
    designs: tuple[str, ...] | None
    duration: float | None
    sweep_id: str
    #: compile the loops (None: the design file's choice, else the default)
    compile: bool | None = None


def _load(task: Task):
    study = load_study(task.path, task.overrides).with_overrides(duration=task.duration, compile=task.compile)
    if task.designs is not None:
        kept = set(task.designs) | {study.baseline}
        study = replace(study, designs={name: d for name, d in study.designs.items() if name in kept})
    return study


def run_point(task: Task) -> list[dict]:
    """Score one grid point: its rows (scenario by scenario, design by design).

    The closed loops are kept in this process for the grid points of the same sweep
    (:func:`mrcontrol.execution.loop_cache`, scoped by the sweep's id).
    """
    study = _load(task)
    cache = execution.loop_cache((task.path, task.sweep_id), task.overrides)
    results = study.evaluate(list(task.scenarios), cache=cache)
    return rows_of(results, task.point)


def rows_of(results: Evaluation, point: Mapping) -> list[dict]:
    """The rows of one :meth:`Study.evaluate` result, each starting with ``point``: the
    indices of every scored signal (``INDEX_NAMES``), their ratios, and the comfort figures
    (``COMFORT_INDEX_NAMES``) of every comfort signal."""
    rows = []
    for scenario in results.scenarios:
        for design in scenario.designs:
            row = {**point, "scenario": scenario.name, "design": design.name}
            for signal in design.signals.values():
                values, ratios = signal.indices.to_json(), signal.ratios.to_json()
                for index in INDEX_NAMES:
                    row[f"{signal.name}.{index}"] = values[index]
                for index in INDEX_NAMES:
                    row[f"{signal.name}.{index}_ratio"] = ratios[index]
            for name, figures in design.comfort.items():
                for index in COMFORT_INDEX_NAMES:
                    row[f"{name}.{index}"] = getattr(figures, index)
            rows.append(row)
    return rows


# -- the sweep -------------------------------------------------------------------
def prepare(path: str | Path, grid, scenarios: Sequence[str] | None = None,
            designs: Sequence[str] | None = None, duration: float | None = None,
            compile: bool | None = None) -> list[Task]:
    """The tasks of a sweep, every grid point checked by loading it (nothing runs yet).

    Raises
    ------
    UserError
        An unknown dotted name or scenario or design, a value the file rejects.
    """
    path = Path(path)
    parameters = _as_parameters(grid)
    if not parameters:
        raise UserError("a sweep needs at least one NAME=START:STOP:COUNT", parameter="grid")
    names = [p.name for p in parameters]
    check_count("grid points (the product of the COUNTs)", math.prod(len(p.values) for p in parameters),
                TASK_BYTES, parameter="grid")
    if len(set(names)) != len(names):
        raise UserError(f"each name once; {names} repeats one", parameter="grid")
    for name in names:
        if name.split(".")[0] not in SWEPT_TABLES:
            raise UserError(f"{name}: expected a name under {', '.join(SWEPT_TABLES)} "
                            f"(a model, damper, design or scenario parameter)", parameter="grid")
    study = load_study(path).with_overrides(duration=duration)
    chosen = tuple(pick_scenarios(study, list(scenarios) if scenarios else None))
    if designs:
        for name in designs:
            if name not in study.designs:
                raise UserError(f"{path}: no design '{name}'; designs: {', '.join(study.designs)}")
    raw_design = params.read_toml(path)
    raw_model = params.read_toml(study.model)
    targets = {p.name: expand_name(p.name, raw_design, raw_model) for p in parameters}
    sweep_id = uuid.uuid4().hex
    tasks = []
    for values in itertools.product(*[p.values for p in parameters]):
        point, overrides = {}, {}
        for parameter, value in zip(parameters, values):
            point[parameter.column] = value
            for target in targets[parameter.name]:
                overrides[target] = parameter.setting(value)
        try:
            load_study(path, overrides)
        except UserError as error:
            raise UserError(f"{', '.join(p.column + '=' + repr(point[p.column]) for p in parameters)}: "
                            f"{error}", parameter="grid") from None
        tasks.append(Task(str(path.resolve()), point, overrides, chosen, tuple(designs) if designs else None,
                          duration, sweep_id, compile))
    return tasks


def sweep(path: str | Path, grid, scenarios: Sequence[str] | None = None, executor: Executor | None = None,
          *, designs: Sequence[str] | None = None, duration: float | None = None,
          progress: Callable[[int, int], None] | None = None, compile: bool | None = None) -> list[dict]:
    """Run a design file over a grid of parameter values.

    Parameters
    ----------
    path : path-like
        The design file.
    grid : mapping or sequence
        ``{dotted name: values}``, or :class:`Parameter` objects, or ``--param``
        strings (``"designs.skyhook.c_sky=5000:20000:7"``); their product is the grid.
    scenarios : sequence of str, optional
        The scenarios to run (default: all).
    executor : concurrent.futures.Executor, optional
        Where the grid points run (one task each); default: here, one after another.
    designs : sequence of str, optional
        Only these designs (and the baseline, for the ratios).
    duration : float, optional
        Every scenario's duration, s (as ``mrcontrol simulate --duration``).
    progress : callable, optional
        ``progress(done, total)`` after each grid point.
    compile : bool, optional
        Compile the closed loops (default: the design file's ``compile``, else
        :func:`mrcontrol.compiled.default_compile`).

    Returns
    -------
    list of dict
        One row per grid point, scenario and design (see the module docstring).

    Examples
    --------
    >>> rows = sweep("designs/benchmark_quarter_skyhook.toml", {"scenarios.iso_c_20.speed": [10.0, 20.0]},
    ...              duration=0.2)
    >>> [(row["scenarios.iso_c_20.speed"], row["design"]) for row in rows]
    [(10.0, 'passive'), (10.0, 'skyhook'), (20.0, 'passive'), (20.0, 'skyhook')]
    """
    return run_tasks(prepare(path, grid, scenarios, designs, duration, compile), executor, progress)


def run_tasks(tasks: Sequence[Task], executor: Executor | None = None,
              progress: Callable[[int, int], None] | None = None) -> list[dict]:
    """Run the tasks of :func:`prepare` (see :func:`sweep`); the rows in grid order."""
    results = execution.run_tasks(run_point, [(task,) for task in tasks], executor, progress)
    return [row for rows in results for row in rows]


# -- output -----------------------------------------------------------------------
def quantity_names(study) -> list[str]:
    """The columns of scored quantities a sweep of ``study`` gives (``<signal>.<index>``)."""
    names = [f"{signal}.{index}" for signal in study.signals
             for index in INDEX_NAMES + RATIO_INDICES]
    return names + [f"{signal}.{index}" for signal in study.comfort for index in COMFORT_INDEX_NAMES]


def columns(rows: Sequence[Mapping]) -> list[str]:
    """Every column of ``rows``, in the order they first appear."""
    seen: dict[str, None] = {}
    for row in rows:
        seen.update(dict.fromkeys(row))
    return list(seen)


def write_csv(rows: Sequence[Mapping], path: str | Path) -> None:
    """The rows as CSV (floats in their shortest round-trip form), written whole or not at all."""
    names = columns(rows)
    with atomic_write(path) as stream:
        writer = csv.writer(stream, lineterminator="\n")
        writer.writerow(names)
        for row in rows:
            writer.writerow([_text(row.get(name, "")) for name in names])


def _text(value) -> str:
    if isinstance(value, float):
        return repr(value)
    return str(value)


def plot(rows: Sequence[Mapping], parameters: Sequence[Parameter], path: str | Path,
         indices: Sequence[str] = ("rms", "a_w"), title: str = "",
         signals: Sequence[str] | None = None) -> None:
    """Each scored quantity against the first parameter: one line per design and scenario.

    ``indices`` picks the quantities: every column ``<signal>.<index>`` with ``index`` in
    it (``rms``, ``max``, ``d_rms``, their ``_ratio``, ``a_w``, ``vdv``, ``mtvv``,
    ``crest_factor``), of the ``signals`` given (default: all). With several parameters,
    the others' values join the line labels. The figure's format follows the file's
    suffix (png, pdf, svg).
    """
    from matplotlib.figure import Figure

    from .plotting import line_styles

    first, others = parameters[0], list(parameters[1:])
    swept = [p.column for p in parameters]
    quantities = [name for name in columns(rows) if "." in name and name not in swept
                  and name.rsplit(".", 1)[1] in indices
                  and (signals is None or name.rsplit(".", 1)[0] in signals)]
    if not quantities:
        raise UserError(f"no column with index {', '.join(indices)}"
                        + (f" of signal {', '.join(signals)}" if signals else "") + " in the sweep",
                        parameter="indices")
    lines: dict[tuple, list[Mapping]] = {}
    for row in rows:
        key = (row["design"], row["scenario"], *[row[p.column] for p in others])
        lines.setdefault(key, []).append(row)
    width = 2 if len(quantities) > 1 else 1
    height = math.ceil(len(quantities) / width)
    figure = Figure(figsize=(6.0 * width, 3.2 * height), layout="constrained")
    axes = figure.subplots(height, width, squeeze=False).ravel()
    styles = line_styles(len(lines))  # 15 lines do not repeat the 10 default colours
    for axis, quantity in zip(axes, quantities):
        for style, ((design, scenario, *rest), members) in zip(styles, lines.items()):
            label = " ".join([design, scenario] + [f"{p.name}={v}" for p, v in zip(others, rest)])
            x = [row[first.column] for row in members]
            y = [row.get(quantity, math.nan) for row in members]
            axis.plot(x, y, marker="o", markersize=3, label=label, **style)
        axis.set_xlabel(first.column)
        axis.set_ylabel(quantity, fontsize=8)
        axis.grid(True, alpha=0.3)
    for axis in axes[len(quantities):]:
        axis.set_visible(False)
    axes[0].legend(fontsize=7)
    if title:
        figure.suptitle(title, fontsize=10)
    suffix = Path(path).suffix.lstrip(".") or "png"
    with atomic_write(path, "wb") as stream:
        figure.savefig(stream, format=suffix, dpi=120)
