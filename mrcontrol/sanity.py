"""Values a parameter file may hold but no road vehicle has: said as a warning naming the file and the key.

A mass, a bump's height or a noise level off by orders of magnitude (a unit slipped, an exponent typed
wrong: a 1e30 kg body, a 1e6 m bump, a noise of 1e6) is a valid number, and the run goes on; but it is
said, once per process (Python's ``default`` action of warnings), as a :class:`SanityWarning`
(``mrcontrol COMMAND: warning: FILE: key ...`` on the command line). :class:`~mrcontrol.params.Section`
asks :func:`check` of every number it reads from a file. The bounds (:data:`RULES`) are wide on purpose:
they flag what is no road vehicle, not an unusual one, and each comes from a published figure
(docs/development.md, *Physical sanity*):

=============================  ================  ===================================================
key                            warned outside    why
=============================  ================  ===================================================
``body.mass``                  12 .. 44 000 kg   44 t: the heaviest road vehicle (combination) the EU
                                                 admits, Council Directive 96/53/EC, Annex I, as
                                                 amended by Directive (EU) 2015/719; 12 kg: a quarter
                                                 of the smallest adult of the crash-test standards,
                                                 the Hybrid III 5th-percentile female (49 kg, 108 lb:
                                                 NHTSA, 49 CFR Part 572 subpart O); a body carries
                                                 its driver
``corners.*.wheel_mass``       above 11 500 kg   the heaviest load of one axle, a single driving
                                                 axle's 11.5 t (Directive 96/53/EC, Annex I)
``masses.*.mass``              above 44 000 kg   part of the vehicle: the 44 t above
a bump's ``height``, the       magnitude above   twice the highest road hump UK law allows, 100 mm
``amplitude`` of a             0.2 m             (The Highways (Road Humps) Regulations 1999,
``deterministic_000`` road                       SI 1999/1025, reg. 4: 25 to 100 mm high; TRL Report
                                                 186 on the common 75 mm hump); a pothole likewise
``scenarios.*.noise``          above 1           a std in every measured channel's SI unit, the
                                                 displacements' m among them: 1 m is twice the rms of
                                                 the roughest road class of ISO 8608:2016 (class H,
                                                 0.51 m over 0.01-10 cycles/m, mrcontrol.roads)
``sensors.*.noise_density``    above 0.1 per     40 times the automotive MEMS accelerometer of
                               sqrt(Hz)          designs/instruments/mems_quarter.toml (ADXL313, 250
                                                 ug/sqrt(Hz) = 2.45e-3 (m/s^2)/sqrt(Hz)); at a 1 kHz
                                                 loop a std of 2.2 a sample, above the noise's bound
``corners.*.tyre_stiffness``,  above 1e7 N/m     about 30 times the stiffest tyre of the models (351
``corners.*.suspension_``                        kN/m, seed 003's half car: an axle's two tyres in one;
``stiffness``                                    one tyre 175-275 kN/m, springs 16-40 kN/m in the five
                                                 papers): no car's; a spring that stiff puts a mode
                                                 above any loop's sampling bound
=============================  ================  ===================================================

A vanishing mass is refused, not warned (its plant is not finite: ``mrcontrol.vehicles``).

Examples
--------
>>> import warnings
>>> with warnings.catch_warnings(record=True) as caught:
...     warnings.simplefilter("always")
...     check("car.toml", "body.mass", {}, 1e30, "kg")
>>> print(caught[0].message)
car.toml: key 'body.mass' = 1e+30 kg, above 44000 kg, the heaviest road vehicle the EU admits
(Directive 96/53/EC); check the value and its unit
"""

from __future__ import annotations

import functools
import re
import warnings
from dataclasses import dataclass
from pathlib import Path

__all__ = ["RULES", "Rule", "SanityWarning", "check"]


class SanityWarning(UserWarning):
    """A value no road vehicle has (the module's table): the run goes on, the value is said."""


