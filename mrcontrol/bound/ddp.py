"""The bound by box-constrained iLQR: differential dynamic programming on the commands, the states run forward.

Control-limited DDP (Tassa, Mansard & Todorov, "Control-limited differential dynamic programming",
ICRA 2014) with the Gauss-Newton second-order terms of the objective (iLQR: Li & Todorov 2004; the
objective is a sum of squares of the recorded signals, ``l_k = r_k' r_k``, so that ``l_xx = 2 C' C``,
``l_uu = 2 D' D``, ``l_ux = 2 D' C`` with ``C, D`` the residuals' Jacobians; the step's own curvature is
dropped). Each iteration is

1. a **backward sweep** over the samples, from the record's end to its start: at each sample the step's
   Jacobians ``A = dF/dx``, ``B = dF/du`` and the residuals' ``C, D`` (the step :func:`smoothed` by
   ``smoothing``, ``solver_substeps`` RK4 sub-steps), the quadratic model ``Q`` of the cost-to-go
   (``Q_x = l_x + A' V_x``, ``Q_xx = l_xx + A' V_xx A``, ...) and, at each command block's first
   sample, the **box-constrained QP in the commands** ``min_du Q_u' du + du' (Q_uu + mu I) du / 2`` within
   the range left to each command, solved exactly by enumerating the active sets (each command free, at its
   low or at its high limit: ``3^m`` candidates, the feasible one of lowest value; :func:`box_qp`): the step
   ``k`` and the feedback ``K`` on the free commands, zero on the clamped ones (Tassa et al., Sec. III),
   and the cost-to-go ``V`` passed back (their Eq. 6 with ``K`` of the free set). A command held over a
   block of ``command_hold`` samples is one decision for the block: inside it the cost-to-go keeps its
   terms in the held command (``W_u, W_uu, W_ux``) until the block's first sample eliminates it;
2. a **forward sweep** on the (smoothed) model itself, ``u_k = clip(u_k + alpha k_k + K_k (x_k' - x_k))``,
   with a backtracking **line search** on ``alpha`` (1 down to 1e-3 over 11 values, Tassa, Erez & Todorov,
   IROS 2012), accepted where the cost decreases (their ``z > 0`` of the expected decrease ``-alpha k'Q_u -
   alpha^2 k'Q_uu k / 2``);
3. the **Levenberg-Marquardt regularisation** ``mu`` of ``Q_uu`` (relative to its largest diagonal term)
   decreased after an accepted step and increased after a failed search, by the schedule of Tassa et al.'s
   iLQG code (factor 1.6, growing while it fails; ``mu`` within ``[MU_MIN, MU_MAX]``).

It stops where a full step (``alpha = 1``) improves the objective by less than :data:`DDP_TOLERANCE` of it
(the design's ``tolerance``, if given),
or where the model expects less than that (docs/controllers.md: measured). As in single shooting every iterate
is a run the evaluator could make (the commands within range, the states those of the step run forward): no
trial state leaves the stiff damper's dynamics; unlike it, each iteration takes a Newton-like step in all
commands at once, so that it converges in tens of iterations, not hundreds.

Both sweeps are CasADi ``mapaccum`` over chunks of :data:`CHUNK` samples (the backward one in reverse sample
order), each sample's Jacobians evaluated inside the backward sweep (no record-length array of Jacobians is
kept); with ``compile`` both are compiled to C once per loop and kept in the on-disk cache of
:mod:`mrcontrol.compiled` (the chunk does not depend on the record's length, the scales, weights and limits
are inputs). Design key ``shooting = "ddp"``.
"""

from __future__ import annotations

import itertools
import math
from types import SimpleNamespace

import casadi as ca
import numpy as np

from ..errors import UserError
from .common import Window, blocks, command_scaling, evaluate_in_place, held, smoothed, step_function
from .problem import BoundOptions

__all__ = ["CHUNK", "DDP_TOLERANCE", "MAX_COMMANDS", "MU_MAX", "MU_MIN", "box_qp", "ddp_functions", "solve_window"]

