"""Solving a bound: the command sequence that minimises the objective on a known road, window by window.

:func:`solve_bound` checks the request, solves the record at once or in overlapping windows
(each window starts from the state the previous one reached at its start and keeps its commands
up to the next window's start; the windowed sequence is a feasible one, so its cost is an upper
bound of the full solve's) with the formulation the options name, and gives the true model's
objective on the commands found.
"""

from __future__ import annotations

import time as clock
from dataclasses import dataclass

import numpy as np

from ..closedloop import ClosedLoop
from ..errors import UserError
from ..execution import say_doing
from . import ddp, exact, single, structured
from .common import Window, limits_of, smoothed, step_function, trajectory, warm_start
from .problem import HESSIANS, SHOOTINGS, BoundOptions, objective_rows

__all__ = ["BoundSolution", "solve_bound", "solve_window"]


@dataclass(frozen=True)
class BoundSolution:
    """The solved command sequence.

    Attributes
    ----------
    commands : ndarray
        ``(actuators, samples)``: the command at each sample.
    objective : float
        The objective of the true model on ``commands`` (the evaluator's replay gives the same).
    status : str
        The solver's return status (of the last window; L-BFGS-B's success is said as IPOPT's).
    iterations : int
        Solver iterations, summed over the windows.
    seconds : float
        Wall time of building and solving.
    model_objective : float
        The objective the NLP reached on its own (smoothed, :func:`~mrcontrol.bound.smoothed`) model,
        summed over the windows' kept samples; ``objective`` is the true model's on the same commands.
    """

    commands: np.ndarray
    objective: float
    status: str
    iterations: int
    seconds: float
    model_objective: float = float("nan")


#: each formulation's ``solve_window(window, options, compile, stages)``
_FORMULATIONS = {"exact": exact.solve_window, "structured": structured.solve_window, "single": single.solve_window,
                 "ddp": ddp.solve_window}


def solve_window(window: Window, options: BoundOptions, compile: bool = False, stages: dict | None = None):
    """``(commands, states or None, stats)`` of one solve of ``window`` by the formulation the options
    name: single shooting, box-constrained iLQR, or multiple shooting with the exact Hessian or the
    structured NLP."""
    if options.shooting in ("single", "ddp"):
        formulation = _FORMULATIONS[options.shooting]
    else:
        formulation = _FORMULATIONS["exact" if options.hessian == "exact" else "structured"]
    return formulation(window, options, compile, stages)


def _checked(options: BoundOptions, periodic: bool) -> None:
    """The options that :class:`BoundOptions` does not check alone."""
    if options.shooting not in SHOOTINGS:
        raise UserError(f"clairvoyant bound: shooting {options.shooting!r}: expected one of {', '.join(SHOOTINGS)}")
    if periodic and options.shooting != "multiple":
        raise UserError("clairvoyant bound: the periodic optimum (the frequency benchmark) needs shooting = "
                        "'multiple': its start state is a variable")
    if options.hessian not in HESSIANS:
        raise UserError(f"clairvoyant bound: hessian {options.hessian!r}: expected one of {', '.join(HESSIANS)}")


