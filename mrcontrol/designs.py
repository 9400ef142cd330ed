"""Design files: one study = a model, its dampers, designs, scenarios, signals and baseline.

A design file (``designs/*.toml``) reads::

    model = "../models/sosthene2018_quarter.toml"   # relative to the design file
    sample_rate = 1000.0                            # Hz, every design's default
    # substeps = 20                                 # RK4 sub-steps per sample (default: from the
    #                                               # fastest element, ClosedLoop; a design may set its own)
    # compile = false                               # run on CasADi's virtual machine (default: compiled
    #                                               # where a C compiler is found, mrcontrol.compiled)

    [dampers]                                       # site (corner or mount) -> damper file
    wheel = "../models/dampers/shen2005.toml"       # or: corners = "..." for every corner of
                                                    # each scenario's vehicle

    [designs.passive]                               # the vehicle's own passive dampers
    controller = "passive"
    actuation = "passive"

    [designs.skyhook]
    controller = "skyhook_on_off"                   # a name of mrcontrol.controllers.REGISTRY
    actuation = "mr"                                # MR dampers replace the passive ones at [dampers]
    # actuation = "active": ideal force actuators beside the passive dampers
    # keep_passive = false: (active only) the actuators replace the passive dampers
    # force_map = "clipped" | "inverse" | "inverse_lag" | "active"; sample_rate; the controller's own keys
    # scenarios = ["iso_c"]: the scenarios this design runs on (default: every one; not the baseline)

    [scenarios.iso_c]
    road = { kind = "iso8608", class = "C" }        # see mrcontrol.roads.road_from_section
    speed = 20.0                                    # m/s
    duration = 10.0                                 # s
    seed = 1
    noise = 0.0                                     # std of white measurement noise, signal units
    # model = "..."                                 # this scenario's own vehicle (rigid/flexible)
    # forces = { engine = { kind = "unbalance", ... } }   # external forces on point masses
    # perturb = { "body.mass" = 1.1 }               # the simulated vehicle's values times these
    #                                               # (the designs keep the nominal model)
    # start = "zero"                                # at rest with the dampers' preload unbalanced
    #                                               # (default "equilibrium", ClosedLoop)

    [scoring]
    signals = ["body_displacement", "suspension_deflection"]
    baseline = "passive"
    comfort = ["body_acceleration"]                 # optional: ISO 2631-1 a_w, VDV, MTVV, band
    weighting = "Wk"                                # of those accelerations (Wk or Wd)

    [published]                                     # optional: the paper's figures (mrcontrol.published)
    [report]                                        # optional: report options (mrcontrol.published)

A design may also name ``design_model``, the vehicle file it is designed on (seed
001 designs on the rigid body and drives the flexible one). :func:`load_study`
takes dotted overrides (``designs.skyhook.c_sky``, ``scenarios.iso_c.speed``,
``model.corners.front.suspension_stiffness`` for every vehicle file of the study, or
``dampers.corners.command_max`` for a key of the damper file named at ``dampers.corners``),
which is how sweeps vary any parameter.

Every run of a scenario uses the same road realisation for every design, so the
ratios to the baseline compare designs, not roads.
"""

from __future__ import annotations

import copy
import functools
import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from . import params
from .closedloop import STARTS, ClosedLoop, Response
from .controllers import FORCE_MAPS, REGISTRY, Controller
from .dampers import Damper, load_damper
from .errors import UserError
from .indices import comfort, high_command_fraction, index_ratios, peak, settling_time, signal_indices
from .params import ParameterError, Section
from .published import Published, ReportOptions, read_published, read_report_options
from .results import ComfortFigures, DamperFigures, DesignResult, Evaluation, Indices, ScenarioResult, SignalResult
from .roads import CsvRoad, EnginePulse, EngineUnbalance, Road, engine_force_from_section, road_from_section
from .vehicles import Vehicle, read_parameters

ACTUATIONS = ("passive", "mr", "active")
#: the [dampers] key that puts one damper at every corner
ALL_CORNERS = "corners"