#: iLQR stops where a full step improves the objective by less than this fraction of it, or where its
#: quadratic model expects less (docs/controllers.md: the measurements that set it)
DDP_TOLERANCE = 1e-7
#: samples per chunk of the sweeps (one compiled library serves every record length of a loop)
CHUNK = 500
#: the box QP enumerates the ``3^m`` active sets of ``m`` commands: up to this many commands
MAX_COMMANDS = 4
#: the regularisation's range (relative to the largest diagonal term of each ``Q_uu``), its first value
#: and its factor (Tassa et al.'s iLQG code: ``lambdaFactor = 1.6``)
MU_MIN, MU_MAX, MU_INIT, MU_FACTOR = 1e-9, 1e10, 1e-6, 1.6
#: the line search's step lengths (Tassa, Erez & Todorov 2012: ``10 .^ linspace(0, -3, 11)``)
ALPHAS = tuple(10.0 ** np.linspace(0.0, -3.0, 11))
#: a command limit beyond this (in scaled units) is no limit: the QP's candidate clamped there is left out
_FAR = 1e20


def box_qp(hessian: ca.SX, gradient: ca.SX, low: ca.SX, high: ca.SX, coupling: ca.SX):
    """``(step, gain, value)`` of ``min_d gradient' d + d' hessian d / 2`` within ``low <= d <= high``
    (SX, ``m`` commands) and the feedback ``gain = -H_ff^-1 coupling_f`` on the free commands of the
    optimum (zero rows on the clamped ones), by enumerating every active set: each command free, at
    ``low`` or at ``high`` (a side beyond ``+-1e20`` is none); the optimum of the convex QP is the
    feasible candidate of lowest value. Exact, with no iteration: ``3^m`` small solves."""
    m, n = coupling.shape
    best_value, best_step, best_gain = ca.SX(np.inf), ca.SX.zeros(m), ca.SX.zeros(m, n)
    for sides in itertools.product((0, -1, 1), repeat=m):
        free = [i for i in range(m) if sides[i] == 0]
        step = [low[i] if sides[i] < 0 else high[i] if sides[i] > 0 else None for i in range(m)]
        feasible = ca.SX(1)
        for i in range(m):
            if sides[i] < 0:
                feasible = ca.logic_and(feasible, low[i] > -_FAR)
            elif sides[i] > 0:
                feasible = ca.logic_and(feasible, high[i] < _FAR)
        gain = ca.SX.zeros(m, n)
        if free:
            clamped = [i for i in range(m) if sides[i] != 0]
            h_ff = hessian[free, free]
            right = gradient[free]
            if clamped:
                right = right + ca.mtimes(hessian[free, clamped], ca.vertcat(*[step[i] for i in clamped]))
            inverse = ca.inv(h_ff) if len(free) > 1 else 1 / h_ff
            solved = -ca.mtimes(inverse, right)
            feedback = -ca.mtimes(inverse, coupling[free, :])
            for j, i in enumerate(free):
                step[i] = solved[j]
                gain[i, :] = feedback[j, :]
                feasible = ca.logic_and(feasible, ca.logic_and(solved[j] >= low[i], solved[j] <= high[i]))
        d = ca.vertcat(*step)
        value = ca.dot(gradient, d) + 0.5 * ca.dot(d, ca.mtimes(hessian, d))
        better = ca.logic_and(feasible, value < best_value)
        best_value = ca.if_else(better, value, best_value)
        best_step = ca.if_else(better, d, best_step)
        best_gain = ca.if_else(better, gain, best_gain)
    return best_step, best_gain, best_value


