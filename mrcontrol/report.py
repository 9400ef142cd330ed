"""The design report of a study: ``mrcontrol report DESIGN.toml --out DIR`` (see docs/report.md).

:func:`build_report` runs a study over its scenarios and road realisations and
gathers everything the report shows in a :class:`Report`; :func:`write_report`
writes it into a folder, whole or not at all: ``report.md``, ``report.html`` (the
same blocks through a tiny renderer), ``results.json`` and the PNG figures.

The report holds, in order: the study's meta and the source of every model and
damper file; the natural frequencies of each vehicle file; per scenario the rms,
max and d_rms of every scored signal with their ratios to the baseline (and the
ISO 2631-1 comfort figures); the published figures of the design file's
``[published]`` table beside the reproduced ones; the spread of every ratio over
road realisations (seeds ``seed, seed + 1, ...``); the figures.

Examples
--------
The comparison of one published ratio with its reproduction (ratios carry an
absolute tolerance and must lie on the same side of 1 as the published one):

>>> figure = PublishedFigure(label="q_C rms, LQG", value=0.95, scenario="paved", design="LQG",
...                          signal="q_C", index="rms", tolerance=0.10, reference=("paved", "passive"))
>>> comparison = Comparison(figure, reproduced=1.03, realisations=(1.03,))
>>> round(comparison.difference, 2), comparison.within_tolerance, comparison.wrong_side, comparison.agrees
(0.08, True, True, False)

Blocks render to Markdown and HTML alike:

>>> print(to_markdown([Heading(1, "Report"), Table(("signal", "rms"), (("`q_C`", "0.54"),))]))
# Report
<BLANKLINE>
| signal | rms |
|---|---|
| `q_C` | 0.54 |
<BLANKLINE>
"""

from __future__ import annotations

import concurrent.futures
import datetime
import hashlib
import html
import json
import math
import os
import pickle
import re
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from . import params
from .designs import Study, pick_scenarios
from .errors import UserError
from .execution import SerialExecutor, local_executor, loop_cache, run_tasks  # noqa: F401 - public here too
from .fileio import atomic_directory
from .indices import COMFORT_INDEX_NAMES, INDEX_NAMES
from .params import Section
from .vehicles import Mode, modes

#: indices of each scored signal (ratios to the baseline in the design file's tables)
SIGNAL_INDICES = INDEX_NAMES
#: ISO 2631-1 figures of each comfort signal that a published value may name
COMFORT_INDICES = COMFORT_INDEX_NAMES[:-1]  # not the band: it is a word
#: comfort figures whose ratio to the baseline the spread shows
COMFORT_RATIOS = ("a_w", "vdv", "mtvv")
FIGURE_KINDS = ("time", "psd")
#: absolute tolerance of a published ratio to the baseline
RATIO_TOLERANCE = 0.10
#: relative tolerance of any other published value
VALUE_TOLERANCE = 0.10
#: length of a Welch segment, s (0.25 Hz resolution)
PSD_SEGMENT = 4.0
_EPSILON = 1e-12


# -- the [published] and [report] tables ---------------------------------------------------------
@dataclass(frozen=True)
class PublishedFigure:
    """One published number and the run that reproduces it.

    Attributes
    ----------
    label : str
        What it is.
    value : float
        The published number (SI, or a ratio).
    scenario, design, signal, index : str
        The run and the index (``rms``, ``max``, ``d_rms`` or a comfort figure) reproducing it.
    tolerance : float
        Allowed ``|reproduced - published|``: absolute, or relative to ``|published|``.
    relative_tolerance : bool
        Whether ``tolerance`` is a fraction of ``|published|``.
    reference : tuple of str, optional
        ``(scenario, design)`` whose same index divides the reproduced one: the figure is a ratio,
        which must lie on the same side of 1 as the published one.
    unit, source, note : str
        Shown beside it.
    """

    label: str
    value: float
    scenario: str
    design: str
    signal: str
    index: str
    tolerance: float = RATIO_TOLERANCE
    relative_tolerance: bool = False
    reference: tuple[str, str] | None = None
    unit: str = ""
    source: str = ""
    note: str = ""

    @property
    def scenarios(self) -> tuple[str, ...]:
        """The scenarios its reproduction needs."""
        return (self.scenario,) + ((self.reference[0],) if self.reference else ())


@dataclass(frozen=True)
class Published:
    """The design file's ``[published]`` table."""

    source: str = ""
    tolerance: float = RATIO_TOLERANCE
    figures: tuple[PublishedFigure, ...] = ()


@dataclass(frozen=True)
class FigureRequest:
    """One entry of ``[[report.figures]]``."""

    title: str
    scenario: str
    signals: tuple[str, ...]
    designs: tuple[str, ...]
    kind: str = "time"
    start: float = 0.0
    stop: float | None = None


@dataclass(frozen=True)
class ReportOptions:
    """The design file's ``[report]`` table."""

    realisations: int = 1
    figures: tuple[FigureRequest, ...] = ()


def _tables(section: Section, name: str) -> tuple[Section, list[Section]]:
    """The array of tables ``name`` of ``section``, and ``section`` without it (to read the rest)."""
    raw = section.data.get(name, [])
    if not isinstance(raw, list) or not all(isinstance(item, dict) for item in raw):
        raise section.error(name, "an array of tables ([[...]])", raw)
    items = [Section(item, section.file, f"{section.key(name)}[{number}]") for number, item in enumerate(raw)]
    rest = Section({key: value for key, value in section.data.items() if key != name}, section.file, section.prefix)
    return rest, items


def _choice(section: Section, name: str, choices, what: str, default=None) -> str:
    """A string key that must name one of ``choices`` (a scenario, a design, a signal)."""
    if name not in section and default is not None:
        section.string(name, default)
        return default
    value = section.string(name)
    if value not in choices:
        raise section.error(name, f"{what} of the study ({', '.join(choices)})", value)
    return value


