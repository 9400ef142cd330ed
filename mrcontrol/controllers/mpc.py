"""Linear model predictive control with force limits; its QP solved in the loop by ADMM.

At every sample the law solves, on the nominal vehicle (:func:`~mrcontrol.controllers.nominal.nominal_model`,
discretised with the forces held over ``prediction_step``),

``min sum_{k<N} (x_k' Q x_k + 2 x_k' S u_k + u_k' R u_k) + x_N' P x_N``
subject to ``x_{k+1} = A x_k + B u_k`` and ``|u_k| <= force_max``,

and applies ``u_0``. The states ``x`` are deviations from the static equilibrium on the
road under each wheel now (``wheel_displacement - tyre_deflection``), held over the
horizon. ``Q, R, S`` weigh the body accelerations (heave, and pitch and roll), the
suspension and tyre deflections and the forces, ``z' W z + r u'u`` with the outputs'
dependence on ``u`` in the cross term (:func:`~mrcontrol.controllers.nominal.quadratic_cost`),
times ``prediction_step`` (a rectangle rule). ``P`` is the discrete Riccati solution of
that cost, so without active limits the law is the discrete LQR, whatever the horizon.

**The solver.** The condensed QP ``min 1/2 U'HU + U'(G x)``, ``-u_max <= U <= u_max`` is
scaled so that ``H`` has a unit diagonal and solved by the ADMM iteration of OSQP
(Stellato et al. 2020, Algorithm 1 with the identity constraint matrix, relaxation
``alpha = 1.6``), with the fixed step ``rho = sqrt(lambda_min lambda_max)`` of the scaled
``H`` (Ghadimi et al. 2015) and ``(H + (sigma + rho) I)^-1`` computed once. The
iterations are unrolled into the CasADi law (no solver call in the loop: it compiles
with the rest); their number is twice what the rate ``(sqrt(kappa) - 1) / (sqrt(kappa) + 1)``
(``kappa`` the condition number of the scaled ``H``) needs to reach ``tolerance`` relative
to the limit, a margin for the iterations an active limit costs. The answer is checked
against OSQP through qpsolvers on the QPs of closed-loop runs (``tests/test_mpc.py``).

The law assumes the nominal model's states are measured (as the LQR laws of seed 001
do): the body states from the sensors above the corners (or at the CG), each wheel's
displacement and velocity, and each tyre's deflection. With MR dampers the force goes
through the design's force map (clipped or inverse): the semi-active "clipped MPC".

**Semi-active** (``passivity = True``, docs/controllers.md): the bounds of each move are
the damper's passive band (:mod:`mrcontrol.dampers.band`) instead of ``±force_max``: at
the measured state for the first move, from the static envelope at the stroke velocities
the previous solution predicted for the later ones (a real-time iteration, the law's
state); the force is then inverted to a command (``force_map = "inverse"``). With
``horizon = 1`` on one corner this is the clipped LQR (Giorgetti et al. 2006). The
unrolled solver takes the bounds as inputs (``solver = "admm"``); ``solver = "osqp"``
calls OSQP through qpsolvers from the step instead (:class:`OSQPCallback`).

Examples
--------
>>> from mrcontrol.closedloop import ClosedLoop
>>> from mrcontrol.vehicles import load_vehicle
>>> mpc = MPC(force_max=800.0)
>>> loop = ClosedLoop(load_vehicle("models/sosthene2018_quarter.toml"), actuators=("wheel",),
...                   controller=mpc, force_map="active")
>>> loop.law.measurements
('body_displacement', 'body_velocity', 'wheel_displacement', 'wheel_velocity', 'tyre_deflection')
>>> design = loop.law.design.design
>>> design.iterations, round(design.condition, 2)
(26, 3.74)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import control
import numpy as np

from ..errors import UserError
from .base import INVERSE_MAPS, BuildContext, ControlLaw, Controller
from .nominal import (BODY_SENSORS, NOMINAL_MODES, NominalModel, commands_for_body_forces, design_nominal,
                      measured_states, quadratic_cost, ride_cost_rows)

#: OSQP's over-relaxation and its regularisation of the x-update (Stellato et al. 2020).
RELAXATION = 1.6
SIGMA = 1e-6
#: The most ADMM iterations a law unrolls; a design that needs more is refused.
MAX_ITERATIONS = 400
#: How the law solves its QP: OSQP's ADMM iterations unrolled into the CasADi step, or
#: OSQP itself called through qpsolvers from the step (a CasADi callback, warm-started).
SOLVERS = ("admm", "osqp")


class OSQPCallback(ca.Callback):
    """``(deviation, lower, upper, warm) -> U``: the QP of ``design`` solved by OSQP through
    qpsolvers, warm-started at ``warm``, to ``eps_abs = eps_rel = tolerance``.

    A CasADi callback (Python, called from the step): a loop that holds one is built with
    MX symbols and runs on CasADi's virtual machine (``compile=True`` is refused). It keeps its
    statistics (``calls``, ``iterations``, ``seconds``) and answers a repeated call (the law's
    recorded desired force) from a cache.
    """

    def __init__(self, design: MPCDesign, tolerance: float):
        ca.Callback.__init__(self)
        import scipy.sparse

        self.design, self.tolerance = design, tolerance
        self.hessian = scipy.sparse.csc_matrix(design.hessian)
        self.calls, self.seconds = 0, 0.0
        self.iterations: list[int] = []
        self._last: tuple[bytes, ca.DM] | None = None
        self.construct("mpc_osqp", {})

    def get_n_in(self):
        return 4

    def get_n_out(self):
        return 1

    def get_name_in(self, index):
        return ("deviation", "lower", "upper", "warm")[index]

    def get_name_out(self, index):
        return "forces"

    def get_sparsity_in(self, index):
        return ca.Sparsity.dense(self.design.a.shape[0] if index == 0 else self.design.hessian.shape[0], 1)

    def get_sparsity_out(self, index):
        return ca.Sparsity.dense(self.design.hessian.shape[0], 1)

    def eval(self, arguments):
        import time
        import warnings

        import qpsolvers

        values = [np.asarray(argument, float).ravel() for argument in arguments]
        key = b"".join(v.tobytes() for v in values)
        if self._last is not None and self._last[0] == key:
            return [self._last[1]]
        deviation, lower, upper, warm = values
        start = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            problem = qpsolvers.Problem(self.hessian, self.design.gradient @ deviation, lb=lower, ub=upper)
            solution = qpsolvers.solve_problem(problem, solver="osqp", initvals=warm, eps_abs=self.tolerance,
                                               eps_rel=self.tolerance, polish=False, verbose=False)
        self.seconds += time.perf_counter() - start
        self.calls += 1
        self.iterations.append(int(solution.extras["info"].iter))
        forces = solution.x if solution.x is not None else np.clip(warm, lower, upper)
        result = ca.DM(np.asarray(forces, float))
        self._last = (key, result)
        return [result]


@dataclass(frozen=True)
class MPCDesign:
    """The prediction model, the condensed QP and its solver's settings.

    Attributes
    ----------
    a, b : ndarray
        The discretised nominal model (``prediction_step``, forces held).
    cost : tuple of ndarray
        ``(Q, R, S)`` per step.
    terminal : ndarray
        ``P``, the discrete Riccati solution (the terminal cost).
    lqr_gain : ndarray
        The discrete LQR gain ``K`` (``u = -K x`` without active limits).
    hessian, gradient : ndarray
        ``H`` and ``G`` of the QP ``min 1/2 U'HU + U'(G x)`` over ``U = (u_0, ..., u_{N-1})``,
        the cost divided by its largest curvature (``max diag H = 1``).
    force_max : float
        The limit of every force, N.
    scale : ndarray
        ``t`` with ``U = t * v`` and ``diag(t H t) = 1``.
    rho, condition : float
        The ADMM step and the condition number of the scaled ``H``.
    iterations : int
        ADMM iterations unrolled into the law.
    equilibrium : ndarray
        ``E`` with the static equilibrium ``x_eq = E w`` on constant road heights ``w``.
    states, roads : tuple of str
        The names of ``x`` and of ``w``.
    constant : ndarray
        ``F`` of the cost's part in ``x_0`` alone, divided like ``H`` and ``G``.
    size : float
        What ``H``, ``G`` and ``F`` were divided by: the cost of ``U`` at ``x_0`` is
        ``size (1/2 U'HU + U'G x_0 + x_0'F x_0)`` (:meth:`predicted_cost`).
    stroke_velocity : tuple of ndarray
        ``(V_x, V_U)`` with the predicted stroke velocities of the driven corners at the
        nodes ``0..N`` (node-major) ``V_x x_0 + V_U U``.
    prediction_step : float
        The length of a prediction step, s.
    """

    a: np.ndarray
    b: np.ndarray
    cost: tuple
    terminal: np.ndarray
    lqr_gain: np.ndarray
    hessian: np.ndarray
    gradient: np.ndarray
    force_max: float
    scale: np.ndarray
    rho: float
    condition: float
    iterations: int
    equilibrium: np.ndarray
    states: tuple[str, ...]
    roads: tuple[str, ...]
    constant: np.ndarray | None = None
    size: float = 1.0
    stroke_velocity: tuple[np.ndarray, np.ndarray] | None = None
    prediction_step: float = 0.0

    @property
    def forces(self) -> int:
        return self.b.shape[1]

    @property
    def horizon(self) -> int:
        return self.hessian.shape[0] // self.forces

    def qp(self, deviation, lower=None, upper=None) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``P, q, lb, ub`` of the QP ``min 1/2 U'PU + q'U``, ``lb <= U <= ub`` at the state
        deviation ``deviation`` (what ``qpsolvers.solve_qp`` takes); the bounds are
        ``-force_max`` and ``force_max`` unless given."""
        bound = np.full(self.hessian.shape[0], self.force_max)
        lower = -bound if lower is None else np.asarray(lower, float)
        upper = bound if upper is None else np.asarray(upper, float)
        return self.hessian, self.gradient @ np.asarray(deviation, float), lower, upper

    def predicted_cost(self, deviation, forces) -> float:
        """The cost the QP predicts for the forces ``U`` from the state deviation ``x_0``:
        ``sum_{k<N} (x'Qx + 2x'Su + u'Ru) + x_N'Px_N``."""
        x, u = np.asarray(deviation, float), np.asarray(forces, float)
        return float(self.size * (0.5 * u @ self.hessian @ u + u @ self.gradient @ x + x @ self.constant @ x))

    def recorded_deviations(self, response, vehicle) -> np.ndarray:
        """The state deviations the law saw at each sample of ``response`` (a run on
        ``vehicle``), one column per sample: to solve a run's QPs again offline."""
        states = np.vstack([response[name] for name in self.states])
        roads = np.vstack([response[vehicle.signal(c, "wheel_displacement")]
                           - response[vehicle.signal(c, "tyre_deflection")] for c in vehicle.corner_names])
        return states - self.equilibrium @ roads

    def solver(self, bounded: bool = False) -> ca.Function:
        """``deviation -> U``: the unrolled ADMM iterations, a CasADi function; with
        ``bounded=True``, ``(deviation, lower, upper) -> U``, the bounds of ``U`` inputs
        (the semi-active law's state-dependent band: ``H`` and the iteration stay)."""
        deviation = ca.SX.sym("deviation", self.a.shape[0])
        t = self.scale
        scaled = t[:, None] * self.hessian * t[None, :]
        inverse = ca.DM(np.linalg.inv(scaled + (SIGMA + self.rho) * np.eye(t.size)))
        q = ca.mtimes(ca.DM(t[:, None] * self.gradient), deviation)
        if bounded:
            lower, upper = ca.SX.sym("lower", t.size), ca.SX.sym("upper", t.size)
            low, high = lower / ca.DM(t), upper / ca.DM(t)
        else:
            high = ca.DM(self.force_max / t)
            low = -high
        x = z = y = ca.SX.zeros(t.size)
        for _ in range(self.iterations):   # Stellato et al. (2020), Algorithm 1, with A = I
            x_tilde = ca.mtimes(inverse, SIGMA * x - q + self.rho * z - y)
            relaxed = RELAXATION * x_tilde + (1 - RELAXATION) * z
            z_next = ca.fmin(ca.fmax(relaxed + y / self.rho, low), high)
            y = y + self.rho * (relaxed - z_next)
            x = RELAXATION * x_tilde + (1 - RELAXATION) * x
            z = z_next
        if bounded:
            return ca.Function("mpc_qp", [deviation, lower, upper], [ca.DM(t) * z],
                               ["deviation", "lower", "upper"], ["forces"])
        return ca.Function("mpc_qp", [deviation], [ca.DM(t) * z], ["deviation"], ["forces"])


def prediction(a, b, horizon: int) -> tuple[np.ndarray, np.ndarray]:
    """``Phi, Gamma`` with the stacked states ``(x_0, ..., x_N) = Phi x_0 + Gamma U``.

    Examples
    --------
    >>> import numpy as np
    >>> phi, gamma = prediction(np.array([[2.0]]), np.array([[1.0]]), 2)
    >>> phi.ravel().tolist(), gamma.tolist()            # x_2 = 4 x_0 + 2 u_0 + u_1
    ([1.0, 2.0, 4.0], [[0.0, 0.0], [1.0, 0.0], [2.0, 1.0]])
    """
    n, m = b.shape
    powers = [np.eye(n)]
    for _ in range(horizon):
        powers.append(a @ powers[-1])
    phi = np.vstack(powers)
    gamma = np.zeros(((horizon + 1) * n, horizon * m))
    for k in range(1, horizon + 1):
        for j in range(k):
            gamma[k * n:(k + 1) * n, j * m:(j + 1) * m] = powers[k - 1 - j] @ b
    return phi, gamma


def condensed_qp(a, b, q, r, s, terminal, horizon: int, constant: bool = False):
    """``H, G`` with ``sum_k (x'Qx + 2x'Su + u'Ru) + x_N'Px_N = 1/2 U'HU + U'G x_0 + x_0'F x_0``
    (and ``F`` too with ``constant=True``).

    Examples
    --------
    >>> import numpy as np
    >>> h, g = condensed_qp(np.eye(1), np.eye(1), np.eye(1), np.eye(1), np.zeros((1, 1)), np.eye(1), 1)
    >>> h.tolist(), g.tolist()          # (x0 + u)^2 + x0^2 + u^2: 1/2 (4 u^2) + 2 u x0
    ([[4.0]], [[2.0]])
    """
    n, m = b.shape
    phi, gamma = prediction(a, b, horizon)
    weights = np.kron(np.eye(horizon + 1), q)
    weights[-n:, -n:] = terminal
    cross = np.zeros(((horizon + 1) * n, horizon * m))
    for k in range(horizon):
        cross[k * n:(k + 1) * n, k * m:(k + 1) * m] = s
    hessian = 2 * (gamma.T @ weights @ gamma + np.kron(np.eye(horizon), r) + gamma.T @ cross + cross.T @ gamma)
    gradient = 2 * (gamma.T @ weights @ phi + cross.T @ phi)
    if constant:
        return (hessian + hessian.T) / 2, gradient, phi.T @ weights @ phi
    return (hessian + hessian.T) / 2, gradient


def design_mpc(nominal: NominalModel, roads: tuple[str, ...], *, horizon: int, prediction_step: float, force_max: float,
               acceleration_weight: float, rotation_weight: float, deflection_weight: float,
               tyre_weight: float, force_weight: float, tolerance: float) -> MPCDesign:
    """The :class:`MPCDesign` of ``nominal``, whose road inputs are ``roads`` (module docstring)."""
    plant = nominal.plant
    states = tuple(plant.state_labels)
    rows, weights = ride_cost_rows(nominal, plant.output_labels, acceleration_weight, rotation_weight,
                                   deflection_weight, tyre_weight)
    c, d = nominal.output_rows(rows, nominal.forces)
    q, r, s = quadratic_cost(c, d, weights, force_weight)
    forces = [list(plant.input_labels).index(name) for name in nominal.forces]
    sampled = control.c2d(control.ss(plant.A, plant.B[:, forces], np.eye(len(states)), 0), prediction_step, "zoh")
    a, b = np.asarray(sampled.A), np.asarray(sampled.B)
    q, r, s = q * prediction_step, r * prediction_step, s * prediction_step
    gain, terminal, _ = control.dlqr(a, b, q, r, s)
    hessian, gradient, constant = condensed_qp(a, b, q, r, s, np.asarray(terminal), horizon, constant=True)
    # the cost in N^2 is of order 1e-7 per N^2: a solver's absolute tolerances would stop
    # far from the minimiser; dividing by the largest curvature changes no minimiser
    size = np.diag(hessian).max()
    hessian, gradient, constant = hessian / size, gradient / size, constant / size
    phi, gamma = prediction(a, b, horizon)
    stroke_velocities = tuple(d.replace("deflection", "velocity") for d in stroke_deflections(nominal))
    velocity_rows, _ = nominal.output_rows(stroke_velocities, ())
    stroke_velocity = (np.kron(np.eye(horizon + 1), velocity_rows) @ phi,
                       np.kron(np.eye(horizon + 1), velocity_rows) @ gamma)
    scale = 1.0 / np.sqrt(np.diag(hessian))
    eigenvalues = np.linalg.eigvalsh(scale[:, None] * hessian * scale[None, :])
    condition = float(eigenvalues[-1] / eigenvalues[0])
    rate = (math.sqrt(condition) - 1) / (math.sqrt(condition) + 1)
    # twice what the linear rate gives: active limits slow ADMM down (measured against OSQP)
    iterations = 10 if rate < 1e-12 else max(10, 2 * math.ceil(math.log(tolerance) / math.log(rate)))
    if iterations > MAX_ITERATIONS:
        raise UserError(f"mpc: the scaled QP's condition number is {condition:.3g}, which needs {iterations} ADMM "
                        f"iterations (at most {MAX_ITERATIONS}) for a tolerance of {tolerance:g}: raise "
                        f"acceleration_weight or force_weight, or lower the deflection weights or the horizon")
    road_inputs = [list(plant.input_labels).index(name) for name in roads]
    equilibrium = -np.linalg.solve(plant.A, plant.B[:, road_inputs])
    return MPCDesign(a, b, (q, r, s), np.asarray(terminal), np.asarray(gain), hessian, gradient, force_max, scale,
                     float(math.sqrt(eigenvalues[0] * eigenvalues[-1])), condition, iterations, equilibrium,
                     states, roads, constant, float(size), stroke_velocity, prediction_step)


@dataclass(frozen=True)
class MPCResult:
    """What :meth:`MPC.build` designed (the law's :attr:`~.base.ControlLaw.design`).

    Attributes
    ----------
    design : MPCDesign
        The condensed QP and its solver.
    qp_data : casadi.Function or None
        ``(state, measurements, t) -> (deviation, lower, upper, warm)``: each sample's QP, to check a
        run's QPs offline (tests, benchmarks); ``None`` for the unbounded unrolled law.
    callback : OSQPCallback or None
        With ``solver = "osqp"``: the callback the law calls (it counts the calls and
        iterations, and must live as long as the law).
    """

    design: MPCDesign
    qp_data: ca.Function | None = None
    callback: OSQPCallback | None = None


def stroke_deflections(nominal: NominalModel) -> tuple[str, ...]:
    """The suspension deflections of the driven corners, in the order of ``nominal.forces``."""
    return tuple(force.replace("suspension_force", "suspension_deflection") for force in nominal.forces)


class MPC(Controller):
    """Linear MPC of comfort and deflections with a force limit per corner (module docstring).

    Parameters
    ----------
    force_max : float
        The largest force of every actuator, N.
    horizon : int
        Prediction steps ``N``.
    prediction_step : float
        Their length, s (the law itself runs every sample of the loop).
    acceleration_weight, rotation_weight : float
        Weights of the heave acceleration and of the pitch and roll accelerations.
    deflection_weight, tyre_weight : float
        Weights of every suspension and every tyre deflection.
    force_weight : float
        Weight of every force (> 0).
    tolerance : float
        The QP's accuracy relative to ``force_max``, which sets the ADMM iterations.
    nominal, sensors : str
        As :class:`~mrcontrol.controllers.lqr.ReferenceLQR`: the passive dampers of the
        prediction model and where the body states are measured.
    passivity : bool
        Bound each move by the MR damper's passive band (module docstring); needs an MR
        damper at every driven corner and ``force_map = "inverse"``. ``force_max`` stays
        an outer limit.
    solver : str
        ``"admm"`` (unrolled into the step) or ``"osqp"`` (qpsolvers, from the step; such a
        loop is not compiled), :data:`SOLVERS`.
    """

    name = "mpc"
    units = {"force_max": "N", "prediction_step": "s"}
    #: the weights of the cost, each >= 0 (SI: the cost is in the outputs' own units)
    WEIGHTS = ("acceleration_weight", "rotation_weight", "deflection_weight", "tyre_weight")

    def __init__(self, force_max: float, horizon: int = 20, prediction_step: float = 0.005,
                 acceleration_weight: float = 1.0, rotation_weight: float = 1.0, deflection_weight: float = 0.0,
                 tyre_weight: float = 0.0, force_weight: float = 1e-6, tolerance: float = 1e-6,
                 nominal: str = "as_built", sensors: str = "corners", passivity: bool = False,
                 solver: str = "admm"):
        values: dict[str, float] = {
            "force_max": force_max, "prediction_step": prediction_step, "force_weight": force_weight,
            "acceleration_weight": acceleration_weight, "rotation_weight": rotation_weight,
            "deflection_weight": deflection_weight, "tyre_weight": tyre_weight}
        for key, value in values.items():
            if not (np.isfinite(value) and (value >= 0 if key in self.WEIGHTS else value > 0)):
                bound = ">= 0" if key in self.WEIGHTS else "> 0"
                raise UserError(f"mpc: {key} must be a number {bound}, got {value!r}")
        if not 0 < tolerance < 1:
            raise UserError(f"mpc: tolerance must be between 0 and 1 (relative to force_max), got {tolerance!r}")
        if isinstance(horizon, bool) or not isinstance(horizon, int) or horizon < 1:
            raise UserError(f"mpc: horizon must be a whole number >= 1, got {horizon!r}")
        for key, choice, choices in (("nominal", nominal, NOMINAL_MODES), ("sensors", sensors, BODY_SENSORS),
                                     ("solver", solver, SOLVERS)):
            if choice not in choices:
                raise UserError(f"mpc: {key} must be one of {', '.join(choices)}, got {choice!r}")
        if not isinstance(passivity, bool):
            raise UserError(f"mpc: passivity must be true or false, got {passivity!r}")
        self.force_max, self.horizon, self.prediction_step = force_max, horizon, prediction_step
        self.acceleration_weight, self.rotation_weight = acceleration_weight, rotation_weight
        self.deflection_weight, self.tyre_weight, self.force_weight = deflection_weight, tyre_weight, force_weight
        self.tolerance, self.nominal, self.sensors = tolerance, nominal, sensors
        self.passivity, self.solver = passivity, solver

    @classmethod
    def from_section(cls, section):
        """Read a design table: numbers in their units, ``horizon`` a whole number."""
        arguments = {"force_max": section.positive("force_max", cls.units["force_max"])}
        if "horizon" in section:
            arguments["horizon"] = section.integer("horizon")
        if "tolerance" in section:
            arguments["tolerance"] = section.number("tolerance", "", minimum=0.0, maximum=1.0, strict=True,
                                                    expected="a number above 0 and below 1")
        for key in ("prediction_step", "force_weight") + cls.WEIGHTS:
            if key in section:
                read = section.nonnegative if key in cls.WEIGHTS else section.positive
                arguments[key] = read(key, cls.units.get(key, ""))
        for key, choices in (("nominal", NOMINAL_MODES), ("sensors", BODY_SENSORS), ("solver", SOLVERS)):
            if key in section:
                arguments[key] = section.string(key, choices=choices)
        if "passivity" in section:
            arguments["passivity"] = section.boolean("passivity")
            # the design's own keys (read by mrcontrol.designs): checked here to name the file
            if arguments["passivity"] and section.data.get("actuation", "mr") != "mr":
                raise section.error("actuation", "'mr' with passivity = true (the band is an MR damper's)",
                                    section.data.get("actuation"))
            if arguments["passivity"] and section.data.get("force_map") not in INVERSE_MAPS:
                raise section.error("force_map", "'inverse' or 'inverse_lag' with passivity = true (the force "
                                                 "within the damper's band is asked of the inverse model)",
                                    section.data.get("force_map", "clipped (the default)"))
        return cls(**arguments)

    def build(self, context: BuildContext) -> ControlLaw:
        nominal = design_nominal(context, self.nominal)
        vehicle = context.design_model()
        design = design_mpc(nominal, tuple(vehicle.signal(c, "road") for c in vehicle.corner_names),
                            horizon=self.horizon, prediction_step=self.prediction_step,
                            force_max=self.force_max, acceleration_weight=self.acceleration_weight,
                            rotation_weight=self.rotation_weight, deflection_weight=self.deflection_weight,
                            tyre_weight=self.tyre_weight, force_weight=self.force_weight, tolerance=self.tolerance)
        states = measured_states(context, nominal, design.states, self.sensors)
        roads = ca.vertcat(*[context.signal(corner, "wheel_displacement") - context.signal(corner, "tyre_deflection")
                             for corner in vehicle.corner_names])
        deviation = states - ca.mtimes(ca.DM(design.equilibrium), roads)
        if not self.passivity and self.solver == "admm":
            forces = design.solver()(deviation)[: design.forces]
            return self._stateless(context, commands_for_body_forces(context, nominal.corners, ca.vertsplit(forces)),
                                   design=MPCResult(design))
        size = design.hessian.shape[0]
        state = ca.SX.sym("state", (design.horizon + 1) * design.forces * self.passivity + size)
        previous_velocities, previous_forces = ca.vertsplit(state, [0, state.numel() - size, state.numel()])
        if self.passivity:
            lower, upper = self._band(context, nominal.corners, previous_velocities, design, self.force_max)
        else:
            lower, upper = ca.DM.ones(size) * -self.force_max, ca.DM.ones(size) * self.force_max
        # the QP's answer, a symbol here: the unrolled solver's expression or OSQP's callback
        solution = ca.SX.sym("solution", size)
        next_state = [solution]
        if self.passivity:
            if design.stroke_velocity is None:  # design_mpc predicts them for every design
                raise UserError("mpc: passivity = true needs the design's predicted stroke velocities")
            velocity_free, velocity_forced = design.stroke_velocity
            next_state.insert(0, ca.mtimes(ca.DM(velocity_free), deviation)
                              + ca.mtimes(ca.DM(velocity_forced), solution))
        commands = commands_for_body_forces(context, nominal.corners, ca.vertsplit(solution[: design.forces]))
        # what each sample's QP is, for checking a run's QPs offline (tests, benchmarks)
        qp_data = ca.Function("mpc_qp_data", [state, context.measurement_vector(), ca.SX.sym("t")],
                              [deviation, lower, upper, previous_forces],
                              ["state", "measurements", "t"], ["deviation", "lower", "upper", "warm"])
        if self.solver == "admm":
            admm = design.solver(bounded=True)(deviation, lower, upper)
            substituted = ca.substitute([ca.vertcat(*next_state), ca.vertcat(*commands)], [solution], [admm])
            for corner in list(context.desired):
                context.desired[corner] = ca.substitute(context.desired[corner], solution, admm)
            return context.law(self.name, state, ca.SX.sym("t"), substituted[0], substituted[1],
                               np.zeros(state.numel()), MPCResult(design, qp_data))
        return self._osqp_law(context, design, qp_data, state, deviation, lower, upper, previous_forces, solution,
                              ca.vertcat(*next_state), ca.vertcat(*commands))

    @staticmethod
    def _band(context: BuildContext, corners, previous_velocities, design: MPCDesign, force_max: float):
        """The bounds of ``U`` (body forces, up) from each damper's passive band: at the
        measured state for the first move, from the static envelope at the previous
        solution's predicted stroke velocities for the later ones (module docstring)."""
        from ..dampers.band import instantaneous_band, passive_part, static_envelope

        horizon, count = design.horizon, design.forces
        # the previous solution's nodes 0..N were one sample ago: move k is at node k + T / T_p
        shift = context.sample_time / design.prediction_step
        weights = np.zeros((horizon, horizon + 1))
        for k in range(horizon):
            position = min(k + shift, horizon)
            below = min(int(math.floor(position)), horizon - 1)
            weights[k, below], weights[k, below + 1] = below + 1 - position, position - below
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
                    envelope_low, envelope_high = envelope(predicted[k])
                    low, high = passive_part(envelope_low, envelope_high, predicted[k])
                # tension F in [low, high] is the body force -F; force_max an outer limit
                lower[k][c] = ca.fmin(ca.fmax(-high, -force_max), force_max)
                upper[k][c] = ca.fmax(ca.fmin(-low, force_max), -force_max)
        return ca.vertcat(*[v for row in lower for v in row]), ca.vertcat(*[v for row in upper for v in row])

    def _osqp_law(self, context, design, qp_data, state, deviation, lower, upper, warm, solution, next_state,
                  commands):
        """The law with OSQP's callback between two SX parts, as an MX function (the callback,
        which must outlive the functions that call it, kept on the law's design)."""
        callback = OSQPCallback(design, self.tolerance)
        time = ca.SX.sym("t")
        measured = context.measurement_vector()
        sites = tuple(site for site in context.actuators if site in context.desired)
        desired = ca.vertcat(*[context.desired[site] for site in sites])
        before = ca.Function("mpc_qp_data", [state, measured, time], [deviation, lower, upper, warm])
        after = ca.Function("mpc_after_qp", [state, measured, time, solution], [next_state, commands, desired])
        symbols = [ca.MX.sym("state", state.numel()), ca.MX.sym("measurements", measured.numel()), ca.MX.sym("t")]
        answer = callback(*before(*symbols))
        next_law_state, command, asked = after(*symbols, answer)
        names = ["state", "measurements", "t"]
        function = ca.Function(self.name, symbols, [next_law_state, command], names, ["next_state", "command"])
        desired_function = ca.Function(f"{self.name}_desired_force", symbols, [asked], names, ["desired_force"])
        return ControlLaw(function, tuple(context.measured), tuple(context.actuators), context.sample_time,
                          np.zeros(state.numel()), desired_function, sites, MPCResult(design, qp_data, callback))
