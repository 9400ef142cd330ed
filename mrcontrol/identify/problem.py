"""The least-squares problem of a fit: the residuals, their Jacobian and IPOPT's problem.

:class:`FitProblem` simulates the model over each record (RK4, one CasADi ``mapaccum``),
carries the forward sensitivities of its states to the decision vector through the same
steps, and gives IPOPT the objective, its gradient and the Gauss-Newton Hessian ``J^T J``
from one pass (:mod:`mrcontrol.identify`).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi
import numpy as np

from ..dampers import Damper
from .model import record_initial_state, record_inputs, record_step_function, with_parameters
from .records import Record

__all__ = ["FitProblem", "StepFunctions", "step_functions"]


class _Cached(casadi.Callback):
    """A CasADi function of one input, evaluated once per distinct input.

    IPOPT asks for the gradient and the Gauss-Newton Hessian at the same point: both
    come from one pass of the sensitivities.
    """

    def __init__(self, name: str, function: casadi.Function):
        casadi.Callback.__init__(self)
        self.function, self.key, self.value = function, None, None
        self.construct(name, {})

    def get_n_in(self):
        return 1

    def get_n_out(self):
        return self.function.n_out()

    def get_sparsity_in(self, index):
        return self.function.sparsity_in(0)

    def get_sparsity_out(self, index):
        return self.function.sparsity_out(index)

    def eval(self, arguments):
        key = np.asarray(arguments[0]).tobytes()
        if key != self.key:
            self.key, self.value = key, self.function.call([arguments[0]])
        return list(self.value)


class _Objective(casadi.Callback):
    """The objective as a black box with a given gradient, so that nlpsol does not differentiate the record."""

    def __init__(self, objective: casadi.Function, gradient: casadi.Function):
        casadi.Callback.__init__(self)
        self.objective, self.gradient = objective, gradient
        self.construct("objective", {})

    def get_n_in(self):
        return 1

    def get_n_out(self):
        return 1

    def get_sparsity_in(self, index):
        return self.objective.sparsity_in(0)

    def get_sparsity_out(self, index):
        return casadi.Sparsity.dense(1, 1)

    def eval(self, arguments):
        return self.objective.call([arguments[0]])

    def has_jacobian(self):
        return True

    def get_jacobian(self, name, inames, onames, opts):
        z = casadi.MX.sym("z", self.objective.sparsity_in(0))
        nominal = casadi.MX.sym("nominal", 1, 1)
        return casadi.Function(name, [z, nominal], [self.gradient(z).T], inames, onames, opts)


@dataclass(frozen=True)
class StepFunctions:
    """One sample's step of a fit (:func:`step_functions`): ``plain`` and ``sensitive`` (with the forward
    sensitivities) of :func:`~.model.record_step_function`, ``last`` the force at a record's last sample,
    and the folder of their compiled code (``None`` on CasADi's virtual machine)."""

    plain: casadi.Function
    sensitive: casadi.Function
    last: casadi.Function
    folder: str | None


def step_functions(damper: Damper, names: tuple[str, ...], scales: np.ndarray, count: int, sample_time: float,
                   substeps: int, compiled: bool) -> StepFunctions:
    """The step functions of a decision vector of ``count`` entries whose first ``len(names)`` are the parameters
    ``names`` over ``scales``, compiled with the system's C compiler where ``compiled`` (CasADi jit, ``-O1``).

    Built once, they serve every :class:`FitProblem` of the same damper, records and sub-steps (the resamples
    of a bootstrap differ only in their weights).
    """
    theta = casadi.SX.sym("theta", count)
    symbolic = with_parameters(damper, {name: theta[i] * scales[i] for i, name in enumerate(names)})
    options: dict = {}
    folder = None
    if compiled:
        import tempfile

        folder = tempfile.mkdtemp(prefix="mrcontrol-jit-")
        options = {"jit": True, "compiler": "shell",
                   "jit_options": {"flags": ["-O1"], "verbose": False, "directory": folder}}
    plain = record_step_function(symbolic, sample_time, substeps, theta)
    sensitive = record_step_function(symbolic, sample_time, substeps, theta, sensitivities=True)
    plain = casadi.Function("sample", plain.sx_in(), plain.call(plain.sx_in()), options)
    sensitive = casadi.Function("sample_sensitivity", sensitive.sx_in(), sensitive.call(sensitive.sx_in()), options)
    state_symbol = casadi.SX.sym("state", len(damper.state_names))
    motion = casadi.SX.sym("motion", 3)
    last = casadi.Function("last", [state_symbol, motion, theta],
                           [symbolic.equations(state_symbol, motion[0], motion[1], motion[2])[1]])
    return StepFunctions(plain, sensitive, last, folder)


class FitProblem:
    """The least-squares problem over the decision vector ``(scaled parameters, offsets)``.

    ``residual(z)``, ``jacobian(z) -> (residual, d residual / dz)`` over the fitted
    samples (weighted by ``sqrt(weight) / std`` of the measured force), ``forces(z)`` over
    each whole record, and the IPOPT problem with its Gauss-Newton Hessian.

    ``weights`` holds one array per record, one weight per sample: a sample of weight 0 is
    not fitted (a held-out one, the other part of a split), 1 is fitted, and a whole number
    above 1 counts as that many copies (a block bootstrap's resample). The model is
    simulated over every sample of each record whatever their weights: its state at a
    fitted sample carries the whole excitation before it.
    """

    def __init__(self, damper: Damper, names: tuple[str, ...], scales: np.ndarray, records: list[Record],
                 weights: list[np.ndarray], substeps: int, compiled: bool, steps: StepFunctions | None = None):
        self.names, self.scales, self.records = names, scales, records
        self.weights = [np.asarray(weight, dtype=float) for weight in weights]
        self.has_offset = "y" in damper.state_names
        count = len(names) + (len(records) if self.has_offset else 0)
        self.count = count
        if steps is None:
            steps = step_functions(damper, names, scales, count, max(record.sample_time for record in records),
                                   substeps, compiled)
        self.steps = steps
        self.folder = steps.folder
        plain, sensitive, last = steps.plain, steps.sensitive, steps.last
        z = casadi.MX.sym("z", count)
        # the samples fitted: those of positive weight (never the very last, whose interval is not simulated)
        self.fitted = [np.flatnonzero(weight[:len(record) - 1] > 0) for weight, record in zip(self.weights, records)]
        measured = np.concatenate([record.force[index] for record, index in zip(records, self.fitted)])
        self.weight = 1.0 / float(np.std(measured)) if len(measured) and np.std(measured) > 0 else 1.0
        self.samples = len(measured)
        residuals, sensitive_residuals, jacobians, forces_full = [], [], [], []
        for index, record in enumerate(records):
            terms = self._record_terms(damper, record, index, z, plain, sensitive, last)
            forces_full.append(terms[0])
            if terms[1] is not None:
                residuals.append(terms[1])
                sensitive_residuals.append(terms[2])
                jacobians.append(terms[3])
        residual = casadi.vertcat(*residuals)
        self.forces = casadi.Function("forces", [z], forces_full)
        self.residual = casadi.Function("residual", [z], [residual])
        self.jacobian = casadi.Function("residual_jacobian", [z], [casadi.vertcat(*sensitive_residuals),
                                                                   casadi.vertcat(*jacobians)])
        scale = 1.0 / self.samples
        self._cached = _Cached("sensitivities", self.jacobian)
        p = casadi.MX.sym("p", 0)
        lam_f, lam_g = casadi.MX.sym("lam_f"), casadi.MX.sym("lam_g", 0)
        r_s, j_s = self._cached(z)
        gradient = scale * (j_s.T @ r_s)
        self.grad_f = casadi.Function("nlp_grad_f", [z, p], [0.5 * scale * casadi.sumsqr(r_s), gradient])
        self.hess_lag = casadi.Function("nlp_hess_l", [z, p, lam_f, lam_g],
                                        [casadi.triu(lam_f * scale * (j_s.T @ j_s))])
        self._objective = _Objective(casadi.Function("objective", [z], [0.5 * scale * casadi.sumsqr(residual)]),
                                     casadi.Function("gradient", [z], [gradient]))
        self.nlp = {"x": z, "f": self._objective(z)}

    def _record_terms(self, damper: Damper, record: Record, index: int, z, plain, sensitive, last):
        """Record ``index``'s force over the whole record, and (``None`` where none of its samples is fitted)
        its fitted samples' residuals, their sensitive twins and their Jacobian, each weighted by
        ``sqrt(weight) / std(measured force)``."""
        names, count = self.names, self.count
        offset_index = len(names) + index
        offset_scale = max(float(np.ptp(record.displacement)), 1e-6)
        offset = z[offset_index] * offset_scale if self.has_offset else 0.0
        state = casadi.vertcat(*(record.displacement[0] + offset if name == "y" else value
                                 for name, value in zip(damper.state_names,
                                                        casadi.vertsplit(record_initial_state(damper, record)))))
        sensitivity = casadi.DM.zeros(len(damper.state_names), count)
        if self.has_offset:
            sensitivity[damper.state_names.index("y"), offset_index] = offset_scale
        inputs = record_inputs(record)
        states, forces = plain.mapaccum("record", len(record) - 1, [0], [0])(state, inputs, z)
        final = last(states[:, -1] if states.numel() else casadi.MX(0, 1),
                     [record.displacement[-1], record.velocity[-1], record.command[-1]], z)
        whole = casadi.horzcat(forces, final).T
        fitted = self.fitted[index]
        if not len(fitted):
            return whole, None, None, None
        stop = int(fitted[-1]) + 1
        scale = casadi.DM(np.sqrt(self.weights[index][fitted]) * self.weight)
        chosen = [int(i) for i in fitted]
        _, _, forces_s, gradients = sensitive.mapaccum("fit_sensitivity", stop, [0, 1], [0, 1])(
            state, sensitivity, inputs[:, :stop], z)
        measured = casadi.DM(record.force[fitted])
        residual = (forces[0, chosen].T - measured) * scale
        sensitive_residual = (forces_s[0, chosen].T - measured) * scale
        jacobian = casadi.reshape(gradients, count, stop).T[chosen, :] * casadi.repmat(scale, 1, count)
        return whole, residual, sensitive_residual, jacobian

    def predictions(self, z) -> tuple[np.ndarray, ...]:
        """The force over each whole record at the decision vector ``z`` (N)."""
        return tuple(np.asarray(force).ravel() for force in self.forces.call([z]))

    def solver(self, max_iterations: int, tolerance: float = 1e-10, ipopt: dict | None = None):
        """IPOPT on the problem: ``tolerance`` its ``tol``, ``ipopt`` more of its options."""
        options = {"grad_f": self.grad_f, "hess_lag": self.hess_lag, "print_time": False,
                   "show_eval_warnings": False,      # a trial step that overflows is cut back by IPOPT
                   "ipopt": {"print_level": 0, "max_iter": max_iterations, "tol": tolerance,
                             "acceptable_tol": max(1e-6, tolerance), "sb": "yes", "mu_strategy": "adaptive",
                             **(ipopt or {})}}
        return casadi.nlpsol("identify", "ipopt", self.nlp, options)