def _signal_for(study: Study, section: Section, index: str) -> str:
    """The key ``signal`` of ``section``: a scored signal, or a comfort signal for a comfort index."""
    if index in COMFORT_INDICES:
        if not study.comfort:
            raise section.error("index", f"one of {', '.join(SIGNAL_INDICES)} (the study scores no comfort)",
                                index)
        return _choice(section, "signal", study.comfort, "a comfort signal (scoring.comfort)")
    return _choice(section, "signal", study.signals, "a scored signal (scoring.signals)")


def read_published(study: Study) -> Published:
    """The study's ``[published]`` table, checked against its scenarios, designs and signals.

    Raises
    ------
    mrcontrol.params.ParameterError
        An unknown key, scenario, design, signal or index, a ratio list not of three numbers.
    """
    section, values = _tables(Section(study.published, study.file, "published"), "values")
    source = section.string("source", "")
    tolerance = section.positive("tolerance", "", RATIO_TOLERANCE)
    figures = []
    ratios = section.section("ratios", None)
    if ratios is not None:
        for scenario in ratios.keys():
            if scenario not in study.scenarios:
                raise ratios.error(scenario, f"a scenario of the study ({', '.join(study.scenarios)})", scenario)
            by_design = ratios.section(scenario)
            for design in by_design.keys():
                if design not in study.designs:
                    raise by_design.error(design, f"a design of the study ({', '.join(study.designs)})", design)
                by_signal = by_design.section(design)
                for signal in by_signal.keys():
                    if signal not in study.signals:
                        raise by_signal.error(signal, f"a scored signal ({', '.join(study.signals)})", signal)
                    numbers = by_signal.numbers(signal, "")
                    if len(numbers) != len(SIGNAL_INDICES):
                        raise by_signal.error(signal, "a list [rms, max, d_rms] of three ratios (nan where "
                                                      "the paper gives none)", list(numbers))
                    for index, number in zip(SIGNAL_INDICES, numbers):
                        if math.isnan(number):
                            continue
                        figures.append(PublishedFigure(
                            label=f"{signal} {index} ratio, {design}, {scenario}", value=number,
                            scenario=scenario, design=design, signal=signal, index=index,
                            tolerance=tolerance, reference=(scenario, study.baseline)))
                by_signal.done()
            by_design.done()
        ratios.done()
    for table in values:
        figures.append(_published_value(study, table))
        table.done()
    section.done()
    return Published(source, tolerance, tuple(figures))


def _published_value(study: Study, table: Section) -> PublishedFigure:
    """One ``[[published.values]]`` entry."""
    label = table.string("label")
    unit = table.string("unit", "")
    if unit in params.UNITS:
        raise table.error("unit", "the SI unit the value is in (write a value in another unit as "
                                  f"value = {{ value = ..., unit = {unit!r} }})", unit)
    value = table.number("value", unit)
    scenario = _choice(table, "scenario", tuple(study.scenarios), "a scenario")
    design = _choice(table, "design", tuple(study.designs), "a design")
    index = table.string("index", choices=SIGNAL_INDICES + COMFORT_INDICES)
    signal = _signal_for(study, table, index)
    relative = table.boolean("relative", False)
    reference = (scenario, study.baseline) if relative else None
    if "relative_to" in table:
        if relative:
            raise table.error("relative_to", "either relative = true or relative_to, not both")
        other = table.section("relative_to")
        reference = (_choice(other, "scenario", tuple(study.scenarios), "a scenario", scenario),
                     _choice(other, "design", tuple(study.designs), "a design", design))
        other.done()
        if reference == (scenario, design):
            raise table.error("relative_to", "another run than the value's own scenario and design",
                              dict(zip(("scenario", "design"), reference)))
    return PublishedFigure(
        label=label, value=value, scenario=scenario, design=design, signal=signal, index=index,
        tolerance=table.positive("tolerance", "", VALUE_TOLERANCE), relative_tolerance=True,
        reference=reference, unit=unit, source=table.string("source", ""), note=table.string("note", ""))


def read_report_options(study: Study) -> ReportOptions:
    """The study's ``[report]`` table (number of realisations, extra figures)."""
    section, tables = _tables(Section(study.report, study.file, "report"), "figures")
    realisations = section.integer("realisations", 1, minimum=1)
    section.done()
    figures = []
    for table in tables:
        title = table.string("title")
        scenario = _choice(table, "scenario", tuple(study.scenarios), "a scenario")
        signals = table.strings("signals")
        if not signals:
            raise table.error("signals", "at least one signal")
        designs = table.strings("designs", tuple(study.designs))
        for design in designs:
            if design not in study.designs:
                raise table.error("designs", f"designs of the study ({', '.join(study.designs)})", design)
        kind = table.string("kind", "time", choices=FIGURE_KINDS)
        start = table.nonnegative("start", "s", 0.0)
        stop = table.positive("stop", "s", None)
        if stop is not None and stop <= start:
            raise table.error("stop", f"a time after start ({start} s)", stop)
        table.done()
        figures.append(FigureRequest(title, scenario, signals, designs, kind, start, stop))
    return ReportOptions(realisations, tuple(figures))


# -- published against reproduced ----------------------------------------------------------------
def index_value(entry: dict, design: str, signal: str, index: str) -> float:
    """One index of one design in a scenario entry of :meth:`Study.evaluate`'s output."""
    for scored in entry["designs"]:
        if scored["name"] == design:
            table = scored["indices"] if index in SIGNAL_INDICES else scored["comfort"]
            return float(table[signal][index])
    raise KeyError(f"no design {design!r} in scenario {entry['name']!r}")


def reproduce(figure: PublishedFigure, runs: dict[str, list[dict]]) -> tuple[float, ...]:
    """The reproduction of ``figure`` in each realisation.

    Parameters
    ----------
    figure : PublishedFigure
    runs : dict
        Scenario name -> its entries of :meth:`Study.evaluate`'s output, one per realisation
        (the same number for every scenario; realisation ``k`` of one pairs with ``k`` of another).
    """
    found = []
    for k, entry in enumerate(runs[figure.scenario]):
        value = index_value(entry, figure.design, figure.signal, figure.index)
        if figure.reference is not None:
            scenario, design = figure.reference
            # a scenario without randomness runs once: its one realisation stands for every seed
            reference = runs[scenario][min(k, len(runs[scenario]) - 1)]
            value = value / index_value(reference, design, figure.signal, figure.index)
        found.append(value)
    return tuple(found)


