"""A study: a design file read and checked, the document it came from, and the variants it gives.

:func:`load_study` reads a design file (its schema: :mod:`mrcontrol.study.schema`) into a
:class:`Study`. A study keeps its document, so that its variants — other values of some keys
(:meth:`Study.with_values`), a subset of its designs (:meth:`Study.only`), another design beside
them (:meth:`Study.with_design`), its road seeds moved (:meth:`Study.with_seed_offset`), another
duration, seed or road (:meth:`Study.with_overrides`) — are made without reading any file again.
Running (:meth:`Study.run`, each design's runner) and scoring (:meth:`Study.evaluate`) take the
run options beside the study (:class:`~mrcontrol.study.options.RunOptions`).

Every run of a scenario uses the same road realisation for every design, so the ratios to the
baseline compare designs, not roads.
"""

from __future__ import annotations

import hashlib
import pickle
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from .. import params
from ..closedloop import ClosedLoop
from ..dampers import Damper
from ..errors import UserError
from ..response import Response
from ..results import Evaluation
from ..roads import CsvRoad
from ..vehicles import Vehicle
from . import running, scoring
from .load import damper_from, parse, vehicle_from
from .options import RunOptions
from .published import Published, ReportOptions, read_published, read_report_options
from .running import LoopStore
from .schema import ALL_CORNERS, Design, Scenario
from .sensors import Instruments
from .uncertainty import Uncertainty

__all__ = ["LoopStore", "Study", "load_study", "pick_designs", "pick_scenarios"]


