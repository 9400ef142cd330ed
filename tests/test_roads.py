"""Roads and disturbances: spectra, exact formulas, delays, CSV files and the ``road`` command.

Reference values and where they come from:
- seed 001 = Stutz & Rochinha (2011): Eq. 40 (shaping-filter PSD), Eq. 44 (noise intensity),
  Eq. 45 (rear = front delayed by (a1 + a2) / v), Eq. 57 (half-sine bump), the paved and
  asphalt roads of its numerical analysis;
- seed 004 = Ajayi et al.: Eqs. 34-35 and Table 3 (C_r, w);
- ISO 8608:2016, the table of road classes (Gd(n0) at n0 = 0.1 cycles/m);
- seed 000: Eq. 3.10 (deterministic road), Eq. 2.8 (engine unbalance).

PSD tolerance: Welch's estimate averaged over K half-overlapping Hann segments and the M
frequency bins of an octave has, for a Gaussian process, a relative standard error of about
1 / sqrt(K M); each octave's mean ratio to the target must be within 3 / sqrt(K M) of 1.
(The random-phase realisations fluctuate about half as much: measured in docs/roads.md.)
"""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
import scipy.integrate
import scipy.signal

from mrcontrol import roads
from mrcontrol.cli import main
from mrcontrol.errors import UserError
from mrcontrol.params import ParameterError, Section

SPEED = 20.0  # m/s, seed 001
WHEELBASE = 2.52  # m, seed 001: a1 + a2 = 1.30 + 1.22

# -- spectra --------------------------------------------------------------------------------
FS, DURATION, SEGMENT = 400.0, 600.0, 8192
OCTAVES = [(0.5 * 2 ** k, 0.5 * 2 ** (k + 1)) for k in range(8)]  # 0.5 .. 128 Hz


def printed_001(road, f):
    """Eq. 40 of seed 001 as printed (two-sided, per rad/s), made one-sided per Hz: x 2 x 2 pi."""
    w = 2 * math.pi * f
    av = road.coefficient * SPEED
    return 4 * math.pi * road.variance * av / (math.pi * (av ** 2 + w ** 2))


def eq35_004(road, f):
    """Eq. 35 of seed 004 with v in m/s: C_r v^(w - 1) / f^w (one-sided, m^2/Hz)."""
    return road.roughness * SPEED ** (road.waviness - 1) / f ** road.waviness


def iso8608(road_class, f):
    """ISO 8608:2016: Gd(n) = Gd(n0) (n / 0.1)^-2 at n = f / v, divided by v."""
    gd0 = {"A": 16e-6, "B": 64e-6, "C": 256e-6, "D": 1024e-6, "E": 4096e-6, "F": 16384e-6,
           "G": 65536e-6, "H": 262144e-6}[road_class]
    return gd0 * (f / SPEED / 0.1) ** -2 / SPEED


CASES = [
    ("paved (seed 001)", roads.PAVED, lambda f: printed_001(roads.PAVED, f)),
    ("asphalt (seed 001)", roads.ASPHALT, lambda f: printed_001(roads.ASPHALT, f)),
    ("ISO 8608 class C", roads.ISO8608Road("C"), lambda f: iso8608("C", f)),
    ("gravel (seed 004)", roads.GRAVEL, lambda f: eq35_004(roads.GRAVEL, f)),
]


@pytest.mark.parametrize("label, road, target", CASES, ids=[case[0] for case in CASES])
def test_psd_of_long_realisation_matches_target(label, road, target):
    time = roads.time_grid(DURATION, FS)
    profile = road.realise(time, speed=SPEED, wheel_delays=(0.0, WHEELBASE / SPEED), seed=11)
    segments = 2 * time.size / SEGMENT - 1
    for row in profile.displacement:
        f, psd = scipy.signal.welch(row, fs=FS, nperseg=SEGMENT)
        for low, high in OCTAVES:
            band = (f >= low) & (f < high)
            ratio = np.mean(psd[band] / target(f[band]))
            tolerance = 3 / math.sqrt(segments * band.sum())
            assert abs(ratio - 1) < tolerance, (label, low, high, ratio, tolerance)


