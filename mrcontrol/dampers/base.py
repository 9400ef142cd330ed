"""The interface every damper model follows, and the machinery they share.

A damper is a small frozen dataclass of SI parameters whose physics is written once,
in CasADi operations, in :meth:`Damper.equations`. From it the base class derives the
CasADi function the closed-loop evaluator composes, an estimate of the fastest internal
dynamics (to choose an RK4 sub-step), the static force at rest, and the inverse model
(desired force -> command).

Sign convention (docs/conventions.md): ``stroke`` is the suspension deflection,
positive in extension; ``force`` is the force the damper transmits in tension, positive
when it resists extension, so a dissipative damper gives a positive force for a positive
stroke velocity.

Examples
--------
>>> import casadi
>>> from mrcontrol.dampers import PassiveDamper
>>> damper = PassiveDamper(coefficient=1300.0)
>>> derivative, force = damper.function()(damper.initial_state(), 0.0, 0.5, 0.0)
>>> float(force), derivative.shape
(650.0, (0, 1))
"""

from __future__ import annotations

import abc
import itertools
import math
from dataclasses import Field, field
from typing import TYPE_CHECKING, Any, ClassVar

import casadi
import numpy as np

from ..errors import UserError

__all__ = ["INVERSE_INTERVALS", "INVERSE_NEWTON_STEPS", "Damper", "parameter", "piecewise_linear", "safe_ratio",
           "smooth_sign"]

#: Intervals of the command grid the generic inverse model starts from.
INVERSE_INTERVALS = 16
#: Safeguarded Newton steps the generic inverse model takes in each interval.
INVERSE_NEWTON_STEPS = 4


def parameter(unit: str, check: str = "positive", **kwargs: Any):
    """A dataclass field that a parameter file sets.

    Parameters
    ----------
    unit : str
        The SI unit the file's value is read in; ``{command}`` stands for the unit of
        the damper's command (e.g. ``"N s/(m {command})"``).
    check : {"positive", "nonnegative", "number", "numbers"}
        How :func:`mrcontrol.dampers.load_damper` validates it.
    **kwargs
        Passed to :func:`dataclasses.field` (e.g. ``default``).
    """
    return field(metadata={"unit": unit, "check": check}, **kwargs)


def smooth_sign(velocity, smoothing_velocity: float):
    """``tanh(velocity / smoothing_velocity)``: a differentiable sign of the velocity.

    Examples
    --------
    >>> round(float(smooth_sign(0.05, 0.01)), 4)
    0.9999
    """
    return casadi.tanh(velocity / smoothing_velocity)


def piecewise_linear(x, points: tuple[float, ...], values: tuple[float, ...]):
    """Linear interpolation through ``(points, values)``, held constant outside them.

    Written as a sum of ramps so that it works on numbers and on CasADi SX/MX
    symbols; monotone when ``values`` is.

    Examples
    --------
    >>> float(piecewise_linear(1.5, (0.0, 1.0, 2.0), (0.0, 10.0, 12.0)))
    11.0
    >>> float(piecewise_linear(5.0, (0.0, 1.0, 2.0), (0.0, 10.0, 12.0)))
    12.0
    """
    x = casadi.fmin(casadi.fmax(x, points[0]), points[-1])
    slopes = np.diff(values) / np.diff(points)
    result = values[0] + slopes[0] * (x - points[0])
    for point, before, after in zip(points[1:-1], slopes[:-1], slopes[1:]):
        result = result + (after - before) * casadi.fmax(x - point, 0.0)
    return result


def _clip(value, low, high):
    return casadi.fmin(casadi.fmax(value, low), high)


def safe_ratio(numerator, denominator):
    """``numerator / denominator``, or 0 where ``|denominator| <= 1e-12`` (CasADi-safe).

    The division is guarded inside a CasADi ``if_else``, so that neither branch of an
    SX expression divides by zero (its derivatives stay finite too).

    Parameters
    ----------
    numerator, denominator : float or CasADi expression
        Scalars or expressions of the same shape.

    Returns
    -------
    casadi.DM or casadi.SX or casadi.MX
        The ratio, or 0 where the denominator vanishes.

    Examples
    --------
    >>> float(safe_ratio(1.0, 4.0)), float(safe_ratio(1.0, 0.0))
    (0.25, 0.0)
    """
    steep = casadi.fabs(denominator) > 1e-12
    return casadi.if_else(steep, numerator / casadi.if_else(steep, denominator, 1.0), 0.0)