def ddp_functions(loop, rows, smoothing: float, substeps: int | None, compile: bool, chunk: int = CHUNK,
                  integrator: str | None = None, parameters=None):
    """The two sweeps over a chunk of ``chunk`` samples (module docstring), in scaled commands
    ``u = offset + span v``:

    - ``forward(x0, v0, x_ref, v_ref, step, gain, start, now, after, parameters, offset, span, weights,
      v_low, v_high, alpha)``: the states after each sample, the commands applied and the chunk's cost
      ``sum_k sum_i w_ik s_i(x_k, u_k)^2``; at a block's first sample (``start`` 1)
      ``v = clip(v_ref + alpha step + gain (x - x_ref), v_low, v_high)``, elsewhere the block's command;
    - ``backward(vx, vxx, wu, wuu, wux, x, v, start, now, after, parameters, offset, span, weights,
      v_low, v_high, mu)``, its sequences in reverse sample order: the cost-to-go carried back over the
      chunk (``V_x, V_xx`` in the state, ``W_u, W_uu, W_ux`` in a held command) and, at each block's
      first sample, the step, the gain and the expected decrease's two terms ``k'Q_u`` and ``k'Q_uu k / 2``.

    The step is the evaluator's (``substeps`` sub-steps, default the loop's; RK4, or the exponential
    integrator for the plant of ``parameters``: :func:`~mrcontrol.bound.common.step_function`),
    :func:`smoothed` by ``smoothing``; with ``compile`` both in C (:func:`mrcontrol.compiled.compiled`)."""
    rates, _ = loop.equations()
    m = rates.size1_in(1)
    if m > MAX_COMMANDS:
        raise UserError(f"clairvoyant bound: shooting = 'ddp' solves its box QP for up to {MAX_COMMANDS} commands "
                        f"(3^m active sets); this loop has {m}: use shooting = 'single' or 'multiple'")
    sym = _symbols(loop, rows, smoothing, step_function(loop, substeps, integrator, parameters))
    forward, backward = _chunks(sym, _forward_stage(sym), _backward_stage(sym), chunk)
    if compile:
        from ..compiled import compiled

        forward, backward = compiled(forward), compiled(backward)
    return forward, backward


def _symbols(loop, rows, smoothing: float, step: ca.Function) -> SimpleNamespace:
    """The symbols of one sample shared by both sweeps' stages: the state, the scaled command and the
    constants, the smoothed step and residuals, and the sizes."""
    rates, signals = loop.equations()
    n, m = rates.size1_in(0), rates.size1_in(1)
    n_d, n_p, n_r = rates.size1_in(2), rates.size1_in(3), len(rows)
    x, v = ca.SX.sym("x", n), ca.SX.sym("v", m)
    now, after, parameters = ca.SX.sym("now", n_d), ca.SX.sym("after", n_d), ca.SX.sym("parameters", n_p)
    offset, span, weights = ca.SX.sym("offset", m), ca.SX.sym("span", m), ca.SX.sym("weights", n_r)
    v_low, v_high = ca.SX.sym("v_low", m), ca.SX.sym("v_high", m)
    u = offset + span * v
    smooth_step = smoothed(step, smoothing)
    # a sample of no cost (every weight 0: the padding after a record's last sample) keeps its state,
    # so that the record's end state (a terminal cost's argument) is the padded chunk's last
    scored = ca.sum1(weights) > 0
    state_in, command_in = ca.SX.sym("state", n), ca.SX.sym("command", m)
    step_of = ca.Function("advance_scored", [state_in, command_in, now, after, parameters, weights],
                          [ca.if_else(scored, smooth_step(state_in, command_in, now, after, parameters), state_in)],
                          {"cse": True})
    recorded_of = smoothed(signals, smoothing)
    recorded = recorded_of(x, u, now, parameters)
    return SimpleNamespace(
        n=n, m=m, n_d=n_d, n_p=n_p, n_r=n_r, rows=rows, x=x, v=v, now=now, after=after, parameters=parameters,
        offset=offset, span=span, weights=weights, v_low=v_low, v_high=v_high, step_of=step_of,
        recorded_of=recorded_of, nxt=step_of(x, u, now, after, parameters, weights),
        residual=ca.sqrt(weights) * ca.vertcat(*[recorded[row] for row, _ in rows]),
        common=[now, after, parameters, offset, span, weights, v_low, v_high])


