"""What :meth:`~mrcontrol.designs.Study.evaluate` found, as typed results.

An :class:`Evaluation` holds one :class:`ScenarioResult` per scenario, each one
:class:`DesignResult` per design, each one :class:`SignalResult` per scored signal
(its :class:`Indices` and their ratios to the baseline design, and its settling time),
the ISO 2631-1 :class:`ComfortFigures` of the comfort signals, the figures of each MR
damper (:class:`DamperFigures`) and, where the study has a clairvoyant bound, the
:class:`BoundFigures`. :meth:`Evaluation.to_json` is the JSON of ``mrcontrol simulate
--json`` (the keys, their order and the values of the nested dicts the evaluation was
before it was typed); :meth:`Evaluation.from_json` reads it back; :meth:`Evaluation.to_pandas`
is a tidy table.

An :class:`Evaluation` and a :class:`ScenarioResult` show themselves (docs/display.md): in Jupyter as
the table of designs against the baseline (``_repr_html_``, :meth:`Evaluation.table`: each scored
signal's rms and its ratio, each comfort signal's a_w and its ratio, the achieved fraction where there
is a bound), and :meth:`Evaluation.plot` draws each design's ratios as bars.

The names of the indices are those of :mod:`mrcontrol.indices` (``INDEX_NAMES``,
``COMFORT_INDEX_NAMES``, ``COMFORT_NUMBER_NAMES``).

Examples
--------
>>> signal = SignalResult("body_acceleration", Indices(1.2, 3.5, 40.0), Indices(0.8, 0.9, 1.1), 2.5)
>>> design = DesignResult("skyhook", {"body_acceleration": signal})
>>> evaluation = Evaluation("study.toml", "passive", (ScenarioResult("iso_c", (design,)),))
>>> evaluation.scenario("iso_c").design("skyhook").signals["body_acceleration"].ratios.rms
0.8
>>> evaluation.to_json()["scenarios"][0]["designs"][0]["relative"]
{'body_acceleration': {'rms': 0.8, 'max': 0.9, 'd_rms': 1.1}}
>>> Evaluation.from_json(evaluation.to_json()) == evaluation
True
>>> evaluation.table().dicts()
[{'scenario': 'iso_c', 'design': 'skyhook', 'body_acceleration.rms': 1.2, 'body_acceleration.rms_ratio': 0.8}]
"""

from __future__ import annotations

import html
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, field, fields
from typing import Any

from .indices import COMFORT_NUMBER_NAMES, INDEX_NAMES
from .tables import Table, import_pandas, ratio_figure, ratio_table

__all__ = ["TIDY_COLUMNS", "BoundFigures", "ComfortFigures", "DamperFigures", "DesignResult", "Evaluation", "Indices",
           "ScenarioResult", "SignalResult"]


@dataclass(frozen=True)
class Indices:
    """``rms``, ``max`` and ``d_rms`` of one signal (:func:`mrcontrol.indices.signal_indices`),
    or their ratios to the baseline's (:func:`mrcontrol.indices.index_ratios`).

    ``rms`` and ``max`` are in the signal's unit, ``d_rms`` (the rms of its time
    derivative) in that unit per second; ratios have no unit.
    """

    rms: float
    max: float
    d_rms: float

    @classmethod
    def from_json(cls, data: Mapping[str, float]) -> Indices:
        """From ``{"rms": ..., "max": ..., "d_rms": ...}``."""
        return cls(*(data[name] for name in INDEX_NAMES))

    def to_json(self) -> dict[str, float]:
        """``{"rms": ..., "max": ..., "d_rms": ...}`` (the order of ``INDEX_NAMES``)."""
        return {name: getattr(self, name) for name in INDEX_NAMES}


@dataclass(frozen=True)
class ComfortFigures:
    """The ISO 2631-1 figures of one comfort signal (:func:`mrcontrol.indices.comfort`).

    Attributes
    ----------
    weighting : str
        ``Wk`` or ``Wd``.
    duration : float
        The record's length, s.
    a_w, vdv, mtvv : float
        Weighted rms (m/s^2), vibration dose value (m/s^1.75), maximum transient vibration
        value (m/s^2).
    crest_factor : float
    band : str
        The comfort band of ``a_w`` (ISO 2631-1 Annex C).
    """

    weighting: str
    duration: float
    a_w: float
    vdv: float
    mtvv: float
    crest_factor: float
    band: str

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> ComfortFigures:
        """From the dict :func:`mrcontrol.indices.comfort` returns."""
        return cls(**{item.name: data[item.name] for item in fields(cls)})

    def to_json(self) -> dict[str, object]:
        """The dict :func:`mrcontrol.indices.comfort` returns (same keys, same order)."""
        return {item.name: getattr(self, item.name) for item in fields(self)}

    def numbers(self) -> dict[str, float]:
        """The figures that are numbers (``COMFORT_NUMBER_NAMES``: not the band), by name."""
        return {name: getattr(self, name) for name in COMFORT_NUMBER_NAMES}