class LoopStore(Protocol):
    """Where :class:`Study` keeps the closed loops it built, by ``(design, model[, start])``:
    a ``dict``, or this process's store seen by a task (:class:`mrcontrol.execution.LoopCache`)."""

    def __contains__(self, key: object, /) -> bool: ...

    def __getitem__(self, key: tuple[str, ...], /) -> ClosedLoop: ...

    def __setitem__(self, key: tuple[str, ...], loop: ClosedLoop, /) -> None: ...


@dataclass(frozen=True)
class Design:
    """One controller with its actuation."""

    name: str
    controller: Controller
    actuation: str
    force_map: str
    sample_time: float
    design_model: Path | None = None
    #: "active" only: False when the ideal actuators replace the passive dampers
    keep_passive: bool = True
    #: RK4 sub-steps per sample (None: ClosedLoop's default from the fastest element); the
    #: design's own ``substeps`` key, else the file's
    substeps: int | None = None
    #: the scenarios the design runs on (its ``scenarios`` key; None: every scenario of the file)
    scenarios: tuple[str, ...] | None = None


@dataclass(frozen=True)
class Scenario:
    """One road (and external forces) over which every design runs."""

    name: str
    road: Road
    speed: float
    duration: float
    seed: int
    noise: float
    model: Path
    #: mass -> the external force on it
    forces: dict[str, EngineUnbalance | EnginePulse] = field(default_factory=dict)
    perturb: tuple[tuple[str, float], ...] = ()
    #: "equilibrium" (at rest in the static equilibrium with the dampers' preload) or "zero"
    start: str = "equilibrium"


