"""A design file's ``[uncertainty]``: distributions of model and damper parameters, sampled cars, Sobol indices.

A design file may give the spread of any parameter of its vehicle or of a damper, by the dotted
names ``mrcontrol sweep --param`` takes (``model.body.mass``, ``model.corners.*.tyre_stiffness``:
every corner at the same value; ``dampers.SITE.PARAM``, a parameter of the damper file of that
``[dampers]`` site), each value in the SI unit the key is read in::

    [uncertainty]
    samples = 32                                           # sampled cars of a design report (default 32)
    sensitivity = true                                     # the report's cars: Saltelli's design, for the
                                                           # Sobol indices (samples (d + 2) cars; default false)
    "model.body.mass" = { uniform = [280.0, 480.0] }       # kg: low, high
    "model.corners.*.tyre_stiffness" = { normal = [275358.0, 27535.8] }    # mean, standard deviation
    "dampers.wheel.alpha_b" = { lognormal = [1723.0, 150.0] }              # mean, standard deviation (> 0)
    "dampers.wheel.c0a" = { truncnormal = [1333.0, 200.0], bounds = [1000.0, 1700.0] }
    "dampers.wheel" = { from_standard_errors = true }      # an identified damper file: each fitted
                                                           # parameter, normal about its value with its
                                                           # standard error, truncated at 0

Controllers are designed on the nominal car (a vehicle programme's way: one design, many cars) and
run on each sampled car (:meth:`mrcontrol.study.Study.with_sample`); a design whose table says
``redesign = true`` is designed again on each sampled car.

:func:`unit_samples` draws points of the unit hypercube (``sobol``: scrambled Sobol' points,
``lhs``: a Latin hypercube, ``random``: independent uniforms; :mod:`scipy.stats.qmc`), and
:meth:`Uncertainty.values` maps them through each parameter's inverse distribution function, so
that the quasi-random points keep their balance in every parameter. :func:`sobol_design` and
:func:`sobol_indices` give the first-order and total Sobol indices of a function of the parameters
(Saltelli et al. 2010, "Variance based sensitivity analysis of model output", Computer Physics
Communications 181, 259-270: the estimators of their Table 2, b and f).

Examples
--------
>>> normal = Distribution.from_table({"normal": [10.0, 2.0]}, "f.toml", "uncertainty.x")
>>> round(float(normal.ppf(0.5)), 9), round(float(normal.ppf(0.8413447460685429)), 6)
(10.0, 12.0)
>>> Distribution.from_table({"uniform": [3.0, 1.0]}, "f.toml", "uncertainty.x")
Traceback (most recent call last):
...
mrcontrol.params.ParameterError: f.toml: key 'uncertainty.x': expected uniform = [low, high] with low <= high, ...
"""

from __future__ import annotations

import math
import re
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import UserError
from ..params import ParameterError, Section

__all__ = ["DISTRIBUTIONS", "METHODS", "SAMPLES", "Distribution", "Uncertain", "Uncertainty", "read_uncertainty",
           "sobol_design", "sobol_indices", "standard_errors", "unit_samples"]

#: the distributions a parameter may follow, and what each takes
DISTRIBUTIONS = {"uniform": "[low, high]", "normal": "[mean, standard deviation]",
                 "lognormal": "[mean, standard deviation] of the value (mean > 0)",
                 "truncnormal": "[mean, standard deviation] and bounds = [low, high]"}
#: how the unit hypercube is sampled
METHODS = ("sobol", "lhs", "random")
#: the sampled cars of a design report's robustness section, unless ``[uncertainty] samples`` says
SAMPLES = 32

#: a fitted parameter's standard error, as mrcontrol identify writes it in the file's [meta] notes
_FITTED = re.compile(r"^FIT: (?P<name>\w+) = \S+ .*standard error (?P<error>[-+0-9.eE]+)\s*$")


