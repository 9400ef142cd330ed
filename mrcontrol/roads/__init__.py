"""Every road and disturbance of the source papers, realised on a time grid.

Road kinds (small frozen dataclasses in SI units, each with
``realise(time, *, speed, wheel_delays=(0.0,), seed=0, wheel_names=None) -> RoadProfile``):

- :class:`ShapingFilterRoad` -- the first-order shaping filter of seed 001 (:data:`PAVED`,
  :data:`ASPHALT`), also as a ``control.StateSpace`` for LQG designs (:meth:`~ShapingFilterRoad.shaping_filter`);
- :class:`ISO8608Road` -- ISO 8608 classes A..H;
- :class:`PowerLawRoad` -- ``C_r / n^w`` of seed 004 (:data:`SMOOTH_HIGHWAY`, :data:`GRAVEL`, :data:`SUBURBAN`);
- :class:`Bump` -- the half-sine bump of seed 001 (:data:`BUMP_001`), the bump of seed 002 (:data:`BUMP_002`);
- :class:`DeterministicRoad` -- the road of seed 000 (Eq. 3.10);
- :class:`SineRoad` -- a sine under every wheel (the frequency-domain benchmark);
- :class:`CsvRoad` -- a road read from a CSV file (:func:`read_csv`, :func:`write_csv`).

Other disturbances: :class:`EngineUnbalance`, :class:`EnginePulse` (forces on the engine,
seed 000) and :func:`measurement_noise`. Design files build any of these with
:func:`road_from_section` and :func:`engine_force_from_section`. Formulas, sources and
choices: ``docs/roads.md``.

Examples
--------
>>> from mrcontrol import roads
>>> time = roads.time_grid(duration=2.0, sample_rate=200.0)
>>> delays = roads.wheel_delays(2, wheelbase=2.52, speed=20.0)
>>> profile = roads.PAVED.realise(time, speed=20.0, wheel_delays=delays, seed=3)
>>> profile.wheel_names, profile.displacement.shape
(('front', 'rear'), (2, 401))
"""

from .analytic import BUMP_001, BUMP_002, BUMP_PRESETS, Bump, DeterministicRoad, SineRoad, delayed_profile
from .forces import EnginePulse, EngineUnbalance, measurement_noise
from .profile import (
    CsvRoad,
    Road,
    RoadProfile,
    default_wheel_names,
    generator,
    read_csv,
    time_grid,
    wheel_delays,
    write_csv,
)
from .sections import ENGINE_FORCE_KINDS, ROAD_KINDS, engine_force_from_section, road_from_section
from .stochastic import (
    ASPHALT,
    DEFAULT_BAND,
    GRAVEL,
    ISO8608_CLASSES,
    PAVED,
    POWER_LAW_PRESETS,
    SHAPING_FILTER_PRESETS,
    SMOOTH_HIGHWAY,
    SUBURBAN,
    ISO8608Road,
    PowerLawRoad,
    ShapingFilterRoad,
    SpectralRoad,
    spectral_profile,
)

__all__ = [
    "ASPHALT",
    "BUMP_001",
    "BUMP_002",
    "BUMP_PRESETS",
    "Bump",
    "CsvRoad",
    "DEFAULT_BAND",
    "DeterministicRoad",
    "SineRoad",
    "ENGINE_FORCE_KINDS",
    "EnginePulse",
    "EngineUnbalance",
    "GRAVEL",
    "ISO8608Road",
    "ISO8608_CLASSES",
    "PAVED",
    "POWER_LAW_PRESETS",
    "PowerLawRoad",
    "ROAD_KINDS",
    "Road",
    "RoadProfile",
    "SHAPING_FILTER_PRESETS",
    "SMOOTH_HIGHWAY",
    "SUBURBAN",
    "ShapingFilterRoad",
    "SpectralRoad",
    "default_wheel_names",
    "delayed_profile",
    "engine_force_from_section",
    "generator",
    "measurement_noise",
    "read_csv",
    "road_from_section",
    "spectral_profile",
    "time_grid",
    "wheel_delays",
    "write_csv",
]