def test_iso8608_class_values():
    # ISO 8608:2016 table: geometric mean Gd(n0) in 1e-6 m^3, classes A..H.
    expected = [16, 64, 256, 1024, 4096, 16384, 65536, 262144]
    assert [round(v * 1e6) for v in roads.ISO8608_CLASSES.values()] == expected
    assert list(roads.ISO8608_CLASSES) == list("ABCDEFGH")
    assert roads.ISO8608Road("D").spatial_psd(0.1) == pytest.approx(1024e-6)


def test_power_law_presets_and_units():
    # seed 004, Table 3: w = 2.1; C_r 4.8e-7 (highway), 4.4e-6 (gravel), 8.1e-6 (suburban).
    assert [r.roughness for r in roads.POWER_LAW_PRESETS.values()] == [4.8e-7, 4.4e-6, 8.1e-6]
    assert all(r.waviness == 2.1 for r in roads.POWER_LAW_PRESETS.values())
    # Eq. 34: C_r is the PSD at n = 1 cycle/m; Eq. 35 is the same spectrum over time frequency.
    assert roads.SUBURBAN.spatial_psd(1.0) == pytest.approx(8.1e-6)
    f = np.array([0.5, 3.0, 40.0])
    assert roads.SUBURBAN.temporal_psd(f, SPEED) == pytest.approx(eq35_004(roads.SUBURBAN, f))


# -- shaping filter -------------------------------------------------------------------------
@pytest.mark.parametrize("road", [roads.PAVED, roads.ASPHALT], ids=["paved", "asphalt"])
def test_shaping_filter_variance_is_sigma2(road):
    sigma2 = road.variance  # seed 001: 3e-4 (paved), 9e-4 (asphalt) m^2
    # Eq. 40 as printed integrates to sigma^2 over -inf < w < inf (two-sided).
    two_sided, _ = scipy.integrate.quad(lambda w: road.printed_psd(w, SPEED), -np.inf, np.inf)
    assert two_sided == pytest.approx(sigma2, rel=1e-8)
    assert road.band_variance((0.0, np.inf)) == pytest.approx(sigma2, rel=1e-8)
    # Stationary variance of zdot = -a v z + xi with E[xi xi'] = 2 sigma^2 a v delta (Eq. 44).
    system = road.shaping_filter(SPEED)
    intensity = road.noise_intensity(SPEED)
    assert intensity == pytest.approx(2 * sigma2 * road.coefficient * SPEED)
    covariance = control.lyap(system.A, intensity * system.B @ system.B.T)
    assert covariance[0, 0] == pytest.approx(sigma2, rel=1e-12)
    # A long realisation: sigma^2 less the documented band losses (< 1 %), within sampling error.
    profile = road.realise(roads.time_grid(DURATION, FS), speed=SPEED, seed=5)
    assert road.band_variance() == pytest.approx(sigma2, rel=0.01)
    assert np.var(profile.displacement) == pytest.approx(sigma2, rel=0.05)


def test_shaping_filter_presets_and_signals():
    # seed 001: paved a = 0.45 1/m, sigma^2 = 3e-4 m^2; asphalt a = 0.15 1/m, sigma^2 = 9e-4 m^2.
    assert (roads.PAVED.coefficient, roads.PAVED.variance) == (0.45, 3e-4)
    assert (roads.ASPHALT.coefficient, roads.ASPHALT.variance) == (0.15, 9e-4)
    system = roads.PAVED.shaping_filter(SPEED, name="rear_road")
    assert system.output_labels == ["rear_road", "rear_road_velocity"]
    assert system.input_labels == ["rear_road_noise"]
    np.testing.assert_allclose(system.C @ [[1.0]] + system.D @ [[0.0]], [[1.0], [-9.0]])


# -- delays, reproducibility, velocity ------------------------------------------------------
def test_rear_wheel_sees_front_delayed():
    time = roads.time_grid(10.0, 500.0)
    step = 1 / 500.0
    whole = 63 * step  # 2.52 m at 20 m/s is 0.126 s = 63 samples
    profile = roads.ISO8608Road("B").realise(time, speed=SPEED, wheel_delays=roads.wheel_delays(2, WHEELBASE, SPEED),
                                             seed=2)
    assert roads.wheel_delays(2, WHEELBASE, SPEED) == pytest.approx((0.0, whole))
    front, rear = profile.displacement
    np.testing.assert_allclose(rear[63:], front[:-63], rtol=0, atol=1e-12 * np.abs(front).max())
    # A lag that is not a whole number of samples is an exact (band-limited) shift too: a
    # third wheel 5 samples behind the second is the second shifted by 5 samples, and on a
    # road of low band (< 20 Hz here) linear interpolation of the front reproduces the rear.
    lag = 0.1234
    road = roads.ISO8608Road("C", band=(0.01, 1.0))
    front, rear, third = road.realise(time, speed=SPEED, wheel_delays=(0.0, lag, lag + 5 * step),
                                      seed=4).displacement
    np.testing.assert_allclose(third[5:], rear[:-5], rtol=0, atol=1e-12 * np.abs(rear).max())
    shifted = np.interp(time[100:] - lag, time, front)
    assert np.max(np.abs(rear[100:] - shifted)) < 0.005 * np.max(np.abs(front))


