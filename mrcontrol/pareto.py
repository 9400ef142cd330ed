"""Trade-off fronts: two objectives of every design family of a study, and the points no other beats.

Each design family is one design of the file with one of its gains swept
(:data:`FAMILIES`: skyhook ``c_sky``, groundhook ``c_ground``, hybrid ``alpha``, the MPC's
``acceleration_weight``), beside the passive family (the MR damper held at a constant
command, from the lowest to the highest) and every other design of the file as a single
point (the baseline among them; a clairvoyant bound where the study has one). Both axes
are expressions of :mod:`mrcontrol.tune` (``a_w``, ``ratio(tyre_deflection.rms)``...),
averaged over the study's scenarios and road realisations, and both are minimised: a
point is on its family's front when no point of the family is at least as low on both
axes and lower on one (``front``), and on the overall front when no point of any family is
(``overall``).

:func:`pareto` returns a :class:`Front`, a list of the points that shows itself (docs/display.md);
:func:`write_table` writes them as CSV, or as Parquet for a ``.parquet`` path (pyarrow optional).

Examples
--------
>>> non_dominated([(1.0, 3.0), (2.0, 2.0), (2.5, 2.5), (3.0, 1.0)])
[True, True, False, True]
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from .controllers import MPC, Groundhook, Hybrid, Passive, Skyhook
from .errors import UserError
from .fileio import atomic_write, figure_format
from .limits import TASK_BYTES, check_count
from .study import Design, RunOptions, Study, pick_scenarios
from .study.candidates import Candidates, sampled_cars
from .study.grid import Parameter, parse_parameter
from .study.objectives import parse_objective
from .tables import Table

__all__ = ["FAMILIES", "PASSIVE_FAMILY", "PASSIVE_POINTS", "Front", "Point", "front_figure", "front_table",
           "non_dominated", "pareto", "parse_axes", "plot", "write_csv", "write_table"]

#: controller class -> the gain its family sweeps and the values (CHOICE, docs/tuning.md): gains
#: from 0 to about twice the critical damping of a car body on its suspension (2 sqrt(k m),
#: 4903 N s/m on the seed 002 quarter car), alpha over its whole range, the MPC's weight on
#: body acceleration over four decades around the other weights' scale
FAMILIES: dict[type, tuple[str, tuple[float, ...]]] = {
    Skyhook: ("c_sky", tuple(float(v) for v in np.linspace(0.0, 10000.0, 9))),
    Groundhook: ("c_ground", tuple(float(v) for v in np.linspace(0.0, 10000.0, 9))),
    Hybrid: ("alpha", tuple(float(v) for v in np.linspace(0.0, 1.0, 9))),
    MPC: ("acceleration_weight", tuple(float(v) for v in np.logspace(-2, 2, 5))),
}
#: the name of the passive family (the MR damper at a constant command)
PASSIVE_FAMILY = "passive_command"
#: points of the passive family, lowest to highest command
PASSIVE_POINTS = 9


def non_dominated(points: Sequence[tuple[float, float]]) -> list[bool]:
    """For each point, whether no other point is at least as low on both axes and lower on one."""
    flags = []
    for i, (x, y) in enumerate(points):
        beaten = any(a <= x and b <= y and (a < x or b < y) for j, (a, b) in enumerate(points) if j != i)
        flags.append(not beaten and math.isfinite(x) and math.isfinite(y))
    return flags


@dataclass(frozen=True)
class Point:
    """One scored design: its family, design, the values set, and the two axes."""

    family: str
    design: str
    settings: tuple[tuple[str, float], ...]
    kind: str                 # "family", "passive", "design", "baseline" or "bound"
    actuation: str = "mr"     # of the design: "passive", "mr" or "active"
    x: float = math.nan
    y: float = math.nan
    front: bool = False
    overall: bool = False


def parse_axes(text: str) -> tuple:
    """The two :class:`~mrcontrol.tune.Expression` of ``--axes EXPR,EXPR``.

    Examples
    --------
    >>> [axis.text for axis in parse_axes("a_w, ratio(tyre_deflection.rms)")]
    ['a_w', 'ratio(tyre_deflection.rms)']
    """
    parts = [part.strip() for part in _split_axes(text)]
    if len(parts) != 2 or not all(parts):
        raise UserError(f"{text!r}: expected two expressions separated by a comma, e.g. a_w,tyre_deflection.rms",
                        parameter="axes")
    return tuple(parse_objective(part, "axes") for part in parts)


def _split_axes(text: str) -> list[str]:
    """Split at the commas outside brackets (``ratio(a, b)`` stays one part, and fails later)."""
    parts, depth, current = [], 0, ""
    for char in text:
        depth += char == "("
        depth -= char == ")"
        if char == "," and depth == 0:
            parts.append(current)
            current = ""
        else:
            current += char
    return parts + [current]


def _family(study: Study, design: str, parameters: Sequence[Parameter]) -> list[tuple[Point, Study]]:
    """The points of ``design`` over the grid of ``parameters`` (``designs.DESIGN.KEY``)."""
    if design not in study.designs:
        raise UserError(f"{study.file}: no design '{design}'; designs: {', '.join(study.designs)}")
    for parameter in parameters:
        parts = parameter.name.split(".")
        if len(parts) != 3 or parts[:2] != ["designs", design]:
            raise UserError(f"{parameter.name}: expected a key of design {design}, designs.{design}.KEY")
    check_count("grid points (the product of the COUNTs)", math.prod(len(p.values) for p in parameters),
                TASK_BYTES, parameter="parameters")
    found = []
    for values in itertools.product(*[p.values for p in parameters]):
        overrides = {p.name: p.setting(v) for p, v in zip(parameters, values)}
        try:
            candidate = study.with_values(overrides)
        except UserError as error:
            raise UserError(f"{', '.join(f'{k}={v}' for k, v in overrides.items())}: {error}",
                            parameter="parameters") from None
        settings = tuple((p.name, float(v)) for p, v in zip(parameters, values))
        found.append((Point(design, design, settings, "family", study.designs[design].actuation), candidate))
    return found


def _candidates(study: Study) -> list[tuple[Point, Study]]:
    """Every point of every family of ``study``, with the variant that scores it."""
    found = []
    for name, spec in study.designs.items():
        if name == study.baseline:
            kind = "baseline"
        elif spec.runner.is_bound:
            kind = "bound"
        elif type(spec.controller) in FAMILIES:
            key, values = FAMILIES[type(spec.controller)]
            for value in values:
                overrides = {f"designs.{name}.{key}": value}
                found.append((Point(name, name, ((f"designs.{name}.{key}", value),), "family", spec.actuation),
                              study.with_values(overrides)))
            continue
        else:
            kind = "design"
        found.append((Point(name, name, (), kind, spec.actuation), study))
    if study.damper_models:
        lows, highs = zip(*[model.command_range for model in study.damper_models.values()])
        baseline = study.designs[study.baseline]
        for command in np.linspace(min(lows), max(highs), PASSIVE_POINTS):
            command = float(command)
            spec = Design(PASSIVE_FAMILY, Passive(command=command), "mr", "clipped",
                          baseline.sample_time, substeps=baseline.substeps)
            found.append((Point(PASSIVE_FAMILY, PASSIVE_FAMILY, (("command", command),), "passive"),
                          study.with_design(spec)))
    return found


def pareto(study: Study, axes: str | Sequence[str], design: str | None = None,
           parameters: Sequence[str | Parameter] = (), scenarios: Sequence[str] | None = None, *,
           realisations: int | None = None, options: RunOptions | None = None, robust: int | None = None,
           quantile: float | None = None, seed: int = 0) -> list[Point]:
    """Score every family of ``study`` (or only ``design`` over ``parameters``) on two axes.

    Parameters
    ----------
    study : Study
        The study (:func:`mrcontrol.study.load_study`).
    axes : str or pair of str
        ``"EXPR,EXPR"`` (x, y), both minimised.
    design : str, optional
        Only this design, over the grid of ``parameters`` (``designs.NAME.KEY=LOW:HIGH:COUNT``,
        the syntax of ``mrcontrol sweep``).
    scenarios, realisations
        As :func:`mrcontrol.tune.tune`.
    options : RunOptions, optional
        How the runs are made (``duration``, ``compile``), where they go (``executor``) and
        ``progress(done, total)`` after each run.
    robust, quantile, seed
        Every point on ``robust`` cars sampled from ``[uncertainty]`` (Sobol' points of ``seed``), each axis
        the mean over the cars or their ``quantile`` (as :func:`mrcontrol.tune.tune`).

    Returns
    -------
    Front
        A list of every :class:`Point` scored, with its ``front`` and ``overall`` flags, which shows itself
        (:class:`Front`).
    """
    pair = parse_axes(axes) if isinstance(axes, str) else tuple(parse_objective(a, "axes") for a in axes)
    if len(pair) != 2:
        raise UserError("expected two expressions", parameter="axes")
    for expression in pair:
        expression.check(study, "axes")
    try:
        grid = [parse_parameter(p) if isinstance(p, str) else p for p in parameters]
    except UserError as error:  # the grid's reader names its own argument, the grid: here they are the parameters
        if error.parameter != "grid":
            raise
        raise UserError(error.problem, parameter="parameters") from None
    if grid and design is None:
        raise UserError("name the design that the parameters belong to", parameter="design")
    if design is not None and not grid:
        raise UserError(f"{design}: give its parameters, designs.{design}.KEY=LOW:HIGH:COUNT", parameter="design")
    if design == study.baseline:
        raise UserError(f"{design} is the baseline of {study.file}; sweep another design", parameter="design")
    chosen = tuple(pick_scenarios(study, list(scenarios) if scenarios else None))
    cars = sampled_cars(study, robust, quantile, seed)
    candidates = Candidates(study, chosen, study.report.realisations_or(realisations), options or RunOptions(),
                            cars=cars, quantile=quantile)
    points = _family(study, design, grid) if design is not None else _candidates(study)
    keys = [{name: value for name, value in point.settings} if point.kind != "passive"
            else {f"designs.{PASSIVE_FAMILY}.command": point.settings[0][1]} for point, _ in points]
    runs = candidates.runs([(variant, point.design) for point, variant in points], keys)
    scored = [replace(point, x=candidates.aggregate(pair[0], point_runs), y=candidates.aggregate(pair[1], point_runs))
              for (point, _), point_runs in zip(points, runs)]
    overall = non_dominated([(p.x, p.y) for p in scored])
    for family in dict.fromkeys(p.family for p in scored):
        members = [i for i, p in enumerate(scored) if p.family == family]
        flags = non_dominated([(scored[i].x, scored[i].y) for i in members])
        for i, flag in zip(members, flags):
            scored[i] = replace(scored[i], front=flag, overall=overall[i])
    return Front(scored, tuple(expression.text for expression in pair), str(study.file))


def front_table(points: Sequence[Point], axes: Sequence[str]) -> Table:
    """The points as a :class:`~mrcontrol.tables.Table` with the CSV's columns: family, design, kind, the values set
    (``NAME=VALUE;...``, none for a single design), both axes, ``front`` and ``overall`` (1/0)."""
    rows = tuple((p.family, p.design, p.kind, ";".join(f"{name}={value!r}" for name, value in p.settings) or None,
                  p.x, p.y, int(p.front), int(p.overall)) for p in points)
    return Table(("family", "design", "kind", "parameters", *axes, "front", "overall"), rows, keys=2)


def write_csv(points: Sequence[Point], axes: Sequence[str], path: str | Path) -> None:
    """One row per point: family, design, kind, the values set, both axes, ``front`` and ``overall`` (1/0)."""
    front_table(points, axes).write_csv(path)


def write_table(points: Sequence[Point], axes: Sequence[str], path: str | Path) -> None:
    """:func:`write_csv`, or Parquet for a ``.parquet`` ``path`` (the same columns; needs pyarrow:
    :func:`mrcontrol.tables.check_table_path` refuses it in one line before a run)."""
    front_table(points, axes).write(path)


class Front(list):
    """What :func:`pareto` found: a list of :class:`Point`, which shows itself: in Jupyter its table
    (:meth:`table`: the CSV's), :meth:`plot` the fronts, :meth:`to_pandas`, :meth:`write` (CSV or Parquet).

    Attributes
    ----------
    axes : tuple of str
        The two expressions, x and y.
    file : str
        The design file.

    Examples
    --------
    >>> front = Front([Point("passive", "passive", (), "baseline", x=1.0, y=1.0, front=True, overall=True),
    ...                Point("skyhook", "skyhook", (("designs.skyhook.c_sky", 2000.0),), "family", x=0.8, y=1.1,
    ...                      front=True, overall=True)], ("a_w", "ratio(tyre_deflection.rms)"))
    >>> front.table().dicts()[1]["parameters"]
    'designs.skyhook.c_sky=2000.0'
    >>> len(front.plot().axes)
    1
    """

    def __init__(self, points: Sequence[Point] = (), axes: Sequence[str] = ("x", "y"), file: str = ""):
        super().__init__(points)
        self.axes = tuple(axes)
        self.file = file

    def table(self) -> Table:
        """:func:`front_table`, captioned with the point counts on the fronts."""
        table = front_table(self, self.axes)
        caption = (f"{self.file + ': ' if self.file else ''}{len(self)} points, {sum(p.front for p in self)} on their "
                   f"family's front, {sum(p.overall for p in self)} on the overall front (both axes minimised)")
        return Table(table.columns, table.rows, table.keys, caption)

    def _repr_html_(self) -> str:
        return self.table().to_html()

    def to_pandas(self):
        """The points as a ``pandas.DataFrame`` with the columns of the CSV (needs pandas)."""
        return front_table(self, self.axes).to_pandas()

    def write(self, path: str | Path) -> None:
        """:func:`write_table`: CSV, or Parquet for a ``.parquet`` path."""
        write_table(self, self.axes, path)

    def plot(self, title: str = ""):
        """The fronts (:func:`front_figure`); returns the ``matplotlib.figure.Figure``."""
        return front_figure(self, self.axes, title or self.file)


def front_figure(points: Sequence[Point], axes: Sequence[str], title: str = ""):
    """The fronts: each family a line through its points (in the order swept), its front
    filled; the passive family dashed (its lowest and highest commands marked), single
    designs as labelled markers; where an active design dwarfs the others, a second panel
    of the passive and MR designs alone. The ``matplotlib.figure.Figure``."""
    from matplotlib.figure import Figure

    semi = [p for p in points if p.actuation != "active"]
    zoom = bool(semi) and len(semi) < len(points)
    figure = Figure(figsize=(12.0 if zoom else 7.0, 5.0), layout="constrained")
    panels = figure.subplots(1, 2 if zoom else 1, squeeze=False).ravel()
    palette = [f"C{i}" for i in range(10) if i != 7]  # not C7, grey: the passive family's
    colors = {family: palette[i % len(palette)] for i, family in enumerate(dict.fromkeys(p.family for p in points))}
    _draw(panels[0], points, axes, colors)
    panels[0].set_title(title or "fronts (filled: non-dominated within the family)", fontsize=9)
    if zoom:
        _draw(panels[1], semi, axes, colors)
        panels[1].set_title("the passive and MR designs (filled: non-dominated within the family)", fontsize=9)
    return figure


def plot(points: Sequence[Point], axes: Sequence[str], path: str | Path, title: str = "") -> None:
    """:func:`front_figure` written to ``path``; the format follows the file's suffix."""
    figure = front_figure(points, axes, title)
    suffix = figure_format(path)
    with atomic_write(path, "wb") as stream:
        figure.savefig(stream, format=suffix, dpi=120)


def _draw(axis, points: Sequence[Point], axes: Sequence[str], colors: dict) -> None:
    """One panel of :func:`plot` (``colors``: family -> colour, the same in every panel)."""
    for family in dict.fromkeys(p.family for p in points):
        members = [p for p in points if p.family == family]
        kind = members[0].kind
        if kind in ("design", "baseline", "bound"):
            marker = {"design": "s", "baseline": "D", "bound": "*"}[kind]
            axis.plot([members[0].x], [members[0].y], marker=marker, linestyle="none",
                      color="k" if kind != "design" else colors[family], markersize=9 if kind == "bound" else 6,
                      label=f"{family} ({kind})")
            continue
        color = "0.45" if kind == "passive" else colors[family]
        axis.plot([p.x for p in members], [p.y for p in members], marker="o", markersize=3,
                  linestyle="--" if kind == "passive" else "-", linewidth=1, color=color,
                  label=family + (" (constant command, low to high)" if kind == "passive" else ""))
        front = [p for p in members if p.front]
        axis.plot([p.x for p in front], [p.y for p in front], marker="o", markersize=6, linestyle="none", color=color)
        if kind == "passive":
            for p in (members[0], members[-1]):
                axis.annotate(f"{p.settings[0][1]:g}", (p.x, p.y), fontsize=7, textcoords="offset points",
                              xytext=(4, 4))
    axis.set_xlabel(axes[0])
    axis.set_ylabel(axes[1])
    axis.grid(True, alpha=0.3)
    axis.legend(fontsize=7)
