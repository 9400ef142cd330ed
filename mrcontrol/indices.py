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

import math
from collections.abc import Mapping

import numpy as np

__all__ = [
    "rms", "peak", "d_rms", "signal_indices", "index_ratios",
    "dynamic_tyre_load", "dynamic_load_coefficient", "suspension_working_space", "damper_power",
    "GridError", "uniform_sample_time",
    "ISO2631_WEIGHTINGS", "weighting_filter", "weighting_gain", "frequency_weighted",
    "vibration_dose_value", "running_rms", "mtvv", "crest_factor",
    "COMFORT_BANDS", "comfort_bands", "comfort_band", "comfort", "comfort_warnings",
]


# ---------------------------------------------------------------------------------------------
# Indices of one signal (seed 001)
# ---------------------------------------------------------------------------------------------

def _samples(signal, name: str = "signal") -> np.ndarray:
    """``signal`` as a 1-D float array of at least one finite sample."""
    values = np.asarray(signal, dtype=float)
    if values.ndim != 1 or values.size == 0:
        raise ValueError(f"{name}: expected a non-empty 1-D array, got shape {values.shape}")
    if not np.all(np.isfinite(values)):
        raise ValueError(f"{name}: has a non-finite sample at index {int(np.argmin(np.isfinite(values)))}")
    return values


def rms(signal) -> float:
    """Root mean square of the samples, ``sqrt(mean(x**2))``.

    On a uniform grid this is the rectangle rule for ``sqrt(1/T * integral x^2 dt)``;
    for a sine sampled over whole periods (end point excluded) it is exact.

    Parameters
    ----------
    signal : array_like
        Samples on a uniform grid.

    Returns
    -------
    float

    Examples
    --------
    >>> rms([3.0, -3.0, 3.0, -3.0])
    3.0
    """
    values = _samples(signal)
    return float(np.sqrt(np.mean(values**2)))


def peak(signal) -> float:
    """Maximum absolute value of the samples (the "max" index of seed 001).

    Examples
    --------
    >>> peak([0.1, -0.7, 0.4])
    0.7
    """
    return float(np.max(np.abs(_samples(signal))))


def d_rms(signal, dt: float, derivative=None) -> float:
    """Rms of the time derivative of a signal.

    Parameters
    ----------
    signal : array_like
        Samples on a uniform grid of step ``dt``.
    dt : float
        Sample time, s.
    derivative : array_like, optional
        The derivative itself, when the model provides it as an output (a velocity
        for a displacement, a jerk is rarely available); it is then used as is.
        Otherwise the derivative is taken numerically with :func:`numpy.gradient`:
        second-order central differences ``(x[k+1] - x[k-1]) / (2 dt)`` inside and
        second-order one-sided differences at both ends. For a sine of angular
        frequency ``w`` the central difference has the gain ``sin(w dt) / (w dt)``,
        an error of about ``(w dt)**2 / 6`` (0.07 % at 10 Hz and 1 kHz sampling).

    Returns
    -------
    float

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(0.0, 1.0, 1e-3)
    >>> round(d_rms(np.sin(2 * np.pi * t), 1e-3), 4)            # 2 pi / sqrt(2)
    4.4429
    """
    if derivative is not None:
        values = _samples(derivative, "derivative")
        if values.size != np.size(signal):
            raise ValueError(f"derivative: has {values.size} samples, the signal {np.size(signal)}")
        return rms(values)
    values = _samples(signal)
    if values.size < 3:
        raise ValueError(f"signal: need at least 3 samples to differentiate, got {values.size}")
    return rms(np.gradient(values, _positive(dt, "dt"), edge_order=2))