@dataclass(frozen=True)
class Comparison:
    """A published figure beside its reproduction (``reproduced``: the nominal road, ``realisations``: every seed)."""

    figure: PublishedFigure
    reproduced: float
    realisations: tuple[float, ...]

    @property
    def difference(self) -> float:
        """Reproduced minus published."""
        return self.reproduced - self.figure.value

    @property
    def relative_difference(self) -> float | None:
        """The difference over ``|published|`` (``None`` for a published zero)."""
        return self.difference / abs(self.figure.value) if self.figure.value else None

    @property
    def allowed(self) -> float:
        """The largest ``|difference|`` within tolerance."""
        scale = abs(self.figure.value) if self.figure.relative_tolerance else 1.0
        return self.figure.tolerance * scale

    @property
    def within_tolerance(self) -> bool:
        """``|difference| <= allowed``."""
        return abs(self.difference) <= self.allowed + _EPSILON

    @property
    def wrong_side(self) -> bool:
        """A ratio on the other side of 1 than the published one (better where the paper is worse, or back)."""
        return self.figure.reference is not None and (self.figure.value - 1) * (self.reproduced - 1) < 0

    @property
    def agrees(self) -> bool:
        """Within tolerance and on the published side of 1."""
        return self.within_tolerance and not self.wrong_side

    @property
    def flag(self) -> str:
        """What is wrong, in words ("" when it agrees)."""
        problems = []
        if not self.within_tolerance:
            problems.append("beyond tolerance")
        if self.wrong_side:
            problems.append("other side of 1")
        return ", ".join(problems)

    def to_json(self) -> dict:
        figure = self.figure
        return {
            "label": figure.label, "published": figure.value, "reproduced": self.reproduced,
            "difference": self.difference, "relative_difference": self.relative_difference,
            "within_tolerance": self.within_tolerance, "wrong_side_of_1": self.wrong_side,
            "agrees": self.agrees, "tolerance": figure.tolerance,
            "tolerance_kind": "relative" if figure.relative_tolerance else "absolute",
            "scenario": figure.scenario, "design": figure.design, "signal": figure.signal,
            "index": figure.index, "ratio_to": list(figure.reference) if figure.reference else None,
            "unit": figure.unit, "source": figure.source, "note": figure.note,
            "realisations": list(self.realisations),
            "realisations_min": min(self.realisations), "realisations_max": max(self.realisations),
        }


def compare(figure: PublishedFigure, runs: dict[str, list[dict]]) -> Comparison:
    """``figure`` beside its reproduction in ``runs`` (see :func:`reproduce`); realisation 0 is the nominal."""
    found = reproduce(figure, runs)
    return Comparison(figure, found[0], found)


# -- spread over road realisations ---------------------------------------------------------------
@dataclass(frozen=True)
class Spread:
    """One ratio to the baseline over the road realisations."""

    scenario: str
    design: str
    signal: str
    index: str
    seeds: tuple[int, ...]
    values: tuple[float, ...]

    @property
    def mean(self) -> float:
        return float(np.mean(self.values))

    @property
    def std(self) -> float | None:
        """Sample standard deviation (``None`` for one realisation)."""
        return float(np.std(self.values, ddof=1)) if len(self.values) > 1 else None

    @property
    def min(self) -> float:
        return float(np.min(self.values))

    @property
    def max(self) -> float:
        return float(np.max(self.values))

    def to_json(self) -> dict:
        return {"scenario": self.scenario, "design": self.design, "signal": self.signal, "index": self.index,
                "seeds": list(self.seeds), "values": list(self.values), "mean": self.mean, "std": self.std,
                "min": self.min, "max": self.max}


def spread_of(study: Study, runs: dict[str, list[dict]], seeds: dict[str, tuple[int, ...]]) -> list[Spread]:
    """Every ratio to the baseline (and comfort ratio) of every other design, over the realisations."""
    rows = []
    for scenario, entries in runs.items():
        for design in study.designs:
            if design == study.baseline:
                continue
            wanted = [(s, i) for s in study.signals for i in SIGNAL_INDICES]
            wanted += [(s, i) for s in study.comfort for i in COMFORT_RATIOS]
            for signal, index in wanted:
                figure = PublishedFigure("", 1.0, scenario, design, signal, index,
                                         reference=(scenario, study.baseline))
                rows.append(Spread(scenario, design, signal, index, seeds[scenario], reproduce(figure, runs)))
    return rows