def test_same_seed_same_road_other_seed_other_road():
    time = roads.time_grid(2.0, 200.0)
    first = roads.GRAVEL.realise(time, speed=SPEED, seed=8).displacement
    np.testing.assert_array_equal(first, roads.GRAVEL.realise(time, speed=SPEED, seed=8).displacement)
    assert not np.allclose(first, roads.GRAVEL.realise(time, speed=SPEED, seed=9).displacement)


@pytest.mark.parametrize("road", [roads.ISO8608Road("C"), roads.PAVED, roads.BUMP_002, roads.DeterministicRoad()],
                         ids=["iso8608", "shaping_filter", "bump", "deterministic_000"])
def test_velocity_is_the_derivative_of_displacement(road):
    time = roads.time_grid(4.0, 2000.0)
    profile = road.realise(time, speed=SPEED, seed=1)
    z, v = profile.displacement[0], profile.velocity[0]
    integrated = z[0] + scipy.integrate.cumulative_trapezoid(v, time, initial=0.0)
    assert np.max(np.abs(integrated - z)) < 0.01 * np.max(np.abs(z))


# -- exact formulas -------------------------------------------------------------------------
def test_bump_001_is_eq57_and_rear_is_delayed():
    time = roads.time_grid(2.0, 1000.0)
    delay = WHEELBASE / SPEED
    profile = roads.BUMP_001.realise(time, speed=SPEED, wheel_delays=(0.0, delay))
    h, w, t0 = 0.1, 0.5, roads.BUMP_001.start  # seed 001, Eq. 57: h_b = 0.1 m, w_b = 0.5 m
    for row, velocity, lag in zip(profile.displacement, profile.velocity, (0.0, delay)):
        t = time - lag
        inside = (t >= t0) & (t <= t0 + w / SPEED)
        np.testing.assert_allclose(row, np.where(inside, h * np.sin(math.pi * SPEED * (t - t0) / w), 0.0),
                                   rtol=0, atol=1e-15)
        expected = np.where(inside, h * math.pi * SPEED / w * np.cos(math.pi * SPEED * (t - t0) / w), 0.0)
        np.testing.assert_allclose(velocity, expected, rtol=0, atol=1e-12)


def test_bump_002_is_one_minus_cos_of_height_008():
    bump = roads.BUMP_002  # seed 002: one bump 0.08 m high (shape and length: project choice)
    time = roads.time_grid(2.0, 1000.0)
    t = time - bump.start
    inside = (t >= 0) & (t <= bump.width / SPEED)
    expected = np.where(inside, 0.04 * (1 - np.cos(2 * math.pi * SPEED * t / bump.width)), 0.0)
    np.testing.assert_allclose(bump.realise(time, speed=SPEED).displacement[0], expected, rtol=0, atol=1e-15)
    assert bump.height == 0.08


def test_deterministic_000_is_eq310_under_both_wheels():
    time = roads.time_grid(20.0, 100.0)
    profile = roads.DeterministicRoad().realise(time, speed=SPEED, wheel_delays=(0.0, WHEELBASE / SPEED))
    p = math.pi
    expected = 0.05 * np.sin(1.5 * p * time) * np.sin(0.15 * p * time) \
        + 0.05 * np.cos(0.6 * p * time) * np.sin(0.3 * p * time)  # seed 000, Eq. 3.10
    np.testing.assert_allclose(profile.displacement, [expected, expected], rtol=0, atol=1e-15)
    delayed = roads.DeterministicRoad(in_phase=False).realise(time, speed=SPEED, wheel_delays=(0.0, 0.5))
    np.testing.assert_allclose(delayed.displacement[1][50:], expected[:-50], rtol=0, atol=1e-15)


