"""The clairvoyant optimal bound: the best command sequence on a known road, by multiple shooting.

With the whole road known in advance, the command at every sample is a decision variable:

``min_U  sum_i w_i mean_k s_i(x_k, u_k, d_k)^2``  subject to  ``x_{k+1} = F(x_k, u_k, d_k, d_{k+1})``,
``x_0`` the loop's initial state and ``u_k`` within the damper's command range (``mr``), within
``+-force_max`` or free (``active``),

where ``F`` is the evaluator's own step (:meth:`ClosedLoop.advance`: the command held over the
sample, ``substeps`` RK4 steps, the disturbance interpolated linearly) and ``s_i`` the
evaluator's recorded signals (:meth:`ClosedLoop.equations`), so that the bound is the lowest
objective any command sequence reaches *in the evaluator*; no causal law can go below it. It is
solved with CasADi's ``Opti`` and IPOPT (multiple shooting: the states at every sample are
variables too, one shooting interval per sample), warm-started from a causal design's commands
and the states they produce, and then replayed through the evaluator
(:class:`~mrcontrol.controllers.clairvoyant.Playback`), whose indices are those of every other
design. Savaresi et al. (2010), ch. 5; Poussot-Vassal et al., CDC 2010.

A damper model with kinks (the Bouc-Wen hysteresis' ``|x|``) is smoothed inside the NLP only
(:func:`smoothed`, the design's ``smoothing``): IPOPT stalls on the kinks, and the bound is the
true model's objective on the commands found, which the evaluator replays.

A long record may be solved in overlapping windows (``window``, ``overlap`` of the design):
each window starts from the state the previous one reached at its start and keeps its commands
up to the next window's start; the windowed sequence is a feasible one, so its cost is an upper
bound of the full solve's (``benchmarks/clairvoyant_bound.py`` measures the loss).

Examples
--------
The quarter car with an ideal actuator that may only push up to 50 N, on a 0.2-s bump:

>>> import numpy as np
>>> from mrcontrol.closedloop import ClosedLoop
>>> from mrcontrol.controllers import Passive
>>> from mrcontrol.vehicles import load_vehicle
>>> loop = ClosedLoop(load_vehicle("models/sosthene2018_quarter.toml"), actuators=("wheel",),
...                   controller=Passive(), force_map="active")
>>> time = loop.time_grid(0.2)
>>> road = {"road": np.where(time > 0.05, 0.01, 0.0)}
>>> solution = solve_bound(loop, time, road, {"body_acceleration": 1.0}, limits=(-50.0, 50.0))
>>> passive = objective_value(loop.simulate(time, road), {"body_acceleration": 1.0})
>>> bool(solution.objective < passive), bool(np.abs(solution.commands).max() <= 50.0 + 1e-6)
(True, True)
"""

from __future__ import annotations

import math
import time as clock
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from .closedloop import ClosedLoop, Response
from .controllers.clairvoyant import FORCE, HESSIANS, SHOOTINGS, Clairvoyant, Playback
from .controllers.skyhook import Passive
from .errors import UserError
from .results import BoundFigures

if TYPE_CHECKING:  # pragma: no cover - types only: designs imports this module
    from .designs import LoopStore


@dataclass(frozen=True)
class BoundSolution:
    """The solved command sequence.

    Attributes
    ----------
    commands : ndarray
        ``(actuators, samples)``: the command at each sample.
    objective : float
        The objective at the solution, from the shooting states (the replay gives the same).
    status : str
        IPOPT's return status (of the last window).
    iterations : int
        IPOPT iterations, summed over the windows.
    seconds : float
        Wall time of building and solving.
    model_objective : float
        The objective the NLP reached on its own (smoothed, :func:`smoothed`) model, summed over
        the windows' kept samples; ``objective`` is the true model's on the same commands.
    """

    commands: np.ndarray
    objective: float
    status: str
    iterations: int
    seconds: float
    model_objective: float = float("nan")


def objective_rows(signal_names, sites, objective: dict, where: str = "objective",
                   prefix: str = "") -> list[tuple[int, float]]:
    """``(row, weight)`` of each objective term among ``signal_names``; ``force`` is every site's
    ``damper_force`` (the actuator's force, tension)."""
    rows = []
    for key, weight in objective.items():
        if key == FORCE:
            names = [name for name in signal_names if name.endswith("damper_force")]
            names = [n for n in names if n == "damper_force" or n[: -len("_damper_force")] in sites]
        else:
            if key not in signal_names:
                raise UserError(f"{where}: key '{prefix}{key}': expected a signal name or '{FORCE}'; signals: "
                                f"{', '.join(signal_names)}")
            names = [key]
        rows += [(list(signal_names).index(name), float(weight)) for name in names]
    return rows


def objective_value(response: Response, objective: dict) -> float:
    """``sum_i w_i mean(s_i^2)`` over the samples of ``response`` (the bound's objective)."""
    sites = {name[: -len("_damper_force")] for name in response.signals if name.endswith("_damper_force")}
    names = list(response.signals)
    total = 0.0
    for row, weight in objective_rows(names, sites, objective):
        total += weight * float(np.mean(np.square(response.signals[names[row]])))
    return total


#: the smoothing of ``|x|`` inside the NLP (design key ``smoothing``), in the SI unit of each argument
#: (m for a Bouc-Wen hysteretic variable, m/s for a relative velocity): ``benchmarks/clairvoyant_bound.py``
SMOOTHING = 1e-3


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


def _advance(loop: ClosedLoop, substeps: int | None = None) -> ca.Function:
    """The evaluator's step as one SX function ``(state, command, now, after, parameters)``
    (``substeps`` RK4 sub-steps: default the loop's)."""
    rates, _ = loop.equations()
    state = ca.SX.sym("state", rates.size1_in(0))
    command = ca.SX.sym("command", rates.size1_in(1))
    now = ca.SX.sym("now", rates.size1_in(2))
    after = ca.SX.sym("after", rates.size1_in(2))
    parameters = ca.SX.sym("parameters", rates.size1_in(3))
    return ca.Function("advance", [state, command, now, after, parameters],
                       [loop.advance(state, command, now, after, parameters, substeps)], {"cse": True})