@dataclass(frozen=True)
class SignalResult:
    """One scored signal of one design on one scenario.

    Attributes
    ----------
    name : str
        The signal.
    indices : Indices
        Its rms, max and d_rms.
    ratios : Indices
        Each divided by the baseline design's on the same road.
    settling_time : float
        :func:`mrcontrol.indices.settling_time`, s.
    """

    name: str
    indices: Indices
    ratios: Indices
    settling_time: float


@dataclass(frozen=True)
class DamperFigures:
    """One MR damper's figures over a run: its peak force (N) and the fraction of the time
    at its highest command (:func:`mrcontrol.indices.high_command_fraction`)."""

    peak_force: float
    high_command_fraction: float

    def to_json(self) -> dict[str, float]:
        return {"peak_force": self.peak_force, "high_command_fraction": self.high_command_fraction}


@dataclass(frozen=True)
class BoundFigures:
    """Where the study has a clairvoyant bound (:func:`mrcontrol.bound.achieved_fractions`).

    Attributes
    ----------
    bound : str
        The clairvoyant design.
    objective : float
        The bound's objective on this design's run.
    achieved_fraction : float or None
        ``(J_baseline - J) / (J_baseline - J_bound)``: 0 for the baseline (the bound's
        ``fraction_baseline``, default the study's), 1 for the bound; ``None`` where the bound does no
        better than the baseline.
    """

    bound: str
    objective: float
    achieved_fraction: float | None

    def to_json(self) -> dict[str, object]:
        return {"bound": self.bound, "objective": self.objective, "achieved_fraction": self.achieved_fraction}


@dataclass(frozen=True)
class DesignResult:
    """One design on one scenario.

    Attributes
    ----------
    name : str
        The design.
    signals : dict
        Scored signal -> :class:`SignalResult`, in the order of ``[scoring] signals``.
    comfort : dict
        Comfort signal -> :class:`ComfortFigures` (empty when the study scores none).
    dampers : dict
        MR damper site -> :class:`DamperFigures` (empty for a design without MR dampers).
    bound : BoundFigures or None
        Where the study has a clairvoyant bound.
    """

    name: str
    signals: Mapping[str, SignalResult]
    comfort: Mapping[str, ComfortFigures] = field(default_factory=dict)
    dampers: Mapping[str, DamperFigures] = field(default_factory=dict)
    bound: BoundFigures | None = None

    @property
    def achieved_fraction(self) -> float | None:
        """The bound's achieved fraction (``None`` without a bound, or where it is undefined)."""
        return None if self.bound is None else self.bound.achieved_fraction

    def to_json(self) -> dict:
        """The design's entry of ``simulate --json``."""
        entry: dict = {"name": self.name,
                       "indices": {name: s.indices.to_json() for name, s in self.signals.items()},
                       "relative": {name: s.ratios.to_json() for name, s in self.signals.items()}}
        if self.comfort:
            entry["comfort"] = {name: figures.to_json() for name, figures in self.comfort.items()}
        entry["settling_time"] = {name: s.settling_time for name, s in self.signals.items()}
        if self.dampers:
            entry["dampers"] = {site: figures.to_json() for site, figures in self.dampers.items()}
        if self.bound is not None:
            entry.update(self.bound.to_json())
        return entry

    @classmethod
    def from_json(cls, data: Mapping) -> DesignResult:
        """From a design's entry of ``simulate --json``."""
        signals = {name: SignalResult(name, Indices.from_json(values), Indices.from_json(data["relative"][name]),
                                      data["settling_time"][name])
                   for name, values in data["indices"].items()}
        comfort = {name: ComfortFigures.from_json(values) for name, values in data.get("comfort", {}).items()}
        dampers = {site: DamperFigures(values["peak_force"], values["high_command_fraction"])
                   for site, values in data.get("dampers", {}).items()}
        bound = (BoundFigures(data["bound"], data["objective"], data["achieved_fraction"])
                 if "achieved_fraction" in data else None)
        return cls(data["name"], signals, comfort, dampers, bound)