@dataclass(frozen=True)
class Study:
    """A design file, validated."""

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
    #: site of ``[dampers]`` -> its damper model, read once (with its overrides) by load_study
    damper_models: dict[str, Damper] = field(default_factory=dict)
    #: the optional ``[published]`` and ``[report]`` tables, read and checked by load_study
    #: (:func:`mrcontrol.published.read_published`, :func:`~mrcontrol.published.read_report_options`)
    published: Published = field(default_factory=Published)
    report: ReportOptions = field(default_factory=ReportOptions)
    #: compile the closed loops (None: :func:`mrcontrol.compiled.default_compile`)
    compile: bool | None = None

    def _damper_keys(self, vehicle: Vehicle) -> dict[str, str]:
        """Site -> the key of ``[dampers]`` that names its file (``corners``: every corner)."""
        keys = {site: site for site in self.dampers if site != ALL_CORNERS}
        if ALL_CORNERS in self.dampers:
            keys = {**{corner: ALL_CORNERS for corner in vehicle.corner_names}, **keys}
        return keys

    def dampers_on(self, vehicle: Vehicle) -> dict[str, Damper]:
        """Site -> damper model on ``vehicle``, with the study's damper overrides."""
        return {site: self.damper_models[key] for site, key in self._damper_keys(vehicle).items()}

    def vehicle(self, model: Path | None = None, scale: tuple[tuple[str, float], ...] = ()) -> Vehicle:
        """The vehicle of ``model`` (default: the study's) with the study's overrides."""
        return vehicle_from(model or self.model, self.model_overrides, scale)

    # -- running ----------------------------------------------------------------
    def closed_loop(self, design: str, model: Path | None = None, cache: LoopStore | None = None,
                    start: str = "equilibrium") -> ClosedLoop:
        """The closed loop of ``design`` on ``model`` (default: the study's) starting at ``start``
        (:class:`~mrcontrol.closedloop.ClosedLoop`), built once per cache."""
        key = (design, str(model or self.model)) + ((start,) if start != "equilibrium" else ())
        if cache is not None and key in cache:
            return cache[key]
        spec = self.designs[design]
        vehicle = self.vehicle(model)
        design_vehicle = self.vehicle(spec.design_model) if spec.design_model else None
        dampers: dict[str, Damper] = {}
        actuators: tuple[str, ...] = ()
        if spec.actuation == "mr":
            dampers = self.dampers_on(vehicle)
        elif spec.actuation == "active":
            actuators = tuple(self._damper_keys(vehicle)) or vehicle.corner_names
        loop = ClosedLoop(vehicle, dampers=dampers, actuators=actuators, controller=spec.controller,
                          force_map=spec.force_map, sample_time=spec.sample_time,
                          substeps=spec.substeps, compile=self.compile, design_vehicle=design_vehicle,
                          keep_passive=spec.keep_passive, start=start)
        missing = [s for s in self.signals + self.comfort if s not in loop.signal_names]
        if missing:
            raise UserError(f"{self.file}: key 'scoring.signals': no signal {missing[0]!r} in model "
                            f"{model or self.model}; signals: {', '.join(loop.signal_names)}")
        if cache is not None:
            cache[key] = loop
        return loop

    def run(self, scenario: Scenario, design: str, cache: LoopStore | None = None,
            roads: dict | None = None) -> Response:
        """Simulate ``design`` over ``scenario``; ``roads`` keeps realised roads by sample time."""
        if self.designs[design].controller.name == "clairvoyant":
            from .bound import run_bound  # solved on this scenario's road, then replayed

            return run_bound(self, scenario, design, cache, roads)
        loop = self.closed_loop(design, scenario.model, cache, scenario.start)
        try:
            time, disturbances, parameters = self.inputs(scenario, loop, roads)
            # the disturbances (road displacement and velocity at each wheel) are recorded signals too
            response = loop.simulate(time, disturbances, noise=scenario.noise, seed=scenario.seed,
                                     parameters=parameters)
        except UserError as error:
            raise UserError(f"{self.file}: design '{design}', scenario '{scenario.name}': {error}") from None
        notes = self._sanity(scenario, design, loop, time, disturbances)
        return replace(response, notes=response.notes + tuple(notes)) if notes else response

    def _sanity(self, scenario: Scenario, design: str, loop: ClosedLoop, time, disturbances: dict) -> list[str]:
        """What is suspicious about a run (said, not refused): its road (``road: ...``,
        :func:`~mrcontrol.roads.checks.road_warnings`) and a controller sampled below
        :func:`~mrcontrol.vehicles.modes.sampling_bound` of the vehicle it is designed on."""
        from .roads.checks import road_warnings
        from .roads.profile import RoadProfile
        from .vehicles.modes import SAMPLES_PER_MODE, sampling_bound

        corners = loop.vehicle.parameters.corners
        names = [loop.vehicle.signal(c.name, "road") for c in corners]
        front = max(c.x for c in corners)
        profile = RoadProfile(time, np.array([disturbances[n] for n in names]),
                              np.array([disturbances[n + "_velocity"] for n in names]), tuple(names))
        road_signals = set(names) | {n + "_velocity" for n in names}
        driven = any(np.any(values != 0) for name, values in disturbances.items() if name not in road_signals)
        notes = road_warnings(scenario.road, profile, scenario.speed, [(front - c.x) / scenario.speed for c in corners],
                              driven=driven)
        spec = self.designs[design]
        if spec.controller.name != "passive":
            bound = sampling_bound(self.vehicle(spec.design_model or scenario.model))
            if 1 / spec.sample_time < bound:
                notes.append(f"the controller samples at {1 / spec.sample_time:g} Hz, below {bound:.4g} Hz: "
                             f"{SAMPLES_PER_MODE} x the highest natural frequency ({bound / SAMPLES_PER_MODE:.4g} Hz) "
                             f"of the vehicle it acts on (docs/closedloop.md)")
        return notes

    def inputs(self, scenario: Scenario, loop: ClosedLoop, roads: dict | None = None) -> tuple:
        """``(time, disturbances, parameters)`` of ``scenario`` on ``loop`` (what :meth:`run` simulates);
        ``roads`` keeps realised roads by sample time."""
        time = loop.time_grid(scenario.duration)
        roads = {} if roads is None else roads
        key = (scenario.name, scenario.model, loop.sample_time, len(time))
        if key not in roads:
            roads[key] = road_inputs(loop.vehicle, scenario.road, time, scenario.speed, scenario.seed)
        disturbances = dict(roads[key])
        for mass, force in scenario.forces.items():
            name = f"{mass}_force"
            if name not in loop.disturbances:
                raise UserError(f"{self.file}: scenario '{scenario.name}': no external force on '{mass}' "
                                f"(set external_force = true on that mass in the model)")
            disturbances[name] = force.force(time)
        parameters = None
        if scenario.perturb:
            parameters = loop.parameters(self.vehicle(scenario.model, scenario.perturb))
        return time, disturbances, parameters

    def designs_on(self, scenario: str) -> tuple[str, ...]:
        """The designs that run on ``scenario``: every design but those whose ``scenarios`` key
        leaves it out (a clairvoyant bound solved on the rigid scenarios only, say)."""
        return tuple(name for name, design in self.designs.items()
                     if design.scenarios is None or scenario in design.scenarios)

    def evaluate(self, scenarios: list[str] | None = None, cache: LoopStore | None = None,
                 responses: dict | None = None,
                 progress: Callable[[int, int], None] | None = None) -> Evaluation:
        """Score every design on each scenario (:class:`~mrcontrol.results.Evaluation`;
        its ``to_json()`` is the output of ``mrcontrol simulate --json``).

        A scenario's result also has ``warnings`` where a run had to do something it says
        (a rerun with a finer sub-step, :meth:`ClosedLoop.simulate`). ``cache`` keeps the
        built closed loops between calls; ``responses``, if given, is filled with
        ``(scenario, design) -> Response``; ``progress(done, total)`` is called after each
        run. The road is realised once per scenario and sample rate, for every design.
        """
        loops: LoopStore = {} if cache is None else cache
        results = []
        chosen = scenarios or list(self.scenarios)
        total, done = sum(len(self.designs_on(name)) for name in chosen), 0
        for name in chosen:
            scenario = self.scenarios[name]
            scored: dict[str, dict[str, dict[str, float]]] = {}
            comforts: dict[str, dict[str, ComfortFigures]] = {}
            warnings: list[str] = []
            roads: dict = {}
            runs: dict[str, Response] = {}
            present = self.designs_on(name)
            # the baseline first: a baseline that does not move is said before the other designs run
            for design in sorted(present, key=lambda design: design != self.baseline):
                response = runs[design] = self.run(scenario, design, loops, roads)
                done += 1
                if progress is not None:
                    progress(done, total)
                for note in response.notes:  # a road's warning once per scenario, the rest per design
                    text = f"scenario '{name}': {note}" if note.startswith("road: ") else \
                        f"design '{design}', scenario '{name}': {note}"
                    if text not in warnings:
                        warnings.append(text)
                if responses is not None:
                    responses[(name, design)] = response
                dt = response.time[1] - response.time[0]
                signals = {s: response[s] for s in self.signals}
                derivatives = {s: response.derivative(s) for s in self.signals if response.derivative(s) is not None}
                where = f"{self.file}: design '{design}', scenario '{name}'"
                try:
                    with np.errstate(over="ignore"):  # an overflow is said below, by signal and index
                        scored[design] = signal_indices(signals, dt, derivatives)
                except ValueError as error:  # a non-finite sample
                    raise UserError(f"{where}: {error} (the run diverged)") from None
                for signal, values in scored[design].items():
                    bad = [index for index, value in values.items() if not math.isfinite(value)]
                    if bad:
                        raise UserError(f"{where}: {bad[0]} of '{signal}' is {values[bad[0]]} (the run overflowed or "
                                        f"diverged); expected physical parameters and inputs in SI units")
                try:
                    comforts[design] = {s: ComfortFigures.from_json(comfort(response[s], dt, self.weighting))
                                        for s in self.comfort}
                except UserError as error:
                    raise UserError(f"{where}: {error}") from None
                if design == self.baseline:
                    self._check_baseline(scenario, scored[design], warnings)
            baseline = scored[self.baseline]
            runs = {design: runs[design] for design in present}   # the file's order
            entries = []
            # where the study has a clairvoyant bound: each design's objective and the fraction of
            # the achievable improvement it reaches (mrcontrol.bound.achieved_fractions)
            from .bound import achieved_fractions

            fractions = achieved_fractions(self, runs)
            for design in present:
                indices = scored[design]
                ratios = index_ratios(indices, baseline)
                settling, dampers = self._response_figures(design, scenario, runs[design])
                results_of = {s: SignalResult(s, Indices.from_json(indices[s]), Indices.from_json(ratios[s]),
                                              settling[s]) for s in indices}
                entries.append(DesignResult(design, results_of, comforts[design], dampers, fractions.get(design)))
            results.append(ScenarioResult(name, tuple(entries), tuple(warnings)))
        return Evaluation(str(self.file), self.baseline, tuple(results))

    def _check_baseline(self, scenario: Scenario, baseline: dict, warnings: list[str]) -> None:
        """A baseline that leaves a scored signal at zero leaves no ratio to it: say why."""
        still = [s for s in self.signals if any(baseline[s][index] == 0 for index in baseline[s])]
        if still:
            raise UserError(f"{self.file}: scenario '{scenario.name}': the baseline '{self.baseline}' leaves "
                            f"'{still[0]}' at zero over the run ({scenario.duration:g} s), so no ratio to it "
                            f"exists; " + next((w.split(": ", 1)[1] for w in warnings if ": road: " in w),
                                               "does the run end before the road reaches the car?"))

    def _response_figures(self, design: str, scenario: Scenario,
                          response: Response) -> tuple[dict[str, float], dict[str, DamperFigures]]:
        """A run's settling times (:func:`~mrcontrol.indices.settling_time`) of the scored
        signals, and each MR damper's peak force and fraction of the time at its highest command."""
        dt = response.time[1] - response.time[0]
        settling = {s: settling_time(response[s], dt) for s in self.signals}
        vehicle = self.vehicle(scenario.model)
        models = self.dampers_on(vehicle) if self.designs[design].actuation == "mr" else {}
        dampers = {site: DamperFigures(peak(response[vehicle.signal(site, "damper_force")]),
                                       high_command_fraction(response[vehicle.signal(site, "command")],
                                                             model.command_range[1]))
                   for site, model in models.items()}
        return settling, dampers

    # -- overrides from the command line ----------------------------------------
    def with_overrides(self, duration: float | None = None, seed: int | None = None,
                       road_file: str | None = None, compile: bool | None = None) -> Study:
        """The study with every scenario's duration, seed or road replaced, or its loops
        compiled (``compile=True``) or not (``False``; ``None`` keeps the file's choice)."""
        if duration is not None and not duration > 0:
            raise UserError(f"must be positive, got {duration} s", parameter="duration")
        scenarios = {}
        for name, scenario in self.scenarios.items():
            changes: dict[str, Any] = {}
            if duration is not None:
                changes["duration"] = float(duration)
            if seed is not None:
                changes["seed"] = int(seed)
            if road_file is not None:
                changes["road"] = CsvRoad(Path(road_file))
            scenarios[name] = replace(scenario, **changes)
        return replace(self, scenarios=scenarios, compile=self.compile if compile is None else compile)