# -- CSV ------------------------------------------------------------------------------------
ALL_KINDS = [
    ("shaping_filter", roads.ASPHALT),
    ("iso8608", roads.ISO8608Road("E")),
    ("power_law", roads.SMOOTH_HIGHWAY),
    ("bump", roads.BUMP_001),
    ("deterministic_000", roads.DeterministicRoad()),
]


@pytest.mark.parametrize("kind, road", ALL_KINDS, ids=[k for k, _ in ALL_KINDS])
def test_csv_round_trip(tmp_path, kind, road):
    time = roads.time_grid(3.0, 250.0)
    profile = road.realise(time, speed=SPEED, wheel_delays=roads.wheel_delays(2, WHEELBASE, SPEED), seed=3)
    path = tmp_path / f"{kind}.csv"
    roads.write_csv(profile, path)
    assert path.read_text().splitlines()[0] == "time,front,rear"
    back = roads.read_csv(path)
    np.testing.assert_array_equal(back.time, profile.time)
    np.testing.assert_array_equal(back.displacement, profile.displacement)
    assert back.wheel_names == ("front", "rear")
    again = roads.CsvRoad(path).realise(time, wheel_delays=(0.0, 0.1))
    np.testing.assert_array_equal(again.displacement, profile.displacement)
    # and a third file from the CSV road is the same file
    roads.write_csv(again, tmp_path / "again.csv")
    assert (tmp_path / "again.csv").read_text() == path.read_text()


def test_csv_resampled_linearly_onto_the_grid(tmp_path):
    path = tmp_path / "coarse.csv"
    path.write_text("time,front,rear\n0,0,0\n1,0.1,-0.1\n2,0,0\n")
    profile = roads.CsvRoad(path).realise(np.linspace(0.0, 2.0, 9), wheel_delays=(0.0, 0.1))
    np.testing.assert_allclose(profile.displacement[0], [0, 0.025, 0.05, 0.075, 0.1, 0.075, 0.05, 0.025, 0])
    np.testing.assert_allclose(profile.velocity[0][:3], [0.1, 0.1, 0.1])
    with pytest.raises(UserError, match=r"coarse.csv: covers 0 \.\. 2 s, the simulation needs 0 \.\. 3 s"):
        roads.CsvRoad(path).realise(np.linspace(0.0, 3.0, 4))


@pytest.mark.parametrize("text, wheels, message", [
    (None, 1, r"missing.csv: no such file"),
    ("t,front\n0,0\n1,0\n", 1, r"line 1: first column is 't', expected 'time'"),
    ("time,front\n0,0\n1,0\n", 2, r"line 1: 1 wheel column\(s\) \(front\), expected at least 2"),
    ("time,front,rear\n0,0,0\n1,0,abc\n", 2, r"line 3, column 'rear': expected a number in m, got 'abc'"),
    ("time,front\n0,0\n1,0\n1,0\n", 1, r"line 4, column 'time': 1.0 s does not follow 1.0 s, expected strictly"),
    ("time,front\n0,0\n1\n", 1, r"line 3: 1 values, expected 2"),
    ("time,front\n0,nan\n1,0\n", 1, r"line 2, column 'front': expected a number in m, got 'nan'"),
    ("", 1, r"empty, expected a header row"),
    ("time,front\n0,0\n", 1, r"1 data row\(s\), expected at least 2"),
])
def test_csv_errors_name_file_line_and_column(tmp_path, text, wheels, message):
    path = tmp_path / ("missing.csv" if text is None else "bad.csv")
    if text is not None:
        path.write_text(text)
    with pytest.raises(UserError, match=message) as caught:
        roads.CsvRoad(path).realise(np.linspace(0.0, 1.0, 3), wheel_delays=(0.0,) * wheels)
    assert str(path) in str(caught.value)