@dataclass(frozen=True)
class Study:
    """A design file, validated (:func:`load_study`)."""

    file: Path
    meta: params.Meta
    model: Path
    dampers: dict[str, Path]
    designs: dict[str, Design]
    scenarios: dict[str, Scenario]
    signals: tuple[str, ...]
    baseline: str
    comfort: tuple[str, ...] = ()
    weighting: str = "Wk"
    model_overrides: tuple[tuple[str, object], ...] = ()
    #: site of ``[dampers]`` -> ``(key, value)`` pairs set in that site's damper file
    damper_overrides: dict[str, tuple[tuple[str, object], ...]] = field(default_factory=dict)
    #: site of ``[dampers]`` -> its damper model, read once (with its overrides)
    damper_models: dict[str, Damper] = field(default_factory=dict)
    #: the optional ``[published]`` and ``[report]`` tables, read and checked at load
    #: (:func:`mrcontrol.study.published.read_published`, :func:`~mrcontrol.study.published.read_report_options`)
    published: Published = field(default_factory=Published)
    report: ReportOptions = field(default_factory=ReportOptions)
    #: the design file's ``compile`` key (None: absent); a run's :class:`RunOptions` may override it
    compile: bool | None = None
    #: the design file's document as read, and the dotted overrides this study was made with
    document: dict = field(default_factory=dict, repr=False)
    overrides: dict = field(default_factory=dict, repr=False)
    #: the variants made on top of the document (``(kind, arguments...)``), made again by :meth:`with_values`
    edits: tuple = field(default=(), repr=False)
    #: the file's ``[uncertainty]`` (:mod:`mrcontrol.study.uncertainty`; empty without one)
    uncertainty: Uncertainty = field(default_factory=Uncertainty)
    #: the file's ``[sensors]`` and ``[actuator]`` (:mod:`mrcontrol.study.sensors`; empty without them)
    instruments: Instruments = field(default_factory=Instruments)
    #: the sampled car the designs run on (:meth:`with_sample`): ``(dotted name, value)`` pairs set on the
    #: simulated vehicle and dampers only; the designs keep the nominal car (but those that ``redesign``)
    sample: tuple[tuple[str, float], ...] = ()

    @classmethod
    def from_document(cls, document: dict, path: str | Path, overrides: dict | None = None) -> Study:
        """The study of ``document`` (the design file at ``path``) with dotted ``overrides``."""
        path = Path(path)
        fields, published, report = parse(document, path, overrides)
        study = cls(**fields, document=document, overrides=dict(overrides or {}))
        # checked against the designs, scenarios and signals just read: every command refuses a bad table
        return replace(study, published=read_published(published, study), report=read_report_options(report, study))

    # -- the vehicles and dampers ---------------------------------------------------
    def damper_keys(self, vehicle: Vehicle) -> dict[str, str]:
        """Site -> the key of ``[dampers]`` that names its file (``corners``: every corner)."""
        keys = {site: site for site in self.dampers if site != ALL_CORNERS}
        if ALL_CORNERS in self.dampers:
            keys = {**{corner: ALL_CORNERS for corner in vehicle.corner_names}, **keys}
        return keys

    def dampers_on(self, vehicle: Vehicle) -> dict[str, Damper]:
        """Site -> damper model on ``vehicle``, with the study's damper overrides."""
        return {site: self.damper_models[key] for site, key in self.damper_keys(vehicle).items()}

    def vehicle(self, model: Path | None = None, scale: tuple[tuple[str, float], ...] = ()) -> Vehicle:
        """The vehicle of ``model`` (default: the study's) with the study's overrides."""
        return vehicle_from(model or self.model, self.model_overrides, scale)

    def simulated_vehicle(self, model: Path | None = None, scale: tuple[tuple[str, float], ...] = ()) -> Vehicle:
        """The vehicle the runs simulate: :meth:`vehicle` with the sampled car's values (:meth:`with_sample`)."""
        own = tuple((name[len("model."):], value) for name, value in self.sample if name.startswith("model."))
        return vehicle_from(model or self.model, self.model_overrides + own, scale)

    def simulated_dampers(self, vehicle: Vehicle) -> dict[str, Damper]:
        """Site -> the damper the runs simulate on ``vehicle``: :meth:`dampers_on` with the sampled car's values."""
        own: dict[str, list] = {}
        for name, value in self.sample:
            if name.startswith("dampers."):
                _, key, parameter = name.split(".", 2)
                own.setdefault(key, []).append((parameter, value))
        if not own:
            return self.dampers_on(vehicle)
        models = {key: damper_from(self.dampers[key], self.damper_overrides.get(key, ()) + tuple(pairs))
                  for key, pairs in own.items()}
        return {site: models.get(key, self.damper_models[key]) for site, key in self.damper_keys(vehicle).items()}

    def designs_on(self, scenario: str) -> tuple[str, ...]:
        """The designs that run on ``scenario``: every design but those whose ``scenarios`` key
        leaves it out (a clairvoyant bound solved on the rigid scenarios only, say)."""
        return tuple(name for name, design in self.designs.items()
                     if design.scenarios is None or scenario in design.scenarios)

    def bounds(self) -> tuple[str, ...]:
        """The designs that are bounds (their runner's :attr:`is_bound`), in the file's order."""
        return tuple(name for name, design in self.designs.items() if design.runner.is_bound)

    # -- running --------------------------------------------------------------------
    def closed_loop(self, design: str, model: Path | None = None, cache: LoopStore | None = None,
                    start: str = "equilibrium", options: RunOptions | None = None) -> ClosedLoop:
        """The closed loop of ``design`` on ``model`` (default: the study's) starting at ``start``
        (:class:`~mrcontrol.closedloop.ClosedLoop`), built once per cache."""
        return running.closed_loop(self, design, model or self.model, cache, start, options or RunOptions())

    def inputs(self, scenario: Scenario, loop: ClosedLoop, roads: dict | None = None) -> tuple:
        """``(time, disturbances, parameters)`` of ``scenario`` on ``loop`` (:func:`mrcontrol.study.running.inputs`)."""
        return running.inputs(self, scenario, loop, roads)

    def run(self, scenario: Scenario, design: str, cache: LoopStore | None = None, roads: dict | None = None,
            options: RunOptions | None = None) -> Response:
        """``design`` over ``scenario``, as its runner makes it; ``roads`` keeps realised roads by sample time."""
        return self.designs[design].runner.run(self, scenario, design, options or RunOptions(), cache, roads)

    def evaluate(self, scenarios: list[str] | None = None, cache: LoopStore | None = None,
                 responses: dict | None = None, options: RunOptions | None = None) -> Evaluation:
        """Score every design on each scenario (:class:`~mrcontrol.results.Evaluation`;
        its ``to_json()`` is the output of ``mrcontrol simulate --json``).

        A scenario's result also has ``warnings`` where a run had to do something it says
        (a rerun with a finer sub-step, :meth:`ClosedLoop.simulate`). ``cache`` keeps the
        built closed loops between calls; ``responses``, if given, is filled with
        ``(scenario, design) -> Response``; ``options``: how to run (its ``duration`` replaces every
        scenario's, its ``progress(done, total)`` is called after each run). The road is realised
        once per scenario and sample rate, for every design.
        """
        options = options or RunOptions()
        return scoring.evaluate(self.with_overrides(duration=options.duration), scenarios, options, cache, responses)

    # -- variants -------------------------------------------------------------------
    def with_values(self, overrides: dict[str, Any]) -> Study:
        """The study with more dotted ``overrides`` (as :func:`load_study` takes them), read from
        the study's document (no file is read again), its other variants made again on top."""
        study = Study.from_document(self.document, self.file, {**self.overrides, **overrides})
        for edit in self.edits:
            study = _EDITS[edit[0]](study, *edit[1:])
        return replace(study, edits=self.edits)

    def _edited(self, *edit) -> Study:
        return replace(_EDITS[edit[0]](self, *edit[1:]), edits=self.edits + (edit,))

    def with_overrides(self, duration: float | None = None, seed: int | None = None,
                       road_file: str | None = None) -> Study:
        """The study with every scenario's duration, seed or road (a CSV file) replaced."""
        if duration is None and seed is None and road_file is None:
            return self
        if duration is not None and not duration > 0:
            raise UserError(f"must be positive, got {duration} s", parameter="duration")
        return self._edited("scenarios", duration, seed, road_file)

    def only(self, designs) -> Study:
        """The study with ``designs`` alone, with the baseline (every ratio is to it) and what their
        runs require (a bound's warm start); the file's order."""
        return self._edited("only", tuple(designs))

    def with_design(self, design: Design) -> Study:
        """The study with one more design (or one replaced): a design no file names."""
        return self._edited("design", design)

    def with_sample(self, values: dict[str, float]) -> Study:
        """The study on a sampled car: ``values`` (a key of ``[uncertainty]`` -> its value, SI) set on the
        simulated vehicle and dampers, the designs kept as designed on the nominal car (a design with
        ``redesign = true`` is designed on the sampled car). Each value is checked by making the car."""
        study = self._edited("sample", self.uncertainty.pairs(values))
        try:
            vehicle = study.simulated_vehicle()
            study.simulated_dampers(vehicle)
            for scenario in study.scenarios.values():
                study.simulated_vehicle(scenario.model, scenario.perturb)
        except UserError as error:
            shown = ", ".join(f"{key} = {value:.6g}" for key, value in values.items())
            raise UserError(f"{self.file}: the sampled car {shown}: {error}") from None
        return study

    def with_instruments(self, path: str | Path) -> Study:
        """The study with the ``[sensors]`` and ``[actuator]`` of the TOML file ``path`` in place of its
        own (a set of sensors tried on a design file without editing it; :mod:`mrcontrol.study.sensors`)."""
        from .load import instruments_of

        return self._edited("instruments", instruments_of(self, Path(path)))

    def without_instruments(self) -> Study:
        """The study with ideal sensors and drivers: its ``[sensors]`` and ``[actuator]`` left out."""
        return self._edited("ideal")

    def with_seed_offset(self, offset: int, scenarios=None) -> Study:
        """The study with the road seed of ``scenarios`` (default all) moved by ``offset``."""
        return self._edited("offset", int(offset), None if scenarios is None else tuple(scenarios))

    def digest(self) -> str:
        """A digest of what the study's loops are built from (overrides change it; scenarios do not).

        The same whenever it is taken: a controller's ``build`` leaves it as constructed
        (mrcontrol.controllers.base), so building or running the study does not change the pickle.
        """
        try:
            parts: tuple = (self.model, self.dampers, self.designs, self.model_overrides, self.damper_overrides,
                            self.compile)
            if self.instruments or self.uncertainty:   # they make the loops (a file without them: as before)
                parts += (self.instruments, self.uncertainty.damper_parameters())
            return hashlib.sha256(pickle.dumps(parts)).hexdigest()
        except (pickle.PicklingError, TypeError, AttributeError):
            return str(id(self.designs))

    def fingerprint(self) -> str:
        """A digest of everything the study's runs read: the study as loaded (its designs, scenarios, dampers,
        overrides and variants) and the bytes of the vehicle files and road CSV files it names (read when
        the runs are made). Two studies of one fingerprint run alike (what a run's journal is checked
        against, :mod:`mrcontrol.journal`); the same in every process."""
        files = {self.model, *(s.model for s in self.scenarios.values()),
                 *(d.design_model for d in self.designs.values() if d.design_model is not None),
                 *(s.road.path for s in self.scenarios.values() if isinstance(s.road, CsvRoad))}
        digest = hashlib.sha256(pickle.dumps(self, protocol=4))
        for path in sorted(str(path) for path in files):
            digest.update(path.encode() + b"\0")
            try:
                digest.update(Path(path).read_bytes())
            except OSError:
                digest.update(b"unreadable")
        return digest.hexdigest()


