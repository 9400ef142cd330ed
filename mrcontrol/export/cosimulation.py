"""The plant FMU and the controller FMU co-simulated by a master of FMPy's FMU2Slave, against the evaluator.

:func:`cosimulate` steps the two FMUs at the controller's sample time ``T`` as the evaluator steps its loop
(:mod:`mrcontrol.closedloop.step`), Gauss-Seidel, the controller first. At each sample ``t_k``:

1. the plant's disturbances are set to the road's samples at ``t_k``, each with its derivative to the next
   sample (``fmi2SetRealInputDerivatives``: the plant ramps it over the step, as the evaluator does);
2. the controller's inputs are read by name from the plant's outputs (the state at ``t_k`` with the
   command held since the previous sample), a road it measures from the road itself, plus the measurement
   noise where the scenario has some; the controller steps over ``[t_k, t_k + T)``;
3. its commands are set on the plant (by name), and the plant's outputs read: the signals at ``t_k`` after the
   update, what the evaluator records; the plant steps over ``[t_k, t_k + T)``.

:func:`replay_plant` runs the plant alone on given commands (the evaluator's), and :func:`cosimulation_agreement`
compares a co-simulation's indices (rms, max and d_rms of each scored signal, the comfort figures:
:func:`mrcontrol.study.scoring.design_figures`, the evaluator's scoring) with the evaluator's on the same run.
FMPy is needed (the test extra); the functions say so in one line where it is not installed.
"""

from __future__ import annotations

import contextlib
import os
import shutil
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ..errors import UserError
from ..fileio import read_numeric_csv
from ..response import Response
from ..study import RunOptions
from ..study.scoring import design_figures
from .law import ExportedLaw

__all__ = ["COMFORT_FIGURES", "COSIMULATION_TOLERANCE", "REPLAY_TOLERANCE", "Cosimulation", "EvaluatorRun",
           "cosimulate", "cosimulation_agreement", "evaluator_run", "plant_check", "plant_replay_difference",
           "read_road", "replay_plant", "write_road"]

#: the largest relative difference of an index of the co-simulation from the evaluator's (issue 22: 1 %)
COSIMULATION_TOLERANCE = 0.01
#: the largest difference of the plant's outputs, fed the evaluator's commands, from the evaluator's signals,
#: over each signal's peak (round-off: every design measured gives below 1e-13)
REPLAY_TOLERANCE = 1e-9
#: the comfort figures compared (:class:`mrcontrol.results.ComfortFigures`)
COMFORT_FIGURES = ("a_w", "vdv", "mtvv", "crest_factor")


@dataclass(frozen=True)
class Cosimulation:
    """What a co-simulation recorded at each sample but the last (the evaluator's grid).

    Attributes
    ----------
    time : ndarray
        s.
    signals : dict of str to ndarray
        Every output of the plant, read after the sample's command was set.
    commands : dict of str to ndarray
        Every output of the controller after its step (the commands, then the desired forces); the
        commands given where the plant was replayed.
    """

    time: np.ndarray
    signals: dict[str, np.ndarray]
    commands: dict[str, np.ndarray]


class _Slave:
    """One FMU instantiated for co-simulation, its variables by name."""

    def __init__(self, path: Path, name: str):
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave

        self.description = read_model_description(str(path))
        self.variables = {v.name: v for v in self.description.modelVariables}
        self.folder = extract(str(path))
        self.fmu = FMU2Slave(guid=self.description.guid, unzipDirectory=self.folder,
                             modelIdentifier=self.description.coSimulation.modelIdentifier, instanceName=name)

    def names(self, causality: str) -> list[str]:
        return [v.name for v in self.description.modelVariables if v.causality == causality]

    def references(self, names) -> list[int]:
        return [self.variables[name].valueReference for name in names]

    def start(self) -> None:
        self.fmu.instantiate()
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()

    def close(self) -> None:
        with contextlib.suppress(Exception):
            self.fmu.terminate()
            self.fmu.freeInstance()
        shutil.rmtree(self.folder, ignore_errors=True)


@contextlib.contextmanager
def _slaves(*paths: tuple[str | os.PathLike, str]) -> Iterator[list[_Slave]]:
    try:
        import fmpy  # noqa: F401
    except ImportError:
        raise UserError("co-simulating FMUs needs FMPy (pip install fmpy, or the test extra)") from None
    opened: list[_Slave] = []
    try:
        for path, name in paths:
            opened.append(_Slave(Path(path), name))
        for slave in opened:
            slave.start()
        yield opened
    finally:
        for slave in opened:
            slave.close()


