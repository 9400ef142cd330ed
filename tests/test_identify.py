"""mrcontrol.identify and `mrcontrol identify`: recovery of known dampers from simulated records, bad input.

The synthetic records are simulated with the damper of a parameter file (Lai & Liao's, seed 001 Table 2, and
the Spencer et al. 1997 Bingham set) at 5 kHz, with 1 % force noise (standard deviation 1 % of the clean
force's), and fitted at 1 kHz: the records' own sampling is not the fit's.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from mrcontrol import identify
from mrcontrol.identify.model import with_parameters
from mrcontrol.cli import main
from mrcontrol.dampers import load_damper
from mrcontrol.errors import UserError

ROOT = Path(__file__).resolve().parents[1]
LAI_LIAO = ROOT / "models/dampers/lai_liao2002.toml"
BINGHAM = ROOT / "models/dampers/spencer1997_bingham.toml"
DYKE = ROOT / "data/dyke_mr_damper_white_noise_0-50Hz.csv"
NOISE = 0.01
RATE = 5000.0


def stroke(kind: str, time: np.ndarray, generator) -> tuple[np.ndarray, np.ndarray]:
    """A sine (1.5 cm, 2 Hz) or band-limited white noise (40 sines 0.5-15 Hz, random phases), and its rate."""
    if kind == "sine":
        omega = 2 * np.pi * 2.0
        return 0.015 * np.sin(omega * time), 0.015 * omega * np.cos(omega * time)
    frequencies = np.linspace(0.5, 15.0, 40)
    phases = generator.uniform(0, 2 * np.pi, len(frequencies))
    amplitude = 0.0015 / np.sqrt(len(frequencies) / 2)      # 1.5 mm rms
    angles = 2 * np.pi * np.outer(time, frequencies) + phases
    return (amplitude * np.sin(angles).sum(axis=1),
            (amplitude * 2 * np.pi * frequencies * np.cos(angles)).sum(axis=1))


def synthetic(damper, kind: str, seed: int, duration: float, levels=(0.0, 1.0, 2.0), hold=0.25):
    """A record of ``damper`` under ``stroke(kind)``, the command stepping through ``levels`` every ``hold`` s.

    Returns the record (noisy force) and the noise added.
    """
    generator = np.random.default_rng(seed)
    time = np.arange(int(duration * RATE)) / RATE
    displacement, velocity = stroke(kind, time, generator)
    steps = int(round(duration / hold))
    sequence = generator.permutation(np.tile(levels, steps // len(levels) + 1))[:steps]
    command = sequence[np.minimum((time / hold).astype(int), steps - 1)]
    clean = identify.Record(f"{kind}.csv", time, displacement, velocity, command, np.zeros_like(time))
    force = identify.simulate(damper, clean)
    noise = NOISE * np.std(force) * generator.standard_normal(len(force))
    return dataclasses.replace(clean, force=force + noise), noise


def noise_floor(records, noises, holdout):
    """rms of the noise over std(measured force), on the held-out samples at the fit's rate."""
    held_noise, held_force = [], []
    for record, noise in zip(records, noises):
        factor = int(RATE / identify.FIT_RATE)
        start = identify.holdout_start(record.decimated(factor), holdout)
        held_noise.append(noise[::factor][start:])
        held_force.append(record.force[::factor][start:])
    return float(np.sqrt(np.mean(np.concatenate(held_noise) ** 2)) / np.std(np.concatenate(held_force)))


def test_lai_liao_parameters_recovered_from_sine_and_white_noise_records():
    """Seed 001's damper (Lai & Liao, Table 2): two 8 s records, commands 0, 1 and 2 V, 1 % noise.

    The start is the truth with every fitted value off by a factor 1.4 or 1/1.4 (A, n, x0, force_scale held at
    their values: mrcontrol.identify's docstring says why they cannot be fitted). Identifiable: the parameters
    whose standard error from the Jacobian is under 0.5 % (a 2 % error is then 4 standard errors); on these
    records the accumulator stiffness k1 (2.5 N at 1.5 cm against 1-1.3 N of noise), k0, c1a, c1b and f0 are not,
    and are held to 4 standard errors instead.
    """
    truth = load_damper(LAI_LIAO)
    pairs = [synthetic(truth, "sine", 1, 8.0), synthetic(truth, "noise", 2, 8.0)]
    records = [record for record, _ in pairs]
    values = identify.parameter_values(truth)
    names = identify.FITTED["modified_bouc_wen_voltage"]
    factors = {name: 1.4 if index % 2 == 0 else 1 / 1.4 for index, name in enumerate(names)}
    start = with_parameters(truth, {name: values[name] * factors[name] for name in names})
    result = identify.identify(records, "modified_bouc_wen_voltage", start=start, holdout=0.3)
    fitted = result.parameters
    identifiable = [name for name in names if result.standard_errors[name] < 0.005 * abs(values[name])]
    assert {"c0a", "c0b", "alpha_a", "alpha_b", "beta", "time_constant"} <= set(identifiable)
    for name in identifiable:
        assert fitted[name] == pytest.approx(values[name], rel=0.02), name
    for name in names:
        assert abs(fitted[name] - values[name]) <= 4 * result.standard_errors[name] + 0.005 * abs(values[name]), name
    for name in ("A", "n", "x0", "force_scale"):
        assert fitted[name] == values[name]
    floor = noise_floor(records, [noise for _, noise in pairs], 0.3)
    # 1 % of the whole record's force spread, against the held-out part's spread (not quite the same)
    assert floor == pytest.approx(NOISE, rel=0.2)
    assert floor * 0.9 <= result.evaluation.holdout.nrmse <= floor * 1.1
    assert result.evaluation.fit.nrmse <= NOISE * 1.1
    assert result.substep_check < 0.1 * NOISE


