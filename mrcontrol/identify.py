"""Identify a damper model's parameters from measured records of stroke, command and force.

The fit minimises the *simulation* error: the model, driven by the measured displacement,
velocity and command from its initial state, must reproduce the measured force over the
whole record (output-error identification). The records are read from CSV files whose
columns and units ``--columns`` names (:func:`parse_columns`, :func:`read_record`),
decimated to about :data:`FIT_RATE` (:meth:`Record.decimated`), and split: the last
``holdout`` fraction of each record is never fitted, only simulated (the model runs on
from the fitted part) and scored.

The problem is solved by IPOPT through CasADi (single shooting): the model's equations
(:meth:`mrcontrol.dampers.Damper.equations`, written once) are integrated by RK4 with
``substeps`` steps per sample, inputs interpolated between samples (cubic Hermite for the
displacement with the velocity as its slope, the command held), one CasADi
``mapaccum`` over the record. The forward sensitivities of the states to the parameters
are carried through the same steps, so that each IPOPT iteration gets the residuals and
their Jacobian in one pass; IPOPT's Hessian is the Gauss-Newton one, ``J^T J``. The
parameters are scaled by their starting values and bounded by physics (:data:`BOUNDS`);
the standard errors come from the same Jacobian at the optimum.

Which parameters are fitted (:data:`FITTED`): the Bouc-Wen ``A`` and ``n`` are held at the
start's values, because ``(alpha, A, gamma, beta)`` and ``(s alpha, A / s, s^(n-1) gamma,
s^(n-1) beta)`` give the same force for any ``s > 0`` (the hysteretic variable's scale is
not identifiable); ``x0`` is held at 0 where the model also has ``f0`` (only
``f0 - k1 x0`` is seen), and ``force_scale`` at 1 (it scales with every force
coefficient).

Examples
--------
>>> parse_columns("time=t,displacement=D:cm,command=Y,force=F", velocity="V:cm/s")["velocity"]
Column(quantity='velocity', name='V', unit='cm/s', factor=0.01)
"""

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

from . import params
from .dampers import BinghamDamper, CommandLag, Damper, load_damper
from .errors import UserError
from .fileio import atomic_write, read_csv_rows

#: Sample rate the records are decimated to before the fit (Hz): CHOICE, ten times the
#: 100 Hz anti-aliasing filter of Dyke's record; a record sampled slower is used as it is.
FIT_RATE = 1000.0
#: Fewest rows a record must have: CHOICE, a bare minimum for a model of up to 12
#: parameters with a held-out part.
MIN_ROWS = 100
#: Fewest fitted samples of a record after decimation.
MIN_FITTED_SAMPLES = 50
#: Upper bound of ``rate * step`` for the RK4 sub-step, ``rate`` the model's fastest
#: internal dynamics at the start (Damper.fastest_rate over the record's range, a
#: worst case over its grid): within RK4's stability limit on the real axis (2.78).
#: Each fit checks it: :attr:`Identification.substep_check` is the change of the force
#: with twice the sub-steps.
STEP_RATE = 2.5
#: Upper bound of sub-steps per sample.
MAX_SUBSTEPS = 64
#: Largest :attr:`Identification.substep_check` accepted: above it (the fit moved to
#: stiffer dynamics than its start's) the fit is repeated from its result with twice
#: the sub-steps, up to MAX_SUBSTEPS.
SUBSTEP_TOLERANCE = 1e-3
#: Stroke velocity below which a sample counts as pre-yield (m/s): CHOICE, 2 cm/s, within
#: the steep (pre-yield, hysteretic) branch of the force-velocity loops of Dyke's record
#: (docs/figures/identify_dyke_loops.png; the Bingham fit's smoothing velocity is 4.4 cm/s).
PREYIELD_VELOCITY = 0.02

#: The quantities ``--columns`` maps, their SI units (``command``: the model's unit).
QUANTITIES = {"time": "s", "displacement": "m", "velocity": "m/s", "command": None, "force": "N"}
REQUIRED = ("time", "displacement", "command", "force")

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
DAMPER_FOLDER = Path(__file__).resolve().parents[1] / "models" / "dampers"


