"""Parameter sweeps of a design file: every grid point, scenario and design, scored.

A sweep varies parameters of a design file by their dotted names
(:mod:`mrcontrol.study.grid`: ``designs.skyhook.c_sky``, ``scenarios.highway_80.speed``,
``model.corners.front.suspension_stiffness``, ``dampers.corners.command_max``, ``sample_rate``;
a ``*`` stands for every table at that place that holds the key, ``scenarios.*.speed``), all set
to the same value. Several parameters make a grid: their product.

Each grid point is a variant of the study (:meth:`mrcontrol.study.Study.with_values`, no file
read again) and is scored (:meth:`mrcontrol.study.Study.evaluate`): one row per grid point, scenario and
design, with the parameter values, each scored signal's ``rms``, ``max``, ``d_rms``
and their ratios to the baseline design, and, for the comfort signals, the ISO 2631-1
``a_w``, ``vdv``, ``mtvv``, ``crest_factor`` and ``band``. Columns are named
``<signal>.<index>``, ratios ``<signal>.<index>_ratio``. :func:`write_table` writes them as CSV, or as
Parquet for a ``.parquet`` path (the same columns; pyarrow optional). :func:`sweep` returns them as a
:class:`SweepResult`, a list that shows itself (docs/display.md): the designs against the baseline at each
grid point in Jupyter, :meth:`SweepResult.plot`, :meth:`SweepResult.to_pandas`.

Grid points run on any :class:`concurrent.futures.Executor` (one task per point), or
in this process without one. A closed loop is built once per worker and reused for
every grid point that changes only scenario keys (road, speed, seed, duration); a
change of a model, damper or design key builds that design's loop anew (the loops
of the other designs are kept).

A grid of design keys alone (``designs.skyhook.*``) runs at each point only the designs it changes,
with the baseline; the other designs (the clairvoyant bounds among them) run once, in a task of their
own, and their rows are repeated at every point (:func:`shared_designs`): a run depends on its own
design, the vehicle, the dampers and the road, and a bound's optimum not on its warm start (its cached
solution is keyed without it, :mod:`mrcontrol.bound.cache`). The rows are those of a sweep that runs
every design at every point, in the same order.

Examples
--------
>>> rows_of(Evaluation("f.toml", "passive", ()), {"x": 1.0})
[]
"""

from __future__ import annotations

import itertools
import math
import uuid
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from . import execution
from .errors import UserError
from .fileio import atomic_write, figure_format
from .indices import COMFORT_INDEX_NAMES, INDEX_NAMES
from .limits import TASK_BYTES, check_count
from .results import Evaluation
from .tables import Table, columns_of, ratio_table, write_rows
from .study import RunOptions, Study, pick_designs, pick_scenarios
from .study.grid import Parameter, as_parameters, expand_name
from .study.load import model_document

__all__ = ["RATIO_INDICES", "SWEPT_TABLES", "SweepResult", "Task", "columns", "grid_points", "plot", "prepare",
           "quantity_names", "rows_of", "rows_table", "run_point", "run_tasks", "shared_designs", "sweep",
           "sweep_figure", "write_csv", "write_table"]

#: The columns of the ratios of a scored signal's indices (``INDEX_NAMES``) to the baseline design's.
RATIO_INDICES = tuple(f"{index}_ratio" for index in INDEX_NAMES)
#: Where a swept name may start: the keys of a design file that the study reads and checks.
SWEPT_TABLES = ("model", "dampers", "designs", "scenarios", "sample_rate")

# -- running one grid point -----------------------------------------------------
@dataclass(frozen=True)
class Task:
    """One grid point to run: everything a worker needs, picklable."""

    study: Study
    point: dict            # column -> value, as the CSV shows it
    overrides: dict        # concrete dotted name -> value (Study.with_values)
    scenarios: tuple[str, ...]
    designs: tuple[str, ...] | None
    options: RunOptions
    #: what the workers keep this sweep's loops under
    scope: str
    #: the task of the designs no grid point changes (run once; its rows repeated at every point)
    shared: bool = False


