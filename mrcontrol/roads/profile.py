"""A realised road: the time grid, the profile under each wheel, and its CSV file.

A :class:`RoadProfile` holds, on one time grid, the displacement and the vertical
velocity of the road under every wheel, front to rear. Its CSV form is a header row
``time,<one column per wheel>`` followed by one row per instant; only displacements
are written, so a profile read back from a file gets its velocity by differentiating
the displacements on the grid it is resampled to (:meth:`RoadProfile.resample`).

Examples
--------
>>> import pathlib, tempfile
>>> time = time_grid(duration=0.02, sample_rate=100.0)
>>> time
array([0.  , 0.01, 0.02])
>>> profile = RoadProfile(time, [[0.0, 0.001, 0.002]], [[0.1, 0.1, 0.1]], ("wheel",))
>>> path = pathlib.Path(tempfile.mkdtemp()) / "road.csv"
>>> write_csv(profile, path)
>>> print(path.read_text(), end="")
time,wheel
0.0,0.0
0.01,0.001
0.02,0.002
>>> read_csv(path).displacement
array([[0.   , 0.001, 0.002]])
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol, Sequence

import numpy as np

from ..errors import UserError
from ..fileio import atomic_write, finite_number, numeric_table, read_csv_rows

#: Stream numbers mixed into every seed, so that the road and the measurement noise
#: drawn from the same integer seed are independent.
ROAD_STREAM = 0
NOISE_STREAM = 1


def generator(seed: int, stream: int) -> np.random.Generator:
    """The random generator of ``seed`` for one purpose (``ROAD_STREAM``, ``NOISE_STREAM``).

    Parameters
    ----------
    seed : int
        A whole number >= 0; the same seed always gives the same numbers.
    stream : int
        Which independent stream of that seed.

    Returns
    -------
    numpy.random.Generator
        ``numpy.random.default_rng((seed, stream))``.
    """
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise UserError(f"seed: expected a whole number >= 0, got {seed!r}")
    return np.random.default_rng((int(seed), stream))


def time_grid(duration: float, sample_rate: float) -> np.ndarray:
    """The uniform grid ``0, 1/sample_rate, ...`` that ends at ``duration`` (rounded to a sample).

    Parameters
    ----------
    duration : float
        Length of the run in s (> 0).
    sample_rate : float
        Samples per second in Hz (> 0).

    Returns
    -------
    numpy.ndarray
        ``round(duration * sample_rate) + 1`` instants in s.

    Examples
    --------
    >>> time_grid(1.0, 4.0)
    array([0.  , 0.25, 0.5 , 0.75, 1.  ])
    """
    if not (duration > 0 and math.isfinite(duration)):
        raise UserError(f"duration: expected a positive number in s, got {duration!r}")
    if not (sample_rate > 0 and math.isfinite(sample_rate)):
        raise UserError(f"sample rate: expected a positive number in Hz, got {sample_rate!r}")
    count = max(int(round(duration * sample_rate)), 1) + 1
    return np.arange(count) / sample_rate


def wheel_delays(wheels: int, wheelbase: float, speed: float) -> tuple[float, ...]:
    """Time lags of each wheel behind the first, for axles evenly spread over ``wheelbase``.

    Wheel ``i`` of ``wheels`` (front first) is ``i * wheelbase / (wheels - 1)`` behind the
    front axle, so it passes a point of the road that much distance later: its lag is
    that distance divided by ``speed``. Two wheels give ``(0, wheelbase / speed)``.

    Parameters
    ----------
    wheels : int
        Number of wheels (axles) in a row, >= 1.
    wheelbase : float
        Front to rear axle in m (ignored for one wheel).
    speed : float
        Forward speed in m/s (> 0).

    Returns
    -------
    tuple of float
        Lags in s, the first 0.

    Examples
    --------
    >>> wheel_delays(2, 2.52, 20.0)
    (0.0, 0.126)
    """
    if isinstance(wheels, bool) or not isinstance(wheels, (int, np.integer)) or wheels < 1:
        raise UserError(f"wheels: expected a whole number >= 1, got {wheels!r}")
    if wheels == 1:
        return (0.0,)
    if not (wheelbase > 0 and math.isfinite(wheelbase)):
        raise UserError(f"wheelbase: expected a positive number in m, got {wheelbase!r}")
    if not (speed > 0 and math.isfinite(speed)):
        raise UserError(f"speed: expected a positive number in m/s, got {speed!r}")
    return tuple(i * wheelbase / (wheels - 1) / speed for i in range(wheels))


def default_wheel_names(wheels: int) -> tuple[str, ...]:
    """``("wheel",)`` for one wheel, ``("front", "rear")`` for two, ``wheel_1 .. wheel_n`` beyond.

    Examples
    --------
    >>> default_wheel_names(2), default_wheel_names(3)
    (('front', 'rear'), ('wheel_1', 'wheel_2', 'wheel_3'))
    """
    if wheels == 1:
        return ("wheel",)
    if wheels == 2:
        return ("front", "rear")
    return tuple(f"wheel_{i}" for i in range(1, wheels + 1))


def _read_only(values) -> np.ndarray:
    array = np.array(values, dtype=float)
    array.setflags(write=False)
    return array


@dataclass(frozen=True)
class RoadProfile:
    """The road under each wheel on one time grid.

    Parameters
    ----------
    time : array_like, shape (n,)
        Instants in s, strictly increasing.
    displacement : array_like, shape (n_wheels, n)
        Road height under each wheel in m, positive up, front first.
    velocity : array_like, shape (n_wheels, n)
        Its time derivative in m/s: the exact derivative of the realised continuous
        profile for the generated kinds, the derivative of the resampled displacement
        for a profile read from a file (see :meth:`resample`).
    wheel_names : tuple of str
        One name per wheel (the CSV column names).
    """

    time: np.ndarray
    displacement: np.ndarray
    velocity: np.ndarray
    wheel_names: tuple[str, ...]

    def __post_init__(self):
        time = _read_only(self.time)
        displacement = _read_only(np.atleast_2d(self.displacement))
        velocity = _read_only(np.atleast_2d(self.velocity))
        names = tuple(self.wheel_names)
        if time.ndim != 1 or time.size < 1:
            raise ValueError(f"time must be a non-empty 1-D array, got shape {time.shape}")
        if time.size > 1 and not np.all(np.diff(time) > 0):
            raise ValueError("time must be strictly increasing")
        expected = (len(names), time.size)
        for label, array in (("displacement", displacement), ("velocity", velocity)):
            if array.shape != expected:
                raise ValueError(f"{label} must have shape {expected} (wheels, samples), got {array.shape}")
        if len(set(names)) != len(names) or "time" in names or not all(names):
            raise ValueError(f"wheel names must be distinct, non-empty and not 'time', got {names}")
        object.__setattr__(self, "time", time)
        object.__setattr__(self, "displacement", displacement)
        object.__setattr__(self, "velocity", velocity)
        object.__setattr__(self, "wheel_names", names)

    @property
    def wheels(self) -> int:
        """Number of wheels."""
        return len(self.wheel_names)

    def wheel(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """Displacement and velocity under wheel ``name``."""
        index = self.wheel_names.index(name)
        return self.displacement[index], self.velocity[index]

    def resample(self, time: Sequence[float], source: str = "the profile") -> RoadProfile:
        """The profile interpolated linearly onto ``time``; velocity by central differences there.

        The velocity of the result is ``numpy.gradient`` of the resampled displacement
        (second-order central differences inside, one-sided at the ends): the slope of
        the piecewise-linear road the simulation interpolates, up to the averaging of
        the two slopes meeting at a grid point.

        Parameters
        ----------
        time : array_like
            The new grid in s; it must lie within this profile's time span.
        source : str
            What to call this profile in an error (the file it came from).
        """
        time = np.asarray(time, dtype=float)
        span = (self.time[0], self.time[-1])
        tolerance = 1e-9 * max(1.0, abs(span[1]))
        if time[0] < span[0] - tolerance or time[-1] > span[1] + tolerance:
            raise UserError(
                f"{source}: covers {span[0]:g} .. {span[1]:g} s, the simulation needs "
                f"{time[0]:g} .. {time[-1]:g} s"
            )
        displacement = np.array([np.interp(time, self.time, row) for row in self.displacement])
        if time.size > 1:
            velocity = np.gradient(displacement, time, axis=1)
        else:
            velocity = np.zeros_like(displacement)
        return RoadProfile(time, displacement, velocity, self.wheel_names)


class Road(Protocol):
    """What every road kind offers: a realisation on a time grid."""

    def realise(self, time, *, speed: float, wheel_delays=(0.0,), seed: int = 0,
                wheel_names=None) -> RoadProfile:  # pragma: no cover - protocol
        ...


def write_csv(profile: RoadProfile, path: str | os.PathLike) -> None:
    """Write the displacements of ``profile`` as CSV, whole or not at all.

    Header ``time,<wheel names>``, then one row per instant; numbers in the shortest
    form that reads back to the same float.

    Parameters
    ----------
    profile : RoadProfile
        The road.
    path : path-like
        The file; its folder must exist.
    """
    path = Path(path)
    if not path.parent.is_dir():
        raise UserError(f"{path}: folder {path.parent} does not exist")
    columns = np.vstack([profile.time[np.newaxis, :], profile.displacement]).T.tolist()
    with atomic_write(path) as stream:
        stream.write(",".join(("time",) + profile.wheel_names) + "\n")
        stream.writelines(",".join(map(repr, row)) + "\n" for row in columns)


def read_csv(path: str | os.PathLike, wheels: int | None = None) -> RoadProfile:
    """Read a road CSV file: header ``time,<one column per wheel, front to rear>``.

    Parameters
    ----------
    path : path-like
        The file.
    wheels : int, optional
        How many wheels are needed: the first ``wheels`` columns after ``time`` are
        taken (an error if there are fewer). All columns by default.

    Returns
    -------
    RoadProfile
        On the file's own time grid; velocity by ``numpy.gradient`` of the displacements.

    Raises
    ------
    mrcontrol.errors.UserError
        Missing or unreadable file, first column not ``time``, fewer wheel columns than
        ``wheels``, a row of the wrong length, a value that is not a finite number, time
        not strictly increasing, fewer than two rows; the message names the file, the
        line and the column.
    """
    path = Path(path)
    fast = numeric_table(path)
    if fast is not None:
        header, table = fast
        names = header[1:]
        needed = len(names) if wheels is None else wheels
        if (header[0] == "time" and 1 <= needed <= len(names) and len(set(header)) == len(header) and all(header)
                and len(table) >= 2 and np.all(np.diff(table[:, 0]) > 0)):
            time, displacement = table[:, 0], table[:, 1:needed + 1].T
            return RoadProfile(time, displacement, np.gradient(displacement, time, axis=1), tuple(names[:needed]))
    # the row-by-row reading, which names the line and column of what is wrong
    rows = read_csv_rows(path)
    if not rows:
        raise UserError(f"{path}: empty, expected a header row 'time,<one column per wheel>'")
    header = [name.strip() for name in rows[0][1]]
    if header[0] != "time":
        raise UserError(f"{path}: line 1: first column is {header[0]!r}, expected 'time'")
    names = header[1:]
    needed = len(names) if wheels is None else wheels
    if needed < 1 or len(names) < needed:
        raise UserError(
            f"{path}: line 1: {len(names)} wheel column(s) ({', '.join(names) or 'none'}), "
            f"expected at least {max(needed, 1)} after 'time'"
        )
    if len(set(header)) != len(header) or not all(header):
        raise UserError(f"{path}: line 1: column names must be distinct and non-empty, got {header}")
    data = []
    for line, row in rows[1:]:
        if len(row) != len(header):
            raise UserError(f"{path}: line {line}: {len(row)} values, expected {len(header)} ({','.join(header)})")
        values = []
        for column, cell in zip(header, row):
            value = finite_number(cell)
            if value is None:
                unit = "s" if column == "time" else "m"
                raise UserError(f"{path}: line {line}, column '{column}': expected a number in {unit}, got {cell!r}")
            values.append(value)
        if data and values[0] <= data[-1][0]:
            raise UserError(
                f"{path}: line {line}, column 'time': {values[0]!r} s does not follow {data[-1][0]!r} s, "
                "expected strictly increasing time"
            )
        data.append(values)
    if len(data) < 2:
        raise UserError(f"{path}: {len(data)} data row(s), expected at least 2")
    table = np.array(data)
    time, displacement = table[:, 0], table[:, 1:needed + 1].T
    return RoadProfile(time, displacement, np.gradient(displacement, time, axis=1), tuple(names[:needed]))


@dataclass(frozen=True)
class CsvRoad:
    """A road read from a CSV file and resampled linearly onto the simulation grid.

    The file gives every wheel's profile explicitly, so ``speed``, ``wheel_delays`` and
    ``seed`` of :meth:`realise` are not used; the number of wheels is
    ``len(wheel_delays)``, taken from the file's first columns.

    Parameters
    ----------
    path : str or pathlib.Path
        The file (see :func:`read_csv` for its form).
    """

    path: Path

    def __post_init__(self):
        object.__setattr__(self, "path", Path(self.path))

    def realise(self, time, *, speed: float = 0.0, wheel_delays=(0.0,), seed: int = 0,
                wheel_names=None) -> RoadProfile:
        """The file's first ``len(wheel_delays)`` columns on ``time`` (see :meth:`RoadProfile.resample`)."""
        profile = read_csv(self.path, len(wheel_delays)).resample(time, str(self.path))
        if wheel_names is None:
            return profile
        return RoadProfile(profile.time, profile.displacement, profile.velocity, tuple(wheel_names))
