"""The ``[published]`` and ``[report]`` tables of a design file, read when the study loads.

:func:`mrcontrol.study.load_study` calls :func:`read_published` and
:func:`read_report_options` once the designs, scenarios and signals are known, so that
``Study.published`` and ``Study.report`` hold the typed tables (:class:`Published`,
:class:`ReportOptions`) and every command (``simulate`` as much as ``report``) refuses a
bad table at once, naming the file and the key. The tables themselves are described in
docs/report.md.

Examples
--------
>>> from types import SimpleNamespace
>>> study = SimpleNamespace(file="study.toml", scenarios={"paved": None}, designs={"passive": None, "LQG": None},
...                         signals=("q_C",), comfort=(), baseline="passive",
...                         designs_on=lambda scenario: ("passive", "LQG"))
>>> table = {"ratios": {"paved": {"LQG": {"q_C": {"ratios": [0.54, 0.52, float("nan")], "note": "why"}}}}}
>>> [(f.index, f.value, f.note) for f in read_published(table, study).figures]
[('rms', 0.54, 'why'), ('max', 0.52, 'why')]
>>> read_published({"tolerence": 0.1}, study)
Traceback (most recent call last):
...
mrcontrol.params.ParameterError: study.toml: unknown key 'published.tolerence' (allowed here: ...)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

from .. import params
from ..indices import COMFORT_NUMBER_NAMES, INDEX_NAMES
from ..params import Section

__all__ = ["COMFORT_INDICES", "FIGURE_KINDS", "FREQUENCY_TOLERANCE", "PSD_BAND", "RATIO_TOLERANCE", "SIGNAL_INDICES",
           "VALUE_TOLERANCE", "FigureRequest", "Published", "PublishedFigure", "PublishedFrequencies", "ReportOptions",
           "StudyTables", "read_published", "read_report_options"]


class StudyTables(Protocol):
    """What the readers check a table against: the study being loaded (its file, model, scenarios,
    designs, signals, comfort signals, baseline, and the designs that run on each scenario)."""

    @property
    def file(self) -> Any: ...

    @property
    def model(self) -> Any: ...

    @property
    def scenarios(self) -> dict: ...

    @property
    def designs(self) -> dict: ...

    @property
    def signals(self) -> tuple[str, ...]: ...

    @property
    def comfort(self) -> tuple[str, ...]: ...

    @property
    def baseline(self) -> str: ...

    def designs_on(self, scenario: str) -> tuple[str, ...]: ...

#: indices of each scored signal (ratios to the baseline in the design file's tables)
SIGNAL_INDICES = INDEX_NAMES
#: ISO 2631-1 figures of each comfort signal that a published value may name
COMFORT_INDICES = COMFORT_NUMBER_NAMES
FIGURE_KINDS = ("time", "psd")
#: absolute tolerance of a published ratio to the baseline
RATIO_TOLERANCE = 0.10
#: relative tolerance of any other published value
VALUE_TOLERANCE = 0.10
#: relative tolerance of a published natural frequency
FREQUENCY_TOLERANCE = 0.05
#: the band the PSD figures draw, Hz: the ride band of ISO 2631-1 (0.5-80 Hz, its Wk and Wd weightings)
PSD_BAND = (0.5, 80.0)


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

    @property
    def designs(self) -> tuple[str, ...]:
        """The designs the figure is reproduced from: its own and its reference's."""
        return (self.design,) + ((self.reference[1],) if self.reference else ())


@dataclass(frozen=True)
class PublishedFrequencies:
    """The published undamped natural frequencies of one vehicle file, lowest first (Hz)."""

    model: Path
    values: tuple[float, ...]
    tolerance: float = FREQUENCY_TOLERANCE
    source: str = ""
    note: str = ""


@dataclass(frozen=True)
class Published:
    """The design file's ``[published]`` table."""

    source: str = ""
    tolerance: float = RATIO_TOLERANCE
    figures: tuple[PublishedFigure, ...] = ()
    frequencies: tuple[PublishedFrequencies, ...] = ()

    def frequencies_of(self, model: str | Path) -> PublishedFrequencies | None:
        """The published frequencies of vehicle file ``model`` (``None`` if the table has none)."""
        wanted = Path(model).resolve()
        return next((f for f in self.frequencies if f.model.resolve() == wanted), None)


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
    #: ``(low, high)`` in Hz: the band the PSD figures draw
    psd_band: tuple[float, float] = PSD_BAND
    #: the causal designs exported for the report's section of exported designs (its ``export`` key:
    #: step time, code sizes, software-in-the-loop agreement; ``mrcontrol report --export``)
    export: tuple[str, ...] = ()

    def realisations_or(self, count: int | None) -> int:
        """``count`` road realisations per scenario (within the memory budget), else the file's ``realisations``.

        >>> ReportOptions(realisations=3).realisations_or(None), ReportOptions().realisations_or(5)
        (3, 5)
        >>> ReportOptions().realisations_or(0)
        Traceback (most recent call last):
        ...
        mrcontrol.errors.UserError: realisations: expected a whole number >= 1, got 0
        """
        from ..limits import TASK_BYTES, check_count

        if count is None:
            return self.realisations  # checked when the file was read
        return check_count("", count, TASK_BYTES, parameter="realisations")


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