@dataclass(frozen=True)
class Distribution:
    """One parameter's distribution: ``kind`` (:data:`DISTRIBUTIONS`), its two numbers and the bounds of
    a truncated normal."""

    kind: str
    first: float
    second: float
    bounds: tuple[float, float] | None = None

    @classmethod
    def from_table(cls, table: Mapping, file, key: str) -> Distribution:
        """The distribution of ``{KIND = [a, b]}`` (and ``bounds``), every way it can be wrong one line
        naming ``file`` and ``key``."""
        def bad(expected: str, got) -> ParameterError:
            return ParameterError(f"{file}: key '{key}': expected {expected}, got {got!r}")

        if not isinstance(table, Mapping):
            raise bad("a table such as { uniform = [low, high] }", table)
        kinds = [name for name in table if name in DISTRIBUTIONS]
        unknown = [name for name in table if name not in DISTRIBUTIONS and name != "bounds"]
        if unknown or len(kinds) != 1:
            raise bad("one of " + ", ".join(f"{k} = {v}" for k, v in DISTRIBUTIONS.items()), dict(table))
        kind = kinds[0]
        pair = table[kind]
        if (not isinstance(pair, (list, tuple)) or len(pair) != 2
                or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                           for v in pair)):
            raise bad(f"{kind} = {DISTRIBUTIONS[kind]} (two finite numbers)", pair)
        first, second = float(pair[0]), float(pair[1])
        bounds = None
        if "bounds" in table:
            if kind != "truncnormal":
                raise bad("bounds only with truncnormal", dict(table))
            bounds = table["bounds"]
            if (not isinstance(bounds, (list, tuple)) or len(bounds) != 2
                    or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in bounds)
                    or not bounds[0] < bounds[1]):
                raise bad("bounds = [low, high] with low < high", bounds)
            bounds = (float(bounds[0]), float(bounds[1]))
        if kind == "uniform" and not first <= second:
            raise bad("uniform = [low, high] with low <= high", list(pair))
        if kind != "uniform" and second < 0:
            raise bad(f"{kind} = [mean, standard deviation] with a standard deviation >= 0", list(pair))
        if kind == "lognormal" and not first > 0:
            raise bad("lognormal = [mean, standard deviation] with mean > 0", list(pair))
        if kind == "truncnormal":
            if bounds is None:
                raise bad("truncnormal with bounds = [low, high]", dict(table))
            if second == 0 and not bounds[0] <= first <= bounds[1]:
                raise bad("a mean within the bounds (the standard deviation is 0)", list(pair))
        return cls(kind, first, second, bounds)

    def ppf(self, u):
        """The value at probability ``u`` (the inverse distribution function), element-wise."""
        from scipy import stats

        u = np.asarray(u, float)
        if self.kind == "uniform":
            return self.first + u * (self.second - self.first)
        if self.second == 0:   # no spread: the value itself, exactly
            return np.full_like(u, self.first)
        if self.kind == "normal":
            return stats.norm.ppf(u, loc=self.first, scale=self.second)
        if self.kind == "lognormal":
            sigma = math.sqrt(math.log1p((self.second / self.first) ** 2))
            return stats.lognorm.ppf(u, s=sigma, scale=self.first / math.sqrt(1.0 + (self.second / self.first) ** 2))
        low, high = self.bounds
        return stats.truncnorm.ppf(u, (low - self.first) / self.second, (high - self.first) / self.second,
                                   loc=self.first, scale=self.second)

    def describe(self) -> str:
        """As the file writes it."""
        text = f"{self.kind} [{self.first:g}, {self.second:g}]"
        return text + (f", bounds [{self.bounds[0]:g}, {self.bounds[1]:g}]" if self.bounds else "")


@dataclass(frozen=True)
class Uncertain:
    """One uncertain parameter: its key in ``[uncertainty]`` (one parameter, however many keys it sets),
    the dotted names it sets (``model.corners.front.tyre_stiffness``, ``dampers.wheel.alpha_b``), and
    its distribution."""

    key: str
    targets: tuple[str, ...]
    distribution: Distribution

    @property
    def is_damper(self) -> bool:
        return self.key.startswith("dampers.")


@dataclass(frozen=True)
class Uncertainty:
    """A study's ``[uncertainty]``: its parameters (empty: the file has none), the sampled cars of a
    design report and whether they are Saltelli's design, for each design's Sobol indices (``sensitivity``)."""

    parameters: tuple[Uncertain, ...] = ()
    samples: int = SAMPLES
    sensitivity: bool = False

    def __bool__(self) -> bool:
        return bool(self.parameters)

    @property
    def keys(self) -> tuple[str, ...]:
        return tuple(p.key for p in self.parameters)

    def damper_parameters(self) -> dict[str, tuple[str, ...]]:
        """``[dampers]`` site -> the names of its uncertain parameters."""
        found: dict[str, list[str]] = {}
        for parameter in self.parameters:
            for target in parameter.targets:
                if target.startswith("dampers."):
                    _, site, name = target.split(".", 2)
                    if name not in found.setdefault(site, []):
                        found[site].append(name)
        return {site: tuple(names) for site, names in found.items()}

    def values(self, unit: np.ndarray) -> list[dict[str, float]]:
        """Each row of ``unit`` (points of the unit hypercube, one column per parameter) as a sampled
        car: key -> value."""
        unit = np.atleast_2d(np.asarray(unit, float))
        columns = [np.asarray(p.distribution.ppf(unit[:, i]), float) for i, p in enumerate(self.parameters)]
        return [{p.key: float(column[row]) for p, column in zip(self.parameters, columns)}
                for row in range(unit.shape[0])]

    def cars(self, count: int, method: str = "sobol", seed: int = 0) -> list[dict[str, float]]:
        """``count`` sampled cars (:func:`unit_samples` through :meth:`values`)."""
        if not self.parameters:
            raise UserError("the design file has no [uncertainty]: no car to sample (docs/robustness.md)")
        return self.values(unit_samples(count, len(self.parameters), method, seed))

    def pairs(self, values: Mapping[str, float]) -> tuple[tuple[str, float], ...]:
        """The dotted names and values a sampled car sets (:meth:`Study.with_sample`)."""
        by_key = {p.key: p for p in self.parameters}
        unknown = [key for key in values if key not in by_key]
        if unknown:
            raise UserError(f"no uncertain parameter {unknown[0]!r}; [uncertainty] gives {', '.join(by_key)}")
        return tuple((target, float(values[key])) for key in values for target in by_key[key].targets)