def welch_psd(signal, dt: float, segment: float) -> tuple[np.ndarray, np.ndarray]:
    """One-sided PSD by Welch's method: ``(frequency in Hz, density in unit^2/Hz)``.

    ``scipy.signal.welch`` with a Hann window, half overlap and each segment's mean
    removed, on segments of ``segment`` seconds (``1 / segment`` Hz resolution), or the
    whole signal where it is shorter, and at least 8 samples. The one Welch estimate of
    the package: the report's PSD figures and the chattering share of the sliding-mode
    laws use it.

    Examples
    --------
    >>> t = np.arange(0.0, 8.0, 1e-3)
    >>> frequency, density = welch_psd(np.sin(2 * np.pi * 5.0 * t), 1e-3, 4.0)
    >>> float(frequency[density.argmax()]), float(frequency[1])
    (5.0, 0.25)
    """
    import scipy.signal  # not at start-up: the command line's --help stays fast

    values = _samples(signal)
    length = min(values.size, max(8, int(round(segment / _positive(dt, "dt")))))
    return scipy.signal.welch(values, fs=1.0 / dt, nperseg=length)


def _positive(value: float, name: str) -> float:
    value = float(value)
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"{name}: expected a positive number, got {value}")
    return value


#: The keys of the indices of one signal, in the order of seed 001's tables.
INDEX_NAMES = ("rms", "max", "d_rms")
#: The ISO 2631-1 figures :func:`comfort` gives of a comfort signal, in column order.
COMFORT_INDEX_NAMES = ("a_w", "vdv", "mtvv", "crest_factor", "band")
#: Those of them that are numbers (the band is a word).
COMFORT_NUMBER_NAMES = tuple(name for name in COMFORT_INDEX_NAMES if name != "band")


def signal_indices(signals: Mapping[str, object], dt: float,
                   derivatives: Mapping[str, object] | None = None) -> dict[str, dict[str, float]]:
    """Rms, max and d_rms of each named signal.

    Parameters
    ----------
    signals : mapping of str to array_like
        Named signals on the same uniform grid.
    dt : float
        Sample time, s.
    derivatives : mapping of str to array_like, optional
        The time derivative of some of the signals, by the same names (see
        :func:`d_rms`); the others are differentiated numerically.

    Returns
    -------
    dict
        ``{name: {"rms": ..., "max": ..., "d_rms": ...}}``.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(0.0, 1.0, 1e-3)
    >>> found = signal_indices({"x": np.sin(2 * np.pi * t)}, 1e-3, {"x": 2 * np.pi * np.cos(2 * np.pi * t)})
    >>> {key: round(value, 4) for key, value in found["x"].items()}
    {'rms': 0.7071, 'max': 1.0, 'd_rms': 4.4429}
    """
    derivatives = dict(derivatives or {})
    unknown = sorted(set(derivatives) - set(signals))
    if unknown:
        raise ValueError(f"derivatives given for signals that are not there: {', '.join(unknown)}")
    return {name: {"rms": rms(signal), "max": peak(signal),
                   "d_rms": d_rms(signal, dt, derivatives.get(name))}
            for name, signal in signals.items()}


def index_ratios(indices: Mapping[str, Mapping[str, float]],
                 baseline: Mapping[str, Mapping[str, float]]) -> dict[str, dict[str, float]]:
    """Each index divided by the same index of a baseline (seed 001's tables).

    Parameters
    ----------
    indices, baseline : mapping
        As returned by :func:`signal_indices`; every signal and index of
        ``indices`` must be in ``baseline``, and non-zero there.

    Returns
    -------
    dict
        ``{name: {"rms": ratio, "max": ratio, "d_rms": ratio}}``.

    Examples
    --------
    >>> index_ratios({"x": {"rms": 1.0, "max": 3.0}}, {"x": {"rms": 2.0, "max": 4.0}})
    {'x': {'rms': 0.5, 'max': 0.75}}
    """
    ratios: dict[str, dict[str, float]] = {}
    for name, values in indices.items():
        if name not in baseline:
            raise ValueError(f"signal {name!r} is not in the baseline")
        ratios[name] = {}
        for key, value in values.items():
            reference = baseline[name].get(key)
            if reference is None:
                raise ValueError(f"signal {name!r}: index {key!r} is not in the baseline")
            if reference == 0:
                raise ValueError(f"signal {name!r}: the baseline's {key!r} is zero, no ratio")
            ratios[name][key] = float(value) / float(reference)
    return ratios