def road_inputs(vehicle: Vehicle, road, time, speed: float, seed: int) -> dict:
    """The road displacement and velocity under every wheel of ``vehicle``: one track, each
    wheel lagging the front axle by its distance behind it over ``speed``."""
    corners = vehicle.parameters.corners
    front = max(c.x for c in corners)
    profile = road.realise(time, speed=speed, wheel_delays=[(front - c.x) / speed for c in corners], seed=seed,
                           wheel_names=vehicle.corner_names)  # a road file's columns are matched by these names
    inputs = {}
    for i, corner in enumerate(corners):
        inputs[vehicle.signal(corner.name, "road")] = profile.displacement[i]
        inputs[vehicle.signal(corner.name, "road_velocity")] = profile.velocity[i]
    return inputs


@functools.lru_cache(maxsize=64)
def _model_data(path: str) -> dict:
    return params.read_toml(path)


@functools.lru_cache(maxsize=256)
def vehicle_from(path: Path, overrides: tuple = (), scale: tuple = ()) -> Vehicle:
    """The vehicle of file ``path`` with values set by ``overrides`` and multiplied by ``scale``.

    Both are tuples of ``(dotted key, value)``, e.g. ``(("body.mass", 1.1),)``.
    """
    data = copy.deepcopy(_model_data(str(path)))
    for dotted, value in overrides:
        params.set_key(data, dotted, value, path)
    for dotted, value in scale:
        params.set_key(data, dotted, value, path, multiply=True)
    return Vehicle(read_parameters(Section(data, path)))


