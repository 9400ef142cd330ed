"""The exponential integrator of a closed loop (``integrator = "exponential"``): the linear vehicle
advanced exactly, the dampers' own states by RK4.

The vehicle is linear about its static equilibrium (``x' = A x + B_f w + B_d d``); only the
dampers are not (``zeta' = g(zeta, y, u)``, their force on the plant ``w(zeta, y, u)``, where ``y``
holds each site's stroke and stroke velocity, ``C_y x``). Each of the ``N`` sub-steps ``h = T / N``
of a controller sample, the command ``u`` held, is one step of the fourth-order exponential
Runge-Kutta method of S. M. Cox and P. C. Matthews ("Exponential time differencing for stiff
systems", J. Comput. Phys. 176, 430-455, 2002, ETDRK4) on the whole state ``(x, zeta)`` with the
linear part ``L = diag(A, 0)`` and the nonlinear part ``(B_f w, g)``:

    a = e^(Lh/2) s + h/2 phi1(Lh/2) N(s)        b = e^(Lh/2) s + h/2 phi1(Lh/2) N(a)
    c = e^(Lh/2) a + h/2 phi1(Lh/2) (2 N(b) - N(s))
    s+ = e^(Lh) s + h (f1 N(s) + 2 f2 (N(a) + N(b)) + f3 N(c)),
    f1 = phi1 - 3 phi2 + 4 phi3, f2 = phi2 - 2 phi3, f3 = -phi2 + 4 phi3 (at Lh),

with ``phi_k`` the functions of the exponential integrators (``phi_k(0) = 1/k!``). On the dampers'
states the linear part is their **damping diagonal** ``D = min(diag(dg/dzeta), 0)``, frozen at the
sub-step's start (each state's own rate where it damps: the Bouc-Wen variable's approach to its bound,
a voltage lag), the stages reading the vehicle's outputs at ``a``, ``b`` and ``c`` (where ``D = 0``
the classical RK4 step of the RK4 path); on the vehicle it is exact for the linear part, the
dampers' forces at the stages entering through ``phi_k(Ah) B_f``. The damping diagonal is what lets
a stiff hysteresis take a sub-step its rate does not limit: the Lai & Liao dampers of seed 001,
whose Bouc-Wen variable reaches 7e4 1/s at 3 m/s strokes (RK4: 10 sub-steps of a 200-us sample),
hold at one (docs/closedloop.md measures it on every scenario); what it leaves explicit is the
rest of the dampers' Jacobian (:func:`~mrcontrol.closedloop.substeps.rate_checks`), the yield
transition of the hysteresis above all, where the variable's own rate is positive. The disturbance (linear in time
between samples) enters linearly: its exact response (first-order hold, C. F. Van Loan, "Computing
integrals involving the matrix exponential", IEEE Trans. Autom. Control 23(3), 1978) is added to the
outputs at the stages' times and to the state at the sample's end. A damper-free loop (a passive
design, ideal actuators) is then integrated exactly whatever the sub-step; with dampers the method
is of fourth order (tests/test_integrator.py measures it) and its explicit part is the dampers and
their coupling alone, less their damping diagonals, so that the sub-step follows what is left of the
dampers' rates (:func:`mrcontrol.closedloop.substeps.default_substeps`), never the vehicle's modes.

The vehicle is advanced in modal coordinates (``A = T J T^-1``, ``J`` block-diagonal with 2 x 2
blocks: each pair of complex conjugate or real eigenvalues), where ``Phi(h)`` is block-diagonal and
a sub-step costs ``O(n)`` operations per force and output instead of RK4's four products with ``A``;
a vehicle whose modal basis is ill-conditioned (a near-defective eigenvalue) is advanced in its own
coordinates, ``Phi(h)`` dense. The plant's matrices are an input of the loop (a perturbed vehicle, a
sampled car): every matrix the step needs is computed from them in numpy once per run and sub-step
(:func:`exponential_data`: ``scipy.linalg.expm`` of the augmented matrices) and handed to the
compiled loop beside the parameters, laid out by :class:`Layout`.

Examples
--------
A passive quarter car (no damper of its own: the exact solution), one sample of 1 ms:

>>> import numpy as np, scipy.linalg
>>> from mrcontrol.closedloop import ClosedLoop
>>> from mrcontrol.vehicles import load_vehicle
>>> loop = ClosedLoop(load_vehicle("models/sosthene2018_quarter.toml"), compile=False, integrator="exponential")
>>> loop.substeps
1
>>> response = loop.simulate(loop.time_grid(0.002), {"road": 1e-3})
>>> a, b = np.asarray(loop.plant.A), np.asarray(loop.plant.B)[:, list(loop.plant.input_labels).index("road")]
>>> exact = np.asarray(loop.plant.C)[0] @ np.linalg.solve(a, (scipy.linalg.expm(a * 1e-3) - np.eye(4)) @ b) * 1e-3
>>> loop.plant.output_labels[0], bool(abs(response["body_displacement"][1] / exact - 1) < 1e-9)
('body_displacement', True)
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from ..errors import UserError
from .equations import plant_matrices, site_output_rows

if TYPE_CHECKING:  # pragma: no cover - types only: closedloop imports this module
    from .loop import ClosedLoop

__all__ = ["BLOCK_RESIDUAL", "FORCES", "INTEGRATORS", "MODAL_CONDITION", "OUTPUT_FORCES",
           "UNROLLED_EXPONENTIAL_SUBSTEPS", "Layout", "block_mask", "exponential_data", "modal_basis", "modal_states",
           "phi_functions", "sample_integration"]

#: the integrators of the closed loop: RK4 (the default and the reference) and the exponential one
INTEGRATORS = ("rk4", "exponential")
#: the condition number of the modal basis (unit columns) above which the vehicle is advanced in its own
#: coordinates: rounding in and out of the basis costs about this times the machine epsilon a sample
MODAL_CONDITION = 1e8
#: the largest relative part of ``T^-1 A T`` off its 2 x 2 blocks that is dropped (rounding)
BLOCK_RESIDUAL = 1e-6
#: up to this many sub-steps the exponential step is written out (about 1500 operations a sub-step on
#: the flexible half car: 10 sub-steps compile in a few seconds); more are a chain of calls
UNROLLED_EXPONENTIAL_SUBSTEPS = 16
#: the pieces of the data that act on the sites' forces (:class:`Layout`): ETDRK4's weights of the
#: forces at the sub-step's start, its two middle stages and its end
FORCES = ("force_start", "force_middle", "force_end")
OUTPUT_FORCES = ("outputs_half_force", "outputs_end_force", "outputs_force_start", "outputs_force_middle",
                 "outputs_force_end")


def modal_basis(a: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """A real basis ``T`` in which ``a`` is block-diagonal with 2 x 2 blocks, ``T^-1`` and the blocks.

    Each block holds a pair of complex conjugate eigenvalues (``[[s, w], [-w, s]]``, the basis the
    real and imaginary parts of the eigenvector, of unit norm) or two real ones (unit eigenvectors).

    Returns
    -------
    tuple of ndarray or None
        ``(T, T^-1, blocks)`` with ``blocks`` of shape ``(n / 2, 2, 2)``; None where ``a`` has an odd
        size, its basis is ill-conditioned (:data:`MODAL_CONDITION`: a near-defective eigenvalue) or
        ``T^-1 a T`` is not block-diagonal to :data:`BLOCK_RESIDUAL`.

    >>> t, t_inv, blocks = modal_basis(np.array([[0.0, 1.0], [-4.0, -0.4]]))
    >>> np.round(blocks[0], 6).tolist()
    [[-0.2, 1.989975], [-1.989975, -0.2]]
    """
    n = a.shape[0]
    if n % 2 or not np.all(np.isfinite(a)):
        return None
    if n == 0:
        return np.zeros((0, 0)), np.zeros((0, 0)), np.zeros((0, 2, 2))
    values, vectors = np.linalg.eig(a)
    upper = np.flatnonzero(values.imag > 0)
    upper = upper[np.argsort(np.abs(values[upper]), kind="stable")]
    real = np.flatnonzero(values.imag == 0)
    real = real[np.argsort(values[real].real, kind="stable")]
    if 2 * len(upper) + len(real) != n:
        return None
    columns = []
    for index in upper:   # one scale for both columns: the block stays a rotation and a decay
        vector = vectors[:, index] / np.linalg.norm(vectors[:, index])
        columns += [vector.real, vector.imag]
    columns += [vectors[:, index].real / np.linalg.norm(vectors[:, index].real) for index in real]
    basis = np.array(columns).T
    if not np.all(np.isfinite(basis)) or np.linalg.cond(basis) > MODAL_CONDITION:
        return None
    inverse = np.linalg.inv(basis)
    modal = inverse @ a @ basis
    mask = block_mask(n)
    if np.abs(modal[~mask]).max(initial=0.0) > BLOCK_RESIDUAL * max(np.abs(a).max(), 1e-300):
        return None
    blocks = np.array([modal[2 * i: 2 * i + 2, 2 * i: 2 * i + 2] for i in range(n // 2)])
    return basis, inverse, blocks


def block_mask(n: int) -> np.ndarray:
    """The 2 x 2 blocks along the diagonal of an ``n`` x ``n`` matrix (``n`` even)."""
    index = np.arange(n) // 2
    return index[:, None] == index[None, :]


def _responses(a: np.ndarray, b: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(Phi, Gamma0, Gamma1)`` over ``h``: ``x(h) = Phi x(0) + Gamma0 u(0) + Gamma1 (u(h) - u(0))`` for an
    input linear in time (the exponential of the augmented matrix, Van Loan 1978)."""
    import scipy.linalg

    n, k = a.shape[0], b.shape[1]
    augmented = np.zeros((n + 2 * k, n + 2 * k))
    augmented[:n, :n] = a * h
    augmented[:n, n: n + k] = b * h
    augmented[n: n + k, n + k:] = np.eye(k)
    exponential = scipy.linalg.expm(augmented)
    return exponential[:n, :n], exponential[:n, n: n + k], exponential[:n, n + k:]


