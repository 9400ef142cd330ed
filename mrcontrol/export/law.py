"""The law a design exports: its closed loop's sampled controller as one CasADi function, named inputs and outputs.

:func:`exported_law` builds the design's closed loop on its first scenario's vehicle as the evaluator
does (``study.closed_loop``, on CasADi's virtual machine) and takes its :class:`~mrcontrol.controllers.ControlLaw`.
The exported function is that law called on symbols, with the evaluator's saturation of each command to
its damper's range (:func:`mrcontrol.closedloop.step` clips the same way) and the desired forces beside the
commands:

``step(state, in) -> (next_state, out)``, ``in`` the law's measurements in order, then the time ``t`` where
the law reads it; ``out`` the command of each actuator, then the desired force of each site that has one.

Where the law has a :attr:`~mrcontrol.controllers.ControlLaw.codegen` (the MPC with its unrolled solver), the
exported function calls that instead: the same operations in the same order (the same outputs to the bit), its
repeated parts each a call of one CasADi function, never inlined (the QP's iterations after the first two, the
band's envelope at each node of the horizon, the inverse damper model's intervals), so that CasADi writes each
once and calls it in turn rather than writing every repetition out.

A design that is not a causal law (a bound or a preview law: its runner's ``is_law`` false), a design that
drives no actuator and a law that calls Python (a CasADi callback: the MPC's ``solver = "osqp"``) are refused
in one line.

Examples
--------
>>> from mrcontrol.study import load_study
>>> law = exported_law(load_study("designs/controllers_quarter.toml"), "skyhook")
>>> law.identifier, law.n_in, law.n_out, law.sample_time
('skyhook', 4, 2, 0.001)
>>> [(port.name, port.unit) for port in law.outputs]
[('command', 'A'), ('desired_force', 'N')]
"""

from __future__ import annotations

import hashlib
import keyword
import re
from dataclasses import dataclass, field, replace

import casadi as ca
import numpy as np

from ..closedloop import ClosedLoop
from ..controllers import ControlLaw
from ..errors import UserError
from ..study import RunOptions, Scenario, Study
from ..study.sil import design_digest

__all__ = ["C_KEYWORDS", "ExportedLaw", "Port", "c_identifier", "design_digest", "exported_law", "first_scenario",
           "signal_unit"]

#: words a C99 identifier may not be (and the names the export defines beside those prefixed ``NAME_``)
C_KEYWORDS = frozenset("""auto break case char const continue default do double else enum extern float for goto if
inline int long register restrict return short signed sizeof static struct switch typedef union unsigned void
volatile while _Bool _Complex _Imaginary main""".split())

#: a damper state's unit, by its name (mrcontrol.dampers: Bouc-Wen's z, the modified Bouc-Wen's y and h are
#: lengths; a command lag's psi is in the command's unit, written "{command}")
_DAMPER_STATE_UNITS = {"z": "m", "y": "m", "h": "m", "psi": "{command}"}


def c_identifier(name: str) -> str:
    """``name`` as a C identifier: lower case, every run of other characters one ``_``.

    >>> c_identifier("MR-LQG"), c_identifier("skyhook"), c_identifier("2nd order"), c_identifier("int")
    ('mr_lqg', 'skyhook', 'd_2nd_order', 'int_')
    """
    identifier = re.sub(r"[^a-z0-9]+", "_", name.lower()).strip("_") or "design"
    if identifier[0].isdigit():
        identifier = "d_" + identifier
    if identifier in C_KEYWORDS or keyword.iskeyword(identifier):
        identifier += "_"
    return identifier


@dataclass(frozen=True)
class Port:
    """One input or output of the exported law: its name (a signal of the loop, or ``t``), unit and what it is."""

    name: str
    unit: str
    description: str