# ---------------------------------------------------------------------------------------------
# Road holding, packaging, energy
# ---------------------------------------------------------------------------------------------

def dynamic_tyre_load(tyre_deflection, tyre_stiffness: float, tyre_damping: float = 0.0,
                      dt: float | None = None, tyre_deflection_velocity=None) -> np.ndarray:
    """Variation of the tyre's contact force around the static wheel load, N.

    With the tyre deflection ``d`` measured from static equilibrium (wheel minus
    road, positive when the tyre extends, see ``docs/conventions.md``), the road
    pushes the wheel up with ``F_static - k_t d - c_t ddot``; the dynamic load is
    ``-(k_t d + c_t ddot)``, positive when the wheel presses harder on the road.
    The linear tyre model lets the force go below zero; the wheel leaves the road
    wherever the dynamic load is below ``-F_static``.

    Parameters
    ----------
    tyre_deflection : array_like
        Tyre deflection from static equilibrium, m.
    tyre_stiffness : float
        k_t, N/m.
    tyre_damping : float, optional
        c_t, N s/m (0 in seed 001).
    dt : float, optional
        Sample time, s; needed only to differentiate the deflection numerically
        (as :func:`d_rms` does) when the damping is non-zero and
        ``tyre_deflection_velocity`` is not given.
    tyre_deflection_velocity : array_like, optional
        Its time derivative, m/s, when the model provides it.

    Returns
    -------
    numpy.ndarray
        The dynamic tyre load, N.

    Examples
    --------
    >>> dynamic_tyre_load([0.0, -0.001, 0.002], 250e3)
    array([  -0.,  250., -500.])
    """
    deflection = _samples(tyre_deflection, "tyre_deflection")
    load = -float(tyre_stiffness) * deflection
    if tyre_damping:
        if tyre_deflection_velocity is not None:
            velocity = _samples(tyre_deflection_velocity, "tyre_deflection_velocity")
        elif dt is None:
            raise ValueError("tyre damping is non-zero: give dt or tyre_deflection_velocity")
        else:
            velocity = np.gradient(deflection, _positive(dt, "dt"), edge_order=2)
        load = load - float(tyre_damping) * velocity
    return load


def dynamic_load_coefficient(dynamic_load, static_load: float) -> float:
    """Rms of the dynamic tyre load over the static wheel load (Sweatman's DLC).

    Parameters
    ----------
    dynamic_load : array_like
        From :func:`dynamic_tyre_load`, N.
    static_load : float
        The corner's static wheel load (its share of the weight), N.

    Examples
    --------
    >>> dynamic_load_coefficient([300.0, -300.0], 3000.0)
    0.1
    """
    return rms(dynamic_load) / _positive(static_load, "static_load")


def suspension_working_space(suspension_deflection) -> float:
    """Suspension working space: the peak-to-peak range of the deflection, m.

    ``max(d) - min(d)``: the stroke the suspension used, which is what must fit
    between the bump stops. The largest excursion from static, ``max |d|``, is
    :func:`peak` of the same signal.

    Examples
    --------
    >>> suspension_working_space([0.01, -0.03, 0.02])
    0.05
    """
    deflection = _samples(suspension_deflection, "suspension_deflection")
    return float(np.max(deflection) - np.min(deflection))


def damper_power(force, stroke_velocity) -> float:
    """Mean power a damper takes from the suspension, ``mean(force * velocity)``, W.

    With the project's signs (the damper's force positive in tension, the stroke
    velocity positive in extension) a dissipative damper gives a positive mean.

    Examples
    --------
    >>> damper_power([100.0, -100.0], [0.5, -0.5])
    50.0
    """
    force = _samples(force, "force")
    velocity = _samples(stroke_velocity, "stroke_velocity")
    if force.size != velocity.size:
        raise ValueError(f"force has {force.size} samples, stroke_velocity {velocity.size}")
    return float(np.mean(force * velocity))


