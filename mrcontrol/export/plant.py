"""The plant a design's controller drives, exported: the vehicle with its dampers as CasADi functions and C.

:func:`exported_plant` takes the closed loop of an exported law (:class:`~mrcontrol.export.law.ExportedLaw`,
built as the study builds it) and writes its continuous-time equations
(:meth:`mrcontrol.closedloop.ClosedLoop.equations`: the vehicle, linear about its static equilibrium, and
every damper's force and internal states, a Bouc-Wen hysteresis or a command lag) as two CasADi functions:

- ``substep(state, command, disturbance_now, disturbance_next, start, width, h, parameters) -> next_state``:
  one RK4 sub-step of length ``h``, the command held and the disturbance linear from ``disturbance_now`` to
  ``disturbance_next`` over the step, the sub-step starting at the fraction ``start`` of it and covering
  ``width`` of it. With ``h = T / n``, ``width = 1 / n`` and ``start = k / n`` it is the evaluator's sub-step
  (:func:`mrcontrol.closedloop.step.rk4_substep`) operation for operation, which bakes ``h`` and ``width``
  in; here they are inputs, so that a step of any length is ``n`` sub-steps of it;
- ``outputs(state, command, disturbance, parameters) -> out``: the loop's recorded signals
  (:func:`mrcontrol.closedloop.equations.recorded_signal_names`) that the plant gives: the scored and comfort
  signals of the design file, the derivative the model gives of each scored signal (its ``d_rms``), the law's
  measurements, and each site's damper force and damper states; not the plant's own inputs (the road, a
  command), which a master has already.

The plant's inputs are the loop's disturbances (each wheel's road displacement and velocity, the external
forces) and each site's command (A or V for an MR damper, N for an ideal actuator). Its parameters (the
vehicle's matrices, :meth:`~mrcontrol.closedloop.ClosedLoop.parameters`, of the scenario's vehicle) are a
constant table of the C. :func:`plant_sources` writes ``NAME_plant.h``, ``NAME_plant.c`` (the sub-step and
``NAME_plant_advance``) and ``NAME_plant_outputs.c``, CasADi's code cut down as the law's is
(:func:`~mrcontrol.export.csource.generated_code`), in double precision: the plant is the evaluator's, not
an ECU's. The FMU around them is :func:`mrcontrol.export.fmu.write_plant_fmu`.

Examples
--------
>>> from mrcontrol.study import load_study
>>> from mrcontrol.export.law import exported_law
>>> plant = exported_plant(exported_law(load_study("designs/controllers_quarter.toml"), "skyhook"), substeps=5)
>>> plant.identifier, [port.name for port in plant.inputs]
('skyhook_plant', ['road', 'road_velocity', 'command'])
>>> plant.state_names[-2:], "body_acceleration" in [port.name for port in plant.outputs]
(('damper_y', 'damper_h'), True)
"""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from ..closedloop import ClosedLoop
from ..errors import UserError
from .csource import GeneratedCode, c_number, generated_code
from .law import ExportedLaw, Port, signal_unit

__all__ = ["ExportedPlant", "exported_plant", "plant_outputs", "plant_sources", "substep_count"]