def phi_functions(z: np.ndarray, b: np.ndarray, count: int = 3) -> list[np.ndarray]:
    """``[e^z, phi1(z) b, ..., phi_count(z) b]``, ``phi_k(z) = sum_j z^j / (j + k)!``, from one exponential
    of the augmented matrix ``[[z, b, 0, ...], [0, 0, I, ...], ...]`` (no division by ``z``: exact at
    ``z = 0`` too).

    >>> [np.round(m, 6).tolist() for m in phi_functions(np.zeros((1, 1)), np.ones((1, 1)))]
    [[[1.0]], [[1.0]], [[0.5]], [[0.166667]]]
    """
    import scipy.linalg

    n, k = z.shape[0], b.shape[1]
    augmented = np.zeros((n + count * k, n + count * k))
    augmented[:n, :n] = z
    augmented[:n, n: n + k] = b
    for level in range(1, count):
        augmented[n + (level - 1) * k: n + level * k, n + level * k: n + (level + 1) * k] = np.eye(k)
    exponential = scipy.linalg.expm(augmented)
    return [exponential[:n, :n]] + [exponential[:n, n + level * k: n + (level + 1) * k] for level in range(count)]


class Layout:
    """Where each matrix of the exponential step sits in its data input (:func:`exponential_data`).

    Parameters
    ----------
    loop : ClosedLoop
        The loop (its nominal plant sets the structure: modal or not, the outputs' sparsity).
    substeps : int
        Sub-steps a sample.
    modal : bool, optional
        Whether the vehicle is advanced in modal coordinates; default the loop's own
        (:attr:`~mrcontrol.closedloop.ClosedLoop.modal`). ``False`` keeps the vehicle's coordinates
        (the bound's step, whose state is the evaluator's).

    Attributes
    ----------
    pieces : dict of str to casadi.Sparsity
        In order, with ``E = e^(Ah)``, ``E2 = e^(Ah/2)``, ``P = h/2 phi1(Ah/2) B_f`` and ``C_y`` the
        sites' strokes and stroke velocities (module docstring): ``to_modal`` (``T^-1``) and
        ``from_modal`` (``T``), where the vehicle is advanced in modal coordinates (every matrix below
        is then in them); ``transition`` (``E``: 2 x 2 blocks, else dense); ``force_start``,
        ``force_middle`` and ``force_end`` (``h f1 B_f``, ``2 h f2 B_f``, ``h f3 B_f``);
        ``outputs_half`` (``C_y E2``) and ``outputs_transition`` (``C_y E``); ``outputs_half_force``
        (``C_y P``), ``outputs_end_force`` (``C_y E2 P``) and ``outputs_force_start``, ``..._middle``,
        ``..._end`` (``C_y`` times the three force matrices); ``outputs`` (``C_y``, of the vehicle's
        own state, its own sparsity); ``road_outputs`` (the road's part of the outputs at the middle
        and the end of each sub-step, for the sample's start and end disturbances side by side);
        ``road_state`` (the road's part of the state at the sample's end).
    size : int
        The length of the data input.
    """

    def __init__(self, loop: ClosedLoop, substeps: int, modal: bool | None = None):
        n = loop.plant.nstates
        m, p = len(loop.sites), len(loop.disturbances)
        q = 2 * m
        self.substeps = substeps
        self.modal = loop.modal if modal is None else modal
        stroke_rows, velocity_rows = site_output_rows(loop)
        c = np.asarray(loop.plant.C, float)[stroke_rows + velocity_rows]
        dense = ca.Sparsity.dense
        pieces: dict[str, ca.Sparsity] = {}
        if self.modal:
            pieces["to_modal"] = dense(n, n)
            pieces["from_modal"] = dense(n, n)
            rows, columns = np.nonzero(block_mask(n))
            pieces["transition"] = ca.Sparsity.triplet(n, n, rows.tolist(), columns.tolist())
        else:
            pieces["transition"] = dense(n, n)
        for name in FORCES:
            pieces[name] = dense(n, m)
        pieces["outputs_half"] = dense(q, n)
        pieces["outputs_transition"] = dense(q, n)
        for name in OUTPUT_FORCES:
            pieces[name] = dense(q, m)
        rows, columns = np.nonzero(c)
        pieces["outputs"] = ca.Sparsity.triplet(q, n, rows.tolist(), columns.tolist())
        pieces["road_outputs"] = dense(q, 2 * p * 2 * substeps)
        pieces["road_state"] = dense(n, 2 * p)   # modal: in modal coordinates
        self.pieces = pieces
        self.offsets: dict[str, int] = {}
        offset = 0
        for name, sparsity in pieces.items():
            self.offsets[name] = offset
            offset += sparsity.nnz()
        self.size = offset

    def matrices(self, data) -> dict:
        """Each piece of ``data`` (a CasADi symbol of :attr:`size`) as a matrix of its sparsity."""
        kind = type(data)
        return {name: kind(sparsity, data[self.offsets[name]: self.offsets[name] + sparsity.nnz()])
                for name, sparsity in self.pieces.items()}

    def values(self, matrices: dict[str, np.ndarray]) -> np.ndarray:
        """The data input of ``matrices`` (name -> dense array), each piece's non-zeros in CasADi's order."""
        parts = []
        for name, sparsity in self.pieces.items():
            rows, columns = sparsity.get_triplet()
            parts.append(np.asarray(matrices[name], float)[rows, columns])
        return np.concatenate(parts) if parts else np.zeros(0)


