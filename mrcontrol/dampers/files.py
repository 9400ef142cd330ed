"""Read a damper parameter file (``models/dampers/*.toml``) into a damper model.

A file names its model with ``model = "..."`` (one of :data:`MODELS`), gives the
command's upper bound ``command_max`` (and optionally ``command_min``, default 0) in the
command's unit, and then the model's parameters, each under the name of the dataclass
field (the paper's symbol), in SI or as a ``{value, unit}`` table. The voltage-driven
modified Bouc-Wen model also takes the current-driver ``time_constant``. Unknown,
missing, mistyped or out-of-range keys raise :class:`~mrcontrol.params.ParameterError`
naming the file and the key.

Examples
--------
>>> import pathlib
>>> from mrcontrol.dampers import load_damper
>>> folder = pathlib.Path(__file__).resolve().parents[2] / "models" / "dampers"
>>> damper = load_damper(folder / "shen2005.toml")
>>> damper.name, damper.state_names, damper.command_range
('modified_bouc_wen_current', ('y', 'h'), (0.0, 2.5))
>>> round(damper.c0a, 3), round(damper.c1a, 3)
(1333.0, 8168.0)
"""

from __future__ import annotations

import contextlib
import dataclasses
from pathlib import Path
from typing import Any

from .. import params
from ..errors import UserError
from .base import Damper
from .fluid import MRFluidValve
from .lag import CommandLag
from .models import (BinghamDamper, BoucWenDamper, IdealMRDamper, ModifiedBoucWenDamper, PassiveDamper,
                     VariableViscousDamper)
from .residual import ResidualNetwork, grey_box, physical_part

__all__ = ["MODELS", "load_damper", "load_damper_with_meta"]

#: ``model`` key -> (class, command name, command unit); the voltage model is wrapped in a lag.
MODELS: dict[str, tuple[type[Damper], str, str]] = {
    "passive": (PassiveDamper, "none", "-"),
    "bingham": (BinghamDamper, "voltage", "V"),
    "bouc_wen": (BoucWenDamper, "voltage", "V"),
    "modified_bouc_wen_current": (ModifiedBoucWenDamper, "current", "A"),
    "modified_bouc_wen_voltage": (ModifiedBoucWenDamper, "voltage", "V"),
    "ideal_mr": (IdealMRDamper, "current", "A"),
    "mr_fluid_valve": (MRFluidValve, "current", "A"),
    "variable_viscous": (VariableViscousDamper, "coefficient", "N s/m"),
    "grey_box": (ResidualNetwork, "", ""),   # a physical table and a network table (docs/dampers.md)
}


def _read_parameter(section: params.Section, field: dataclasses.Field[Any], command_unit: str) -> Any:
    unit = field.metadata["unit"].format(command=command_unit)
    check = field.metadata["check"]
    default = () if field.default is dataclasses.MISSING else (field.default,)
    if check == "positive":
        return section.positive(field.name, unit, *default)
    if check == "nonnegative":
        return section.nonnegative(field.name, unit, *default)
    if check == "exponent":
        return section.number(field.name, unit, *default, minimum=1.0, expected="a number >= 1")
    if check == "numbers":
        return section.numbers(field.name, unit, *default)
    return section.number(field.name, unit, *default)


def load_damper_with_meta(path: str | Path, overrides: tuple[tuple[str, Any], ...] = ()) -> tuple[Damper, params.Meta]:
    """Read a damper parameter file; return the damper and the file's ``[meta]``.

    Parameters
    ----------
    path : str or pathlib.Path
        The TOML file.
    overrides : tuple of (str, object), optional
        ``(key, value)`` pairs set in the file's data before it is validated, e.g.
        ``(("command_max", 5000.0),)``; a ``{value, unit}`` table as a tuple of pairs.

    Returns
    -------
    damper : Damper
    meta : mrcontrol.params.Meta

    Raises
    ------
    mrcontrol.params.ParameterError
        A missing file, an unknown, missing or invalid key.
    """
    from .. import library

    path = library.resolved(path, library.dampers)   # a built-in damper's name, or a path
    data = params.read_toml(path)
    for key, value in overrides:
        params.set_key(data, key, value, path)
    section = params.Section(data, path)
    meta = section.meta()
    return _damper(section), meta


def _damper(section: params.Section) -> Damper:
    """The damper of one table of a file (the file itself, or a grey-box file's ``physical`` table)."""
    model = section.string("model", choices=tuple(MODELS))
    if model == "grey_box":
        return _grey_box(section)
    cls, command_name, command_unit = MODELS[model]
    values: dict[str, Any] = {}
    if cls is not PassiveDamper:
        low = section.nonnegative("command_min", command_unit, 0.0)
        high = section.positive("command_max", command_unit)
        if high <= low:
            raise section.error("command_max", f"a number above command_min ({low} {command_unit})", high)
        values.update(command_range=(low, high), command_name=command_name, command_unit=command_unit)
    for field in dataclasses.fields(cls):
        if "check" in field.metadata:
            values[field.name] = _read_parameter(section, field, command_unit)
    lagged = model == "modified_bouc_wen_voltage"
    time_constant = section.positive("time_constant", "s") if lagged else None
    section.done()
    with _where(section):
        damper = cls(**values, **({"name": model} if not lagged else {}))
        if time_constant is not None:  # the lagged model
            damper = CommandLag(inner=dataclasses.replace(damper, name="modified_bouc_wen_psi"),
                                time_constant=time_constant, name=model)
    return damper


def _grey_box(section: params.Section) -> Damper:
    """``model = "grey_box"``: the ``physical`` table's damper plus the ``network`` table's residual
    (:class:`~mrcontrol.dampers.ResidualNetwork`), inside the physical model's current-driver lag if it has one."""
    physical = _damper(section.section("physical"))
    network = section.section("network")
    values: dict[str, Any] = {"inputs": network.strings("inputs")}
    for key in ("input_mean", "input_scale", "input_low", "input_high", "hidden_weights", "hidden_bias",
                "output_weights"):
        values[key] = network.numbers(key, "")   # each input's own SI unit (docs/dampers.md)
    values.update(output_bias=network.number("output_bias", ""), output_scale=network.positive("output_scale", "N"))
    network.done()
    section.done()
    with _where(section):   # behind a lag the residual reads the lagged command, as the physical model does
        return grey_box(physical, ResidualNetwork(inner=physical_part(physical), **values))


@contextlib.contextmanager
def _where(section: params.Section):
    """A check across keys (rod_diameter < piston_diameter) as a ParameterError naming the file and the key."""
    try:
        yield
    except UserError as error:
        where = f"key '{section.key(error.parameter)}': " if error.parameter else ""
        raise params.ParameterError(f"{section.file}: {where}{error.problem}") from None


def load_damper(path: str | Path, overrides: tuple[tuple[str, Any], ...] = ()) -> Damper:
    """Read a damper parameter file into its model (see :func:`load_damper_with_meta`)."""
    return load_damper_with_meta(path, overrides)[0]