def run_point(task: Task) -> list[dict]:
    """Score one grid point: its rows (scenario by scenario, design by design).

    The closed loops are kept in this process for the grid points of the same sweep
    (:func:`mrcontrol.execution.loop_cache`, scoped by the sweep).
    """
    study = task.study.with_values(task.overrides)
    if task.designs is not None:
        study = study.only(task.designs)
    cache = execution.loop_cache(task.scope, task.overrides)
    return rows_of(study.evaluate(list(task.scenarios), cache=cache, options=task.options), task.point)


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
def prepare(study: Study, grid, scenarios: Sequence[str] | None = None, designs: Sequence[str] | None = None,
            options: RunOptions | None = None) -> list[Task]:
    """The tasks of a sweep, every grid point checked by making its variant (nothing runs yet).

    Raises
    ------
    UserError
        An unknown dotted name or scenario or design, a value the file rejects.
    """
    options = options or RunOptions()
    parameters = as_parameters(grid)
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
    chosen = tuple(pick_scenarios(study, list(scenarios) if scenarios else None))
    kept = tuple(pick_designs(study, list(designs) if designs else None).designs)   # each name checked
    targets = {p.name: expand_name(p.name, study.document, model_document(str(study.model))) for p in parameters}
    scope, worker = uuid.uuid4().hex, options.for_tasks()
    changed, fixed = shared_designs(study, [t for found in targets.values() for t in found], kept)
    tasks = [Task(study, {}, {}, chosen, fixed, worker, scope, shared=True)] if fixed else []
    if fixed:
        designs = changed
    for values in itertools.product(*[p.values for p in parameters]):
        point, overrides = {}, {}
        for parameter, value in zip(parameters, values):
            point[parameter.column] = value
            for target in targets[parameter.name]:
                overrides[target] = parameter.setting(value)
        try:
            study.with_values(overrides)
        except UserError as error:
            raise UserError(f"{', '.join(p.column + '=' + repr(point[p.column]) for p in parameters)}: "
                            f"{error}", parameter="grid") from None
        tasks.append(Task(study, point, overrides, chosen, tuple(designs) if designs else None, worker, scope))
    return tasks


def shared_designs(study: Study, targets: Sequence[str], designs: Sequence[str]) -> tuple[tuple, tuple]:
    """``(changed, fixed)``: of ``designs`` (those a sweep runs, the baseline among them), those the swept
    ``targets`` (concrete dotted names) change, with the baseline, and the others, which run once
    (:func:`run_tasks`). ``fixed`` is empty where a target is not a design's key, or is the baseline's:
    then every design runs at every point.

    >>> from mrcontrol.study import load_study
    >>> shared_designs(load_study("designs/savaresi2010.toml"), ["designs.skyhook.c_sky"],
    ...                ["passive_hard", "skyhook", "groundhook"])
    (('passive_hard', 'skyhook'), ('passive_hard', 'groundhook'))
    """
    if not all(target.startswith("designs.") for target in targets):
        return tuple(designs), ()
    swept = {target.split(".")[1] for target in targets}
    if study.baseline in swept:
        return tuple(designs), ()
    changed = tuple(name for name in designs if name in swept or name == study.baseline)
    fixed = tuple(name for name in designs if name not in swept)
    return changed, fixed if len(fixed) > 1 else ()   # the baseline alone: nothing to share


def grid_points(tasks: Sequence[Task]) -> int:
    """The grid points of :func:`prepare`'s tasks (its task of the shared designs is not one)."""
    return sum(not task.shared for task in tasks)