@dataclass(frozen=True, eq=False)
class ExportedPlant:
    """The vehicle with its dampers of an exported law's loop (module docstring).

    Attributes
    ----------
    design : str
        The design whose loop it is; ``identifier`` is its law's identifier followed by ``_plant``.
    loop : ClosedLoop
        The design's closed loop (its vehicle, dampers or actuators, sample time, start).
    sample_time : float
        s: the design's sample time ``T``, the step the plant's sub-steps are counted in.
    substeps : int
        RK4 sub-steps per ``T`` by default (the evaluator's on the run the plant was exported from).
    inputs : tuple of Port
        The disturbances, in the loop's order, then each site's command.
    outputs : tuple of Port
        The signals given (:func:`plant_outputs`), in the loop's order of signals.
    state_names : tuple of str
        The plant's state: the vehicle's (about its static equilibrium), then each damper's internal states.
    initial_state : ndarray
        The state at the start: at rest in the equilibrium, each damper at its initial state.
    parameters : ndarray
        The loop's parameters (the vehicle's matrices), the constant table of the C.
    substep, output_function : casadi.Function
        The two functions of the module docstring.
    command_start : ndarray
        Each command before the first sample: its low end (the evaluator's held command at t = 0), 0 for an
        ideal actuator.
    feedthrough : tuple of tuple of int
        For each output, the inputs (indices into :attr:`inputs`) it depends on at once (its damper force
        moves with the command, an acceleration with the force and the road).
    notes : tuple of str
        What differs from the evaluator's run (another integrator).
    """

    design: str
    identifier: str
    loop: ClosedLoop
    sample_time: float
    substeps: int
    inputs: tuple[Port, ...]
    outputs: tuple[Port, ...]
    state_names: tuple[str, ...]
    initial_state: np.ndarray
    parameters: np.ndarray = field(repr=False)
    substep: ca.Function = field(repr=False)
    output_function: ca.Function = field(repr=False)
    command_start: np.ndarray = field(repr=False)
    feedthrough: tuple[tuple[int, ...], ...] = field(repr=False)
    notes: tuple[str, ...] = ()

    @property
    def n_disturbances(self) -> int:
        return len(self.loop.disturbances)

    @property
    def n_commands(self) -> int:
        return len(self.inputs) - self.n_disturbances

    @property
    def n_state(self) -> int:
        return len(self.initial_state)

    def describe(self) -> dict:
        """What the plant is, for ``mrcontrol export --json`` (its key ``plant``)."""
        return {"identifier": self.identifier, "sample_time": self.sample_time, "substeps": self.substeps,
                "integrator": "rk4", "inputs": [{"name": p.name, "unit": p.unit} for p in self.inputs],
                "outputs": [{"name": p.name, "unit": p.unit} for p in self.outputs],
                "state_size": self.n_state, "states": list(self.state_names),
                "initial_state": self.initial_state.tolist(), "digest": self.digest(), "notes": list(self.notes)}

    def digest(self) -> str:
        """SHA-256 of what the plant computes: its two functions (CasADi's serialisation), its parameters,
        initial state, sample time and sub-steps."""
        text = (self.substep.serialize() + self.output_function.serialize()
                + repr((self.parameters.tolist(), self.initial_state.tolist(), self.sample_time, self.substeps)))
        return hashlib.sha256(text.encode()).hexdigest()


def plant_outputs(loop: ClosedLoop, signals: Sequence[str], derivatives: dict[str, str]) -> tuple[str, ...]:
    """The recorded signals of ``loop`` a plant gives, in the loop's order: ``signals`` (the scored and
    comfort signals), the derivative of each (``derivatives``: signal -> its derivative, the model's pairs),
    the law's measurements and each site's damper force and damper states, less the plant's inputs."""
    recorded = loop.signal_names[: _signal_count(loop)]
    vehicle = loop.vehicle
    wanted = set(signals) | {derivatives[s] for s in signals if s in derivatives} | set(loop.law.measurements)
    for site, model in loop.actuator_models.items():
        wanted.add(vehicle.signal(site, "damper_force"))
        wanted.update(vehicle.signal(site, f"damper_{name}") for name in (model.state_names if model else ()))
    inputs = set(loop.disturbances) | {vehicle.signal(site, "command") for site in loop.sites}
    return tuple(name for name in recorded if name in wanted and name not in inputs)


def _signal_count(loop: ClosedLoop) -> int:
    """How many of the loop's signals its equations record (the law's desired forces and the rate bounds follow)."""
    return int(loop.equations()[1].size1_out(0))


def _substep_function(loop: ClosedLoop) -> ca.Function:
    """One RK4 sub-step with its length and width as inputs (module docstring), written as
    :func:`mrcontrol.closedloop.step.rk4_substep` writes it."""
    rates, _ = loop.equations()
    state, held = ca.SX.sym("state", rates.size1_in(0)), ca.SX.sym("command", rates.size1_in(1))
    disturbance_now = ca.SX.sym("disturbance_now", rates.size1_in(2))
    disturbance_next = ca.SX.sym("disturbance_next", rates.size1_in(2))
    start, width, h = ca.SX.sym("start"), ca.SX.sym("width"), ca.SX.sym("h")
    parameters = ca.SX.sym("parameters", rates.size1_in(3))

    def at(fraction):
        return disturbance_now + (disturbance_next - disturbance_now) * (start + fraction * width)

    k1 = rates(state, held, at(0.0), parameters)
    k2 = rates(state + h / 2 * k1, held, at(0.5), parameters)
    k3 = rates(state + h / 2 * k2, held, at(0.5), parameters)
    k4 = rates(state + h * k3, held, at(1.0), parameters)
    return ca.Function("plant_substep", [state, held, disturbance_now, disturbance_next, start, width, h, parameters],
                       [state + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)],
                       ["state", "command", "disturbance_now", "disturbance_next", "start", "width", "h", "parameters"],
                       ["next_state"], {"cse": True})