def standard_errors(meta_notes: Sequence[str]) -> dict[str, float]:
    """``parameter -> standard error`` of an identified damper file's ``[meta]`` notes
    (``FIT: NAME = value unit, bounds [...], standard error E``, :mod:`mrcontrol.identify.output`).

    Examples
    --------
    >>> standard_errors(["FIT: c0a = 1754.926 N s/m, bounds [2.1, 210000], standard error 24.9", "CHOICE: ..."])
    {'c0a': 24.9}
    """
    found = {}
    for note in meta_notes:
        match = _FITTED.match(note.strip())
        if match:
            found[match["name"]] = float(match["error"])
    return found


def read_uncertainty(section: Section | None, model_document: dict, damper_files: Mapping[str, Path],
                     damper_models: Mapping) -> Uncertainty:
    """``[uncertainty]`` read and checked (module docstring): every key names a number of the vehicle
    file or a parameter of a ``[dampers]`` site's model, every distribution is one of
    :data:`DISTRIBUTIONS`."""
    from .. import params
    from ..closedloop.equations import damper_field, damper_field_names
    from .grid import expand_name

    if section is None:
        return Uncertainty()
    file = section.file
    samples = section.integer("samples", SAMPLES)
    sensitivity = section.boolean("sensitivity", False)
    parameters: list[Uncertain] = []
    seen: dict[str, str] = {}
    for key in section.keys():
        if key in ("samples", "sensitivity"):
            continue
        where = section.key(key)
        raw = section.data[key]   # every other key is a parameter, each checked below
        if key.startswith("model."):
            try:
                targets = expand_name(key, {}, model_document)
            except UserError as error:
                raise ParameterError(f"{file}: key '{where}': {error.problem}") from None
            for target in targets:
                node: object = model_document
                for part in target.split(".")[1:]:
                    node = node.get(part) if isinstance(node, dict) else None
                if isinstance(node, dict) and "value" in node:
                    node = node["value"]
                if not isinstance(node, (int, float)) or isinstance(node, bool):
                    raise ParameterError(f"{file}: key '{where}': expected a number of the vehicle file "
                                         f"(model.body.mass, model.corners.*.tyre_stiffness), got {target!r}")
            found = [Uncertain(key, tuple(targets), Distribution.from_table(raw, file, where))]
        elif key.startswith("dampers."):
            site, _, name = key[len("dampers."):].partition(".")
            if site not in damper_files:
                raise ParameterError(f"{file}: key '{where}': no site {site!r} in [dampers] "
                                     f"({', '.join(damper_files) or 'none'})")
            model = damper_models[site]
            known = damper_field_names(model)
            if name and name not in known:
                raise ParameterError(f"{file}: key '{where}': the damper model {model.name} of {damper_files[site]} "
                                     f"has no parameter {name!r}; parameters: {', '.join(known)}")
            if isinstance(raw, Mapping) and "from_standard_errors" in raw:
                if raw != {"from_standard_errors": True}:
                    raise ParameterError(f"{file}: key '{where}': expected {{ from_standard_errors = true }} alone, "
                                         f"got {dict(raw)!r}")
                errors = standard_errors(params.load(damper_files[site]).meta().notes)
                names = [name] if name else [n for n in known if n in errors]
                missing = [n for n in names if n not in errors]
                if not names or missing:
                    raise ParameterError(f"{file}: key '{where}': {damper_files[site]} gives no standard error"
                                         + (f" of {missing[0]!r}" if missing else "")
                                         + " (an identified damper file's [meta] notes: mrcontrol identify)")
                found = [Uncertain(f"dampers.{site}.{n}", (f"dampers.{site}.{n}",),
                                   Distribution("truncnormal", float(damper_field(model, n)), errors[n],
                                                (0.0, math.inf)))
                         for n in names]
            elif not name:
                raise ParameterError(f"{file}: key '{where}': expected dampers.SITE.PARAMETER = {{ ... }} or "
                                     f"dampers.SITE = {{ from_standard_errors = true }}")
            else:
                found = [Uncertain(key, (key,), Distribution.from_table(raw, file, where))]
        else:
            raise ParameterError(f"{file}: key '{where}': expected a parameter named model.KEY (of the vehicle file) "
                                 f"or dampers.SITE.PARAMETER, or samples, sensitivity")
        for parameter in found:
            for target in parameter.targets:
                if target in seen:
                    raise ParameterError(f"{file}: key '{where}': {target} is also set by '{seen[target]}'")
                seen[target] = where
        parameters += found
    return Uncertainty(tuple(parameters), samples, sensitivity)