def _shooting(loop: ClosedLoop, steps: int, smoothing: float = 0.0, substeps: int | None = None):
    """``(advance_map, signals_map, advance)`` over ``steps`` samples: the step (``substeps`` RK4
    sub-steps, default the evaluator's) and the recorded signals, mapped over columns (both
    :func:`smoothed` by ``smoothing``), and the evaluator's unsmoothed step."""
    _, signals = loop.equations()
    advance = _advance(loop)
    step = advance if substeps in (None, loop.substeps) else _advance(loop, substeps)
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


def _trajectory(advance: ca.Function, start_state, commands, table, parameters) -> np.ndarray:
    """The states ``(n, samples + 1)`` that ``commands`` produce from ``start_state``."""
    steps = commands.shape[1]
    states = advance.mapaccum(steps)(start_state, commands, table[:, :steps], table[:, 1:steps + 1],
                                     np.tile(np.reshape(parameters, (-1, 1)), steps))
    return np.hstack([np.reshape(start_state, (-1, 1)), np.asarray(states)])


def _solve_window(loop, start_state, commands, table, parameters, rows, limits, max_iterations, total_steps,
                  periodic=False, smoothing=0.0, hessian="exact", hold=1, substeps=None, compile=False,
                  stages=None, shooting="multiple"):
    """One IPOPT solve over the samples of ``commands`` (its warm start), on the model
    :func:`smoothed` by ``smoothing`` (the states guessed along the true model's trajectory of
    the warm start); ``periodic``: the state at the end equals the (free) state at the start
    instead of ``start_state``. ``hessian`` other than ``exact``: :func:`_solve_window_structured`;
    ``hold``: the command held over blocks of that many samples; ``substeps``: the NLP's RK4
    sub-steps (default the evaluator's); ``compile``: the structured NLP's per-sample functions in C;
    ``shooting = "single"``: :func:`_solve_window_single`."""
    if shooting == "single":
        return _solve_window_single(loop, start_state, commands, table, parameters, rows, limits, max_iterations,
                                    total_steps, smoothing, hold, substeps, compile, stages)
    if hessian != "exact":
        return _solve_window_structured(loop, start_state, commands, table, parameters, rows, limits,
                                        max_iterations, total_steps, periodic, smoothing, hessian, hold, substeps,
                                        compile, stages)
    n_act, steps = commands.shape
    advance_map, signals_map, advance = _shooting(loop, steps, smoothing, substeps)
    blocks = _blocks(steps, hold)
    n_blocks = int(blocks[-1]) + 1
    commands = _held(commands, hold)
    guess = _trajectory(advance, start_state, commands[:, blocks], table, parameters)
    # scaled variables: the commands by _command_scaling, the states in units of their largest
    # value along the warm start
    offset, span, v_low, v_high = _command_scaling(commands, limits)
    state_scale = np.maximum(np.abs(guess).max(axis=1), 1e-6)
    opti = ca.Opti()
    xi = opti.variable(len(start_state), steps + 1)
    v = opti.variable(n_act, n_blocks)
    x = ca.diag(ca.DM(state_scale)) @ xi
    u = ca.repmat(ca.DM(offset), 1, steps) + ca.diag(ca.DM(span)) @ (v[:, blocks.tolist()] if hold > 1 else v)
    p = ca.repmat(ca.DM(parameters), 1, steps)
    if periodic:
        opti.subject_to(xi[:, -1] == xi[:, 0])
    else:
        opti.subject_to(xi[:, 0] == ca.DM(np.asarray(start_state) / state_scale))
    step = advance_map(x[:, :-1], u, ca.DM(table[:, :-1]), ca.DM(table[:, 1:]), p)
    opti.subject_to(xi[:, 1:] == ca.diag(ca.DM(1.0 / state_scale)) @ step)
    for i in range(n_act):
        if np.isfinite(v_low[i]) and np.isfinite(v_high[i]):
            opti.subject_to(opti.bounded(v_low[i], v[i, :], v_high[i]))
        elif np.isfinite(v_low[i]):
            opti.subject_to(v[i, :] >= v_low[i])
        elif np.isfinite(v_high[i]):
            opti.subject_to(v[i, :] <= v_high[i])
    recorded = signals_map(x[:, :-1], u, ca.DM(table[:, :-1]), p)
    # the mean over the whole record (not the window): window costs add up to the run's
    cost = sum(weight * ca.sumsqr(recorded[row, :]) for row, weight in rows) / total_steps
    opti.minimize(cost)
    opti.set_initial(xi, guess / state_scale[:, None])
    opti.set_initial(v, (commands - offset[:, None]) / span[:, None])
    opti.solver("ipopt", {"print_time": False},
                {"print_level": 0, "sb": "yes",
                 "max_iter": max_iterations, "tol": 1e-9, "acceptable_tol": 1e-6, "acceptable_iter": 5,
                 "bound_relax_factor": 0.0})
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


def _blocks(steps: int, hold: int) -> np.ndarray:
    """The command block of each sample, ``k // hold`` (design key ``command_hold``)."""
    return np.arange(steps) // max(1, int(hold))


def _held(commands: np.ndarray, hold: int) -> np.ndarray:
    """``commands`` ``(m, steps)`` averaged over blocks of ``hold`` samples: ``(m, blocks)``.

    >>> _held(np.array([[0.0, 1.0, 2.0, 3.0, 4.0]]), 2).tolist()
    [[0.5, 2.5, 4.0]]
    """
    if hold <= 1:
        return commands
    blocks = _blocks(commands.shape[1], hold)
    count = np.bincount(blocks)
    return np.vstack([np.bincount(blocks, row) / count for row in commands])


def _command_scaling(commands: np.ndarray, limits) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(offset, span, v_low, v_high)`` of the solvers' scaled command ``u = offset + span v``: ``v``
    on ``[0, 1]`` over a finite range (a range collapsed to one value: span 1, ``v`` fixed at 0), else
    in units of the warm start's (``commands``) largest force, at least 100 N, within ``[v_low, v_high]``.

    >>> [a.tolist() for a in _command_scaling(np.array([[5.0], [300.0]]), (np.array([0.0, -np.inf]),
    ...                                                                    np.array([2.0, 600.0])))]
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


