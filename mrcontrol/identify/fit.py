"""The fit: IPOPT on the simulation error, from a starting damper file, within physical bounds."""

from __future__ import annotations

import contextlib
import dataclasses
import math
import os
import time as clock
from dataclasses import dataclass, field
from pathlib import Path

import casadi
import numpy as np

from ..dampers import BinghamDamper, CommandLag, Damper, load_damper
from ..errors import UserError
from .model import (MAX_SUBSTEPS, PREYIELD_VELOCITY, Evaluation, _initial_state, _inputs,
                    _step_function, _with_parameters, holdout_start, parameter_values, score,
                    simulate, substeps_for)
from .records import MIN_FITTED_SAMPLES, Record

#: Sample rate the records are decimated to before the fit (Hz): CHOICE, ten times the
#: 100 Hz anti-aliasing filter of Dyke's record; a record sampled slower is used as it is.
FIT_RATE = 1000.0
#: Largest :attr:`Identification.substep_check` accepted: above it (the fit moved to
#: stiffer dynamics than its start's) the fit is repeated from its result with twice
#: the sub-steps, up to MAX_SUBSTEPS.
SUBSTEP_TOLERANCE = 1e-3


#: model -> the parameters fitted (in this order); the others are held at the start's values.
FITTED: dict[str, tuple[str, ...]] = {
    "bingham": ("c0a", "c0b", "fca", "fcb", "f0", "smoothing_velocity"),
    "bouc_wen": ("c0a", "c0b", "k0", "x0", "alpha_a", "alpha_b", "gamma", "beta"),
    "modified_bouc_wen_current": ("c0a", "c0b", "c1a", "c1b", "alpha_a", "alpha_b", "k0", "k1", "f0",
                                  "gamma", "beta"),
    "modified_bouc_wen_voltage": ("c0a", "c0b", "c1a", "c1b", "alpha_a", "alpha_b", "k0", "k1", "f0",
                                  "gamma", "beta", "time_constant"),
}

#: Physical bounds ``(lower, upper)`` in SI of the parameters named here; the others get
#: theirs from :func:`_bounds`. CHOICE: coefficients, stiffnesses and the Bouc-Wen shape
#: between 0 (a thousandth of the start for those the files require positive) and
#: :data:`RELATIVE_UPPER` times their start (never negative: a damper dissipates); the
#: driver's time constant 0.1 to 100 ms; the smoothing velocity of the Bingham sign
#: 0.1 mm/s to 10 cm/s; ``f0`` within the records' force range, ``x0`` within +-1 m.
BOUNDS: dict[str, tuple[float, float]] = {
    "time_constant": (1e-4, 0.1),
    "smoothing_velocity": (1e-4, 0.1),
}
RELATIVE_UPPER = 100.0

#: Default starting damper files (models/dampers/), by model.
STARTS = {
    "bingham": "spencer1997_bingham.toml",
    "bouc_wen": "spencer1997_bouc_wen.toml",
    "modified_bouc_wen_current": "shen2005.toml",
    "modified_bouc_wen_voltage": "spencer1997.toml",
}
DAMPER_FOLDER = Path(__file__).resolve().parents[2] / "models" / "dampers"


# -- the fit --------------------------------------------------------------------------
@dataclass(frozen=True)
class Identification:
    """The result of :func:`identify`.

    Attributes
    ----------
    model : str
    damper : Damper
        The fitted damper (numbers), ready for simulations.
    start : Damper
        The damper the fit started from: the start file with the records' command range
        (``x0`` folded into ``f0``; for the Bingham model, its linear least-squares fit);
        the fit then scales its force coefficients by least squares.
    fitted : tuple of str
        The fitted parameters; the others were held at the start's values.
    bounds, standard_errors : dict
        Per fitted parameter, ``(lower, upper)`` and the standard error (SI).
    offsets : tuple of float
        Per record, the fitted initial ``y - x`` of the modified Bouc-Wen model (m), else 0.
    evaluation : Evaluation
        Fit, held-out and pre-yield errors.
    seconds : float
        Wall time of the fit (reading excluded).
    substeps, rate : int, float
        RK4 sub-steps per sample, and the sample rate fitted (Hz).
    iterations, starts : int
        IPOPT iterations of the best start, and the starts tried.
    records : tuple of Record
        The records as fitted (decimated).
    holdout : float
    substep_check : float
        rms change of the fitted damper's force with twice the RK4 sub-steps over the
        first 2000 samples of each record, over std(measured force): the integration
        error, small against the nrmse.
    """

    model: str
    damper: Damper
    start: Damper
    fitted: tuple[str, ...]
    bounds: dict[str, tuple[float, float]]
    standard_errors: dict[str, float]
    offsets: tuple[float, ...]
    evaluation: Evaluation
    seconds: float
    substeps: int
    rate: float
    iterations: int
    starts: int
    records: tuple[Record, ...] = field(repr=False)
    holdout: float = 0.3
    substep_check: float = math.nan

    @property
    def parameters(self) -> dict[str, float]:
        """Every parameter of the fitted damper (SI)."""
        return parameter_values(self.damper)

    def to_json(self) -> dict:
        """The JSON of ``mrcontrol identify --json``."""
        return {"model": self.model, "parameters": self.parameters,
                "fitted": list(self.fitted),
                "standard_errors": self.standard_errors,
                "bounds": {name: list(bound) for name, bound in self.bounds.items()},
                "fit": self.evaluation.fit.to_json(), "holdout": self.evaluation.holdout.to_json(),
                "preyield": {**self.evaluation.preyield.to_json(), "velocity": PREYIELD_VELOCITY},
                "seconds": self.seconds, "substeps": self.substeps, "substep_check": self.substep_check,
                "rate": self.rate,
                "iterations": self.iterations, "starts": self.starts}