@dataclass(frozen=True, eq=False)
class ExportedLaw:
    """A design's law as it exports (module docstring).

    Attributes
    ----------
    design : str
        The design's name in its file; ``identifier`` is it made a C identifier (:func:`c_identifier`).
    study : Study
        The study it came from.
    scenario : Scenario
        The first scenario the design runs on: the vehicle the law was built for, the run of the vectors.
    loop : ClosedLoop
        The design's closed loop on that scenario's vehicle (on CasADi's virtual machine).
    function : casadi.Function
        ``step(state, in) -> (next_state, out)`` (SX, perhaps calling functions; or MX with no callback).
    inputs, outputs : tuple of Port
    uses_time : bool
        Whether the law reads ``t`` (then the last input).
    initial_state : ndarray
        The controller's state at t = 0.
    initial_outputs : ndarray
        What the outputs hold before the first sample: each command at its low end (the evaluator's held
        command at the start), desired forces 0.
    limits : ndarray
        ``(low, high)`` of each command (the evaluator's saturation; infinite for an ideal actuator).
    """

    design: str
    identifier: str
    study: Study
    scenario: Scenario
    loop: ClosedLoop
    function: ca.Function
    inputs: tuple[Port, ...]
    outputs: tuple[Port, ...]
    uses_time: bool
    initial_state: np.ndarray
    initial_outputs: np.ndarray
    limits: np.ndarray = field(repr=False)

    @property
    def law(self) -> ControlLaw:
        """The closed loop's :class:`~mrcontrol.controllers.ControlLaw`."""
        return self.loop.law

    @property
    def sample_time(self) -> float:
        return self.law.sample_time

    @property
    def n_in(self) -> int:
        return len(self.inputs)

    @property
    def n_out(self) -> int:
        return len(self.outputs)

    @property
    def n_state(self) -> int:
        return len(self.initial_state)

    @property
    def n_commands(self) -> int:
        """The outputs that are commands (the first ones; the desired forces follow)."""
        return len(self.law.actuators)

    def digest(self) -> str:
        """SHA-256 of what the design is built from (:func:`design_digest`)."""
        return design_digest(self.study, self.design)

    def law_digest(self) -> str:
        """SHA-256 of what the exported function computes (CasADi's serialisation), its sample time and
        initial state: two exports of the same law have the same one."""
        text = self.function.serialize() + repr((self.sample_time, self.initial_state.tolist()))
        return hashlib.sha256(text.encode()).hexdigest()


def first_scenario(study: Study, design: str) -> Scenario:
    """The first scenario of the file that ``design`` runs on."""
    for name, scenario in study.scenarios.items():
        if design in study.designs_on(name):
            return scenario
    raise UserError(f"{study.file}: design '{design}' runs on no scenario; scenarios: {', '.join(study.scenarios)}")


def signal_unit(loop: ClosedLoop, name: str, units: dict[str, str]) -> str:
    """The SI unit of signal ``name`` of ``loop``: the vehicle's (with each damper's command unit), else a
    damper state's (``<site>_damper_<state>``), else ``""``."""
    if name in units:
        return units[name]
    for site, damper in loop.actuator_models.items():
        if damper is None:
            continue
        for state in damper.state_names:
            if name == loop.vehicle.signal(site, f"damper_{state}"):
                return _DAMPER_STATE_UNITS.get(state, "").replace("{command}", damper.command_unit)
    return ""


def _depends_on_time(function: ca.Function) -> bool:
    """Whether ``function(state, measurements, t)`` reads ``t``."""
    symbols = function.mx_in() if function.is_a("MXFunction") else function.sx_in()
    outputs = function.call(symbols)
    return any(ca.depends_on(output, symbols[2]) for output in outputs if output.numel())


#: CasADi's classes of function whose code it cannot generate whole: a Python callback, a compiled library
_NOT_GENERATED = ("CallbackInternal", "GenericExternal", "External")


def _has_callback(function: ca.Function) -> bool:
    """Whether a CasADi function calls, anywhere below it, a function CasADi cannot write as C (a Python
    callback, a loaded library)."""
    if function.class_name() in _NOT_GENERATED:
        return True
    return any(inner.class_name() in _NOT_GENERATED for inner in function.find_functions())


def _law_outputs(law: ControlLaw, state, measured, time) -> tuple:
    """``(next_state, command, desired_force)`` of ``law`` called on symbols (``desired_force`` None
    without desired forces): of its :attr:`~mrcontrol.controllers.ControlLaw.codegen` where it has one
    (the same operations, its repeated parts calls of one function each, which CasADi writes once)."""
    if law.codegen is None:
        next_state, command = law.function(state, measured, time)
        return next_state, command, None if law.desired is None else law.desired(state, measured, time)
    next_state, command, desired = law.codegen(state, measured, time)
    return next_state, command, None if law.desired is None else desired