@dataclass(frozen=True)
class Rule:
    """Where a value is suspicious: the keys it applies to, its bounds and why.

    Parameters
    ----------
    key : str
        The dotted key it applies to, ``*`` for any one name (``corners.*.wheel_mass``); with ``kind``, the
        key's own name.
    high : float
        The largest value (its magnitude, with ``magnitude``) a road vehicle has.
    high_reason : str
        Why, in a few words, with the source.
    low : float, optional
        The smallest (none by default), and ``low_reason``.
    kind : str, optional
        Only in a table whose ``kind`` is this (a road table: ``bump``).
    magnitude : bool
        Bound the value's magnitude (a bump's height may be negative: a pothole).
    """

    key: str
    high: float
    high_reason: str
    low: float | None = None
    low_reason: str = ""
    kind: str | None = None
    magnitude: bool = False

    def applies(self, dotted: str, table: dict) -> bool:
        """Whether the rule is about key ``dotted`` of ``table`` (the table that holds it): the whole dotted key
        (``scenarios.x.perturb.body.mass``, a factor, is not ``body.mass``), or with ``kind`` the key's own name
        in a table of that kind wherever it is (a design's road table, the road command's options)."""
        if self.kind is not None:
            return table.get("kind") == self.kind and dotted.rsplit(".", 1)[-1] == self.key
        return _pattern(self.key).match(dotted) is not None


@functools.cache
def _pattern(key: str) -> re.Pattern:
    """The dotted key ``key`` (``*``: any one name)."""
    return re.compile(r"\.".join("[^.]+" if part == "*" else re.escape(part) for part in key.split(".")) + "$")


_EU_WEIGHTS = "the heaviest road vehicle the EU admits (Directive 96/53/EC)"
_HUMPS = "twice the highest road hump UK law allows (100 mm, The Highways (Road Humps) Regulations 1999)"

#: the rules (see the module's table for their sources)
#: the stiffness rule's reason: about 30 times the models' stiffest tyre (models/darus2009_half_pitch.toml: 351 kN/m,
#: seed 003's two tyres of an axle in one)
_STIFFEST = ("about 30 times the stiffest tyre of the models (351 kN/m, seed 003's half car: the two tyres of an "
             "axle in one); a spring that stiff puts a mode above the sampling bound of any loop here")
RULES = (
    Rule("body.mass", 44e3, _EU_WEIGHTS, 12.0, "a quarter of the smallest adult driver of the crash-test "
         "standards (Hybrid III 5th-percentile female, 49 kg)"),
    Rule("corners.*.wheel_mass", 11.5e3, "the heaviest load of one axle the EU admits (11.5 t, Directive 96/53/EC)"),
    Rule("masses.*.mass", 44e3, _EU_WEIGHTS),
    Rule("height", 0.2, _HUMPS, kind="bump", magnitude=True),
    Rule("amplitude", 0.2, _HUMPS, kind="deterministic_000", magnitude=True),
    Rule("scenarios.*.noise", 1.0, "a std of 1 in every measured channel's SI unit is twice the rms of the "
         "roughest road of ISO 8608 (class H, 0.51 m) on a displacement"),
    Rule("sensors.*.noise_density", 0.1, "40 times an automotive MEMS accelerometer's (ADXL313, 2.45e-3 "
         "(m/s^2)/sqrt(Hz)); at 1 kHz a std of 2.2 a sample"),
    Rule("corners.*.tyre_stiffness", 1e7, _STIFFEST),
    Rule("corners.*.suspension_stiffness", 1e7, _STIFFEST),
)


def check(file: str | Path, dotted: str, table: dict, value: float, unit: str = "") -> None:
    """Warn (:class:`SanityWarning`) where a value read from a file is outside a bound of :data:`RULES`;
    nothing else happens (the value stands, the run goes on).

    Parameters
    ----------
    file : path-like
        The file, named in the warning.
    dotted : str
        The value's dotted key in the file (``corners.front.wheel_mass``).
    table : dict
        The table that holds it (its ``kind`` picks a road's rules).
    value : float
        The value, in SI units.
    unit : str
        Its unit, for the message.
    """
    for rule in RULES:
        if not rule.applies(dotted, table):
            continue
        size = abs(value) if rule.magnitude else value
        shown = f"{file}: key '{dotted}' = {value:g}{' ' + unit if unit else ''}"
        bound = f"{'+-' if rule.magnitude else ''}{{:g}}{' ' + unit if unit else ''}"
        if size > rule.high:
            beyond = "beyond " + bound.format(rule.high) if rule.magnitude else "above " + bound.format(rule.high)
            _say(f"{shown}, {beyond}, {rule.high_reason}; check the value and its unit")
        elif rule.low is not None and size < rule.low:
            _say(f"{shown}, below {bound.format(rule.low)}, {rule.low_reason}; check the value and its unit")


def _say(message: str) -> None:
    # from one place, so that Python's registry of warnings says each message once per process (a sweep
    # reads a vehicle file once per grid point)
    warnings.warn(SanityWarning(message), stacklevel=1)