def _signal_for(study: StudyTables, section: Section, index: str) -> str:
    """The key ``signal`` of ``section``: a scored signal, or a comfort signal for a comfort index."""
    if index in COMFORT_INDICES:
        if not study.comfort:
            raise section.error("index", f"one of {', '.join(SIGNAL_INDICES)} (the study scores no comfort)",
                                index)
        return _choice(section, "signal", study.comfort, "a comfort signal (scoring.comfort)")
    return _choice(section, "signal", study.signals, "a scored signal (scoring.signals)")


def read_published(table: dict[str, Any], study: StudyTables) -> Published:
    """The design file's ``[published]`` table, checked against the study's scenarios, designs and signals.

    Parameters
    ----------
    table : dict
        The raw table (``{}`` when the file has none).
    study : Study
        The study being loaded (its file, scenarios, designs, signals, comfort and baseline).

    Raises
    ------
    mrcontrol.params.ParameterError
        An unknown key, scenario, design, signal or index, a ratio list not of three numbers.
    """
    section, values = _tables(Section(table, study.file, "published"), "values")
    section, frequency_tables = _tables(section, "frequencies")
    source = section.string("source", "")
    tolerance = section.positive("tolerance", "", RATIO_TOLERANCE)
    figures = []
    ratios = section.section("ratios", None)
    if ratios is not None:
        for scenario in ratios.data:
            if scenario not in study.scenarios:
                raise ratios.error(scenario, f"a scenario of the study ({', '.join(study.scenarios)})", scenario)
            by_design = ratios.section(scenario)
            for design in by_design.data:
                if design not in study.designs_on(scenario):
                    raise by_design.error(design, f"a design run on scenario {scenario} "
                                                  f"({', '.join(study.designs_on(scenario))})", design)
                figures += _published_ratios(study, by_design.section(design), scenario, design, tolerance)
            by_design.done()
        ratios.done()
    for value_table in values:
        figures.append(_published_value(study, value_table))
        value_table.done()
    frequencies = tuple(_published_frequencies(study, entry) for entry in frequency_tables)
    section.done()
    return Published(source, tolerance, tuple(figures), frequencies)


def _published_ratios(study: StudyTables, by_signal: Section, scenario: str, design: str,
                      tolerance: float) -> list[PublishedFigure]:
    """The ratios of one ``[published.ratios.SCENARIO.DESIGN]`` table: ``signal = [rms, max, d_rms]``,
    or ``signal = { ratios = [rms, max, d_rms], note = "..." }`` where its rows carry a note (or
    ``note = { max = "..." }``: a note on one index's row); a ``note`` key of the table itself is
    shown on every row of that design."""
    figures = []
    common = by_signal.string("note", "")
    for signal in by_signal.data:
        if signal == "note":
            continue
        if signal not in study.signals:
            raise by_signal.error(signal, f"a scored signal ({', '.join(study.signals)})", signal)
        notes = dict.fromkeys(SIGNAL_INDICES, "")
        if isinstance(by_signal.data.get(signal), dict):
            entry = by_signal.section(signal)
            numbers = entry.numbers("ratios", "")
            if isinstance(entry.data.get("note"), dict):  # one note per index: note = { max = "..." }
                by_index = entry.section("note")
                notes.update({index: by_index.string(index, "") for index in SIGNAL_INDICES})
                by_index.done()
            else:
                notes = dict.fromkeys(SIGNAL_INDICES, entry.string("note", ""))
            entry.done()
            where, name = entry, "ratios"
        else:
            numbers = by_signal.numbers(signal, "")
            where, name = by_signal, signal
        if len(numbers) != len(SIGNAL_INDICES):
            raise where.error(name, "a list [rms, max, d_rms] of three ratios (nan where the paper gives none)",
                              list(numbers))
        for index, number in zip(SIGNAL_INDICES, numbers):
            if not math.isnan(number):
                figures.append(PublishedFigure(
                    label=f"{signal} {index} ratio, {design}, {scenario}", value=number, scenario=scenario,
                    design=design, signal=signal, index=index, tolerance=tolerance,
                    reference=(scenario, study.baseline),
                    note="; ".join(text for text in (notes[index], common) if text)))
    by_signal.done()
    return figures