def _scenarios_replaced(study: Study, duration, seed, road_file) -> Study:
    changes: dict[str, Any] = {}
    if duration is not None:
        changes["duration"] = float(duration)
    if seed is not None:
        changes["seed"] = int(seed)
    if road_file is not None:
        changes["road"] = CsvRoad(Path(road_file))
    return replace(study, scenarios={name: replace(s, **changes) for name, s in study.scenarios.items()})


def _only(study: Study, designs: tuple[str, ...]) -> Study:
    kept = set(designs) | {study.baseline}
    for name in list(kept):
        kept |= set(study.designs[name].requires)
    return replace(study, designs={name: d for name, d in study.designs.items() if name in kept})


def _with_design(study: Study, design: Design) -> Study:
    return replace(study, designs={**study.designs, design.name: design})


def _offset(study: Study, offset: int, scenarios: tuple[str, ...] | None) -> Study:
    moved = {name: replace(s, seed=s.seed + offset) if scenarios is None or name in scenarios else s
             for name, s in study.scenarios.items()}
    return replace(study, scenarios=moved)


def _sampled(study: Study, pairs: tuple) -> Study:
    return replace(study, sample=tuple(pairs))


def _ideal(study: Study) -> Study:
    return replace(study, instruments=Instruments())


def _instruments(study: Study, instruments: Instruments) -> Study:
    return replace(study, instruments=instruments)


