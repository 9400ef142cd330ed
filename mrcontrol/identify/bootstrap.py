"""Parameter intervals by a block bootstrap over the fitted samples of the records.

The standard errors of ``sigma^2 (J^T J)^-1`` take the residuals for independent; those of a
measured record are correlated in time (the model's error follows the stroke's half-cycles), so
they understate the spread. The block bootstrap keeps that correlation: the fitted samples of
each record are cut into :data:`BLOCKS` contiguous blocks, and each resample draws as many blocks
with replacement from all of them (the non-overlapping block bootstrap of Carlstein 1986, "The use
of subseries values for estimating the variance of a general statistic from a stationary sequence",
Ann. Statist. 14(3), 1171-1179; Lahiri 2003, "Resampling Methods for Dependent Data", Springer,
Sec. 2.5). The model is a dynamical system driven by the whole excitation, so a resample is not a
new record stitched from blocks (its state would jump at every seam): it is the same record with
each block's residuals counted as many times as the block was drawn (weights in the least-squares
objective, :class:`~.problem.FitProblem`), refitted from the fit's optimum. The spread of the
refitted parameters over the resamples gives each a standard error (their standard deviation) and
a percentile interval.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..errors import UserError

__all__ = ["BLOCKS", "LEVEL", "REFIT_TOLERANCE", "Bootstrap", "block_bootstrap", "block_weights"]

#: Blocks per record: CHOICE, 20: about 0.86 s each of the 17.3 s fitted of Dyke's record (some 30 of its
#: half-cycles), where the residual autocorrelation of the fitted model falls below 0.1 within 8 ms (its sum
#: over the lags up to its first zero, 3.3 samples at 1 kHz): a block holds that correlation a hundred times
#: over, and 20 blocks still give C(39, 20) = 6.9e10 distinct resamples (multisets of 20 of them).
BLOCKS = 20
#: The coverage of the percentile intervals.
LEVEL = 0.9
#: IPOPT's tolerance of a refit: CHOICE, 1e-6 (the fit's is 1e-10): on Dyke's record a third fewer iterations,
#: the refitted parameters equal to those at 1e-10 to 3 or 4 digits, far inside their spread over the resamples.
REFIT_TOLERANCE = 1e-6


@dataclass(frozen=True)
class Bootstrap:
    """The refitted parameters of each resample (SI), and how they were drawn."""

    values: dict[str, np.ndarray]
    resamples: int
    blocks: int
    block_seconds: float
    failed: int = 0
    level: float = LEVEL

    @property
    def standard_errors(self) -> dict[str, float]:
        """Per parameter, the standard deviation of its refitted values."""
        return {name: float(np.std(values, ddof=1)) for name, values in self.values.items()}

    @property
    def intervals(self) -> dict[str, tuple[float, float]]:
        """Per parameter, the percentile interval of coverage :attr:`level` of its refitted values."""
        tail = 50.0 * (1.0 - self.level)
        return {name: (float(np.percentile(values, tail)), float(np.percentile(values, 100.0 - tail)))
                for name, values in self.values.items()}

    def to_json(self) -> dict:
        return {"resamples": self.resamples, "failed": self.failed, "blocks": self.blocks,
                "block_seconds": self.block_seconds, "level": self.level,
                "standard_errors": self.standard_errors,
                "intervals": {name: list(bounds) for name, bounds in self.intervals.items()},
                "values": {name: [float(value) for value in values] for name, values in self.values.items()}}


def block_weights(weights: list[np.ndarray], blocks: int, generator: np.random.Generator) -> list[np.ndarray]:
    """One resample: each record's fitted samples (weight above 0) cut into ``blocks`` contiguous blocks of as
    many fitted samples, ``blocks`` times the records' count drawn with replacement, each sample's weight its
    block's draws (0 for a block not drawn).

    >>> resample = block_weights([np.ones(8)], 4, np.random.default_rng(1))
    >>> resample[0].reshape(4, 2)[:, 0] == resample[0].reshape(4, 2)[:, 1], int(resample[0].sum())
    (array([ True,  True,  True,  True]), 8)
    """
    cuts = []
    for weight in weights:
        fitted = np.flatnonzero(weight > 0)
        cuts.append([part for part in np.array_split(fitted, blocks) if len(part)])
    every = [(record, part) for record, parts in enumerate(cuts) for part in parts]
    draws = np.bincount(generator.integers(0, len(every), len(every)), minlength=len(every))
    resampled = [np.zeros_like(weight, dtype=float) for weight in weights]
    for (record, part), count in zip(every, draws):
        resampled[record][part] = count * weights[record][part]
    return resampled


def block_bootstrap(problem_with: Callable, weights: list[np.ndarray], z: np.ndarray, lower: np.ndarray,
                    upper: np.ndarray, names: tuple[str, ...], scales: np.ndarray, resamples: int,
                    blocks: int | None = None, seed: int = 0, max_iterations: int = 100,
                    sample_time: float | None = None) -> Bootstrap:
    """Refit ``resamples`` block resamples (:func:`block_weights`) from the optimum ``z`` within its box.

    Parameters
    ----------
    problem_with : callable
        ``weights -> FitProblem``: the fit's problem with other weights (the same step functions).
    weights : list of numpy.ndarray
        The fit's weights, one per sample of each record.
    z, lower, upper : numpy.ndarray
        The fit's optimum and the decision box.
    names, scales : tuple of str, numpy.ndarray
        The fitted parameters (the first entries of ``z``) and their scales (``value = z * scale``).
    resamples : int
        Resamples refitted; a refit whose objective is not finite is left out (counted in ``failed``).
    blocks : int, optional
        Blocks per record (default :data:`BLOCKS`).
    seed : int
    max_iterations : int
        IPOPT iterations per refit.
    sample_time : float, optional
        The records' sample time (s), for :attr:`Bootstrap.block_seconds`.
    """
    blocks = BLOCKS if blocks is None else blocks
    if resamples < 2:
        raise UserError(f"expected at least 2 resamples, got {resamples}", parameter="bootstrap")
    if blocks < 2:
        raise UserError(f"expected at least 2 blocks, got {blocks}", parameter="blocks")
    generator = np.random.default_rng(seed)
    found: list[np.ndarray] = []
    failed = 0
    for _ in range(resamples):
        problem = problem_with(block_weights(weights, blocks, generator))
        solution = problem.solver(max_iterations, REFIT_TOLERANCE)(x0=z, lbx=lower, ubx=upper)
        if not math.isfinite(float(solution["f"])):
            failed += 1
            continue
        found.append(np.asarray(solution["x"]).ravel()[:len(names)] * scales)
    if len(found) < 2:
        raise UserError(f"{failed} of {resamples} bootstrap refits failed (objective not finite)",
                        parameter="bootstrap")
    table = np.array(found)
    fitted = sum(int(np.count_nonzero(weight > 0)) for weight in weights)
    seconds = fitted / (blocks * len(weights)) * sample_time if sample_time else math.nan
    return Bootstrap({name: table[:, i] for i, name in enumerate(names)}, len(found), blocks, seconds, failed)