def default_start(model: str) -> Path:
    """The damper file a fit of ``model`` starts from by default."""
    return DAMPER_FOLDER / STARTS[model]


def _bounds(damper: Damper, name: str, scale: float, records: list[Record]) -> tuple[float, float]:
    """The bounds of a fitted parameter (SI), ``scale`` its typical magnitude (:func:`_scales`)."""
    if name in BOUNDS:
        return BOUNDS[name]
    if name == "f0":
        spread = max(float(np.max(np.abs(record.force))) for record in records)
        return (-spread, spread)
    if name == "x0":
        return (-1.0, 1.0)
    inner = damper.inner if isinstance(damper, CommandLag) else damper
    check = next(item for item in dataclasses.fields(inner) if item.name == name).metadata["check"]
    # a parameter the files require positive (c0a, c1a) keeps a thousandth of its start
    return (1e-3 * scale if check == "positive" else 0.0, RELATIVE_UPPER * scale)


def _scales(names, start_values, records) -> np.ndarray:
    """A typical magnitude of each parameter: its start; if that is 0, its partner's (``c0a`` for ``c0b``,
    ``alpha_b`` for ``alpha_a``), a hundredth of the force's spread for ``f0``, else 1."""
    scales = []
    for name in names:
        value = abs(start_values[name])
        if value == 0:
            if name == "f0":
                value = 0.01 * max(float(np.std(record.force)) for record in records)
            else:
                other = {"a": "b", "b": "a"}.get(name[-1], "")
                value = abs(start_values.get(name[:-1] + other, 0.0)) or 1.0
        scales.append(value)
    return np.array(scales)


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


