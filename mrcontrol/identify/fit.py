"""The fit: IPOPT on the simulation error, from a starting damper file, within physical bounds."""

from __future__ import annotations

import contextlib
import math
import os
import time as clock
from dataclasses import dataclass, field

import numpy as np

from ..dampers import Damper
from ..errors import UserError
from .bootstrap import Bootstrap, block_bootstrap
from .model import (MAX_SUBSTEPS, PREYIELD_VELOCITY, FitEvaluation, holdout_masks, parameter_values, score, simulate,
                    substeps_for, with_parameters)
from .problem import FitProblem, StepFunctions
from .records import MIN_FITTED_SAMPLES, Record, decimation_factor
from .split import Split, split_masks
from .start import (BOUNDS, DAMPER_FOLDER, FORCE_COEFFICIENTS, RELATIVE_UPPER, STARTS, bingham_start, bounded_start,
                    decision_box, default_start, start_damper)

__all__ = ["BOUNDS", "DAMPER_FOLDER", "FIT_RATE", "FITTED", "FORCE_COEFFICIENTS", "RELATIVE_UPPER", "STARTS",
           "SUBSTEP_TOLERANCE", "Identification", "default_start", "identify"]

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
    evaluation : FitEvaluation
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
        The held-out fraction (0 with a ``split``: its scored part is held out instead).
    substep_check : float
        rms change of the fitted damper's force with twice the RK4 sub-steps over the
        first 2000 samples of each record, over std(measured force): the integration
        error, small against the nrmse.
    masks : tuple of (tuple of numpy.ndarray)
        ``(fitted, scored)``: per record (as fitted), which samples were fitted and which scored as held out.
    split : dict or None
        The split fitted (:func:`~.split.split_masks`): ``kind``, ``threshold`` (Hz or m), ``unit``,
        ``gate`` (m), ``fitted_samples``, ``scored_samples``, ``half_cycles``; ``None``: the last
        ``holdout`` was held out.
    bootstrap : Bootstrap or None
        The block bootstrap's parameter intervals (:func:`~.bootstrap.block_bootstrap`), if asked for.
    """

    model: str
    damper: Damper
    start: Damper
    fitted: tuple[str, ...]
    bounds: dict[str, tuple[float, float]]
    standard_errors: dict[str, float]
    offsets: tuple[float, ...]
    evaluation: FitEvaluation
    seconds: float
    substeps: int
    rate: float
    iterations: int
    starts: int
    records: tuple[Record, ...] = field(repr=False)
    holdout: float = 0.3
    substep_check: float = math.nan
    masks: tuple[tuple[np.ndarray, ...], tuple[np.ndarray, ...]] = field(default=((), ()), repr=False)
    split: dict | None = None
    bootstrap: Bootstrap | None = None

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
                "iterations": self.iterations, "starts": self.starts,
                "split": self.split, "offsets": list(self.offsets),
                "bootstrap": self.bootstrap.to_json() if self.bootstrap is not None else None}


@dataclass(frozen=True)
class _Setup:
    """What every solve of one :func:`identify` shares: the start, the fitted parameters and their
    scales, the records as fitted (decimated), the held-out fraction and the solver's options."""

    start: Damper
    names: tuple[str, ...]
    scales: np.ndarray
    records: list[Record]
    weights: list[np.ndarray]
    compiled: bool
    max_iterations: int

    def problem(self, substeps: int, weights: list[np.ndarray] | None = None,
                steps: StepFunctions | None = None) -> FitProblem:
        """The least-squares problem with ``substeps`` RK4 steps per sample (``weights``: other weights than the
        fit's; ``steps``: the step functions of an earlier problem of the same sub-steps)."""
        return FitProblem(self.start, self.names, self.scales, self.records,
                          self.weights if weights is None else weights, substeps, self.compiled and _has_compiler(),
                          steps)

    def fitted(self, z) -> tuple[Damper, tuple[float, ...]]:
        """The damper at the decision vector ``z``, and each record's initial ``y - x`` (m; 0 without it)."""
        names, scales, records = self.names, self.scales, self.records
        damper = with_parameters(self.start, {name: float(z[i] * scales[i]) for i, name in enumerate(names)})
        offsets = tuple(float(z[len(names) + i] * max(float(np.ptp(r.displacement)), 1e-6))
                        for i, r in enumerate(records)) if len(z) > len(names) else (0.0,) * len(records)
        return damper, offsets


