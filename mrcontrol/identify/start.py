"""The fit's start: the damper it starts from, the bounds and scales of the fitted parameters, and the
decision vector's first value and box.

The start is a damper file (:data:`STARTS`, else the caller's) with the records' command range,
its force coefficients scaled and its offset set by linear least squares (the Bingham model's
five coefficients fitted so); the bounds are physical (:data:`BOUNDS`) and the parameters are
scaled by their starting values (:mod:`mrcontrol.identify`).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from .. import library
from ..dampers import BinghamDamper, CommandLag, Damper, load_damper
from ..errors import UserError
from .model import parameter_values, with_parameters
from .problem import FitProblem
from .records import Record

__all__ = ["BOUNDS", "DAMPER_FOLDER", "FORCE_COEFFICIENTS", "RELATIVE_UPPER", "STARTS", "bingham_start",
           "bounded_start", "decision_box", "default_start", "start_damper"]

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
DAMPER_FOLDER = library.dampers.root

#: The coefficients that scale a model's force together (its internal dynamics unchanged).
FORCE_COEFFICIENTS = ("c0a", "c0b", "c1a", "c1b", "alpha_a", "alpha_b", "k0", "k1", "f0")


def default_start(model: str) -> Path:
    """The damper file a fit of ``model`` starts from by default."""
    return DAMPER_FOLDER / STARTS[model]


def start_damper(model: str, names: tuple[str, ...], start: Damper | None, records: list[Record]) -> Damper:
    """The damper a fit of ``model`` (of the parameters ``names``) starts from: ``start`` (default: the
    file :func:`default_start`) with the command range of ``records``, and ``x0`` folded into ``f0``
    where ``f0`` is fitted and ``x0`` held."""
    start = start if start is not None else load_damper(default_start(model))
    low = max(0.0, min(float(np.min(record.command)) for record in records))
    high = max(float(np.percentile(record.command, 99.5)) for record in records)
    start = _with_command_range(start, (low, high))
    values = parameter_values(start)
    if "x0" in values and "x0" not in names and "f0" in names:
        # only f0 - k1 x0 is seen: the same force with x0 = 0
        start = with_parameters(start, {"x0": 0.0, "f0": values["f0"] - values["k1"] * values["x0"]})
    return start


def _with_command_range(damper: Damper, command_range: tuple[float, float]) -> Damper:
    """``damper`` (or the model inside its command lag) with the command range ``command_range``."""
    inner = damper.inner if isinstance(damper, CommandLag) else damper
    inner = dataclasses.replace(inner, command_range=command_range)
    return dataclasses.replace(damper, inner=inner) if isinstance(damper, CommandLag) else inner


def bingham_start(start: Damper, records: list[Record], weights: list[np.ndarray]) -> Damper:
    """The Bingham fit's start: :func:`_bingham_least_squares` on the fitted samples of each record (weight
    above 0; the model has no state, so its samples stand alone); ``start`` must be a Bingham damper."""
    fitted_part = [dataclasses.replace(record, **{key: getattr(record, key)[np.asarray(weight) > 0]
                                                  for key in ("time", "displacement", "velocity", "command",
                                                              "force")}) for record, weight in zip(records, weights)]
    if not isinstance(start, BinghamDamper):
        raise UserError(f"expected a Bingham damper to start the 'bingham' fit from, got a '{start.name}' "
                        "damper", parameter="start")
    return _bingham_least_squares(start, fitted_part)


def _bingham_least_squares(damper: BinghamDamper, records: list[Record]) -> Damper:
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
    return with_parameters(damper, dict(zip(("c0a", "c0b", "fca", "fcb", "f0"), solution)))


def bounded_start(start: Damper, names: tuple[str, ...], records: list[Record]
                  ) -> tuple[dict[str, float], np.ndarray, dict[str, tuple[float, float]]]:
    """The parameters of ``start`` (each of ``names`` moved within its bounds), and the scales
    (:func:`_scales`) and bounds (:func:`_bounds`) of ``names``."""
    start_values = parameter_values(start)
    scales = _scales(names, start_values, records)
    bounds = {name: _bounds(start, name, scale, records) for name, scale in zip(names, scales)}
    for name in names:      # a start outside its bounds is moved in
        low_bound, high_bound = bounds[name]
        start_values[name] = min(max(start_values[name], low_bound), high_bound)
    return start_values, scales, bounds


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


def decision_box(problem: FitProblem, start_values: dict[str, float], bounds: dict[str, tuple[float, float]],
                 model: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``lower, upper, first``: the bounds of the decision vector (the scaled parameters, then the offsets
    in displacement ranges, within +-10) and its first value, the start (its force coefficients and
    offset set by :func:`_linear_start`, but for the Bingham model)."""
    names, scales = problem.names, problem.scales
    extra = problem.count - len(names)
    lower = np.r_[[bounds[n][0] / s for n, s in zip(names, scales)], np.full(extra, -10.0)]
    upper = np.r_[[bounds[n][1] / s for n, s in zip(names, scales)], np.full(extra, 10.0)]
    first = np.r_[[start_values[n] / s for n, s in zip(names, scales)], np.zeros(extra)]
    if model != "bingham":
        first = np.clip(_linear_start(problem, start_values, names, first), lower, upper)
    return lower, upper, first


def _linear_start(problem: FitProblem, start_values: dict, names, first: np.ndarray) -> np.ndarray:
    """The start with its force coefficients scaled by ``lambda`` and its offset set, by least squares.

    Scaling every force coefficient by ``lambda`` scales the force by ``lambda`` and
    leaves the internal dynamics alone; ``lambda`` and the offset ``f0`` come from one
    linear least-squares fit of the start's simulated force to the measured one.
    """
    predicted = np.concatenate([force[index] for force, index in zip(problem.predictions(first), problem.fitted)])
    measured = np.concatenate([record.force[index] for record, index in zip(problem.records, problem.fitted)])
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