def test_lai_liao_damper_recovered_from_the_default_start_in_its_equivalent_form():
    """The same records fitted from the default start, Spencer et al.'s 1997 parameters (A = 301, force_scale 1).

    The force is the same for ``(alpha, A, gamma, beta)`` and ``(s alpha, A/s, s gamma, s beta)`` (n = 2) and for
    ``force_scale`` 0.2 with every force coefficient, or 1 with each times 0.2 (mrcontrol.identify's docstring):
    with A held at 301, the fit must find Lai & Liao's damper in that form, s = 58/301.
    """
    truth = load_damper(LAI_LIAO)
    pairs = [synthetic(truth, "sine", 1, 8.0), synthetic(truth, "noise", 2, 8.0)]
    result = identify.identify([record for record, _ in pairs], "modified_bouc_wen_voltage")
    values = identify.parameter_values(truth)
    scale = 58.0 / 301.0
    expected = {name: values[name] * values["force_scale"] for name in identify.FORCE_COEFFICIENTS}
    expected.update(alpha_a=expected["alpha_a"] * scale, alpha_b=expected["alpha_b"] * scale,
                    gamma=values["gamma"] * scale, beta=values["beta"] * scale, time_constant=values["time_constant"])
    assert (result.parameters["A"], result.parameters["force_scale"]) == (301.0, 1.0)
    for name in identify.FITTED["modified_bouc_wen_voltage"]:
        error = result.standard_errors[name]
        if error < 0.005 * abs(expected[name]):
            assert result.parameters[name] == pytest.approx(expected[name], rel=0.02), name
        assert abs(result.parameters[name] - expected[name]) <= 4 * error + 0.005 * abs(expected[name]), name
    floor = noise_floor([record for record, _ in pairs], [noise for _, noise in pairs], 0.3)
    assert floor * 0.9 <= result.evaluation.holdout.nrmse <= floor * 1.1


def test_bingham_parameters_recovered():
    """Spencer et al.'s Bingham set, with a field-dependent damping added (c0b): all six parameters within 2 %."""
    truth = dataclasses.replace(load_damper(BINGHAM), c0b=800.0, fca=60.0, smoothing_velocity=0.02)
    pairs = [synthetic(truth, "noise", 3, 6.0, levels=(0.0, 0.75, 1.5, 2.25))]
    values = identify.parameter_values(truth)
    result = identify.identify([pairs[0][0]], "bingham", holdout=0.3)
    for name in identify.FITTED["bingham"]:
        assert result.parameters[name] == pytest.approx(values[name], rel=0.02), name
    floor = noise_floor([pairs[0][0]], [pairs[0][1]], 0.3)
    assert floor * 0.9 <= result.evaluation.holdout.nrmse <= floor * 1.1


def write_csv(path: Path, record: identify.Record, *, displacement_unit_factor=100.0, trailing_comma=True):
    """The record as a CSV in the layout of Dyke's file: t, D in cm, Y, an fs column filled once, F."""
    tail = "," if trailing_comma else ""
    lines = ['"t","D","Y","fs","F"' + tail]
    for index, (t, x, u, f) in enumerate(zip(record.time, record.displacement, record.command, record.force)):
        rate = f"{RATE:g}" if index == 0 else ""
        lines.append(f"{t:.6f},{x * displacement_unit_factor:.8g},{u:g},{rate},{f:.6f}{tail}")
    path.write_text("\n".join(lines) + "\n")


COLUMNS = "time=t,displacement=D:cm,command=Y,force=F"


@pytest.fixture(scope="module")
def bingham_csv(tmp_path_factory):
    truth = load_damper(BINGHAM)
    record, _ = synthetic(truth, "noise", 4, 3.0, levels=(0.0, 1.0, 2.0))
    path = tmp_path_factory.mktemp("records") / "rig.csv"
    write_csv(path, record)
    return path, truth