# -- the records ------------------------------------------------------------------------
@dataclass(frozen=True)
class Column:
    """Where one quantity is in a CSV file, and the factor to its SI unit."""

    quantity: str
    name: str
    unit: str
    factor: float


def _column(quantity: str, text: str, si_unit: str | None) -> Column:
    name, _, unit = text.partition(":")
    name, unit = name.strip(), unit.strip()
    if not name:
        raise UserError(f"quantity '{quantity}' names no column (expected {quantity}=COLUMN[:UNIT])",
                        parameter="columns")
    if si_unit is None:        # the command: converted once the model's unit is known
        return Column(quantity, name, unit, math.nan)
    unit = unit or si_unit
    factor = params.unit_factor(unit, si_unit)   # None: read_record names the file and the column
    return Column(quantity, name, unit, math.nan if factor is None else factor)


def parse_columns(text: str, velocity: str | None = None) -> dict[str, Column]:
    """Parse ``time=t,displacement=D:cm,command=Y,force=F`` (and ``--velocity V:cm/s``).

    Each entry is ``QUANTITY=COLUMN[:UNIT]``; a column without a unit is in SI (the
    command: in the model's unit). ``time``, ``displacement``, ``command`` and ``force``
    are required; ``velocity`` is optional (default: the derivative of the displacement).

    Raises
    ------
    mrcontrol.errors.UserError
        An unknown, repeated or missing quantity (a unit that does not convert is
        :func:`read_record`'s error, which names the file too).
    """
    columns: dict[str, Column] = {}
    entries = [entry for entry in text.split(",") if entry.strip()]
    if velocity is not None:
        entries.append(f"velocity={velocity}")
    for entry in entries:
        quantity, equals, spec = entry.partition("=")
        quantity = quantity.strip()
        if not equals:
            raise UserError(f"'{entry}' is not QUANTITY=COLUMN[:UNIT]", parameter="columns")
        if quantity not in QUANTITIES:
            raise UserError(f"unknown quantity '{quantity}' (expected {', '.join(QUANTITIES)})", parameter="columns")
        if quantity in columns:
            raise UserError(f"quantity '{quantity}' given twice", parameter="columns")
        columns[quantity] = _column(quantity, spec, QUANTITIES[quantity])
    missing = [quantity for quantity in REQUIRED if quantity not in columns]
    if missing:
        raise UserError(f"no column for {', '.join(missing)} (expected time=COLUMN,displacement=COLUMN[:UNIT],"
                        "command=COLUMN[:UNIT],force=COLUMN[:UNIT])", parameter="columns")
    return columns


@dataclass(frozen=True)
class Record:
    """One measured record in SI units: time (s), displacement (m), velocity (m/s), command, force (N).

    Examples
    --------
    >>> t = np.arange(6) * 1e-3
    >>> record = Record("rig.csv", t, 0.01 * t, np.full(6, 0.01), np.ones(6), 100 * t)
    >>> record.decimated(2).time
    array([0.   , 0.002, 0.004])
    """

    file: str
    time: np.ndarray
    displacement: np.ndarray
    velocity: np.ndarray
    command: np.ndarray
    force: np.ndarray

    def __len__(self) -> int:
        return len(self.time)

    @property
    def sample_time(self) -> float:
        """The mean time step (s): robust to times printed rounded (Dyke's record: to 0.1 ms)."""
        return float((self.time[-1] - self.time[0]) / (len(self.time) - 1))

    def decimated(self, factor: int) -> Record:
        """Every ``factor``-th sample (the record must already be band-limited below the new Nyquist rate)."""
        return Record(self.file, *(values[::factor] for values in
                                   (self.time, self.displacement, self.velocity, self.command, self.force)))


