"""MR damper models written once in CasADi, their inverse models and characterisation loops.

Models (all frozen dataclasses of SI parameters sharing the :class:`Damper` interface):
:class:`PassiveDamper`, :class:`BinghamDamper`, :class:`BoucWenDamper`,
:class:`ModifiedBoucWenDamper`, :class:`IdealMRDamper`, :class:`MRFluidValve`, and
:class:`CommandLag` (a damper behind a first-order current driver) and :class:`ResidualNetwork` (a
physical model plus a small learned residual: the grey box). Parameter files in
``models/dampers/`` are read by :func:`load_damper`. The band of force a damper gives
between its lowest and highest command (for a semi-active law's constraints):
:func:`instantaneous_band`, :func:`static_envelope`, :func:`passive_part`. See docs/dampers.md.
"""

from .band import instantaneous_band, passive_part, static_envelope
from .base import Damper, piecewise_linear, smooth_sign
from .cycles import Cycle, steady_cycle, steps_per_period
from .files import MODELS, load_damper, load_damper_with_meta
from .fluid import MRFluidValve
from .lag import CommandLag
from .models import (BinghamDamper, BoucWenDamper, IdealMRDamper, ModifiedBoucWenDamper, PassiveDamper,
                     VariableViscousDamper)
from .residual import ResidualNetwork


def inverse_model(damper: Damper, sample_time: float | None = None):
    """The inverse model of ``damper`` (see :meth:`Damper.inverse_model`)."""
    return damper.inverse_model(sample_time)


__all__ = [
    "Damper", "PassiveDamper", "BinghamDamper", "BoucWenDamper", "ModifiedBoucWenDamper",
    "IdealMRDamper", "MRFluidValve", "CommandLag", "ResidualNetwork", "VariableViscousDamper", "MODELS", "load_damper",
    "load_damper_with_meta", "inverse_model", "steady_cycle", "steps_per_period", "Cycle", "smooth_sign",
    "piecewise_linear", "instantaneous_band", "static_envelope", "passive_part",
]