def identify(records: list[Record], model: str, start: Damper | None = None, holdout: float = 0.3,
             rate: float = FIT_RATE, starts: int = 1, max_iterations: int = 100, compiled: bool = True,
             seed: int = 0, split: Split | None = None, bootstrap: int = 0, blocks: int | None = None
             ) -> Identification:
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
        Fraction of each record (its end) not fitted, in [0, 0.9]; not used with ``split``.
    rate : float
        Target sample rate of the fit (Hz).
    starts : int
        Starts tried: the (scaled) start, then starts whose Bouc-Wen shape and time
        constant are drawn log-uniformly within a factor 3 of it; the best fit wins.
    max_iterations : int
        IPOPT iterations per start.
    compiled : bool
        Compile the sample step with the system's C compiler (CasADi jit), else CasADi's VM.
    seed : int
        Seed of the extra starts and of the bootstrap's resamples.
    split : Split, optional
        Fit the samples of the half-cycles below the split's frequency or amplitude, score the others
        (:mod:`~.split`), instead of holding out the last ``holdout``.
    bootstrap : int
        Resamples of the block bootstrap of the parameters (:func:`~.bootstrap.block_bootstrap`); 0: none.
    blocks : int, optional
        The bootstrap's blocks per record (default :data:`~.bootstrap.BLOCKS`).

    Returns
    -------
    Identification
    """
    _check_arguments(model, holdout, starts, rate, bootstrap, blocks)
    holdout = 0.0 if split is not None else holdout
    began = clock.perf_counter()
    names = FITTED[model]
    start = start_damper(model, names, start, records)
    decimated, fit_rate = _decimated(records, rate)
    masks, split_info = _masks(decimated, holdout, split, fit_rate)
    weights = [mask.astype(float) for mask in masks[0]]
    if model == "bingham":
        start = bingham_start(start, decimated, weights)
    substeps = substeps_for(start, decimated)
    start_values, scales, bounds = bounded_start(start, names, decimated)
    setup = _Setup(start, names, scales, decimated, weights, compiled, max_iterations)
    problem = setup.problem(substeps)
    folders = [problem.folder]
    solver = problem.solver(max_iterations)
    lower, upper, first = decision_box(problem, start_values, bounds, model)
    z, iterations = _best_start(solver, first, lower, upper, names, starts, seed, model)
    problem, z, iterations, substeps, damper, offsets, check = _refined(setup, problem, z, iterations, substeps,
                                                                        lower, upper, folders)
    errors = _standard_errors(problem, z, names, scales)
    evaluation = score(decimated, problem.predictions(z), holdout, masks=masks)
    intervals = None
    if bootstrap:
        steps = problem.steps
        intervals = block_bootstrap(lambda resampled: setup.problem(substeps, resampled, steps), weights,
                                    z, lower, upper, names, scales, bootstrap, blocks, seed, max_iterations,
                                    1.0 / fit_rate)
        del steps
    del problem, solver         # CasADi removes its compiled files with the functions; then their folder goes
    _remove_folders(folders)
    seconds = clock.perf_counter() - began
    return Identification(model, damper, start, names, bounds, errors, offsets, evaluation, seconds,
                          substeps, fit_rate, iterations, max(1, starts), tuple(decimated), holdout, check,
                          (tuple(masks[0]), tuple(masks[1])), split_info, intervals)


def _check_arguments(model: str, holdout: float, starts: int, rate: float, bootstrap: int = 0,
                     blocks: int | None = None) -> None:
    """Refuse a model :data:`FITTED` lacks, a held-out fraction outside 0..0.9, fewer than one start, a
    rate that is not a positive number, and a bootstrap of one resample or of fewer than two blocks."""
    if bootstrap < 0 or bootstrap == 1:
        raise UserError(f"expected 0 (none) or at least 2 resamples, got {bootstrap}", parameter="bootstrap")
    if blocks is not None and blocks < 2:
        raise UserError(f"expected at least 2 blocks, got {blocks}", parameter="blocks")
    if model not in FITTED:
        raise UserError(f"expected one of {', '.join(FITTED)}, got {model!r}", parameter="model")
    if not (0.0 <= holdout <= 0.9):
        raise UserError(f"expected a fraction within 0..0.9, got {holdout!r}", parameter="holdout")
    if starts < 1:
        raise UserError(f"expected a whole number >= 1, got {starts}", parameter="starts")
    if not (math.isfinite(rate) and rate > 0):
        raise UserError(f"expected a positive number in Hz, got {rate!r}", parameter="rate")


def _decimated(records: list[Record], rate: float) -> tuple[list[Record], float]:
    """Each record decimated to about ``rate`` (Hz) (:func:`~.records.decimation_factor`), and the sample rate
    fitted (the slowest record's)."""
    decimated = [record.decimated(decimation_factor(record, rate)) for record in records]
    return decimated, 1.0 / max(record.sample_time for record in decimated)


def _masks(records: list[Record], holdout: float, split: Split | None, fit_rate: float
           ) -> tuple[tuple[list[np.ndarray], list[np.ndarray]], dict | None]:
    """``((fitted, scored), split)``: the samples fitted and scored of each record (the last ``holdout`` held
    out, or ``split``'s parts) and the split's description; a record that leaves fewer than
    :data:`~.records.MIN_FITTED_SAMPLES` samples to fit is refused."""
    if split is None:
        masks, info, after = holdout_masks(records, holdout), None, f"after the held-out {holdout:g}"
    else:
        fitted, scored, info = split_masks(records, split)
        masks, after = (fitted, scored), f"below the split's {info['threshold']:.4g} {info['unit']}"
    for record, mask in zip(records, masks[0]):
        count = int(np.count_nonzero(mask[:-1]))
        if count < MIN_FITTED_SAMPLES:
            raise UserError(f"{record.file}: {count} samples to fit at {fit_rate:.0f} Hz {after}, "
                            f"expected at least {MIN_FITTED_SAMPLES}")
    return masks, info


def _best_start(solver, first: np.ndarray, lower: np.ndarray, upper: np.ndarray, names: tuple[str, ...],
                starts: int, seed: int, model: str) -> tuple[np.ndarray, int]:
    """IPOPT (``solver``) from ``first``, then from ``starts - 1`` starts whose Bouc-Wen shape and time
    constants are drawn log-uniformly within a factor 3 of it (``seed``): the best solution and its
    iterations."""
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
    return z, iterations


def _refined(setup: _Setup, problem: FitProblem, z: np.ndarray, iterations: int, substeps: int,
             lower: np.ndarray, upper: np.ndarray, folders: list):
    """The fit at ``z`` repeated from its result with twice the sub-steps while :func:`_substep_check`
    is above :data:`SUBSTEP_TOLERANCE`, up to :data:`MAX_SUBSTEPS` (a solve whose force is not finite
    stops it); each new problem's jit folder is added to ``folders``.

    Returns ``(problem, z, iterations, substeps, damper, offsets, check)``: the last problem and its
    sub-steps, the last finite solution with the iterations of every solve, and its damper, offsets
    and check.
    """
    damper, offsets = setup.fitted(z)
    check = _substep_check(damper, setup.records, substeps, offsets)
    while check > SUBSTEP_TOLERANCE and substeps < MAX_SUBSTEPS:
        substeps = min(MAX_SUBSTEPS, 2 * substeps)
        problem = setup.problem(substeps)
        folders.append(problem.folder)
        solver = problem.solver(setup.max_iterations)
        solution = solver(x0=z, lbx=lower, ubx=upper)
        if not math.isfinite(float(solution["f"])):
            break
        z = np.asarray(solution["x"]).ravel()
        iterations += int(solver.stats()["iter_count"])
        damper, offsets = setup.fitted(z)
        check = _substep_check(damper, setup.records, substeps, offsets)
    return problem, z, iterations, substeps, damper, offsets, check


def _standard_errors(problem: FitProblem, z: np.ndarray, names: tuple[str, ...], scales: np.ndarray
                     ) -> dict[str, float]:
    """The standard error of each parameter of ``names`` (SI) from the residuals and their Jacobian at ``z``."""
    residual, jacobian = (np.asarray(item) for item in problem.jacobian(z))
    residual = residual.ravel()
    variance = float(residual @ residual) / max(1, len(residual) - problem.count)
    covariance = variance * np.linalg.pinv(jacobian.T @ jacobian)
    return {name: float(np.sqrt(max(covariance[i, i], 0.0)) * scales[i]) for i, name in enumerate(names)}


def _remove_folders(folders: list) -> None:
    """Remove the jit folders (empty once CasADi removed the compiled files with their functions)."""
    for folder in set(folders):
        if folder is not None:
            with contextlib.suppress(OSError):
                os.rmdir(folder)


def _substep_check(damper: Damper, records: list[Record], substeps: int, offsets, samples: int = 2000) -> float:
    """rms change of the force with twice the sub-steps over the first ``samples`` of each record, / std(force)."""
    changes, forces = [], []
    for record, offset in zip(records, offsets):
        part = Record(record.file, *(getattr(record, key)[:samples] for key in
                                     ("time", "displacement", "velocity", "command", "force")))
        changes.append(simulate(damper, part, 2 * substeps, offset) - simulate(damper, part, substeps, offset))
        forces.append(part.force)
    return float(np.sqrt(np.mean(np.concatenate(changes) ** 2)) / np.std(np.concatenate(forces)))


def _has_compiler() -> bool:
    import shutil

    return shutil.which("gcc") is not None or shutil.which("cc") is not None