def _forward_stage(sym: SimpleNamespace) -> ca.Function:
    """One sample of the forward sweep: the feedback law at a block's first sample, the block's command
    elsewhere; the next state, the command applied, the sample's cost."""
    n, m, x = sym.n, sym.m, sym.x
    x_ref, v_ref, v_prev = ca.SX.sym("x_ref", n), ca.SX.sym("v_ref", m), ca.SX.sym("v_prev", m)
    k_step, gain, start = ca.SX.sym("step", m), ca.SX.sym("gain", m * n), ca.SX.sym("start")
    alpha = ca.SX.sym("alpha")
    law = ca.fmin(ca.fmax(v_ref + alpha * k_step + ca.mtimes(ca.reshape(gain, m, n), x - x_ref), sym.v_low),
                  sym.v_high)
    applied = ca.if_else(start > 0.5, law, v_prev)
    applied_u = sym.offset + sym.span * applied
    return ca.Function("ddp_stage", [x, v_prev, x_ref, v_ref, k_step, gain, start, *sym.common, alpha],
                       [sym.step_of(x, applied_u, sym.now, sym.after, sym.parameters, sym.weights),
                        applied, ca.sumsqr(ca.sqrt(sym.weights) * ca.vertcat(
                            *[sym.recorded_of(x, applied_u, sym.now, sym.parameters)[row] for row, _ in sym.rows]))],
                       {"cse": True})


def _backward_stage(sym: SimpleNamespace) -> ca.Function:
    """One sample of the backward sweep: its Jacobians and its share of the Riccati recursion, the box QP
    solved at a block's first sample (module docstring)."""
    n, m, x, v, nxt, residual = sym.n, sym.m, sym.x, sym.v, sym.nxt, sym.residual
    a_x, a_v = ca.jacobian(nxt, x), ca.jacobian(nxt, v)
    c_x, c_v = ca.jacobian(residual, x), ca.jacobian(residual, v)
    vx, vxx = ca.SX.sym("vx", n), ca.SX.sym("vxx", n * n)
    wu, wuu, wux = ca.SX.sym("wu", m), ca.SX.sym("wuu", m * m), ca.SX.sym("wux", m * n)
    mu, start = ca.SX.sym("mu"), ca.SX.sym("start")
    v_xx, w_uu, w_ux = ca.reshape(vxx, n, n), ca.reshape(wuu, m, m), ca.reshape(wux, m, n)
    q_x = 2 * ca.mtimes(c_x.T, residual) + ca.mtimes(a_x.T, vx)
    q_u = 2 * ca.mtimes(c_v.T, residual) + ca.mtimes(a_v.T, vx) + wu
    vxx_ax, vxx_av = ca.mtimes(v_xx, a_x), ca.mtimes(v_xx, a_v)
    q_xx = 2 * ca.mtimes(c_x.T, c_x) + ca.mtimes(a_x.T, vxx_ax)
    q_ux = 2 * ca.mtimes(c_v.T, c_x) + ca.mtimes(a_v.T, vxx_ax) + ca.mtimes(w_ux, a_x)
    wux_av = ca.mtimes(w_ux, a_v)
    q_uu = 2 * ca.mtimes(c_v.T, c_v) + ca.mtimes(a_v.T, vxx_av) + wux_av + wux_av.T + w_uu
    q_uu = 0.5 * (q_uu + q_uu.T)
    largest = ca.mmax(ca.diag(q_uu))
    regularised = q_uu + (mu * largest) * ca.SX.eye(m)
    # the range left to each command (scaled), a side beyond _FAR none
    room_low = ca.if_else(sym.v_low > -_FAR, sym.v_low - v, -2 * _FAR)
    room_high = ca.if_else(sym.v_high < _FAR, sym.v_high - v, 2 * _FAR)
    k_opt, k_gain, _ = box_qp(regularised, q_u, room_low, room_high, q_ux)
    new_vx = q_x + ca.mtimes(k_gain.T, ca.mtimes(q_uu, k_opt)) + ca.mtimes(k_gain.T, q_u) + ca.mtimes(q_ux.T, k_opt)
    new_vxx = q_xx + ca.mtimes(k_gain.T, ca.mtimes(q_uu, k_gain)) + ca.mtimes(k_gain.T, q_ux) \
        + ca.mtimes(q_ux.T, k_gain)
    new_vxx = 0.5 * (new_vxx + new_vxx.T)
    first = start > 0.5
    outputs = [ca.if_else(first, new_vx, q_x), ca.if_else(first, ca.vec(new_vxx), ca.vec(q_xx)),
               ca.if_else(first, ca.SX.zeros(m), q_u), ca.if_else(first, ca.SX.zeros(m * m), ca.vec(q_uu)),
               ca.if_else(first, ca.SX.zeros(m * n), ca.vec(q_ux)),
               ca.if_else(first, k_opt, ca.SX.zeros(m)), ca.if_else(first, ca.vec(k_gain), ca.SX.zeros(m * n)),
               ca.if_else(first, ca.dot(k_opt, q_u), 0),
               ca.if_else(first, 0.5 * ca.dot(k_opt, ca.mtimes(q_uu, k_opt)), 0)]
    return ca.Function("ddp_stage_back", [vx, vxx, wu, wuu, wux, x, v, start, *sym.common, mu], outputs,
                       {"cse": True})


