"""The bound by single shooting: the commands alone are the variables, L-BFGS-B on the adjoint gradient.

The states are the evaluator's step run forward from the window's start, so every iterate is a
run the evaluator could make (the commands within range): no trial point leaves the model's own
dynamics, which is what multiple shooting on the stiff Bouc-Wen half car met (docs/controllers.md).
The cost and its gradient come from a forward sweep and an adjoint sweep (:func:`sweep`), each a
CasADi ``mapaccum`` over chunks of :data:`CHUNK` samples (:func:`sweep_functions`, compiled once per
loop: the chunk does not depend on the record's length); scipy's L-BFGS-B minimises on the scaled
commands. Design key ``shooting = "single"``.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from ..errors import UserError
from .common import Window, blocks, buffer_of, command_scaling, held, smoothed, step_function
from .problem import BoundOptions

__all__ = ["CHUNK", "SINGLE_TOLERANCE", "forward", "kept_sweep_functions", "solve_window", "sweep",
           "sweep_functions"]

#: single shooting stops where an iteration improves the objective by less than this fraction of it
#: (L-BFGS-B's ``ftol``): on the rigid half car's paved road, about 100 iterations, within 1e-6 of the
#: optimum of 455 iterations (``benchmarks/clairvoyant_half_car.py --shooting single``, docs/controllers.md)
SINGLE_TOLERANCE = 1e-8

#: samples per chunk of the single-shooting sweep (:func:`sweep_functions`): its compiled functions
#: do not depend on the record's length, so one library serves every record of a loop
CHUNK = 500


def sweep_functions(loop, rows, smoothing: float, substeps: int | None, compile: bool, integrator: str | None = None,
                    plant=None):
    """The single-shooting sweep's two functions over a chunk of :data:`CHUNK` samples (both
    mapped over it, in C with ``compile``, kept in the on-disk cache of :mod:`mrcontrol.compiled`):

    - ``forward(start_state, commands, now, after, parameters, weights)``: the states after each
      sample ``(n, CHUNK)`` and the chunk's cost ``sum_k sum_i w_ik s_i(x_k, u_k)^2`` (``weights``
      per residual and sample: 0 on the samples that pad the record's last chunk);
    - ``backward(adjoint, states, commands, now, after, parameters, weights)``, its arguments in
      reverse sample order (``states`` those at the start of each sample): the adjoint carried back
      over each sample, ``lam_k = d(cost_k + lam_{k+1}' x_{k+1}) / dx_k``, and the gradient in
      each command (each sample's reverse mode on its own step: no sweep is run twice).

    The step is the evaluator's (``substeps`` sub-steps, default the loop's; RK4, or the exponential
    integrator for the plant of parameters ``plant``: :func:`~mrcontrol.bound.common.step_function`),
    :func:`smoothed` by ``smoothing``."""
    rates, signals = loop.equations()
    n, m = rates.size1_in(0), rates.size1_in(1)
    state, command = ca.SX.sym("state", n), ca.SX.sym("command", m)
    now, after = ca.SX.sym("now", rates.size1_in(2)), ca.SX.sym("after", rates.size1_in(2))
    parameters, weights = ca.SX.sym("parameters", rates.size1_in(3)), ca.SX.sym("weights", len(rows))
    adjoint = ca.SX.sym("adjoint", n)
    recorded = smoothed(signals, smoothing)(state, command, now, parameters)
    cost = sum(weights[i] * recorded[row] ** 2 for i, (row, _) in enumerate(rows))
    step = smoothed(step_function(loop, substeps, integrator, plant), smoothing)(state, command, now, after,
                                                                               parameters)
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
        from ..compiled import compiled

        forward, backward = compiled(forward), compiled(backward)
    return forward, backward


def kept_sweep_functions(stages: dict, loop, rows, smoothing: float, substeps: int | None, compile: bool,
                         integrator: str | None = None, plant=None):
    """:func:`sweep_functions`, built once per ``stages`` (a solve's dict of built functions) for each
    smoothing, sub-steps and integrator (``None``: the loop's own): the solve's windows and its final
    objectives (:func:`mrcontrol.bound.solve.objectives`) share them."""
    key = ("sweep", smoothing, substeps or loop.substeps, integrator or loop.integrator)
    if key not in stages:
        stages[key] = sweep_functions(loop, rows, smoothing, substeps, compile, integrator, plant)
    return stages[key]


def _padded(commands, table, weights):
    """The sweep's inputs over whole chunks, column-major (each chunk one block of memory): commands and
    disturbances padded with their last column, the weights per residual and sample (0 on the padding)."""
    steps = commands.shape[1]
    chunks = -(-steps // CHUNK)
    pad = chunks * CHUNK - steps
    padded = [np.asfortranarray(np.pad(a, ((0, 0), (0, pad)), mode="edge"))
              for a in (commands, table[:, :steps], table[:, 1:steps + 1])]
    weight = np.zeros((len(weights), chunks * CHUNK), order="F")
    weight[:, :steps] = np.reshape(weights, (-1, 1))
    padded.append(weight)
    return chunks, padded


def _view(block: np.ndarray):
    """The memory of a column-major block, for CasADi's function buffer (read or written in place)."""
    return block.ravel(order="F").data


def forward(functions, start_state, commands, table, parameters, weights) -> tuple[float, np.ndarray]:
    """The cost of ``commands`` ``(m, steps)`` from ``start_state`` (:func:`sweep_functions`' forward sweep)
    and the states at each sample (``n, steps + 1``, the padding after)."""
    chunks, padded = _padded(commands, table, weights)
    return _forward(functions[0], chunks, padded, start_state, parameters)


def _forward(function, chunks, padded, start_state, parameters) -> tuple[float, np.ndarray]:
    buffer, evaluate = buffer_of(function)
    states = np.empty((len(start_state), chunks * CHUNK + 1), order="F")
    states[:, 0] = start_state
    values = np.ascontiguousarray(np.ravel(parameters), dtype=float)
    cost = np.zeros(1)
    total = 0.0
    for k in range(chunks):
        part = slice(k * CHUNK, (k + 1) * CHUNK)
        buffer.set_arg(0, _view(states[:, k * CHUNK]))
        for index, array in enumerate(padded[:3], start=1):
            buffer.set_arg(index, _view(array[:, part]))
        buffer.set_arg(4, values.data)
        buffer.set_arg(5, _view(padded[3][:, part]))
        buffer.set_res(0, _view(states[:, k * CHUNK + 1:(k + 1) * CHUNK + 1]))
        buffer.set_res(1, cost.data)
        evaluate()
        total += float(cost[0])
    return total, states


def sweep(functions, start_state, commands, table, parameters, weights) -> tuple[float, np.ndarray]:
    """The cost of ``commands`` ``(m, steps)`` from ``start_state`` and its gradient in them: a
    forward sweep over the chunks (keeping the states), then a backward one (the adjoint carried
    from the record's end to its start), each chunk's inputs and outputs read and written in place
    by CasADi's function buffers (no conversion through DM)."""
    steps = commands.shape[1]
    chunks, padded = _padded(commands, table, weights)
    total, states = _forward(functions[0], chunks, padded, start_state, parameters)
    # the backward sweep reads every input in reverse sample order: reversed once, then chunk by chunk
    reversed_inputs = [np.asfortranarray(states[:, chunks * CHUNK - 1::-1])]
    reversed_inputs += [np.asfortranarray(array[:, ::-1]) for array in padded]
    gradient = np.empty((commands.shape[0], chunks * CHUNK), order="F")   # in reverse sample order
    adjoints = [np.zeros(len(start_state)), np.zeros(len(start_state))]
    values = np.ascontiguousarray(np.ravel(parameters), dtype=float)
    buffer, evaluate = buffer_of(functions[1])
    for j in range(chunks):
        part = slice(j * CHUNK, (j + 1) * CHUNK)
        buffer.set_arg(0, adjoints[j % 2].data)
        for index, array in zip((1, 2, 3, 4, 6), reversed_inputs):
            buffer.set_arg(index, _view(array[:, part]))
        buffer.set_arg(5, values.data)
        buffer.set_res(0, adjoints[(j + 1) % 2].data)
        buffer.set_res(1, _view(gradient[:, part]))
        evaluate()
    return total, np.ascontiguousarray(gradient[:, ::-1][:, :steps])


def solve_window(window: Window, options: BoundOptions, compile: bool = False, stages: dict | None = None):
    """``(commands, None, stats)`` of one L-BFGS-B solve over ``window`` (the commands scaled to
    ``[0, 1]`` over a finite range; no states: :func:`mrcontrol.bound.solve_bound` runs the true
    model from where each window starts). ``stages`` keeps the compiled functions between windows;
    ``stats["history"]`` is the objective after each iteration (``benchmarks/clairvoyant_half_car.py``)."""
    import scipy.optimize

    hold, max_iterations = options.command_hold, options.max_iterations
    n_act, steps = window.commands.shape
    block = blocks(steps, hold)
    n_blocks = int(block[-1]) + 1
    warm = held(window.commands, hold)
    offset, span, v_low, v_high = command_scaling(window.commands, window.limits)
    functions = kept_sweep_functions({} if stages is None else stages, window.loop, window.rows, options.smoothing,
                                     options.solver_substeps, compile, options.solver_integrator, window.parameters)
    weights = np.array([weight for _, weight in window.rows]) / window.total_steps

    def commands_of(v):
        return offset[:, None] + span[:, None] * np.reshape(v, (n_act, n_blocks), order="F")[:, block]

    def cost(v):
        value, gradient = sweep(functions, window.start_state, commands_of(v), window.table, window.parameters,
                                weights)
        if not (math.isfinite(value) and np.all(np.isfinite(gradient))):
            raise UserError(f"clairvoyant bound: the run diverged on a command sequence within range ({steps} "
                            f"samples); expected a step that holds the damper's dynamics (the design's substeps)")
        per_block = np.vstack([np.bincount(block, row, n_blocks) for row in gradient * span[:, None]])
        return value, per_block.ravel(order="F")

    start = np.clip(((warm - offset[:, None]) / span[:, None]).ravel(order="F"),
                    np.tile(v_low, n_blocks), np.tile(v_high, n_blocks))
    bounds = scipy.optimize.Bounds(np.tile(v_low, n_blocks), np.tile(v_high, n_blocks))
    history: list[float] = []
    result = scipy.optimize.minimize(cost, start, jac=True, method="L-BFGS-B", bounds=bounds,
                                     callback=lambda intermediate_result: history.append(intermediate_result.fun),
                                     options={"maxiter": max_iterations, "maxcor": 20,
                                              "ftol": options.tolerance or SINGLE_TOLERANCE, "gtol": 1e-9})
    values = commands_of(result.x)
    iterations = int(result.get("nit", 0))   # (none where every command is fixed)
    status = "Solve_Succeeded" if result.success else ("Maximum_Iterations_Exceeded" if iterations >= max_iterations
                                                       else str(result.message))
    return values, None, {"iter_count": iterations, "return_status": status, "success": bool(result.success),
                          "message": str(result.message), "history": history}