def read_road(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """The road of ``path`` (:func:`write_road`): ``time`` and each disturbance by name (the units of the
    header dropped)."""
    names, table, _ = read_numeric_csv(path, "time [s],...")
    return {name.split(" [")[0]: table[:, i].copy() for i, name in enumerate(names)}


def write_road(path: Path, time: np.ndarray, disturbances: Mapping[str, np.ndarray], units: Mapping[str, str]) -> None:
    """``NAME_road.csv``: ``time [s]`` and each disturbance with its unit, one row per sample, each number in the
    shortest form that reads back to the same double."""
    names = list(disturbances)
    with open(path, "w", encoding="utf-8", newline="\n") as stream:
        stream.write(",".join(["time [s]"] + [f"{name} [{units.get(name) or '1'}]" for name in names]) + "\n")
        for row in np.column_stack([time] + [disturbances[name] for name in names]).tolist():
            stream.write(",".join(map(repr, row)) + "\n")


def _road_table(road, names: list[str]) -> tuple[np.ndarray, np.ndarray]:
    """The time grid and the disturbances ``names`` (rows) of ``road`` (a mapping, or a file of :func:`write_road`);
    a disturbance the road does not hold is 0."""
    road = read_road(road) if isinstance(road, (str, os.PathLike)) else dict(road)
    if "time" not in road:
        raise UserError("expected a column 'time' (s) and one per disturbance", parameter="road")
    time = np.asarray(road["time"], float)
    if len(time) < 2:
        raise UserError("a co-simulation needs at least two samples", parameter="road")
    unknown = sorted(set(road) - set(names) - {"time"})
    if unknown:
        raise UserError(f"the plant has no disturbance {unknown[0]!r}; disturbances: {', '.join(names)}",
                        parameter="road")
    return time, np.array([np.broadcast_to(np.asarray(road.get(name, 0.0), float), time.shape) for name in names])


def _set_road(plant: _Slave, references: list[int], table: np.ndarray, k: int, step: float) -> None:
    if references:
        plant.fmu.setReal(references, table[:, k].tolist())
        plant.fmu.setRealInputDerivatives(references, [1] * len(references),
                                          ((table[:, k + 1] - table[:, k]) / step).tolist())


def cosimulate(plant_fmu: str | os.PathLike, controller_fmu: str | os.PathLike, road,
               noise: np.ndarray | None = None) -> Cosimulation:
    """Co-simulate ``plant_fmu`` (``mrcontrol export --plant``) and ``controller_fmu`` (``--fmu``) over ``road``
    (module docstring).

    Parameters
    ----------
    plant_fmu, controller_fmu : path
        The two FMUs.
    road : mapping or path
        ``time`` (s, uniform at the controller's sample time, from 0) and the plant's disturbances by name
        (absent ones 0), or a CSV file of them (``NAME_road.csv`` of the export, :func:`write_road`).
    noise : ndarray, optional
        ``(n_measurements, samples)``: added to each controller input but the time (the scenario's noise).

    Returns
    -------
    Cosimulation
        At every sample of ``road`` but the last.
    """
    with _slaves((plant_fmu, "plant"), (controller_fmu, "controller")) as (plant, controller):
        disturbances = [name for name in plant.names("input") if plant.variables[name].variability == "continuous"]
        commands = [name for name in plant.names("input") if name not in disturbances]
        measured = controller.names("input")
        missing = [name for name in measured if name not in plant.variables] + \
            [name for name in commands if name not in controller.variables]
        if missing:
            raise UserError(f"the plant and the controller do not connect: no '{missing[0]}' on the other side "
                            "(export both from the same design)", parameter="controller_fmu")
        time, table = _road_table(road, disturbances)
        step = float(controller.fmu.getReal(controller.references(["sample_time"]))[0])
        if not np.allclose(np.diff(time), step, rtol=1e-6, atol=0):
            raise UserError(f"the samples must be the controller's sample time apart ({step:g} s)", parameter="road")
        outputs, given = plant.names("output"), controller.names("output")
        from_plant = [name for name in measured if name in outputs]
        from_road = [disturbances.index(name) for name in measured if name not in outputs]
        order = np.argsort([measured.index(name) for name in from_plant] + [measured.index(disturbances[i])
                                                                                for i in from_road])
        references = {"road": plant.references(disturbances), "measured": plant.references(from_plant),
                      "commands": plant.references(commands), "outputs": plant.references(outputs),
                      "in": controller.references(measured),
                      "given": controller.references(given), "drive": controller.references(commands)}
        samples = len(time) - 1
        recorded, driven = np.empty((len(outputs), samples)), np.empty((len(given), samples))
        for k in range(samples):
            _set_road(plant, references["road"], table, k, step)
            values = np.concatenate([plant.fmu.getReal(references["measured"]), table[from_road, k]])[order]
            if noise is not None and len(values):
                values = values + noise[: len(values), k]
            controller.fmu.setReal(references["in"], values.tolist())
            controller.fmu.doStep(float(time[k]), step)
            driven[:, k] = controller.fmu.getReal(references["given"])
            plant.fmu.setReal(references["commands"], controller.fmu.getReal(references["drive"]))
            recorded[:, k] = plant.fmu.getReal(references["outputs"])
            plant.fmu.doStep(float(time[k]), step)
    return Cosimulation(time[:-1].copy(), dict(zip(outputs, recorded)), dict(zip(given, driven)))


def replay_plant(plant_fmu: str | os.PathLike, road, commands: Mapping[str, np.ndarray]) -> Cosimulation:
    """Run ``plant_fmu`` alone over ``road`` (as :func:`cosimulate` takes it), each command held over its sample
    (``commands``: by name, one value per sample but the last); the outputs after each sample's command is set."""
    with _slaves((plant_fmu, "plant")) as (plant,):
        disturbances = [name for name in plant.names("input") if plant.variables[name].variability == "continuous"]
        names = [name for name in plant.names("input") if name not in disturbances]
        time, table = _road_table(road, disturbances)
        samples = len(time) - 1
        held = np.array([np.asarray(commands[name], float)[:samples] for name in names]).reshape(len(names), samples)
        road_references, command_references = plant.references(disturbances), plant.references(names)
        outputs = plant.names("output")
        output_references = plant.references(outputs)
        recorded = np.empty((len(outputs), samples))
        step = float(plant.fmu.getReal(plant.references(["sample_time"]))[0])
        if not np.allclose(np.diff(time), step, rtol=1e-6, atol=0):   # another grid than the plant's samples
            step = float(time[-1] - time[0]) / samples
        for k in range(samples):
            _set_road(plant, road_references, table, k, step)
            plant.fmu.setReal(command_references, held[:, k].tolist())
            recorded[:, k] = plant.fmu.getReal(output_references)
            plant.fmu.doStep(float(time[k]), step)
    return Cosimulation(time[:-1].copy(), dict(zip(outputs, recorded)), dict(zip(names, held)))


@dataclass(frozen=True)
class EvaluatorRun:
    """The evaluator's run of a design that a plant is exported from and checked against."""

    response: Response
    time: np.ndarray
    disturbances: dict[str, np.ndarray]
    noise: np.ndarray
    parameters: np.ndarray


def evaluator_run(law: ExportedLaw, duration: float, store: dict | None = None) -> EvaluatorRun:
    """The evaluator's run (``Study.run``, on CasADi's virtual machine) of ``law``'s design over the first
    ``duration`` seconds of its scenario, with its inputs: the road on its time grid, the measurement noise,
    the loop's parameters. The run is on RK4, the integrator the exported plant integrates by
    (:mod:`mrcontrol.export.plant`): a design on another integrator is run on RK4 for it, at its
    ``reference_substeps`` (:class:`~mrcontrol.study.schema.Design`), with no ``store`` (its loop is not the
    design's)."""
    study = law.study.with_overrides(duration=duration)
    design = study.designs[law.design]
    if design.integrator != "rk4":
        reference = replace(design, integrator="rk4", substeps=design.reference_substeps, reference_substeps=None)
        study, store = study.with_design(reference), None
    scenario = study.scenarios[law.scenario.name]
    options, roads = RunOptions(compile=False), dict[tuple, dict]()
    response = study.run(scenario, law.design, store, roads, options)
    loop = study.closed_loop(law.design, scenario.model, store, scenario.start, options)
    time, disturbances, parameters = study.inputs(scenario, loop, roads)
    time, table, noise = loop.input_table(time, disturbances, scenario.noise, scenario.seed)
    return EvaluatorRun(response, time, dict(zip(loop.disturbances, table)), noise[: len(loop.law.measurements)],
                        loop.parameters() if parameters is None else np.ravel(parameters))


def _relative(value: float, reference: float) -> float:
    gap = abs(value - reference)
    return 0.0 if gap == 0 else gap / max(abs(reference), abs(value))


def cosimulation_agreement(law: ExportedLaw, run: EvaluatorRun, cosimulation: Cosimulation) -> dict:
    """The indices of ``cosimulation`` against the evaluator's ``run`` of the same design, scored alike
    (:func:`~mrcontrol.study.scoring.design_figures`): each index of each scored signal and each comfort figure,
    the evaluator's, the co-simulation's and their relative difference; ``passed`` where every one is within
    :data:`COSIMULATION_TOLERANCE`."""
    study = law.study.with_overrides(duration=float(run.time[-1]))
    response = run.response
    pairs = {s: response.derivatives[s] for s in study.signals if s in response.derivatives}
    replayed = Response(cosimulation.time, cosimulation.signals, pairs)
    expected, comforts = design_figures(study, law.design, law.scenario.name, response)
    got, got_comforts = design_figures(study, law.design, law.scenario.name, replayed)
    figures: dict = {"signals": {}, "comfort": {}}
    worst = 0.0
    for signal, indices in expected.items():
        figures["signals"][signal] = {}
        for index, value in indices.items():
            relative = _relative(got[signal][index], value)
            worst = max(worst, relative)
            figures["signals"][signal][index] = {"evaluator": value, "cosimulation": got[signal][index],
                                                 "relative": relative}
    for signal, comfort in comforts.items():
        figures["comfort"][signal] = {}
        for index in COMFORT_FIGURES:
            value, mine = float(getattr(comfort, index)), float(getattr(got_comforts[signal], index))
            relative = _relative(mine, value)
            worst = max(worst, relative)
            figures["comfort"][signal][index] = {"evaluator": value, "cosimulation": mine, "relative": relative}
    figures.update(samples=len(cosimulation.time), largest_relative=worst, tolerance=COSIMULATION_TOLERANCE,
                   passed=bool(worst <= COSIMULATION_TOLERANCE))
    return figures


def plant_replay_difference(run: EvaluatorRun, replayed: Cosimulation) -> dict:
    """How far the plant's outputs, fed the evaluator's commands, are from the evaluator's signals: each
    output's largest difference over its peak (``by_signal``), the largest of them and where."""
    by_signal = {}
    for name, values in replayed.signals.items():
        reference = run.response[name]
        peak = float(np.max(np.abs(reference))) if reference.size else 0.0
        gap = float(np.max(np.abs(values - reference))) if reference.size else 0.0
        by_signal[name] = 0.0 if gap == 0 else (gap / peak if peak > 0 else float("inf"))
    worst = max(by_signal, key=lambda name: by_signal[name]) if by_signal else None
    largest = by_signal[worst] if worst else 0.0
    return {"largest": largest, "signal": worst, "by_signal": by_signal, "tolerance": REPLAY_TOLERANCE,
            "passed": bool(largest <= REPLAY_TOLERANCE)}


def plant_check(law: ExportedLaw, plant_fmu: Path, controller_fmu: Path, run: EvaluatorRun) -> dict:
    """FMPy's validation of the plant FMU, its replay on the evaluator's commands (:func:`replay_plant`,
    :func:`plant_replay_difference`) and its co-simulation with the controller FMU (:func:`cosimulate`,
    :func:`cosimulation_agreement`); ``{"skipped": why}`` where FMPy is not installed."""
    try:
        from fmpy.validation import validate_fmu
    except ImportError:
        return {"skipped": "FMPy is not installed (pip install fmpy, or the test extra): the plant FMU is not "
                           "validated or co-simulated"}
    problems = [str(problem) for problem in validate_fmu(str(plant_fmu))]
    road = {"time": run.time, **run.disturbances}
    commands = {port.name: run.response[port.name] for port in law.outputs[: law.n_commands]}
    replayed = plant_replay_difference(run, replay_plant(plant_fmu, road, commands))
    agreement = cosimulation_agreement(law, run, cosimulate(plant_fmu, controller_fmu, road, run.noise))
    return {"problems": problems, "replay": replayed, "cosimulation": agreement,
            "passed": bool(not problems and replayed["passed"] and agreement["passed"])}
