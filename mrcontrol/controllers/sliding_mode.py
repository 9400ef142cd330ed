"""Sliding mode control of an MR engine mount (seed 000): dynamic and plain.

Seed 000 (Sec. 3) drives the mount force so that the body's heave, velocity and
acceleration slide on ``s = l1 y + l2 ydot + l3 yddot = 0`` (Eq. 3.2), a surface whose
polynomial ``l3 p^2 + l2 p + l1`` is Hurwitz (Eq. 3.3). The *dynamic* form puts an
integrator before the input: the law sets the rate of the mount force, ``dF/dt``, and
the force is the integrator's state (ref. [10] of the paper); a boundary layer
``sat(s / phi)`` replaces the sign against chattering (Eq. 3.9), and the switching gain
``eta = |K13| f_dis + epsilon`` dominates the unknown disturbance (Eq. 3.11).

Here the surface derivative is not written out by hand as in Eqs. (3.5)-(3.8): it is
built with CasADi from the linear plant the controller is designed on. With the plant
``xdot = A x + B u``, the surface ``s = L (C x + D u)`` over the rows of ``y``, ``ydot``
and ``yddot``, and ``u`` every plant input (actuator force, roads, engine force),

``sdot = ds/dx (A x + B u) + ds/du_a du_a/dt``,

affine in the control: ``du_a/dt`` (dynamic form: ``s`` carries ``yddot``, which the
actuator force enters directly) or ``u_a`` itself (plain form, ``s = l1 y + l2 ydot``:
the force enters ``sdot`` through ``yddot``). The law makes ``sdot = -eta sat(s/phi)``
with the known part of ``sdot`` (the state, estimated from the measured displacements
and velocities, the road under each wheel as in Eq. 3.6, and the measured actuator
force) and treats the engine force as the bounded unknown ``f_dis``; its coefficient in
``sdot`` (the paper's ``K13``) is read from the same expression.

The mount's MR element is dissipative: its force (in tension) has the sign of the
relative velocity. The desired force becomes the coil current by seed 000's own chain
(Eqs. 2.12-2.13, ``current_map = "yield"``, :func:`yield_command`): the current whose
yield force is the desired force where it has the relative velocity's sign, the lowest
current where not; or (``current_map = "design"``) through the design's force map,
``BuildContext.command_for_force`` (clipped, or the inverse model, which also inverts
the smoothing of ``sign(v)`` near rest). The dynamic form's integrator is held within
``force_limit`` and, where the element cannot give its sign, winds back to zero with the
time constant ``tracking_time`` (back-calculation anti-windup).

:func:`high_frequency_share` and :func:`high_frequency_rms` measure chattering: the share
of a signal's power above a frequency, and the rms of that part, from its Welch PSD.

Examples
--------
>>> hurwitz((400.0, 40.0, 1.0))        # l3 p^2 + l2 p + l1 = (p + 20)^2
True
>>> hurwitz((1.0, -1.0, 1.0))
False
>>> import numpy as np
>>> time = np.arange(0, 1, 1e-3)
>>> round(high_frequency_share(np.sin(2 * np.pi * 10 * time) + 0.1 * np.sin(2 * np.pi * 300 * time),
...                            1e-3, 100.0), 3)   # 0.1^2 / (1 + 0.1^2)
0.01
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from ..errors import UserError
from ..params import ParameterError, Section
from .base import BuildContext, ControlLaw, Controller

__all__ = ["BODY_HEAVE", "CURRENT_MAPS", "YIELD_READING_VELOCITY", "DynamicSlidingMode", "SlidingMode",
           "SlidingModeDesign", "SurfaceModel", "high_frequency_rms", "high_frequency_share", "hurwitz",
           "surface_model", "yield_command"]

#: the body heave and its first two derivatives: the outputs of seed 000's surface (Eq. 3.1)
BODY_HEAVE = ("body_displacement", "body_velocity", "body_acceleration")


def hurwitz(coefficients) -> bool:
    """Whether ``l_n p^(n-1) + … + l2 p + l1`` (``coefficients = (l1, …, l_n)``) is Hurwitz.

    All roots strictly in the left half plane and a nonzero leading coefficient.
    """
    coefficients = np.asarray(coefficients, float)
    if coefficients.size < 1 or coefficients[-1] == 0:
        return False
    roots = np.roots(coefficients[::-1])
    return bool(np.all(roots.real < 0))


def _power_spectrum(signal, dt: float, cutoff: float, segment: float):
    """Welch PSD of ``signal`` without its mean: ``(frequency, density)``, or ``None`` if constant."""
    from ..indices import welch_psd

    samples = np.asarray(signal, float)
    if not 0 < cutoff < 0.5 / dt:
        raise UserError(f"expected a frequency in Hz between 0 and the Nyquist frequency {0.5 / dt} Hz "
                        f"(of dt = {dt} s), got {cutoff}", parameter="cutoff")
    samples = samples - samples.mean()
    if not np.any(samples):
        return None
    return welch_psd(samples, dt, segment)


def high_frequency_share(signal, dt: float, cutoff: float, segment: float = 0.25) -> float:
    """The share of a signal's power above ``cutoff`` (Hz), from its Welch PSD.

    The mean is removed first (a constant current is not chattering). Welch's method
    (``scipy.signal.welch``, Hann window, segments of ``segment`` seconds or the whole
    signal if shorter, half overlap, each segment's mean removed); the share is the sum
    of the PSD above ``cutoff`` over its sum at every frequency. 0 for a constant signal.

    Parameters
    ----------
    signal : array_like
        Samples on a uniform grid.
    dt : float
        Sample time, s.
    cutoff : float
        Frequency in Hz, below the Nyquist frequency ``1 / (2 dt)``.
    segment : float
        Welch segment length, s.
    """
    spectrum = _power_spectrum(signal, dt, cutoff, segment)
    if spectrum is None:
        return 0.0
    frequency, density = spectrum
    total = density.sum()
    return float(density[frequency > cutoff].sum() / total) if total > 0 else 0.0


def high_frequency_rms(signal, dt: float, cutoff: float, segment: float = 0.25) -> float:
    """The rms of a signal's content above ``cutoff`` (Hz): ``sqrt`` of its PSD integrated there.

    Same spectrum as :func:`high_frequency_share`; in the signal's unit (A for a current).

    Examples
    --------
    >>> time = np.arange(0, 1, 1e-4)
    >>> round(high_frequency_rms(np.sin(2 * np.pi * 10 * time) + 0.1 * np.sin(2 * np.pi * 300 * time),
    ...                          1e-4, 100.0), 3)                  # 0.1 / sqrt(2)
    0.071
    """
    spectrum = _power_spectrum(signal, dt, cutoff, segment)
    if spectrum is None:
        return 0.0
    frequency, density = spectrum
    return float(np.sqrt(density[frequency > cutoff].sum() * (frequency[1] - frequency[0])))


def _saturate(value):
    return ca.fmin(ca.fmax(value, -1.0), 1.0)


@dataclass(frozen=True)
class SurfaceModel:
    """The sliding surface on a linear plant and its derivative, built with CasADi.

    Attributes
    ----------
    function : casadi.Function
        ``(x, u) -> (a, b)``: ``sdot = a + b * control`` where ``control`` is the rate of
        the actuator input (``dynamic``) or the actuator input itself, and ``a`` is ``sdot``
        at zero control (for the plain form: at zero actuator force).
    disturbance_gain : float
        ``d sdot / d w`` of the unknown disturbance input ``w`` (the paper's ``K13``).
    state_outputs : tuple of str
        Outputs (without feedthrough) from which the state is estimated.
    estimator : ndarray
        ``x = estimator @ y`` of those outputs.
    """

    function: ca.Function
    disturbance_gain: float
    state_outputs: tuple[str, ...]
    estimator: np.ndarray


def surface_model(plant, signals, coefficients, actuator: str, dynamic: bool,
                  disturbance: str | None = None) -> SurfaceModel:
    """``s = sum l_i y_i`` over the outputs ``signals`` of ``plant`` and its derivative.

    Parameters
    ----------
    plant : control.StateSpace
        The plant the controller is designed on (named inputs and outputs).
    signals : sequence of str
        The outputs of the surface (``y, ydot[, yddot]``).
    coefficients : sequence of float
        ``l1, l2, ...``, one per signal.
    actuator : str
        The plant input the controller drives (e.g. ``engine_mount_force``).
    dynamic : bool
        The control is the actuator input's rate (dynamic sliding mode), not the input.
    disturbance : str, optional
        The unknown disturbance input whose coefficient in ``sdot`` is returned.

    Examples
    --------
    A mass ``m`` pushed by ``u``: ``s = l1 x + l2 v`` gives ``sdot = l1 v + l2 u / m``.

    >>> import control
    >>> mass = control.ss([[0, 1], [0, 0]], [[0], [0.5]], [[1, 0], [0, 1]], [[0], [0]],
    ...                   inputs=["force"], outputs=["position", "velocity"])
    >>> model = surface_model(mass, ["position", "velocity"], [3.0, 1.0], "force", dynamic=False)
    >>> a, b = model.function([0.0, 2.0], [0.0])
    >>> float(a), float(b)
    (6.0, 0.5)
    """
    outputs, inputs = list(plant.output_labels), list(plant.input_labels)
    missing = [name for name in list(signals) + [actuator] if name not in outputs + inputs]
    if missing:
        raise UserError(f"the sliding surface needs signal '{missing[0]}', which the plant does not have")
    if len(coefficients) != len(signals):
        raise UserError(f"the sliding surface has {len(signals)} signals and {len(coefficients)} coefficients")
    a_matrix, b_matrix = np.asarray(plant.A, float), np.asarray(plant.B, float)
    c_matrix, d_matrix = np.asarray(plant.C, float), np.asarray(plant.D, float)
    rows = [outputs.index(name) for name in signals]
    weights = np.asarray(coefficients, float)
    x = ca.SX.sym("x", plant.nstates)
    u = ca.SX.sym("u", plant.ninputs)
    surface = ca.mtimes(ca.DM(weights).T, ca.mtimes(ca.DM(c_matrix[rows]), x) + ca.mtimes(ca.DM(d_matrix[rows]), u))
    index = inputs.index(actuator)
    rate = ca.SX.sym("actuator_rate")
    derivative = (ca.jtimes(surface, x, ca.mtimes(ca.DM(a_matrix), x) + ca.mtimes(ca.DM(b_matrix), u))
                  + ca.jacobian(surface, u)[index] * rate)
    if dynamic:
        control = rate
        gain = ca.jacobian(derivative, rate)
        free = ca.substitute(derivative, rate, 0.0)
    else:
        if float(ca.evalf(ca.jacobian(surface, u)[index])) != 0.0:
            raise UserError("the plain sliding surface must not carry the actuator force directly: "
                            "drop the acceleration from it (use the dynamic form)")
        derivative = ca.substitute(derivative, rate, 0.0)
        control = u[index]
        gain = ca.jacobian(derivative, control)
        free = ca.substitute(derivative, control, 0.0)
    if float(ca.evalf(gain)) == 0.0:
        raise UserError(f"the actuator '{actuator}' does not act on the sliding surface's derivative")
    disturbance_gain = 0.0
    if disturbance is not None:
        if disturbance not in inputs:
            raise UserError(f"no plant input named '{disturbance}' (the unknown disturbance); "
                            f"inputs: {', '.join(inputs)}")
        disturbance_gain = float(ca.evalf(ca.jacobian(free, u)[inputs.index(disturbance)]))
    chosen, estimator = _state_outputs(plant)
    function = ca.Function("surface_derivative", [x, u], [free, gain], ["x", "u"], ["a", "b"])
    return SurfaceModel(function, disturbance_gain, chosen, estimator)


def _state_outputs(plant) -> tuple[tuple[str, ...], np.ndarray]:
    """Outputs without feedthrough that determine the state, and ``pinv`` of their rows."""
    c_matrix, d_matrix = np.asarray(plant.C, float), np.asarray(plant.D, float)
    chosen: list[int] = []
    for row in range(plant.noutputs):
        if np.any(d_matrix[row]) or len(chosen) == plant.nstates:
            continue
        if np.linalg.matrix_rank(c_matrix[chosen + [row]]) > len(chosen):
            chosen.append(row)
    if len(chosen) < plant.nstates:
        raise UserError("the plant's outputs do not determine its state: the sliding mode law cannot "
                        "estimate it from measured displacements and velocities")
    names = tuple(plant.output_labels[row] for row in chosen)
    return names, np.linalg.pinv(c_matrix[chosen])


#: how the sliding mode laws turn a desired force into an MR command
CURRENT_MAPS = ("yield", "design")
#: stroke velocity (m/s) at which the "yield" map reads the element's force law: well beyond
#: the smoothing of the sign (0.01 m/s for the seed 000 valve), where force = yield force + viscous part
YIELD_READING_VELOCITY = 0.1


def yield_command(context: BuildContext, site: str, desired_force):
    """The command whose yield force is ``desired_force`` where the element can give it.

    Seed 000's chain (Eqs. 2.12-2.13): desired yield force -> yield stress -> field ->
    coil current. The element's force law is read at ``YIELD_READING_VELOCITY`` with the
    sign of the present relative velocity (``inverse_model`` there), i.e. its smoothing
    of ``sign(v)`` near rest is not inverted: a desired force of the velocity's sign gets
    the current of that yield force, one of the other sign the lowest command.
    """
    damper = context.actuators[site]
    if damper is None:
        raise UserError(f"the 'yield' current map needs an MR damper at '{site}', not an ideal actuator")
    _, stroke_name, velocity_name = context.vehicle.actuator_sites()[site]
    state = context.damper_state(site)
    velocity = context.measure(velocity_name)
    reading = ca.if_else(velocity >= 0, YIELD_READING_VELOCITY, -YIELD_READING_VELOCITY)
    return damper.inverse_model()(state, context.measure(stroke_name), reading, desired_force)


@dataclass(frozen=True)
class SlidingModeDesign:
    """What a sliding-mode law's :meth:`~_SlidingModeBase.build` designed (the law's
    :attr:`~.base.ControlLaw.design`).

    Attributes
    ----------
    model : SurfaceModel
        The surface's dynamics on the design plant.
    switching_gain : float
        ``eta`` (seed 000, Eq. 3.11), in the units of the surface per second.
    force_limit : float
        The largest force the law asks, N (``inf`` for an unlimited ideal actuator).
    """

    model: SurfaceModel
    switching_gain: float
    force_limit: float


class _SlidingModeBase(Controller):
    """What the dynamic and the plain law share: surface, switching gain, measurements."""

    dynamic = True
    #: how many surface coefficients the form takes (and the signals it uses)
    order = 3

    def __init__(self, surface, boundary_layer: float, disturbance_bound: float = 0.0, margin: float = 1.0,
                 force_limit: float | None = None, tracking_time: float = 0.005, site: str | None = None,
                 disturbance: str = "engine_force", known_disturbances: tuple[str, ...] | None = None,
                 signals: tuple[str, ...] | None = None, current_map: str = "yield"):
        self.surface = tuple(float(v) for v in surface)
        if current_map not in CURRENT_MAPS:
            raise UserError(f"{self.name}: current_map must be one of {', '.join(CURRENT_MAPS)}, got {current_map!r}")
        self.current_map = current_map
        self.boundary_layer = float(boundary_layer)
        self.disturbance_bound = float(disturbance_bound)
        self.margin = float(margin)
        self.force_limit = force_limit
        self.tracking_time = float(tracking_time)
        self.site = site
        self.disturbance = disturbance
        self.known_disturbances = known_disturbances
        self.signals = tuple(signals or BODY_HEAVE[: self.order])
        if len(self.surface) != self.order or not hurwitz(self.surface):
            raise UserError(f"{self.name}: surface must be {self.order} coefficients (l1, ..., l{self.order}) "
                            f"of a Hurwitz polynomial, got {list(self.surface)}")
        if not self.boundary_layer > 0 or not self.margin > 0 or self.disturbance_bound < 0:
            raise UserError(f"{self.name}: boundary_layer and margin must be positive and disturbance_bound "
                            f">= 0, got {self.boundary_layer}, {self.margin}, {self.disturbance_bound}")
        if len(self.signals) != self.order:
            raise UserError(f"{self.name}: signals must name {self.order} outputs, got {list(self.signals)}")

    @classmethod
    def from_section(cls, section: Section) -> _SlidingModeBase:
        """Read the law from its design-file table (keys as the constructor's arguments).

        ``surface`` is a list of numbers (l1, l2[, l3]: s in the unit of the highest
        derivative, e.g. m/s^2 for ``l3 = 1``), ``boundary_layer`` and ``margin`` in the
        units of ``s`` and ``s``/s, ``disturbance_bound`` and ``force_limit`` in N,
        ``tracking_time`` in s (dynamic form only); ``site``, ``disturbance`` strings;
        ``known_disturbances``, ``signals`` lists of signal names.
        """
        arguments: dict[str, Any] = {"surface": section.numbers("surface", ""),
                     "boundary_layer": section.positive("boundary_layer", ""),
                     "disturbance_bound": section.nonnegative("disturbance_bound", "N", 0.0),
                     "margin": section.positive("margin", "", 1.0),
                     "site": section.string("site", None) if "site" in section else None,
                     "disturbance": section.string("disturbance", "engine_force"),
                     "known_disturbances": section.strings("known_disturbances", None),
                     "signals": section.strings("signals", None),
                     "current_map": section.string("current_map", "yield", choices=CURRENT_MAPS)}
        if "force_limit" in section:
            arguments["force_limit"] = section.positive("force_limit", "N")
        if cls.dynamic:
            arguments["tracking_time"] = section.positive("tracking_time", "s", 0.005)
        try:
            return cls(**arguments)
        except UserError as error:
            raise ParameterError(f"{section.file}: table '{section.prefix}': {error}") from None

    # -- building ---------------------------------------------------------------
    def switching_gain(self, model: SurfaceModel) -> float:
        """``eta = |K13| f_dis + epsilon`` (seed 000, Eq. 3.11)."""
        return abs(model.disturbance_gain) * self.disturbance_bound + self.margin

    def _site(self, context: BuildContext) -> str:
        sites = list(context.actuators)
        site = self.site or (sites[0] if len(sites) == 1 else None)
        if site is None or site not in sites:
            raise UserError(f"{self.name}: set 'site' to one of the design's actuator sites ({', '.join(sites)})")
        return site

    @staticmethod
    def _design_plant(context: BuildContext):
        if context.design_vehicle is context.vehicle:
            return context.plant
        return context.design_model().plant(removed_dampers=context.removed_dampers)

    def _force_limit(self, context: BuildContext, site: str) -> float:
        if self.force_limit is not None:
            return float(self.force_limit)
        damper = context.actuators[site]
        if damper is None:
            return float("inf")
        # the largest force the element gives: top command, well outside its smoothing
        state = damper.initial_state()
        return float(damper.function()(state, 0.0, YIELD_READING_VELOCITY, damper.command_range[1])[1])

    def build(self, context: BuildContext) -> ControlLaw:
        site = self._site(context)
        plant = self._design_plant(context)
        actuator = context.vehicle.actuator_sites()[site][0]
        model = surface_model(plant, self.signals, self.surface, actuator, self.dynamic, self.disturbance)
        eta = self.switching_gain(model)
        # the layer's own rate eta / phi must be resolved by the sample (s_{k+1} = (1 - T eta/phi) s_k)
        if context.sample_time * eta / self.boundary_layer > 1.0:
            raise UserError(f"{self.name}: boundary_layer {self.boundary_layer:g} is too thin for the switching "
                            f"gain {eta:.4g} at the sample time {context.sample_time:g} s: it needs "
                            f"boundary_layer >= {context.sample_time * eta:.4g}")
        limit = self._force_limit(context, site)

        surface = sum(coefficient * context.measure(name) for coefficient, name in zip(self.surface, self.signals))
        estimate = ca.mtimes(ca.DM(model.estimator), ca.vertcat(*[context.measure(n) for n in model.state_outputs]))
        inputs = list(plant.input_labels)
        known = self.known_disturbances
        if known is None:  # the road under each wheel, as in the paper's Eq. (3.6)
            known = tuple(name for name in inputs if name.endswith("_road") or name.endswith("_road_velocity"))
        plant_inputs = [ca.SX(0.0)] * len(inputs)
        for name in known:
            if name not in inputs:
                raise UserError(f"{self.name}: known disturbance '{name}' is not a plant input")
            plant_inputs[inputs.index(name)] = context.measure(name)
        if self.dynamic:  # the force the element gives now (tension); the plant input is its opposite
            plant_inputs[inputs.index(actuator)] = -context.signal(site, "damper_force")
        free, gain = model.function(estimate, ca.vertcat(*plant_inputs))
        control = (-eta * _saturate(surface / self.boundary_layer) - free) / gain

        state = ca.SX.sym("force", 1 if self.dynamic else 0)
        if self.dynamic:  # the integrator: the law sets the rate of the force (in tension: -rate)
            reachable = state[0]
            if context.actuators[site] is not None:  # a dissipative element: the sign of the stroke velocity
                stroke_velocity = context.measure(context.vehicle.actuator_sites()[site][2])
                reachable = ca.if_else(state[0] * stroke_velocity > 0, state[0], 0.0)
            rate = -control + (reachable - state[0]) / self.tracking_time
            desired = ca.fmin(ca.fmax(state[0] + context.sample_time * rate, -limit), limit)
            next_state = desired
        else:
            desired = ca.fmin(ca.fmax(-control, -limit), limit)
            next_state = state
        commands = []
        for other, damper in context.actuators.items():
            if other == site and damper is not None and self.current_map == "yield":
                commands.append(yield_command(context, site, desired))
            elif other == site:
                commands.append(context.command_for_force(site, desired))
            else:
                commands.append(0.0 if damper is None else damper.command_range[0])
        return context.law(self.name, state, ca.SX.sym("t"), next_state, commands, np.zeros(state.numel()),
                           SlidingModeDesign(model, eta, limit))


class DynamicSlidingMode(_SlidingModeBase):
    """Dynamic sliding mode control (seed 000): ``s = l1 y + l2 ydot + l3 yddot``, ``dF/dt`` the control.

    Parameters
    ----------
    surface : sequence of 3 floats
        ``l1, l2, l3`` of ``s`` (Hurwitz ``l3 p^2 + l2 p + l1``), s in m/s^2 for ``l3 = 1``.
    boundary_layer : float
        ``phi``, in the unit of ``s``.
    disturbance_bound : float
        Bound of the unknown engine force, N (the paper's ``f_dis``).
    margin : float
        ``epsilon`` of the switching gain, unit of ``s`` per second; the reaching time
        is at most ``|s(0)| / epsilon`` (Sec. 3.b).
    force_limit : float, optional
        The integrator is held within +-this (N); default the MR element's force at its
        top command (an ideal actuator: none).
    tracking_time : float
        Back-calculation anti-windup: where the MR element cannot give the integrator's
        sign (the stroke velocity has the other), the integrator returns to zero with this
        time constant (s).
    site : str, optional
        The actuator site driven (default: the design's only site).
    disturbance : str
        The unknown disturbance input (default ``engine_force``).
    known_disturbances : sequence of str, optional
        Measured disturbance inputs used in the equivalent control (default: the roads).
    signals : sequence of 3 str, optional
        Outputs of the surface (default body displacement, velocity, acceleration).
    """

    name = "dsmc"
    dynamic = True
    order = 3


class SlidingMode(_SlidingModeBase):
    """Plain sliding mode control: ``s = l1 y + l2 ydot``, the force itself the control.

    The same law without the integrator (the force is set directly each sample): what
    the dynamic form's integrator removes is the switching of the force itself.
    Parameters as :class:`DynamicSlidingMode` but ``surface`` has two coefficients
    (``l1, l2``; s in m/s for ``l2 = 1``) and there is no ``tracking_time``.
    """

    name = "smc"
    dynamic = False
    order = 2