# ---------------------------------------------------------------------------------------------
# The time grid
# ---------------------------------------------------------------------------------------------

class GridError(ValueError):
    """A time vector that is not a uniform, increasing grid; ``index`` is the first bad sample."""

    def __init__(self, message: str, index: int):
        super().__init__(message)
        self.index = index


#: The settling band of :func:`settling_time`: a fraction of the signal's peak.
SETTLING_BAND = 0.02


def settling_time(signal, dt: float, band: float = SETTLING_BAND) -> float:
    """The time from the start of the record after which ``|signal|`` stays within ``band``
    times its peak (s): the 2 % settling time of a transient about 0, as after a bump.

    0 for a signal that is zero throughout; the record's length where it never settles
    (its last sample is outside the band), so a stationary response reads as unsettled.

    Examples
    --------
    >>> t = np.arange(0.0, 10.0, 0.01)
    >>> round(settling_time(np.exp(-t) * np.cos(10 * t), 0.01), 2)  # its envelope is 0.02 at 3.91 s
    3.82
    """
    values = np.abs(_samples(signal))
    top = values.max() if values.size else 0.0
    if top == 0:
        return 0.0
    outside = np.flatnonzero(values > band * top)
    return float((outside[-1] + 1) * _positive(dt, "dt"))


def high_command_fraction(command, command_max: float) -> float:
    """The fraction of the samples at which ``command`` is at its highest, ``command_max``.

    >>> high_command_fraction([0.0, 2.5, 2.5, 1.0], 2.5)
    0.5
    """
    values = _samples(command, "command")
    return float(np.mean(values >= command_max)) if values.size else 0.0


def uniform_sample_time(time, rtol: float = 0.01) -> float:
    """The step of a uniform, increasing time grid.

    The step is ``(time[-1] - time[0]) / (n - 1)``; every sample must lie within
    ``rtol * dt`` of its grid point ``time[0] + k dt``, which accepts times printed
    with a few digits and rejects a missing or repeated sample.

    Parameters
    ----------
    time : array_like
        At least two times, s.
    rtol : float, optional
        Allowed distance from the grid, as a fraction of the step.

    Returns
    -------
    float
        The sample time, s.

    Raises
    ------
    GridError
        Naming the first sample (``.index``) that is not after its predecessor or
        not on the grid.

    Examples
    --------
    >>> uniform_sample_time([0.0, 0.1, 0.2, 0.3])
    0.1
    >>> uniform_sample_time([0.0, 0.1, 0.3, 0.4])
    Traceback (most recent call last):
    ...
    mrcontrol.indices.GridError: time[1] = 0.1 is 0.033 off the uniform grid of step 0.133 (tolerance 0.00133)
    """
    time = _samples(time, "time")
    if time.size < 2:
        raise GridError("time: need at least two samples", 0)
    steps = np.diff(time)
    if np.any(steps <= 0):
        index = int(np.argmax(steps <= 0)) + 1
        raise GridError(f"time[{index}] = {time[index]:.6g} is not after time[{index - 1}] = "
                        f"{time[index - 1]:.6g}", index)
    dt = (time[-1] - time[0]) / (time.size - 1)
    off = np.abs(time - (time[0] + dt * np.arange(time.size)))
    if np.any(off > rtol * dt):
        index = int(np.argmax(off > rtol * dt))
        raise GridError(f"time[{index}] = {time[index]:.6g} is {off[index]:.3g} off the uniform grid of "
                        f"step {dt:.3g} (tolerance {rtol * dt:.3g})", index)
    return float(dt)


# ---------------------------------------------------------------------------------------------
# ISO 2631-1 frequency weightings
# ---------------------------------------------------------------------------------------------