def read_record(path: str | Path, columns: dict[str, Column], command_unit: str) -> Record:
    """Read a CSV record (a header row of column names, then numbers) into SI units.

    Columns that ``columns`` does not name are ignored (they may be blank or text), as is
    an empty last header cell (a trailing comma). The named columns must be finite
    numbers on every row; the time must increase in even steps (within half a step:
    times printed rounded are fine); the record must have at least
    :data:`MIN_ROWS` rows and a command that varies.

    Raises
    ------
    mrcontrol.errors.UserError
        One line naming the file and the column: a missing column, a non-finite value,
        too few rows, a constant command, times that do not increase evenly, a unit that
        does not convert to the quantity's SI unit (the command: to ``command_unit``).
    """
    rows = read_csv_rows(path)
    if not rows:
        raise UserError(f"{path}: empty, expected a header row of column names")
    header = [cell.strip().strip('"') for cell in rows[0][1]]
    values = {}
    for quantity, column in columns.items():
        if column.name not in header:
            raise UserError(f"{path}: no column '{column.name}' for {quantity} "
                            f"(columns: {', '.join(name for name in header if name)})")
        si_unit = QUANTITIES[quantity] or command_unit
        unit = column.unit or si_unit
        factor = params.unit_factor(unit, si_unit)
        if factor is None:
            raise UserError(f"{path}: {quantity} column '{column.name}': unit '{unit}' does not convert to "
                            f"{si_unit} (expected one of {', '.join(params.convertible_units(si_unit))})")
        index = header.index(column.name)
        data = np.empty(len(rows) - 1)
        for row_index, (line, row) in enumerate(rows[1:]):
            text = row[index] if index < len(row) else ""
            try:
                value = float(text)
            except ValueError:
                value = math.nan
            if not math.isfinite(value):
                raise UserError(f"{path}: line {line}, column '{column.name}' ({quantity}): expected a finite "
                                f"number, got {text!r}")
            data[row_index] = value
        values[quantity] = data * factor
    if len(rows) - 1 < MIN_ROWS:
        raise UserError(f"{path}: {len(rows) - 1} rows of data, expected at least {MIN_ROWS} "
                        f"(column '{columns['time'].name}')")
    time = values["time"]
    if np.any(np.diff(time) <= 0):
        line = rows[1 + int(np.argmax(np.diff(time) <= 0)) + 1][0]
        raise UserError(f"{path}: line {line}, column '{columns['time'].name}' (time): expected increasing times")
    steps = np.diff(time)
    mean = (time[-1] - time[0]) / (len(time) - 1)
    if np.max(np.abs(steps - mean)) > 0.5 * mean:
        line = rows[1 + int(np.argmax(np.abs(steps - mean))) + 1][0]
        raise UserError(f"{path}: line {line}, column '{columns['time'].name}' (time): expected evenly spaced "
                        f"samples (mean step {mean:.6g} s), "
                        f"got a step of {steps[np.argmax(np.abs(steps - mean))]:.6g} s")
    command = values["command"]
    if np.ptp(command) <= 1e-9 * max(1.0, float(np.max(np.abs(command)))):
        raise UserError(f"{path}: column '{columns['command'].name}' (command) is constant ({command[0]:g} "
                        f"{command_unit}): the command dependence cannot be identified")
    velocity = values.get("velocity")
    if velocity is None:
        velocity = np.gradient(values["displacement"], time)
    return Record(str(path), time, values["displacement"], velocity, command, values["force"])


# -- the model with symbolic parameters ------------------------------------------------
def _with_parameters(damper: Damper, values: dict) -> Damper:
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