#: each kind of variant (:attr:`Study.edits`) -> how it is made
_EDITS: dict[str, Callable[..., Study]] = {"scenarios": _scenarios_replaced, "only": _only, "design": _with_design,
                                           "offset": _offset, "sample": _sampled, "ideal": _ideal,
                                           "instruments": _instruments}


def load_study(path: str | Path, overrides: dict | None = None) -> Study:
    """Read and validate a design file (:mod:`mrcontrol.study.schema`).

    Parameters
    ----------
    path : path-like
        The design file, or the name of a built-in one (``"stutz2011"``: :mod:`mrcontrol.library`).
    overrides : dict, optional
        Dotted key -> value, applied before validation; ``model.<key>`` applies to every
        vehicle file of the study, ``dampers.<site>.<key>`` to the damper file of that site.

    Examples
    --------
    >>> study = load_study("designs/benchmark_quarter_skyhook.toml", {"designs.skyhook.sample_rate": 500.0})
    >>> study.designs["skyhook"].sample_time, study.with_values({}).designs["skyhook"].sample_time
    (0.002, 0.002)
    """
    from .. import library

    path = library.resolved(path, library.designs)   # a built-in design's name, or a path
    return Study.from_document(params.read_toml(path), path, overrides)


def pick_designs(study: Study, names: list[str] | None) -> Study:
    """The study with the designs ``names`` alone (checked against its designs), the baseline and what
    they require (:meth:`Study.only`); the study itself when ``None``. A bound runs only where it is
    named (then with its warm start's design): the designs named get no achieved fraction otherwise.

    >>> study = load_study("designs/benchmark_quarter_skyhook.toml")
    >>> list(pick_designs(study, ["skyhook"]).designs)
    ['passive', 'skyhook']
    """
    if not names:
        return study
    for name in names:
        if name not in study.designs:
            raise UserError(f"{study.file}: no design '{name}'; designs: {', '.join(study.designs)}")
    return study.only(names)


def pick_scenarios(study: Study, names: list[str] | None) -> list[str]:
    """``names`` checked against the study's scenarios (all of them when ``None``)."""
    for name in names or []:
        if name not in study.scenarios:
            raise UserError(f"{study.file}: no scenario '{name}'; scenarios: {', '.join(study.scenarios)}")
    return list(names or study.scenarios)