def unit_samples(count: int, dimension: int, method: str = "sobol", seed: int = 0) -> np.ndarray:
    """``count`` points of the unit hypercube of ``dimension`` (:data:`METHODS`), seeded.

    Examples
    --------
    >>> points = unit_samples(8, 2, "lhs", seed=1)
    >>> points.shape, bool(((points > 0) & (points < 1)).all())
    ((8, 2), True)
    """
    from scipy.stats import qmc

    if method not in METHODS:
        raise UserError(f"expected one of {', '.join(METHODS)}, got {method!r}", parameter="method")
    if count < 1:
        raise UserError(f"expected a whole number >= 1, got {count}", parameter="samples")
    if dimension == 0:
        return np.zeros((count, 0))
    if method == "random":
        return np.random.default_rng(seed).random((count, dimension))
    if method == "lhs":
        return qmc.LatinHypercube(d=dimension, seed=seed).random(count)
    with warnings.catch_warnings():   # a count that is no power of 2 loses some of Sobol's balance: allowed
        warnings.simplefilter("ignore", UserWarning)
        return qmc.Sobol(d=dimension, scramble=True, seed=seed).random(count)


def sobol_design(count: int, dimension: int, method: str = "sobol", seed: int = 0) -> np.ndarray:
    """The points of Saltelli's design for :func:`sobol_indices`: ``A`` (``count`` rows), ``B`` (``count``),
    then ``A`` with column ``i`` from ``B`` for each ``i`` (``count`` each): ``count (dimension + 2)`` rows."""
    both = unit_samples(count, 2 * dimension, method, seed)
    a, b = both[:, :dimension], both[:, dimension:]
    blocks = [a, b]
    for i in range(dimension):
        mixed = a.copy()
        mixed[:, i] = b[:, i]
        blocks.append(mixed)
    return np.vstack(blocks)


def sobol_indices(values, dimension: int) -> tuple[np.ndarray, np.ndarray]:
    """First-order and total Sobol indices from a function's ``values`` on :func:`sobol_design`'s points.

    ``S_i = mean(f_B (f_ABi - f_A)) / V`` and ``ST_i = mean((f_A - f_ABi)^2) / (2 V)``, ``V`` the
    variance of ``f`` over ``A`` and ``B`` (Saltelli et al. 2010, Table 2, b and f), ``f`` centred on
    its mean over ``A`` and ``B``. A function that does not vary has no indices: zeros.

    Examples
    --------
    >>> points = sobol_design(1024, 2, seed=3)
    >>> first, total = sobol_indices(points[:, 0] + 0.0 * points[:, 1], 2)
    >>> [round(float(v), 3) for v in first], [round(float(v), 3) for v in total]
    ([1.0, 0.0], [1.0, 0.0])
    """
    values = np.asarray(values, float)
    count = len(values) // (dimension + 2)
    if count * (dimension + 2) != len(values):
        raise UserError(f"expected count x {dimension + 2} values, got {len(values)}")
    # centred on the mean of A and B: the same estimators, without the cancellation of a mean far from zero
    # (a ratio near 1 that moves by 1e-3 would otherwise drown S_i in the noise of f_B (f_ABi - f_A))
    values = values - float(np.mean(values[: 2 * count]))
    a, b = values[:count], values[count: 2 * count]
    variance = float(np.var(np.concatenate([a, b])))
    if not variance > 0:
        return np.zeros(dimension), np.zeros(dimension)
    first, total = np.empty(dimension), np.empty(dimension)
    for i in range(dimension):
        mixed = values[(2 + i) * count: (3 + i) * count]
        first[i] = np.mean(b * (mixed - a)) / variance
        total[i] = 0.5 * np.mean((a - mixed) ** 2) / variance
    return first, total