def _state_names(loop: ClosedLoop) -> tuple[str, ...]:
    labels = [str(label) for label in loop.plant.state_labels]
    for site, model in loop.actuator_models.items():
        if model is not None:
            labels += [loop.vehicle.signal(site, f"damper_{name}") for name in model.state_names]
    return tuple(labels)


def exported_plant(law: ExportedLaw, substeps: int | None = None, parameters: np.ndarray | None = None,
                   derivatives: dict[str, str] | None = None) -> ExportedPlant:
    """The plant of ``law``'s closed loop (module docstring).

    Parameters
    ----------
    law : ExportedLaw
        The exported law; its loop is the plant's.
    substeps : int, optional
        RK4 sub-steps per sample (default the loop's; the writer gives the evaluator's on the vectors' run).
    parameters : ndarray, optional
        The loop's parameters (default :meth:`~mrcontrol.closedloop.ClosedLoop.parameters`; a scenario's
        perturbed vehicle gives its own, :meth:`mrcontrol.study.Study.inputs`).
    derivatives : dict, optional
        Signal -> the model's derivative of it (:attr:`mrcontrol.response.Response.derivatives`), for the
        ``d_rms`` of the scored signals.

    Raises
    ------
    UserError
        Where the loop has sensors or a current driver (their models sit between the plant and the law).
    """
    loop = law.loop
    instruments = [kind for kind in ("sensors", "drivers") if getattr(loop, kind, None)]
    if instruments:
        raise UserError(f"{law.study.file}: design '{law.design}': its loop has {' and '.join(instruments)} between "
                        "the vehicle and the law; its plant is not exported yet", parameter="design")
    rates, signals = loop.equations()
    substeps = int(substeps or loop.substeps)
    values = np.ravel(np.asarray(loop.parameters() if parameters is None else parameters, float)).copy()
    scored = tuple(dict.fromkeys(law.study.signals + law.study.comfort))
    names = plant_outputs(loop, scored, dict(derivatives or {}))
    rows = [loop.signal_names.index(name) for name in names]
    state, command = ca.SX.sym("state", rates.size1_in(0)), ca.SX.sym("command", rates.size1_in(1))
    disturbance, symbols = ca.SX.sym("disturbance", rates.size1_in(2)), ca.SX.sym("parameters", rates.size1_in(3))
    selected = signals(state, command, disturbance, symbols)[rows]
    outputs = ca.Function("plant_outputs", [state, command, disturbance, symbols], [ca.densify(selected)],
                          ["state", "command", "disturbance", "parameters"], ["out"], {"cse": True})
    feedthrough = _feedthrough(selected, disturbance, command)
    vehicle = loop.vehicle
    command_units = {site: damper.command_unit for site, damper in loop.actuator_models.items() if damper is not None}
    units = vehicle.signal_units(command_units)
    low, high = loop.command_limits()
    inputs = tuple(Port(name, signal_unit(loop, name, units), "a disturbance of the loop: linear over a step where "
                        "its derivative is set, else held") for name in loop.disturbances)
    inputs += tuple(Port(vehicle.signal(site, "command"), units.get(vehicle.signal(site, "command"), "N"),
                         f"command of the {'MR damper' if model is not None else 'actuator'} at {site}, held over "
                         f"a step (the controller saturates it to [{low[i]:g}, {high[i]:g}])")
                    for i, (site, model) in enumerate(loop.actuator_models.items()))
    ports = tuple(Port(name, signal_unit(loop, name, units), "the loop's signal of that name at the current time")
                  for name in names)
    notes = () if loop.integrator == "rk4" else (
        f"the design integrates with '{loop.integrator}'; the plant with RK4 (the reference integrator), at the "
        f"{substeps} sub-steps of its reference run",)
    return ExportedPlant(law.design, f"{law.identifier}_plant", loop, loop.sample_time, substeps, inputs, ports,
                         _state_names(loop), np.asarray(loop.initial_state()[: rates.size1_in(0)], float).copy(),
                         values, _substep_function(loop), outputs, np.where(np.isfinite(low), low, 0.0),
                         feedthrough, notes)