class _Problem:
    """The least-squares problem over the decision vector ``(scaled parameters, offsets)``.

    ``residual(z)``, ``jacobian(z) -> (residual, d residual / dz)`` over the fitted
    samples (weighted by 1 / std of the measured force), ``forces(z)`` over each whole
    record, and the IPOPT problem with its Gauss-Newton Hessian.
    """

    def __init__(self, damper: Damper, names: tuple[str, ...], scales: np.ndarray, records: list[Record],
                 holdout: float, substeps: int, compiled: bool):
        self.names, self.scales, self.records, self.holdout = names, scales, records, holdout
        self.has_offset = "y" in damper.state_names
        count = len(names) + (len(records) if self.has_offset else 0)
        self.count = count
        theta = casadi.SX.sym("theta", count)
        symbolic = _with_parameters(damper, {name: theta[i] * scales[i] for i, name in enumerate(names)})
        sample_time = max(record.sample_time for record in records)
        options = {}
        self.folder = None
        if compiled:
            import tempfile

            self.folder = tempfile.mkdtemp(prefix="mrcontrol-jit-")
            options = {"jit": True, "compiler": "shell",
                       "jit_options": {"flags": ["-O1"], "verbose": False, "directory": self.folder}}
        plain = _step_function(symbolic, sample_time, substeps, theta)
        sensitive = _step_function(symbolic, sample_time, substeps, theta, sensitivities=True)
        plain = casadi.Function("sample", plain.sx_in(), plain.call(plain.sx_in()), options)
        sensitive = casadi.Function("sample_sensitivity", sensitive.sx_in(), sensitive.call(sensitive.sx_in()),
                                    options)
        state_symbol = casadi.SX.sym("state", len(damper.state_names))
        motion = casadi.SX.sym("motion", 3)
        last = casadi.Function("last", [state_symbol, motion, theta],
                               [symbolic.equations(state_symbol, motion[0], motion[1], motion[2])[1]])
        z = casadi.MX.sym("z", count)
        residuals, sensitive_residuals, jacobians, forces_full = [], [], [], []
        # the samples fitted: all but the held-out ones (and the very last, whose interval is not simulated)
        stops = [min(holdout_start(record, holdout), len(record) - 1) for record in records]
        measured = np.concatenate([record.force[:stop] for record, stop in zip(records, stops)])
        self.weight = 1.0 / float(np.std(measured))
        self.samples = len(measured)
        for index, record in enumerate(records):
            stop = stops[index]
            offset_index = len(names) + index
            offset_scale = max(float(np.ptp(record.displacement)), 1e-6)
            offset = z[offset_index] * offset_scale if self.has_offset else 0.0
            state = casadi.vertcat(*(record.displacement[0] + offset if name == "y" else value
                                     for name, value in zip(damper.state_names,
                                                            casadi.vertsplit(_initial_state(damper, record)))))
            sensitivity = casadi.DM.zeros(len(damper.state_names), count)
            if self.has_offset:
                sensitivity[damper.state_names.index("y"), offset_index] = offset_scale
            inputs = _inputs(record)
            states, forces = plain.mapaccum("record", len(record) - 1, [0], [0])(state, inputs, z)
            final = last(states[:, -1] if states.numel() else casadi.MX(0, 1),
                         [record.displacement[-1], record.velocity[-1], record.command[-1]], z)
            forces_full.append(casadi.horzcat(forces, final).T)
            _, _, forces_s, gradients = sensitive.mapaccum("fit_sensitivity", stop, [0, 1], [0, 1])(
                state, sensitivity, inputs[:, :stop], z)
            residuals.append((forces[0, :stop].T - record.force[:stop]) * self.weight)
            sensitive_residuals.append((forces_s.T - record.force[:stop]) * self.weight)
            jacobians.append(casadi.reshape(gradients, count, stop).T * self.weight)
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

    def predictions(self, z) -> tuple[np.ndarray, ...]:
        """The force over each whole record at the decision vector ``z`` (N)."""
        return tuple(np.asarray(force).ravel() for force in self.forces.call([z]))

    def solver(self, max_iterations: int):
        options = {"grad_f": self.grad_f, "hess_lag": self.hess_lag, "print_time": False,
                   "show_eval_warnings": False,      # a trial step that overflows is cut back by IPOPT
                   "ipopt": {"print_level": 0, "max_iter": max_iterations, "tol": 1e-10,
                             "acceptable_tol": 1e-6, "sb": "yes", "mu_strategy": "adaptive"}}
        return casadi.nlpsol("identify", "ipopt", self.nlp, options)


#: The coefficients that scale a model's force together (its internal dynamics unchanged).
FORCE_COEFFICIENTS = ("c0a", "c0b", "c1a", "c1b", "alpha_a", "alpha_b", "k0", "k1", "f0")


def _linear_start(problem: _Problem, start_values: dict, names, first: np.ndarray) -> np.ndarray:
    """The start with its force coefficients scaled by ``lambda`` and its offset set, by least squares.

    Scaling every force coefficient by ``lambda`` scales the force by ``lambda`` and
    leaves the internal dynamics alone; ``lambda`` and the offset ``f0`` come from one
    linear least-squares fit of the start's simulated force to the measured one.
    """
    stops = [holdout_start(record, problem.holdout) for record in problem.records]
    predicted = np.concatenate([force[:stop] for force, stop in zip(problem.predictions(first), stops)])
    measured = np.concatenate([record.force[:stop] for record, stop in zip(problem.records, stops)])
    offset = "f0" in names
    base = predicted - (start_values["f0"] if offset else 0.0)
    matrix = np.column_stack([base, np.ones_like(base)]) if offset else base[:, None]
    solution = np.linalg.lstsq(matrix, measured, rcond=None)[0]
    factor = float(solution[0]) if np.isfinite(solution[0]) and solution[0] > 0 else 1.0
    guess = first.copy()
    for i, name in enumerate(names):
        if name in FORCE_COEFFICIENTS:
            guess[i] *= factor
        if name == "f0":
            guess[i] = float(solution[1]) / problem.scales[i]
    return guess


