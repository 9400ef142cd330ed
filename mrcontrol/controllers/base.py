"""The one form every controller ends up in, and the context a controller is built in.

Whatever its law, a controller becomes a :class:`ControlLaw`: a sampled CasADi
function ``(controller_state, measurements, t) -> (next_state, command)`` at its own
sample time, the names of the signals it measures and the actuators it drives. A
controller asks the :class:`BuildContext` for the signals it needs by name
(:meth:`BuildContext.measure`), so the closed loop knows what to feed it, and turns
a desired force into a damper command with :meth:`BuildContext.command_for_force`
(the clipped law, the inverse damper model, or an ideal actuator).

Controllers follow scikit-learn's rule: the constructor stores the parameters, each
under its own name, and nothing else; :meth:`Controller.build` does the work and
returns what it designed (the law, with the design it came from in
:attr:`ControlLaw.design`), leaving the controller as it was constructed. One
controller may serve many closed loops, and what identifies it (its pickle, its
``repr``) does not depend on whether it was built.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import casadi as ca
import control
import numpy as np

from ..errors import UserError

if TYPE_CHECKING:
    from ..dampers import Damper
    from ..params import Section
    from ..vehicles import Vehicle

__all__ = ["FORCE_MAPS", "INVERSE_MAPS", "BuildContext", "ControlLaw", "Controller"]

#: How a desired force becomes a command: on/off clipping (Jansen & Dyke 2000), the
#: inverse damper model ("inverse": the command whose steady field gives the force;
#: "inverse_lag": for a damper whose field follows its command through a first-order lag,
#: the command that brings the field there within one controller sample,
#: :meth:`mrcontrol.dampers.Damper.inverse_model` with the sample time; the same as "inverse"
#: for a damper without a lag), or an ideal force actuator (the "active" variants).
FORCE_MAPS = ("clipped", "inverse", "inverse_lag", "active")
#: the force maps that ask the inverse damper model
INVERSE_MAPS = ("inverse", "inverse_lag")


@dataclass(frozen=True, eq=False)
class ControlLaw:
    """A sampled controller: ``function(state, measurements, t) -> (next_state, command)``.

    Two laws are equal (``==``) when they compute the same: the same CasADi functions
    (serialised), measurements, actuators, sample time and initial state; their
    :attr:`design` is what they came from and is not compared.

    Attributes
    ----------
    function : casadi.Function
        Inputs ``(state, measurements, t)``, outputs ``(next_state, command)``.
    measurements : tuple of str
        The signals of ``measurements``, in order.
    actuators : tuple of str
        The corners (or mounts) that ``command`` drives, in order.
    sample_time : float
        Seconds; the command is held between samples.
    initial_state : ndarray
        The controller's state at t = 0.
    desired : casadi.Function or None
        ``(state, measurements, t) -> desired forces`` (tension) of ``desired_sites``: what
        the law asked of each damper before the force map, recorded as ``<site>_desired_force``.
    desired_sites : tuple of str
        The sites with a desired force (those whose command came from a force map).
    design : object or None
        What the controller designed to make this law (e.g. the reference model of
        ``reference_lqr``, the gains of ``lqg``, the QP of ``mpc``); ``None`` for a law
        written from its parameters alone.
    codegen : casadi.Function or None
        The same law as CasADi should write its C code (``mrcontrol export``):
        ``(state, measurements, t) -> (next_state, command, desired_force)``, the same operations
        in the same order as :attr:`function` and :attr:`desired`, its repeated part a function
        called in turn instead of written out each time (the MPC's QP iterations,
        :meth:`~mrcontrol.controllers.mpc_qp.MPCDesign.solver`); ``None`` where :attr:`function`
        is written as it is. Not compared by ``==`` (it computes the same).

    Examples
    --------
    >>> import casadi as ca
    >>> x, y, t = ca.SX.sym("x", 0, 1), ca.SX.sym("y"), ca.SX.sym("t")
    >>> function = lambda: ca.Function("gain", [x, y, t], [x, 2 * y], ["state", "measurements", "t"],
    ...                                ["next_state", "command"])
    >>> law = ControlLaw(function(), ("body_velocity",), ("wheel",), 1e-3, np.zeros(0))
    >>> law == ControlLaw(function(), ("body_velocity",), ("wheel",), 1e-3, np.zeros(0))
    True
    >>> law == ControlLaw(function(), ("body_velocity",), ("wheel",), 2e-3, np.zeros(0))
    False
    """

    function: ca.Function
    measurements: tuple[str, ...]
    actuators: tuple[str, ...]
    sample_time: float
    initial_state: np.ndarray
    desired: ca.Function | None = None
    desired_sites: tuple[str, ...] = ()
    design: object = None
    codegen: ca.Function | None = None

    def __eq__(self, other) -> bool:
        if not isinstance(other, ControlLaw):
            return NotImplemented
        return (self.measurements == other.measurements and self.actuators == other.actuators
                and self.sample_time == other.sample_time and self.desired_sites == other.desired_sites
                and np.array_equal(self.initial_state, other.initial_state)
                and _serialised(self.function) == _serialised(other.function)
                and _serialised(self.desired) == _serialised(other.desired))

    __hash__ = object.__hash__


def _serialised(function: ca.Function | None) -> str | None:
    """What a CasADi function computes, as text (``None`` for none)."""
    return None if function is None else function.serialize()


def _joined_signal_name(corner: str, quantity: str) -> str:
    """``<corner>_<quantity>``: a corner's signal name where no vehicle names it."""
    return f"{corner}_{quantity}"


