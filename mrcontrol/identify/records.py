"""The measured records of an identification: the columns ``--columns`` maps, read into SI units."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import params
from ..errors import UserError
from ..fileio import read_csv_rows

__all__ = ["MIN_FITTED_SAMPLES", "MIN_ROWS", "QUANTITIES", "REQUIRED", "Column", "Record", "decimation_factor",
           "parse_columns", "read_record"]

#: Fewest rows a record must have: CHOICE, a bare minimum for a model of up to 12
#: parameters with a held-out part.
MIN_ROWS = 100
#: Fewest fitted samples of a record after decimation.
MIN_FITTED_SAMPLES = 50

#: The quantities ``--columns`` maps, their SI units (``command``: the model's unit).
QUANTITIES = {"time": "s", "displacement": "m", "velocity": "m/s", "command": None, "force": "N"}
REQUIRED = ("time", "displacement", "command", "force")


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


def decimation_factor(record: Record, rate: float) -> int:
    """The decimation that brings ``record`` to about ``rate`` (Hz), never above it: every k-th sample, k >= 1.

    >>> decimation_factor(Record("r", np.arange(10) / 3004.8, *[np.zeros(10)] * 4), 1000.0)
    3
    """
    return max(1, int(math.floor(1.0 / (record.sample_time * rate) + 1e-9)))


def read_record(path: str | Path, columns: dict[str, Column], command_unit: str,
                varying_command: bool = True) -> Record:
    """Read a CSV record (a header row of column names, then numbers) into SI units.

    Columns that ``columns`` does not name are ignored (they may be blank or text), as is
    an empty last header cell (a trailing comma). The named columns must be finite
    numbers on every row; the time must increase in even steps (within half a step:
    times printed rounded are fine); the record must have at least
    :data:`MIN_ROWS` rows and (where ``varying_command``: a fit's records) a command that varies.

    Raises
    ------
    mrcontrol.errors.UserError
        One line naming the file and the column: a missing column, a non-finite value,
        too few rows, a constant command, times that do not increase evenly, a unit that
        does not convert to the quantity's SI unit (the command: to ``command_unit``).
    """
    from .. import library

    path = library.resolved(path, library.records)   # a built-in record's name, or a path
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
    if varying_command and np.ptp(command) <= 1e-9 * max(1.0, float(np.max(np.abs(command)))):
        raise UserError(f"{path}: column '{columns['command'].name}' (command) is constant ({command[0]:g} "
                        f"{command_unit}): the command dependence cannot be identified")
    velocity = values.get("velocity")
    if velocity is None:
        velocity = np.gradient(values["displacement"], time)
    return Record(str(path), time, values["displacement"], velocity, command, values["force"])