def _published_value(study: StudyTables, table: Section) -> PublishedFigure:
    """One ``[[published.values]]`` entry."""
    label = table.string("label")
    unit = table.string("unit", "")
    if unit in params.UNITS:
        raise table.error("unit", "the SI unit the value is in (write a value in another unit as "
                                  f"value = {{ value = ..., unit = {unit!r} }})", unit)
    value = table.number("value", unit)
    scenario = _choice(table, "scenario", tuple(study.scenarios), "a scenario")
    design = _choice(table, "design", study.designs_on(scenario), f"a design run on scenario {scenario}")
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
        if reference[1] not in study.designs_on(reference[0]):
            raise other.error("design", f"a design run on scenario {reference[0]} "
                                        f"({', '.join(study.designs_on(reference[0]))})", reference[1])
        other.done()
        if reference == (scenario, design):
            raise table.error("relative_to", "another run than the value's own scenario and design",
                              dict(zip(("scenario", "design"), reference)))
    return PublishedFigure(
        label=label, value=value, scenario=scenario, design=design, signal=signal, index=index,
        tolerance=table.positive("tolerance", "", VALUE_TOLERANCE), relative_tolerance=True,
        reference=reference, unit=unit, source=table.string("source", ""), note=table.string("note", ""))


def _published_frequencies(study: StudyTables, table: Section) -> PublishedFrequencies:
    """One ``[[published.frequencies]]`` entry: a vehicle file of the study and its frequencies."""
    model = Path(study.file).parent / table.string("model")
    files = [study.model] + [s.model for s in study.scenarios.values()]
    files += [d.design_model for d in study.designs.values() if d.design_model is not None]
    if model.resolve() not in {Path(f).resolve() for f in files}:
        raise table.error("model", "a vehicle file of the study (relative to the design file)", str(model))
    values = table.numbers("values", "Hz")
    if not values or any(not v > 0 for v in values):
        raise table.error("values", "a list of positive frequencies in Hz", list(values))
    found = PublishedFrequencies(model, values, table.positive("tolerance", "", FREQUENCY_TOLERANCE),
                                 table.string("source", ""), table.string("note", ""))
    table.done()
    return found


def read_report_options(table: dict[str, Any], study: StudyTables) -> ReportOptions:
    """The design file's ``[report]`` table (number of realisations, PSD band, extra figures, designs exported).

    Parameters
    ----------
    table : dict
        The raw table (``{}`` when the file has none).
    study : Study
        The study being loaded (its file, scenarios and designs).
    """
    section, tables = _tables(Section(table, study.file, "report"), "figures")
    realisations = section.integer("realisations", 1, minimum=1)
    band = section.numbers("psd_band", "Hz", PSD_BAND)
    if len(band) != 2 or not 0 < band[0] < band[1]:
        raise section.error("psd_band", "[low, high] in Hz with 0 < low < high", list(band))
    exported = section.strings("export", ())
    if exported:   # designs whose law exports (a bound does not: it is not causal)
        causal = tuple(name for name, design in study.designs.items() if design.runner.is_law)
        for design in exported:
            if design not in causal:
                raise section.error("export", f"causal designs of this file ({', '.join(causal)})", design)
    section.done()
    figures = []
    for entry in tables:
        title = entry.string("title")
        scenario = _choice(entry, "scenario", tuple(study.scenarios), "a scenario")
        signals = entry.strings("signals")
        if not signals:
            raise entry.error("signals", "at least one signal")
        designs = entry.strings("designs", study.designs_on(scenario))
        for design in designs:
            if design not in study.designs_on(scenario):
                raise entry.error("designs", f"designs run on scenario {scenario} "
                                             f"({', '.join(study.designs_on(scenario))})", design)
        kind = entry.string("kind", "time", choices=FIGURE_KINDS)
        start = entry.nonnegative("start", "s", 0.0)
        stop = entry.positive("stop", "s", None)
        if stop is not None and stop <= start:
            raise entry.error("stop", f"a time after start ({start} s)", stop)
        entry.done()
        figures.append(FigureRequest(title, scenario, signals, designs, kind, start, stop))
    return ReportOptions(realisations, tuple(figures), (float(band[0]), float(band[1])), tuple(exported))