def _edge_terms(desired_force, edge_a, edge_b) -> tuple:
    """What an interval of the generic inverse model (:func:`_interval`) uses of the force and slope at its
    edges ``a`` and ``b``: ``(desired - force_a, force_b - force_a, slope_a, slope_b - slope_a,
    |force_b - desired|)``. Formed where the edges are expressions (CasADi's SX simplifies these differences
    by the terms the two edges share, ``(x + y) - y`` is ``x``, which a difference of numbers would not)."""
    (force_a, slope_a, _), (force_b, slope_b, _) = edge_a, edge_b
    return (desired_force - force_a, force_b - force_a, slope_a, slope_b - slope_a,
            casadi.fabs(force_b - desired_force))


def _interval(force_at, state, stroke, velocity, desired_force, a, b, terms, best, best_error):
    """One interval ``[a, b]`` of the generic inverse model (:meth:`Damper._nearest_command`):
    ``(best, best_error)`` after its candidates; ``terms`` what it uses of its edges (:func:`_edge_terms`)."""
    to_desired, force_step, slope_a, slope_step, error_b = terms

    def newton(candidate, residual):
        for _ in range(INVERSE_NEWTON_STEPS):
            value, derivative = residual(force_at(state, stroke, velocity, candidate))
            candidate = _clip(candidate - safe_ratio(value, derivative), a, b)
        return candidate

    root = newton(_clip(a + safe_ratio(to_desired, force_step) * (b - a), a, b),
                  lambda values: (values[0] - desired_force, values[1]))
    stationary = newton(_clip(a - safe_ratio(slope_a, slope_step) * (b - a), a, b),
                        lambda values: (values[1], values[2]))
    # the force at b is known from the edges; the two Newton points need theirs
    errors = [error_b] + [casadi.fabs(force_at(state, stroke, velocity, c)[0] - desired_force)
                          for c in (root, stationary)]
    for candidate, error in zip((b, root, stationary), errors):
        better = error < best_error
        best = casadi.if_else(better, candidate, best)
        best_error = casadi.if_else(better, error, best_error)
    return best, best_error


def _interval_function(force_at: casadi.Function, states: int) -> casadi.Function:
    """:func:`_interval` as an SX function of its arguments (``states`` internal states)."""
    names = ("state", "stroke", "velocity", "desired_force", "a", "b", "to_desired", "force_step", "slope_a",
             "slope_step", "error_b", "best", "best_error")
    symbols = [casadi.SX.sym(name, states if name == "state" else 1) for name in names]
    state, stroke, velocity, desired, a, b, *terms, best, best_error = symbols
    return casadi.Function("inverse_interval", symbols,
                           list(_interval(force_at, state, stroke, velocity, desired, a, b, terms, best, best_error)),
                           list(names), ["best_next", "best_error_next"], {"cse": True})


