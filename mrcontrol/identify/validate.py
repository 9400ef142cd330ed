"""A damper scored on records it was not fitted on: ``identify --validate`` and ``mrcontrol damper-score``.

The damper, driven by a record's measured stroke and command, is simulated over the whole
record, decimated as a fit decimates it (:func:`~.records.decimation_factor`), and its force is
scored against the measured one: rmse (N), nrmse (rmse over the measured force's standard
deviation) and the pre-yield rmse (the samples below :data:`~.model.PREYIELD_VELOCITY`).

None of the damper's parameters is fitted to the record. Its initial state is the one thing a
record cannot give: the internal displacement ``y`` of the modified Bouc-Wen model relaxes with
a time constant ``(c0 + c1) / k0`` of seconds to minutes (127 s for the damper fitted to Dyke's
record), so the rig's history before the record's first sample shows in its whole force. By
default (``initial="estimated"``) that initial ``y - x`` is estimated on the record, as a fit
estimates it on its records (a least-squares fit of that one number, within the fit's box of
10 stroke ranges), the practice of MATLAB's System Identification Toolbox, whose ``compare``
estimates the initial state of the model it validates "such that the prediction error for observed
output is minimized" (``compareOptions``, ``InitialCondition = 'e'``, its default);
``initial="rest"`` starts it at rest (``y = x``). The other states (the hysteretic variable, the driver's lag)
forget their start within milliseconds and start at rest.
"""

from __future__ import annotations

import contextlib
import math
import os
from dataclasses import dataclass, field

import numpy as np

from ..dampers import Damper
from ..errors import UserError
from .fit import FIT_RATE, Identification, _has_compiler
from .model import MAX_SUBSTEPS, PREYIELD_VELOCITY, Errors, simulate, substeps_for
from .problem import FitProblem
from .records import MIN_ROWS, Record, decimation_factor
from .split import Split, split_masks

__all__ = ["INITIAL", "OFFSET_BOX", "Score", "score_record", "validate"]

#: How a validation record's initial state is set: ``estimated`` (the initial ``y - x``, least squares) or ``rest``.
INITIAL = ("estimated", "rest")
#: The estimated initial ``y - x`` lies within this many stroke ranges of 0, as a fit's offsets do.
OFFSET_BOX = 10.0


@dataclass(frozen=True)
class Score:
    """A damper's errors on one record (at the rate it was scored at).

    Attributes
    ----------
    file : str
    errors, preyield : Errors
        Over every sample, and over the samples whose stroke velocity is below ``preyield_velocity``.
    rate : float
        Sample rate scored (Hz): the record decimated to about the fit's.
    substeps : int
        RK4 sub-steps per sample.
    initial : str
        :data:`INITIAL`.
    offset : float
        The initial ``y - x`` (m): estimated, or 0 (at rest, or a model without ``y``).
    preyield_velocity : float
    record : Record
        The record as scored (decimated).
    predicted : numpy.ndarray
        The damper's force at each sample of ``record`` (N).
    lower : Errors or None
        With a split, the errors on its lower part (``errors`` and ``preyield`` are on its upper part).
    split : dict or None
        The split (:func:`~.split.split_masks`'s description).
    """

    file: str
    errors: Errors
    preyield: Errors
    rate: float
    substeps: int
    initial: str
    offset: float
    preyield_velocity: float = PREYIELD_VELOCITY
    record: Record | None = field(default=None, repr=False)
    predicted: np.ndarray | None = field(default=None, repr=False)
    lower: Errors | None = None
    split: dict | None = None

    def to_json(self) -> dict:
        """``{"file", "rmse", "nrmse", "preyield": {"rmse", "nrmse", "velocity"}, "samples", "rate", ...}``."""
        data = {"file": self.file, **self.errors.to_json(),
                "preyield": {**self.preyield.to_json(), "velocity": self.preyield_velocity},
                "samples": self.errors.samples, "rate": self.rate, "substeps": self.substeps,
                "initial": self.initial, "offset": self.offset}
        if self.split is not None and self.lower is not None:
            data.update(split=self.split, lower={**self.lower.to_json(), "samples": self.lower.samples})
        return data

    def note(self) -> str:
        """The line of a damper file's ``[meta].notes`` (``VALIDATION: ...``; no ``FIT:`` line's form)."""
        start = (f"initial y - x estimated ({self.offset * 1e3:.4g} mm)" if self.initial == "estimated"
                 and self.offset else "from rest")
        where = ""
        if self.split is not None:
            where = f" on the half-cycles at or above {self.split['threshold']:.4g} {self.split['unit']}"
        return (f"VALIDATION: {self.file}, not fitted{where}: rmse {self.errors.rmse:.4g} N "
                f"(nrmse {self.errors.nrmse:.4g}), "
                f"pre-yield (|v| < {self.preyield_velocity:g} m/s) rmse {self.preyield.rmse:.4g} N, "
                f"{self.errors.samples} samples at {self.rate:.1f} Hz, {start}.")