def exponential_data(loop: ClosedLoop, values: np.ndarray, substeps: int, modal: bool | None = None) -> np.ndarray:
    """The matrices of the exponential step for the plant of parameters ``values``
    (:meth:`~mrcontrol.closedloop.ClosedLoop.parameters`), laid out by :class:`Layout` (``modal`` as there).

    Raises
    ------
    UserError
        Where the loop is advanced in modal coordinates and this plant's modal basis is
        ill-conditioned (a perturbed vehicle near a defective eigenvalue).
    """
    layout = loop.exponential_layout(substeps, modal)
    a, b, c, _ = plant_matrices(loop, values)
    n, p = a.shape[0], len(loop.disturbances)
    inputs = list(loop.plant.input_labels)
    forces = b[:, loop.force_inputs]
    roads = b[:, [inputs.index(name) for name in loop.disturbances]]
    stroke_rows, velocity_rows = site_output_rows(loop)
    c = c[stroke_rows + velocity_rows]
    h = loop.sample_time / substeps
    whole, phi1, phi2, phi3 = phi_functions(a * h, forces)
    half, phi1_half = phi_functions(a * h / 2, forces, 1)
    force_matrices = {"force_start": h * (phi1 - 3 * phi2 + 4 * phi3), "force_middle": 2 * h * (phi2 - 2 * phi3),
                      "force_end": h * (4 * phi3 - phi2)}
    middle_force = h / 2 * phi1_half
    # the road's part of the state at the middle and the end of each sub-step, as coefficients of
    # [d_now; d_next] (the disturbance linear over the sample)
    _, half_start, half_ramp = _responses(a, roads, h / 2)
    response = np.zeros((n, 2 * p))
    road_outputs = []
    ramp = np.hstack([-np.eye(p), np.eye(p)]) / (2 * substeps)
    for j in range(2 * substeps):
        start = np.hstack([(1 - j / (2 * substeps)) * np.eye(p), j / (2 * substeps) * np.eye(p)])
        response = half @ response + half_start @ start + half_ramp @ ramp
        road_outputs.append(c @ response)
    matrices = {"outputs": c, "road_outputs": np.hstack(road_outputs) if road_outputs else np.zeros((len(c), 0))}
    if layout.modal:
        basis = modal_basis(a)
        if basis is None:
            raise UserError(f"{loop.vehicle.parameters.file or 'the vehicle'}: this vehicle's modes are too close to "
                            "a defective eigenvalue for the exponential integrator's modal basis; "
                            "use integrator = 'rk4'")
        import scipy.linalg

        to_physical, to_modal, blocks = basis
        transition = scipy.linalg.block_diag(*[scipy.linalg.expm(block * h) for block in blocks])
        half_transition = scipy.linalg.block_diag(*[scipy.linalg.expm(block * h / 2) for block in blocks])
        outputs = c @ to_physical
        force_matrices = {name: to_modal @ matrix for name, matrix in force_matrices.items()}
        middle_force = to_modal @ middle_force
        matrices.update(to_modal=to_modal, from_modal=to_physical, road_state=to_modal @ response)
    else:
        transition, half_transition, outputs = whole, half, c
        matrices["road_state"] = response
    matrices.update(transition=transition, outputs_half=outputs @ half_transition,
                    outputs_transition=outputs @ transition, outputs_half_force=outputs @ middle_force,
                    outputs_end_force=outputs @ half_transition @ middle_force, **force_matrices)
    for name in FORCES:
        matrices["outputs_" + name] = outputs @ force_matrices[name]
    return layout.values(matrices)