#: ISO 2631-1:1997 Annex A, Table A.2: corner frequencies (Hz) and quality factors of the
#: weightings. ``Wk``: vertical (z) on the seat, standing or lying, for health, comfort and
#: perception; ``Wd``: horizontal (x, y). ``Wd`` has no upward step (f5, f6 absent).
ISO2631_WEIGHTINGS: dict[str, dict[str, float]] = {
    "Wk": {"f1": 0.4, "f2": 100.0, "f3": 12.5, "f4": 12.5, "Q4": 0.63,
           "f5": 2.37, "Q5": 0.91, "f6": 3.35, "Q6": 0.91},
    "Wd": {"f1": 0.4, "f2": 100.0, "f3": 2.0, "f4": 2.0, "Q4": 0.63},
}


def _weighting_sections(weighting: str) -> list[tuple[np.ndarray, np.ndarray]]:
    """The factors of ISO 2631-1 Eq. (A.1)-(A.4) as (numerator, denominator) in ``s``.

    With ``w_i = 2 pi f_i``:

    - band-limiting high-pass ``s^2 / (s^2 + sqrt(2) w1 s + w1^2)``;
    - band-limiting low-pass ``w2^2 / (s^2 + sqrt(2) w2 s + w2^2)``;
    - acceleration-velocity transition
      ``(1 + s/w3) / (1 + s/(Q4 w4) + (s/w4)^2) = (w4^2/w3) (s + w3) / (s^2 + w4/Q4 s + w4^2)``;
    - upward step ``(w5/w6)^2 (1 + s/(Q5 w5) + (s/w5)^2) / (1 + s/(Q6 w6) + (s/w6)^2)
      = (s^2 + w5/Q5 s + w5^2) / (s^2 + w6/Q6 s + w6^2)``.
    """
    try:
        p = ISO2631_WEIGHTINGS[weighting]
    except KeyError:
        raise ValueError(f"weighting {weighting!r}: expected one of {', '.join(ISO2631_WEIGHTINGS)}") from None
    w = {key: 2 * math.pi * value for key, value in p.items() if key.startswith("f")}
    sections = [
        (np.array([1.0, 0.0, 0.0]), np.array([1.0, math.sqrt(2) * w["f1"], w["f1"] ** 2])),
        (np.array([w["f2"] ** 2]), np.array([1.0, math.sqrt(2) * w["f2"], w["f2"] ** 2])),
        (w["f4"] ** 2 / w["f3"] * np.array([1.0, w["f3"]]),
         np.array([1.0, w["f4"] / p["Q4"], w["f4"] ** 2])),
    ]
    if "f5" in w:
        sections.append((np.array([1.0, w["f5"] / p["Q5"], w["f5"] ** 2]),
                         np.array([1.0, w["f6"] / p["Q6"], w["f6"] ** 2])))
    return sections


def weighting_filter(weighting: str = "Wk"):
    """An ISO 2631-1 frequency weighting as a continuous-time transfer function.

    Parameters
    ----------
    weighting : {"Wk", "Wd"}
        ``Wk`` vertical, ``Wd`` horizontal (ISO 2631-1:1997, Annex A).

    Returns
    -------
    scipy.signal.TransferFunction
        Of order 8 (``Wk``) or 6 (``Wd``), in ``s`` (rad/s). For python-control:
        ``control.tf(H.num, H.den)``.

    Examples
    --------
    >>> H = weighting_filter("Wk")
    >>> len(H.den) - 1, len(H.num) - 1
    (8, 5)
    """
    num, den = np.array([1.0]), np.array([1.0])
    for section_num, section_den in _weighting_sections(weighting):
        num, den = np.polymul(num, section_num), np.polymul(den, section_den)
    import scipy.signal  # here, not at import: the command line starts fast

    return scipy.signal.TransferFunction(num, den)


def _weighting_response(weighting: str, frequency) -> np.ndarray:
    """Complex response ``W(j 2 pi f)``, evaluated section by section."""
    s = 2j * np.pi * np.asarray(frequency, dtype=float)
    response = np.ones_like(s)
    for num, den in _weighting_sections(weighting):
        response = response * np.polyval(num, s) / np.polyval(den, s)
    return response