def _stage(loop: ClosedLoop, rows, smoothing: float, substeps: int | None, hessian: str):
    """One sample of the structured NLP in scaled variables, as three SX functions of
    ``(xi, v, now, after, parameters, state_scale, offset, span, weights)`` (``x = state_scale xi``,
    ``u = offset + span v``, the residuals ``sqrt(weights) s``; the scales are inputs, so that the
    functions are the same for every solve of a loop and :func:`mrcontrol.compiled.compiled`
    finds them in its cache): ``value`` (the scaled next state and the residuals, whose squares
    sum to the objective), ``step_jacobian`` (the next state's Jacobian in ``(xi, v)``, its
    nonzeros) and ``residual_jacobian`` (the residuals' Jacobian and, for ``gauss-newton``, the
    upper triangle of ``2 J_r' J_r``, both dense, column by column); and the sparsity of the
    next state's Jacobian."""
    rates, signals = loop.equations()
    n, m = rates.size1_in(0), rates.size1_in(1)
    xi, v = ca.SX.sym("xi", n), ca.SX.sym("v", m)
    now, after = ca.SX.sym("now", rates.size1_in(2)), ca.SX.sym("after", rates.size1_in(2))
    parameters = ca.SX.sym("parameters", rates.size1_in(3))
    state_scale, offset, span = ca.SX.sym("state_scale", n), ca.SX.sym("offset", m), ca.SX.sym("span", m)
    weights = ca.SX.sym("weights", len(rows))
    inputs = [xi, v, now, after, parameters, state_scale, offset, span, weights]
    x = state_scale * xi
    u = offset + span * v
    nxt = smoothed(_advance(loop, substeps), smoothing)(x, u, now, after, parameters) / state_scale
    recorded = smoothed(signals, smoothing)(x, u, now, parameters)
    residual = ca.sqrt(weights) * ca.vertcat(*[recorded[row] for row, _ in rows])
    z = ca.vertcat(xi, v)
    j_next, j_res = ca.jacobian(nxt, z), ca.densify(ca.jacobian(residual, z))
    value = ca.Function("bound_value", inputs, [nxt, residual], {"cse": True})
    step_jacobian = ca.Function("bound_step_jacobian", inputs, [ca.vertcat(*j_next.nonzeros())], {"cse": True})
    outputs = [ca.vec(j_res)]
    if hessian == "gauss-newton":
        gram = 2 * ca.mtimes(j_res.T, j_res)
        outputs.append(ca.vertcat(*[gram[i, j] for j in range(n + m) for i in range(j + 1)]))
    residual_jacobian = ca.Function("bound_residual_jacobian", inputs, outputs, {"cse": True})
    return value, step_jacobian, residual_jacobian, j_next.sparsity()