def _step_function(damper: Damper, sample_time: float, substeps: int, parameters=None,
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


def _inputs(record: Record) -> np.ndarray:
    """The 5 x (n - 1) matrix of sample-to-sample inputs of :func:`_step_function`."""
    return np.vstack([record.displacement[:-1], record.displacement[1:], record.velocity[:-1],
                      record.velocity[1:], record.command[:-1]])


def _initial_state(damper: Damper, record: Record, offset=0.0):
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
    substeps = substeps or substeps_for(damper, [record])
    sample = _step_function(damper, record.sample_time, substeps)
    run = sample.mapaccum("record", len(record) - 1, [0], [0])
    last = damper.function()
    states, forces = run(_initial_state(damper, record, offset), _inputs(record), casadi.DM(0, 1))
    states = np.asarray(states)
    final_state = states[:, -1] if states.size else np.zeros(0)
    final = last(final_state, record.displacement[-1], record.velocity[-1], record.command[-1])[1]
    return np.append(np.asarray(forces).ravel(), float(final))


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


@dataclass(frozen=True)
class Evaluation:
    """A damper's force on records, and its errors on the fitted, held-out and pre-yield samples."""

    predicted: tuple[np.ndarray, ...]
    fit: Errors
    holdout: Errors
    preyield: Errors


def evaluate(damper: Damper, records: list[Record], holdout: float = 0.3, substeps: int | None = None,
             offsets: tuple[float, ...] | None = None, preyield_velocity: float = PREYIELD_VELOCITY) -> Evaluation:
    """Simulate ``damper`` on every record and score it (pre-yield: held-out samples below ``preyield_velocity``)."""
    substeps = substeps or substeps_for(damper, records)
    offsets = offsets or (0.0,) * len(records)
    predicted = tuple(simulate(damper, record, substeps, offset) for record, offset in zip(records, offsets))
    return score(records, predicted, holdout, preyield_velocity)


def score(records: list[Record], predicted, holdout: float = 0.3,
          preyield_velocity: float = PREYIELD_VELOCITY) -> Evaluation:
    """The errors of ``predicted`` (one force array per record) on the fitted, held-out and pre-yield samples."""
    # (predicted parts, measured parts) of the fitted, held-out and pre-yield samples
    fit: tuple[list[np.ndarray], list[np.ndarray]] = ([], [])
    held: tuple[list[np.ndarray], list[np.ndarray]] = ([], [])
    pre: tuple[list[np.ndarray], list[np.ndarray]] = ([], [])
    for record, force in zip(records, predicted):
        split = holdout_start(record, holdout)
        fit[0].append(force[:split])
        fit[1].append(record.force[:split])
        held[0].append(force[split:])
        held[1].append(record.force[split:])
        slow = np.abs(record.velocity[split:]) < preyield_velocity
        pre[0].append(force[split:][slow])
        pre[1].append(record.force[split:][slow])
    return Evaluation(predicted, *(Errors.of(np.concatenate(a), np.concatenate(b)) for a, b in (fit, held, pre)))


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


# -- the figure ---------------------------------------------------------------------------
def command_levels(command: np.ndarray, spacing: float) -> np.ndarray:
    """Each command rounded to the nearest multiple of ``spacing``: the levels the loops are coloured by.

    >>> command_levels(np.array([0.01, 2.24, 2.27, -0.3]), 0.5)
    array([ 0. ,  2. ,  2.5, -0.5])
    """
    return np.round(command / spacing) * spacing


def draw_loops(path, records, predictions: dict, damper: Damper, holdout: float, title: str = "",
               seconds: float = 2.0) -> None:
    """Measured and modelled force against displacement and velocity, one colour per command level.

    The first ``seconds`` of the held-out part of the first record (the whole part if
    ``holdout`` is 0); one row for the measurement, one per entry of ``predictions``
    (label -> per-record force arrays). Written whole or not at all.
    """
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    record = records[0]
    begin = holdout_start(record, holdout) if holdout > 0 else 0
    stop = min(len(record), begin + max(2, int(round(seconds / record.sample_time))))
    window = slice(begin, stop)
    low, high = damper.command_range
    spacing = (high - low) / 4 if high > low else 1.0
    levels = command_levels(np.clip(record.command[window], low, high), spacing)
    rows = [("measured", record.force)] + [(label, forces[0]) for label, forces in predictions.items()]
    figure = Figure(figsize=(10, 3.0 * len(rows)), layout="constrained")
    axes = figure.subplots(len(rows), 2, sharex="col", sharey=True, squeeze=False)
    colours = matplotlib.colormaps["viridis"]
    unique = np.unique(levels)
    for row, (label, force) in zip(axes, rows):
        for index, level in enumerate(unique):
            chosen = levels == level
            colour = colours(index / max(1, len(unique) - 1) * 0.9)
            row[0].plot(record.displacement[window][chosen] * 1e3, force[window][chosen], ".", ms=1.5,
                        color=colour, label=f"{level:g} {damper.command_unit}")
            row[1].plot(record.velocity[window][chosen], force[window][chosen], ".", ms=1.5, color=colour)
        row[0].set(ylabel=f"{label}\nforce [N]")
        for item in row:
            item.grid(True, alpha=0.3)
    axes[-1][0].set(xlabel="displacement [mm]")
    axes[-1][1].set(xlabel="velocity [m/s]")
    axes[0][0].legend(title=damper.command_name, markerscale=6, fontsize="small")
    part = "held-out" if holdout > 0 else "recorded"
    figure.suptitle(f"{title}\n{part} samples {record.time[begin]:.1f}-{record.time[stop - 1]:.1f} s of "
                    f"{Path(record.file).name}")
    with atomic_write(path, "wb") as stream:
        figure.savefig(stream, format="png", dpi=110)


# -- the file ---------------------------------------------------------------------------
def damper_file_text(result: Identification, source: str, command_line: str, date: str) -> str:
    """The damper parameter file of a fit, in the format :func:`mrcontrol.dampers.load_damper` reads.

    Every parameter in SI with its unit; a fitted one with its bounds and standard error
    (in a comment on its line and in ``[meta].notes``), a held one marked so.
    """
    damper = result.damper
    values = parameter_values(damper)
    low, high = damper.command_range
    def line(key, value, comment):
        return f"{f'{key} = {value!r}':<40} # {comment}"

    lines = [f"# {result.model} damper identified by mrcontrol identify from measured records; SI units.",
             f"# Command line: {command_line}",
             f'model = "{result.model}"', "",
             line("command_min", low, f"{damper.command_unit}, the records' lowest command (at least 0)"),
             line("command_max", high, f"{damper.command_unit}, 99.5th percentile of the records' command")]
    notes = []
    for name, value in values.items():
        unit = parameter_unit(damper, name)
        if name in result.fitted:
            low_bound, high_bound = result.bounds[name]
            error = result.standard_errors[name]
            at_bound = ""
            if abs(value - low_bound) <= 1e-6 * max(abs(high_bound), 1.0):
                at_bound = " (at its lower bound)"
            elif abs(value - high_bound) <= 1e-6 * max(abs(high_bound), 1.0):
                at_bound = " (at its upper bound)"
            text = f"bounds [{low_bound:.6g}, {high_bound:.6g}]{at_bound}, standard error {error:.3g}"
            comment = f"{unit or '-'}, fitted: {text}"
            notes.append(f"FIT: {name} = {value:.8g} {unit}, {text}")
        else:
            comment = f"{unit or '-'}, held at the start's value (not fitted)"
        lines.append(line(name, value, comment))
    evaluation = result.evaluation
    notes += [
        f"FIT: errors: fit rmse {evaluation.fit.rmse:.4g} N (nrmse {evaluation.fit.nrmse:.4g}), held-out rmse "
        f"{evaluation.holdout.rmse:.4g} N (nrmse {evaluation.holdout.nrmse:.4g}) on the last {result.holdout:g} "
        f"of each record, pre-yield (|v| < {PREYIELD_VELOCITY} m/s, held out) rmse {evaluation.preyield.rmse:.4g} N.",
        f"FIT: output error (simulated force), CasADi + IPOPT with Gauss-Newton Hessian, {result.rate:.1f} Hz, "
        f"RK4 with {result.substeps} sub-steps per sample, {result.iterations} iterations, {result.starts} "
        f"start(s), {result.seconds:.1f} s.",
        "CHOICE: standard errors from sigma^2 (J^T J)^-1 with sigma^2 the residual variance; the residuals are "
        "correlated in time, so they understate the uncertainty.",
        "CHOICE: parameters marked 'held' are not identifiable apart from the fitted ones (mrcontrol.identify).",
    ]
    lines += ["", "[meta]",
              f'name = "{result.model} identified from {", ".join(Path(r.file).name for r in result.records)}"',
              f"source = {_toml_string(source)}",
              "notes = ["]
    lines += [f"  {_toml_string(note)}," for note in notes]
    lines += ["]", f"# written {date}", ""]
    return "\n".join(lines)


def _toml_string(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def write_damper_file(path: str | Path, result: Identification, source: str, command_line: str, date: str) -> None:
    """Write :func:`damper_file_text` whole or not at all."""
    with atomic_write(path) as stream:
        stream.write(damper_file_text(result, source, command_line, date))


__all__ = ["Column", "Record", "Identification", "Errors", "Evaluation", "parse_columns", "read_record",
           "identify", "evaluate", "simulate", "write_damper_file", "damper_file_text", "draw_loops"]
