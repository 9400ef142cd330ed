"""Performance indices of a response, and ride comfort after ISO 2631-1:1997.

Every function here takes signals sampled on a uniform time grid of step ``dt``
(seconds), SI units, and returns plain floats, arrays or dicts, so that the
results print as JSON without conversion.

*Indices of seed 001* (Stutz & Rochinha 2011): for each signal its rms, its
maximum absolute value and ``d_rms``, the rms of its time derivative, each divided
by the same index of a baseline (the passive suspension on the same road):
:func:`signal_indices`, :func:`index_ratios`.

*Road holding and packaging*: :func:`dynamic_tyre_load`,
:func:`dynamic_load_coefficient`, :func:`suspension_working_space`,
:func:`damper_power`.

*Comfort* (ISO 2631-1:1997): the frequency weightings ``Wk`` (vertical) and ``Wd``
(horizontal) as analog filters (:func:`weighting_filter`), applied to a sampled
signal in the frequency domain (:func:`frequency_weighted`), and the weighted rms
``a_w``, the vibration dose value, the maximum transient vibration value, the
crest factor and the reaction band of Annex C: :func:`comfort`.

Definitions, coefficients, the discretisation and its measured accuracy are in
``docs/indices.md``.

Examples
--------
>>> import numpy as np
>>> dt = 1e-3
>>> t = np.arange(0.0, 20.0, dt)
>>> acceleration = 0.5 * np.sin(2 * np.pi * 4.0 * t)     # 4 Hz, 0.5 m/s^2 amplitude
>>> result = comfort(acceleration, dt, "Wk")
>>> round(result["a_w"], 2)          # 0.5 |Wk(4 Hz)| / sqrt(2) = 0.342, less the start-up
0.34
>>> result["band"]
'a little uncomfortable'
"""

from __future__ import annotations

from .comfort import (COMFORT_BANDS, ISO2631_WEIGHTINGS, comfort, comfort_band, comfort_bands, comfort_warnings,
                      crest_factor, frequency_weighted, mtvv, running_rms, vibration_dose_value, weighting_filter,
                      weighting_gain)
from .signals import (COMFORT_INDEX_NAMES, COMFORT_NUMBER_NAMES, INDEX_NAMES, SETTLING_BAND, GridError, d_rms,
                      damper_power, dynamic_load_coefficient, dynamic_tyre_load, high_command_fraction, index_ratios,
                      peak, rms, settling_time, signal_indices, suspension_working_space, uniform_sample_time,
                      welch_psd)

__all__ = [
    "rms", "peak", "d_rms", "signal_indices", "index_ratios",
    "dynamic_tyre_load", "dynamic_load_coefficient", "suspension_working_space", "damper_power",
    "GridError", "uniform_sample_time",
    "ISO2631_WEIGHTINGS", "weighting_filter", "weighting_gain", "frequency_weighted",
    "vibration_dose_value", "running_rms", "mtvv", "crest_factor",
    "COMFORT_BANDS", "comfort_bands", "comfort_band", "comfort", "comfort_warnings",
    "INDEX_NAMES", "COMFORT_INDEX_NAMES", "COMFORT_NUMBER_NAMES", "SETTLING_BAND", "welch_psd", "settling_time",
    "high_command_fraction",
]