def _gather(rows, cols, shape):
    """The sparsity of triplets ``(rows, cols)`` and the 0/1 matrix that maps the vector of their
    values, in the triplets' order, to that sparsity's nonzeros (duplicates summed)."""
    import scipy.sparse

    rows, cols = np.asarray(rows, np.int64), np.asarray(cols, np.int64)
    unique, where = np.unique(cols * shape[0] + rows, return_inverse=True)   # CasADi's column-major order
    colind = np.searchsorted(unique // shape[0], np.arange(shape[1] + 1)).astype(np.int64)
    sparsity = ca.Sparsity(shape[0], shape[1], colind, (unique % shape[0]).astype(np.int64))
    matrix = scipy.sparse.csc_matrix((np.ones(len(where)), (where, np.arange(len(where)))),
                                     shape=(len(unique), len(where)))
    matrix.sort_indices()
    gather = ca.DM(ca.Sparsity(matrix.shape[0], matrix.shape[1], matrix.indptr.astype(np.int64),
                               matrix.indices.astype(np.int64)), matrix.data)
    return sparsity, gather


def _solve_window_structured(loop, start_state, commands, table, parameters, rows, limits, max_iterations,
                             total_steps, periodic=False, smoothing=0.0, hessian="gauss-newton", hold=1,
                             substeps=None, compile=False, stages=None):
    """:func:`_solve_window` on the structured NLP, IPOPT called through ``nlpsol`` with its
    derivatives given: the per-sample functions of :func:`_stage`, each mapped once over the
    samples, give the constraints, the objective, the constraints' Jacobian, the objective's
    gradient and (``gauss-newton``) the Hessian ``2 J_r' J_r``, put in place by fixed sparse
    gathers; no AD through the mapped step. The command may be held over ``hold`` samples (one
    variable per block); the NLP's step may take ``substeps`` RK4 sub-steps (default the loop's).
    ``compile``: the per-sample functions compiled to C (:func:`mrcontrol.compiled.compiled`, kept
    in its on-disk cache: the first solve of a loop compiles, every later one loads); ``stages``: a
    dict that keeps them from one window to the next."""
    n_act, steps = commands.shape
    n = len(start_state)
    blocks = _blocks(steps, hold)
    n_blocks = int(blocks[-1]) + 1
    held = _held(commands, hold)
    guess = _trajectory(_advance(loop), start_state, held[:, blocks], table, parameters)
    offset, span, v_low, v_high = _command_scaling(commands, limits)
    state_scale = np.maximum(np.abs(guess).max(axis=1), 1e-6)
    stages = {} if stages is None else stages
    if "functions" not in stages:
        value, step_jacobian, residual_jacobian, next_sparsity = _stage(loop, rows, smoothing, substeps, hessian)
        if compile:
            from .compiled import compiled

            # (the value stays on the virtual machine: nlpsol differentiates it once, for the final multipliers)
            step_jacobian, residual_jacobian = compiled(step_jacobian), compiled(residual_jacobian)
        stages["functions"] = value, step_jacobian, residual_jacobian, next_sparsity
    value, step_jacobian, residual_jacobian, next_sparsity = stages["functions"]
    n_res, width = len(rows), n + n_act
    # the decision vector: vec(XI) (n (steps + 1)), then vec(V) (m per block)
    n_x = n * (steps + 1)
    n_z = n_x + n_act * n_blocks
    z = ca.MX.sym("z", n_z)
    xi = ca.reshape(z[:n_x], n, steps + 1)
    v = ca.reshape(z[n_x:], n_act, n_blocks)
    v_samples = v[:, blocks.tolist()] if hold > 1 else v
    weights = np.array([weight for _, weight in rows]) / total_steps
    arguments = [xi[:, :-1], v_samples, ca.DM(table[:, :-1]), ca.DM(table[:, 1:])] + [
        ca.DM(np.tile(np.reshape(constant, (-1, 1)), steps)) for constant in (parameters, state_scale, offset, span,
                                                                               weights)]
    nxt, residual = value.map(steps)(*arguments)
    g = ca.vec(xi[:, 1:] - nxt)
    n_g = n * steps
    f = ca.sumsqr(residual)
    sample = np.arange(steps)
    # the columns of z holding sample k's (xi_k, v_b(k)): (width, steps)
    columns = np.vstack([(sample * n)[None, :] + np.arange(n)[:, None],
                         (n_x + blocks * n_act)[None, :] + np.arange(n_act)[:, None]])
    # the constraints' Jacobian: I on xi_{k+1} (rows k n + i), -J_next on (xi_k, v_b(k))
    local_rows, local_cols = (np.asarray(a, np.int64) for a in next_sparsity.get_triplet())
    triplet_rows = [((sample * n)[None, :] + local_rows[:, None]).ravel(order="F"),
                    ((sample * n)[None, :] + np.arange(n)[:, None]).ravel(order="F")]
    triplet_cols = [columns[local_cols, :].ravel(order="F"),
                    (((sample + 1) * n)[None, :] + np.arange(n)[:, None]).ravel(order="F")]
    values = [-ca.vec(step_jacobian.map(steps)(*arguments)), ca.DM.ones(n * steps)]
    if periodic:   # the state at the end equals the (free) state at the start
        g = ca.vertcat(g, xi[:, -1] - xi[:, 0])
        triplet_rows += [n_g + np.arange(n), n_g + np.arange(n)]
        triplet_cols += [n * steps + np.arange(n), np.arange(n)]
        values += [ca.DM.ones(n), -ca.DM.ones(n)]
        n_g += n
    jac_sparsity, jac_gather = _gather(np.concatenate(triplet_rows), np.concatenate(triplet_cols), (n_g, n_z))
    jacobian = ca.MX(jac_sparsity, ca.mtimes(jac_gather, ca.vertcat(*values)))
    # the objective's gradient 2 J_r' r, per sample, summed into its columns
    derivatives = residual_jacobian.map(steps)(*arguments)
    j_res = ca.reshape(derivatives[0] if isinstance(derivatives, (list, tuple)) else derivatives,
                       n_res, width * steps)
    per_sample = sum(ca.reshape(j_res[i, :], width, steps) * ca.repmat(residual[i, :], width, 1)
                     for i in range(n_res))
    grad_sparsity, grad_gather = _gather(columns.ravel(order="F"), np.zeros(width * steps, np.int64), (n_z, 1))
    gradient = ca.densify(ca.MX(grad_sparsity, ca.mtimes(grad_gather, 2 * ca.vec(per_sample))))
    empty = ca.MX.sym("p", 0)
    options = {"print_time": False,
               "grad_f": ca.Function("grad_f", [z, empty], [f, gradient], ["x", "p"], ["f", "grad_f_x"]),
               "jac_g": ca.Function("jac_g", [z, empty], [g, jacobian], ["x", "p"], ["g", "jac_g_x"])}
    ipopt = {"print_level": 0, "sb": "yes", "max_iter": max_iterations, "tol": 1e-9, "acceptable_tol": 1e-6,
             "acceptable_iter": 5, "bound_relax_factor": 0.0}
    if hessian == "gauss-newton":
        upper_i, upper_j = np.array([(i, j) for j in range(width) for i in range(j + 1)]).T
        h_rows, h_cols = columns[upper_i, :].ravel(order="F"), columns[upper_j, :].ravel(order="F")
        h_sparsity, h_gather = _gather(np.minimum(h_rows, h_cols), np.maximum(h_rows, h_cols), (n_z, n_z))
        lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", n_g)
        hess = ca.MX(h_sparsity, lam_f * ca.mtimes(h_gather, ca.vec(derivatives[1])))
        options["hess_lag"] = ca.Function("hess_lag", [z, empty, lam_f, lam_g], [hess],
                                          ["x", "p", "lam_f", "lam_g"], ["hess_gamma_x_x"])
    else:
        ipopt["hessian_approximation"] = "limited-memory"
    options["ipopt"] = ipopt
    solver = ca.nlpsol("bound", "ipopt", {"x": z, "f": f, "g": g}, options)
    lbx, ubx = np.full(n_z, -np.inf), np.full(n_z, np.inf)
    # the dampers' invariant ranges (widened to hold the warm start's RK4 trajectory)
    state_low, state_high = state_limits(loop)
    lbx[:n_x] = np.tile(np.minimum(state_low, guess.min(axis=1)) / state_scale, steps + 1)
    ubx[:n_x] = np.tile(np.maximum(state_high, guess.max(axis=1)) / state_scale, steps + 1)
    if not periodic:
        lbx[:n] = ubx[:n] = np.asarray(start_state) / state_scale
    lbx[n_x:], ubx[n_x:] = np.tile(v_low, n_blocks), np.tile(v_high, n_blocks)
    start = np.concatenate([(guess / state_scale[:, None]).ravel(order="F"),
                            ((held - offset[:, None]) / span[:, None]).ravel(order="F")])
    result = solver(x0=np.clip(start, lbx, ubx), lbx=lbx, ubx=ubx, lbg=0.0, ubg=0.0)
    stats = solver.stats()
    if not stats.get("success") and stats.get("return_status") not in ("Maximum_Iterations_Exceeded",
                                                                         "Solved_To_Acceptable_Level"):
        raise UserError(f"clairvoyant bound: IPOPT failed ({stats.get('return_status')}) on a window of "
                        f"{steps} samples")
    solution = np.asarray(result["x"]).ravel()
    states = solution[:n_x].reshape(n, steps + 1, order="F") * state_scale[:, None]
    values = offset[:, None] + span[:, None] * solution[n_x:].reshape(n_act, n_blocks, order="F")
    return values[:, blocks], states, stats


#: single shooting stops where an iteration improves the objective by less than this fraction of it
#: (L-BFGS-B's ``ftol``): on the rigid half car's paved road, about 100 iterations, within 1e-6 of the
#: optimum of 455 iterations (``benchmarks/clairvoyant_half_car.py --shooting single``, docs/controllers.md)
SINGLE_TOLERANCE = 1e-8

#: samples per chunk of the single-shooting sweep (:func:`_sweep_functions`): its compiled functions
#: do not depend on the record's length, so one library serves every record of a loop
CHUNK = 500


def _sweep_functions(loop: ClosedLoop, rows, smoothing: float, substeps: int | None, compile: bool):
    """The single-shooting sweep's two functions over a chunk of :data:`CHUNK` samples (both
    mapped over it, in C with ``compile``, kept in the on-disk cache of :mod:`mrcontrol.compiled`):

    - ``forward(start_state, commands, now, after, parameters, weights)``: the states after each
      sample ``(n, CHUNK)`` and the chunk's cost ``sum_k sum_i w_ik s_i(x_k, u_k)^2`` (``weights``
      per residual and sample: 0 on the samples that pad the record's last chunk);
    - ``backward(adjoint, states, commands, now, after, parameters, weights)``, its arguments in
      reverse sample order (``states`` those at the start of each sample): the adjoint carried back
      over each sample, ``lam_k = d(cost_k + lam_{k+1}' x_{k+1}) / dx_k``, and the gradient in
      each command (each sample's reverse mode on its own step: no sweep is run twice).

    The step is the evaluator's (``substeps`` RK4 sub-steps, default the loop's), :func:`smoothed`
    by ``smoothing``."""
    rates, signals = loop.equations()
    n, m = rates.size1_in(0), rates.size1_in(1)
    state, command = ca.SX.sym("state", n), ca.SX.sym("command", m)
    now, after = ca.SX.sym("now", rates.size1_in(2)), ca.SX.sym("after", rates.size1_in(2))
    parameters, weights = ca.SX.sym("parameters", rates.size1_in(3)), ca.SX.sym("weights", len(rows))
    adjoint = ca.SX.sym("adjoint", n)
    recorded = smoothed(signals, smoothing)(state, command, now, parameters)
    cost = sum(weights[i] * recorded[row] ** 2 for i, (row, _) in enumerate(rows))
    step = smoothed(_advance(loop, substeps), smoothing)(state, command, now, after, parameters)
    stage = ca.Function("bound_stage", [state, command, now, after, parameters, weights], [step, cost], {"cse": True})
    lagrangian = cost + ca.dot(adjoint, step)
    stage_adjoint = ca.Function("bound_stage_adjoint", [adjoint, state, command, now, after, parameters, weights],
                                [ca.gradient(lagrangian, state), ca.gradient(lagrangian, command)], {"cse": True})
    constants = ca.MX.sym("parameters", rates.size1_in(3))
    sequence = [ca.MX.sym(name, rows_, CHUNK) for name, rows_ in
                (("commands", m), ("now", rates.size1_in(2)), ("after", rates.size1_in(2)))]
    weights_k = ca.MX.sym("weights", len(rows), CHUNK)
    start, adjoint_end, states = ca.MX.sym("start_state", n), ca.MX.sym("adjoint", n), ca.MX.sym("states", n, CHUNK)
    after_each, costs = stage.mapaccum("bound_stages", CHUNK, [0], [0])(
        start, *sequence, ca.repmat(constants, 1, CHUNK), weights_k)
    forward = ca.Function("bound_chunk", [start, *sequence, constants, weights_k], [after_each, ca.sum2(costs)])
    adjoints, gradients = stage_adjoint.mapaccum("bound_stage_adjoints", CHUNK, [0], [0])(
        adjoint_end, states, *sequence, ca.repmat(constants, 1, CHUNK), weights_k)
    backward = ca.Function("bound_chunk_adjoint", [adjoint_end, states, *sequence, constants, weights_k],
                           [adjoints[:, -1], gradients])
    if compile:
        from .compiled import compiled

        forward, backward = compiled(forward), compiled(backward)
    return forward, backward


def _sweep(functions, start_state, commands, table, parameters, weights) -> tuple[float, np.ndarray]:
    """The cost of ``commands`` ``(m, steps)`` from ``start_state`` and its gradient in them: a
    forward sweep over the chunks (keeping the states), then a backward one (the adjoint carried
    from the record's end to its start)."""
    forward, backward = functions
    steps = commands.shape[1]
    chunks = -(-steps // CHUNK)
    pad = chunks * CHUNK - steps
    padded = [np.pad(a, ((0, 0), (0, pad)), mode="edge") for a in (commands, table[:, :steps], table[:, 1:steps + 1])]
    weight = np.zeros((len(weights), chunks * CHUNK))
    weight[:, :steps] = np.reshape(weights, (-1, 1))
    padded.append(weight)
    states = np.empty((len(start_state), chunks * CHUNK + 1))
    states[:, 0] = start_state
    total = 0.0
    for k in range(chunks):
        part = slice(k * CHUNK, (k + 1) * CHUNK)
        after_each, cost = forward(states[:, k * CHUNK], *[a[:, part] for a in padded[:3]], parameters,
                                   padded[3][:, part])
        states[:, k * CHUNK + 1:(k + 1) * CHUNK + 1] = np.asarray(after_each)
        total += float(cost)
    gradient = np.empty((commands.shape[0], chunks * CHUNK))
    adjoint = np.zeros(len(start_state))
    for k in reversed(range(chunks)):
        backwards = slice((k + 1) * CHUNK - 1, k * CHUNK - 1 if k else None, -1)
        adjoint_start, gradients = backward(adjoint, states[:, backwards], *[a[:, backwards] for a in padded[:3]],
                                            parameters, padded[3][:, backwards])
        adjoint = np.asarray(adjoint_start).ravel()
        gradient[:, backwards] = np.asarray(gradients)
    return total, gradient[:, :steps]


def _solve_window_single(loop, start_state, commands, table, parameters, rows, limits, max_iterations,
                         total_steps, smoothing=0.0, hold=1, substeps=None, compile=False, stages=None):
    """:func:`_solve_window` by single shooting: the commands alone are the variables (scaled to
    ``[0, 1]`` over a finite range), the states are the evaluator's step run forward from
    ``start_state``, and scipy's L-BFGS-B minimises the cost on the gradient of :func:`_sweep`.
    Every iterate is a run the evaluator could make (the commands within range): no trial point
    leaves the model's own dynamics, which is what multiple shooting on the stiff Bouc-Wen half
    car met (docs/controllers.md). ``stages`` keeps the compiled functions between windows."""
    import scipy.optimize

    n_act, steps = commands.shape
    blocks = _blocks(steps, hold)
    n_blocks = int(blocks[-1]) + 1
    held = _held(commands, hold)
    offset, span, v_low, v_high = _command_scaling(commands, limits)
    stages = {} if stages is None else stages
    if "sweep" not in stages:
        stages["sweep"] = _sweep_functions(loop, rows, smoothing, substeps, compile)
    weights = np.array([weight for _, weight in rows]) / total_steps

    def commands_of(v):
        return offset[:, None] + span[:, None] * np.reshape(v, (n_act, n_blocks), order="F")[:, blocks]

    def cost(v):
        value, gradient = _sweep(stages["sweep"], start_state, commands_of(v), table, parameters, weights)
        if not (math.isfinite(value) and np.all(np.isfinite(gradient))):
            raise UserError(f"clairvoyant bound: the run diverged on a command sequence within range ({steps} "
                            f"samples); expected a step that holds the damper's dynamics (the design's substeps)")
        per_block = np.vstack([np.bincount(blocks, row, n_blocks) for row in gradient * span[:, None]])
        return value, per_block.ravel(order="F")

    start = np.clip(((held - offset[:, None]) / span[:, None]).ravel(order="F"),
                    np.tile(v_low, n_blocks), np.tile(v_high, n_blocks))
    bounds = scipy.optimize.Bounds(np.tile(v_low, n_blocks), np.tile(v_high, n_blocks))
    history: list[float] = []   # the solver's objective after each iteration (benchmarks/clairvoyant_half_car.py)
    result = scipy.optimize.minimize(cost, start, jac=True, method="L-BFGS-B", bounds=bounds,
                                     callback=lambda intermediate_result: history.append(intermediate_result.fun),
                                     options={"maxiter": max_iterations, "maxcor": 20, "ftol": SINGLE_TOLERANCE,
                                              "gtol": 1e-9})
    values = commands_of(result.x)
    iterations = int(result.get("nit", 0))   # (none where every command is fixed)
    status = "Solve_Succeeded" if result.success else ("Maximum_Iterations_Exceeded" if iterations >= max_iterations
                                                       else str(result.message))
    # (no states: solve_bound runs the true model from where each window starts)
    return values, None, {"iter_count": iterations, "return_status": status, "success": bool(result.success),
                          "message": str(result.message), "history": history}


def solve_bound(loop: ClosedLoop, time, disturbances: dict, objective: dict, warm_commands=None,
                parameters=None, limits=None, window: float | None = None, overlap: float = 0.0,
                max_iterations: int = 300, periodic: bool = False, smoothing: float = SMOOTHING,
                hessian: str = "exact", command_hold: int = 1, solver_substeps: int | None = None,
                compile: bool = False, shooting: str = "multiple") -> BoundSolution:
    """The command sequence of ``loop``'s actuators that minimises ``objective`` on a known road.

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
        ``(low, high)`` per actuator; default the dampers' command ranges (unlimited actuators).
    window, overlap : float, optional
        Solve in windows of ``window`` s overlapping by ``overlap`` s (module docstring).
    max_iterations : int
        IPOPT's limit per window.
    periodic : bool
        The periodic optimum of a periodic road whose period is the record (the frequency
        benchmark): the state returns to its start, which is free. No windows.
    smoothing : float
        ``e`` of the NLP's smoothed ``|x|`` (:func:`smoothed`; 0: none), in the SI unit of each
        argument. The returned ``objective`` is always the true model's.
    hessian : str
        One of :data:`HESSIANS`: ``exact`` (``Opti``, CasADi's exact Hessian), ``gauss-newton``
        or ``limited-memory`` (the structured NLP, :func:`_solve_window_structured`: its
        derivatives from one per-sample function mapped over the record).
    command_hold : int
        The command is one variable per block of this many samples (held over the block) in
        the NLP; the returned sequence, one command per sample, is what the evaluator replays.
    solver_substeps : int, optional
        RK4 sub-steps of the NLP's step (default the loop's); the objective returned is the
        evaluator's, on its own sub-steps.
    compile : bool
        The structured NLP's per-sample Jacobians, or the single-shooting sweep, compiled to C
        (:mod:`mrcontrol.compiled`, cached on disk: the first solve of a loop compiles them).
    shooting : str
        One of :data:`SHOOTINGS`: ``multiple`` (IPOPT on states and commands, ``hessian``) or
        ``single`` (the commands alone, scipy's L-BFGS-B on the adjoint gradient of the
        evaluator's step, :func:`_solve_window_single`; ``periodic`` needs ``multiple``).
    """
    if shooting not in SHOOTINGS:
        raise UserError(f"clairvoyant bound: shooting {shooting!r}: expected one of {', '.join(SHOOTINGS)}")
    if periodic and shooting != "multiple":
        raise UserError("clairvoyant bound: the periodic optimum (the frequency benchmark) needs shooting = "
                        "'multiple': its start state is a variable")
    if hessian not in HESSIANS:
        raise UserError(f"clairvoyant bound: hessian {hessian!r}: expected one of {', '.join(HESSIANS)}")
    if int(command_hold) != command_hold or command_hold < 1:
        raise UserError(f"clairvoyant bound: command_hold {command_hold!r}: expected a whole number of samples >= 1")
    started = clock.perf_counter()
    time, table, _ = loop._inputs(time, disturbances, None, 0)
    parameters = loop.parameters() if parameters is None else np.asarray(parameters, float)
    steps = len(time) - 1
    rates, _ = loop.equations()
    n_state, n_act = rates.size1_in(0), rates.size1_in(1)
    low, high = loop._limits() if limits is None else (np.broadcast_to(np.asarray(limits[0], float), (n_act,)),
                                                        np.broadcast_to(np.asarray(limits[1], float), (n_act,)))
    if warm_commands is None:
        warm_commands = np.tile(np.where(np.isfinite(low), low, 0.0)[:, None], steps)
    warm_commands = np.clip(np.atleast_2d(np.asarray(warm_commands, float))[:, :steps], low[:, None], high[:, None])
    if warm_commands.shape != (n_act, steps):
        raise UserError(f"clairvoyant bound: the warm start has shape {warm_commands.shape}, expected {(n_act, steps)}")
    rows = objective_rows(loop.signal_names, set(loop.sites), objective)
    state = loop.initial_state()[:n_state]
    length = steps if window is None else max(1, int(round(window / loop.sample_time)))
    keep = steps if window is None else max(1, length - int(round(overlap / loop.sample_time)))
    commands, iterations, start = np.empty((n_act, steps)), 0, 0
    advance = _advance(loop)
    smooth = smoothed(advance, smoothing) is not advance
    stages: dict = {}
    while start < steps:
        stop = min(start + length, steps)
        values, states, stats = _solve_window(loop, state, warm_commands[:, start:stop], table[:, start:stop + 1],
                                              parameters, rows, (low, high), max_iterations, steps,
                                              periodic and window is None, smoothing, hessian,
                                              int(command_hold), solver_substeps, compile, stages, shooting)
        last = stop if stop == steps else min(start + keep, stop)
        commands[:, start:last] = values[:, : last - start]
        if last < steps and (states is None or smooth or solver_substeps not in (None, loop.substeps)):
            # the next window starts where the true model is, not the NLP's
            state = _trajectory(advance, state, commands[:, start:last], table[:, start:last + 1], parameters)[:, -1]
        elif states is not None:
            state = states[:, last - start]
        iterations += int(stats.get("iter_count", 0))
        status = str(stats.get("return_status", ""))
        start = last
    # the objective of the whole sequence on the true model (and on the NLP's smoothed one)
    costs = []
    for level in ((0.0, smoothing) if smooth else (0.0,)):
        advance_map, signals_map, _ = _shooting(loop, steps, level)
        x = _trajectory(smoothed(advance, level), states[:, 0] if periodic else loop.initial_state()[:n_state],
                        commands, table, parameters)
        recorded = np.asarray(signals_map(x[:, :-1], commands, table[:, :-1], np.tile(parameters[:, None], steps)))
        costs.append(sum(weight * float(np.sum(np.square(recorded[row]))) for row, weight in rows) / steps)
    return BoundSolution(commands, costs[0], status, iterations, clock.perf_counter() - started, costs[-1])


def _with_controller(study, design: str, controller):
    """``study`` with ``design``'s controller replaced, its loops on CasADi's virtual machine (a
    replay's loop carries its own road's sequence: compiling it would compile once per road)."""
    spec = study.designs[design]
    return replace(study, designs={**study.designs, design: replace(spec, controller=controller)}, compile=False)


#: the solvers' statuses of a converged bound (IPOPT's; L-BFGS-B's success is said as IPOPT's first)
CONVERGED = ("Solve_Succeeded", "Solved_To_Acceptable_Level")


def _compiles(study) -> bool:
    """Whether the bound's solver functions are compiled: as the study's loops are."""
    from .compiled import default_compile

    return default_compile() if study.compile is None else bool(study.compile)


def bound_loop(study, design: str, model=None) -> ClosedLoop:
    """The loop of clairvoyant ``design`` (plant, dampers, sample time, sub-steps), its law unused."""
    return _with_controller(study, design, Passive()).closed_loop(design, model)


def bound_limits(study, design: str, loop: ClosedLoop) -> tuple[np.ndarray, np.ndarray]:
    """The command limits of ``design``: the dampers' ranges, or ``+-force_max`` of ideal actuators."""
    low, high = loop._limits()
    force_max = study.designs[design].controller.force_max
    if force_max is not None:
        if study.designs[design].actuation != "active":
            raise UserError(f"{study.file}: key 'designs.{design}.force_max': only with actuation = 'active'")
        low, high = np.full_like(low, -force_max), np.full_like(high, force_max)
    return low, high


def _warm_commands(study, scenario, design: str, loop: ClosedLoop, cache, roads=None) -> np.ndarray | None:
    spec = study.designs[design]
    name = spec.controller.warm_start
    if name is None:
        return None
    where = f"{study.file}: key 'designs.{design}.warm_start'"
    if name not in study.designs or study.designs[name].controller.name == Clairvoyant.name:
        causal = [n for n, d in study.designs.items() if d.controller.name != Clairvoyant.name]
        raise UserError(f"{where}: expected a causal design of this file ({', '.join(causal)}), got {name!r}")
    other = study.designs[name]
    if ((other.actuation, other.keep_passive, other.sample_time)
            != (spec.actuation, spec.keep_passive, spec.sample_time)):
        raise UserError(f"{where}: design '{name}' must have the bound's actuation, keep_passive and sample rate")
    response = study.run(scenario, name, cache, roads)
    return np.vstack([response[loop.vehicle.signal(site, "command")] for site in loop.sites])


def replay(study, design: str, commands: np.ndarray, model, time, disturbances, parameters=None,
           noise=0.0, seed=0) -> Response:
    """``commands`` played back through the evaluator on the loop of ``design``."""
    loop = _with_controller(study, design, Playback(commands)).closed_loop(design, model)
    return loop.simulate(time, disturbances, noise=noise, seed=seed, parameters=parameters)


def _solution_key(loop: ClosedLoop, time, disturbances, objective: dict, warm, parameters, limits, options) -> str:
    """A digest of everything a bound's solution follows from: this module's code, CasADi's and
    scipy's versions, the evaluator's step and signals (CasADi's serialisation: the vehicle, the
    dampers, the sub-steps), the road, the vehicle's parameters, the warm start, the limits, the
    objective and the solver's options."""
    import hashlib

    import scipy

    digest = hashlib.sha256(Path(__file__).read_bytes())
    for text in (ca.__version__, scipy.__version__, _advance(loop).serialize(), loop.equations()[1].serialize(),
                 repr(sorted(objective.items())), repr(sorted(options.items()))):
        digest.update(text.encode())
    _, table, _ = loop._inputs(time, disturbances, None, 0)
    for array in (np.asarray(time, float), table, np.asarray(parameters, float), *limits,
                  np.zeros(0) if warm is None else np.asarray(warm, float)):
        digest.update(np.ascontiguousarray(array, float).tobytes())
    return digest.hexdigest()[:32]


def _solve_cached(loop: ClosedLoop, time, disturbances, objective: dict, warm, parameters, limits,
                  options: dict) -> BoundSolution:
    """:func:`solve_bound`, its solution kept in the cache folder (:func:`mrcontrol.compiled.cache_folder`,
    ``bound-DIGEST.npz``, :func:`_solution_key`): the same bound asked again, in this run or the next
    (a report written again), is read back instead of solved; an entry that cannot be read is solved
    again. Written to a temporary name and renamed into place, so an entry is whole or absent."""
    import os
    import tempfile

    from .compiled import cache_folder

    key = _solution_key(loop, time, disturbances, objective, warm, parameters, limits, options)
    path = cache_folder() / f"bound-{key}.npz"
    try:
        with np.load(path) as stored:
            return BoundSolution(stored["commands"], float(stored["objective"]), str(stored["status"]),
                                 int(stored["iterations"]), float(stored["seconds"]), float(stored["model_objective"]))
    except (OSError, KeyError, ValueError):
        pass
    solution = solve_bound(loop, time, disturbances, objective, warm, parameters, limits, **options)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=".bound-", suffix=".part")
        with os.fdopen(handle, "wb") as stream:
            np.savez(stream, commands=solution.commands, objective=solution.objective, status=solution.status,
                     iterations=solution.iterations, seconds=solution.seconds,
                     model_objective=solution.model_objective)
        os.replace(temporary, path)
    except OSError:   # a cache folder that cannot be written: the solution stands, unkept
        pass
    return solution


def run_bound(study, scenario, design: str, cache: LoopStore | None = None,
              roads: dict | None = None) -> Response:
    """Solve clairvoyant ``design`` on ``scenario``'s road and replay it (:meth:`Study.run`'s path);
    ``cache`` keeps the closed loops of the causal design it starts from."""
    spec = study.designs[design]
    controller = spec.controller
    loop = bound_loop(study, design, scenario.model)
    time, disturbances, parameters = study.inputs(scenario, loop, roads)
    objective_rows(loop.signal_names, set(loop.sites), controller.objective, str(study.file),
                   f"designs.{design}.objective.")
    warm = _warm_commands(study, scenario, design, loop, cache, roads)
    options = {"window": controller.window, "overlap": controller.overlap, "max_iterations": controller.max_iterations,
               "smoothing": controller.smoothing, "hessian": controller.hessian,
               "command_hold": controller.command_hold, "solver_substeps": controller.solver_substeps,
               "compile": _compiles(study), "shooting": controller.shooting}
    solution = _solve_cached(loop, time, disturbances, controller.objective, warm, parameters,
                             bound_limits(study, design, loop), options)
    response = replay(study, design, solution.commands, scenario.model, time, disturbances, parameters,
                      scenario.noise, scenario.seed)
    if solution.status not in CONVERGED:
        response = replace(response, notes=(*response.notes, (
            f"clairvoyant bound: the solver stopped ({solution.status}) after {solution.iterations} iterations "
            f"({solution.seconds:.0f} s): its objective is that of the best sequence found, above the bound by how "
            f"much more iterations (max_iterations) would gain")))
    return response


def gain_responder(study):
    """For :func:`mrcontrol.frequency.gain_benchmark`: the bound of a design on each sine road.

    The bound's steady state on a sine road is periodic: it is solved as the periodic optimum
    over one period (``P = round(1 / (f T))`` samples; the state at its end equals the free state
    at its start), warm-started from the design's causal ``warm_start`` over its last period, and
    replayed from rest over the benchmark's settling time and window, each sample taking the
    command of its phase in the period, so that the gain is measured as every design's. The period
    rounded to whole samples puts the periodic constraint up to half a sample off the road's phase
    (1 % of the period at 20 Hz and 1 kHz). A bound by single shooting is left out (``None``): its
    start state is not a variable.
    """
    from .frequency import sine_run

    def respond(design, scenario, frequency):
        controller = study.designs[design].controller
        if controller.shooting != "multiple":   # the periodic optimum's start state is a variable
            return None
        loop = bound_loop(study, design, scenario.model)
        time, disturbances = sine_run(loop, frequency, scenario.speed)
        samples = max(2, int(round(1.0 / (frequency * loop.sample_time))))
        one = {name: values[: samples + 1] for name, values in disturbances.items()}
        warm = None
        if controller.warm_start is not None:
            causal = study.closed_loop(controller.warm_start, scenario.model)
            response = causal.simulate(time, disturbances)
            periods = int((len(time) - 1) // samples) - 1
            start = periods * samples
            warm = np.vstack([response[loop.vehicle.signal(site, "command")][start: start + samples]
                              for site in loop.sites])
        solution = solve_bound(loop, time[: samples + 1], one, controller.objective, warm,
                               limits=bound_limits(study, design, loop), max_iterations=controller.max_iterations,
                               periodic=True, smoothing=controller.smoothing)
        phase = np.mod(time[:-1], 1.0 / frequency) / loop.sample_time
        commands = solution.commands[:, np.clip(np.round(phase).astype(int), 0, samples - 1)]
        return replay(study, design, commands, scenario.model, time, disturbances)

    return respond


def bound_of(study, design: str, present=None) -> str | None:
    """The clairvoyant design that ``design`` is measured against: the bound of the same actuation
    (and ``keep_passive``); for the car's own passive dampers, which every bound's actuation can
    play, else the study's first bound; ``None`` without one (an ideal actuator where the study
    bounds only MR dampers: a bound of what it does not have would make its fraction a number
    without meaning). ``present``: the designs run on the scenario (a bound may run on some
    scenarios only), default every one."""
    bounds = [n for n, d in study.designs.items() if d.controller.name == Clairvoyant.name
              and (present is None or n in present)]
    spec = study.designs[design]
    same = [n for n in bounds if (study.designs[n].actuation, study.designs[n].keep_passive)
            == (spec.actuation, spec.keep_passive)]
    return (same or (bounds if spec.actuation == "passive" else []) or [None])[0]


def achieved_fractions(study, responses: dict) -> dict:
    """``design -> BoundFigures`` (:class:`mrcontrol.results.BoundFigures`: the bound, its objective on the
    design's run, the achieved fraction) over one scenario's ``responses`` (design -> Response), for a
    study with a clairvoyant design (else empty).

    ``achieved_fraction = (J_baseline - J_design) / (J_baseline - J_bound)``, each ``J`` the bound's
    objective on that design's run: 0 for the baseline, 1 for the bound; ``None`` when the bound
    does no better than the baseline.
    """
    result = {}
    for design, response in responses.items():
        bound = bound_of(study, design, responses)
        if bound is None:
            continue
        objective = study.designs[bound].controller.objective
        value = objective_value(response, objective)
        baseline = objective_value(responses[study.baseline], objective)
        best = objective_value(responses[bound], objective)
        fraction = (baseline - value) / (baseline - best) if baseline - best > 1e-12 * abs(baseline) else None
        result[design] = BoundFigures(bound, value, fraction)
    return result
