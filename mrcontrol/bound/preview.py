"""Preview control: the bound's solver in a receding horizon on the road a preview sensor sees ahead.

At each controller sample ``k`` the command sequence over the next ``H = max(1, round(preview / T))``
samples is optimised by the box-constrained iLQR of :mod:`mrcontrol.bound.ddp` (the bound's objective
and limits, the evaluator's step smoothed as in the bound), from the car's state at ``k`` (measured
whole, as the bound knows it) on the road *as previewed*: ``previewed`` (a preview sensor's reading,
noise and all; default the true road). The first command is applied to the true model (the evaluator's
step on the true road), the plan is shifted by one sample and warm-starts the next solve. The horizon
ends at the record's end (the road beyond is not known); with ``terminal`` the cost ``x' P x`` of the
state after the horizon's last sample is added (:func:`riccati_terminal`: the discrete Riccati solution
of the step linearised at rest, so that with an unlimited actuator, a linear car and no road ahead the
law is the LQR of the same weights).

With a preview of at least the record's length the first solve is the clairvoyant bound itself, and each
later one starts at its own optimum (Bellman): preview control spans the range between a causal law
(``preview = 0``: one sample ahead, the step's own interpolation of the road) and the bound.
Tassa, Mansard & Todorov (ICRA 2014) for the solver; for road preview in suspensions e.g. Hac (1992),
"Optimal linear preview control of active vehicle suspension", Vehicle System Dynamics 21.

Examples
--------
>>> import numpy as np
>>> from mrcontrol.closedloop import ClosedLoop
>>> from mrcontrol.controllers import Passive
>>> from mrcontrol.vehicles import load_vehicle
>>> loop = ClosedLoop(load_vehicle("models/sosthene2018_quarter.toml"), actuators=("wheel",),
...                   controller=Passive(), force_map="active")
>>> time = loop.time_grid(0.05)
>>> road = {"road": np.where(time > 0.01, 0.01, 0.0)}
>>> run = solve_preview(loop, time, road, {"body_acceleration": 1.0}, 0.01, limits=(-50.0, 50.0))
>>> run.commands.shape, bool(np.abs(run.commands).max() <= 50.0 + 1e-9)
((1, 50), True)
"""

from __future__ import annotations

import time as clock
from dataclasses import dataclass

import casadi as ca
import numpy as np
import scipy.linalg

from ..closedloop import ClosedLoop
from ..errors import UserError
from ..execution import say_doing
from . import ddp
from .common import Window, limits_of, smoothed, step_function, warm_start
from .problem import BoundOptions, objective_rows
from .solve import objectives

__all__ = ["PreviewSolution", "preview_steps", "previewed_road", "riccati_terminal", "solve_preview"]


@dataclass(frozen=True)
class PreviewSolution:
    """A preview law's run.

    Attributes
    ----------
    commands : ndarray
        ``(actuators, samples)``: the command applied at each sample.
    objective : float
        The bound's objective of the run on the true model (the evaluator's replay gives the same).
    seconds : float
        Wall time of the whole run.
    per_sample : float
        s: the mean compute of one controller sample (the solve and the shift).
    worst_sample : float
        s: the longest.
    iterations : float
        iLQR iterations per controller sample, mean.
    """

    commands: np.ndarray
    objective: float
    seconds: float
    per_sample: float
    worst_sample: float
    iterations: float


def preview_steps(preview: float, sample_time: float) -> int:
    """The horizon in samples of ``preview`` seconds: ``max(1, round(preview / sample_time))`` (0 s: the
    one sample ahead the step already interpolates over).

    >>> preview_steps(0.2, 0.001), preview_steps(0.0, 0.001)
    (200, 1)
    """
    return max(1, int(round(preview / sample_time)))


def previewed_road(loop: ClosedLoop, time, disturbances: dict, noise: float, speed: float, seed: int) -> dict:
    """The road of ``disturbances`` as a preview sensor ahead of each front wheel reads it: each track's
    leading corner (the largest ``x`` at its ``y``) sees its road plus white Gaussian noise of ``noise`` m
    rms at each sample (seeded; its velocity the noise's slope between samples, as a derivative of the
    reading), and the corners behind it see that reading delayed by their distance over ``speed``
    (the evaluator's delay of the rear road). ``noise`` 0: the road itself."""
    previewed = dict(disturbances)
    if not noise:
        return previewed
    time = np.asarray(time, float)
    corners = loop.vehicle.parameters.corners
    rng = np.random.default_rng(seed)
    readings = {}
    for corner in sorted(corners, key=lambda c: -c.x):
        leader = max((c for c in corners if abs(c.y - corner.y) < 1e-9), key=lambda c: c.x)
        if leader.name not in readings:
            readings[leader.name] = noise * rng.standard_normal(len(time))
        delay = (leader.x - corner.x) / speed if speed else 0.0
        error = np.interp(time - delay, time, readings[leader.name], left=0.0)
        name = loop.vehicle.signal(corner.name, "road")
        if name in previewed:
            previewed[name] = np.asarray(previewed[name], float) + error
            velocity = name + "_velocity"
            if velocity in previewed:
                previewed[velocity] = np.asarray(previewed[velocity], float) + np.gradient(error, time)
    return previewed