def sweep(study: Study, grid, scenarios: Sequence[str] | None = None, *, designs: Sequence[str] | None = None,
          options: RunOptions | None = None) -> list[dict]:
    """Run a study over a grid of parameter values.

    Parameters
    ----------
    study : Study
        The study (:func:`mrcontrol.study.load_study`).
    grid : mapping or sequence
        ``{dotted name: values}``, or :class:`~mrcontrol.study.grid.Parameter` objects, or ``--param``
        strings (``"designs.skyhook.c_sky=5000:20000:7"``); their product is the grid.
    scenarios : sequence of str, optional
        The scenarios to run (default: all).
    designs : sequence of str, optional
        Only these designs (and the baseline, for the ratios).
    options : RunOptions, optional
        How to run: every scenario's ``duration``, ``compile``, the ``executor`` the grid points
        run on (one task each; default here, one after another), ``progress(done, total)`` after
        each grid point.

    Returns
    -------
    SweepResult
        A list of dicts: one row per grid point, scenario and design (see the module docstring), which
        shows itself (:class:`SweepResult`).

    Examples
    --------
    >>> from mrcontrol.study import load_study
    >>> rows = sweep(load_study("designs/benchmark_quarter_skyhook.toml"),
    ...              {"scenarios.iso_c_20.speed": [10.0, 20.0]}, options=RunOptions(duration=0.2))
    >>> [(row["scenarios.iso_c_20.speed"], row["design"]) for row in rows]
    [(10.0, 'passive'), (10.0, 'skyhook'), (20.0, 'passive'), (20.0, 'skyhook')]
    >>> rows.table().dicts()[1]["body_acceleration.rms_ratio"] == rows[1]["body_acceleration.rms_ratio"]
    True
    """
    options = options or RunOptions()
    parameters = as_parameters(grid)
    rows = run_tasks(prepare(study, parameters, scenarios, designs, options), options)
    return SweepResult(rows, study.baseline, parameters, str(study.file))


def run_tasks(tasks: Sequence[Task], options: RunOptions | None = None) -> list[dict]:
    """Run the tasks of :func:`prepare` on ``options``' executor (see :func:`sweep`); the rows in grid order."""
    options = options or RunOptions()
    results = execution.run_tasks(run_point, [(task,) for task in tasks], options.executor, options.progress,
                                  options.journal)
    shared = [rows for task, rows in zip(tasks, results) if task.shared]
    if not shared:
        return [row for rows in results for row in rows]
    order = {name: number for number, name in enumerate(tasks[0].study.designs)}
    merged = []
    for task, rows in zip(tasks, results):
        if task.shared:
            continue
        own = {(row["scenario"], row["design"]) for row in rows}
        found = rows + [{**task.point, **row} for row in shared[0] if (row["scenario"], row["design"]) not in own]
        scenarios = {name: number for number, name in enumerate(task.scenarios)}
        merged += sorted(found, key=lambda row: (scenarios[row["scenario"]], order[row["design"]]))
    return merged


# -- output -----------------------------------------------------------------------
def quantity_names(study) -> list[str]:
    """The columns of scored quantities a sweep of ``study`` gives (``<signal>.<index>``)."""
    names = [f"{signal}.{index}" for signal in study.signals
             for index in INDEX_NAMES + RATIO_INDICES]
    return names + [f"{signal}.{index}" for signal in study.comfort for index in COMFORT_INDEX_NAMES]


def columns(rows: Sequence[Mapping]) -> list[str]:
    """Every column of ``rows``, in the order they first appear.

    >>> columns([{"a": 1, "b": 2}, {"a": 3, "c": 4}, {"a": 5, "b": 6}])
    ['a', 'b', 'c']
    """
    return columns_of(rows)


def rows_table(rows: Sequence[Mapping]) -> Table:
    """The rows as a :class:`~mrcontrol.tables.Table`: the columns of the CSV (:func:`columns`), ``None`` where a
    row has no value."""
    return Table.from_dicts(rows, columns(rows), keys=0)


def write_csv(rows: Sequence[Mapping], path: str | Path) -> None:
    """The rows as CSV (floats in their shortest round-trip form), written whole or not at all."""
    rows_table(rows).write_csv(path)


