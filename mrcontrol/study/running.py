"""Running a study's designs: their closed loops, a scenario's inputs, and what is odd about a run.

:func:`build_loop` makes the :class:`~mrcontrol.closedloop.ClosedLoop` of a design on a vehicle
file (its dampers or actuators, its controller, sample time and sub-steps), :func:`closed_loop`
keeps it in a store; :func:`inputs` realises a scenario's road (once per sample time, for every
design), external forces and perturbed parameters; :func:`oddities` says what is suspicious about
a run (its road, a controller sampled too slowly), which the run reports and does not refuse.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

import numpy as np

from ..closedloop import ClosedLoop
from ..dampers import Damper
from ..errors import UserError
from ..execution import say_doing
from ..roads.checks import road_warnings
from ..roads.profile import RoadProfile
from ..vehicles import Vehicle
from ..vehicles.modes import SAMPLES_PER_MODE, sampling_bound
from .sil import sil_controller

if TYPE_CHECKING:  # pragma: no cover - types only
    from .options import RunOptions
    from .schema import Design, Scenario
    from .study import Study

__all__ = ["LoopStore", "build_loop", "closed_loop", "inputs", "oddities", "redesigned", "road_inputs"]


class LoopStore(Protocol):
    """Where closed loops are kept once built, by ``(design, model[, start], compiled)``: a ``dict``,
    or this process's store seen by a task (:class:`mrcontrol.execution.LoopCache`)."""

    def __contains__(self, key: object, /) -> bool: ...

    def __getitem__(self, key: tuple, /) -> ClosedLoop: ...

    def __setitem__(self, key: tuple, loop: ClosedLoop, /) -> None: ...


def road_inputs(vehicle: Vehicle, road, time, speed: float, seed: int) -> dict:
    """The road displacement and velocity under every wheel of ``vehicle``: one track, each
    wheel lagging the front axle by its distance behind it over ``speed``."""
    corners = vehicle.parameters.corners
    front = max(c.x for c in corners)
    profile = road.realise(time, speed=speed, wheel_delays=[(front - c.x) / speed for c in corners], seed=seed,
                           wheel_names=vehicle.corner_names)  # a road file's columns are matched by these names
    values = {}
    for i, corner in enumerate(corners):
        values[vehicle.signal(corner.name, "road")] = profile.displacement[i]
        values[vehicle.signal(corner.name, "road_velocity")] = profile.velocity[i]
    return values


def redesigned(study: Study, spec: Design) -> bool:
    """Whether ``spec``'s loop is designed on the study's sampled car (its ``redesign = true`` on a
    sampled car, :meth:`Study.with_sample`), not on the nominal one."""
    return bool(spec.redesign and study.sample)


def build_loop(study: Study, spec: Design, model, start: str = "equilibrium", compile: bool | None = None,
               ideal: bool = False) -> ClosedLoop:
    """The closed loop of design ``spec`` on vehicle file ``model`` starting at ``start``, every scored
    signal of the study checked among its signals.

    With ``[sensors]`` or ``[actuator]``, the loop has them (``ideal``: not, a bound's loop); with
    uncertain damper parameters (``[uncertainty]``), they are inputs of the loop
    (:attr:`ClosedLoop.damper_parameters`), so that one loop runs every sampled car; a design that
    :func:`redesigned` is built on the sampled car; a design with ``sil`` runs its export's C
    (:func:`mrcontrol.study.sil.sil_controller`, on CasADi's virtual machine)."""
    again = redesigned(study, spec)
    vehicle = study.simulated_vehicle(model) if again else study.vehicle(model)
    design_model = spec.design_model
    design_vehicle = None
    if design_model:
        design_vehicle = study.simulated_vehicle(design_model) if again else study.vehicle(design_model)
    dampers: dict[str, Damper] = {}
    actuators: tuple[str, ...] = ()
    if spec.actuation == "mr":
        dampers = study.simulated_dampers(vehicle) if again else study.dampers_on(vehicle)
    elif spec.actuation == "active":
        actuators = tuple(study.damper_keys(vehicle)) or vehicle.corner_names
    extra: dict = {}
    keys = study.damper_keys(vehicle)
    uncertain = study.uncertainty.damper_parameters()
    if uncertain and dampers and (not ideal or study.sample):   # a bound's loop: on a sampled car only
        extra["damper_parameters"] = {site: uncertain[key] for site, key in keys.items() if key in uncertain}
    if study.instruments and not ideal:
        extra["sensors"] = dict(study.instruments.sensors)
        extra["drivers"] = study.instruments.drivers_on(keys, spec.sample_time)
    controller = spec.controller
    if spec.sil is not None:   # its exported C in place of its law: a library the loop calls, on the VM
        controller, compile = sil_controller(study, spec, model), False
    loop = ClosedLoop(vehicle, dampers=dampers, actuators=actuators, controller=controller,
                      force_map=spec.force_map, sample_time=spec.sample_time, substeps=spec.substeps, compile=compile,
                      design_vehicle=design_vehicle, keep_passive=spec.keep_passive, start=start,
                      integrator=spec.integrator, **extra)
    missing = [s for s in study.signals + study.comfort if s not in loop.signal_names]
    if missing:
        raise UserError(f"{study.file}: key 'scoring.signals': no signal {missing[0]!r} in model "
                        f"{model}; signals: {', '.join(loop.signal_names)}")
    return loop