@dataclass(frozen=True)
class ScenarioResult:
    """Every design on one scenario (the same road realisation for each).

    In Jupyter it shows its table of designs against the baseline (:meth:`table`); :meth:`plot` draws it.

    Attributes
    ----------
    name : str
    designs : tuple of DesignResult
        In the order of the design file.
    warnings : tuple of str
        What a run had to do that it says (a rerun with a finer sub-step, ...).
    """

    name: str
    designs: tuple[DesignResult, ...]
    warnings: tuple[str, ...] = ()

    def design(self, name: str) -> DesignResult:
        """The result of design ``name``."""
        for design in self.designs:
            if design.name == name:
                return design
        raise KeyError(f"scenario '{self.name}' has no design '{name}' ({', '.join(d.name for d in self.designs)})")

    def to_json(self) -> dict:
        """The scenario's entry of ``simulate --json``."""
        return {"name": self.name, "designs": [design.to_json() for design in self.designs],
                **({"warnings": list(self.warnings)} if self.warnings else {})}

    @classmethod
    def from_json(cls, data: Mapping) -> ScenarioResult:
        return cls(data["name"], tuple(DesignResult.from_json(d) for d in data["designs"]),
                   tuple(data.get("warnings", ())))

    @property
    def baseline(self) -> str | None:
        """The design the ratios are to, as the scenario alone tells it: the first whose every ratio is 1
        (an :class:`Evaluation` names its own); ``None`` where none is."""
        for design in self.designs:
            if design.signals and all(value == 1.0 for s in design.signals.values()
                                         for value in s.ratios.to_json().values()):
                return design.name
        return None

    def table(self, baseline: str | None = None) -> Table:
        """The designs against ``baseline`` (default :attr:`baseline`), a :class:`~mrcontrol.tables.Table` (as
        :meth:`Evaluation.table`)."""
        baseline = baseline or self.baseline
        return ratio_table(_flat_rows(self), ("scenario", "design"), baseline,
                           f"scenario {self.name}: ratios to {baseline}")

    def _repr_html_(self) -> str:
        return self.table().to_html() + _warnings_html(self.warnings)

    def plot(self, baseline: str | None = None, title: str = ""):
        """Bars of each design's ratios to ``baseline`` (default :attr:`baseline`), a group per signal (the rms
        of each scored signal, the a_w of each comfort signal); returns the ``matplotlib.figure.Figure``."""
        baseline = baseline or self.baseline
        return ratio_figure(self.table(baseline), baseline, title)

    def to_pandas(self):
        """The scenario's rows of :meth:`Evaluation.to_pandas` (needs pandas)."""
        pandas = import_pandas("ScenarioResult.to_pandas()")
        return pandas.DataFrame(_tidy_rows(self), columns=TIDY_COLUMNS)


#: the columns of :meth:`Evaluation.to_pandas`
TIDY_COLUMNS = ["scenario", "design", "signal", "index", "value", "ratio"]


def _flat_rows(scenario: ScenarioResult) -> list[dict]:
    """One row per design, as a sweep's (``<signal>.rms``, ``<signal>.rms_ratio``, ``<comfort signal>.a_w``),
    with ``achieved_fraction`` where the design has a bound."""
    rows = []
    for design in scenario.designs:
        row: dict = {"scenario": scenario.name, "design": design.name}
        for signal in design.signals.values():
            row[f"{signal.name}.rms"] = signal.indices.rms
            row[f"{signal.name}.rms_ratio"] = signal.ratios.rms
        for name, figures in design.comfort.items():
            row[f"{name}.a_w"] = figures.a_w
        if design.bound is not None:
            row["achieved_fraction"] = design.bound.achieved_fraction
        rows.append(row)
    return rows


def _tidy_rows(scenario: ScenarioResult) -> list[dict]:
    """The rows of :meth:`Evaluation.to_pandas` of one scenario."""
    rows = []
    for design in scenario.designs:
        key = {"scenario": scenario.name, "design": design.name}
        for signal in design.signals.values():
            ratios = signal.ratios.to_json()
            rows += [{**key, "signal": signal.name, "index": index, "value": value, "ratio": ratios[index]}
                     for index, value in signal.indices.to_json().items()]
        for name, figures in design.comfort.items():
            rows += [{**key, "signal": name, "index": index, "value": value, "ratio": None}
                     for index, value in figures.numbers().items()]
        for signal in design.signals.values():
            rows.append({**key, "signal": signal.name, "index": "settling_time",
                         "value": signal.settling_time, "ratio": None})
        for site, damper in design.dampers.items():
            rows += [{**key, "signal": site, "index": index, "value": value, "ratio": None}
                     for index, value in damper.to_json().items()]
        if design.bound is not None:
            rows += [{**key, "signal": None, "index": index, "value": getattr(design.bound, index),
                      "ratio": None} for index in ("objective", "achieved_fraction")]
    return rows