def _path(section: Section, key: str, folder: Path) -> Path:
    path = folder / section.string(key)
    if not path.is_file():
        raise section.error(key, "the path of an existing file (relative to the design file)", str(path))
    return path


def load_study(path: str | Path, overrides: dict | None = None) -> Study:
    """Read and validate a design file (see the module docstring).

    Parameters
    ----------
    path : path-like
        The design file.
    overrides : dict, optional
        Dotted key -> value, applied before validation; ``model.<key>`` applies to every
        vehicle file of the study, ``dampers.<site>.<key>`` to the damper file of that site.
    """
    path = Path(path)
    data = copy.deepcopy(params.read_toml(path))
    model_pairs: list[tuple[str, object]] = []
    damper_pairs: dict[str, list[tuple[str, object]]] = {}
    for dotted, value in (overrides or {}).items():
        # a {value, unit} table is kept as sorted pairs: vehicles are cached by their overrides
        frozen = tuple(sorted(value.items())) if isinstance(value, dict) else value
        if dotted.startswith("model."):
            model_pairs.append((dotted[len("model."):], frozen))
        elif dotted.startswith("dampers.") and dotted.count(".") >= 2:
            _, site, key = dotted.split(".", 2)
            damper_pairs.setdefault(site, []).append((key, frozen))
        else:
            params.set_key(data, dotted, value, path)
    model_overrides = tuple(model_pairs)
    top = Section(data, path)
    folder = path.parent
    meta = top.meta()
    model = _path(top, "model", folder)
    vehicle_from(model, model_overrides)
    sample_rate = top.positive("sample_rate", "Hz", 1000.0)
    substeps = top.integer("substeps") if "substeps" in top else None
    compile_loops = top.boolean("compile") if "compile" in top else None
    dampers_table = top.section("dampers", None)
    dampers = {}
    if dampers_table is not None:
        for site in dampers_table.keys():
            dampers[site] = _path(dampers_table, site, folder)
        dampers_table.done()
    for site in damper_pairs:
        if site not in dampers:
            raise ParameterError(f"{path}: override 'dampers.{site}.{damper_pairs[site][0][0]}': no site "
                                 f"'{site}' in [dampers] ({', '.join(dampers) or 'none'})")
    damper_overrides = {site: tuple(pairs) for site, pairs in damper_pairs.items()}
    damper_models = {site: load_damper(damper_file, damper_overrides.get(site, ()))
                     for site, damper_file in dampers.items()}
    sites = vehicle_from(model, model_overrides).actuator_sites()
    for site in dampers:
        if site not in sites and site != ALL_CORNERS:
            raise ParameterError(f"{path}: key 'dampers.{site}': expected a corner or actuated mount of "
                                 f"{model} ({', '.join(sites)})")

    designs = {}
    for name, table in top.sections("designs").items():
        controller = table.string("controller", choices=tuple(REGISTRY))
        actuation = table.string("actuation", "mr" if dampers else "passive", choices=ACTUATIONS)
        if actuation == "mr" and not dampers:
            raise table.error("actuation", "'passive' or 'active': the file has no [dampers]", actuation)
        force_map = table.string("force_map", "active" if actuation == "active" else "clipped",
                                 choices=FORCE_MAPS)
        rate = table.positive("sample_rate", "Hz", sample_rate)
        design_model = _path(table, "design_model", folder) if "design_model" in table else None
        if design_model is not None:
            vehicle_from(design_model, model_overrides)
        keep_passive = table.boolean("keep_passive", True)
        if not keep_passive and actuation != "active":
            raise table.error("keep_passive", "true unless actuation = 'active' (MR dampers always replace "
                                              "the passive ones)", keep_passive)
        own_substeps = table.integer("substeps") if "substeps" in table else substeps
        runs_on = table.strings("scenarios") if "scenarios" in table else None
        designs[name] = Design(name, REGISTRY[controller].from_section(table), actuation, force_map,
                               1.0 / rate, design_model, keep_passive, own_substeps, runs_on)
        table.done()

    scenarios = {}
    for name, table in top.sections("scenarios").items():
        scenario_model = _path(table, "model", folder) if "model" in table else model
        vehicle_from(scenario_model, model_overrides)
        perturb: tuple[tuple[str, float], ...] = ()
        if "perturb" in table:
            perturb_table = table.section("perturb")
            perturb = tuple((key, perturb_table.positive(key, "")) for key in perturb_table.keys())
            perturb_table.done()
            vehicle_from(scenario_model, model_overrides, perturb)
        forces = {}
        if "forces" in table:
            forces_table = table.section("forces")
            forces = {mass: engine_force_from_section(forces_table.section(mass)) for mass in forces_table.keys()}
            forces_table.done()
        scenarios[name] = Scenario(
            name=name,
            road=road_from_section(table.section("road")),
            speed=table.positive("speed", "m/s"),
            duration=table.positive("duration", "s"),
            seed=table.integer("seed", 0, minimum=0),
            noise=table.nonnegative("noise", "", 0.0),
            model=scenario_model,
            forces=forces,
            perturb=perturb,
            start=table.string("start", "equilibrium", choices=STARTS),
        )
        table.done()

    for name, design in designs.items():
        unknown = [s for s in design.scenarios or () if s not in scenarios]
        if unknown or design.scenarios == ():
            raise ParameterError(f"{path}: key 'designs.{name}.scenarios': expected a list of scenarios of this file "
                                 f"({', '.join(scenarios)}), got {list(design.scenarios or ())!r}")
    scoring = top.section("scoring")
    signals = scoring.strings("signals")
    baseline = scoring.string("baseline", choices=tuple(designs))
    if designs[baseline].scenarios is not None:
        raise ParameterError(f"{path}: key 'designs.{baseline}.scenarios': the baseline runs on every scenario "
                             f"(every ratio is to it); remove the key")
    comfort_signals = scoring.strings("comfort", ())
    weighting = scoring.string("weighting", "Wk", choices=("Wk", "Wd"))
    scoring.done()
    published = top.section("published", None)
    report = top.section("report", None)
    top.done()
    if not signals:
        raise ParameterError(f"{path}: key 'scoring.signals': expected at least one signal")
    study = Study(path, meta, model, dampers, designs, scenarios, signals, baseline, comfort_signals, weighting,
                  model_overrides, damper_overrides, damper_models, compile=compile_loops)
    # checked against the designs, scenarios and signals just read: every command refuses a bad table
    return replace(study, published=read_published(published.data if published else {}, study),
                   report=read_report_options(report.data if report else {}, study))


