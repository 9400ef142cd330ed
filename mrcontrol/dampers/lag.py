"""A damper whose command reaches it through a first-order lag (the current driver).

Seed 001 (Stutz & Rochinha 2011, Eq. 55, after Spencer et al. 1997): the voltage ``V``
given to the current driver reaches the damper's field-dependent parameters through
``tau psidot + psi = V``. :class:`CommandLag` wraps any damper whose command is ``psi``
and adds ``psi`` as its last internal state.

Examples
--------
>>> from mrcontrol.dampers import CommandLag, IdealMRDamper
>>> inner = IdealMRDamper(gain=1000.0, smoothing_velocity=0.01, command_range=(0.0, 2.0),
...                       command_name="voltage", command_unit="V")
>>> damper = CommandLag(inner=inner, time_constant=1 / 190)
>>> damper.state_names
('psi',)
>>> derivative, force = damper.function()([0.0], 0.0, 0.1, 1.0)
>>> float(derivative[0]), float(force)
(190.0, 0.0)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi
import numpy as np

from ..errors import UserError
from .base import Damper

__all__ = ["CommandLag"]


@dataclass(frozen=True, kw_only=True)
class CommandLag(Damper):
    """``inner`` driven through ``time_constant * psidot + psi = command``.

    Parameters
    ----------
    inner : Damper
        The damper that responds to ``psi`` (its command range is the lag's).
    time_constant : float
        ``tau`` (s).
    name : str
        Identifier of the combined model.
    """

    inner: Damper
    time_constant: float
    name: str = "command_lag"

    def __post_init__(self):
        # a CasADi symbol is allowed: mrcontrol.identify builds the model with symbolic parameters
        if isinstance(self.time_constant, (casadi.SX, casadi.MX)):
            return
        if not (math.isfinite(self.time_constant) and self.time_constant > 0):
            raise UserError(f"expected a positive number in s, got {self.time_constant!r}", parameter="time_constant")

    @property
    def state_names(self) -> tuple[str, ...]:
        """The inner damper's states, then ``psi``."""
        return (*self.inner.state_names, "psi")

    @property
    def command_name(self) -> str:
        """The inner damper's command name (the driver's input)."""
        return self.inner.command_name

    @property
    def command_unit(self) -> str:
        """The inner damper's command unit."""
        return self.inner.command_unit

    @property
    def command_range(self) -> tuple[float, float]:
        """The inner damper's command range."""
        return self.inner.command_range

    def initial_state(self) -> np.ndarray:
        """The inner damper's initial state, and ``psi`` at the lowest command."""
        return np.append(self.inner.initial_state(), self.command_range[0])

    def _split(self, state):
        """``(inner state, psi)`` as CasADi column vector and scalar."""
        state = casadi.vec(state)
        count = len(self.inner.state_names)
        return state[0:count, 0], state[count, 0]

    def _equations(self, state, stroke, velocity, command):
        inner_state, psi = self._split(state)
        inner_rate, force = self.inner.equations(inner_state, stroke, velocity, psi)
        return casadi.vertcat(inner_rate, (command - psi) / self.time_constant), force

    def state_sampling_ranges(self, max_stroke, max_velocity):
        """The inner damper's ranges, and ``psi`` over the command range."""
        return [*self.inner.state_sampling_ranges(max_stroke, max_velocity), self.command_range]

    def state_limits(self):
        """The inner damper's, and ``psi`` within the command range (a first-order lag of it)."""
        return [*self.inner.state_limits(), tuple(map(float, self.command_range))]

    def inverse_command(self, state, stroke, velocity, desired_force, sample_time: float | None = None,
                        outlined: bool = False):
        """Invert the force for ``psi``, then map that ``psi`` to the command that reaches it.

        Without ``sample_time``: the command is the wanted ``psi`` itself (the lag's
        steady state). With it: the command that brings ``psi`` from its present value
        to the wanted one in one sample, ``psi + (psi* - psi) / (1 - exp(-T / tau))``.
        Either is saturated to the command range.
        """
        inner_state, psi = self._split(state)
        wanted = self.inner.inverse_command(inner_state, stroke, velocity, desired_force, None, outlined)
        if sample_time is None:
            return self.saturate(wanted)
        return self.saturate(psi + (wanted - psi) / (1.0 - math.exp(-sample_time / self.time_constant)))