def _warnings_html(warnings: Iterable[str]) -> str:
    items = "".join(f"<li>{html.escape(text)}</li>" for text in warnings)
    return f"\n<p>warnings:</p><ul>{items}</ul>" if items else ""


@dataclass(frozen=True)
class Evaluation:
    """What :meth:`~mrcontrol.designs.Study.evaluate` found.

    In Jupyter it shows its table of designs against the baseline (:meth:`table`) and its warnings;
    :meth:`plot` draws each design's ratios.

    Attributes
    ----------
    file : str
        The design file.
    baseline : str
        The design the ratios are to.
    scenarios : tuple of ScenarioResult
    """

    file: str
    baseline: str
    scenarios: tuple[ScenarioResult, ...]

    def scenario(self, name: str) -> ScenarioResult:
        """The result of scenario ``name``."""
        for scenario in self.scenarios:
            if scenario.name == name:
                return scenario
        raise KeyError(f"no scenario '{name}' ({', '.join(s.name for s in self.scenarios)})")

    def warnings(self) -> Iterator[str]:
        """Every scenario's warnings, in order."""
        for scenario in self.scenarios:
            yield from scenario.warnings

    def to_json(self) -> dict:
        """The JSON of ``mrcontrol simulate --json``: ``{"file", "baseline", "scenarios": [...]}``."""
        return {"file": self.file, "baseline": self.baseline,
                "scenarios": [scenario.to_json() for scenario in self.scenarios]}

    @classmethod
    def from_json(cls, data: Mapping) -> Evaluation:
        """From :meth:`to_json` (or a ``simulate --json`` file read with ``json.load``).

        Raises
        ------
        KeyError
            A key the evaluation must have is missing.
        """
        return cls(data["file"], data["baseline"], tuple(ScenarioResult.from_json(s) for s in data["scenarios"]))

    def table(self) -> Table:
        """The designs against the baseline, a :class:`~mrcontrol.tables.Table`: one row per scenario and
        design, with ``scenario``, ``design``, each scored signal's ``<signal>.rms`` and ``<signal>.rms_ratio``,
        each comfort signal's ``<signal>.a_w`` and ``<signal>.a_w_ratio`` (to the baseline's a_w on the same
        road), and ``achieved_fraction`` where the study has a bound (empty where it is undefined).

        Its ``to_pandas()`` is this table as a frame; :meth:`to_pandas` is the tidy form of every figure.
        """
        rows = [row for scenario in self.scenarios for row in _flat_rows(scenario)]
        return ratio_table(rows, ("scenario", "design"), self.baseline, f"{self.file}: ratios to {self.baseline}")

    def _repr_html_(self) -> str:
        return self.table().to_html() + _warnings_html(self.warnings())

    def plot(self, title: str = ""):
        """Bars of each design's ratios to the baseline, one panel per scenario and a group of bars per signal (the
        rms of each scored signal, the a_w of each comfort signal), a dashed line at 1; returns the
        ``matplotlib.figure.Figure`` (in a notebook it shows itself; ``figure.savefig(path)`` writes it).

        Examples
        --------
        >>> signal = SignalResult("x", Indices(1.0, 2.0, 3.0), Indices(0.5, 0.6, 0.7), 0.0)
        >>> base = SignalResult("x", Indices(2.0, 3.0, 4.0), Indices(1.0, 1.0, 1.0), 0.0)
        >>> evaluation = Evaluation("f.toml", "passive", (ScenarioResult("road", (
        ...     DesignResult("passive", {"x": base}), DesignResult("skyhook", {"x": signal}))),))
        >>> [float(bar.get_height()) for bar in evaluation.plot().axes[0].patches]
        [0.5]
        """
        return ratio_figure(self.table(), self.baseline, title or self.file)

    def to_pandas(self):
        """The evaluation in long (tidy) form, as a ``pandas.DataFrame``; needs pandas.

        One row per scenario, design, signal (or damper site) and figure: columns
        ``scenario``, ``design``, ``signal``, ``index`` (``rms``, ``max``, ``d_rms``, the
        numeric comfort figures ``a_w``, ``vdv``, ``mtvv``, ``crest_factor``,
        ``settling_time``, ``peak_force``, ``high_command_fraction``, and with a bound
        ``objective`` and ``achieved_fraction`` with no signal), ``value`` and ``ratio``
        (to the baseline, where there is one; else missing). The comfort band (a word) and
        the weighting are left out: every value is a number. :meth:`table` is the wide table of
        designs against the baseline.

        Raises
        ------
        UserError
            pandas is not installed.
        """
        pandas = import_pandas("Evaluation.to_pandas()")
        rows = [row for scenario in self.scenarios for row in _tidy_rows(scenario)]
        return pandas.DataFrame(rows, columns=TIDY_COLUMNS)