def _feedthrough(outputs: ca.SX, disturbance: ca.SX, command: ca.SX) -> tuple[tuple[int, ...], ...]:
    """For each of ``outputs``, the indices of the inputs (disturbances, then commands) it depends on."""
    inputs = ca.vertcat(disturbance, command)
    pattern = ca.jacobian(outputs, inputs).sparsity()
    dense = np.array(ca.DM(pattern, 1)).reshape(outputs.numel(), inputs.numel()) != 0
    return tuple(tuple(int(j) for j in np.flatnonzero(row)) for row in dense)


def substep_count(step: float, sample_time: float, substeps: int) -> int:
    """The RK4 sub-steps of a step of ``step`` seconds: ``substeps`` per ``sample_time``, rounded to the
    nearest whole number where the step is a whole number of sub-steps (to 1e-9), else up (as
    ``NAME_plant_fmi2.c`` counts them).

    >>> substep_count(2e-4, 2e-4, 10), substep_count(1e-3, 2e-4, 10), substep_count(1.5e-5, 2e-4, 10)
    (10, 50, 1)
    """
    ratio = step / (sample_time / substeps)
    nearest = int(ratio + 0.5)
    if nearest >= 1 and abs(ratio - nearest) <= 1e-9 * ratio:
        return nearest
    return max(1, int(np.ceil(ratio)))


def _function_text(name: str, code: GeneratedCode, signature: str, arguments: list[str], results: list[str],
                   parameters: np.ndarray) -> list[str]:
    """A C function ``signature`` calling CasADi's ``code`` with ``arguments`` and ``results`` (C
    expressions), its work arrays on the stack, the parameters a ``static const`` table."""
    sz_arg, sz_res, sz_iw, sz_w = code.sizes
    table = ", ".join(c_number(value) for value in parameters) or "0.0"
    lines = [f"static const double {name}_parameters[{max(len(parameters), 1)}] = {{{table}}};", "",
             signature + " {", f"  const double *arg[{max(sz_arg, len(arguments))}];",
             f"  double *res[{max(sz_res, len(results))}];"]
    lines += [f"  int iw[{sz_iw}];"] if sz_iw else []
    lines += [f"  double w[{sz_w}];"] if sz_w else []
    lines += [f"  arg[{i}] = {value};" for i, value in enumerate(arguments)]
    lines += [f"  res[{i}] = {value};" for i, value in enumerate(results)]
    lines += [f"  (void){code.entry}(arg, res, {'iw' if sz_iw else '0'}, {'w' if sz_w else '0'}, 0);", "}", ""]
    return lines


def _preamble(plant: ExportedPlant, provenance: Sequence[str], what: str) -> list[str]:
    return [f"/* {plant.identifier}{what}: the plant of design '{plant.design}' (the vehicle with its dampers),",
            " * exported by mrcontrol: CasADi's code of the evaluator's equations, in double precision.",
            " *", *(" * " + line for line in provenance), " */",
            f'#include "{plant.identifier}.h"', "", "#include <math.h>", "",
            "#define casadi_real double", "#define casadi_int int", ""]


