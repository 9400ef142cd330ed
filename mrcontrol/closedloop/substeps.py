"""The RK4 sub-steps of a closed loop: the first guess, and the check along every run.

A run starts with :func:`default_substeps`: ``rate * h <= 2.5`` for the fastest element at
stroke velocities up to :data:`ASSUMED_STROKE_VELOCITY`. Every run records a bound of each
damper's state-Jacobian spectral radius (:func:`rate_checks`); :func:`needed_substeps`
checks ``rate * h`` at every sample (:func:`rates_along`) against RK4's stability limit,
and the loop runs a stretch again with the sub-step that holds it (docs/closedloop.md).
The functions take the :class:`~mrcontrol.closedloop.ClosedLoop` they check.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

if TYPE_CHECKING:  # pragma: no cover - types only: closedloop imports this module
    from .loop import ClosedLoop

__all__ = ["ASSUMED_STROKE_VELOCITY", "COUPLING_STABLE_RATE_STEP", "RK4_STABILITY", "STABLE_RATE_STEP",
           "SUBSTEP_GROWTH", "SUBSTEP_TRIES", "UNSTABLE_SAMPLES", "default_substeps", "needed_substeps", "rate_checks",
           "rates_along"]

#: the largest ``rate * h`` the default sub-step allows (RK4 is stable up to 2.78)
STABLE_RATE_STEP = 2.5
#: RK4's stability limit on the negative real axis (the root of 1 - x + x^2/2 - x^3/6 + x^4/24 = 1)
RK4_STABILITY = 2.785
#: the largest ``rate * h`` of the dampers' coupling with the vehicle the exponential integrator's
#: first sub-step allows: the coupling is explicit, its amplification on a viscous coupling
#: ``1 - x + x^2/2`` (Heun's), stable up to 2 (mrcontrol.closedloop.exponential)
COUPLING_STABLE_RATE_STEP = 1.8

#: the stroke velocity (m/s) a run's first sub-step is chosen for; a run whose dampers then
#: pass RK4's stability limit along the run is run again with the sub-step that holds it
ASSUMED_STROKE_VELOCITY = 1.0
#: the samples in a row at which ``rate * h`` may pass RK4's stability limit: an excursion of
#: a few samples is damped by the samples around it. Measured (docs/closedloop.md): the
#: benchmark design passes the limit over one stretch of 6 samples at its default sub-step and
#: its indices are within 5e-6 of 48 sub-steps'; the fast bump of tests/data at 2 sub-steps
#: passes it over stretches of 26 samples and diverges.
UNSTABLE_SAMPLES = 8
#: the runs of one simulation before the sub-step is given up on, and the most a rerun
#: multiplies the sub-steps by
SUBSTEP_TRIES = 6
SUBSTEP_GROWTH = 4


def _longest_stretch(mask: np.ndarray) -> int:
    """The most consecutive true entries of ``mask``.

    >>> _longest_stretch(np.array([0, 1, 1, 0, 1, 1, 1, 0], bool))
    3
    """
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(np.int8), [0]])))
    return int((edges[1::2] - edges[::2]).max()) if edges.size else 0


def default_substeps(loop: ClosedLoop) -> int:
    """The first sub-step of a run: ``rate * h <= 2.5`` (:data:`STABLE_RATE_STEP`) for the
    fastest element with stroke velocities up to :data:`ASSUMED_STROKE_VELOCITY`: each
    damper's internal dynamics over its working range, and the vehicle with its dampers
    linearised at rest at every command (a stateless damper's smoothed sign is a steep
    viscous slope there).

    With the exponential integrator (``loop.integrator``) the vehicle's own modes are integrated
    exactly and do not count, nor do the dampers' damping diagonals: the linearisation less the
    vehicle's state matrix and those diagonals (the rest of the dampers' dynamics and their coupling
    with the vehicle, which the splitting treats explicitly) is held to ``rate * h <=``
    :data:`COUPLING_STABLE_RATE_STEP`."""
    exponential = loop.integrator == "exponential"
    rates = [model.fastest_rate(max_velocity=ASSUMED_STROKE_VELOCITY, explicit=exponential)
             for model in loop.dampers.values()]
    rates_function, _ = loop.equations()
    state = ca.SX.sym("state", rates_function.size1_in(0))
    command = ca.SX.sym("command", rates_function.size1_in(1))
    jacobian = ca.Function("jacobian", [state, command], [ca.jacobian(rates_function(
        state, command, np.zeros(rates_function.size1_in(2)), loop.parameters()), state)])
    n = loop.plant.nstates
    for corner in loop.command_limits():
        matrix = np.asarray(jacobian(loop.initial_state()[: state.numel()],
                                     np.nan_to_num(corner, posinf=0.0, neginf=0.0)))
        if exponential:   # the vehicle is advanced exactly: only the dampers and their coupling count
            matrix[:n, :n] -= np.asarray(loop.plant.A, float)
            damping = np.arange(n, len(matrix))   # and the dampers' damping diagonal
            matrix[damping, damping] -= np.minimum(matrix[damping, damping], 0.0)
            scale = STABLE_RATE_STEP / COUPLING_STABLE_RATE_STEP
        else:
            scale = 1.0
        rates.append(scale * float(np.abs(np.linalg.eigvals(matrix)).max()) if matrix.size else 0.0)
    return max(1, math.ceil(loop.sample_time * max(rates) / STABLE_RATE_STEP))


def rate_checks(loop: ClosedLoop) -> list[tuple[str, ca.Function, ca.Function, list[int]]]:
    """For each damper with internal states: its site, the Jacobian of its state derivative
    with respect to its state and a bound of that Jacobian's spectral radius (its largest
    absolute row sum), as functions of ``[state; stroke; velocity; command]``, and the rows
    of the recorded signals that hold those. With the exponential integrator the Jacobian is
    the part its sub-step treats explicitly: less its damping diagonal
    (:mod:`mrcontrol.closedloop.exponential`)."""
    checks = []
    for site, model in loop.actuator_models.items():
        if model is None or not model.state_names:
            continue
        state, stroke, velocity, command = model.argument_symbols()
        arguments = ca.vertcat(state, stroke, velocity, command)
        matrix = model.state_jacobian(state, stroke, velocity, command, explicit=loop.integrator == "exponential")
        jacobian = ca.Function("jacobian", [arguments], [ca.vec(matrix)])
        bound = ca.Function("rate_bound", [arguments], [ca.mmax(ca.sum2(ca.fabs(matrix)))])
        _, stroke_name, velocity_name = loop.sites[site]
        names = [loop.vehicle.signal(site, f"damper_{name}") for name in model.state_names]
        names += [stroke_name, velocity_name, loop.vehicle.signal(site, "command")]
        checks.append((site, jacobian, bound, [loop.signal_names.index(name) for name in names]))
    return checks


def rates_along(loop: ClosedLoop, recorded: np.ndarray, floor: float = 0.0) -> np.ndarray:
    """The fastest damper dynamics (1/s) at each recorded sample: the largest modulus of the
    eigenvalues of the dampers' state Jacobians there (``recorded``: signals x samples); ``inf`` where a
    Jacobian is not finite.

    Each run records a bound of that modulus (``<site>_damper_rate_bound``, the largest
    absolute row sum of the Jacobian); where the bound is at most ``floor`` it is given
    instead (it is then at most ``floor`` too): the eigenvalues are computed where they matter.
    """
    rates = np.zeros(recorded.shape[1])
    for site, jacobian, _, rows in loop.rate_checks:
        found = recorded[loop.signal_names.index(loop.vehicle.signal(site, "damper_rate_bound"))].copy()
        fast = np.flatnonzero(found > floor)
        count = len(rows) - 3
        for start in range(0, len(fast), 4096):
            chosen = fast[start: start + 4096]
            values = np.asarray(jacobian.map(len(chosen))(recorded[np.ix_(np.asarray(rows), chosen)]))
            values = values.T.reshape(-1, count, count).transpose(0, 2, 1)  # CasADi's column-major blocks
            # a Jacobian that overflowed (a state blowing up before the run's samples do) is as fast as it gets
            finite = np.isfinite(values).all(axis=(1, 2))
            moduli = np.full(len(chosen), np.inf)
            if finite.any():
                moduli[finite] = np.abs(np.linalg.eigvals(values[finite])).max(axis=1)
            found[chosen] = moduli
        rates = np.maximum(rates, found)
    return rates


def needed_substeps(loop: ClosedLoop, block: np.ndarray, substeps: int) -> tuple[int, bool, str]:
    """The sub-steps ``block`` (signals x samples, run with ``substeps``) calls for, whether it
    diverged, and why: ``rate * h`` checked at every sample (:func:`rates_along`) against RK4's
    stability limit, passed over more than :data:`UNSTABLE_SAMPLES` samples in a row."""
    finite = np.isfinite(block).all(axis=0)
    diverged = not finite.all()
    h = loop.sample_time / substeps
    # what a run reached after it began to diverge is no guide: its samples before that
    rates = rates_along(loop, block[:, : int(np.argmin(finite)) if diverged else None], RK4_STABILITY / h)
    rate = float(rates.max()) if rates.size else 0.0
    stretch = _longest_stretch(rates * h > RK4_STABILITY)
    if stretch <= UNSTABLE_SAMPLES:
        needed = substeps
    elif math.isfinite(rate):
        needed = math.ceil(loop.sample_time * rate / STABLE_RATE_STEP)
    else:   # an overflowing Jacobian: as many more as a rerun may take
        needed = SUBSTEP_GROWTH * substeps
    if diverged:
        return min(max(needed, 2 * substeps), SUBSTEP_GROWTH * substeps), True, "it diverged"
    why = (f"the damper's rate times the sub-step passed RK4's stability limit {RK4_STABILITY} over {stretch} "
           f"samples in a row (up to {rate * h:.3g})")
    return min(needed, SUBSTEP_GROWTH * substeps), False, why
