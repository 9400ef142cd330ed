"""What every formulation of the bound shares: the evaluator's step as one function, the model's
kinks smoothed, the states a command sequence produces, command blocks and scaling, the states' ranges.

A :class:`Window` is one solve over consecutive samples: where it starts, the warm start's
commands, the disturbances, the objective's rows and the command limits; each formulation
(:mod:`~mrcontrol.bound.exact`, :mod:`~mrcontrol.bound.structured`, :mod:`~mrcontrol.bound.single`)
solves a window and returns ``(commands, states or None, stats)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..closedloop import ClosedLoop
from ..errors import UserError

__all__ = ["IPOPT_OPTIONS", "Window", "blocks", "buffer_of", "command_scaling", "evaluate_in_place", "held",
           "limits_of", "shooting_functions", "smoothed", "state_limits", "step_function", "trajectory", "warm_start"]

#: IPOPT's options for every multiple-shooting NLP (``max_iter`` is the window's)
IPOPT_OPTIONS = {"print_level": 0, "sb": "yes", "tol": 1e-9, "acceptable_tol": 1e-6, "acceptable_iter": 5,
                 "bound_relax_factor": 0.0}


@dataclass(frozen=True, eq=False)
class Window:
    """One solve of the bound over consecutive samples.

    Attributes
    ----------
    loop : ClosedLoop
        The loop whose step and signals the bound uses.
    start_state : ndarray
        The step's state at the window's first sample.
    commands : ndarray
        ``(actuators, samples)``: the warm start, within the limits.
    table : ndarray
        The disturbances at each sample and the one after (``samples + 1`` columns).
    parameters : ndarray
        The loop's parameters.
    rows : list of (int, float)
        The objective's rows of the recorded signals and their weights (:func:`~mrcontrol.bound.objective_rows`).
    limits : tuple of ndarray
        ``(low, high)`` of each command.
    total_steps : int
        Samples of the whole record: a window's cost is its part of the record's mean.
    periodic : bool
        The state at the end equals the (free) state at the start instead of ``start_state``.
    terminal : ndarray, optional
        ``(n, n)``: the cost ``x' P x`` of the state after the window's last sample, in the window's
        units (box-constrained iLQR only: the receding horizon of :mod:`mrcontrol.bound.preview`).
    """

    loop: ClosedLoop
    start_state: np.ndarray
    commands: np.ndarray
    table: np.ndarray
    parameters: np.ndarray
    rows: list[tuple[int, float]]
    limits: tuple[np.ndarray, np.ndarray]
    total_steps: int
    periodic: bool = False
    terminal: np.ndarray | None = None

    @property
    def steps(self) -> int:
        """The window's samples."""
        return int(self.commands.shape[1])


def smoothed(function: ca.Function, smoothing: float) -> ca.Function:
    """``function`` (an SX function) with every ``|x|`` replaced by ``sqrt(x^2 + e^2)`` and every
    ``sign(x)`` by ``x / sqrt(x^2 + e^2)``, ``e = smoothing``; the function itself when it has
    neither (or ``smoothing`` is 0).

    The Bouc-Wen hysteresis' ``|xdot - ydot|`` and ``|h|^(n-1)`` have kinks at every stroke
    reversal; IPOPT's Newton steps stall on them (300 iterations without converging on 2 s of
    the Shen damper). Only the NLP uses the smoothed model: the bound's objective is that of the
    true model on the commands found, and the evaluator replays them on the true model.

    Examples
    --------
    >>> x = ca.SX.sym("x")
    >>> f = smoothed(ca.Function("f", [x], [ca.fabs(x) + ca.sign(x)]), 0.1)
    >>> round(float(f(0.0)), 6), round(float(f(10.0)), 4)
    (0.1, 11.0)
    """
    ops = [function.instruction_id(k) for k in range(function.n_instructions())]
    if not smoothing or not any(op in (ca.OP_FABS, ca.OP_SIGN) for op in ops):
        return function
    inputs = function.sx_in()
    outputs = [ca.SX.zeros(function.sparsity_out(i)) for i in range(function.n_out())]
    work = [None] * function.sz_w()
    square = smoothing * smoothing
    for k, op in enumerate(ops):
        out, arguments = function.instruction_output(k), function.instruction_input(k)
        if op == ca.OP_INPUT:
            work[out[0]] = inputs[arguments[0]].nz[arguments[1]]
        elif op == ca.OP_OUTPUT:
            outputs[out[0]].nz[out[1]] = work[arguments[0]]
        elif op == ca.OP_CONST:
            work[out[0]] = ca.SX(function.instruction_constant(k))
        elif op == ca.OP_FABS:
            work[out[0]] = ca.sqrt(work[arguments[0]] ** 2 + square)
        elif op == ca.OP_SIGN:
            work[out[0]] = work[arguments[0]] / ca.sqrt(work[arguments[0]] ** 2 + square)
        elif len(arguments) == 1:
            work[out[0]] = ca.SX.unary(op, work[arguments[0]])
        else:
            work[out[0]] = ca.SX.binary(op, work[arguments[0]], work[arguments[1]])
    return ca.Function(function.name() + "_smoothed", inputs, outputs, function.name_in(), function.name_out(),
                       {"cse": True})


