"""Read and validate parameter files: the only module that reads TOML.

A parameter file is TOML in SI units. A value may also be written in another unit
as an inline table, ``c1a = { value = 8.168, unit = "N s/mm" }``; it is converted
here, explicitly, with the factors of :data:`UNITS`, and nowhere else.

Every file may carry a ``[meta]`` table with ``name``, ``source`` (the citation) and
``notes`` (a list of strings: errata, project choices and where they came from).

Modules that own a kind of file (vehicles, dampers, designs) read it through a
:class:`Section`, which checks each key as it is taken and, at :meth:`Section.done`,
rejects the keys nobody took. Every error is a :class:`ParameterError` whose
message names the file, the key and what was expected. A valid number that no road vehicle
has (a 1e30 kg body, a 1e6 m bump) is said as a warning naming the file and the key
(:mod:`mrcontrol.sanity`), and the run goes on.

Examples
--------
>>> section = Section({"mass": 705.0, "stroke": {"value": 10, "unit": "mm"}}, "car.toml")
>>> section.positive("mass", "kg")
705.0
>>> section.positive("stroke", "m")
0.01
>>> section.done()
>>> Section({"mass": -1.0}, "car.toml").positive("mass", "kg")
Traceback (most recent call last):
...
mrcontrol.params.ParameterError: car.toml: key 'mass': expected a positive number in kg, got -1.0
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from . import sanity
from .errors import UserError

__all__ = ["UNITS", "Meta", "ParameterError", "Section", "convertible_units", "load", "read_toml", "set_key",
           "unit_factor"]

#: The units a parameter file may use instead of SI: unit -> (the SI unit it converts to, factor).
#: A value converts only where the key expects that SI unit.
UNITS: dict[str, tuple[str, float]] = {
    "mm": ("m", 1e-3),
    "cm": ("m", 1e-2),
    "km/h": ("m/s", 1 / 3.6),
    "cm/s": ("m/s", 1e-2),
    "mm/s": ("m/s", 1e-3),
    "kN": ("N", 1e3),
    "mA": ("A", 1e-3),
    "mV": ("V", 1e-3),
    "kN/m": ("N/m", 1e3),
    "N/mm": ("N/m", 1e3),
    "N/cm": ("N/m", 1e2),
    "N s/mm": ("N s/m", 1e3),
    "N s/cm": ("N s/m", 1e2),
    "N s/(mm A)": ("N s/(m A)", 1e3),
    "N/(mm A)": ("N/(m A)", 1e3),
    "N s/(cm V)": ("N s/(m V)", 1e2),
    "N/(cm V)": ("N/(m V)", 1e2),
    "mm^-2": ("m^-2", 1e6),
    "cm^-2": ("m^-2", 1e4),
    "kPa": ("Pa", 1e3),
    "ms": ("s", 1e-3),
    "mT": ("T", 1e-3),
    "kA/m": ("A/m", 1e3),
    "rpm": ("rad/s", 2 * math.pi / 60),
    "Hz": ("rad/s", 2 * math.pi),
    "g": ("kg", 1e-3),
}

_MISSING = object()


def unit_factor(given: str, unit: str) -> float | None:
    """The factor that converts a value in ``given`` to the SI unit ``unit``, or ``None``.

    Examples
    --------
    >>> unit_factor("cm", "m"), unit_factor("m", "m"), unit_factor("cm", "s")
    (0.01, 1.0, None)
    """
    if given == unit:
        return 1.0
    if given in UNITS and UNITS[given][0] == unit:
        return UNITS[given][1]
    return None


def convertible_units(unit: str) -> list[str]:
    """``unit`` and every unit of :data:`UNITS` that converts to it.

    >>> convertible_units("m/s")
    ['m/s', 'cm/s', 'km/h', 'mm/s']
    """
    return [unit] + sorted(other for other, (si, _) in UNITS.items() if si == unit)


class ParameterError(UserError):
    """A parameter file that cannot be read or does not validate."""


def read_toml(path: str | Path) -> dict[str, Any]:
    """Read a TOML file, turning every way it can fail into a :class:`ParameterError`.

    Parameters
    ----------
    path : str or pathlib.Path
        The file.

    Returns
    -------
    dict
        Its content.
    """
    from .fileio import read_text

    path = Path(path)
    try:
        text = read_text(path, "a TOML file")
    except ParameterError:
        raise
    except UserError as error:
        raise ParameterError(str(error)) from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise ParameterError(f"{path}: not valid TOML ({error})") from None


def load(path: str | Path) -> Section:
    """Read a parameter file and return its top level as a :class:`Section`."""
    return Section(read_toml(path), path)


def set_key(data: dict[str, Any], dotted: str, value: Any, file: str | Path, multiply: bool = False) -> None:
    """Set (or multiply by ``value``) the key at ``dotted`` in a parameter file's tables.

    A ``{value, unit}`` table given as a tuple of pairs is set as that table; multiplying
    scales a number or the ``value`` of such a table.

    Examples
    --------
    >>> data = {"body": {"mass": 500.0}}
    >>> set_key(data, "body.mass", 1.1, "car.toml", multiply=True); round(data["body"]["mass"], 6)
    550.0
    >>> set_key(data, "wheel.mass", 40.0, "car.toml")
    Traceback (most recent call last):
    ...
    mrcontrol.params.ParameterError: car.toml: no table 'wheel' for the override 'wheel.mass'
    """
    *tables, key = dotted.split(".")
    where = data
    for name in tables:
        inner = where.get(name)
        if not isinstance(inner, dict):
            raise ParameterError(f"{file}: no table '{dotted.rsplit('.', 1)[0]}' for the override '{dotted}'")
        where = inner
    if multiply:
        old = where.get(key)
        if isinstance(old, dict) and "value" in old:
            where[key] = {**old, "value": old["value"] * value}
        elif isinstance(old, (int, float)) and not isinstance(old, bool):
            where[key] = old * value
        else:
            raise ParameterError(f"{file}: key '{dotted}': expected a number to scale, got {old!r}")
    else:
        where[key] = dict(value) if isinstance(value, tuple) else value


@dataclass(frozen=True)
class Meta:
    """Where a parameter file comes from."""

    name: str = ""
    source: str = ""
    notes: tuple[str, ...] = ()


class Section:
    """One table of a parameter file, read key by key with validation.

    Parameters
    ----------
    data : dict
        The table.
    file : str or pathlib.Path
        The file it came from, for messages.
    prefix : str
        The dotted key of this table within the file ("" at top level).
    """

    def __init__(self, data: dict[str, Any], file: str | Path, prefix: str = ""):
        self.data = data
        self.file = Path(file)
        self.prefix = prefix
        self._taken: set[str] = set()
        self._known: set[str] = set()

    # -- helpers -------------------------------------------------------------
    def key(self, name: str) -> str:
        """The dotted key of ``name`` in this table."""
        return f"{self.prefix}.{name}" if self.prefix else name

    def error(self, name: str, expected: str, got: Any = _MISSING) -> ParameterError:
        """A :class:`ParameterError` for key ``name``."""
        tail = "" if got is _MISSING else f", got {got!r}"
        return ParameterError(f"{self.file}: key '{self.key(name)}': expected {expected}{tail}")

    def __contains__(self, name: str) -> bool:
        # a reader that asks whether a key is there knows it: it is allowed here (done)
        self._known.add(name)
        return name in self.data

    def keys(self) -> list[str]:
        """The keys present in this table."""
        return list(self.data)

    def _raw(self, name: str, default: Any, expected: str) -> Any:
        self._taken.add(name)
        if name not in self.data:
            if default is _MISSING:
                raise ParameterError(
                    f"{self.file}: missing key '{self.key(name)}': expected {expected}"
                )
            return default
        return self.data[name]

    # -- scalars -------------------------------------------------------------
    def number(
        self,
        name: str,
        unit: str,
        default: Any = _MISSING,
        *,
        minimum: float | None = None,
        maximum: float | None = None,
        strict: bool = False,
        expected: str | None = None,
    ) -> float:
        """A real number in SI unit ``unit``, converted from another unit if the file says so.

        ``minimum`` and ``maximum`` bound it (``strict`` excludes ``minimum`` itself).
        """
        expected = expected or "a number" + (f" in {unit}" if unit else "")
        raw = self._raw(name, default, expected)
        if raw is default and default is not _MISSING:
            return raw
        value = self._convert(name, raw, unit, expected)
        if not math.isfinite(value):
            raise self.error(name, expected, raw)
        too_low = minimum is not None and (value <= minimum if strict else value < minimum)
        too_high = maximum is not None and value > maximum
        if too_low or too_high:
            raise self.error(name, expected, raw)
        sanity.check(self.file, self.key(name), self.data, value, unit)   # valid, but no road vehicle's: said
        return value

    def _convert(self, name: str, raw: Any, unit: str, expected: str) -> float:
        if isinstance(raw, dict):
            if set(raw) != {"value", "unit"}:
                raise self.error(name, expected + " (or a table {value, unit})", raw)
            given = raw["unit"]
            factor = unit_factor(given, unit)
            if factor is None:
                if not unit:
                    raise self.error(name, "a plain number (this key has no unit)", given)
                raise self.error(name, f"a unit that converts to {unit} ({', '.join(convertible_units(unit))})", given)
            return self._convert(name, raw["value"], unit, expected) * factor
        if isinstance(raw, bool) or not isinstance(raw, (int, float)):
            raise self.error(name, expected, raw)
        return float(raw)

    def positive(self, name: str, unit: str, default: Any = _MISSING) -> float:
        """A number greater than zero (masses, inertias, stiffnesses, lengths)."""
        expected = "a positive number" + (f" in {unit}" if unit else "")
        return self.number(name, unit, default, minimum=0.0, strict=True, expected=expected)

    def nonnegative(self, name: str, unit: str, default: Any = _MISSING) -> float:
        """A number of zero or more (damping coefficients)."""
        expected = "a number >= 0" + (f" in {unit}" if unit else "")
        return self.number(name, unit, default, minimum=0.0, expected=expected)

    def integer(self, name: str, default: Any = _MISSING, *, minimum: int = 1, maximum: int | None = None) -> int:
        """A whole number of at least ``minimum`` (and at most ``maximum``).

        A count (``minimum >= 1``) without a ``maximum`` is also checked against the memory
        budget, at :data:`mrcontrol.limits.TASK_BYTES` a unit
        (:func:`mrcontrol.limits.check_count`): a typo of a few zeros is refused by name.
        """
        expected = f"a whole number >= {minimum}" if maximum is None else f"a whole number {minimum}..{maximum}"
        raw = self._raw(name, default, expected)
        if (isinstance(raw, bool) or not isinstance(raw, int) or raw < minimum
                or (maximum is not None and raw > maximum)):
            raise self.error(name, expected, raw)
        if minimum >= 1 and maximum is None and raw is not default:
            from .limits import TASK_BYTES, check_count

            try:
                check_count(f"{self.file}: key '{self.key(name)}'", raw, TASK_BYTES)
            except UserError as error:
                raise ParameterError(str(error)) from None
        return raw

    def string(self, name: str, default: Any = _MISSING, *, choices: tuple[str, ...] | None = None) -> str:
        """A string, optionally one of ``choices``."""
        expected = "a string" if choices is None else "one of " + ", ".join(map(repr, choices))
        raw = self._raw(name, default, expected)
        if not isinstance(raw, str) or (choices is not None and raw not in choices):
            raise self.error(name, expected, raw)
        return raw

    def boolean(self, name: str, default: Any = _MISSING) -> bool:
        """``true`` or ``false``."""
        raw = self._raw(name, default, "true or false")
        if not isinstance(raw, bool):
            raise self.error(name, "true or false", raw)
        return raw

    def numbers(self, name: str, unit: str, default: Any = _MISSING) -> tuple[float, ...]:
        """A list of numbers in SI unit ``unit``."""
        expected = "a list of numbers" + (f" in {unit}" if unit else "")
        raw = self._raw(name, default, expected)
        if raw is default and default is not _MISSING:
            return raw
        if not isinstance(raw, list):
            raise self.error(name, expected, raw)
        return tuple(self._convert(name, item, unit, expected) for item in raw)

    def strings(self, name: str, default: Any = _MISSING) -> tuple[str, ...]:
        """A list of strings."""
        raw = self._raw(name, default, "a list of strings")
        if raw is default and default is not _MISSING:
            return raw
        if not isinstance(raw, list) or not all(isinstance(item, str) for item in raw):
            raise self.error(name, "a list of strings", raw)
        return tuple(raw)

    # -- tables --------------------------------------------------------------
    def section(self, name: str, default: Any = _MISSING) -> Section:
        """The sub-table ``name`` as a :class:`Section` (``default`` if absent and given)."""
        raw = self._raw(name, default, "a table")
        if raw is default and default is not _MISSING:
            return raw
        if not isinstance(raw, dict):
            raise self.error(name, "a table", raw)
        return Section(raw, self.file, self.key(name))

    def sections(self, name: str, required: bool = True) -> dict[str, Section]:
        """A table of tables (``[corners.front]``, ``[corners.rear]``) in file order."""
        if not required and name not in self.data:
            self._taken.add(name)
            return {}
        outer = self.section(name)
        result = {}
        for key in outer.keys():
            result[key] = outer.section(key)
        if required and not result:
            raise self.error(name, "at least one table")
        return result

    def meta(self) -> Meta:
        """The optional ``[meta]`` table."""
        if "meta" not in self.data:
            self._taken.add("meta")
            return Meta()
        table = self.section("meta")
        meta = Meta(
            name=table.string("name", ""),
            source=table.string("source", ""),
            notes=table.strings("notes", ()),
        )
        table.done()
        return meta

    def done(self) -> None:
        """Reject any key of this table that was never taken."""
        unknown = [name for name in self.data if name not in self._taken]
        if unknown:
            allowed = ", ".join(sorted(self._taken | self._known)) or "none"
            raise ParameterError(
                f"{self.file}: unknown key '{self.key(unknown[0])}' (allowed here: {allowed})"
            )
