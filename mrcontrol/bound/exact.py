"""The bound by multiple shooting with CasADi's exact Hessian: ``Opti`` and IPOPT.

The states at every sample are variables beside the commands (one shooting interval per
sample), the step is the evaluator's (:func:`~mrcontrol.bound.common.step_function`), the
model :func:`~mrcontrol.bound.common.smoothed` inside the NLP; the states start along the true
model's trajectory of the warm start. The default formulation; the reference the others are
tested against.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from ..errors import UserError
from .common import IPOPT_OPTIONS, Window, blocks, command_scaling, held, shooting_functions, trajectory
from .problem import BoundOptions

__all__ = ["solve_window"]


def _bound_commands(opti: ca.Opti, v, v_low: np.ndarray, v_high: np.ndarray) -> None:
    """Each scaled command row within its ``[v_low, v_high]`` (an infinite side left free)."""
    for i in range(len(v_low)):
        if np.isfinite(v_low[i]) and np.isfinite(v_high[i]):
            opti.subject_to(opti.bounded(v_low[i], v[i, :], v_high[i]))
        elif np.isfinite(v_low[i]):
            opti.subject_to(v[i, :] >= v_low[i])
        elif np.isfinite(v_high[i]):
            opti.subject_to(v[i, :] <= v_high[i])


def solve_window(window: Window, options: BoundOptions, compile: bool = False, stages: dict | None = None):
    """``(commands, states, stats)`` of one IPOPT solve over ``window`` (``compile`` and ``stages``
    do not apply: the exact Hessian's NLP is built on CasADi's virtual machine)."""
    loop, hold = window.loop, options.command_hold
    n_act, steps = window.commands.shape
    advance_map, signals_map, advance = shooting_functions(loop, steps, options.smoothing, options.solver_substeps,
                                                           window.parameters)
    block = blocks(steps, hold)
    n_blocks = int(block[-1]) + 1
    commands = held(window.commands, hold)
    table, parameters, start_state = window.table, window.parameters, window.start_state
    guess = trajectory(advance, start_state, commands[:, block], table, parameters)
    # scaled variables: the commands by command_scaling, the states in units of their largest
    # value along the warm start
    offset, span, v_low, v_high = command_scaling(commands, window.limits)
    state_scale = np.maximum(np.abs(guess).max(axis=1), 1e-6)
    opti = ca.Opti()
    xi = opti.variable(len(start_state), steps + 1)
    v = opti.variable(n_act, n_blocks)
    x = ca.diag(ca.DM(state_scale)) @ xi
    u = ca.repmat(ca.DM(offset), 1, steps) + ca.diag(ca.DM(span)) @ (v[:, block.tolist()] if hold > 1 else v)
    p = ca.repmat(ca.DM(parameters), 1, steps)
    if window.periodic:
        opti.subject_to(xi[:, -1] == xi[:, 0])
    else:
        opti.subject_to(xi[:, 0] == ca.DM(np.asarray(start_state) / state_scale))
    step = advance_map(x[:, :-1], u, ca.DM(table[:, :-1]), ca.DM(table[:, 1:]), p)
    opti.subject_to(xi[:, 1:] == ca.diag(ca.DM(1.0 / state_scale)) @ step)
    _bound_commands(opti, v, v_low, v_high)
    recorded = signals_map(x[:, :-1], u, ca.DM(table[:, :-1]), p)
    # the mean over the whole record (not the window): window costs add up to the run's
    opti.minimize(sum(weight * ca.sumsqr(recorded[row, :]) for row, weight in window.rows) / window.total_steps)
    opti.set_initial(xi, guess / state_scale[:, None])
    opti.set_initial(v, (commands - offset[:, None]) / span[:, None])
    opti.solver("ipopt", {"print_time": False}, {**IPOPT_OPTIONS, "max_iter": options.max_iterations})
    try:
        solution = opti.solve()
        stats = solution.stats()
        values, states = np.atleast_2d(solution.value(u)), solution.value(x)
    except RuntimeError:
        stats = opti.stats()
        if stats.get("return_status") not in ("Maximum_Iterations_Exceeded", "Solved_To_Acceptable_Level"):
            raise UserError(f"clairvoyant bound: IPOPT failed ({stats.get('return_status')}) on a window of "
                            f"{steps} samples") from None
        values, states = np.atleast_2d(opti.debug.value(u)), opti.debug.value(x)
    values = np.reshape(values, (n_act, steps))
    return values, np.reshape(states, (len(start_state), steps + 1)), stats
