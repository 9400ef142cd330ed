"""The linear MPC's condensed QP and its ADMM solver, unrolled into a CasADi function.

:func:`design_mpc` discretises the nominal model, builds the cost and its Riccati terminal
cost, condenses the horizon into ``min 1/2 U'HU + U'(G x)`` (:func:`prediction`,
:func:`condensed_qp`) and sets the ADMM step and iterations; :meth:`MPCDesign.solver` unrolls
those iterations (OSQP's, Stellato et al. 2020, one iteration :func:`admm_iteration`), or, for the
law's C code, calls one iteration's function for most of them (``outlined=True``, the same
answer to the bit). :mod:`mrcontrol.controllers.mpc` says why each choice and builds the law on them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import control
import numpy as np

from ..errors import UserError
from .nominal import NominalModel, quadratic_cost, ride_cost_rows

__all__ = ["MAX_ITERATIONS", "RELAXATION", "SIGMA", "WRITTEN_OUT", "MPCDesign", "admm_iteration", "condensed_qp",
           "design_mpc", "prediction", "stroke_deflections"]

#: OSQP's over-relaxation and its regularisation of the x-update (Stellato et al. 2020).
RELAXATION = 1.6
SIGMA = 1e-6
#: The most ADMM iterations a law unrolls; a design that needs more is refused.
MAX_ITERATIONS = 400
#: The ADMM iterations an outlined solver still writes out (:meth:`MPCDesign.solver`).
WRITTEN_OUT = 2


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

    def solver(self, bounded: bool = False, outlined: bool = False) -> ca.Function:
        """``deviation -> U``: the unrolled ADMM iterations, an SX function; with ``bounded=True``,
        ``(deviation, lower, upper) -> U``, the bounds of ``U`` inputs (the semi-active law's
        state-dependent band: ``H`` and the iteration stay).

        With ``outlined=True`` (where it is exact, else the unrolled solver) the same operations,
        but the iterations after the first :data:`WRITTEN_OUT` one call of :meth:`iteration`, and
        those first ones' products calls of one product function (calls never inlined): CasADi
        writes one iteration's code, called in turn (``mrcontrol export``), and ``U`` is the
        unrolled solver's to the bit. The first two stay written out because CasADi's SX
        simplifies them: the first starts from zero, and in the second the first's products by
        constants fold into one (``SIGMA * (RELAXATION x)`` is ``(SIGMA RELAXATION) x``,
        ``(rho d) / rho`` is ``d``), which a call would not do.
        """
        deviation = ca.SX.sym("deviation", self.a.shape[0])
        t = self.scale
        q = ca.mtimes(ca.DM(t[:, None] * self.gradient), deviation)
        if bounded:
            lower, upper = ca.SX.sym("lower", t.size), ca.SX.sym("upper", t.size)
            low, high = lower / ca.DM(t), upper / ca.DM(t)
        else:
            high = ca.DM(self.force_max / t)
            low = -high
        outlined = outlined and self._outlines_exactly()
        product = self._product(self._inverse(), outlined)
        written = self.iterations if not outlined else WRITTEN_OUT
        x = z = y = ca.SX.zeros(t.size)
        for _ in range(written):   # Stellato et al. (2020), Algorithm 1, with A = I
            x, z, y = admm_iteration(product, self.rho, x, z, y, q, low, high)
        if written < self.iterations:   # one call, of the rest in turn (each argument passed once)
            rest = self.iteration(self.iterations - written)
            x, z, y = rest.call([x, z, y, q, low, high], False, True)
        if bounded:
            return ca.Function("mpc_qp", [deviation, lower, upper], [ca.DM(t) * z],
                               ["deviation", "lower", "upper"], ["forces"])
        return ca.Function("mpc_qp", [deviation], [ca.DM(t) * z], ["deviation"], ["forces"])

    def iteration(self, count: int = 1) -> ca.Function:
        """``(x, z, y, q, low, high) -> (x, z, y)``: ``count`` ADMM iterations on the scaled QP
        (:func:`admm_iteration`). One iteration is an SX function, its product by the constant
        ``(H + (sigma + rho) I)^-1`` written out (straight-line code: the fastest C, written once);
        more are an MX function calling it ``count`` times in turn."""
        names = ("x", "z", "y", "q", "low", "high")
        size = self.scale.size
        symbols = [ca.SX.sym(name, size) for name in names]
        inverse = self._inverse()
        one = ca.Function("mpc_admm_iteration", symbols,
                          list(admm_iteration(lambda v: ca.mtimes(inverse, v), self.rho, *symbols)), list(names),
                          ["x_next", "z_next", "y_next"])
        if count == 1:
            return one
        arguments = [ca.MX.sym(name, size) for name in names]
        x, z, y, *data = arguments
        for _ in range(count):
            x, z, y = one.call([x, z, y, *data], False, True)
        return ca.Function(f"mpc_admm_iterations_{count}", arguments, [x, z, y], list(names),
                           ["x_next", "z_next", "y_next"])

    def _outlines_exactly(self) -> bool:
        """Whether the outlined solver is the unrolled one to the bit: where a row of the product's
        matrix or of the gradient's has one nonzero only, the unrolled SX folds that one product
        with the constants around it (``c1 (c2 v)`` is ``(c1 c2) v``), which a call would not do."""
        t = self.scale
        rows = [np.asarray(self._inverse()), t[:, None] * self.gradient]
        return all(int(np.count_nonzero(matrix, axis=1).min()) >= 2 for matrix in rows)

    def _inverse(self) -> ca.DM:
        """``(H + (sigma + rho) I)^-1`` of the scaled ``H`` (``diag(t H t) = 1``)."""
        t = self.scale
        scaled = t[:, None] * self.hessian * t[None, :]
        return ca.DM(np.linalg.inv(scaled + (SIGMA + self.rho) * np.eye(t.size)))

    @staticmethod
    def _product(inverse: ca.DM, outlined: bool):
        """``v -> inverse v``: written out (SX), or a call of one MX function (``outlined``), which
        forms it as ``(v' inverse')'``: the same sums in the same order, its C reading the matrix
        row by row."""
        if not outlined:
            return lambda v: ca.mtimes(inverse, v)
        v = ca.MX.sym("v", inverse.size2())
        product = ca.Function("mpc_admm_product", [v], [ca.mtimes(v.T, inverse.T).T], ["v"], ["product"])
        return lambda value: product.call([value], False, True)[0]


def admm_iteration(product, rho: float, x, z, y, q, low, high) -> tuple:
    """One ADMM iteration of OSQP (Stellato et al. 2020, Algorithm 1, with the identity as the
    constraint matrix) on the scaled QP ``min 1/2 v'Hv + q'v``, ``low <= v <= high``: ``(x, z, y)``
    after it, SX or MX alike. ``product`` is ``v -> (H + (sigma + rho) I)^-1 v``, ``rho`` the step.

    Examples
    --------
    >>> x, z, y = admm_iteration(lambda v: 0.5 * v, 1.0, 0.0, 0.0, 0.0, -1.0, -0.25, 0.25)
    >>> round(float(x), 12), float(z), round(float(y), 12)   # a step toward v = 1 (H = 1), clipped at 0.25
    (0.8, 0.25, 0.55)
    """
    x_tilde = product(SIGMA * x - q + rho * z - y)
    relaxed = RELAXATION * x_tilde + (1 - RELAXATION) * z
    z_next = ca.fmin(ca.fmax(relaxed + y / rho, low), high)
    y = y + rho * (relaxed - z_next)
    x = RELAXATION * x_tilde + (1 - RELAXATION) * x
    return x, z_next, y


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
    """The :class:`MPCDesign` of ``nominal``, whose road inputs are ``roads`` (:mod:`~mrcontrol.controllers.mpc`)."""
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


def stroke_deflections(nominal: NominalModel) -> tuple[str, ...]:
    """The suspension deflections of the driven corners, in the order of ``nominal.forces``."""
    return tuple(force.replace("suspension_force", "suspension_deflection") for force in nominal.forces)