#: below this ``|d h|`` the scalar phi functions come from the Taylor series of ``phi3`` (the closed
#: forms cancel), with this many terms (the first left out below 2e-16 of it at 0.5)
_PHI_SERIES = 0.5
_PHI_TERMS = 12


def _scalar_phi(z):
    """``e^z, phi1(z), phi2(z), phi3(z)`` elementwise of an SX column ``z <= 0``: where
    ``|z| <`` :data:`_PHI_SERIES` from ``phi3``'s Taylor series ``sum_j z^j / (j + 3)!`` (Horner) by
    ``phi_k = z phi_(k+1) + 1/k!``, else by the closed forms ``phi_(k+1) = (phi_k - 1/k!) / z``."""
    exponential = ca.exp(z)
    series = 1 / math.factorial(_PHI_TERMS + 2)
    for j in range(_PHI_TERMS - 2, -1, -1):
        series = series * z + 1 / math.factorial(j + 3)
    small = [None, None, None, series]
    for k in (2, 1):
        small[k] = z * small[k + 1] + 1 / math.factorial(k)
    closed = [exponential, (exponential - 1) / z]
    for k in (1, 2):
        closed.append((closed[k] - 1 / math.factorial(k)) / z)
    near = ca.fabs(z) < _PHI_SERIES
    return [exponential] + [ca.if_else(near, small[k], closed[k]) for k in (1, 2, 3)]