def write_table(rows: Sequence[Mapping], path: str | Path) -> None:
    """The rows as CSV, or as Parquet for a ``.parquet`` ``path`` (the same columns; needs pyarrow: refused in one
    line without it, :func:`mrcontrol.tables.check_table_path`), written whole or not at all."""
    write_rows(rows, path)   # the columns of the CSV: columns(rows)


class SweepResult(list):
    """The rows of :func:`sweep`: a list of dicts (one per grid point, scenario and design, as the CSV's), which
    shows itself: in Jupyter the table of designs against the baseline (:meth:`table`), :meth:`plot` the ratios
    against the first parameter, :meth:`to_pandas` the CSV's table, :meth:`write` the CSV or Parquet file.

    Attributes
    ----------
    baseline : str or None
        The design the ratios are to.
    parameters : tuple of Parameter
        The swept parameters (their ``column`` start each row).
    file : str
        The design file.
    """

    def __init__(self, rows: Sequence[Mapping] = (), baseline: str | None = None,
                 parameters: Sequence[Parameter] = (), file: str = ""):
        super().__init__(rows)
        self.baseline = baseline
        self.parameters = tuple(parameters)
        self.file = file

    def table(self) -> Table:
        """The designs against the baseline (:func:`mrcontrol.tables.ratio_table`): per row the parameters, the
        scenario and the design, each scored signal's rms and its ratio, each comfort signal's a_w and its ratio
        (to the baseline's at the same grid point, on the same scenario)."""
        keys = [p.column for p in self.parameters] + ["scenario", "design"]
        return ratio_table(self, keys, self.baseline, f"{self.file}: ratios to {self.baseline}".lstrip(": "))

    def _repr_html_(self) -> str:
        return self.table().to_html()

    def to_pandas(self):
        """The rows as a ``pandas.DataFrame`` with the columns of the CSV (needs pandas)."""
        return rows_table(self).to_pandas()

    def write(self, path: str | Path) -> None:
        """:func:`write_table`: CSV, or Parquet for a ``.parquet`` path."""
        write_table(self, path)

    def plot(self, indices: Sequence[str] = ("rms_ratio", "a_w_ratio"), signals: Sequence[str] | None = None,
             title: str = ""):
        """Each quantity of ``indices`` (``rms``, ``max``, ``d_rms``, their ``_ratio``, ``a_w``, ``a_w_ratio``,
        ``vdv``, ...) against the first parameter, one line per design and scenario (:func:`sweep_figure`);
        returns the ``matplotlib.figure.Figure``."""
        if not self.parameters:
            raise UserError("a sweep's rows without their parameters: nothing to draw against", parameter="rows")
        found = [{**row, **{name: value for name, value in entry.items() if name.endswith(".a_w_ratio")}}
                 for row, entry in zip(self, self.table().dicts())]
        return sweep_figure(found, self.parameters, indices, title or self.file, signals)


def sweep_figure(rows: Sequence[Mapping], parameters: Sequence[Parameter], indices: Sequence[str] = ("rms", "a_w"),
                 title: str = "", signals: Sequence[str] | None = None):
    """Each scored quantity against the first parameter: one line per design and scenario; the
    ``matplotlib.figure.Figure``.

    ``indices`` picks the quantities: every column ``<signal>.<index>`` with ``index`` in
    it (``rms``, ``max``, ``d_rms``, their ``_ratio``, ``a_w``, ``vdv``, ``mtvv``,
    ``crest_factor``), of the ``signals`` given (default: all). With several parameters,
    the others' values join the line labels.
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
    return figure


def plot(rows: Sequence[Mapping], parameters: Sequence[Parameter], path: str | Path,
         indices: Sequence[str] = ("rms", "a_w"), title: str = "",
         signals: Sequence[str] | None = None) -> None:
    """:func:`sweep_figure` written to ``path``, its format following the file's suffix (png, pdf, svg)."""
    figure = sweep_figure(rows, parameters, indices, title, signals)
    suffix = figure_format(path)
    with atomic_write(path, "wb") as stream:
        figure.savefig(stream, format=suffix, dpi=120)