# -- design-file tables ---------------------------------------------------------------------
def test_road_from_section_builds_every_kind(tmp_path):
    def build(table):
        return roads.road_from_section(Section(table, tmp_path / "study.toml"))

    assert build({"kind": "shaping_filter", "preset": "asphalt"}) == roads.ASPHALT
    assert build({"kind": "shaping_filter", "coefficient": 0.45, "variance": 3e-4}) == roads.PAVED
    assert build({"kind": "iso8608", "class": "H", "band": [0.05, 5]}) == roads.ISO8608Road("H", band=(0.05, 5.0))
    assert build({"kind": "power_law", "preset": "gravel"}) == roads.GRAVEL
    assert build({"kind": "power_law", "roughness": 1e-6, "waviness": 2.0}) == roads.PowerLawRoad(1e-6, 2.0)
    assert build({"kind": "bump", "preset": "seed_001", "start": 1.0}) == roads.Bump(0.1, 0.5, 1.0)
    assert build({"kind": "bump", "height": {"value": 80, "unit": "mm"}, "width": 5,
                  "shape": "one_minus_cos"}) == roads.BUMP_002
    assert build({"kind": "deterministic_000", "in_phase": False}) == roads.DeterministicRoad(in_phase=False)
    assert build({"kind": "csv", "file": "road.csv"}) == roads.CsvRoad(tmp_path / "road.csv")
    with pytest.raises(ParameterError, match=r"study.toml: unknown key 'heigth'"):
        build({"kind": "bump", "preset": "seed_002", "heigth": 0.1})
    with pytest.raises(ParameterError, match=r"key 'kind': expected one of"):
        build({"kind": "pothole"})
    with pytest.raises(ParameterError, match=r"missing key 'width'"):
        build({"kind": "bump", "height": 0.1})


# -- other disturbances ---------------------------------------------------------------------
def test_engine_forces():
    time = np.linspace(0.0, 0.1, 10001)
    unbalance = roads.EngineUnbalance(mass=0.3, eccentricity=0.02, angular_speed=2 * math.pi * 50)
    # seed 000, Eq. 2.8: m_e e w^2 sin(w t)
    np.testing.assert_allclose(unbalance.force(time), 0.3 * 0.02 * (100 * math.pi) ** 2 * np.sin(100 * math.pi * time))
    for shape in ("half_sine", "rectangular"):
        pulse = roads.EnginePulse(impulse=5.0, duration=0.01, start=0.02, shape=shape)
        force = pulse.force(time)
        assert scipy.integrate.trapezoid(force, time) == pytest.approx(5.0, rel=2e-3)
        assert force.max() == pytest.approx(pulse.peak)
        assert np.all(force[(time < 0.02) | (time > 0.03)] == 0)
    section = Section({"kind": "pulse", "impulse": 5.0, "duration": 0.01}, "study.toml")
    assert roads.engine_force_from_section(section) == roads.EnginePulse(5.0, 0.01)


def test_measurement_noise_is_reproducible_white_and_of_given_std():
    noise = roads.measurement_noise([0.01, 2.0], (200_000, 2), seed=3)
    np.testing.assert_allclose(noise.std(axis=0), [0.01, 2.0], rtol=0.01)
    np.testing.assert_array_equal(noise, roads.measurement_noise([0.01, 2.0], (200_000, 2), seed=3))
    lag_one = np.corrcoef(noise[1:, 1], noise[:-1, 1])[0, 1]
    assert abs(lag_one) < 4 / math.sqrt(noise.shape[0])
    # independent of the road drawn from the same seed
    assert roads.generator(3, 0).standard_normal(5).tolist() != roads.generator(3, 1).standard_normal(5).tolist()


# -- the command ----------------------------------------------------------------------------
def test_cli_writes_the_profile(tmp_path, capsys):
    out = tmp_path / "iso.csv"
    assert main(["road", "iso8608", "--class", "C", "--speed", "25", "--duration", "2", "--sample-rate", "200",
                 "--seed", "4", "--out", str(out)]) == 0
    written = roads.read_csv(out)
    time = roads.time_grid(2.0, 200.0)
    expected = roads.ISO8608Road("C").realise(time, speed=25.0, wheel_delays=(0.0, WHEELBASE / 25.0), seed=4)
    np.testing.assert_array_equal(written.displacement, expected.displacement)
    assert "401 samples x 2 wheels" in capsys.readouterr().out
    out3 = tmp_path / "bump.csv"
    assert main(["road", "bump", "--preset", "seed_001", "--wheels", "3", "--out", str(out3), "--json"]) == 0
    assert out3.read_text().splitlines()[0] == "time,wheel_1,wheel_2,wheel_3"


