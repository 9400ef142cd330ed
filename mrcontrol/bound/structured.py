"""The bound by multiple shooting on the structured NLP: IPOPT through ``nlpsol`` with its derivatives given.

One per-sample function (:func:`stage_functions`: the scaled next state and the residuals, the
step's Jacobian, the residuals' Jacobian and, for ``gauss-newton``, ``2 J_r' J_r``) is mapped once
over the samples; the constraints, the objective, the constraints' Jacobian, the objective's gradient
and the Hessian are put in place by fixed sparse gathers (:func:`gather`): no AD through the mapped
step. The command may be held over blocks (one variable per block); the NLP's step may take fewer
sub-steps than the evaluator's. Design key ``hessian`` other than ``exact``.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from ..errors import UserError
from .common import IPOPT_OPTIONS, Window, blocks, command_scaling, held, smoothed, state_limits, step_function, \
    trajectory
from .problem import BoundOptions

__all__ = ["gather", "solve_window", "stage_functions"]


def stage_functions(loop, rows, smoothing: float, substeps: int | None, hessian: str, plant=None):
    """One sample of the structured NLP in scaled variables, as three SX functions of ``(xi, v, now, after,
    parameters, state_scale, offset, span, weights)`` (``x = state_scale xi``, ``u = offset + span v``, the
    residuals ``sqrt(weights) s``; the scales are inputs, so that the functions are the same for every solve of
    a loop and :func:`mrcontrol.compiled.compiled` finds them in its cache; ``plant``: the parameters whose
    matrices an exponential loop's step holds): ``value`` (the scaled next state and the residuals, whose
    squares sum to the objective), ``step_jacobian`` (the next state's Jacobian in ``(xi, v)``, its nonzeros)
    and ``residual_jacobian`` (the residuals' Jacobian and, for ``gauss-newton``, the upper triangle of ``2 J_r'
    J_r``, both dense, column by column); and the sparsity of the next state's Jacobian."""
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
    step = smoothed(step_function(loop, substeps, parameters=plant), smoothing)
    nxt = step(x, u, now, after, parameters) / state_scale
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


def gather(rows, cols, shape):
    """The sparsity of triplets ``(rows, cols)`` and the 0/1 matrix that maps the vector of their
    values, in the triplets' order, to that sparsity's nonzeros (duplicates summed).

    >>> sparsity, matrix = gather([0, 1, 0], [0, 0, 0], (2, 1))
    >>> sparsity.nnz(), ca.mtimes(matrix, ca.DM([1.0, 2.0, 3.0])).full().ravel().tolist()
    (2, [4.0, 2.0])
    """
    import scipy.sparse

    rows, cols = np.asarray(rows, np.int64), np.asarray(cols, np.int64)
    unique, where = np.unique(cols * shape[0] + rows, return_inverse=True)   # CasADi's column-major order
    colind = np.searchsorted(unique // shape[0], np.arange(shape[1] + 1)).astype(np.int64)
    sparsity = ca.Sparsity(shape[0], shape[1], colind, (unique % shape[0]).astype(np.int64))
    matrix = scipy.sparse.csc_matrix((np.ones(len(where)), (where, np.arange(len(where)))),
                                     shape=(len(unique), len(where)))
    matrix.sort_indices()
    gathered = ca.DM(ca.Sparsity(matrix.shape[0], matrix.shape[1], matrix.indptr.astype(np.int64),
                                 matrix.indices.astype(np.int64)), matrix.data)
    return sparsity, gathered


def _functions(window: Window, options: BoundOptions, compile: bool, stages: dict):
    """:func:`stage_functions` of the window's loop, built once per solve (kept in ``stages``
    from one window to the next), the Jacobians compiled with ``compile``."""
    if "functions" not in stages:
        value, step_jacobian, residual_jacobian, next_sparsity = stage_functions(
            window.loop, window.rows, options.smoothing, options.solver_substeps, options.hessian, window.parameters)
        if compile:
            from ..compiled import compiled

            # (the value stays on the virtual machine: nlpsol differentiates it once, for the final multipliers)
            step_jacobian, residual_jacobian = compiled(step_jacobian), compiled(residual_jacobian)
        stages["functions"] = value, step_jacobian, residual_jacobian, next_sparsity
    return stages["functions"]


def _nlp(window: Window, options: BoundOptions, functions, scales, block: np.ndarray):
    """The NLP ``{x, f, g}`` in the decision vector ``z = (vec(XI), vec(V))`` and ``nlpsol``'s
    options with its derivatives (``grad_f``, ``jac_g``, ``hess_lag`` for ``gauss-newton``)."""
    value, step_jacobian, residual_jacobian, next_sparsity = functions
    state_scale, offset, span = scales
    hold = options.command_hold
    n, (n_act, steps) = len(window.start_state), window.commands.shape
    n_blocks = int(block[-1]) + 1
    n_res, width = len(window.rows), n + n_act
    n_x = n * (steps + 1)
    n_z = n_x + n_act * n_blocks
    z = ca.MX.sym("z", n_z)
    xi = ca.reshape(z[:n_x], n, steps + 1)
    v = ca.reshape(z[n_x:], n_act, n_blocks)
    v_samples = v[:, block.tolist()] if hold > 1 else v
    weights = np.array([weight for _, weight in window.rows]) / window.total_steps
    arguments = [xi[:, :-1], v_samples, ca.DM(window.table[:, :-1]), ca.DM(window.table[:, 1:])] + [
        ca.DM(np.tile(np.reshape(constant, (-1, 1)), steps)) for constant in (window.parameters, state_scale, offset,
                                                                               span, weights)]
    nxt, residual = value.map(steps)(*arguments)
    g = ca.vec(xi[:, 1:] - nxt)
    n_g = n * steps
    f = ca.sumsqr(residual)
    sample = np.arange(steps)
    # the columns of z holding sample k's (xi_k, v_b(k)): (width, steps)
    columns = np.vstack([(sample * n)[None, :] + np.arange(n)[:, None],
                         (n_x + block * n_act)[None, :] + np.arange(n_act)[:, None]])
    # the constraints' Jacobian: I on xi_{k+1} (rows k n + i), -J_next on (xi_k, v_b(k))
    local_rows, local_cols = (np.asarray(a, np.int64) for a in next_sparsity.get_triplet())
    triplet_rows = [((sample * n)[None, :] + local_rows[:, None]).ravel(order="F"),
                    ((sample * n)[None, :] + np.arange(n)[:, None]).ravel(order="F")]
    triplet_cols = [columns[local_cols, :].ravel(order="F"),
                    (((sample + 1) * n)[None, :] + np.arange(n)[:, None]).ravel(order="F")]
    values = [-ca.vec(step_jacobian.map(steps)(*arguments)), ca.DM.ones(n * steps)]
    if window.periodic:   # the state at the end equals the (free) state at the start
        g = ca.vertcat(g, xi[:, -1] - xi[:, 0])
        triplet_rows += [n_g + np.arange(n), n_g + np.arange(n)]
        triplet_cols += [n * steps + np.arange(n), np.arange(n)]
        values += [ca.DM.ones(n), -ca.DM.ones(n)]
        n_g += n
    jac_sparsity, jac_gather = gather(np.concatenate(triplet_rows), np.concatenate(triplet_cols), (n_g, n_z))
    jacobian = ca.MX(jac_sparsity, ca.mtimes(jac_gather, ca.vertcat(*values)))
    # the objective's gradient 2 J_r' r, per sample, summed into its columns
    derivatives = residual_jacobian.map(steps)(*arguments)
    j_res = ca.reshape(derivatives[0] if isinstance(derivatives, (list, tuple)) else derivatives,
                       n_res, width * steps)
    per_sample = sum(ca.reshape(j_res[i, :], width, steps) * ca.repmat(residual[i, :], width, 1)
                     for i in range(n_res))
    grad_sparsity, grad_gather = gather(columns.ravel(order="F"), np.zeros(width * steps, np.int64), (n_z, 1))
    gradient = ca.densify(ca.MX(grad_sparsity, ca.mtimes(grad_gather, 2 * ca.vec(per_sample))))
    empty = ca.MX.sym("p", 0)
    solver_options = {"print_time": False,
                      "grad_f": ca.Function("grad_f", [z, empty], [f, gradient], ["x", "p"], ["f", "grad_f_x"]),
                      "jac_g": ca.Function("jac_g", [z, empty], [g, jacobian], ["x", "p"], ["g", "jac_g_x"])}
    ipopt = {**IPOPT_OPTIONS, "max_iter": options.max_iterations}
    if options.hessian == "gauss-newton":
        upper_i, upper_j = np.array([(i, j) for j in range(width) for i in range(j + 1)]).T
        h_rows, h_cols = columns[upper_i, :].ravel(order="F"), columns[upper_j, :].ravel(order="F")
        h_sparsity, h_gather = gather(np.minimum(h_rows, h_cols), np.maximum(h_rows, h_cols), (n_z, n_z))
        lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", n_g)
        hess = ca.MX(h_sparsity, lam_f * ca.mtimes(h_gather, ca.vec(derivatives[1])))
        solver_options["hess_lag"] = ca.Function("hess_lag", [z, empty, lam_f, lam_g], [hess],
                                                 ["x", "p", "lam_f", "lam_g"], ["hess_gamma_x_x"])
    else:
        ipopt["hessian_approximation"] = "limited-memory"
    solver_options["ipopt"] = ipopt
    return {"x": z, "f": f, "g": g}, solver_options


def solve_window(window: Window, options: BoundOptions, compile: bool = False, stages: dict | None = None):
    """``(commands, states, stats)`` of one IPOPT solve of the structured NLP over ``window``.
    ``compile``: the per-sample Jacobians compiled to C (:func:`mrcontrol.compiled.compiled`, kept in
    its on-disk cache: the first solve of a loop compiles, every later one loads); ``stages``: a dict
    that keeps them from one window to the next."""
    hold = options.command_hold
    n, (n_act, steps) = len(window.start_state), window.commands.shape
    block = blocks(steps, hold)
    n_blocks = int(block[-1]) + 1
    warm = held(window.commands, hold)
    advance = step_function(window.loop, parameters=window.parameters)
    guess = trajectory(advance, window.start_state, warm[:, block], window.table,
                       window.parameters)
    offset, span, v_low, v_high = command_scaling(window.commands, window.limits)
    state_scale = np.maximum(np.abs(guess).max(axis=1), 1e-6)
    functions = _functions(window, options, compile, {} if stages is None else stages)
    problem, solver_options = _nlp(window, options, functions, (state_scale, offset, span), block)
    solver = ca.nlpsol("bound", "ipopt", problem, solver_options)
    n_x = n * (steps + 1)
    n_z = n_x + n_act * n_blocks
    lbx, ubx = np.full(n_z, -np.inf), np.full(n_z, np.inf)
    # the dampers' invariant ranges (widened to hold the warm start's RK4 trajectory)
    state_low, state_high = state_limits(window.loop)
    lbx[:n_x] = np.tile(np.minimum(state_low, guess.min(axis=1)) / state_scale, steps + 1)
    ubx[:n_x] = np.tile(np.maximum(state_high, guess.max(axis=1)) / state_scale, steps + 1)
    if not window.periodic:
        lbx[:n] = ubx[:n] = np.asarray(window.start_state) / state_scale
    lbx[n_x:], ubx[n_x:] = np.tile(v_low, n_blocks), np.tile(v_high, n_blocks)
    start = np.concatenate([(guess / state_scale[:, None]).ravel(order="F"),
                            ((warm - offset[:, None]) / span[:, None]).ravel(order="F")])
    result = solver(x0=np.clip(start, lbx, ubx), lbx=lbx, ubx=ubx, lbg=0.0, ubg=0.0)
    stats = solver.stats()
    if not stats.get("success") and stats.get("return_status") not in ("Maximum_Iterations_Exceeded",
                                                                         "Solved_To_Acceptable_Level"):
        raise UserError(f"clairvoyant bound: IPOPT failed ({stats.get('return_status')}) on a window of "
                        f"{steps} samples")
    solution = np.asarray(result["x"]).ravel()
    states = solution[:n_x].reshape(n, steps + 1, order="F") * state_scale[:, None]
    values = offset[:, None] + span[:, None] * solution[n_x:].reshape(n_act, n_blocks, order="F")
    return values[:, block], states, stats
