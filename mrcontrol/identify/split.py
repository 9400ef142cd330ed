"""A record split by its half-cycles: fitted on the slow (or small) ones, scored on the others.

A hysteretic damper's force at an instant depends on the stroke since its last reversal: the
Bouc-Wen variable is reset by each reversal and grows along the stroke that follows, the
viscous part follows the velocity. Its *operating point* is therefore the half-cycle it is in,
between two reversals of the stroke: a half-cycle of duration ``T`` and range ``R`` (the
difference of its two reversals, ASTM E1049-85's *range*) runs at ``1 / (2 T)`` Hz with an
amplitude ``R / 2``. :func:`half_cycles` gives every sample the frequency and amplitude of its
half-cycle; :func:`split_masks` fits the samples whose half-cycle is below a frequency (``band``)
or an amplitude (``amplitude``) and scores the others.

The model is still simulated over the whole record: only the measured excitation (stroke and
command) drives it, so its state at a scored sample carries the history before it, fitted or
not, as it would on another record; what the fit never sees is the force of the scored samples.
A zero-phase low-pass of the excitation would not do: the force of a nonlinear, hysteretic
damper under the filtered stroke is not the filtered force, so there is no measured force to
fit the low band to. Windows of the record sorted by their spectrum would not either: a
stationary record (Dyke's white noise) has the same spectrum in every window.

Reversals are found with a gate (:data:`GATE`): an extreme of the stroke counts only once the
stroke has moved back from it by more than the gate, so that the jitter of the measurement
about a slow reversal makes no half-cycles of its own. The samples before the first reversal
and after the last belong to no complete half-cycle: they are neither fitted nor scored.

Examples
--------
A second of a 1 cm, 2 Hz sine, then one of a 2 mm, 20 Hz sine (the half-cycle between the two
runs at 3.6 Hz, from the last trough of the first to the first peak of the second):

>>> t = np.arange(8000) / 4000.0
>>> x = np.where(t < 1, 0.01 * np.sin(2 * np.pi * 2 * t), 0.002 * np.sin(2 * np.pi * 20 * t))
>>> cycles = half_cycles(t, x)
>>> sorted({round(float(f), 1) for f in cycles.frequency[np.isfinite(cycles.frequency)]})
[2.0, 3.6, 20.0]
>>> sorted({round(float(a) * 1e3, 2) for a in cycles.amplitude[np.isfinite(cycles.amplitude)]})
[2.0, 6.0, 10.0]
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import UserError
from .records import Record

__all__ = ["GATE", "KINDS", "HalfCycles", "Split", "half_cycles", "parse_split", "reversals", "split_masks"]

#: The split kinds: the half-cycle quantity each compares, and its SI unit.
KINDS = {"band": ("frequency", "Hz"), "amplitude": ("amplitude", "m")}
#: The reversals' gate, as a fraction of the record's stroke range (max - min): CHOICE, 1 %: on Dyke's
#: record (1.22 cm range, 0.1 um digits) the half-cycles counted are 3703 without a gate (most of them one or
#: two digits of jitter: their median frequency is 250 Hz, above the record's 100 Hz anti-aliasing filter),
#: 987 with a gate of 0.16 % of the range, 878 with 1 % and 812 with 2 %; the median frequency over the
#: samples moves from 17.9 to 17.2 and 16.2 Hz between those three.
GATE = 0.01


@dataclass(frozen=True)
class Split:
    """A split of the records: ``kind`` (a key of :data:`KINDS`) and the ``threshold`` (Hz or m) below which
    a half-cycle is fitted; ``None``: the median over the samples (half of them fitted)."""

    kind: str
    threshold: float | None = None

    @property
    def unit(self) -> str:
        return KINDS[self.kind][1]


def parse_split(text: str) -> Split:
    """``band``, ``band:HZ``, ``amplitude`` or ``amplitude:M`` (SI) as a :class:`Split`.

    >>> parse_split("band:7"), parse_split("amplitude")
    (Split(kind='band', threshold=7.0), Split(kind='amplitude', threshold=None))
    """
    kind, colon, value = text.partition(":")
    kind = kind.strip()
    if kind not in KINDS:
        raise UserError(f"expected band[:HZ] or amplitude[:M], got {text!r}", parameter="split")
    if not colon:
        return Split(kind)
    try:
        threshold = float(value)
    except ValueError:
        threshold = math.nan
    if not (math.isfinite(threshold) and threshold > 0):
        raise UserError(f"expected {kind}:{'HZ' if kind == 'band' else 'M'} with a positive number in "
                        f"{KINDS[kind][1]}, got {text!r}", parameter="split")
    return Split(kind, threshold)


def reversals(displacement: np.ndarray, gate: float) -> np.ndarray:
    """The indices of the stroke's reversals: each extreme the stroke then leaves by more than ``gate``.

    >>> reversals(np.array([0.0, 1.0, 0.9, 1.1, 0.0, 0.05, -1.0, 0.0]), 0.2)
    array([3, 6])
    """
    found = []
    direction, extreme = 0, 0
    for index in range(1, len(displacement)):
        value = displacement[index]
        if direction == 0:           # the start is no reversal: the first move beyond the gate sets the direction
            if abs(value - displacement[0]) > gate:
                direction, extreme = (1 if value > displacement[0] else -1), index
        elif direction * (value - displacement[extreme]) > 0:
            extreme = index
        elif direction * (displacement[extreme] - value) > gate:
            found.append(extreme)
            direction, extreme = -direction, index
    return np.array(found, dtype=int)


@dataclass(frozen=True)
class HalfCycles:
    """Per sample, the frequency (Hz) and amplitude (m) of its half-cycle (NaN outside a complete one), and
    the reversals (indices) and gate (m) they come from."""

    frequency: np.ndarray
    amplitude: np.ndarray
    reversals: np.ndarray
    gate: float

    @property
    def count(self) -> int:
        """The complete half-cycles."""
        return max(0, len(self.reversals) - 1)


def half_cycles(time: np.ndarray, displacement: np.ndarray, gate: float = GATE) -> HalfCycles:
    """Each sample's half-cycle: from a reversal (included) to the next (excluded), ``gate`` a fraction of the
    stroke range (:data:`GATE`)."""
    gate_m = gate * float(np.ptp(displacement))
    found = reversals(displacement, gate_m)
    frequency = np.full(len(time), math.nan)
    amplitude = np.full(len(time), math.nan)
    for begin, end in zip(found[:-1], found[1:]):
        frequency[begin:end] = 1.0 / (2.0 * (time[end] - time[begin]))
        amplitude[begin:end] = abs(displacement[end] - displacement[begin]) / 2.0
    return HalfCycles(frequency, amplitude, found, gate_m)


def _sample_median(values: np.ndarray) -> float:
    """The median of ``values`` over the samples, NaN left out: half the samples lie below it."""
    finite = np.sort(values[np.isfinite(values)])
    return float(finite[len(finite) // 2])


def split_masks(records: list[Record], split: Split) -> tuple[list[np.ndarray], list[np.ndarray], dict]:
    """``(fitted, scored, description)``: per record, the samples of the half-cycles below ``split``'s threshold
    and those at or above it (disjoint; neither holds the samples outside a complete half-cycle).

    The description: ``kind``, ``quantity``, ``threshold`` (the given one, else the samples' median),
    ``unit``, ``gate`` (m, of the first record), ``half_cycles``, ``fitted_samples``, ``scored_samples``.
    """
    quantity, unit = KINDS[split.kind]
    cycles = [half_cycles(record.time, record.displacement) for record in records]
    values = [getattr(item, quantity) for item in cycles]
    if not any(np.isfinite(value).any() for value in values):
        raise UserError(f"{records[0].file}: no complete half-cycle of the stroke (two reversals) to split",
                        parameter="split")
    threshold = split.threshold if split.threshold is not None else _sample_median(np.concatenate(values))
    with np.errstate(invalid="ignore"):
        fitted = [np.isfinite(value) & (value < threshold) for value in values]
        scored = [np.isfinite(value) & (value >= threshold) for value in values]
    counts = sum(int(mask.sum()) for mask in fitted), sum(int(mask.sum()) for mask in scored)
    if not counts[1]:
        names = ", ".join(record.file for record in records)
        raise UserError(f"{names}: no half-cycle at or above the split's {threshold:.4g} {unit} to score "
                        f"(largest {max(float(np.nanmax(value)) for value in values):.4g} {unit})",
                        parameter="split")
    description = {"kind": split.kind, "quantity": quantity, "threshold": float(threshold), "unit": unit,
                   "gate": cycles[0].gate, "half_cycles": sum(item.count for item in cycles),
                   "fitted_samples": counts[0], "scored_samples": counts[1]}
    return fitted, scored, description