@dataclass
class BuildContext:
    """What a controller may use while it is built.

    Attributes
    ----------
    plant : control.StateSpace
        The linear vehicle of this design (passive dampers removed where MR dampers sit).
    actuators : dict
        Corner name -> damper model (an MR damper) or ``None`` (an ideal force actuator).
    force_map : str
        One of :data:`FORCE_MAPS`: how :meth:`command_for_force` works.
    sample_time : float
        The controller's sample time, s.
    signal_names : tuple of str
        Every signal the closed loop can measure: the plant's outputs, each site's
        ``damper_force``, ``command`` and damper states, and the disturbances (road
        displacement and velocity at each wheel, external forces).
    corner_signal : callable
        ``corner_signal(corner, quantity)`` is the name of a corner's signal
        (:meth:`mrcontrol.vehicles.Vehicle.signal`).
    vehicle : Vehicle
        The simulated vehicle (a keyword argument, required).
    design_vehicle : Vehicle, optional
        The vehicle the controller is designed on (default: ``vehicle``, which it is set to
        when the context is made; :meth:`design_model` reads it typed).
    removed_dampers : tuple of str
        The corners whose passive damper the loop leaves out (an MR damper or an actuator
        replaces it): the design vehicle "as built" is ``design_vehicle.plant(removed_dampers)``.
    """

    plant: control.StateSpace
    actuators: dict[str, Damper | None]
    force_map: str
    sample_time: float
    signal_names: tuple[str, ...]
    corner_signal: Callable[[str, str], str] = field(default=_joined_signal_name)
    vehicle: Vehicle = field(kw_only=True)
    design_vehicle: Vehicle | None = None
    removed_dampers: tuple[str, ...] = ()
    measured: list[str] = field(default_factory=list)
    _symbols: list[ca.SX] = field(default_factory=list)
    #: site -> the desired force (tension) handed to :meth:`command_for_force`
    desired: dict[str, ca.SX] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.design_vehicle is None:
            self.design_vehicle = self.vehicle

    def design_model(self) -> Vehicle:
        """The vehicle the controller is designed on: :attr:`design_vehicle`, else :attr:`vehicle`."""
        return self.vehicle if self.design_vehicle is None else self.design_vehicle

    def measure(self, name: str) -> ca.SX:
        """A symbol for the measured signal ``name`` (requested once, reused after)."""
        if name not in self.signal_names:
            raise UserError(f"the controller needs signal '{name}', which this model does not have")
        if name not in self.measured:
            self.measured.append(name)
            self._symbols.append(ca.SX.sym(name))
        return self._symbols[self.measured.index(name)]

    def signal(self, corner: str, quantity: str) -> ca.SX:
        """``measure`` of a corner's signal, e.g. ``signal("front", "suspension_velocity")``."""
        return self.measure(self.corner_signal(corner, quantity))

    def stroke(self, site: str) -> tuple[ca.SX, ca.SX]:
        """Symbols of the stroke and stroke velocity at ``site`` (a corner's suspension
        deflection, or an actuated mount's deflection)."""
        _, stroke, velocity = self.vehicle.actuator_sites()[site]
        return self.measure(stroke), self.measure(velocity)

    def damper_state(self, site: str) -> ca.SX:
        """Symbols of the internal states of the damper at ``site`` (a 0 x 1 column for none,
        as for an ideal actuator)."""
        damper = self.actuators[site]
        names = () if damper is None else damper.state_names
        return ca.vertcat(*[self.signal(site, f"damper_{name}") for name in names]) if names else ca.SX(0, 1)

    def measurement_vector(self) -> ca.SX:
        """All measured symbols, in the order of :attr:`measured`."""
        return ca.vertcat(*self._symbols) if self._symbols else ca.SX(0, 1)

    def command_for_force(self, corner: str, desired_force: ca.SX, outlined: bool = False) -> ca.SX:
        """The command that makes the actuator of ``corner`` follow ``desired_force``.

        ``desired_force`` is the force in tension (docs/conventions.md). An ideal actuator's
        command is the force on the body, ``-desired_force``; an MR damper's is its
        command (V or A) by the clipped law ``c_max H[(F_d - F) F]`` or by the inverse model;
        ``outlined``: the same, the inverse model's repeated part a call of one function
        (:meth:`mrcontrol.dampers.Damper.inverse_model`), for :attr:`ControlLaw.codegen`.
        """
        self.desired[corner] = desired_force
        damper = self.actuators[corner]
        if damper is None or self.force_map == "active":
            if damper is not None:
                raise UserError(f"corner '{corner}' has an MR damper: force_map 'active' needs an ideal actuator")
            return -desired_force
        low, high = damper.command_range
        if self.force_map == "clipped":
            # H[(F_d - F) F]; where the damper gives no force at all (an ideal MR damper at
            # its lowest command), the sign F would take is that of the stroke velocity
            force = self.signal(corner, "damper_force")
            _, velocity = self.stroke(corner)
            direction = ca.if_else(force != 0, force, velocity)
            return ca.if_else((desired_force - force) * direction > 0, high, low)
        if self.force_map in INVERSE_MAPS:
            state = self.damper_state(corner)
            stroke, velocity = self.stroke(corner)
            lag_time = self.sample_time if self.force_map == "inverse_lag" else None
            return damper.inverse_model(lag_time, outlined)(state, stroke, velocity, desired_force)
        raise UserError(f"force_map must be one of {', '.join(FORCE_MAPS)}, got {self.force_map!r}")

    def law(self, name: str, state: ca.SX, time: ca.SX, next_state, commands, initial_state,
            design: object = None) -> ControlLaw:
        """The :class:`ControlLaw` of a law built in this context, with its desired forces.

        ``state`` and ``time`` are the law's symbols, ``next_state`` and ``commands`` (one per
        actuator) expressions of them and of the measured signals; ``design`` is what the
        controller designed (:attr:`ControlLaw.design`).
        """
        inputs = [state, self.measurement_vector(), time]
        names = ["state", "measurements", "t"]
        command = ca.vertcat(*commands) if isinstance(commands, (list, tuple)) else commands
        next_state = ca.vertcat(*next_state) if isinstance(next_state, (list, tuple)) else next_state
        function = ca.Function(name, inputs, [next_state, command], names, ["next_state", "command"])
        sites = tuple(site for site in self.actuators if site in self.desired)
        desired = (ca.Function(f"{name}_desired_force", inputs, [ca.vertcat(*[self.desired[s] for s in sites])],
                               names, ["desired_force"]) if sites else None)
        return ControlLaw(function, tuple(self.measured), tuple(self.actuators), self.sample_time,
                          np.asarray(initial_state, float), desired, sites, design)