def results_frame(results: Evaluation | dict):
    """An evaluation (:meth:`Study.evaluate`, or the JSON of ``simulate --json``) in long form, as a
    ``pandas.DataFrame`` (needs pandas): :meth:`mrcontrol.results.Evaluation.to_pandas`."""
    return (results if isinstance(results, Evaluation) else Evaluation.from_json(results)).to_pandas()


def pick_scenarios(study: Study, names: list[str] | None) -> list[str]:
    """``names`` checked against the study's scenarios (all of them when ``None``)."""
    for name in names or []:
        if name not in study.scenarios:
            raise UserError(f"{study.file}: no scenario '{name}'; scenarios: {', '.join(study.scenarios)}")
    return list(names or study.scenarios)


def format_table(results: Evaluation) -> str:
    """The scores as text: one table per scenario, ratios to the baseline beside the values."""
    lines = []
    for scenario in results.scenarios:
        lines.append(f"scenario {scenario.name} (ratios to {results.baseline})")
        header = f"{'design':<16} {'signal':<30} {'rms':>11} {'max':>11} {'d_rms':>11}   ratio rms / max / d_rms"
        lines.append(header)
        for design in scenario.designs:
            for signal in design.signals.values():
                values, ratio = signal.indices, signal.ratios
                lines.append(f"{design.name:<16} {signal.name:<30} {values.rms:>11.4g} {values.max:>11.4g} "
                             f"{values.d_rms:>11.4g}   {ratio.rms:.3f} / {ratio.max:.3f} / {ratio.d_rms:.3f}")
        for design in scenario.designs:
            if design.bound is not None:
                fraction = design.bound.achieved_fraction
                lines.append(f"{design.name:<16} objective of bound '{design.bound.bound}' "
                             f"{design.bound.objective:.4g}, "
                             f"achieved fraction {'-' if fraction is None else format(fraction, '.3f')}")
        lines.append("")
    return "\n".join(lines)
