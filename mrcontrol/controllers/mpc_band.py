"""The semi-active MPC's bounds on its moves: each MR damper's passive band over the horizon.

The first move is bounded by the band at the measured state, the later ones by the
static envelope at the stroke velocities the previous solution predicted for them
(:mod:`mrcontrol.controllers.mpc`, "Semi-active").
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from ..errors import UserError
from .base import INVERSE_MAPS, BuildContext
from .mpc_qp import MPCDesign

__all__ = ["band_bounds", "node_weights"]


def node_weights(horizon: int, shift: float) -> np.ndarray:
    """``W`` (``horizon`` by ``horizon + 1``) interpolating the previous solution's nodes
    ``0..N`` at the moves ``k + shift`` (``shift`` the sample time over the prediction
    step: those nodes were one sample ago), the last node held beyond the horizon.

    Examples
    --------
    >>> node_weights(2, 0.25).tolist()
    [[0.75, 0.25, 0.0], [0.0, 0.75, 0.25]]
    """
    weights = np.zeros((horizon, horizon + 1))
    for k in range(horizon):
        position = min(k + shift, horizon)
        below = min(int(math.floor(position)), horizon - 1)
        weights[k, below], weights[k, below + 1] = below + 1 - position, position - below
    return weights


def band_bounds(context: BuildContext, corners, previous_velocities, design: MPCDesign, force_max: float,
                outlined: bool = False):
    """The bounds of ``U`` (body forces, up) from each damper's passive band: at the
    measured state for the first move, from the static envelope at the previous
    solution's predicted stroke velocities for the later ones (module docstring).

    ``previous_velocities`` are the previous solution's predicted stroke velocities of
    ``corners`` at the nodes ``0..N`` (node-major); ``force_max`` stays an outer limit.
    Returns ``(lower, upper)``, CasADi column vectors in the order of ``U``. ``outlined``: the
    same, each envelope a call of one function (never inlined: CasADi writes its code once).
    """
    from ..dampers.band import instantaneous_band, passive_part, static_envelope

    horizon, count = design.horizon, design.forces
    weights = node_weights(horizon, context.sample_time / design.prediction_step)
    lower, upper = [[None] * count for _ in range(horizon)], [[None] * count for _ in range(horizon)]
    for c, corner in enumerate(corners):
        damper = context.actuators[corner]
        if damper is None:
            raise UserError(f"mpc: passivity = true needs an MR damper at corner '{corner}' (actuation = 'mr')")
        if context.force_map not in INVERSE_MAPS:
            raise UserError(f"mpc: passivity = true asks the damper for the force within its band: set "
                            f"force_map = 'inverse' or 'inverse_lag' (got '{context.force_map}')")
        stroke, velocity = context.stroke(corner)
        band_low, band_high = instantaneous_band(damper)(context.damper_state(corner), stroke, velocity)
        envelope = static_envelope(damper)
        nodes = ca.vertcat(*[previous_velocities[j * count + c] for j in range(horizon + 1)])
        predicted = ca.mtimes(ca.DM(weights), nodes)
        for k in range(horizon):
            if k == 0:
                low, high = passive_part(band_low, band_high, velocity)
            else:
                envelope_low, envelope_high = envelope.call([predicted[k]], False, outlined)
                low, high = passive_part(envelope_low, envelope_high, predicted[k])
            # tension F in [low, high] is the body force -F; force_max an outer limit
            lower[k][c] = ca.fmin(ca.fmax(-high, -force_max), force_max)
            upper[k][c] = ca.fmax(ca.fmin(-low, force_max), -force_max)
    return ca.vertcat(*[v for row in lower for v in row]), ca.vertcat(*[v for row in upper for v in row])