# -- running the realisations --------------------------------------------------------------------
@dataclass(frozen=True)
class Trace:
    """Time histories of some signals of one run."""

    time: np.ndarray
    signals: dict[str, np.ndarray]

    def window(self, signal: str, start: float = 0.0, stop: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """``(time, values)`` of ``signal`` between ``start`` and ``stop`` (s)."""
        keep = self.time >= start - _EPSILON
        if stop is not None:
            keep &= self.time <= stop + _EPSILON
        return self.time[keep], self.signals[signal][keep]


def study_digest(study: Study) -> str:
    """A digest of what ``study``'s loops are built from (overrides change it).

    The same whenever it is taken: a controller's ``build`` leaves it as constructed
    (mrcontrol.controllers.base), so building or running the study does not change the pickle.
    """
    try:
        return hashlib.sha256(pickle.dumps((study.model, study.dampers, study.designs, study.model_overrides,
                                            study.damper_overrides, study.compile))).hexdigest()
    except (pickle.PicklingError, TypeError, AttributeError):
        return str(id(study.designs))


def _loop_cache(study: Study, digest: str | None = None):
    """This process's cache of closed loops for ``study``: built once, reused across seeds.

    Keyed by the design file and :func:`study_digest` (``digest``, if the caller took it).
    """
    return loop_cache((str(Path(study.file).resolve()), digest or study_digest(study)))


def run_realisation(study: Study, scenario: str, offset: int,
                    trace_signals: dict[str, tuple[str, ...]] | None = None,
                    digest: str | None = None) -> tuple[dict, dict[str, Trace]]:
    """Score ``scenario`` with its road seed moved by ``offset``; the task each worker runs.

    Parameters
    ----------
    study : Study
    scenario : str
    offset : int
        The road seed is the scenario's ``seed + offset``.
    trace_signals : dict, optional
        Design -> the signals whose time histories to return.
    digest : str, optional
        :func:`study_digest` of ``study`` (taken once by the caller; computed here if not given).

    Returns
    -------
    entry : dict
        The scenario's entry of :meth:`Study.evaluate`'s output.
    traces : dict
        Design -> :class:`Trace` of its ``trace_signals``.
    """
    cache = _loop_cache(study, digest)
    nominal = study.scenarios[scenario]
    shifted = replace(nominal, seed=nominal.seed + offset)
    moved = replace(study, scenarios={**study.scenarios, scenario: shifted})
    responses = {}
    entry = moved.evaluate([scenario], cache, responses).to_json()["scenarios"][0]
    traces = {}
    for design, names in (trace_signals or {}).items():
        response = responses[(scenario, design)]
        missing = [name for name in names if name not in response.signals]
        if missing:
            raise UserError(f"{study.file}: key 'report.figures': no signal {missing[0]!r} in scenario "
                            f"'{scenario}', design '{design}'; signals: {', '.join(response.signals)}")
        traces[design] = Trace(np.asarray(response.time), {name: np.asarray(response[name]) for name in names})
    return entry, traces


# -- the report ----------------------------------------------------------------------------------
@dataclass(frozen=True)
class SourceFile:
    """A model or damper file the study reads, with its ``[meta]``."""

    path: str
    role: str
    meta: params.Meta


@dataclass(frozen=True)
class ModelModes:
    """The natural frequencies of one vehicle file (passive vehicle)."""

    path: str
    name: str
    modes: tuple[Mode, ...]


@dataclass(frozen=True)
class FigurePlan(FigureRequest):
    """A figure to draw from the traces of one scenario: what is drawn, and its file."""

    filename: str = ""


@dataclass(frozen=True)
class Report:
    """Everything a design report shows (see :func:`build_report`)."""

    study: Study
    command: str
    date: str
    realisations: int
    seeds: dict[str, tuple[int, ...]]
    files: tuple[SourceFile, ...]
    models: tuple[ModelModes, ...]
    evaluation: dict
    published: Published
    comparisons: tuple[Comparison, ...]
    not_compared: tuple[tuple[PublishedFigure, str], ...]
    spread: tuple[Spread, ...]
    figures: tuple[FigurePlan, ...]
    not_drawn: tuple[tuple[str, str], ...] = ()
    traces: dict[str, dict[str, Trace]] = field(default_factory=dict, repr=False)

    @property
    def title(self) -> str:
        return f"Design report: {self.study.meta.name or Path(self.study.file).stem}"

    def summary(self) -> dict:
        """How many published figures agree, are within tolerance, lie on the wrong side of 1."""
        return {"compared": len(self.comparisons),
                "within_tolerance": sum(c.within_tolerance for c in self.comparisons),
                "wrong_side_of_1": sum(c.wrong_side for c in self.comparisons),
                "agree": sum(c.agrees for c in self.comparisons),
                "not_compared": len(self.not_compared)}

    def to_json(self) -> dict:
        """The machine-readable content of the report (``results.json``)."""
        study = self.study
        return {
            "study": {
                "file": str(study.file), "name": study.meta.name, "source": study.meta.source,
                "notes": list(study.meta.notes), "baseline": study.baseline, "signals": list(study.signals),
                "comfort": list(study.comfort), "weighting": study.weighting,
                "designs": {name: {"controller": design.controller.name, "actuation": design.actuation,
                                   "force_map": design.force_map, "sample_time": design.sample_time}
                            for name, design in study.designs.items()},
                "scenarios": {name: {"model": _shown(study.scenarios[name].model),
                                     "speed": study.scenarios[name].speed,
                                     "duration": study.scenarios[name].duration,
                                     "seeds": list(seeds)} for name, seeds in self.seeds.items()},
            },
            "command": self.command,
            "date": self.date,
            "realisations": self.realisations,
            "files": [{"path": f.path, "role": f.role, "name": f.meta.name, "source": f.meta.source,
                       "notes": list(f.meta.notes)} for f in self.files],
            "models": [{"file": m.path, "name": m.name,
                        "modes": [{"frequency_hz": mode.frequency_hz, "damped_frequency_hz": mode.damped_frequency_hz,
                                   "damping_ratio": mode.damping_ratio, "dominant": mode.dominant,
                                   "energy_share": mode.energy_share} for mode in m.modes]}
                       for m in self.models],
            "scenarios": self.evaluation,
            "published": [c.to_json() for c in self.comparisons],
            "published_source": self.published.source,
            "published_summary": self.summary(),
            "published_not_compared": [{"label": figure.label, "reason": reason}
                                       for figure, reason in self.not_compared],
            "spread": [s.to_json() for s in self.spread],
            "figures": [{"file": f.filename, "title": f.title, "scenario": f.scenario, "kind": f.kind,
                         "signals": list(f.signals), "designs": list(f.designs)} for f in self.figures],
        }

    def blocks(self) -> list:
        """The report as blocks (:class:`Heading`, :class:`Paragraph`, :class:`Table`, ...), in order."""
        return (self._head_blocks() + self._mode_blocks() + self._score_blocks() + self._published_blocks()
                + self._spread_blocks() + self._figure_blocks())

    # -- sections ------------------------------------------------------------------------------------
    def _head_blocks(self) -> list:
        study, meta = self.study, self.study.meta
        blocks = [Heading(1, self.title), Paragraph(f"Design file `{_shown(study.file)}`.")]
        if meta.source:
            blocks.append(Paragraph(f"Source: {_sentence(meta.source)}"))
        if meta.notes:
            blocks.append(Items(tuple(meta.notes)))
        blocks.append(Heading(3, "Model and damper files"))
        blocks.append(Items(tuple((f"`{f.path}` ({f.role}): {_sentence(f.meta.name or 'no name')} "
                                   f"Source: {_sentence(f.meta.source or 'not given')}", f.meta.notes)
                                  for f in self.files)))
        designs = "; ".join(f"{name}: {d.controller.name}, {d.actuation}, {1 / d.sample_time:g} Hz"
                            for name, d in study.designs.items())
        blocks.append(Paragraph(f"Designs: {designs}. Baseline: {study.baseline}. Scored signals: "
                                f"{', '.join(study.signals)}."
                                + (f" ISO 2631-1 comfort ({study.weighting}) of {', '.join(study.comfort)}."
                                   if study.comfort else "")))
        blocks.append(Paragraph(f"Produced by `{self.command}` on {self.date}, with {self.realisations} road "
                                f"realisation{'s' if self.realisations != 1 else ''} per scenario (one for a "
                                "scenario the seed does not change: a bump or a deterministic road without noise)."))
        return blocks

    def _mode_blocks(self) -> list:
        blocks = [Heading(2, "Natural frequencies")]
        for model in self.models:
            blocks.append(Heading(3, f"{model.name or model.path} (`{model.path}`)"))
            blocks.append(Table(("mode", "undamped (Hz)", "damped (Hz)", "damping ratio", "dominant DOF"),
                                tuple((str(n), f"{m.frequency_hz:.3f}", f"{m.damped_frequency_hz:.3f}",
                                       f"{m.damping_ratio:.3f}", f"{m.dominant} ({m.energy_share:.0%})")
                                      for n, m in enumerate(model.modes, 1))))
        blocks.append(Paragraph("The passive vehicle of each file; the dominant DOF holds the largest share of the "
                                "mode's kinetic energy."))
        return blocks

    def _score_blocks(self) -> list:
        study = self.study
        blocks = [Heading(2, "Scores")]
        for entry in self.evaluation["scenarios"]:
            scenario = study.scenarios[entry["name"]]
            blocks.append(Heading(3, f"Scenario {entry['name']}"))
            blocks.append(Paragraph(f"{type(scenario.road).__name__} at {scenario.speed:g} m/s for "
                                    f"{scenario.duration:g} s, seed {scenario.seed}, model "
                                    f"`{_shown(scenario.model)}`; ratios to {study.baseline} on the same road."))
            for scored in entry["designs"]:
                blocks.append(Heading(4, scored["name"]))
                rows = []
                for signal, values in scored["indices"].items():
                    ratio = scored["relative"][signal]
                    rows.append((f"`{signal}` ({signal_unit(signal) or '-'})",
                                 *(_g(values[i]) for i in SIGNAL_INDICES),
                                 *(f"{ratio[i]:.3f}" for i in SIGNAL_INDICES)))
                blocks.append(Table(("signal", "rms", "max", "d_rms", "rms ratio", "max ratio", "d_rms ratio"),
                                    tuple(rows)))
            if study.comfort:
                blocks.append(Heading(4, f"ISO 2631-1 comfort ({study.weighting})"))
                baseline = next(d for d in entry["designs"] if d["name"] == study.baseline)
                rows = []
                for scored in entry["designs"]:
                    for signal, found in scored["comfort"].items():
                        rows.append((scored["name"], f"`{signal}`", _g(found["a_w"]), _g(found["vdv"]),
                                     _g(found["mtvv"]), _g(found["crest_factor"]), found["band"],
                                     f"{found['a_w'] / baseline['comfort'][signal]['a_w']:.3f}"))
                blocks.append(Table(("design", "signal", "a_w (m/s²)", "VDV (m/s^1.75)", "MTVV (m/s²)",
                                     "crest factor", "band", "a_w ratio"), tuple(rows)))
            if any("achieved_fraction" in scored for scored in entry["designs"]):
                blocks.append(Heading(4, "How far each design is from the clairvoyant bound"))
                rows = tuple((scored["name"], scored["bound"], _g(scored["objective"]),
                              "-" if scored["achieved_fraction"] is None else f"{scored['achieved_fraction']:.3f}")
                             for scored in entry["designs"])
                blocks.append(Table(("design", "bound", "objective J", "achieved fraction"), rows))
                blocks.append(Paragraph(f"J is the bound's objective (weighted mean squares) on each design's run; "
                                        f"the achieved fraction is (J_{study.baseline} - J) / (J_{study.baseline} "
                                        f"- J_bound): 0 for the baseline, 1 for the bound."))
        return blocks

    def _published_blocks(self) -> list:
        blocks = [Heading(2, "Published against reproduced")]
        if not self.comparisons and not self.not_compared:
            return blocks + [Paragraph("The design file has no [published] table.")]
        if self.published.source:
            blocks.append(Paragraph(f"Published: {_sentence(self.published.source)}"))
        counts = self.summary()
        blocks.append(Paragraph(
            f"**{counts['agree']} of {counts['compared']}** published figures agree: "
            f"{counts['within_tolerance']} within tolerance; ratios on the other side of 1 than the published "
            f"one: {counts['wrong_side_of_1']}. Tolerance: ±{self.published.tolerance:g} for ratios to the baseline, "
            f"relative for other values. Reproduced on the nominal road"
            + (f"; min–max over the {self.realisations} realisations beside it." if self.realisations > 1 else ".")))
        header = ("figure", "published", "reproduced", "difference", "tolerance", "flag", "source / note")
        if self.realisations > 1:
            header = header[:3] + ("realisations min–max",) + header[3:]
        rows = []
        for c in self.comparisons:
            figure = c.figure
            unit = f" {figure.unit}" if figure.unit else ""
            tolerance = f"±{figure.tolerance:.0%}" if figure.relative_tolerance else f"±{figure.tolerance:g}"
            difference = _g(c.difference) + (f" ({c.relative_difference:+.1%})"
                                             if figure.relative_tolerance and c.relative_difference is not None
                                             else "")
            row = [figure.label, _g(figure.value) + unit, _g(c.reproduced) + unit]
            if self.realisations > 1:
                row.append(f"{_g(min(c.realisations))}–{_g(max(c.realisations))}")
            row += [difference, tolerance, "✗ " + c.flag if c.flag else "✓",
                    " — ".join(text for text in (figure.source, figure.note) if text)]
            rows.append(tuple(row))
        if rows:
            blocks.append(Table(header, tuple(rows)))
        if self.not_compared:
            blocks.append(Paragraph("Not compared:"))
            blocks.append(Items(tuple(f"{figure.label}: {reason}" for figure, reason in self.not_compared)))
        return blocks

    def _spread_blocks(self) -> list:
        blocks = [Heading(2, "Spread over road realisations")]
        if self.realisations == 1:
            return blocks + [Paragraph("One road realisation per scenario: run with `--realisations N` (or set "
                                       "[report] realisations) to see how much of each ratio is the road's "
                                       "randomness.")]
        blocks.append(Paragraph(f"Each scenario run with {self.realisations} road seeds (seed, seed + 1, ...); "
                                "each cell: mean ± sample std [min, max] of the ratio to the baseline. A "
                                "difference between designs smaller than this spread is the road's, not the "
                                "model's."))
        for scenario, seeds in self.seeds.items():
            if len(seeds) == 1:  # the seed does not change this scenario: nothing spreads
                blocks.append(Paragraph(f"Scenario {scenario}: the same for every seed (no random road, no "
                                        "noise), run once."))
                continue
            blocks.append(Heading(3, f"Scenario {scenario} (seeds {seeds[0]}–{seeds[-1]})"))
            rows = {}
            for s in self.spread:
                if s.scenario == scenario:
                    rows.setdefault((s.design, s.signal), {})[s.index] = (
                        f"{s.mean:.3f} ± {s.std:.3f} [{s.min:.3f}, {s.max:.3f}]")
            signal_rows = [(d, f"`{sig}`", *(cells.get(i, "") for i in SIGNAL_INDICES))
                           for (d, sig), cells in rows.items() if sig in self.study.signals]
            blocks.append(Table(("design", "signal", "rms ratio", "max ratio", "d_rms ratio"), tuple(signal_rows)))
            comfort_rows = [(d, f"`{sig}`", *(cells.get(i, "") for i in COMFORT_RATIOS))
                            for (d, sig), cells in rows.items() if any(i in cells for i in COMFORT_RATIOS)]
            if comfort_rows:
                blocks.append(Table(("design", "comfort signal", "a_w ratio", "VDV ratio", "MTVV ratio"),
                                    tuple(comfort_rows)))
        return blocks

    def _figure_blocks(self) -> list:
        blocks = [Heading(2, "Figures")]
        for plan in self.figures:
            blocks += [Heading(3, plan.title), Image(plan.filename, plan.title)]
        if self.not_drawn:
            blocks.append(Paragraph("Not drawn:"))
            blocks.append(Items(tuple(f"{title}: {reason}" for title, reason in self.not_drawn)))
        return blocks


def _shown(path) -> str:
    """A path as the report shows it (``designs/../models/x.toml`` -> ``models/x.toml``)."""
    return os.path.normpath(str(path))


def _sentence(text: str) -> str:
    """``text`` ending with a full stop."""
    return text if text.endswith((".", "!", "?")) else text + "."


def _g(value: float) -> str:
    return f"{value:.4g}"


def signal_unit(name: str) -> str:
    """The SI unit of a signal, from its name (``""`` when the name does not tell).

    Examples
    --------
    >>> signal_unit("front_suspension_deflection"), signal_unit("pitch_acceleration"), signal_unit("command")
    ('m', 'rad/s²', '')
    """
    angular = name.startswith(("pitch", "roll")) or "_pitch" in name or "_roll" in name
    for suffix, linear, rotation in (("_acceleration", "m/s²", "rad/s²"), ("_velocity", "m/s", "rad/s"),
                                     ("_rate", "", "rad/s"), ("_displacement", "m", "rad"),
                                     ("_deflection", "m", "rad"), ("_force", "N", "N m")):
        if name.endswith(suffix):
            return rotation if angular else linear
    if name in ("pitch", "roll"):
        return "rad"
    if name == "road" or name.endswith("_road"):
        return "m"
    return ""


def _files(study: Study) -> tuple[list[SourceFile], list[ModelModes]]:
    """The vehicle and damper files of the study, and the modes of each vehicle file."""
    roles: dict[str, list[str]] = {}
    original: dict[str, Path] = {}
    for path, role in ([(study.model, "study model")]
                       + [(s.model, f"scenario {s.name}") for s in study.scenarios.values()]
                       + [(d.design_model, f"design model of {d.name}") for d in study.designs.values()
                          if d.design_model is not None]):
        found = roles.setdefault(_shown(path), [])
        original.setdefault(_shown(path), Path(path))
        if role not in found and not (role.startswith("scenario") and "study model" in found):
            found.append(role)
    files, models = [], []
    for path, found in roles.items():
        vehicle = study.vehicle(original[path])
        meta = vehicle.parameters.meta
        files.append(SourceFile(path, "vehicle: " + ", ".join(found), meta))
        models.append(ModelModes(path, meta.name, tuple(modes(vehicle))))
    sites: dict[str, list[str]] = {}
    for site, path in study.dampers.items():
        sites.setdefault(_shown(path), []).append(site)
    for path, where in sites.items():
        # load_study validated the file (with its overrides); only its [meta] is wanted here
        files.append(SourceFile(path, "damper at " + ", ".join(where), params.load(path).meta()))
    return files, models


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", text).strip("_") or "figure"


def is_random(scenario) -> bool:
    """Whether the seed changes a scenario's run: a random road or measurement noise. A
    bump or a deterministic road without noise is the same for every seed, and runs once."""
    return getattr(scenario.road, "random", False) or scenario.noise > 0


def build_report(study: Study, realisations: int | None = None, scenarios: list[str] | None = None,
                 executor: concurrent.futures.Executor | None = None, command: str = "",
                 progress=None) -> Report:
    """Run ``study`` and gather its report.

    Parameters
    ----------
    study : Study
        As :func:`mrcontrol.designs.load_study` gives it (``with_overrides`` for a shorter duration).
    realisations : int, optional
        Road realisations per scenario (seeds ``seed .. seed + N - 1``); default ``[report]
        realisations``, else 1. Realisation 0 is the nominal road of the score tables.
    scenarios : list of str, optional
        Only these scenarios (default all); published figures and figures of the others are listed
        as not compared / not drawn.
    executor : concurrent.futures.Executor, optional
        Runs the realisations (:func:`run_realisation`); default :class:`SerialExecutor`. The results
        do not depend on it.
    command : str
        The command line shown in the report.
    progress : callable, optional
        ``progress(done, total)`` as the runs (scenario and realisation) finish.

    Returns
    -------
    Report

    Raises
    ------
    mrcontrol.errors.UserError
        A bad ``[published]`` or ``[report]`` table, an unknown scenario or signal, a bad count.
    """
    published = read_published(study)
    options = read_report_options(study)
    count = options.realisations if realisations is None else realisations
    if isinstance(count, bool) or not isinstance(count, int) or count < 1:
        raise UserError(f"--realisations: expected a whole number >= 1, got {count}")
    names = pick_scenarios(study, scenarios)
    figures, not_drawn = [], []
    for name in names:
        for kind in FIGURE_KINDS:
            figures.append(FigurePlan(f"Scenario {name}: {'time histories' if kind == 'time' else 'PSDs (Welch)'}",
                                      name, study.signals, tuple(study.designs), kind,
                                      filename=f"{_slug(name)}_{kind}.png"))
    for number, request in enumerate(options.figures, 1):
        if request.scenario not in names:
            not_drawn.append((request.title, f"scenario {request.scenario} not run"))
            continue
        figures.append(FigurePlan(**vars(request), filename=f"figure_{number}_{_slug(request.title)[:40]}.png"))
    traced: dict[str, dict[str, tuple[str, ...]]] = {name: {} for name in names}
    for plan in figures:
        for design in plan.designs:
            wanted = traced[plan.scenario].get(design, ())
            traced[plan.scenario][design] = tuple(dict.fromkeys(wanted + plan.signals))

    counts = {name: count if is_random(study.scenarios[name]) else 1 for name in names}
    tasks = [(name, k) for name in names for k in range(counts[name])]
    digest = study_digest(study)
    results = run_tasks(run_realisation, [(study, name, k, traced[name] if k == 0 else None, digest)
                                          for name, k in tasks], executor, progress)
    runs: dict[str, list[dict]] = {name: [] for name in names}
    traces = {}
    for (name, k), (entry, trace) in zip(tasks, results):
        runs[name].append(entry)
        if k == 0:
            traces[name] = trace
    seeds = {name: tuple(study.scenarios[name].seed + k for k in range(counts[name])) for name in names}

    comparisons, not_compared = [], []
    for figure in published.figures:
        missing = [s for s in figure.scenarios if s not in runs]
        if missing:
            not_compared.append((figure, f"scenario {missing[0]} not run"))
        else:
            comparisons.append(compare(figure, runs))
    files, models = _files(study)
    evaluation = {"file": str(study.file), "baseline": study.baseline,
                  "scenarios": [runs[name][0] for name in names]}
    return Report(
        study=study, command=command,
        date=datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
        realisations=count, seeds=seeds, files=tuple(files), models=tuple(models), evaluation=evaluation,
        published=published, comparisons=tuple(comparisons), not_compared=tuple(not_compared),
        spread=tuple(spread_of(study, runs, seeds)), figures=tuple(figures), not_drawn=tuple(not_drawn),
        traces=traces)


# -- figures -------------------------------------------------------------------------------------
def psd(values: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """One-sided PSD by Welch's method (Hann, 50 % overlap, segments of :data:`PSD_SEGMENT` s at most).

    Examples
    --------
    >>> t = np.arange(0.0, 8.0, 1e-3)
    >>> frequency, density = psd(np.sin(2 * np.pi * 5.0 * t), 1e-3)
    >>> float(frequency[density.argmax()])
    5.0
    """
    import scipy.signal  # not at start-up: the command line's --help stays fast

    values = np.asarray(values, dtype=float)
    segment = min(values.size, int(round(PSD_SEGMENT / dt)))
    return scipy.signal.welch(values, fs=1.0 / dt, nperseg=segment)


def draw_figure(plan: FigurePlan, traces: dict[str, Trace], path: Path) -> None:
    """Draw ``plan`` (one axis per signal, every design overlaid) into the PNG ``path``."""
    from matplotlib.figure import Figure

    figure = Figure(figsize=(8.0, 0.8 + 2.0 * len(plan.signals)), layout="constrained")
    axes = figure.subplots(len(plan.signals), 1, sharex=True, squeeze=False)[:, 0]
    for axis, signal in zip(axes, plan.signals):
        unit = signal_unit(signal)
        for design in plan.designs:
            time, values = traces[design].window(signal, plan.start, plan.stop)
            if plan.kind == "time":
                axis.plot(time, values, label=design, linewidth=0.8)
            elif values.size >= 8:
                frequency, density = psd(values, float(time[1] - time[0]))
                axis.loglog(frequency[1:], density[1:], label=design, linewidth=0.8)
            else:
                axis.text(0.5, 0.5, "too few samples for a PSD", transform=axis.transAxes, ha="center")
        if plan.kind == "time":
            axis.set_ylabel(f"{signal}\n({unit})" if unit else signal, fontsize=8)
        else:
            axis.set_ylabel(f"{signal}\n(({unit})²/Hz)" if unit else f"{signal}\n(1/Hz)", fontsize=8)
        axis.grid(True, which="both", linewidth=0.3)
    axes[0].legend(fontsize=8, loc="upper right")
    axes[-1].set_xlabel("time (s)" if plan.kind == "time" else "frequency (Hz)")
    figure.suptitle(plan.title, fontsize=10)
    figure.savefig(path, dpi=100)


# -- writing -------------------------------------------------------------------------------------
def _jsonable(value):
    """``value`` with numpy scalars as Python numbers and non-finite floats as ``None``."""
    if isinstance(value, dict):
        return {str(key): _jsonable(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(item) for item in value]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    return value


def check_report_folder(out_dir: str | os.PathLike) -> Path:
    """``out_dir`` if a report may be written there (checked before anything runs): a new folder
    in a writable folder, an empty folder or a previous report (a ``results.json``)."""
    out = Path(out_dir)
    if out.exists() and (not out.is_dir() or (any(out.iterdir()) and not (out / "results.json").is_file())):
        raise UserError(f"--out {out}: exists and is not a report folder (no results.json); "
                        "give a new folder or remove it")
    parent = out.resolve().parent
    if not parent.is_dir() or not os.access(parent, os.W_OK | os.X_OK):
        raise UserError(f"--out {out}: cannot write into {parent}")
    return out


def write_report(report: Report, out_dir: str | os.PathLike) -> Path:
    """Write ``report`` into ``out_dir`` whole or not at all; returns the folder.

    An existing ``out_dir`` is replaced only if it holds a previous report (a ``results.json``)
    or nothing; on any failure it is left as it was.
    """
    out = check_report_folder(out_dir)
    blocks = report.blocks()
    with atomic_directory(out) as folder:
        for plan in report.figures:
            draw_figure(plan, report.traces[plan.scenario], folder / plan.filename)
        (folder / "report.md").write_text(to_markdown(blocks), encoding="utf-8")
        (folder / "report.html").write_text(to_html(blocks, report.title), encoding="utf-8")
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(folder, 0o777 & ~umask)  # a folder like any other, not mkdtemp's 0700
        (folder / "results.json").write_text(
            json.dumps(_jsonable(report.to_json()), indent=2, allow_nan=False) + "\n", encoding="utf-8")
    return out


# -- a tiny document model and its two renderers -------------------------------------------------
@dataclass(frozen=True)
class Heading:
    level: int
    text: str


@dataclass(frozen=True)
class Paragraph:
    text: str


@dataclass(frozen=True)
class Table:
    header: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]


@dataclass(frozen=True)
class Image:
    src: str
    alt: str


@dataclass(frozen=True)
class Items:
    """A bullet list; an item is a string or ``(text, sub-items)``."""

    items: tuple


def _item(item) -> tuple[str, tuple[str, ...]]:
    return (item, ()) if isinstance(item, str) else (item[0], tuple(item[1]))


def to_markdown(blocks) -> str:
    """Markdown of ``blocks`` (text may hold ```code``` and ``**bold**``, as Markdown has them)."""
    parts = []
    for block in blocks:
        if isinstance(block, Heading):
            parts.append("#" * block.level + " " + block.text)
        elif isinstance(block, Paragraph):
            parts.append(block.text)
        elif isinstance(block, Table):
            def line(cells):
                return "| " + " | ".join(str(cell).replace("|", "\\|") for cell in cells) + " |"
            parts.append("\n".join([line(block.header), "|" + "---|" * len(block.header)]
                                   + [line(row) for row in block.rows]))
        elif isinstance(block, Image):
            parts.append(f"![{block.alt}]({block.src})")
        elif isinstance(block, Items):
            lines = []
            for item in block.items:
                text, sub = _item(item)
                lines.append(f"- {text}")
                lines += [f"  - {s}" for s in sub]
            parts.append("\n".join(lines))
        else:
            raise TypeError(f"not a report block: {block!r}")
    return "\n\n".join(parts) + "\n"


def _inline(text: str) -> str:
    """Escaped HTML of ``text`` with its ```code``` and ``**bold**`` spans."""
    escaped = html.escape(text, quote=False)
    escaped = re.sub(r"`([^`]+)`", r"<code>\1</code>", escaped)
    return re.sub(r"\*\*([^*]+)\*\*", r"<strong>\1</strong>", escaped)


_STYLE = ("body{font-family:sans-serif;max-width:72em;margin:2em auto;padding:0 1em;line-height:1.4}"
          "table{border-collapse:collapse;margin:0.5em 0 1em}th,td{border:1px solid #bbb;padding:0.2em 0.5em;"
          "text-align:left;font-size:0.9em}th{background:#eee}code{background:#f4f4f4}img{max-width:100%}")


def to_html(blocks, title: str) -> str:
    """A standalone HTML page of ``blocks`` (images are relative links)."""
    parts = []
    for block in blocks:
        if isinstance(block, Heading):
            parts.append(f"<h{block.level}>{_inline(block.text)}</h{block.level}>")
        elif isinstance(block, Paragraph):
            parts.append(f"<p>{_inline(block.text)}</p>")
        elif isinstance(block, Table):
            head = "".join(f"<th>{_inline(str(cell))}</th>" for cell in block.header)
            body = "".join("<tr>" + "".join(f"<td>{_inline(str(cell))}</td>" for cell in row) + "</tr>"
                           for row in block.rows)
            parts.append(f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>")
        elif isinstance(block, Image):
            parts.append(f'<figure><img src="{html.escape(block.src)}" alt="{html.escape(block.alt)}">'
                         f"<figcaption>{_inline(block.alt)}</figcaption></figure>")
        elif isinstance(block, Items):
            lines = []
            for item in block.items:
                text, sub = _item(item)
                inner = "<ul>" + "".join(f"<li>{_inline(s)}</li>" for s in sub) + "</ul>" if sub else ""
                lines.append(f"<li>{_inline(text)}{inner}</li>")
            parts.append("<ul>" + "".join(lines) + "</ul>")
        else:
            raise TypeError(f"not a report block: {block!r}")
    return (f'<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n<title>{html.escape(title)}</title>\n'
            f"<style>{_STYLE}</style>\n</head>\n<body>\n" + "\n".join(parts) + "\n</body>\n</html>\n")