def weighting_gain(weighting: str, frequency) -> np.ndarray | float:
    """Gain ``|W(j 2 pi f)|`` of an ISO 2631-1 weighting at frequencies in Hz.

    Examples
    --------
    >>> round(float(weighting_gain("Wk", 1.0)), 3), round(float(weighting_gain("Wd", 1.0)), 3)
    (0.482, 1.011)
    """
    gain = np.abs(_weighting_response(weighting, frequency))
    return float(gain) if gain.ndim == 0 else gain


#: The weighted impulse response is taken to have died out when its slowest pole has decayed
#: by this factor; the frequency-domain filter pads the signal with that many seconds of zeros.
_SETTLING = 1e-9


def frequency_weighted(acceleration, dt: float, weighting: str = "Wk") -> np.ndarray:
    """The acceleration as seen through an ISO 2631-1 weighting filter.

    The analog filter is applied in the frequency domain: the signal is padded with
    zeros for as long as the filter's impulse response takes to decay by 1e-9 (its
    slowest pole, 0.4 Hz high-pass: about 12 s), transformed by FFT, multiplied by
    ``W(j 2 pi f)`` at every frequency bin, and transformed back. This is the
    linear convolution with the analog filter at rest before ``t = 0``: gain and
    phase are those of the analog filter at every frequency below Nyquist, with no
    frequency warping and no dependence on the sample rate (measured in
    ``docs/indices.md``). The signal is used as given: a constant offset (gravity)
    is a step at ``t = 0`` whose transient the high-pass then removes.

    Parameters
    ----------
    acceleration : array_like
        Samples on a uniform grid, m/s^2.
    dt : float
        Sample time, s.
    weighting : {"Wk", "Wd"}
        The weighting.

    Returns
    -------
    numpy.ndarray
        The weighted acceleration, m/s^2, same length.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(0.0, 30.0, 1e-2)
    >>> weighted = frequency_weighted(np.sin(2 * np.pi * 1.0 * t), 1e-2, "Wk")
    >>> round(float(rms(weighted[t >= 15.0]) * np.sqrt(2)), 3)      # |Wk(1 Hz)|
    0.482
    """
    values = _samples(acceleration, "acceleration")
    dt = _positive(dt, "dt")
    slowest = min(-pole.real for pole in weighting_filter(weighting).poles)
    padding = math.ceil(-math.log(_SETTLING) / slowest / dt)
    import scipy.fft

    length = scipy.fft.next_fast_len(values.size + padding, real=True)
    spectrum = scipy.fft.rfft(values, length)
    spectrum *= _weighting_response(weighting, scipy.fft.rfftfreq(length, dt))
    return scipy.fft.irfft(spectrum, length)[: values.size]


# ---------------------------------------------------------------------------------------------
# ISO 2631-1 indices of a weighted signal
# ---------------------------------------------------------------------------------------------

def vibration_dose_value(weighted, dt: float) -> float:
    """Fourth-power vibration dose value, ``(integral a_w^4 dt)^(1/4)``, m/s^1.75.

    ISO 2631-1:1997, Eq. (8); the integral is the rectangle rule over the record.

    Examples
    --------
    >>> round(vibration_dose_value([1.0] * 100, 0.01), 6)      # (1 m^4/s^8 * 1 s)^(1/4)
    1.0
    """
    values = _samples(weighted, "weighted")
    return float(np.sum(values**4) * _positive(dt, "dt")) ** 0.25