def plant_sources(plant: ExportedPlant, provenance: Sequence[str]) -> dict[str, str]:
    """``NAME_plant.h``, ``NAME_plant.c`` and ``NAME_plant_outputs.c`` by file name (module docstring):
    ``NAME_plant_init(x)``, ``NAME_plant_advance(x, command, disturbance_now, disturbance_next, step, n)`` (``n``
    RK4 sub-steps of ``step / n``) and ``NAME_plant_outputs(x, command, disturbance, out)``."""
    name, upper = plant.identifier, plant.identifier.upper()
    substep, outputs = generated_code(plant.substep, "double"), generated_code(plant.output_function, "double")
    initial = ", ".join(c_number(value) for value in plant.initial_state)
    advance = [f"static const double {name}_initial_state[{upper}_N_STATE] = {{{initial}}};", "",
               f"void {name}_init(double x[{upper}_N_STATE]) {{", "  int i;",
               f"  for (i = 0; i < {upper}_N_STATE; ++i) x[i] = {name}_initial_state[i];", "}", "",
               f"void {name}_advance(double x[{upper}_N_STATE], const double *command, const double *disturbance_now,",
               "                   const double *disturbance_next, double step, int substeps) {",
               f"  double next[{upper}_N_STATE];", "  int k, i;",
               "  for (k = 0; k < substeps; ++k) {",
               f"    {name}_substep(x, command, disturbance_now, disturbance_next, (double)k / (double)substeps,",
               "                   1.0 / (double)substeps, step / (double)substeps, next);",
               f"    for (i = 0; i < {upper}_N_STATE; ++i) x[i] = next[i];", "  }", "}", ""]
    step_signature = (f"static void {name}_substep(const double *x, const double *command, const double *now, "
                      "const double *following,\n                   double start, double width, double h, "
                      "double *next)")
    step_lines = _function_text(f"{name}_substep", substep, step_signature,
                                ["x", "command", "now", "following", "&start", "&width", "&h",
                                 f"{name}_substep_parameters"], ["next"], plant.parameters)
    out_signature = (f"void {name}_outputs(const double *x, const double *command, const double *disturbance, "
                     "double *out)")
    out_lines = _function_text(f"{name}_outputs", outputs, out_signature,
                               ["x", "command", "disturbance", f"{name}_outputs_parameters"], ["out"],
                               plant.parameters)
    casadi = f"/* ---- generated by CasADi {ca.__version__} ---- */"
    return {f"{name}.h": header_text(plant, provenance),
            f"{name}.c": "\n".join([*_preamble(plant, provenance, ".c"), casadi, substep.code.rstrip(),
                                    "/* ---- end of CasADi's code ---- */", "", *step_lines, *advance]),
            f"{name}_outputs.c": "\n".join([*_preamble(plant, provenance, "_outputs.c"), casadi,
                                            outputs.code.rstrip(), "/* ---- end of CasADi's code ---- */", "",
                                            *out_lines])}


def header_text(plant: ExportedPlant, provenance: Sequence[str]) -> str:
    """``NAME_plant.h``: the sizes, the sample time and sub-steps, the index of each input and output."""
    name, upper = plant.identifier, plant.identifier.upper()
    table = [f"  in  {i:2d}  {p.name} [{p.unit or '1'}]" for i, p in enumerate(plant.inputs)]
    table += [f"  out {i:2d}  {p.name} [{p.unit or '1'}]" for i, p in enumerate(plant.outputs)]
    table += [f"  x   {i:2d}  {state}" for i, state in enumerate(plant.state_names)]
    macros = [f"#define {upper}_IN_{_macro(p.name)} {i}" for i, p in enumerate(plant.inputs)]
    macros += [f"#define {upper}_OUT_{_macro(p.name)} {i}" for i, p in enumerate(plant.outputs)]
    return "\n".join([
        f"/* {name}.h: the plant of design '{plant.design}' (the vehicle with its dampers), exported by mrcontrol.",
        " *", *(" * " + line for line in provenance), " *",
        " * The inputs are the disturbances, then the commands; disturbance_now and disturbance_next are the",
        " * disturbances at the start and the end of a step (linear between), the command is held over it.", " *",
        *(line.rstrip() for line in table), " */",
        f"#ifndef {upper}_H", f"#define {upper}_H", "",
        f"#define {upper}_SAMPLE_TIME {c_number(plant.sample_time)}",
        f"#define {upper}_SUBSTEPS {plant.substeps}",
        f"#define {upper}_N_STATE {plant.n_state}",
        f"#define {upper}_N_DISTURBANCE {plant.n_disturbances}",
        f"#define {upper}_N_COMMAND {plant.n_commands}",
        f"#define {upper}_N_OUT {len(plant.outputs)}",
        *macros, "",
        "/* the state at the start: at rest in the static equilibrium, each damper at its initial state */",
        f"void {name}_init(double x[{upper}_N_STATE]);",
        "/* the state `step` seconds later: `substeps` RK4 sub-steps of step / substeps */",
        f"void {name}_advance(double x[{upper}_N_STATE], const double *command, const double *disturbance_now,",
        "                   const double *disturbance_next, double step, int substeps);",
        "/* the outputs at state x with the command and disturbance given */",
        f"void {name}_outputs(const double *x, const double *command, const double *disturbance, double *out);", "",
        f"#endif /* {upper}_H */", ""])


def _macro(name: str) -> str:
    return "".join(char if char.isalnum() else "_" for char in name.upper()).strip("_")
