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
from typing import Protocol
from collections.abc import Sequence

import numpy as np

from ..errors import UserError
from ..fileio import atomic_write, read_numeric_csv
from ..limits import check_bytes

__all__ = ["BYTES_PER_SAMPLE", "NOISE_STREAM", "POSITIONAL", "ROAD_STREAM", "SINGLE_WHEEL", "CsvRoad", "Road",
           "RoadProfile", "default_wheel_names", "generator", "match_columns", "read_csv", "time_grid", "wheel_delays",
           "write_csv"]

#: Stream numbers mixed into every seed, so that the road and the measurement noise
#: drawn from the same integer seed are independent.
ROAD_STREAM = 0
NOISE_STREAM = 1
#: bytes a realised road holds per wheel and sample, an estimate: its displacement and
#: velocity, their spectra (complex) and the CSV row written from them
BYTES_PER_SAMPLE = 64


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
    samples = duration * sample_rate
    check_bytes(f"duration {duration:g} s at {sample_rate:g} Hz ({samples:.3g} samples)", samples * BYTES_PER_SAMPLE)
    count = max(int(round(samples)), 1) + 1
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
    """``("wheel",)`` for one wheel, ``("front", "rear")`` for two, ``wheel_1`` to ``wheel_n`` beyond.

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
            raise UserError(f"expected a non-empty 1-D array of instants in s, got shape {time.shape}",
                            parameter="time")
        if time.size > 1 and not np.all(np.diff(time) > 0):
            index = int(np.argmax(np.diff(time) <= 0)) + 1
            raise UserError(f"expected strictly increasing instants in s, got {time[index]!r} s after "
                            f"{time[index - 1]!r} s (at index {index})", parameter="time")
        expected = (len(names), time.size)
        for label, array in (("displacement", displacement), ("velocity", velocity)):
            if array.shape != expected:
                raise UserError(f"expected shape {expected} (wheels, samples), got {array.shape}", parameter=label)
        if len(set(names)) != len(names) or "time" in names or not all(names):
            raise UserError(f"expected distinct, non-empty names other than 'time', got {names}",
                            parameter="wheel_names")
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
        grid = np.asarray(time, dtype=float)
        span = (self.time[0], self.time[-1])
        tolerance = 1e-9 * max(1.0, abs(span[1]))
        if grid[0] < span[0] - tolerance or grid[-1] > span[1] + tolerance:
            raise UserError(
                f"{source}: covers {span[0]:g} .. {span[1]:g} s, the simulation needs "
                f"{grid[0]:g} .. {grid[-1]:g} s"
            )
        displacement = np.array([np.interp(grid, self.time, row) for row in self.displacement])
        if grid.size > 1:
            velocity = np.gradient(displacement, grid, axis=1)
        else:
            velocity = np.zeros_like(displacement)
        return RoadProfile(grid, displacement, velocity, self.wheel_names)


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


#: the CSV header's units, for messages
_UNITS = {"time": "s"}
#: a single wheel's column may also be called this, whatever the corner's name
SINGLE_WHEEL = "road"
#: columns ``wheel_1, wheel_2, ...`` are read by position: the model file's corners in file order
POSITIONAL = "wheel_"


def read_csv(path: str | os.PathLike, wheels: int | None = None) -> RoadProfile:
    """Read a road CSV file: header ``time,<one column per wheel>``.

    Parameters
    ----------
    path : path-like
        The file.
    wheels : int, optional
        How many wheels are needed: the first ``wheels`` columns after ``time`` are
        taken (an error if there are fewer). All columns by default. A simulation matches
        the columns by name instead (:func:`match_columns`).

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
    expected = "time,<one column per wheel>"
    header, table, lines = read_numeric_csv(path, expected, {**_UNITS, "*": "m"})
    if header[0] != "time":
        raise UserError(f"{path}: line 1: first column is {header[0]!r}, expected 'time'")
    names = header[1:]
    needed = len(names) if wheels is None else wheels
    if needed < 1 or len(names) < needed:
        raise UserError(
            f"{path}: line 1: {len(names)} wheel column(s) ({', '.join(names) or 'none'}), "
            f"expected at least {max(needed, 1)} after 'time'"
        )
    steps = np.diff(table[:, 0])
    if np.any(steps <= 0):
        row = int(np.argmax(steps <= 0)) + 1
        raise UserError(
            f"{path}: line {lines[row]}, column 'time': {float(table[row, 0])!r} s does not follow "
            f"{float(table[row - 1, 0])!r} s, "
            "expected strictly increasing time"
        )
    if len(table) < 2:
        raise UserError(f"{path}: {len(table)} data row(s), expected at least 2")
    time, displacement = table[:, 0], table[:, 1:needed + 1].T
    return RoadProfile(time, displacement, np.gradient(displacement, time, axis=1), tuple(names[:needed]))