def running_rms(weighted, dt: float, integration_time: float = 1.0) -> np.ndarray:
    """Running rms with linear integration, ISO 2631-1:1997 Eq. (6).

    ``a_w(t0) = [1/tau * integral_{t0 - tau}^{t0} a_w^2(t) dt]^(1/2)`` at every
    sample ``t0``, with ``tau`` rounded to a whole number of samples and the signal
    taken as zero before the record starts (an instrument switched on at
    ``t = 0``). The standard also allows exponential averaging (its Eq. 7); the
    linear form is used here.

    Parameters
    ----------
    weighted : array_like
        Frequency-weighted acceleration, m/s^2.
    dt : float
        Sample time, s.
    integration_time : float, optional
        tau, s; the standard recommends 1 s for the MTVV.

    Returns
    -------
    numpy.ndarray
        The running rms at each sample, m/s^2.

    Examples
    --------
    >>> running_rms([2.0, 2.0, 2.0, 2.0], 0.5, 1.0)
    array([1.41421356, 2.        , 2.        , 2.        ])
    """
    values = _samples(weighted, "weighted")
    window = max(1, round(_positive(integration_time, "integration_time") / _positive(dt, "dt")))
    energy = np.concatenate(([0.0], np.cumsum(values**2)))      # energy[k]: the first k samples
    end = np.arange(1, energy.size)
    in_window = energy[end] - energy[np.maximum(end - window, 0)]
    return np.sqrt(np.maximum(in_window, 0.0) / window)


def mtvv(weighted, dt: float, integration_time: float = 1.0) -> float:
    """Maximum transient vibration value: the largest :func:`running_rms`, m/s^2.

    ISO 2631-1:1997 Eq. (7), with the linear running average and ``tau = 1 s``.

    Examples
    --------
    >>> mtvv([0.0, 0.0, 3.0, 0.0], 0.25, 0.5)
    2.1213203435596424
    """
    return float(np.max(running_rms(weighted, dt, integration_time)))


def crest_factor(weighted) -> float:
    """Peak of the weighted acceleration over its rms (ISO 2631-1:1997, 6.2.1).

    NaN for a signal that is zero throughout.

    Examples
    --------
    >>> crest_factor([1.0, -1.0, 1.0, -1.0])
    1.0
    """
    level = rms(weighted)
    return peak(weighted) / level if level > 0 else math.nan


#: ISO 2631-1:1997 Annex C.2.3: likely reactions to a weighted rms acceleration (m/s^2) in
#: public transport, as (name, lower, upper). The bands overlap; each is taken half-open,
#: ``lower <= a_w < upper``.
COMFORT_BANDS: tuple[tuple[str, float, float], ...] = (
    ("not uncomfortable", 0.0, 0.315),
    ("a little uncomfortable", 0.315, 0.63),
    ("fairly uncomfortable", 0.5, 1.0),
    ("uncomfortable", 0.8, 1.6),
    ("very uncomfortable", 1.25, 2.5),
    ("extremely uncomfortable", 2.0, math.inf),
)


def comfort_bands(a_w: float) -> tuple[str, ...]:
    """Every band of :data:`COMFORT_BANDS` that holds ``a_w``: one, or two in an overlap.

    Examples
    --------
    >>> comfort_bands(0.2), comfort_bands(0.55)
    (('not uncomfortable',), ('a little uncomfortable', 'fairly uncomfortable'))
    """
    a_w = float(a_w)
    if not (math.isfinite(a_w) and a_w >= 0):
        raise ValueError(f"a_w: expected a non-negative number, got {a_w}")
    return tuple(name for name, lower, upper in COMFORT_BANDS if lower <= a_w < upper)


def comfort_band(a_w: float) -> str:
    """The reaction band of ``a_w`` as one string; in an overlap both names, joined by " / ".

    Examples
    --------
    >>> comfort_band(0.9)
    'fairly uncomfortable / uncomfortable'
    """
    return " / ".join(comfort_bands(a_w))