def _damping_diagonal(dampers: ca.Function) -> ca.Function:
    """``(zeta, y, command, parameters) -> min(diag(dg/dzeta), 0)``: each damper state's own rate where
    it damps (the Bouc-Wen variable's stiff approach to its bound), zero where it does not."""
    symbols = [ca.SX.sym(name, dampers.size1_in(i)) for i, name in enumerate(("zeta", "y", "command", "parameters"))]
    rates = dampers(*symbols)[0]
    diagonal = ca.diag(ca.jacobian(rates, symbols[0]))
    return ca.Function("damping_diagonal", symbols, [ca.fmin(diagonal, 0)], {"cse": True})


def _substep(loop: ClosedLoop, layout: Layout) -> ca.Function:
    """One ETDRK4 sub-step (module docstring): ``(carried, command, road, road_outputs, data, parameters) ->
    carried``, where ``carried`` is the vehicle's state (modal where it is advanced in modal coordinates,
    without the road's part), the dampers' states and the sites' strokes and stroke velocities (with the
    road's part), ``road`` the disturbance at the sample's start and end and ``road_outputs`` the road's
    part of the outputs at the sub-step's middle and end."""
    dampers = loop.damper_function()
    n, m, p = loop.plant.nstates, len(loop.sites), len(loop.disturbances)
    n_dampers, q = dampers.size1_in(0), 2 * m
    h = loop.sample_time / layout.substeps
    carried = ca.SX.sym("carried", n + n_dampers + q)
    command = ca.SX.sym("command", m)
    road = ca.SX.sym("road", 2 * p)
    road_outputs = ca.SX.sym("road_outputs", q * 2 * p * 2)
    data = ca.SX.sym("data", layout.size)
    parameters = ca.SX.sym("parameters", dampers.size1_in(3))
    matrices = layout.matrices(data)
    z, zeta, y = ca.vertsplit(carried, [0, n, n + n_dampers, n + n_dampers + q])
    road_middle, road_end = (ca.mtimes(ca.reshape(part, q, 2 * p), road) for part in ca.vertsplit(
        road_outputs, [0, q * 2 * p, q * 4 * p]))
    free_half = ca.mtimes(matrices["outputs_half"], z)
    free_end = ca.mtimes(matrices["outputs_transition"], z)
    # the dampers' own stiffness taken into the linear part: each state's diagonal rate, where it
    # damps (d <= 0), frozen over the sub-step (ETDRK4 on zeta' = d zeta + (g - d zeta))
    decay = _damping_diagonal(dampers)(zeta, y, command, parameters)
    whole, phi1, phi2, phi3 = _scalar_phi(decay * h)
    half, phi1_half = _scalar_phi(decay * h / 2)[:2]
    step_half = h / 2 * phi1_half

    def remainder(rate, at):
        return rate - decay * at

    k1, w1 = dampers(zeta, y, command, parameters)
    n1 = remainder(k1, zeta)
    zeta_a = half * zeta + step_half * n1
    k2, w2 = dampers(zeta_a, free_half + ca.mtimes(matrices["outputs_half_force"], w1) + road_middle,
                     command, parameters)
    n2 = remainder(k2, zeta_a)
    zeta_b = half * zeta + step_half * n2
    k3, w3 = dampers(zeta_b, free_half + ca.mtimes(matrices["outputs_half_force"], w2) + road_middle,
                     command, parameters)
    n3 = remainder(k3, zeta_b)
    y_c = (free_end + ca.mtimes(matrices["outputs_end_force"], w1)
           + ca.mtimes(matrices["outputs_half_force"], 2 * w3 - w1) + road_end)
    zeta_c = half * zeta_a + step_half * (2 * n3 - n1)
    k4, w4 = dampers(zeta_c, y_c, command, parameters)
    n4 = remainder(k4, zeta_c)

    def weighted(prefix: str):
        return (ca.mtimes(matrices[prefix + "force_start"], w1) + ca.mtimes(matrices[prefix + "force_middle"], w2 + w3)
                + ca.mtimes(matrices[prefix + "force_end"], w4))

    following = ca.vertcat(ca.mtimes(matrices["transition"], z) + weighted(""),
                           whole * zeta + h * ((phi1 - 3 * phi2 + 4 * phi3) * n1 + 2 * (phi2 - 2 * phi3) * (n2 + n3)
                                               + (4 * phi3 - phi2) * n4),
                           free_end + weighted("outputs_") + road_end)
    return ca.Function("exponential_substep", [carried, command, road, road_outputs, data, parameters],
                       [following], ["carried", "command", "road", "road_outputs", "data", "parameters"],
                       ["next_carried"], {"cse": True})