def match_columns(columns: Sequence[str], wheels: Sequence[str], source: str = "the road file") -> list[int]:
    """Which column of a road file each wheel reads, matched by name.

    A wheel reads the column of its own name (``front``, ``rear_left``, ``wheel``); a
    corner ``front_left`` with no column of its name reads its axle's column ``front``;
    a single wheel may read a column ``road``. Columns ``wheel_1, wheel_2, ...`` (as
    ``mrcontrol road --wheels N`` writes for three or more) are read by position, the
    model file's corners in file order. A wheel without a column, or a column no wheel
    reads, is an error naming it.

    Examples
    --------
    >>> match_columns(("rear", "front"), ("front", "rear"))
    [1, 0]
    >>> match_columns(("road",), ("wheel",)), match_columns(("front", "rear"), ("front_left", "rear_left"))
    ([0], [0, 1])
    >>> match_columns(("front", "rear", "trailer"), ("front", "rear"), "road.csv")
    Traceback (most recent call last):
    ...
    mrcontrol.errors.UserError: road.csv: line 1: column 'trailer' is no wheel of the vehicle (its wheels: front, rear)
    """
    columns, wheels = tuple(columns), tuple(wheels)
    positional = tuple(f"{POSITIONAL}{i}" for i in range(1, len(columns) + 1))
    if columns == positional and not set(columns) & set(wheels):
        if len(columns) != len(wheels):
            raise UserError(f"{source}: line 1: {len(columns)} positional columns ({', '.join(columns)}) for "
                            f"{len(wheels)} wheels ({', '.join(wheels)})")
        return list(range(len(wheels)))
    if len(wheels) == 1 and columns == (SINGLE_WHEEL,):
        return [0]
    chosen = []
    for wheel in wheels:
        axle = wheel.split("_")[0]
        if wheel in columns:
            chosen.append(columns.index(wheel))
        elif axle in columns:
            chosen.append(columns.index(axle))
        else:
            single = f" or '{SINGLE_WHEEL}'" if len(wheels) == 1 else ""
            raise UserError(f"{source}: line 1: no column for wheel '{wheel}'{single} (columns: {', '.join(columns)}; "
                            f"expected one per wheel, by name: {', '.join(wheels)}, or {POSITIONAL}1.. by position)")
    extra = [name for i, name in enumerate(columns) if i not in chosen]
    if extra:
        raise UserError(f"{source}: line 1: column '{extra[0]}' is no wheel of the vehicle "
                        f"(its wheels: {', '.join(wheels)})")
    return chosen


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
        """The file's columns of ``wheel_names`` (:func:`match_columns`) on ``time``; without
        names, its first ``len(wheel_delays)`` columns (see :meth:`RoadProfile.resample`)."""
        if wheel_names is None:
            return read_csv(self.path, len(wheel_delays)).resample(time, str(self.path))
        whole = read_csv(self.path)
        chosen = match_columns(whole.wheel_names, tuple(wheel_names), str(self.path))
        profile = whole.resample(time, str(self.path))
        return RoadProfile(profile.time, profile.displacement[chosen], profile.velocity[chosen], tuple(wheel_names))
