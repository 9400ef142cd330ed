"""The damper model with symbolic parameters, simulated along a record, and its errors."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import casadi
import numpy as np

from ..dampers import CommandLag, Damper
from .records import Record

__all__ = ["MAX_SUBSTEPS", "PREYIELD_VELOCITY", "STEP_RATE", "Errors", "FitEvaluation", "evaluate", "holdout_masks",
           "holdout_start", "parameter_unit", "parameter_values", "record_initial_state", "record_inputs",
           "record_step_function", "score", "simulate", "substeps_for", "trajectory", "with_parameters"]

#: Upper bound of ``rate * step`` for the RK4 sub-step, ``rate`` the model's fastest
#: internal dynamics at the start (Damper.fastest_rate over the record's range, a
#: worst case over its grid): within RK4's stability limit on the real axis (2.78).
#: Each fit checks it: :attr:`Identification.substep_check` is the change of the force
#: with twice the sub-steps.
STEP_RATE = 2.5
#: Upper bound of sub-steps per sample.
MAX_SUBSTEPS = 64
#: Stroke velocity below which a sample counts as pre-yield (m/s): CHOICE, 2 cm/s, within
#: the steep (pre-yield, hysteretic) branch of the force-velocity loops of Dyke's record
#: (docs/figures/identify_dyke_loops.png; the Bingham fit's smoothing velocity is 4.4 cm/s).
PREYIELD_VELOCITY = 0.02


# -- the model with symbolic parameters ------------------------------------------------
def with_parameters(damper: Damper, values: dict) -> Damper:
    """``damper`` with some parameters replaced (numbers or CasADi symbols)."""
    if isinstance(damper, CommandLag):
        inner = {key: value for key, value in values.items() if key != "time_constant"}
        return dataclasses.replace(damper, inner=dataclasses.replace(damper.inner, **inner),
                                   time_constant=values.get("time_constant", damper.time_constant))
    return dataclasses.replace(damper, **values)


def parameter_values(damper: Damper) -> dict[str, float]:
    """The parameters of a damper as a file writes them (``time_constant`` of a lag included)."""
    inner = damper.inner if isinstance(damper, CommandLag) else damper
    values = {item.name: float(getattr(inner, item.name)) for item in dataclasses.fields(inner)
              if "check" in item.metadata}
    if isinstance(damper, CommandLag):
        values["time_constant"] = float(damper.time_constant)
    return values


def parameter_unit(damper: Damper, name: str) -> str:
    """The SI unit of a parameter of ``damper``."""
    if name == "time_constant":
        return "s"
    inner = damper.inner if isinstance(damper, CommandLag) else damper
    unit = next(item for item in dataclasses.fields(inner) if item.name == name).metadata["unit"]
    return unit.format(command=damper.command_unit)


def _hermite(start, end, slope_start, slope_end, step, fraction):
    """Cubic Hermite value and slope at ``fraction`` of an interval of length ``step``."""
    s = fraction
    value = ((2 * s**3 - 3 * s**2 + 1) * start + (s**3 - 2 * s**2 + s) * step * slope_start
             + (-2 * s**3 + 3 * s**2) * end + (s**3 - s**2) * step * slope_end)
    slope = ((6 * s**2 - 6 * s) * start / step + (3 * s**2 - 4 * s + 1) * slope_start
             + (-6 * s**2 + 6 * s) * end / step + (3 * s**2 - 2 * s) * slope_end)
    return value, slope


def record_step_function(damper: Damper, sample_time: float, substeps: int, parameters=None,
                   sensitivities: bool = False) -> casadi.Function:
    """One sample of the record: ``(state, inputs, parameters) -> (next state, force at the sample)``.

    ``inputs`` = (x_k, x_k+1, v_k, v_k+1, u_k): the stroke is the cubic Hermite
    interpolant of the displacement with the velocity as its slope, the command is held
    (a digital command's zero-order hold; a linear ramp would delay a switch by half a
    sample, which the fit of the driver's time constant would absorb). With ``sensitivities`` the
    function also takes and returns ``S = d state / d parameters`` and returns
    ``d force / d parameters`` (forward sensitivities through the same RK4 steps).
    """
    count = len(damper.state_names)
    state = casadi.SX.sym("state", count)
    inputs = casadi.SX.sym("inputs", 5)
    theta = parameters if parameters is not None else casadi.SX.sym("parameters", 0)
    x0, x1, v0, v1, command = (inputs[i] for i in range(5))
    step = sample_time / substeps

    def rate(s, fraction):
        stroke, velocity = _hermite(x0, x1, v0, v1, sample_time, fraction)
        return damper.equations(s, stroke, velocity, command)

    force = rate(state, 0.0)[1]
    after = state
    for index in range(substeps):
        a, b = index / substeps, (index + 0.5) / substeps
        c = (index + 1) / substeps
        k1 = rate(after, a)[0]
        k2 = rate(after + step / 2 * k1, b)[0]
        k3 = rate(after + step / 2 * k2, b)[0]
        k4 = rate(after + step * k3, c)[0]
        after = after + step / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    after = casadi.vec(after) if count else casadi.SX(0, 1)
    if not sensitivities:
        return casadi.Function("sample", [state, inputs, theta], [after, force])
    sensitivity = casadi.SX.sym("sensitivity", count, theta.numel())
    if count:
        next_sensitivity = casadi.jacobian(after, state) @ sensitivity + casadi.jacobian(after, theta)
    else:
        next_sensitivity = casadi.SX(0, theta.numel())
    force_gradient = casadi.jacobian(force, state) @ sensitivity + casadi.jacobian(force, theta)
    return casadi.Function("sample_sensitivity", [state, sensitivity, inputs, theta],
                           [after, next_sensitivity, force, force_gradient])


def record_inputs(record: Record) -> np.ndarray:
    """The 5 x (n - 1) matrix of sample-to-sample inputs of :func:`record_step_function`."""
    return np.vstack([record.displacement[:-1], record.displacement[1:], record.velocity[:-1],
                      record.velocity[1:], record.command[:-1]])


def record_initial_state(damper: Damper, record: Record, offset=0.0):
    """The state at the record's first sample.

    At rest (:meth:`Damper.initial_state`), except: the internal displacement ``y`` of the
    modified Bouc-Wen model starts at the measured stroke plus ``offset`` (a fitted
    value: its mode is slow, ``(c0 + c1) / k0``, seconds), and the lag's ``psi`` at the
    first command.
    """
    state = [casadi.DM(value) for value in damper.initial_state()]
    names = damper.state_names
    if "y" in names:
        state[names.index("y")] = record.displacement[0] + offset
    if "psi" in names:
        low, high = damper.command_range
        state[names.index("psi")] = min(max(record.command[0], low), high)
    return casadi.vertcat(*state) if state else casadi.DM(0, 1)


def substeps_for(damper: Damper, records: list[Record]) -> int:
    """RK4 sub-steps per sample: ``rate * step <= STEP_RATE`` over the records' range (at most MAX_SUBSTEPS)."""
    stroke = max(float(np.max(np.abs(record.displacement))) for record in records)
    velocity = max(float(np.max(np.abs(record.velocity))) for record in records)
    rate = damper.fastest_rate(max_stroke=max(stroke, 1e-6), max_velocity=max(velocity, 1e-6))
    step = max(record.sample_time for record in records)
    return int(min(MAX_SUBSTEPS, max(1, math.ceil(rate * step / STEP_RATE))))


def simulate(damper: Damper, record: Record, substeps: int | None = None, offset: float = 0.0) -> np.ndarray:
    """The force of ``damper`` driven by the record's displacement, velocity and command (N).

    Examples
    --------
    >>> from mrcontrol.dampers import PassiveDamper
    >>> t = np.linspace(0, 1, 201)
    >>> record = Record("sine", t, 0.01 * np.sin(2 * np.pi * t), 0.02 * np.pi * np.cos(2 * np.pi * t),
    ...                 np.zeros_like(t), np.zeros_like(t))
    >>> force = simulate(PassiveDamper(coefficient=1000.0), record)
    >>> round(float(force.max()), 3)   # 1000 N s/m * 2 pi 0.01 m/s
    62.832
    """
    return trajectory(damper, record, substeps, offset)[1]


def trajectory(damper: Damper, record: Record, substeps: int | None = None, offset: float = 0.0
               ) -> tuple[np.ndarray, np.ndarray]:
    """``(states, force)`` of ``damper`` driven by the record: its internal states at every sample
    ``(len(state_names), len(record))`` and its force there (N)."""
    substeps = substeps or substeps_for(damper, [record])
    sample = record_step_function(damper, record.sample_time, substeps)
    run = sample.mapaccum("record", len(record) - 1, [0], [0])
    last = damper.function()
    start = record_initial_state(damper, record, offset)
    states, forces = run(start, record_inputs(record), casadi.DM(0, 1))
    count = len(damper.state_names)
    states = np.hstack([np.reshape(np.asarray(start, float), (count, 1)),
                        np.asarray(states).reshape(count, len(record) - 1)])
    final = last(states[:, -1], record.displacement[-1], record.velocity[-1], record.command[-1])[1]
    return states, np.append(np.asarray(forces).ravel(), float(final))


# -- errors -------------------------------------------------------------------------
@dataclass(frozen=True)
class Errors:
    """Force errors over a set of samples: rms (N) and rms / std(measured force)."""

    rmse: float
    nrmse: float
    samples: int

    @staticmethod
    def of(predicted: np.ndarray, measured: np.ndarray) -> Errors:
        """The errors of ``predicted`` against ``measured``."""
        if len(measured) == 0:
            return Errors(math.nan, math.nan, 0)
        rmse = float(np.sqrt(np.mean((predicted - measured) ** 2)))
        spread = float(np.std(measured))
        return Errors(rmse, rmse / spread if spread > 0 else math.nan, len(measured))

    def to_json(self) -> dict:
        """``{"rmse", "nrmse"}`` (``None`` where there are no samples, e.g. no held-out part)."""
        return {key: value if math.isfinite(value) else None
                for key, value in (("rmse", self.rmse), ("nrmse", self.nrmse))}


def holdout_start(record: Record, holdout: float) -> int:
    """The index of the first held-out sample (the last ``holdout`` fraction of the record)."""
    return len(record) - int(round(holdout * len(record)))


def holdout_masks(records: list[Record], holdout: float) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """``(fitted, scored)``: per record, its samples before the held-out last ``holdout`` fraction, and the others.

    Examples
    --------
    >>> t = np.arange(10) * 1e-3
    >>> fitted, scored = holdout_masks([Record("r", t, t, t, t, t)], 0.3)
    >>> fitted[0].astype(int), scored[0].astype(int)
    (array([1, 1, 1, 1, 1, 1, 1, 0, 0, 0]), array([0, 0, 0, 0, 0, 0, 0, 1, 1, 1]))
    """
    fitted = [np.arange(len(record)) < holdout_start(record, holdout) for record in records]
    return fitted, [~mask for mask in fitted]


@dataclass(frozen=True)
class FitEvaluation:
    """A damper's force on records, and its errors on the fitted, held-out (scored) and pre-yield samples."""

    predicted: tuple[np.ndarray, ...]
    fit: Errors
    holdout: Errors
    preyield: Errors


def evaluate(damper: Damper, records: list[Record], holdout: float = 0.3, substeps: int | None = None,
             offsets: tuple[float, ...] | None = None, preyield_velocity: float = PREYIELD_VELOCITY) -> FitEvaluation:
    """Simulate ``damper`` on every record and score it (pre-yield: held-out samples below ``preyield_velocity``)."""
    substeps = substeps or substeps_for(damper, records)
    offsets = offsets or (0.0,) * len(records)
    predicted = tuple(simulate(damper, record, substeps, offset) for record, offset in zip(records, offsets))
    return score(records, predicted, holdout, preyield_velocity)


def score(records: list[Record], predicted, holdout: float = 0.3, preyield_velocity: float = PREYIELD_VELOCITY,
          masks: tuple[list[np.ndarray], list[np.ndarray]] | None = None) -> FitEvaluation:
    """The errors of ``predicted`` (one force array per record) on the fitted, held-out and pre-yield samples.

    ``masks`` = ``(fitted, scored)``, one boolean array per record each (a split's parts, which need not
    cover the record), instead of the last ``holdout`` fraction held out; pre-yield: the scored samples
    below ``preyield_velocity``.
    """
    fitted, scored = masks if masks is not None else holdout_masks(records, holdout)
    # (predicted parts, measured parts) of the fitted, held-out and pre-yield samples
    fit: tuple[list[np.ndarray], list[np.ndarray]] = ([], [])
    held: tuple[list[np.ndarray], list[np.ndarray]] = ([], [])
    pre: tuple[list[np.ndarray], list[np.ndarray]] = ([], [])
    for record, force, fit_mask, scored_mask in zip(records, predicted, fitted, scored):
        fit[0].append(force[fit_mask])
        fit[1].append(record.force[fit_mask])
        held[0].append(force[scored_mask])
        held[1].append(record.force[scored_mask])
        slow = scored_mask & (np.abs(record.velocity) < preyield_velocity)
        pre[0].append(force[slow])
        pre[1].append(record.force[slow])
    return FitEvaluation(predicted, *(Errors.of(np.concatenate(a), np.concatenate(b)) for a, b in (fit, held, pre)))