class Damper(abc.ABC):
    """Common interface of the damper models (a mixin of frozen dataclasses).

    Every model provides the attributes

    - ``name`` (str): the model's identifier, also the name of its CasADi function;
    - ``state_names`` (tuple of str): its internal states, possibly none;
    - ``command_name``, ``command_unit`` (str), ``command_range`` (low, high);

    and implements :meth:`_equations`. The rest is derived here. A model may override
    :meth:`state_sampling_ranges` (where its internal states work) and
    :meth:`inverse_command` (an exact or lagged inverse).

    A model gives the last four as a class constant (``ClassVar``), as a dataclass field
    or as a property (:class:`~mrcontrol.dampers.CommandLag` forwards its inner
    damper's): to this interface they are read-only.
    """

    name: str
    if TYPE_CHECKING:
        # Read-only attributes, declared for the type checker only: a real property here
        # would become the default of a subclass's dataclass field of the same name
        # (dataclasses take an inherited class attribute as the default).
        __dataclass_fields__: ClassVar[dict[str, Field[Any]]]

        @property
        def state_names(self) -> tuple[str, ...]: ...

        @property
        def command_name(self) -> str: ...

        @property
        def command_unit(self) -> str: ...

        @property
        def command_range(self) -> tuple[float, float]: ...

    # -- the model ------------------------------------------------------------
    @abc.abstractmethod
    def _equations(self, state, stroke, velocity, command):
        """``(state_derivative, force)`` for a command already within ``command_range``."""

    def equations(self, state, stroke, velocity, command):
        """State derivative and force, as CasADi expressions.

        Parameters
        ----------
        state : casadi.SX or casadi.MX or casadi.DM
            Column vector of ``len(state_names)`` internal states.
        stroke, velocity : scalar CasADi expression or float
            Suspension deflection (m, extension positive) and its rate (m/s).
        command : scalar CasADi expression or float
            The command; saturated to ``command_range`` here, so nothing can drive the
            model outside its range.

        Returns
        -------
        state_derivative : casadi expression
            Column vector of the internal states' time derivatives (empty when there are
            none).
        force : casadi expression
            Force transmitted in tension (N), positive when it resists extension.
        """
        return self._equations(state, stroke, velocity, self.saturate(command))

    def saturate(self, command):
        """The command clipped to ``command_range`` (CasADi ``fmin``/``fmax``)."""
        low, high = self.command_range
        return _clip(command, low, high)

    def initial_state(self) -> np.ndarray:
        """The internal state at rest (zeros unless a model says otherwise)."""
        return np.zeros(len(self.state_names))

    def argument_symbols(self, kind=casadi.SX) -> tuple:
        """New CasADi symbols for the arguments of :meth:`equations`.

        Parameters
        ----------
        kind : {casadi.SX, casadi.MX}
            The symbol class.

        Returns
        -------
        state, stroke, velocity, command : casadi.SX or casadi.MX
            Symbols named ``state`` (a column of ``len(state_names)``, empty without
            internal states), ``stroke``, ``velocity`` and ``command`` (scalars).

        Examples
        --------
        >>> from mrcontrol.dampers import PassiveDamper
        >>> [symbol.shape for symbol in PassiveDamper(coefficient=1000.0).argument_symbols()]
        [(0, 1), (1, 1), (1, 1), (1, 1)]
        """
        return (kind.sym("state", len(self.state_names)), kind.sym("stroke"),
                kind.sym("velocity"), kind.sym("command"))

    def function(self) -> casadi.Function:
        """``casadi.Function(name, [state, stroke, velocity, command], [state_derivative, force])``."""
        state, stroke, velocity, command = self.argument_symbols()
        derivative, force = self.equations(state, stroke, velocity, command)
        return casadi.Function(
            self.name, [state, stroke, velocity, command], [casadi.vec(derivative), force],
            ["state", "stroke", "velocity", "command"], ["state_derivative", "force"])

    def static_force(self) -> float:
        """Force at rest at zero stroke, from the initial state, at the lowest command (N).

        Non-zero for models with an accumulator term (``k1 (x - x0)``, ``f0``): the
        vehicle's static equilibrium absorbs it (it acts like a spring preload).
        """
        _, force = self.function()(self.initial_state(), 0.0, 0.0, self.command_range[0])
        return float(force)

    def state_limits(self) -> list[tuple[float, float]]:
        """The range each internal state cannot leave from :meth:`initial_state` (an invariant
        set of the model's dynamics; ``(-inf, inf)`` where there is none): the clairvoyant bound
        keeps IPOPT's trial points inside it (:mod:`mrcontrol.bound`).

        Examples
        --------
        >>> from mrcontrol.dampers import PassiveDamper
        >>> PassiveDamper(coefficient=1000.0).state_limits()
        []
        """
        return [(-np.inf, np.inf)] * len(self.state_names)

    # -- the fastest internal dynamics -----------------------------------------
    def state_sampling_ranges(self, max_stroke: float, max_velocity: float) -> list[tuple[float, float]]:
        """The range of each internal state that :meth:`fastest_rate` samples: where it works.

        This default gives every state ``(-max_stroke, max_stroke)``, a displacement's; a
        model whose states are of another kind overrides it (a Bouc-Wen variable's bound,
        a lag's command range). Unlike :meth:`state_limits`, a range here need not be
        invariant: it only says where the dynamics are worth sampling.

        Parameters
        ----------
        max_stroke : float
            The largest stroke sampled, m.
        max_velocity : float
            The largest stroke velocity sampled, m/s.

        Returns
        -------
        list of (float, float)
            ``(low, high)`` of each state, in the order of ``state_names``.

        Examples
        --------
        >>> from mrcontrol.dampers import PassiveDamper
        >>> PassiveDamper(coefficient=1000.0).state_sampling_ranges(0.1, 1.0)
        []
        """
        return [(-max_stroke, max_stroke)] * len(self.state_names)

    def state_jacobian(self, state, stroke, velocity, command, explicit: bool = False):
        """``d(state_derivative)/d(state)`` at the symbols of :meth:`argument_symbols`; ``explicit``: less
        its damping diagonal (``min(diag, 0)``), the part the exponential integrator's sub-step treats
        explicitly (:mod:`mrcontrol.closedloop.exponential` advances that diagonal exactly).

        Examples
        --------
        >>> from mrcontrol.dampers import load_damper
        >>> damper = load_damper("models/dampers/shen2005.toml")
        >>> matrix = damper.state_jacobian(*damper.argument_symbols(), explicit=True)
        >>> matrix.shape == (len(damper.state_names),) * 2
        True
        """
        derivative, _ = self.equations(state, stroke, velocity, command)
        matrix = casadi.jacobian(casadi.vec(derivative), state)
        return matrix - casadi.diag(casadi.fmin(casadi.diag(matrix), 0)) if explicit else matrix

    def fastest_rate(self, max_stroke: float = 0.1, max_velocity: float = 1.0, points: int = 5,
                     explicit: bool = False) -> float:
        """Estimate of the fastest internal dynamics (1/s), for choosing an RK4 sub-step.

        The largest modulus of the eigenvalues of ``d(state_derivative)/d(state)`` over a
        grid of ``points`` values of each of stroke (±``max_stroke``), velocity
        (±``max_velocity``), command (its range) and each internal state (its
        working range). 0 for a model without internal states. ``explicit``: of that
        Jacobian less its damping diagonal (``min(diag, 0)``), the part the exponential
        integrator's sub-step treats explicitly (:mod:`mrcontrol.closedloop.exponential`).

        Examples
        --------
        >>> from mrcontrol.dampers import PassiveDamper
        >>> PassiveDamper(coefficient=1000.0).fastest_rate()
        0.0
        """
        count = len(self.state_names)
        if count == 0:
            return 0.0
        state, stroke, velocity, command = self.argument_symbols()
        matrix = self.state_jacobian(state, stroke, velocity, command, explicit)
        jacobian = casadi.Function("jacobian", [state, stroke, velocity, command], [matrix])
        axes = [np.linspace(-max_stroke, max_stroke, points),
                np.linspace(-max_velocity, max_velocity, points),
                np.linspace(*self.command_range, points)]
        axes += [np.linspace(low, high, points) for low, high in self.state_sampling_ranges(max_stroke, max_velocity)]
        grid = np.array(list(itertools.product(*axes))).T
        values = jacobian.map(grid.shape[1])(grid[3:], grid[0], grid[1], grid[2])
        matrices = np.asarray(values).reshape(count, grid.shape[1], count, order="F").transpose(1, 0, 2)
        return float(np.max(np.abs(np.linalg.eigvals(matrices))))

    # -- the inverse model ----------------------------------------------------
    def _nearest_command(self, state, stroke, velocity, desired_force, outlined: bool = False):
        """The command within range whose instantaneous force is nearest ``desired_force``.

        A fixed grid of :data:`INVERSE_INTERVALS` intervals over the command range. In
        each, two candidates, each refined by :data:`INVERSE_NEWTON_STEPS` Newton steps
        kept inside the interval: a root of ``force - desired_force`` (from the secant
        start) and a stationary point of the force (from the secant of its slope), for
        where the desired force lies beyond an interior extremum. The candidate (or grid
        point) of smallest force error wins. Exact for a force affine in the command, and
        converges in a few steps where it is rational or piecewise linear in it.
        ``outlined``: the same operations, each interval a call of one function (never
        inlined: CasADi writes its code once).
        """
        low, high = self.command_range
        if high <= low:
            return casadi.DM(low) + 0 * desired_force
        s, x, v, u = self.argument_symbols()
        force = self.equations(s, x, v, u)[1]
        slope = casadi.jacobian(force, u)
        force_at = casadi.Function("force_at", [s, x, v, u], [force, slope, casadi.jacobian(slope, u)])
        edges = np.linspace(low, high, INVERSE_INTERVALS + 1)
        at_edges = [force_at(state, stroke, velocity, edge) for edge in edges]
        best = casadi.DM(low) + 0 * desired_force
        best_error = casadi.fabs(at_edges[0][0] - desired_force)
        step = _interval_function(force_at, s.numel()) if outlined else None
        for a, b, edge_a, edge_b in zip(edges[:-1], edges[1:], at_edges[:-1], at_edges[1:]):
            terms = _edge_terms(desired_force, edge_a, edge_b)
            if step is None:
                best, best_error = _interval(force_at, state, stroke, velocity, desired_force, a, b, terms, best,
                                             best_error)
            else:
                best, best_error = step.call([state, stroke, velocity, desired_force, a, b, *terms, best,
                                              best_error], False, True)
        return best

    def inverse_command(self, state, stroke, velocity, desired_force, sample_time: float | None = None,
                        outlined: bool = False):
        """The command, as a CasADi expression, that gives ``desired_force`` (the body of :meth:`inverse_model`).

        This default is the command within ``command_range`` whose instantaneous force is
        nearest ``desired_force`` (a grid with safeguarded Newton steps); a model with an
        exact inverse overrides it, and :class:`~mrcontrol.dampers.CommandLag` inverts its
        inner damper's through this method and then its lag.

        Parameters
        ----------
        state : casadi.SX or casadi.MX
            Column vector of ``len(state_names)`` internal states.
        stroke, velocity : scalar CasADi expression or float
            Suspension deflection (m, extension positive) and its rate (m/s).
        desired_force : scalar CasADi expression or float
            The force wanted in tension, N.
        sample_time : float, optional
            The controller's sample time, s, for a model whose command acts through a lag
            (the others ignore it); ``None``: the steady state.
        outlined : bool
            The same operations with the repeated part a call of one function, never inlined
            (:meth:`inverse_model`).

        Returns
        -------
        casadi.SX or casadi.MX
            The command, within ``command_range``.

        Examples
        --------
        >>> from mrcontrol.dampers import VariableViscousDamper
        >>> damper = VariableViscousDamper(command_range=(0.0, 20000.0))
        >>> float(damper.inverse_command(casadi.DM(0, 1), 0.0, 0.1, 800.0))
        8000.0
        """
        return self._nearest_command(state, stroke, velocity, desired_force, outlined)

    def inverse_model(self, sample_time: float | None = None, outlined: bool = False) -> casadi.Function:
        """``casadi.Function("inverse_<name>", [state, stroke, velocity, desired_force], [command])``.

        The command within ``command_range`` whose instantaneous force at that state,
        stroke and velocity comes closest to the desired force: the desired force where
        it is reachable, the nearest reachable force where not. Built from CasADi
        operations only (a fixed grid plus safeguarded Newton refinement), so it can be
        embedded in a compiled closed loop.

        Parameters
        ----------
        sample_time : float, optional
            Only for models whose command reaches the force through a lag
            (:class:`~mrcontrol.dampers.CommandLag`): the controller's sample time, to
            ask for the command that reaches the wanted field level within one sample.
        outlined : bool
            The same operations (the same command to the bit), the generic model's intervals
            each a call of one function, never inlined where the model is called in an SX law:
            CasADi writes that function's C code once instead of once per interval (an
            exported law, :attr:`mrcontrol.controllers.ControlLaw.codegen`).

        Examples
        --------
        >>> from mrcontrol.dampers import IdealMRDamper
        >>> damper = IdealMRDamper(gain=1000.0, smoothing_velocity=0.01, command_range=(0.0, 2.0))
        >>> inverse = damper.inverse_model()
        >>> round(float(inverse([], 0.0, 0.1, 500.0)), 6)
        0.5
        >>> float(inverse([], 0.0, 0.1, 5000.0))       # out of reach: the nearest bound
        2.0
        """
        if sample_time is not None and not (math.isfinite(sample_time) and sample_time > 0):
            raise UserError(f"expected a positive number in s, got {sample_time!r}", parameter="sample_time")
        state, stroke, velocity, _ = self.argument_symbols()
        desired = casadi.SX.sym("desired_force")
        command = self.inverse_command(state, stroke, velocity, desired, sample_time, outlined)
        return casadi.Function(
            f"inverse_{self.name}", [state, stroke, velocity, desired], [command],
            ["state", "stroke", "velocity", "desired_force"], ["command"])