class Controller:
    """Base class: the constructor stores its parameters; :meth:`build` makes the law.

    A subclass stores every argument of its constructor under the argument's name and
    nothing else (:meth:`get_params` reads them back), and its :meth:`build` writes nothing
    on ``self``: what it designed goes on the law it returns.

    Examples
    --------
    >>> from mrcontrol.controllers import Skyhook
    >>> Skyhook(c_sky=2500.0)
    Skyhook(c_sky=2500.0)
    >>> Skyhook(c_sky=2500.0).get_params()
    {'c_sky': 2500.0}
    """

    #: the name a design file uses for this controller
    name = ""
    #: constructor argument -> the SI unit its design-file key is read in (default: none)
    units: dict[str, str] = {}
    #: constructor argument -> ``(minimum, maximum)`` of its value (either may be ``None``)
    ranges: dict[str, tuple[float | None, float | None]] = {}
    #: constructor argument -> the strings it may be (the others are numbers)
    choices: dict[str, tuple[str, ...]] = {}

    @classmethod
    def from_section(cls, section: Section) -> Controller:
        """The controller with its constructor arguments read from a design-file table.

        Each argument is a key: a string of :attr:`choices`, else a number in the unit of
        :attr:`units` within :attr:`ranges`; arguments with defaults are optional.
        """
        arguments: dict[str, Any] = {}
        for argument in inspect.signature(cls).parameters.values():
            if argument.kind in (argument.VAR_POSITIONAL, argument.VAR_KEYWORD):
                continue
            name = argument.name
            if argument.default is not inspect.Parameter.empty and name not in section:
                continue
            if name in cls.choices:
                arguments[name] = section.string(name, choices=cls.choices[name])
                continue
            if isinstance(argument.default, bool):  # a switch: true or false
                arguments[name] = section.boolean(name)
                continue
            unit = cls.units.get(name, "")
            low, high = cls.ranges.get(name, (None, None))
            expected = "a number" + (f" in {unit}" if unit else "")
            if low is not None and high is not None:
                expected += f" from {low:g} to {high:g}"
            elif low is not None or high is not None:
                expected += f" >= {low:g}" if low is not None else f" <= {high:g}"
            arguments[name] = section.number(name, unit, minimum=low, maximum=high, expected=expected)
        return cls(**arguments)

    @classmethod
    def _parameter_names(cls) -> tuple[str, ...]:
        return tuple(argument.name for argument in inspect.signature(cls).parameters.values()
                     if argument.kind not in (argument.VAR_POSITIONAL, argument.VAR_KEYWORD))

    def get_params(self) -> dict[str, Any]:
        """The constructor's arguments, by name, as this controller stores them."""
        return {name: getattr(self, name) for name in self._parameter_names()}

    def __repr__(self) -> str:
        """The class and the constructor's arguments that differ from their defaults
        (scikit-learn's ``print_changed_only``)."""
        defaults = {argument.name: argument.default for argument in inspect.signature(type(self)).parameters.values()}
        shown = [f"{name}={value!r}" for name, value in self.get_params().items()
                 if not _same(value, defaults.get(name, inspect.Parameter.empty))]
        return f"{type(self).__name__}({', '.join(shown)})"

    def build(self, context: BuildContext) -> ControlLaw:  # pragma: no cover - abstract
        raise NotImplementedError

    def _stateless(self, context: BuildContext, commands: list, design: object = None) -> ControlLaw:
        """A :class:`ControlLaw` of a law without internal state (``design``: what it came from)."""
        state = ca.SX(0, 1)
        return context.law(self.name, state, ca.SX.sym("t"), state, commands, np.zeros(0), design)


def _same(value, default) -> bool:
    """Whether a stored argument is its default (arrays and other types compare by value)."""
    if default is inspect.Parameter.empty:
        return False
    try:
        return type(value) is type(default) and bool(np.all(value == default))
    except (TypeError, ValueError):
        return False