def step_function(loop: ClosedLoop, substeps: int | None = None, integrator: str | None = None,
                  parameters=None) -> ca.Function:
    """The evaluator's step as one SX function ``(state, command, now, after, parameters)``
    (``substeps`` sub-steps: default the loop's; on ``integrator``, default the loop's: RK4, or
    :func:`exponential_step_function` for the plant of ``parameters``, default the loop's)."""
    if (integrator or loop.integrator) == "exponential":
        return exponential_step_function(loop, substeps or loop.substeps, loop.parameters() if parameters is None
                                         else parameters)
    rates, _ = loop.equations()
    state = ca.SX.sym("state", rates.size1_in(0))
    command = ca.SX.sym("command", rates.size1_in(1))
    now = ca.SX.sym("now", rates.size1_in(2))
    after = ca.SX.sym("after", rates.size1_in(2))
    parameters = ca.SX.sym("parameters", rates.size1_in(3))
    return ca.Function("advance", [state, command, now, after, parameters],
                       [loop.advance(state, command, now, after, parameters, substeps)], {"cse": True})


def exponential_step_function(loop: ClosedLoop, substeps: int, parameters) -> ca.Function:
    """The step ``(state, command, now, after, parameters)`` of :func:`step_function` on the exponential
    integrator (:func:`mrcontrol.closedloop.exponential.sample_integration`): the vehicle advanced exactly in
    its own coordinates (the bound's state is the evaluator's, not modal), the dampers by ETDRK4 with their
    damping diagonal exact, over ``substeps`` sub-steps; its matrices those of the plant of ``parameters``
    (numbers, written into the function: another plant is another function).

    >>> from mrcontrol.closedloop import ClosedLoop
    >>> from mrcontrol.dampers import load_damper
    >>> from mrcontrol.vehicles import load_vehicle
    >>> loop = ClosedLoop(load_vehicle("models/sosthene2018_quarter.toml"),
    ...                   dampers={"wheel": load_damper("models/dampers/shen2005.toml")}, compile=False)
    >>> step = exponential_step_function(loop, 1, loop.parameters())
    >>> moved = step(loop.initial_state()[:step.size1_in(0)], 1.0, 0.01, 0.01, loop.parameters())
    >>> bool(np.all(np.isfinite(np.asarray(moved))))
    True
    """
    from ..closedloop.exponential import exponential_data, sample_integration

    integrate = sample_integration(loop, substeps, modal=False)   # the evaluator's coordinates
    data = ca.DM(exponential_data(loop, np.ravel(np.asarray(parameters, float)), substeps, modal=False))
    rates, _ = loop.equations()
    state = ca.SX.sym("state", rates.size1_in(0))
    command = ca.SX.sym("command", rates.size1_in(1))
    now, after = ca.SX.sym("now", rates.size1_in(2)), ca.SX.sym("after", rates.size1_in(2))
    values = ca.SX.sym("parameters", rates.size1_in(3))
    return ca.Function("advance", [state, command, now, after, values],
                       [integrate(state, command, now, after, values, data)], {"cse": True})


def shooting_functions(loop: ClosedLoop, steps: int, smoothing: float = 0.0, substeps: int | None = None,
                       parameters=None):
    """``(advance_map, signals_map, advance)`` over ``steps`` samples: the step (``substeps``
    sub-steps, default the evaluator's; :func:`step_function` for the plant of ``parameters``) and the
    recorded signals, mapped over columns (both :func:`smoothed` by ``smoothing``), and the
    evaluator's unsmoothed step."""
    _, signals = loop.equations()
    advance = step_function(loop, parameters=parameters)
    step = advance if substeps in (None, loop.substeps) else step_function(loop, substeps, parameters=parameters)
    return smoothed(step, smoothing).map(steps), smoothed(signals, smoothing).map(steps), advance


def state_limits(loop: ClosedLoop) -> tuple[np.ndarray, np.ndarray]:
    """``(low, high)`` of each state of ``loop``'s step: the vehicle's free, each damper's
    :meth:`~mrcontrol.dampers.Damper.state_limits` (the Bouc-Wen variables' invariant range, a
    voltage lag's command range). The NLP bounds its states by them, so that IPOPT's trial points
    stay where the stiff hysteresis is stable on the step's sub-steps."""
    limits = [(-np.inf, np.inf)] * loop.plant.nstates
    for model in loop.actuator_models.values():
        if model is not None:
            limits += model.state_limits()
    low, high = np.array(limits, float).reshape(-1, 2).T
    return low, high


def buffer_of(function: ca.Function):
    """``function``'s CasADi function buffer and its call, made once per function (a millisecond each) and
    kept on it: the sweeps set every argument and result before each call (one process runs one solve at a
    time: the toolbox's executors are processes)."""
    if not hasattr(function, "_bound_buffer"):
        function._bound_buffer = function.buffer()
    return function._bound_buffer