def score_record(damper: Damper, record: Record, rate: float = FIT_RATE, substeps: int | None = None,
                 initial: str = "estimated", compiled: bool = True,
                 preyield_velocity: float = PREYIELD_VELOCITY, split: Split | None = None) -> Score:
    """Simulate ``damper`` over ``record`` (decimated to about ``rate``) and score its force.

    With ``split``, the force is scored on the split's upper part, and the initial ``y - x`` estimated on its
    lower part, as ``identify --split`` treats a record (the errors on the lower part are :attr:`Score.lower`).

    Parameters
    ----------
    damper : Damper
    record : Record
        A measured record (SI), at any rate.
    rate : float
        Target sample rate (Hz), as a fit's (``mrcontrol identify --rate``).
    substeps : int, optional
        RK4 sub-steps per sample (default :func:`~.model.substeps_for` the damper over the record).
    initial : str
        :data:`INITIAL` (module docstring).
    compiled : bool
        Compile the estimate of the initial ``y - x`` with the system's C compiler (CasADi jit).
    preyield_velocity : float
        m/s.
    split : Split, optional
    """
    if initial not in INITIAL:
        raise UserError(f"expected one of {', '.join(INITIAL)}, got {initial!r}", parameter="initial")
    if not (math.isfinite(rate) and rate > 0):
        raise UserError(f"expected a positive number in Hz, got {rate!r}", parameter="rate")
    decimated = record.decimated(decimation_factor(record, rate))
    if len(decimated) < MIN_ROWS:
        raise UserError(f"{record.file}: {len(decimated)} samples at {1 / decimated.sample_time:.0f} Hz, expected "
                        f"at least {MIN_ROWS}")
    substeps = substeps or substeps_for(damper, [decimated])
    lower = upper = np.ones(len(decimated), dtype=bool)
    description = None
    if split is not None:
        fitted, scored, description = split_masks([decimated], split)
        lower, upper = fitted[0], scored[0]
    offset = 0.0
    if initial == "estimated" and "y" in damper.state_names:
        offset, predicted = _estimated_offset(damper, decimated, substeps, compiled, lower)
    else:
        predicted = simulate(damper, decimated, substeps)
    slow = upper & (np.abs(decimated.velocity) < preyield_velocity)
    return Score(record.file, Errors.of(predicted[upper], decimated.force[upper]),
                 Errors.of(predicted[slow], decimated.force[slow]), 1.0 / decimated.sample_time, substeps,
                 initial, offset, preyield_velocity, decimated, predicted,
                 Errors.of(predicted[lower], decimated.force[lower]) if split is not None else None, description)


def _estimated_offset(damper: Damper, record: Record, substeps: int, compiled: bool, samples: np.ndarray
                      ) -> tuple[float, np.ndarray]:
    """The initial ``y - x`` (m) that minimises the force's squared error over the ``samples`` of ``record``
    (IPOPT, Gauss-Newton: the fit's own problem with no parameter), and the force it gives."""
    problem = FitProblem(damper, (), np.zeros(0), [record], [samples.astype(float)], substeps,
                         compiled and _has_compiler())
    solution = problem.solver(50)(x0=np.zeros(1), lbx=np.full(1, -OFFSET_BOX), ubx=np.full(1, OFFSET_BOX))
    z = np.asarray(solution["x"]).ravel()
    predicted = problem.predictions(z)[0]
    offset = float(z[0]) * max(float(np.ptp(record.displacement)), 1e-6)
    folder = problem.folder
    del problem, solution
    if folder is not None:
        with contextlib.suppress(OSError):
            os.rmdir(folder)
    if not np.all(np.isfinite(predicted)):
        raise UserError(f"{record.file}: the damper's force is not finite along the record")
    return offset, predicted


def validate(result: Identification, records: list[Record], rate: float = FIT_RATE, initial: str = "estimated",
             compiled: bool = True) -> list[Score]:
    """Score the fitted damper of ``result`` on each of ``records`` (never fitted), decimated to about ``rate``
    (the fit's target rate) and integrated with the fit's RK4 step (its sub-steps per fitted sample, scaled to
    each record's sample time), so that a record the fit was fitted on, given again, scores the fit's own
    error on it."""
    scores = []
    for record in records:
        sample_time = record.sample_time * decimation_factor(record, rate)
        substeps = int(min(MAX_SUBSTEPS, max(1, math.ceil(result.substeps * sample_time * result.rate - 1e-6))))
        scores.append(score_record(result.damper, record, rate, substeps, initial, compiled))
    return scores