@pytest.mark.parametrize("arguments, message", [
    (["iso8608", "--class", "Z"], "invalid choice: 'Z'"),
    (["bump", "--height", "0.1"], "missing key 'width'"),
    (["bump", "--preset", "seed_001", "--width", "-1"], "argument --width: expected a positive number"),
    (["shaping_filter", "--preset", "paved", "--speed", "0"], "argument --speed: expected a positive number"),
    (["csv", "--file", "nowhere.csv"], "nowhere.csv: no such file"),
    (["power_law", "--preset", "gravel", "--band", "0", "5"], "key 'band': expected [low, high]"),
    (["deterministic_000", "--wheel-names", "a,b,c"], "--wheel-names: 3 names for 2 wheels"),
])
def test_cli_fails_cleanly(tmp_path, capsys, arguments, message):
    out = tmp_path / "road.csv"
    assert exit_status(["road", *arguments, "--out", str(out)]) == 2
    error = capsys.readouterr().err
    assert message in error and len(error.strip().splitlines()) == 1
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_cli_missing_folder_writes_nothing(tmp_path, capsys):
    assert exit_status(["road", "deterministic_000", "--out", str(tmp_path / "no" / "road.csv")]) == 2
    assert f"--out {tmp_path / 'no' / 'road.csv'}: no folder" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []
    # a folder where a file is meant: the path the user gave is named, not a temporary file (issue 16)
    (tmp_path / "a_folder").mkdir()
    assert exit_status(["road", "deterministic_000", "--out", str(tmp_path / "a_folder")]) == 2
    err = capsys.readouterr().err
    assert f"--out {tmp_path / 'a_folder'}: is a folder" in err and ".part" not in err and len(err.splitlines()) == 1


def exit_status(argv) -> int:
    """The command's exit status, whether it returns it or argparse exits."""
    try:
        return main(argv)
    except SystemExit as leaving:
        return leaving.code


# -- the realisation's power per bin, and the fast CSV path (issue 11) ---------------------------------
@pytest.mark.parametrize("road", [roads.PAVED, roads.ASPHALT, roads.ISO8608Road("C"), roads.GRAVEL,
                                  roads.PowerLawRoad(1e-6, waviness=1.0)])
def test_power_of_a_band_is_the_integral_of_the_psd(road):
    # closed forms against scipy's adaptive quadrature of spatial_psd; the generic Simpson rule too
    edges = [(0.011, 0.02), (0.1, 0.35), (1.0, 9.5)]
    exact = [scipy.integrate.quad(road.spatial_psd, a, b, epsrel=1e-12)[0] for a, b in edges]
    low, high = np.array(edges).T
    assert road.spatial_psd_integral(low, high) == pytest.approx(exact, rel=1e-9)
    assert roads.SpectralRoad.spatial_psd_integral(road, low, high) == pytest.approx(exact, rel=1e-6)


def test_a_short_realisation_carries_the_whole_band_power():
    # each line carries the power of its bin, so over one period the variance is the integral of
    # the PSD over the band, whatever the period (issue 11); 19 999 samples at 1 kHz make a period
    # of 20 000 (a fast FFT length, and 4 periods of the 0.2 Hz band edge of ISO 8608 and the power
    # law at 20 m/s), of which the run is all but one sample
    time = np.arange(19999) * 1e-3
    for road in (roads.PAVED, roads.ASPHALT, roads.ISO8608Road("C"), roads.SUBURBAN):
        z = road.realise(time, speed=20.0, seed=3).displacement[0]
        assert np.mean(z ** 2) == pytest.approx(road.band_variance(), rel=2e-3)


def test_fast_csv_reading_gives_what_the_row_reader_gives(tmp_path, monkeypatch):
    import mrcontrol.fileio as fileio

    time = np.arange(5000) * 1e-3
    path = tmp_path / "road.csv"
    rows = "\n".join(f"{float(t)!r},{math.sin(t)!r},{math.cos(t)!r}" for t in time)
    path.write_text("time,front,rear\n" + rows + "\n\n")
    fast = roads.read_csv(path)
    monkeypatch.setattr(fileio, "_fast_table", lambda text: None)   # the row-by-row path
    slow = roads.read_csv(path)
    np.testing.assert_array_equal(fast.time, slow.time)
    np.testing.assert_array_equal(fast.displacement, slow.displacement)
    np.testing.assert_array_equal(fast.velocity, slow.velocity)
    assert fast.wheel_names == slow.wheel_names == ("front", "rear")