def test_cli_fits_writes_a_damper_file_that_the_toolbox_reads(bingham_csv, tmp_path, capsys):
    path, truth = bingham_csv
    out = tmp_path / "fitted.toml"
    assert main(["identify", str(path), "--model", "bingham", "--columns", COLUMNS, "--out", str(out),
                 "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert set(result) >= {"model", "parameters", "fit", "holdout", "seconds"}
    assert result["model"] == "bingham" and set(result["fit"]) == {"rmse", "nrmse"}
    assert result["parameters"]["fcb"] == pytest.approx(truth.fcb, rel=0.02)
    damper = load_damper(out)          # the reader of every damper file, unchanged
    assert damper.fcb == pytest.approx(result["parameters"]["fcb"], rel=1e-12)
    text = out.read_text()
    assert str(path) in text and "standard error" in text and "bounds [" in text
    assert main(["damper", str(out), "--amplitude", "0.01", "--frequency", "2", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["results"][0]["force_max"] > 0


def test_cli_plot_and_no_holdout(bingham_csv, tmp_path, capsys):
    path, _ = bingham_csv
    plot = tmp_path / "fit.png"
    assert main(["identify", str(path), str(path), "--model", "bingham", "--columns", COLUMNS, "--holdout", "0",
                 "--plot", str(plot), "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["holdout"] == {"rmse": None, "nrmse": None}        # nothing held out
    assert result["fit"]["nrmse"] < 0.02
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_the_measured_record_reads_in_si():
    columns = identify.parse_columns(COLUMNS, velocity="V:cm/s")
    record = identify.read_record(DYKE, columns, "V")
    assert len(record) == 74068                                  # data/README.md
    assert 1 / record.sample_time == pytest.approx(3004.8, rel=1e-4)         # its fs column
    assert record.displacement.max() == pytest.approx(0.00667, rel=1e-6)   # 0.667 cm, data/README.md
    assert record.force.min() == pytest.approx(-1909.9439)


def bad(tmp_path, rows, header='"t","D","Y","F"'):
    path = tmp_path / "bad.csv"
    path.write_text("\n".join([header, *rows]) + "\n")
    return path


def rows_of(count, command=lambda i: i % 2, force=lambda i: float(i)):
    return [f"{i * 1e-3:.4f},{np.sin(i / 10):.5f},{command(i)},{force(i)}" for i in range(count)]


@pytest.mark.parametrize("case, columns, message", [
    ("few", COLUMNS, "bad.csv: 20 rows of data, expected at least 100 (column 't')"),
    ("few_fitted", COLUMNS, "bad.csv: 21 samples to fit at 200 Hz after the held-out 0.3, expected at least 50"),
    ("constant", COLUMNS, "bad.csv: column 'Y' (command) is constant"),
    ("missing", "time=t,displacement=D:cm,command=Y,force=G", "bad.csv: no column 'G' for force"),
    ("nan", COLUMNS, "bad.csv: line 52, column 'F' (force): expected a finite number, got 'nan'"),
    ("blank", COLUMNS, "bad.csv: line 52, column 'F' (force): expected a finite number, got ''"),
    ("uneven", COLUMNS, "bad.csv: line 102, column 't' (time): expected evenly spaced samples"),
    ("unit", "time=t,displacement=D:furlong,command=Y,force=F",
     "bad.csv: displacement column 'D': unit 'furlong' does not convert to m (expected one of m, cm, mm)"),
    ("command_unit", "time=t,displacement=D:cm,command=Y:A,force=F",
     "bad.csv: command column 'Y': unit 'A' does not convert to V"),
    ("no_force", "time=t,displacement=D:cm,command=Y", "--columns: no column for force"),
])
def test_bad_records_exit_2_with_one_line_naming_file_and_column(tmp_path, capsys, case, columns, message):
    if case == "few":
        rows = rows_of(20)
    elif case == "few_fitted":           # 150 rows at 1 kHz, decimated to 200 Hz by --rate
        rows = rows_of(150)
    elif case == "constant":
        rows = rows_of(200, command=lambda i: 1.5)
    elif case == "uneven":
        rows = rows_of(200)
        rows[100] = rows[100].replace("0.1000", "0.1009", 1)
    elif case in ("nan", "blank"):
        rows = rows_of(200, force=lambda i: ("nan" if case == "nan" else "") if i == 50 else float(i))
    else:
        rows = rows_of(200)
    path = bad(tmp_path, rows)
    out = tmp_path / "fitted.toml"
    rate = ["--rate", "200"] if case == "few_fitted" else []
    status = main(["identify", str(path), "--model", "bingham", "--columns", columns, "--out", str(out), *rate])
    error = capsys.readouterr().err
    assert status == 2
    assert error.count("\n") == 1 and "Traceback" not in error
    assert message in error
    assert not out.exists()


def test_bad_options_exit_2(tmp_path, capsys, bingham_csv):
    path, _ = bingham_csv
    for options, message in ((["--holdout", "1.5"], "--holdout: expected a fraction within 0..0.9"),
                             (["--out", str(tmp_path / "none" / "x.toml")], "x.toml: no folder"),
                             (["--start", str(LAI_LIAO)], "is a 'modified_bouc_wen_voltage' damper")):
        assert main(["identify", str(path), "--model", "bingham", "--columns", COLUMNS, *options]) == 2
        assert message in capsys.readouterr().err


def test_the_library_refuses_a_bingham_fit_from_another_model_naming_the_start():
    # the CLI checks --start against --model; the library's own check names its parameter
    time = np.arange(int(3.0 * RATE)) / RATE
    displacement, velocity = stroke("sine", time, None)
    command = np.where(time < 1.5, 0.0, 1.0)
    record = identify.Record("sine.csv", time, displacement, velocity, command, 1000.0 * velocity)
    with pytest.raises(UserError, match="^start: expected a Bingham damper .* got a 'modified_bouc_wen_voltage'"):
        identify.identify([record], "bingham", start=load_damper(LAI_LIAO))


def test_the_command_line_knows_the_models_and_rate_of_identify():
    from mrcontrol.cli import identify as command

    assert command.MODELS == tuple(identify.FITTED) and command.FIT_RATE == identify.FIT_RATE


def test_parse_columns_rejects_unknown_and_repeated_quantities():
    with pytest.raises(UserError, match="unknown quantity 'speed'"):
        identify.parse_columns(COLUMNS + ",speed=V")
    with pytest.raises(UserError, match="quantity 'time' given twice"):
        identify.parse_columns(COLUMNS + ",time=t2")
    assert identify.parse_columns(COLUMNS)["displacement"].factor == 0.01


def test_simulate_agrees_with_the_cycle_integrator():
    """identify.simulate (Hermite inputs at 1 kHz) against steady_cycle (checked against scipy in test_dampers)."""
    from mrcontrol.dampers import steady_cycle

    damper = load_damper(LAI_LIAO)
    periods, frequency, amplitude = 3, 2.0, 0.01
    cycle = steady_cycle(damper, amplitude, frequency, 0.0, min_periods=periods, max_periods=periods)
    time = np.arange(int(periods / frequency * 1000) + 1) / 1000.0
    omega = 2 * np.pi * frequency
    record = identify.Record("sine", time, amplitude * np.sin(omega * time), amplitude * omega * np.cos(omega * time),
                             np.zeros_like(time), np.zeros_like(time))
    force = identify.simulate(damper, record)
    last = time >= (periods - 1) / frequency - 1e-12
    reference = np.interp(time[last] - (periods - 1) / frequency, cycle.time, cycle.force, period=1 / frequency)
    # agrees to 2.4e-5 of the peak (the cycle has 5356 samples a period, interpolated linearly); allow 1e-4
    assert np.max(np.abs(force[last][:-1] - reference[:-1])) <= 1e-4 * np.max(np.abs(reference))


def test_the_identified_damper_drives_the_quarter_car_design(capsys, tmp_path):
    """designs/identified_quarter.toml: the file identify wrote, on seed 002's quarter car, through simulate."""
    design = ROOT / "designs/identified_quarter.toml"
    assert main(["simulate", str(design), "--duration", "0.3", "--json"]) == 0
    results = json.loads(capsys.readouterr().out)
    designs = results["scenarios"][0]["designs"]
    assert [item["name"] for item in designs] == ["passive", "skyhook", "mpc_mr", "mr_off", "bound_mr"]
    # every MR design has an achieved fraction, its zero the damper at 0 V (bound_mr's fraction_baseline)
    assert all(item["bound"] == "bound_mr" and item["achieved_fraction"] is not None for item in designs)
    assert designs[3]["achieved_fraction"] == 0.0 and designs[4]["achieved_fraction"] == 1.0
    # and the report says which design is the fractions' zero
    assert main(["report", str(design), "--duration", "0.3", "--out", str(tmp_path / "report")]) == 0
    text = (tmp_path / "report" / "report.md").read_text()
    assert "the achieved fraction is (J_mr_off - J) / (J_mr_off - J_bound): 0 for mr_off" in text
    # the MR designs move: their scores differ from the passive car's
    passive, skyhook = (item["indices"]["body_acceleration"]["rms"] for item in designs[:2])
    assert np.isfinite(skyhook) and abs(skyhook / passive - 1) > 1e-3
    assert "mrcontrol identify" in (ROOT / "models/dampers/dyke_identified.toml").read_text()
