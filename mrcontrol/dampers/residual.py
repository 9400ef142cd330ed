"""A grey-box damper: a physical model plus a small learned residual of its force.

``F = F_physical(state, x, v, u) + s (w2 . tanh(W1 (f - m) / d + b1) + b2)``, where ``f`` are the
network's inputs — the stroke ``x``, the stroke velocity ``v``, the command ``u`` the physical model
sees and any of its internal states (the Bouc-Wen variable ``h``, the internal displacement ``y``) —
each held within the range it was fitted on and standardised by ``m`` and ``d`` (the fitting samples'
mean and spread), ``W1, b1`` a hidden layer of ``tanh`` units, ``w2, b2`` the output layer and ``s``
the force scale (N). The residual adds no state:
the physical model's dynamics are kept as they are, so its sub-step, its state limits and its
inverse model still hold, and the whole is CasADi operations, so that it runs inside the compiled
closed loop and the generic inverse model (:meth:`~mrcontrol.dampers.Damper.inverse_command`). Its
force is bounded: ``|F - F_physical| <= s (sum |w2| + |b2|)`` whatever the inputs (the ``tanh`` units
saturate), and beyond the range of each input it was fitted on it is that of the range's edge: it
does not extrapolate.

Behind a current driver the residual sits inside the lag (``CommandLag(ResidualNetwork(...))``): the
command it reads is the lagged ``psi``, as the physical model's is. Fitted by ``mrcontrol identify
--residual N`` (:mod:`mrcontrol.identify.residual`); docs/dampers.md.

Examples
--------
>>> from mrcontrol.dampers import PassiveDamper, ResidualNetwork
>>> damper = ResidualNetwork(inner=PassiveDamper(coefficient=1000.0), inputs=("velocity",), input_mean=(0.0,),
...                          input_scale=(0.1,), input_low=(-0.5,), input_high=(0.5,), hidden_weights=(1.0,),
...                          hidden_bias=(0.0,), output_weights=(2.0,), output_bias=0.0, output_scale=10.0)
>>> _, force = damper.function()(damper.initial_state(), 0.0, 0.1, 0.0)
>>> round(float(force), 6) == round(1000.0 * 0.1 + 10.0 * 2.0 * float(np.tanh(1.0)), 6)
True
>>> _, force = damper.function()(damper.initial_state(), 0.0, 0.9, 0.0)   # beyond the fitted 0.5 m/s
>>> round(float(force), 6) == round(1000.0 * 0.9 + 10.0 * 2.0 * float(np.tanh(5.0)), 6)
True
>>> damper.residual_bound()
20.0
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import casadi
import numpy as np

from ..errors import UserError
from .base import Damper
from .lag import CommandLag

__all__ = ["INPUTS", "ResidualNetwork", "grey_box", "physical_part"]

#: the inputs every residual can read, besides the inner model's states
INPUTS = ("stroke", "velocity", "command")


@dataclass(frozen=True, kw_only=True)
class ResidualNetwork(Damper):
    """``inner``'s force plus a one-hidden-layer ``tanh`` network of its inputs (module docstring).

    Parameters
    ----------
    inner : Damper
        The physical model.
    inputs : tuple of str
        The network's inputs: ``stroke`` (m), ``velocity`` (m/s), ``command`` (the inner model's
        command unit) or a name of ``inner.state_names`` (its own unit).
    input_mean, input_scale : tuple of float
        The standardisation of each input, in its unit (``input_scale`` positive).
    input_low, input_high : tuple of float
        The range each input is held within (the range it was fitted on), in its unit.
    hidden_weights : tuple of float
        ``W1``, ``hidden x inputs`` values row by row (one row per hidden unit).
    hidden_bias, output_weights : tuple of float
        ``b1`` and ``w2``, one per hidden unit.
    output_bias : float
        ``b2``.
    output_scale : float
        ``s``, N.
    name : str
        Identifier of the combined model.
    """

    inner: Damper
    inputs: tuple[str, ...]
    input_mean: tuple[float, ...]
    input_scale: tuple[float, ...]
    input_low: tuple[float, ...]
    input_high: tuple[float, ...]
    hidden_weights: tuple[float, ...]
    hidden_bias: tuple[float, ...]
    output_weights: tuple[float, ...]
    output_bias: float
    output_scale: float
    name: str = "grey_box"

    def __post_init__(self):
        known = (*INPUTS, *self.inner.state_names)
        unknown = [name for name in self.inputs if name not in known]
        if not self.inputs or unknown:
            raise UserError(f"expected a list of inputs among {', '.join(known)}, got {list(self.inputs)!r}",
                            parameter="network.inputs")
        count, hidden = len(self.inputs), len(self.hidden_bias)
        sizes = {"network.input_mean": (self.input_mean, count), "network.input_scale": (self.input_scale, count),
                 "network.input_low": (self.input_low, count), "network.input_high": (self.input_high, count),
                 "network.hidden_weights": (self.hidden_weights, hidden * count),
                 "network.output_weights": (self.output_weights, hidden)}
        for key, (values, size) in sizes.items():
            if len(values) != size:
                raise UserError(f"expected {size} numbers ({count} inputs, {hidden} hidden units), got {len(values)}",
                                parameter=key)
        values = (*self.input_mean, *self.input_scale, *self.input_low, *self.input_high, *self.hidden_weights,
                  *self.hidden_bias, *self.output_weights, self.output_bias, self.output_scale)
        if hidden == 0 or not all(math.isfinite(v) for v in values):
            raise UserError("expected finite numbers and at least one hidden unit", parameter="network")
        if min(self.input_scale) <= 0 or self.output_scale <= 0:
            raise UserError("expected positive scales", parameter="network.input_scale")
        if any(low > high for low, high in zip(self.input_low, self.input_high)):
            raise UserError("expected each input_low at most its input_high", parameter="network.input_high")

    @property
    def state_names(self) -> tuple[str, ...]:
        """The inner damper's states (the residual has none)."""
        return self.inner.state_names

    @property
    def command_name(self) -> str:
        """The inner damper's command name."""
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
        """The inner damper's."""
        return self.inner.initial_state()

    def state_limits(self):
        """The inner damper's."""
        return self.inner.state_limits()

    def state_sampling_ranges(self, max_stroke, max_velocity):
        """The inner damper's."""
        return self.inner.state_sampling_ranges(max_stroke, max_velocity)

    def residual(self, state, stroke, velocity, command):
        """The learned part of the force, N (a CasADi expression)."""
        state = casadi.vec(state)
        values = {"stroke": stroke, "velocity": velocity, "command": command}
        values.update({name: state[i] for i, name in enumerate(self.inner.state_names)})
        features = casadi.vertcat(*[(casadi.fmin(casadi.fmax(values[name], low), high) - mean) / scale
                                    for name, mean, scale, low, high in zip(self.inputs, self.input_mean,
                                                                            self.input_scale, self.input_low,
                                                                            self.input_high)])
        weights = casadi.DM(np.reshape(self.hidden_weights, (len(self.hidden_bias), len(self.inputs))))
        hidden = casadi.tanh(casadi.mtimes(weights, features) + casadi.DM(self.hidden_bias))
        return self.output_scale * (casadi.dot(casadi.DM(self.output_weights), hidden) + self.output_bias)

    def residual_bound(self) -> float:
        """The largest force the residual can add, N: ``s (sum |w2| + |b2|)``."""
        return float(self.output_scale * (np.sum(np.abs(self.output_weights)) + abs(self.output_bias)))

    def _equations(self, state, stroke, velocity, command):
        rate, force = self.inner.equations(state, stroke, velocity, command)
        return rate, force + self.residual(state, stroke, velocity, command)


def physical_part(damper: Damper) -> Damper:
    """The model a residual reads and adds to: inside a current driver's lag, the lag's inner damper."""
    return damper.inner if isinstance(damper, CommandLag) else damper


def grey_box(physical: Damper, network: ResidualNetwork) -> Damper:
    """``physical`` with ``network`` (built on :func:`physical_part` of it) in place of its physical part:
    the network itself, or behind the physical model's lag."""
    if isinstance(physical, CommandLag):
        return dataclasses.replace(physical, inner=network, name="grey_box")
    return network