def _windows(whole: Window, options: BoundOptions, compile: bool,
             stages: dict) -> tuple[np.ndarray, np.ndarray | None, int, str]:
    """Solve ``whole`` at once or in the options' windows (their functions built once, kept in ``stages``):
    ``(commands, states of the last window, iterations, status)``."""
    loop, steps = whole.loop, whole.steps
    length = steps if options.window is None else max(1, int(round(options.window / loop.sample_time)))
    keep = steps if options.window is None else max(1, length - int(round(options.overlap / loop.sample_time)))
    commands, iterations, start, status = np.empty(whole.commands.shape), 0, 0, ""
    advance = step_function(loop, parameters=whole.parameters)
    # the next window starts where the true model is, not the NLP's
    true_start = smoothed(advance, options.smoothing) is not advance or options.solver_substeps not in (
        None, loop.substeps) or (options.solver_integrator or loop.integrator) != loop.integrator
    state, states = whole.start_state, None
    count = 1 + -(-max(0, steps - length) // keep)   # the windows: each moves on by keep, the last reaches the end
    number = 0
    while start < steps:
        stop = min(start + length, steps)
        number += 1
        window = Window(loop, state, whole.commands[:, start:stop], whole.table[:, start:stop + 1],
                        whole.parameters, whole.rows, whole.limits, steps, whole.periodic and options.window is None)
        say_doing(f"solving the clairvoyant bound ({steps} steps)" if count == 1 else
                  f"solving the clairvoyant bound: window {number}/{count}")
        try:
            values, states, stats = solve_window(window, options, compile, stages)
        finally:
            say_doing("")
        last = stop if stop == steps else min(start + keep, stop)
        commands[:, start:last] = values[:, : last - start]
        if last < steps and (states is None or true_start):
            state = trajectory(advance, state, commands[:, start:last], whole.table[:, start:last + 1],
                               whole.parameters)[:, -1]
        elif states is not None:
            state = states[:, last - start]
        iterations += int(stats.get("iter_count", 0))
        status = str(stats.get("return_status", ""))
        start = last
    return commands, states, iterations, status


def solve_bound(loop: ClosedLoop, time, disturbances: dict, objective: dict, warm_commands=None,
                parameters=None, limits=None, options: BoundOptions | None = None, *, periodic: bool = False,
                compile: bool = False) -> BoundSolution:
    """The command sequence of ``loop``'s actuators that minimises ``objective`` on a known road.

    ``min_U  sum_i w_i mean_k s_i(x_k, u_k, d_k)^2``  subject to  ``x_{k+1} = F(x_k, u_k, d_k, d_{k+1})``,
    ``x_0`` the loop's initial state and ``u_k`` within ``limits``, where ``F`` is the evaluator's own
    step and ``s_i`` its recorded signals: the lowest objective any command sequence reaches *in the
    evaluator*.

    Parameters
    ----------
    loop : ClosedLoop
        The loop whose plant, dampers, sample time and sub-steps the bound uses (its law is not used).
    time, disturbances
        As :meth:`ClosedLoop.simulate`.
    objective : dict
        Signal name (or ``force``) -> weight of its mean square.
    warm_commands : ndarray, optional
        ``(actuators, samples)`` starting sequence (default: the lowest commands, or no force).
    parameters : ndarray, optional
        The loop's parameters (a perturbed vehicle).
    limits : tuple of ndarray, optional
        ``(low, high)`` per actuator; default the loop's :meth:`~ClosedLoop.command_limits`.
    options : BoundOptions, optional
        How to solve (windows, iterations, smoothing, Hessian, command blocks, sub-steps, shooting).
    periodic : bool
        The periodic optimum of a periodic road whose period is the record (the frequency
        benchmark): the state returns to its start, which is free. No windows; multiple shooting.
    compile : bool
        The structured NLP's per-sample Jacobians, or the single-shooting sweep, compiled to C
        (:mod:`mrcontrol.compiled`, cached on disk: the first solve of a loop compiles them).
    """
    options = BoundOptions() if options is None else options
    _checked(options, periodic)
    started = clock.perf_counter()
    time, table, _ = loop.input_table(time, disturbances, None, 0)
    parameters = loop.parameters() if parameters is None else np.asarray(parameters, float)
    steps = len(time) - 1
    n_state = loop.equations()[0].size1_in(0)
    low, high = limits_of(loop, limits)
    warm = warm_start(warm_commands, low, high, steps)
    rows = objective_rows(loop.signal_names, set(loop.sites), objective)
    whole = Window(loop, loop.initial_state()[:n_state], warm, table, parameters, rows, (low, high), steps, periodic)
    stages: dict = {}
    commands, states, iterations, status = _windows(whole, options, compile, stages)
    costs = objectives(whole, commands, states, options.smoothing, compile, stages)
    return BoundSolution(commands, costs[0], status, iterations, clock.perf_counter() - started, costs[-1])


def objectives(whole: Window, commands: np.ndarray, states, smoothing: float, compile: bool = False,
               stages: dict | None = None) -> list[float]:
    """The objective of ``commands`` on the true model, and on the NLP's smoothed one where it differs: the
    forward sweep of single shooting (:func:`mrcontrol.bound.single.forward`) on the loop's own step, compiled
    with ``compile`` (one library per loop, in the cache folder; those single shooting built for the solve
    are taken from ``stages``)."""
    loop, steps = whole.loop, whole.steps
    advance = step_function(loop, parameters=whole.parameters)
    start = states[:, 0] if whole.periodic else whole.start_state
    weights = np.array([weight for _, weight in whole.rows]) / steps
    costs = []
    for level in ((0.0, smoothing) if smoothed(advance, smoothing) is not advance else (0.0,)):
        functions = single.kept_sweep_functions({} if stages is None else stages, loop, whole.rows, level, None,
                                                compile, None, whole.parameters)
        costs.append(single.forward(functions, start, commands, whole.table, whole.parameters, weights)[0])
    return costs