def comfort(acceleration, dt: float, weighting: str = "Wk",
            integration_time: float = 1.0) -> dict[str, float | str]:
    """ISO 2631-1 comfort figures of an acceleration record.

    Parameters
    ----------
    acceleration : array_like
        Unweighted acceleration on a uniform grid, m/s^2 (for ``Wk`` the vertical
        acceleration at the seat or the floor).
    dt : float
        Sample time, s.
    weighting : {"Wk", "Wd"}
        The frequency weighting.
    integration_time : float, optional
        The running-rms time of the MTVV, s.

    Returns
    -------
    dict
        ``a_w`` (weighted rms, m/s^2), ``vdv`` (m/s^1.75), ``mtvv`` (m/s^2),
        ``crest_factor``, ``band`` (:func:`comfort_band` of ``a_w``),
        ``weighting`` and ``duration`` (``n * dt``, s).
    """
    with np.errstate(over="ignore", invalid="ignore"):
        weighted = frequency_weighted(acceleration, dt, weighting)
        figures = (rms(weighted), vibration_dose_value(weighted, dt), mtvv(weighted, dt, integration_time),
                   crest_factor(weighted))
    if not all(math.isfinite(value) for value in figures[:3]):
        from .errors import UserError

        raise UserError(f"the comfort figures overflow (a_w {figures[0]:.3g}, VDV {figures[1]:.3g} m/s^1.75): "
                        f"expected an acceleration in m/s^2 whose fourth power is a finite double "
                        f"(largest |sample| {float(np.max(np.abs(acceleration))):.3g})")
    a_w = figures[0]
    return {
        "weighting": weighting,
        "duration": weighted.size * dt,
        "a_w": a_w,
        "vdv": figures[1],
        "mtvv": figures[2],
        "crest_factor": figures[3],
        "band": comfort_band(a_w),
    }


#: a record shorter than this many periods of the weighting's band-limiting high pass
#: (f1 = 0.4 Hz: 2.5 s) has not seen the band's lowest frequency once
LOWEST_PERIODS = 1.0


def comfort_warnings(samples: int, dt: float, weighting: str = "Wk", integration_time: float = 1.0) -> list[str]:
    """What makes the comfort figures of a record of ``samples`` at ``dt`` doubtful.

    - sampled too slowly for the weighting's band: below twice its band-limiting low pass
      ``f2`` (ISO 2631-1:1997 Table A.2: 100 Hz, so 200 Hz), frequencies of the band are
      lost or aliased (Nyquist);
    - shorter than the running-rms window of the MTVV (``integration_time``, 1 s,
      ISO 2631-1 6.3.1) or than one period of the band-limiting high pass ``f1``
      (0.4 Hz: 2.5 s): the MTVV or the weighted rms is not what the standard means.

    Examples
    --------
    >>> comfort_warnings(10000, 1e-3)
    []
    >>> comfort_warnings(17, 1e-3)[0]
    'the record is 0.017 s long, shorter than the 1 s running-rms window of the MTVV (ISO 2631-1 6.3.1)'
    >>> print(comfort_warnings(40, 1.0)[0])
    sampled at 1 Hz, below 200 Hz (twice the 100 Hz upper band limit f2 of Wk, ISO 2631-1 Table A.2):
    the weighting band is not resolved
    """
    corners = ISO2631_WEIGHTINGS[weighting]
    rate, duration = 1.0 / dt, samples * dt
    warnings = []
    if rate < 2 * corners["f2"]:
        warnings.append(f"sampled at {rate:.4g} Hz, below {2 * corners['f2']:g} Hz (twice the {corners['f2']:g} Hz "
                        f"upper band limit f2 of {weighting}, ISO 2631-1 Table A.2): the weighting band is not "
                        f"resolved")
    if duration < integration_time:
        warnings.append(f"the record is {duration:.4g} s long, shorter than the {integration_time:g} s running-rms "
                        f"window of the MTVV (ISO 2631-1 6.3.1)")
    elif duration < LOWEST_PERIODS / corners["f1"]:
        warnings.append(f"the record is {duration:.4g} s long, shorter than one period ({1 / corners['f1']:g} s) of "
                        f"the {corners['f1']:g} Hz lower band limit f1 of {weighting} (ISO 2631-1 Table A.2)")
    return warnings
