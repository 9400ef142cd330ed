"""The phenomenological damper models: passive, Bingham, Bouc-Wen, modified Bouc-Wen, ideal MR
(and the variable viscous damper of the skyhook literature).

Each is written once, in CasADi operations, with the symbols of the paper it comes from
(seed 002, Sosthene et al. 2018, Eqs. 1-7; seed 001, Stutz & Rochinha 2011, Eqs. 51-55;
seed 003, Darus 2009, the ideal MR damper). The parameter files in ``models/dampers/``
cite the source of every value. Signs follow docs/conventions.md: positive stroke is
extension, positive force resists it.

Examples
--------
>>> from mrcontrol.dampers import BinghamDamper
>>> damper = BinghamDamper(c0a=5000.0, fca=0.0, fcb=446.7, f0=-95.0, smoothing_velocity=0.01,
...                        command_range=(0.0, 2.25))
>>> round(float(damper.function()([], 0.0, 0.1, 1.5)[1]), 1)
1075.0
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import casadi
import numpy as np

from .base import Damper, parameter, safe_ratio, smooth_sign

__all__ = ["BinghamDamper", "BoucWenDamper", "IdealMRDamper", "ModifiedBoucWenDamper", "PassiveDamper",
           "VariableViscousDamper"]


def _bouc_wen_rate(relative_velocity, h, gamma: float, beta: float, a: float, n: float):
    """Bouc-Wen evolution ``-gamma |v| h |h|^(n-1) - beta v |h|^n + A v`` (seed 002 Eq. 3 and 5)."""
    magnitude = casadi.fabs(h)
    return (-gamma * casadi.fabs(relative_velocity) * h * magnitude ** (n - 1)
            - beta * relative_velocity * magnitude ** n + a * relative_velocity)


def _bouc_wen_bound(gamma: float, beta: float, a: float, n: float) -> float:
    """The bound ``(A / (beta + gamma))^(1/n)`` a Bouc-Wen variable approaches from rest."""
    return (a / (beta + gamma)) ** (1.0 / n) if beta + gamma > 0 else 1.0


def _bouc_wen_limits(gamma: float, beta: float, a: float, n: float) -> tuple[float, float]:
    """The invariant range of a Bouc-Wen variable: ``+-(A / (beta + gamma))^(1/n)`` when ``gamma > 0``
    (at its edge ``hdot = v (A - (beta + gamma) |h|^n) = 0`` as the stroke velocity ``v`` pushes
    outwards and ``hdot = v (A - (beta - gamma) |h|^n)`` points inwards as it pulls back); without
    ``gamma`` the variable can overshoot it (``(-inf, inf)``)."""
    if gamma > 0 and beta + gamma > 0:
        bound = _bouc_wen_bound(gamma, beta, a, n)
        return (-bound, bound)
    return (-np.inf, np.inf)


@dataclass(frozen=True, kw_only=True)
class PassiveDamper(Damper):
    """Linear viscous damper ``F = c v``; it takes no command (its range is ``(0, 0)``).

    Examples
    --------
    >>> damper = PassiveDamper(coefficient=1560.0)
    >>> float(damper.function()([], 0.0, -0.1, 0.0)[1])
    -156.0
    """

    coefficient: float = parameter("N s/m", "nonnegative")
    name: str = "passive"
    state_names: ClassVar[tuple[str, ...]] = ()
    command_name: ClassVar[str] = "none"
    command_unit: ClassVar[str] = "-"
    command_range: ClassVar[tuple[float, float]] = (0.0, 0.0)

    def _equations(self, state, stroke, velocity, command):
        return 0 * state, self.coefficient * velocity


@dataclass(frozen=True, kw_only=True)
class BinghamDamper(Damper):
    """Bingham model, seed 002 Eq. (1): ``F = c0 v + fc sgn(v) + f0``.

    The field dependence is linear in the command (as in seed 002 Eq. 7):
    ``c0 = c0a + c0b u``, ``fc = fca + fcb u``; ``sgn`` is smoothed as
    ``tanh(v / smoothing_velocity)``.
    """

    c0a: float = parameter("N s/m", "nonnegative")
    c0b: float = parameter("N s/(m {command})", "nonnegative", default=0.0)
    fca: float = parameter("N", "nonnegative")
    fcb: float = parameter("N/{command}", "nonnegative")
    f0: float = parameter("N", "number", default=0.0)
    smoothing_velocity: float = parameter("m/s")
    command_range: tuple[float, float]
    command_name: str = "voltage"
    command_unit: str = "V"
    name: str = "bingham"
    state_names: ClassVar[tuple[str, ...]] = ()

    def _equations(self, state, stroke, velocity, command):
        damping = self.c0a + self.c0b * command
        friction = self.fca + self.fcb * command
        return 0 * state, damping * velocity + friction * smooth_sign(velocity, self.smoothing_velocity) + self.f0


@dataclass(frozen=True, kw_only=True)
class BoucWenDamper(Damper):
    """Bouc-Wen model, seed 002 Eqs. (2)-(3).

    ``F = c0 v + k0 (x - x0) + alpha z``,
    ``zdot = -gamma |v| z |z|^(n-1) - beta v |z|^n + A v``, with ``c0 = c0a + c0b u`` and
    ``alpha = alpha_a + alpha_b u`` (linear field dependence, as seed 002 Eq. 7).
    """

    c0a: float = parameter("N s/m", "nonnegative")
    c0b: float = parameter("N s/(m {command})", "nonnegative", default=0.0)
    k0: float = parameter("N/m", "nonnegative")
    x0: float = parameter("m", "number", default=0.0)
    alpha_a: float = parameter("N/m", "nonnegative")
    alpha_b: float = parameter("N/(m {command})", "nonnegative")
    gamma: float = parameter("m^-2", "nonnegative")
    beta: float = parameter("m^-2", "nonnegative")
    A: float = parameter("", "positive")
    n: float = parameter("", "exponent")
    command_range: tuple[float, float]
    command_name: str = "voltage"
    command_unit: str = "V"
    name: str = "bouc_wen"
    state_names: ClassVar[tuple[str, ...]] = ("z",)

    def _equations(self, state, stroke, velocity, command):
        z = state[0]
        force = ((self.c0a + self.c0b * command) * velocity + self.k0 * (stroke - self.x0)
                 + (self.alpha_a + self.alpha_b * command) * z)
        return _bouc_wen_rate(velocity, z, self.gamma, self.beta, self.A, self.n), force

    def state_sampling_ranges(self, max_stroke, max_velocity):
        """``z`` within the bound it approaches from rest, ``+-(A / (beta + gamma))^(1/n)``."""
        bound = _bouc_wen_bound(self.gamma, self.beta, self.A, self.n)
        return [(-bound, bound)]

    def state_limits(self):
        return [_bouc_wen_limits(self.gamma, self.beta, self.A, self.n)]


@dataclass(frozen=True, kw_only=True)
class ModifiedBoucWenDamper(Damper):
    """Modified Bouc-Wen model of Spencer et al. (1997), as in seeds 001 and 002.

    ``F = s (c1 ydot + k1 (x - x0) + f0)``,
    ``ydot = (alpha h + c0 xdot + k0 (x - y)) / (c0 + c1)``,
    ``hdot = -gamma |xdot - ydot| h |h|^(n-1) - beta (xdot - ydot) |h|^n + A (xdot - ydot)``,
    with ``c1 = c1a + c1b u``, ``c0 = c0a + c0b u``, ``alpha = alpha_a + alpha_b u`` and
    ``s`` the ``force_scale`` (seed 001 scales Lai & Liao's damper by 0.2).

    The command ``u`` is the current (Shen et al. 2005, seed 002) or, behind a
    :class:`~mrcontrol.dampers.CommandLag`, the filtered voltage ``psi`` of Lai & Liao
    (2002, seed 001). States: ``y`` (internal displacement, m) and ``h`` (the hysteretic
    variable, ``z`` in seed 002, m). ``k1 (x - x0) + f0`` is the static
    (accumulator) force: :meth:`static_force` gives its value at zero stroke.
    """

    c0a: float = parameter("N s/m", "positive")
    c0b: float = parameter("N s/(m {command})", "nonnegative", default=0.0)
    c1a: float = parameter("N s/m", "positive")
    c1b: float = parameter("N s/(m {command})", "nonnegative")
    alpha_a: float = parameter("N/m", "nonnegative")
    alpha_b: float = parameter("N/(m {command})", "nonnegative")
    k0: float = parameter("N/m", "nonnegative")
    k1: float = parameter("N/m", "nonnegative")
    x0: float = parameter("m", "number", default=0.0)
    f0: float = parameter("N", "number", default=0.0)
    gamma: float = parameter("m^-2", "nonnegative")
    beta: float = parameter("m^-2", "nonnegative")
    A: float = parameter("", "positive")
    n: float = parameter("", "exponent")
    force_scale: float = parameter("", "positive", default=1.0)
    command_range: tuple[float, float]
    command_name: str = "current"
    command_unit: str = "A"
    name: str = "modified_bouc_wen_current"
    state_names: ClassVar[tuple[str, ...]] = ("y", "h")

    def _equations(self, state, stroke, velocity, command):
        y, h = state[0], state[1]
        c0 = self.c0a + self.c0b * command
        c1 = self.c1a + self.c1b * command
        alpha = self.alpha_a + self.alpha_b * command
        y_rate = (alpha * h + c0 * velocity + self.k0 * (stroke - y)) / (c0 + c1)
        h_rate = _bouc_wen_rate(velocity - y_rate, h, self.gamma, self.beta, self.A, self.n)
        force = self.force_scale * (c1 * y_rate + self.k1 * (stroke - self.x0) + self.f0)
        return casadi.vertcat(y_rate, h_rate), force

    def state_sampling_ranges(self, max_stroke, max_velocity):
        """``y`` within the stroke, ``h`` within the bound it approaches from rest."""
        bound = _bouc_wen_bound(self.gamma, self.beta, self.A, self.n)
        return [(-max_stroke, max_stroke), (-bound, bound)]

    def state_limits(self):
        return [(-np.inf, np.inf), _bouc_wen_limits(self.gamma, self.beta, self.A, self.n)]


@dataclass(frozen=True, kw_only=True)
class IdealMRDamper(Damper):
    """Ideal MR damper of seed 003: ``F = a i sgn(v)``, sgn smoothed as ``tanh(v / v_s)``.

    Seed 003 writes ``F = a i``; its Fig. 19 (the ideal force-velocity envelope, in the
    first and third quadrants only) shows the force takes the sign of the stroke
    velocity, i.e. always resists the motion. Near ``v = 0`` the smoothing makes it a
    viscous damper of slope ``a i / v_s``.
    """

    gain: float = parameter("N/{command}")
    smoothing_velocity: float = parameter("m/s")
    command_range: tuple[float, float]
    command_name: str = "current"
    command_unit: str = "A"
    name: str = "ideal_mr"
    state_names: ClassVar[tuple[str, ...]] = ()

    def _equations(self, state, stroke, velocity, command):
        return 0 * state, self.gain * command * smooth_sign(velocity, self.smoothing_velocity)


@dataclass(frozen=True, kw_only=True)
class VariableViscousDamper(Damper):
    """Linear damper whose command is its coefficient: ``F = c v``, ``c`` in ``command_range``.

    The idealised semi-active damper of the skyhook literature (Karnopp et al. 1974;
    seed 004, Eqs. 3-6): it can set any viscous coefficient between its off-state
    ``c_min`` and ``c_max`` at once, and so produce any force of the sign of the stroke
    velocity up to ``c_max |v|``. Its inverse model is exact: ``c = F / v`` clipped to the range.

    Examples
    --------
    >>> damper = VariableViscousDamper(command_range=(0.0, 20000.0))
    >>> float(damper.function()([], 0.0, 0.1, 5000.0)[1])
    500.0
    >>> inverse = damper.inverse_model()
    >>> float(inverse([], 0.0, 0.1, 800.0)), float(inverse([], 0.0, 0.1, -800.0))
    (8000.0, 0.0)
    """

    command_range: tuple[float, float]
    command_name: str = "coefficient"
    command_unit: str = "N s/m"
    name: str = "variable_viscous"
    state_names: ClassVar[tuple[str, ...]] = ()

    def _equations(self, state, stroke, velocity, command):
        return 0 * state, command * velocity

    def inverse_command(self, state, stroke, velocity, desired_force, sample_time: float | None = None,
                        outlined: bool = False):
        """The exact inverse, ``c = F / v`` clipped to the command range (the lowest at ``v = 0``;
        nothing repeats in it: ``outlined`` changes nothing)."""
        return self.saturate(safe_ratio(desired_force, velocity))