def _chunks(sym: SimpleNamespace, stage: ca.Function, stage_back: ca.Function,
            chunk: int) -> tuple[ca.Function, ca.Function]:
    """Both stages mapped over a chunk of ``chunk`` samples, the constants one column repeated inside."""
    n, m, n_d, n_p, n_r = sym.n, sym.m, sym.n_d, sym.n_p, sym.n_r
    seq = {name: ca.MX.sym(name, size, chunk) for name, size in
           (("x_ref", n), ("v_ref", m), ("step", m), ("gain", m * n), ("start", 1), ("now", n_d), ("after", n_d),
            ("weights", n_r), ("x", n), ("v", m))}
    const = {name: ca.MX.sym(name, size) for name, size in
             (("parameters", n_p), ("offset", m), ("span", m), ("v_low", m), ("v_high", m))}
    alpha_in, mu_in = ca.MX.sym("alpha"), ca.MX.sym("mu")

    def repeated(name):
        return ca.repmat(const[name], 1, chunk)

    common_in = [seq["now"], seq["after"], repeated("parameters"), repeated("offset"), repeated("span"),
                 seq["weights"], repeated("v_low"), repeated("v_high")]
    x0, v0 = ca.MX.sym("x0", n), ca.MX.sym("v0", m)
    after_each, applied_each, costs = stage.mapaccum("ddp_stages", chunk, [0, 1], [0, 1])(
        x0, v0, seq["x_ref"], seq["v_ref"], seq["step"], seq["gain"], seq["start"], *common_in,
        ca.repmat(alpha_in, 1, chunk))
    const_in = [const[k] for k in ("parameters", "offset", "span")]
    forward = ca.Function("ddp_chunk", [x0, v0, seq["x_ref"], seq["v_ref"], seq["step"], seq["gain"], seq["start"],
                                        seq["now"], seq["after"], *const_in, seq["weights"], const["v_low"],
                                        const["v_high"], alpha_in],
                          [after_each, applied_each, ca.sum2(costs)])
    carried = [ca.MX.sym("vx", n), ca.MX.sym("vxx", n * n), ca.MX.sym("wu", m), ca.MX.sym("wuu", m * m),
               ca.MX.sym("wux", m * n)]
    back = stage_back.mapaccum("ddp_stages_back", chunk, [0, 1, 2, 3, 4], [0, 1, 2, 3, 4])(
        *carried, seq["x"], seq["v"], seq["start"], *common_in, ca.repmat(mu_in, 1, chunk))
    backward = ca.Function("ddp_chunk_back", [*carried, seq["x"], seq["v"], seq["start"], seq["now"], seq["after"],
                                              *const_in, seq["weights"], const["v_low"], const["v_high"], mu_in],
                           [*[b[:, -1] for b in back[:5]], back[5], back[6], ca.sum2(back[7]), ca.sum2(back[8])])
    return forward, backward