def closed_loop(study: Study, design: str, model, store: LoopStore | None, start: str,
                options: RunOptions) -> ClosedLoop:
    """:func:`build_loop` of ``design``, built once per ``store`` and compile choice."""
    compile = options.compiles(study.compile)
    key: tuple = (design, str(model)) + ((start,) if start != "equilibrium" else ()) + (("vm",) if not compile else ())
    if redesigned(study, study.designs[design]):   # a loop of its own on each sampled car
        key += (("sample", *study.sample),)
    if study.designs[design].sil is not None:   # its export's C: not the loop of its CasADi law
        key += (("sil", str(study.designs[design].sil)),)
    if store is not None and key in store:
        return store[key]
    say_doing(f"building the closed loop of {design}")   # seconds for a large law: the progress bar says it
    try:
        loop = build_loop(study, study.designs[design], model, start, compile)
    finally:
        say_doing("")
    if store is not None:
        store[key] = loop
    return loop


def inputs(study: Study, scenario: Scenario, loop: ClosedLoop, roads: dict | None = None) -> tuple:
    """``(time, disturbances, parameters)`` of ``scenario`` on ``loop``; ``roads`` keeps realised
    roads by sample time."""
    time = loop.time_grid(scenario.duration)
    roads = {} if roads is None else roads
    key = (scenario.name, scenario.model, loop.sample_time, len(time))
    if key not in roads:
        roads[key] = road_inputs(loop.vehicle, scenario.road, time, scenario.speed, scenario.seed)
    disturbances = dict(roads[key])
    for mass, force in scenario.forces.items():
        name = f"{mass}_force"
        if name not in loop.disturbances:
            raise UserError(f"{study.file}: scenario '{scenario.name}': no external force on '{mass}' "
                            f"(set external_force = true on that mass in the model)")
        disturbances[name] = force.force(time)
    parameters = None
    if study.sample:   # the sampled car: its vehicle's matrices and its dampers' uncertain parameters
        vehicle = study.simulated_vehicle(scenario.model, scenario.perturb)
        parameters = loop.parameters(vehicle, study.simulated_dampers(vehicle) if loop.damper_parameters else None)
    elif scenario.perturb:
        parameters = loop.parameters(study.vehicle(scenario.model, scenario.perturb))
    return time, disturbances, parameters


def oddities(study: Study, scenario: Scenario, design: str, loop: ClosedLoop, time, disturbances: dict) -> list[str]:
    """What is suspicious about a run (said, not refused): its road (``road: ...``,
    :func:`~mrcontrol.roads.checks.road_warnings`) and a law that measures something sampled below
    :func:`~mrcontrol.vehicles.modes.sampling_bound` of the vehicle it is designed on."""
    corners = loop.vehicle.parameters.corners
    names = [loop.vehicle.signal(c.name, "road") for c in corners]
    front = max(c.x for c in corners)
    profile = RoadProfile(time, np.array([disturbances[n] for n in names]),
                          np.array([disturbances[n + "_velocity"] for n in names]), tuple(names))
    road_signals = set(names) | {n + "_velocity" for n in names}
    driven = any(np.any(values != 0) for name, values in disturbances.items() if name not in road_signals)
    notes = road_warnings(scenario.road, profile, scenario.speed, [(front - c.x) / scenario.speed for c in corners],
                          driven=driven)
    spec = study.designs[design]
    if loop.law.measurements:   # a law that measures nothing has nothing to sample
        bound = sampling_bound(study.vehicle(spec.design_model or scenario.model))
        if 1 / spec.sample_time < bound:
            notes.append(f"the controller samples at {1 / spec.sample_time:g} Hz, below {bound:.4g} Hz: "
                         f"{SAMPLES_PER_MODE} x the highest natural frequency ({bound / SAMPLES_PER_MODE:.4g} Hz) "
                         f"of the vehicle it acts on (docs/closedloop.md)")
    return notes