def riccati_terminal(loop: ClosedLoop, rows, weights, parameters, limits, smoothing: float) -> np.ndarray:
    """``P`` of the infinite-horizon cost ``x' P x`` of the step linearised at rest (the state 0, the command
    0 within its limits, no road): the stabilising solution of the discrete Riccati equation with
    ``Q = C'C``, ``R = D'D``, ``N = C'D``, ``C, D`` the residuals' (``sqrt(weights) s``) Jacobians."""
    rates, signals = loop.equations()
    n, m, q = rates.size1_in(0), rates.size1_in(1), rates.size1_in(2)
    x, u = ca.SX.sym("x", n), ca.SX.sym("u", m)
    rest = np.zeros(q)
    nxt = smoothed(step_function(loop, parameters=parameters), smoothing)(x, u, rest, rest, parameters)
    recorded = smoothed(signals, smoothing)(x, u, rest, parameters)
    residual = ca.sqrt(ca.DM(weights)) * ca.vertcat(*[recorded[row] for row, _ in rows])
    low, high = limits
    at = np.clip(np.zeros(m), low, high)
    jacobians = ca.Function("linearised", [x, u], [ca.jacobian(nxt, x), ca.jacobian(nxt, u),
                                                   ca.jacobian(residual, x), ca.jacobian(residual, u)])
    a, b, c, d = (np.asarray(j) for j in jacobians(np.zeros(n), at))
    try:
        p = scipy.linalg.solve_discrete_are(a, b, c.T @ c, d.T @ d, s=c.T @ d)
    except (np.linalg.LinAlgError, ValueError) as error:
        raise UserError(f"preview: terminal = 'riccati' needs a stabilising Riccati solution of the step "
                        f"linearised at rest ({error}): weigh the force (objective key 'force') or use "
                        f"terminal = 'none'") from None
    return 0.5 * (p + p.T)


def solve_preview(loop: ClosedLoop, time, disturbances: dict, objective: dict, preview: float,
                  previewed: dict | None = None, warm_commands=None, parameters=None, limits=None,
                  options: BoundOptions | None = None, terminal: bool = False, compile: bool = False,
                  ) -> PreviewSolution:
    """The run of the preview law (module docstring) on ``disturbances``.

    Parameters
    ----------
    loop, time, disturbances, objective, warm_commands, parameters, limits
        As :func:`~mrcontrol.bound.solve_bound` (the warm start is the first plan's).
    preview : float
        s: the horizon of road seen ahead (:func:`preview_steps`).
    previewed : dict, optional
        The disturbances as the preview sensor sees them (:func:`previewed_road`); default the true ones.
    options : BoundOptions, optional
        The solver's (its ``shooting`` is ``ddp``; ``max_iterations`` per controller sample).
    terminal : bool
        The Riccati terminal cost (:func:`riccati_terminal`).
    compile : bool
        The sweeps and the true step compiled to C (cached on disk).
    """
    options = BoundOptions(shooting="ddp") if options is None else options
    if options.shooting != "ddp" or options.window is not None:
        raise UserError("preview: the receding horizon is solved by box-constrained iLQR (shooting = 'ddp'), "
                        "one horizon at a time (no window)")
    started = clock.perf_counter()
    time, table, _ = loop.input_table(time, disturbances, None, 0)
    _, seen, _ = loop.input_table(time, disturbances if previewed is None else previewed, None, 0)
    parameters = loop.parameters() if parameters is None else np.asarray(parameters, float)
    steps, horizon = len(time) - 1, preview_steps(preview, loop.sample_time)
    rates, _ = loop.equations()
    n_state, n_act = rates.size1_in(0), rates.size1_in(1)
    low, high = limits_of(loop, limits)
    plan = warm_start(warm_commands, low, high, steps)[:, :horizon]
    rows = objective_rows(loop.signal_names, set(loop.sites), objective)
    weights = np.array([weight for _, weight in rows]) / horizon
    cost_to_go = riccati_terminal(loop, rows, weights, parameters, (low, high), options.smoothing) \
        if terminal else None
    advance = step_function(loop, parameters=parameters)
    if compile:
        from ..compiled import compiled

        advance = compiled(advance)
    # sweeps over chunks of the horizon (at most the bound's): no padded samples but at the record's end
    stages = {"ddp": ddp.ddp_functions(loop, rows, options.smoothing, options.solver_substeps, compile,
                                       min(horizon, ddp.CHUNK), options.solver_integrator, parameters)}
    state = loop.initial_state()[:n_state]
    commands, seconds, iterations = np.empty((n_act, steps)), np.empty(steps), 0
    say_doing(f"preview control: {steps} samples, {horizon} ahead")
    try:
        for k in range(steps):
            tick = clock.perf_counter()
            length = min(horizon, steps - k)
            window = Window(loop, state, plan[:, :length], seen[:, k:k + length + 1], parameters, rows, (low, high),
                            horizon, terminal=cost_to_go)
            values, _, stats = ddp.solve_window(window, options, compile, stages, ddp.MU_MIN)
            commands[:, k] = values[:, 0]
            iterations += int(stats["iter_count"])
            plan = np.hstack([values[:, 1:], values[:, -1:]])
            seconds[k] = clock.perf_counter() - tick
            state = np.asarray(advance(state, values[:, 0], table[:, k], table[:, k + 1], parameters)).ravel()
    finally:
        say_doing("")
    whole = Window(loop, loop.initial_state()[:n_state], commands, table, parameters, rows, (low, high), steps)
    objective_value = objectives(whole, commands, None, 0.0, compile)[0]
    return PreviewSolution(commands, objective_value, clock.perf_counter() - started, float(seconds.mean()),
                           float(seconds.max()), iterations / steps)