class _Sweeps:
    """The record padded to whole chunks and the two sweeps over it."""

    def __init__(self, functions, window: Window, scales, weights, block: np.ndarray):
        self.forward_chunk, self.backward_chunk = functions
        self.chunk = chunk = self.forward_chunk.size2_in(2)   # the samples of a chunk (its x_ref's columns)
        self.steps = steps = window.steps
        self.chunks = -(-steps // chunk)
        self.length = self.chunks * chunk
        pad = self.length - steps
        self.now = np.pad(window.table[:, :steps], ((0, 0), (0, pad)), mode="edge")
        self.after = np.pad(window.table[:, 1:steps + 1], ((0, 0), (0, pad)), mode="edge")
        self.weights = np.zeros((len(weights), self.length))
        self.weights[:, :steps] = np.reshape(weights, (-1, 1))
        start = np.zeros((1, self.length))
        start[0, :steps] = np.r_[1.0, np.diff(block) != 0]
        start[0, steps:] = 1.0          # the padding: samples of their own, of no cost
        self.start = start
        self.parameters = np.asarray(window.parameters, float)
        self.offset, self.span, v_low, v_high = scales
        self.v_low = np.where(np.isfinite(v_low), v_low, -2 * _FAR)
        self.v_high = np.where(np.isfinite(v_high), v_high, 2 * _FAR)
        self.start_state = np.asarray(window.start_state, float)
        self.n, self.m = len(self.start_state), len(self.offset)
        self.terminal = None if window.terminal is None else np.asarray(window.terminal, float)

    def forward(self, states, commands, step, gain, alpha: float):
        """``(cost, states, commands)`` of the feedback law about ``(states, commands)`` (padded arrays)."""
        new_states = np.empty(states.shape, order="F")
        new_states[:, 0] = self.start_state
        new_commands = np.empty(commands.shape, order="F")
        total, v, chunk = 0.0, commands[:, 0].copy(), self.chunk
        cost = np.zeros(1)
        for k in range(self.chunks):
            part = slice(k * chunk, (k + 1) * chunk)
            evaluate_in_place(self.forward_chunk, [
                new_states[:, k * chunk], v, states[:, part], commands[:, part], step[:, part], gain[:, part],
                self.start[:, part], self.now[:, part], self.after[:, part], self.parameters, self.offset, self.span,
                self.weights[:, part], self.v_low, self.v_high, alpha],
                [new_states[:, k * chunk + 1:(k + 1) * chunk + 1], new_commands[:, part], cost])
            v = new_commands[:, (k + 1) * chunk - 1]
            total += float(cost[0])
        if self.terminal is not None:   # the padding keeps the state: the last column is the record's end
            end = new_states[:, -1]
            total += float(end @ self.terminal @ end)
        return total, new_states, new_commands

    def backward(self, states, commands, mu: float):
        """``(step, gain, k'Q_u, k'Q_uu k / 2)`` of the backward sweep about ``(states, commands)``."""
        n, m, chunk = self.n, self.m, self.chunk
        carried = [np.zeros(n), np.zeros(n * n), np.zeros(m), np.zeros(m * m), np.zeros(m * n)]
        if self.terminal is not None:   # V = x'Px after the last sample: V_x = 2Px, V_xx = 2P
            terminal = 0.5 * (self.terminal + self.terminal.T)
            carried[0], carried[1] = 2 * terminal @ states[:, -1], np.ravel(2 * terminal, order="F")
        step, gain = np.empty((m, self.length)), np.empty((m * n, self.length))
        chunk_step, chunk_gain = np.empty((m, chunk), order="F"), np.empty((m * n, chunk), order="F")
        linear, quadratic = np.zeros(1), np.zeros(1)
        total_linear = total_quadratic = 0.0
        for k in reversed(range(self.chunks)):
            backwards = slice((k + 1) * chunk - 1, k * chunk - 1 if k else None, -1)
            after = [np.empty_like(c) for c in carried]
            evaluate_in_place(self.backward_chunk, [
                *carried, states[:, backwards], commands[:, backwards], self.start[:, backwards],
                self.now[:, backwards], self.after[:, backwards], self.parameters, self.offset, self.span,
                self.weights[:, backwards], self.v_low, self.v_high, mu],
                [*after, chunk_step, chunk_gain, linear, quadratic])
            carried = after
            step[:, backwards], gain[:, backwards] = chunk_step, chunk_gain
            total_linear += float(linear[0])
            total_quadratic += float(quadratic[0])
        return step, gain, total_linear, total_quadratic


def solve_window(window: Window, options: BoundOptions, compile: bool = False, stages: dict | None = None,
                 mu: float = MU_INIT):
    """``(commands, states, stats)`` of one iLQR solve over ``window`` (module docstring; the states are
    those of the solver's model, smoothed). ``stages`` keeps the sweeps' functions between windows;
    ``stats["history"]`` is the objective after each iteration; ``mu`` the first regularisation (a warm
    start at the optimum's neighbour, a receding horizon's, takes full Newton steps from :data:`MU_MIN`)."""
    if window.periodic:
        raise UserError("clairvoyant bound: the periodic optimum needs shooting = 'multiple': its start state is "
                        "a variable")
    hold, max_iterations = options.command_hold, options.max_iterations
    tolerance = options.tolerance or DDP_TOLERANCE
    steps = window.steps
    block = blocks(steps, hold)
    warm = held(window.commands, hold)[:, block]
    offset, span, v_low, v_high = command_scaling(window.commands, window.limits)
    stages = {} if stages is None else stages
    if "ddp" not in stages:
        stages["ddp"] = ddp_functions(window.loop, window.rows, options.smoothing, options.solver_substeps, compile,
                                      integrator=options.solver_integrator, parameters=window.parameters)
    weights = np.array([weight for _, weight in window.rows]) / window.total_steps
    sweeps = _Sweeps(stages["ddp"], window, (offset, span, v_low, v_high), weights, block)
    n, m, length = sweeps.n, sweeps.m, sweeps.length
    start = np.clip((warm - offset[:, None]) / span[:, None], v_low[:, None], v_high[:, None])
    commands = np.pad(start, ((0, 0), (0, length - steps)), mode="edge")
    zero_step, zero_gain = np.zeros((m, length)), np.zeros((m * n, length))
    states = np.tile(sweeps.start_state[:, None], length + 1)
    cost, states, commands = sweeps.forward(states, commands, zero_step, zero_gain, 0.0)

    def diverged(value, where):
        if not (math.isfinite(value) and np.all(np.isfinite(states))):
            raise UserError(f"clairvoyant bound: the run diverged {where} ({steps} samples); expected a step that "
                            f"holds the damper's dynamics (the design's substeps)")

    diverged(cost, "on the warm start")
    factor = 1.0
    history, iterations, status, searches = [cost], 0, "Maximum_Iterations_Exceeded", 0
    while iterations < max_iterations:
        step, gain, linear, quadratic = sweeps.backward(states, commands, mu)
        if not (math.isfinite(linear) and math.isfinite(quadratic)):
            raise UserError(f"clairvoyant bound: the backward sweep met a non-finite cost-to-go ({steps} samples)")
        if -(linear + quadratic) <= tolerance * abs(cost):   # the model expects no gain (a cost of 0: none)
            status = "Solve_Succeeded"
            break
        accepted = False
        for alpha in ALPHAS:
            searches += 1
            trial, trial_states, trial_commands = sweeps.forward(states, commands, step, gain, alpha)
            expected = -(alpha * linear + alpha * alpha * quadratic)
            if math.isfinite(trial) and np.all(np.isfinite(trial_states)) and trial < cost \
                    and (cost - trial) / expected > 0.0:
                accepted = True
                break
        if not accepted:
            factor = max(factor * MU_FACTOR, MU_FACTOR)
            mu = max(mu * factor, MU_MIN)
            if mu > MU_MAX:
                status = "Search_Direction_Becomes_Too_Small"
                break
            continue
        improvement = cost - trial
        cost, states, commands = trial, trial_states, trial_commands
        iterations += 1
        history.append(cost)
        factor = min(factor / MU_FACTOR, 1 / MU_FACTOR)
        mu = max(mu * factor, MU_MIN)
        # (a short step's small gain says the search was cut, not that the optimum is near)
        if alpha == 1.0 and improvement < tolerance * abs(cost):
            status = "Solve_Succeeded"
            break
    values = offset[:, None] + span[:, None] * commands[:, :steps]
    success = status == "Solve_Succeeded"
    return values, states[:, :steps + 1], {"iter_count": iterations, "return_status": status, "success": success,
                                           "line_searches": searches, "regularisation": mu, "history": history}