def modal_states(loop: ClosedLoop) -> int:
    """The states the exponential integrator carries after the loop's own: the vehicle's in modal
    coordinates (where it is advanced in them; none in its own coordinates)."""
    return loop.plant.nstates if loop.integrator == "exponential" and loop.modal else 0


def sample_integration(loop: ClosedLoop, substeps: int, modal: bool | None = None) -> ca.Function:
    """The vehicle's and the dampers' states one sample later by the exponential integrator, the
    vehicle advanced in modal coordinates where ``modal`` (default the loop's own, as :class:`Layout`).

    Returns
    -------
    casadi.Function
        ``(state, command, disturbance_now, disturbance_next, parameters, data) -> next_state``, where
        ``state`` is the vehicle's state, the dampers' and, where the vehicle is advanced in modal
        coordinates, the vehicle's in them (:func:`modal_states`: carried from sample to sample, so
        that only the way out of them is computed a sample), and ``data`` is :func:`exponential_data`;
        SX, written out, up to :data:`UNROLLED_EXPONENTIAL_SUBSTEPS` sub-steps, else an MX chain of
        calls of one sub-step (the data handed by reference, not copied a sub-step).
    """
    layout = loop.exponential_layout(substeps, modal)
    substep = _substep(loop, layout)
    n, p, q = loop.plant.nstates, len(loop.disturbances), 2 * len(loop.sites)
    n_dampers = substep.size1_in(0) - n - q
    n_modal = n if layout.modal else 0
    kind = ca.SX if substeps <= UNROLLED_EXPONENTIAL_SUBSTEPS else ca.MX
    state = kind.sym("state", n + n_dampers + n_modal)
    command = kind.sym("command", substep.size1_in(1))
    now, following = kind.sym("disturbance_now", p), kind.sym("disturbance_next", p)
    parameters = kind.sym("parameters", substep.size1_in(5))
    data = kind.sym("data", layout.size)
    road = ca.vertcat(now, following)
    # the way in and out: SX functions (in an MX chain they read the data by reference)
    x_symbol, data_symbol = ca.SX.sym("x", n), ca.SX.sym("data", layout.size)
    matrices = layout.matrices(data_symbol)
    enter = ca.Function("exponential_enter", [x_symbol, data_symbol], [ca.mtimes(matrices["outputs"], x_symbol)],
                        {"cse": True})
    z_symbol, road_symbol = ca.SX.sym("z", n), ca.SX.sym("road", 2 * p)
    full = z_symbol + ca.mtimes(matrices["road_state"], road_symbol)
    physical = ca.mtimes(matrices["from_modal"], full) if layout.modal else full
    leave = ca.Function("exponential_leave", [z_symbol, road_symbol, data_symbol],
                        [ca.vertcat(physical, full if layout.modal else ca.SX(0, 1))], {"cse": True})
    x = state[:n]
    z = state[n + n_dampers:] if layout.modal else x
    carried = ca.vertcat(z, state[n: n + n_dampers], enter(x, data))
    start = layout.offsets["road_outputs"]
    width = q * 2 * p * 2
    for j in range(substeps):
        carried = substep(carried, command, road, data[start + j * width: start + (j + 1) * width], data, parameters)
    left = leave(carried[:n], road, data)
    next_state = ca.vertcat(left[:n], carried[n: n + n_dampers], left[n:])
    arguments = [state, command, now, following, parameters, data]
    names = ["state", "command", "disturbance_now", "disturbance_next", "parameters", "data"]
    options = {"cse": True} if kind is ca.SX else {}
    return ca.Function("exponential_sample", arguments, [next_state], names, ["next_state"], options)