def _refuse(study: Study, design: str) -> None:
    """One line for a design that cannot export: unknown, or not a causal law."""
    if design not in study.designs:
        raise UserError(f"{study.file}: no design '{design}'; designs: {', '.join(study.designs)}", parameter="design")
    if not study.designs[design].runner.is_law:
        causal = [name for name, d in study.designs.items() if d.runner.is_law]
        what = "a bound" if study.designs[design].runner.is_bound else "a preview law"
        raise UserError(f"{study.file}: design '{design}' is {what}, not a causal law (it is solved knowing the "
                        f"road ahead): it cannot run on an ECU; causal designs: {', '.join(causal)}",
                        parameter="design")


def exported_law(study: Study, design: str, store: dict | None = None) -> ExportedLaw:
    """The law of ``design`` of ``study`` as it exports (module docstring); ``store`` keeps the closed
    loop built (:meth:`mrcontrol.study.Study.closed_loop`), for the run of the vectors.

    Raises
    ------
    UserError
        For an unknown design, a bound, a design without actuators or a law that calls Python.
    """
    _refuse(study, design)
    if study.designs[design].sil is not None:   # its CasADi law, not the C it runs in the loop (its sil key)
        study = study.with_design(replace(study.designs[design], sil=None))
    scenario = first_scenario(study, design)
    loop = study.closed_loop(design, scenario.model, store, scenario.start, RunOptions(compile=False))
    law = loop.law
    where = f"{study.file}: design '{design}'"
    if not law.actuators:
        raise UserError(f"{where} drives no actuator (actuation = '{study.designs[design].actuation}'): it has no "
                        f"command to export", parameter="design")
    kind = ca.MX if (law.codegen or law.function).is_a("MXFunction") else ca.SX
    if any(_has_callback(f) for f in (law.function, law.desired, law.codegen) if f is not None):
        raise UserError(f"{where}: its law calls Python at every sample (a CasADi callback, as an MPC with "
                        f"solver = 'osqp'): CasADi cannot generate its C code; only laws of CasADi operations "
                        f"export (the MPC's unrolled solver = 'admm')", parameter="design")
    uses_time = _depends_on_time(law.function) or (law.desired is not None and _depends_on_time(law.desired))
    n_meas, n_state = len(law.measurements), len(law.initial_state)
    state = kind.sym("state", n_state)
    given = kind.sym("in", n_meas + (1 if uses_time else 0))
    measured = given[:n_meas] if n_meas else kind(0, 1)
    time = given[n_meas] if uses_time else kind(0.0)
    next_state, command, desired = _law_outputs(law, state, measured, time)
    low, high = loop.command_limits()
    # the evaluator's saturation (mrcontrol.closedloop.step), an infinite limit left out (it changes nothing)
    clipped = []
    for i in range(len(low)):
        value = command[i]
        if np.isfinite(low[i]):
            value = ca.fmax(value, float(low[i]))
        if np.isfinite(high[i]):
            value = ca.fmin(value, float(high[i]))
        clipped.append(value)
    outputs = clipped + ([desired] if desired is not None else [])
    function = ca.Function(f"{c_identifier(design)}_law", [state, given],
                           [ca.densify(next_state), ca.densify(ca.vertcat(*outputs))], ["state", "in"],
                           ["next_state", "out"], {"cse": True} if kind is ca.SX else {})
    vehicle = loop.vehicle
    command_units = {site: damper.command_unit for site, damper in loop.actuator_models.items() if damper is not None}
    units = vehicle.signal_units(command_units)
    inputs = tuple(Port(name, signal_unit(loop, name, units), "the loop's signal of that name, measured at the sample")
                   for name in law.measurements)
    if uses_time:
        inputs += (Port("t", "s", "the sample's time from the start of the run"),)
    commands = tuple(Port(vehicle.signal(site, "command"), units.get(vehicle.signal(site, "command"), "N"),
                          f"command of the {'MR damper' if loop.actuator_models[site] is not None else 'actuator'}"
                          f" at {site}, saturated to [{low[i]:g}, {high[i]:g}]")
                     for i, site in enumerate(law.actuators))
    desired = tuple(Port(vehicle.signal(site, "desired_force"), "N", f"the force (tension) the law asked at {site}")
                    for site in law.desired_sites)
    initial_outputs = np.concatenate([np.where(np.isfinite(low), low, 0.0), np.zeros(len(desired))])
    return ExportedLaw(design, c_identifier(design), study, scenario, loop, function, inputs, commands + desired,
                       uses_time, np.asarray(law.initial_state, float).copy(), initial_outputs,
                       np.vstack([low, high]))