def evaluate_in_place(function: ca.Function, arguments, results) -> None:
    """``function`` on the numpy ``arguments`` (arrays or numbers), its outputs written into the numpy
    ``results``, through CasADi's function buffer (made once per function): no conversion through DM, which on
    the sweeps' chunks costs more than the evaluation. An argument or result that is not one column-major
    block of memory goes through a column-major copy.

    >>> x = ca.SX.sym("x", 2, 3)
    >>> doubled = ca.Function("doubled", [x], [2 * x])
    >>> out = np.empty((2, 3), order="F")
    >>> evaluate_in_place(doubled, [np.arange(6.0).reshape(2, 3)], [out])
    >>> out.tolist()
    [[0.0, 2.0, 4.0], [6.0, 8.0, 10.0]]
    """
    buffer, evaluate = buffer_of(function)
    kept = [np.asfortranarray(np.asarray(argument, dtype=float)) for argument in arguments]
    for index, argument in enumerate(kept):
        buffer.set_arg(index, argument.ravel(order="F").data)
    written = [result if result.flags.f_contiguous else np.empty(result.shape, order="F") for result in results]
    for index, result in enumerate(written):
        buffer.set_res(index, result.ravel(order="F").data)
    evaluate()
    for result, done in zip(results, written):
        if done is not result:
            result[...] = done


def trajectory(advance: ca.Function, start_state, commands, table, parameters) -> np.ndarray:
    """The states ``(n, samples + 1)`` that ``commands`` produce from ``start_state``."""
    steps = commands.shape[1]
    states = advance.mapaccum(steps)(start_state, commands, table[:, :steps], table[:, 1:steps + 1],
                                     np.tile(np.reshape(parameters, (-1, 1)), steps))
    return np.hstack([np.reshape(start_state, (-1, 1)), np.asarray(states)])


def blocks(steps: int, hold: int) -> np.ndarray:
    """The command block of each sample, ``k // hold`` (design key ``command_hold``)."""
    return np.arange(steps) // max(1, int(hold))


def held(commands: np.ndarray, hold: int) -> np.ndarray:
    """``commands`` ``(m, steps)`` averaged over blocks of ``hold`` samples: ``(m, blocks)``.

    >>> held(np.array([[0.0, 1.0, 2.0, 3.0, 4.0]]), 2).tolist()
    [[0.5, 2.5, 4.0]]
    """
    if hold <= 1:
        return commands
    block = blocks(commands.shape[1], hold)
    count = np.bincount(block)
    return np.vstack([np.bincount(block, row) / count for row in commands])


def command_scaling(commands: np.ndarray, limits) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(offset, span, v_low, v_high)`` of the solvers' scaled command ``u = offset + span v``: ``v``
    on ``[0, 1]`` over a finite range (a range collapsed to one value: span 1, ``v`` fixed at 0), else
    in units of the warm start's (``commands``) largest force, at least 100 N, within ``[v_low, v_high]``.

    >>> [a.tolist() for a in command_scaling(np.array([[5.0], [300.0]]), (np.array([0.0, -np.inf]),
    ...                                                                   np.array([2.0, 600.0])))]
    [[0.0, 0.0], [2.0, 300.0], [0.0, -inf], [1.0, 2.0]]
    """
    low, high = limits
    finite = np.isfinite(low) & np.isfinite(high)
    offset = np.where(finite, low, 0.0)
    typical = np.maximum(np.abs(commands).max(axis=1) if commands.shape[1] else 0.0, 100.0)
    span = np.where(finite, np.where(high > low, high - low, 1.0), typical)
    v_low = np.where(finite, 0.0, np.where(np.isfinite(low), low / span, -np.inf))
    v_high = np.where(finite, np.where(high > low, 1.0, 0.0), np.where(np.isfinite(high), high / span, np.inf))
    return offset, span, v_low, v_high


def limits_of(loop: ClosedLoop, limits=None) -> tuple[np.ndarray, np.ndarray]:
    """``(low, high)`` of each command: ``limits`` broadcast to the loop's actuators, default the loop's
    :meth:`~mrcontrol.closedloop.ClosedLoop.command_limits`."""
    if limits is None:
        return loop.command_limits()
    n_act = loop.equations()[0].size1_in(1)
    low, high = (np.broadcast_to(np.asarray(side, float), (n_act,)) for side in limits)
    return low, high


def warm_start(warm_commands, low: np.ndarray, high: np.ndarray, steps: int) -> np.ndarray:
    """The warm start clipped to the limits (default: the lowest commands, or no force)."""
    n_act = len(low)
    if warm_commands is None:
        warm_commands = np.tile(np.where(np.isfinite(low), low, 0.0)[:, None], steps)
    warm = np.clip(np.atleast_2d(np.asarray(warm_commands, float))[:, :steps], low[:, None], high[:, None])
    if warm.shape != (n_act, steps):
        raise UserError(f"clairvoyant bound: the warm start has shape {warm.shape}, expected {(n_act, steps)}")
    return warm