def _bingham_start(damper: BinghamDamper, records: list[Record]) -> Damper:
    """The Bingham model's five coefficients by linear least squares (its smoothing velocity held)."""
    from scipy.optimize import lsq_linear

    rows, forces = [], []
    for record in records:
        command = np.clip(record.command, *damper.command_range)
        sign = np.tanh(record.velocity / damper.smoothing_velocity)
        rows.append(np.column_stack([record.velocity, command * record.velocity, sign, command * sign,
                                     np.ones(len(record))]))
        forces.append(record.force)
    bounds = ([0, 0, 0, 0, -np.inf], [np.inf] * 5)
    solution = lsq_linear(np.vstack(rows), np.concatenate(forces), bounds=bounds).x
    return _with_parameters(damper, dict(zip(("c0a", "c0b", "fca", "fcb", "f0"), solution)))


def identify(records: list[Record], model: str, start: Damper | None = None, holdout: float = 0.3,
             rate: float = FIT_RATE, starts: int = 1, max_iterations: int = 100, compiled: bool = True,
             seed: int = 0) -> Identification:
    """Fit the parameters of ``model`` to ``records`` by minimising the simulated force's error.

    Parameters
    ----------
    records : list of Record
        Measured records (SI); each is decimated to about ``rate`` and its last
        ``holdout`` fraction is held out.
    model : str
        A key of :data:`FITTED` (a ``model =`` of the damper files).
    start : Damper, optional
        The damper to start from (default: the file :func:`default_start`); its
        parameters not in ``FITTED[model]`` are kept, the command range is the records'.
        Its force coefficients are first scaled (and its offset set) by linear least
        squares; the Bingham model's by a linear least-squares fit of all five.
    holdout : float
        Fraction of each record (its end) not fitted, in [0, 0.9].
    rate : float
        Target sample rate of the fit (Hz).
    starts : int
        Starts tried: the (scaled) start, then starts whose Bouc-Wen shape and time
        constant are drawn log-uniformly within a factor 3 of it; the best fit wins.
    max_iterations : int
        IPOPT iterations per start.
    compiled : bool
        Compile the sample step with the system's C compiler (CasADi jit), else CasADi's VM.

    Returns
    -------
    Identification
    """
    if model not in FITTED:
        raise UserError(f"expected one of {', '.join(FITTED)}, got {model!r}", parameter="model")
    if not (0.0 <= holdout <= 0.9):
        raise UserError(f"expected a fraction within 0..0.9, got {holdout!r}", parameter="holdout")
    if starts < 1:
        raise UserError(f"expected a whole number >= 1, got {starts}", parameter="starts")
    if not (math.isfinite(rate) and rate > 0):
        raise UserError(f"expected a positive number in Hz, got {rate!r}", parameter="rate")
    began = clock.perf_counter()
    start = start if start is not None else load_damper(default_start(model))
    low = max(0.0, min(float(np.min(record.command)) for record in records))
    high = max(float(np.percentile(record.command, 99.5)) for record in records)
    start = _with_command_range(start, (low, high))
    names = FITTED[model]
    values = parameter_values(start)
    if "x0" in values and "x0" not in names and "f0" in names:
        # only f0 - k1 x0 is seen: the same force with x0 = 0
        start = _with_parameters(start, {"x0": 0.0, "f0": values["f0"] - values["k1"] * values["x0"]})
    decimated = []
    for record in records:
        factor = max(1, int(math.floor(1.0 / (record.sample_time * rate) + 1e-9)))
        decimated.append(record.decimated(factor))
    fit_rate = 1.0 / max(record.sample_time for record in decimated)
    for record in decimated:
        if holdout_start(record, holdout) < MIN_FITTED_SAMPLES:
            raise UserError(f"{record.file}: {holdout_start(record, holdout)} samples to fit at {fit_rate:.0f} Hz "
                            f"after the held-out {holdout:g}, expected at least {MIN_FITTED_SAMPLES}")
    fitted_part = [dataclasses.replace(record, **{key: getattr(record, key)[:holdout_start(record, holdout)]
                                                  for key in ("time", "displacement", "velocity", "command",
                                                              "force")}) for record in decimated]
    if model == "bingham":
        if not isinstance(start, BinghamDamper):
            raise UserError(f"expected a Bingham damper to start the 'bingham' fit from, got a '{start.name}' "
                            "damper", parameter="start")
        start = _bingham_start(start, fitted_part)
    substeps = substeps_for(start, decimated)
    start_values = parameter_values(start)
    scales = _scales(names, start_values, decimated)
    bounds = {name: _bounds(start, name, scale, decimated) for name, scale in zip(names, scales)}
    for name in names:      # a start outside its bounds is moved in
        low_bound, high_bound = bounds[name]
        start_values[name] = min(max(start_values[name], low_bound), high_bound)
    problem = _Problem(start, names, scales, decimated, holdout, substeps, compiled and _has_compiler())
    folders = [problem.folder]
    solver = problem.solver(max_iterations)
    extra = problem.count - len(names)
    lower = np.r_[[bounds[n][0] / s for n, s in zip(names, scales)], np.full(extra, -10.0)]
    upper = np.r_[[bounds[n][1] / s for n, s in zip(names, scales)], np.full(extra, 10.0)]
    first = np.r_[[start_values[n] / s for n, s in zip(names, scales)], np.zeros(extra)]
    if model != "bingham":
        first = np.clip(_linear_start(problem, start_values, names, first), lower, upper)
    generator = np.random.default_rng(seed)
    best = None
    for attempt in range(max(1, starts)):
        guess = first.copy()
        if attempt:
            for i, name in enumerate(names):
                if name in ("gamma", "beta", "time_constant", "smoothing_velocity"):
                    guess[i] = np.clip(guess[i] * 3.0 ** generator.uniform(-1, 1), lower[i], upper[i])
        solution = solver(x0=guess, lbx=lower, ubx=upper)
        objective = float(solution["f"])
        if math.isfinite(objective) and (best is None or objective < best[0]):
            best = (objective, np.asarray(solution["x"]).ravel(), int(solver.stats()["iter_count"]))
    if best is None:
        raise UserError(f"the fit of {model} failed from every start (non-finite force): try another start",
                        parameter="start")
    _, z, iterations = best

    def fitted(z):
        damper = _with_parameters(start, {name: float(z[i] * scales[i]) for i, name in enumerate(names)})
        offsets = tuple(float(z[len(names) + i] * max(float(np.ptp(r.displacement)), 1e-6))
                        for i, r in enumerate(decimated)) if extra else (0.0,) * len(decimated)
        return damper, offsets

    damper, offsets = fitted(z)
    check = _substep_check(damper, decimated, substeps, offsets)
    while check > SUBSTEP_TOLERANCE and substeps < MAX_SUBSTEPS:
        substeps = min(MAX_SUBSTEPS, 2 * substeps)
        problem = _Problem(start, names, scales, decimated, holdout, substeps, compiled and _has_compiler())
        folders.append(problem.folder)
        solver = problem.solver(max_iterations)
        solution = solver(x0=z, lbx=lower, ubx=upper)
        if not math.isfinite(float(solution["f"])):
            break
        z = np.asarray(solution["x"]).ravel()
        iterations += int(solver.stats()["iter_count"])
        damper, offsets = fitted(z)
        check = _substep_check(damper, decimated, substeps, offsets)
    residual, jacobian = (np.asarray(item) for item in problem.jacobian(z))
    residual = residual.ravel()
    variance = float(residual @ residual) / max(1, len(residual) - problem.count)
    covariance = variance * np.linalg.pinv(jacobian.T @ jacobian)
    errors = {name: float(np.sqrt(max(covariance[i, i], 0.0)) * scales[i]) for i, name in enumerate(names)}
    evaluation = score(decimated, problem.predictions(z), holdout)
    del problem, solver         # CasADi removes its compiled files with the functions; then their folder goes
    for folder in set(folders):
        if folder is not None:
            with contextlib.suppress(OSError):
                os.rmdir(folder)
    seconds = clock.perf_counter() - began
    return Identification(model, damper, start, names, bounds, errors, offsets, evaluation, seconds,
                          substeps, fit_rate, iterations, max(1, starts), tuple(decimated), holdout, check)


def _substep_check(damper: Damper, records: list[Record], substeps: int, offsets, samples: int = 2000) -> float:
    """rms change of the force with twice the sub-steps over the first ``samples`` of each record, / std(force)."""
    changes, forces = [], []
    for record, offset in zip(records, offsets):
        part = Record(record.file, *(getattr(record, key)[:samples] for key in
                                     ("time", "displacement", "velocity", "command", "force")))
        changes.append(simulate(damper, part, 2 * substeps, offset) - simulate(damper, part, substeps, offset))
        forces.append(part.force)
    return float(np.sqrt(np.mean(np.concatenate(changes) ** 2)) / np.std(np.concatenate(forces)))


def _with_command_range(damper: Damper, command_range: tuple[float, float]) -> Damper:
    inner = damper.inner if isinstance(damper, CommandLag) else damper
    inner = dataclasses.replace(inner, command_range=command_range)
    return dataclasses.replace(damper, inner=inner) if isinstance(damper, CommandLag) else inner


def _has_compiler() -> bool:
    import shutil

    return shutil.which("gcc") is not None or shutil.which("cc") is not None
