"""Validation records, ``mrcontrol damper-score``, ``identify --split``, the block bootstrap (issue 27, items 1, 3, 4).

Reference values, each stated where it is used:

- a damper scored on the record it generated itself: zero error (the same simulation of the same numbers);
- the Bingham model has no state, so its force on a record is a closed form of the record's samples
  (``F = (c0a + c0b u) v + (fca + fcb u) tanh(v / v_s) + f0``, mrcontrol.dampers.BinghamDamper): the error
  of one Bingham file on a record of another is computed here in numpy, apart from the toolbox;
- a record simulated from a known model and scored with another model's file: the rms difference of the
  two models' own simulations (mrcontrol.identify.simulate), which damper-score must give;
- a fitted record given again as ``--validate`` (nothing held out): the fit's own error on it;
- a split: two disjoint sets of samples, every fitted half-cycle below the threshold and every scored one at
  or above it, and a fit that does not change when the force of the scored samples does;
- the block bootstrap of a fit to residuals that are independent gives the standard errors of the Jacobian
  (both estimate the same spread); with residuals correlated over many samples it gives larger ones.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from mrcontrol import identify
from mrcontrol.cli import main
from mrcontrol.dampers import load_damper, load_damper_with_meta
from mrcontrol.study.uncertainty import standard_errors

ROOT = Path(__file__).resolve().parents[1]
LAI_LIAO = ROOT / "models/dampers/lai_liao2002.toml"
SPENCER = ROOT / "models/dampers/spencer1997.toml"
BINGHAM = ROOT / "models/dampers/spencer1997_bingham.toml"
COLUMNS = "time=t,displacement=D,command=Y,force=F"
VELOCITY = "V"


def excitation(rate: float, duration: float, seed: int, levels=(0.0, 1.0, 2.0), hold=0.25):
    """Time, a 0.5-15 Hz multisine stroke (40 tones, random phases, 1.5 mm rms) and its velocity, and a command
    stepping through ``levels`` every ``hold`` s (as tests/test_identify.py's records)."""
    generator = np.random.default_rng(seed)
    time = np.arange(int(round(duration * rate))) / rate
    frequencies = np.linspace(0.5, 15.0, 40)
    phases = generator.uniform(0, 2 * np.pi, len(frequencies))
    amplitude = 0.0015 / np.sqrt(len(frequencies) / 2)
    angles = 2 * np.pi * np.outer(time, frequencies) + phases
    displacement = amplitude * np.sin(angles).sum(axis=1)
    velocity = (amplitude * 2 * np.pi * frequencies * np.cos(angles)).sum(axis=1)
    steps = int(round(duration / hold))
    sequence = generator.permutation(np.tile(levels, steps // len(levels) + 1))[:steps]
    command = sequence[np.minimum((time / hold).astype(int), steps - 1)]
    return time, displacement, velocity, command


def write_record(path: Path, record: identify.Record) -> Path:
    """The record as a CSV in SI, every number written in full (``repr``): read back, it is the same record."""
    lines = ['"t","D","V","Y","F"']
    lines += [",".join(repr(float(value)) for value in row) for row in
              zip(record.time, record.displacement, record.velocity, record.command, record.force)]
    path.write_text("\n".join(lines) + "\n")
    return path


def simulated(damper, rate: float, duration: float, seed: int, noise: float = 0.0, correlation: int = 0,
              levels=(0.0, 1.0, 2.0)) -> identify.Record:
    """A record of ``damper`` under :func:`excitation`, with Gaussian force noise of ``noise`` times the force's
    standard deviation (moving-averaged over ``correlation`` samples: correlated residuals)."""
    time, displacement, velocity, command = excitation(rate, duration, seed, levels)
    clean = identify.Record("rig.csv", time, displacement, velocity, command, np.zeros_like(time))
    force = identify.simulate(damper, clean)
    disturbance = np.random.default_rng(seed + 100).standard_normal(len(force))
    if correlation:
        disturbance = np.convolve(disturbance, np.ones(correlation) / np.sqrt(correlation), mode="same")
    return dataclasses.replace(clean, force=force + noise * np.std(force) * disturbance)


def read_back(path: Path, command_unit: str = "V") -> identify.Record:
    return identify.read_record(path, identify.parse_columns(COLUMNS, VELOCITY), command_unit)


def score_json(capsys, damper, path, *options) -> dict:
    assert main(["damper-score", str(damper), str(path), "--columns", COLUMNS, "--velocity", VELOCITY,
                 "--json", *options]) == 0
    return json.loads(capsys.readouterr().out)


def bingham_file(path: Path, **values) -> Path:
    """A Bingham damper file (SI) with ``values``."""
    lines = ['model = "bingham"', "command_max = 2.25"] + [f"{key} = {value!r}" for key, value in values.items()]
    path.write_text("\n".join(lines) + "\n")
    return path


# -- damper-score ----------------------------------------------------------------------------------------------
def test_a_damper_file_scored_on_the_record_it_generated_gives_zero_error(tmp_path, capsys):
    """Lai & Liao's damper (states y, h, psi) on its own noiseless record at 1 kHz (no decimation): zero error,
    with the initial y - x at rest (the record's own start) or estimated (it must find 0)."""
    record = simulated(load_damper(LAI_LIAO), 1000.0, 3.0, seed=1)
    path = write_record(tmp_path / "own.csv", record)
    # the record as read is the record as simulated: the same numbers, so the same force
    again = read_back(path)
    assert np.array_equal(again.force, record.force) and np.array_equal(again.displacement, record.displacement)
    force_std = float(np.std(record.force))
    rest = score_json(capsys, LAI_LIAO, path, "--initial", "rest")["records"][0]
    assert rest["rmse"] <= 1e-9 * force_std and rest["samples"] == len(record) and rest["rate"] == pytest.approx(1000)
    assert rest["preyield"]["rmse"] <= 1e-9 * force_std and rest["offset"] == 0.0
    estimated = score_json(capsys, LAI_LIAO, path)["records"][0]
    assert estimated["rmse"] <= 1e-6 * force_std
    assert abs(estimated["offset"]) <= 1e-9                           # m


def test_a_bingham_record_scored_with_another_bingham_file_gives_the_closed_form_error(tmp_path, capsys):
    """Bingham A at 5 kHz, scored with Bingham B decimated to 1 kHz (every 5th sample): the error is B's closed
    form minus A's, computed here, over all the kept samples and over those below 2 cm/s."""
    a = {"c0a": 5000.0, "c0b": 800.0, "fca": 60.0, "fcb": 446.7, "f0": -95.0, "smoothing_velocity": 0.02}
    b = {"c0a": 4200.0, "c0b": 1100.0, "fca": 20.0, "fcb": 520.0, "f0": -40.0, "smoothing_velocity": 0.01}
    truth = dataclasses.replace(load_damper(BINGHAM), **a)
    record = simulated(truth, 5000.0, 2.0, seed=2, levels=(0.0, 0.75, 1.5, 2.25))
    path = write_record(tmp_path / "bingham.csv", record)
    result = score_json(capsys, bingham_file(tmp_path / "b.toml", **b), path)["records"][0]

    def force(p, v, u):
        friction = (p["fca"] + p["fcb"] * u) * np.tanh(v / p["smoothing_velocity"])
        return (p["c0a"] + p["c0b"] * u) * v + friction + p["f0"]

    v, u = record.velocity[::5], record.command[::5]
    measured = force(a, v, u)
    assert np.allclose(measured, record.force[::5], rtol=1e-12, atol=1e-9)       # the toolbox's A is the closed form
    error = force(b, v, u) - measured
    slow = np.abs(v) < 0.02
    assert result["samples"] == len(v) == 2000
    assert result["rmse"] == pytest.approx(np.sqrt(np.mean(error ** 2)), rel=1e-9)
    assert result["nrmse"] == pytest.approx(np.sqrt(np.mean(error ** 2)) / np.std(measured), rel=1e-9)
    assert result["preyield"]["rmse"] == pytest.approx(np.sqrt(np.mean(error[slow] ** 2)), rel=1e-9)
    assert result["rmse"] > 50.0                                   # a real difference, not a trivial zero


def test_a_record_of_one_model_scored_with_another_gives_the_difference_of_their_simulations(tmp_path, capsys):
    """Lai & Liao's record (5 kHz, 1 % noise) scored with Spencer et al.'s 1997 file from rest: the rms of
    Spencer's own simulation of the decimated record minus the measured force."""
    record = simulated(load_damper(LAI_LIAO), 5000.0, 2.0, seed=3, noise=0.01)
    path = write_record(tmp_path / "lai.csv", record)
    result = score_json(capsys, SPENCER, path, "--initial", "rest")["records"][0]
    decimated = read_back(path).decimated(5)
    spencer = load_damper(SPENCER)
    expected = identify.simulate(spencer, decimated, identify.substeps_for(spencer, [decimated])) - decimated.force
    assert result["rmse"] == pytest.approx(np.sqrt(np.mean(expected ** 2)), rel=1e-9)
    assert result["substeps"] == identify.substeps_for(spencer, [decimated])


def test_damper_score_prints_a_table_and_refuses_bad_input_in_one_line(tmp_path, capsys):
    record = simulated(load_damper(LAI_LIAO), 1000.0, 1.0, seed=4)
    path = write_record(tmp_path / "rig.csv", record)
    assert main(["damper-score", str(LAI_LIAO), str(path), str(path), "--columns", COLUMNS, "--velocity",
                 VELOCITY]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len([line for line in lines if line.endswith("rig.csv")]) == 2 and "pre-yield rmse [N]" in lines[1]
    for arguments, message in (
            ([str(LAI_LIAO), str(path), "--columns", "time=t,displacement=D,command=Y,force=G"],
             "rig.csv: no column 'G' for force"),
            ([str(tmp_path / "none.toml"), str(path), "--columns", COLUMNS], "none.toml"),
            ([str(LAI_LIAO), str(path), "--columns", COLUMNS, "--split", "band:0"],
             "--split: expected band:HZ with a positive number in Hz, got 'band:0'"),
            ([str(LAI_LIAO), str(path), "--columns", "time=t,displacement=D:furlong,command=Y,force=F"],
             "rig.csv: displacement column 'D': unit 'furlong' does not convert to m")):
        assert main(["damper-score", *arguments]) == 2
        error = capsys.readouterr().err
        assert error.count("\n") == 1 and message in error, error


# -- identify --validate -------------------------------------------------------------------------------------
def test_a_fit_validated_on_its_own_record_scores_its_fit_error(tmp_path, capsys):
    """Nothing held out: the fitted record given again as --validate scores the fit's error on it, for the
    Bingham model (no state) and the modified Bouc-Wen model (its initial y - x estimated again: the fit's)."""
    for damper, model, seed in ((dataclasses.replace(load_damper(BINGHAM), c0b=800.0, fca=60.0), "bingham", 5),
                                (load_damper(LAI_LIAO), "modified_bouc_wen_voltage", 6)):
        path = write_record(tmp_path / f"{model}.csv", simulated(damper, 5000.0, 3.0, seed=seed, noise=0.05))
        other = write_record(tmp_path / f"{model}-other.csv", simulated(damper, 5000.0, 2.0, seed=seed + 10))
        out = tmp_path / f"{model}.toml"
        assert main(["identify", str(path), "--model", model, "--columns", COLUMNS, "--velocity", VELOCITY,
                     "--holdout", "0", "--validate", str(path), "--validate", str(other), "--out", str(out),
                     "--json"]) == 0
        result = json.loads(capsys.readouterr().out)
        own, second = result["validation"]
        assert own["file"] == str(path) and second["file"] == str(other)
        assert own["rmse"] == pytest.approx(result["fit"]["rmse"], rel=1e-6), model
        assert own["nrmse"] == pytest.approx(result["fit"]["nrmse"], rel=1e-6), model
        assert set(own) >= {"file", "rmse", "nrmse", "preyield", "samples", "rate"}
        # the other record is noiseless: its error is the fit's model error alone, well under the 5 % noise
        assert second["nrmse"] < 0.5 * own["nrmse"]
        notes = load_damper_with_meta(out)[1].notes
        validation = [note for note in notes if note.startswith("VALIDATION: ")]
        assert len(validation) == 2 and str(other) in validation[1] and "not fitted" in validation[1]
        assert set(standard_errors(notes)) == set(identify.FITTED[model])     # the FIT lines still read alone
        # the file scores there what identify said, but for damper-score's own RK4 sub-steps (substeps_for the
        # fitted damper, not the fit's): a change of the force well under identify's sub-step tolerance, 1e-3
        again = score_json(capsys, out, other)["records"][0]
        assert abs(again["nrmse"] - second["nrmse"]) <= 1e-4, model


def test_validation_records_are_in_the_text_and_the_plot(tmp_path, capsys):
    damper = dataclasses.replace(load_damper(BINGHAM), c0b=800.0, fca=60.0)
    path = write_record(tmp_path / "fit.csv", simulated(damper, 5000.0, 2.0, seed=7, noise=0.01))
    other = write_record(tmp_path / "check.csv", simulated(damper, 5000.0, 2.0, seed=8, noise=0.01))
    sizes = []
    for extra in ([], ["--validate", str(other)]):
        plot = tmp_path / f"loops{len(extra)}.png"
        assert main(["identify", str(path), "--model", "bingham", "--columns", COLUMNS, "--velocity", VELOCITY,
                     "--plot", str(plot), *extra]) == 0
        text = capsys.readouterr().out
        sizes.append(_png_height(plot))
    assert any(line.split()[0] == "validation" and line.endswith("check.csv (not fitted)") for line in
               text.splitlines())
    assert sizes[1] > sizes[0] * 1.5                  # two more rows: the validation record measured and modelled


def _png_height(path: Path) -> int:
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    return int.from_bytes(data[20:24], "big")


def test_a_validation_record_with_a_bad_column_stops_before_the_fit(tmp_path, capsys):
    damper = dataclasses.replace(load_damper(BINGHAM), c0b=800.0, fca=60.0)
    path = write_record(tmp_path / "fit.csv", simulated(damper, 2000.0, 1.0, seed=9))
    other = tmp_path / "short.csv"
    other.write_text('"t","D","V","Y"\n0,0,0,0\n')
    out = tmp_path / "x.toml"
    assert main(["identify", str(path), "--model", "bingham", "--columns", COLUMNS, "--velocity", VELOCITY,
                 "--validate", str(other), "--out", str(out)]) == 2
    error = capsys.readouterr().err
    assert error.count("\n") == 1 and "short.csv: no column 'F' for force" in error and not out.exists()


# -- --split -----------------------------------------------------------------------------------------------------
def two_tone(rate=4000.0):
    """A second of a 1 cm, 2 Hz sine, then a second of a 2 mm, 20 Hz sine; and the samples up to the first peak
    of the second (1.0125 s), where the half-cycle from the first tone's last trough ends."""
    t = np.arange(int(2 * rate)) / rate
    x = np.where(t < 1, 0.01 * np.sin(2 * np.pi * 2 * t), 0.002 * np.sin(2 * np.pi * 20 * t))
    v = np.where(t < 1, 0.01 * 4 * np.pi * np.cos(2 * np.pi * 2 * t), 0.002 * 40 * np.pi * np.cos(2 * np.pi * 20 * t))
    return identify.Record("tones.csv", t, x, v, (t * 4).astype(int) % 2 * 1.0, np.zeros_like(t)), t < 1.0125


def test_a_split_by_band_fits_the_slow_tone_and_scores_the_fast_one():
    """The half-cycles of the 2 Hz tone (and the 3.6 Hz one between the tones) are below 5 Hz, those of the
    20 Hz tone above; by amplitude (below 5 mm), the other way round."""
    record, slow = two_tone()
    fitted, scored, info = identify.split_masks([record], identify.parse_split("band:5"))
    assert not np.any(fitted[0] & scored[0])
    assert np.all(slow[fitted[0]]) and not np.any(slow[scored[0]])
    assert info["threshold"] == 5.0 and info["unit"] == "Hz" and info["half_cycles"] == 3 + 1 + 39
    frequency = identify.half_cycles(record.time, record.displacement).frequency
    assert frequency[scored[0]] == pytest.approx(20.0)
    fitted, scored, info = identify.split_masks([record], identify.parse_split("amplitude:0.005"))
    assert not np.any(slow[fitted[0]]) and np.all(slow[scored[0]])


def test_a_split_has_two_disjoint_parts_either_side_of_its_threshold():
    """On a multisine record: no sample in both parts, only the samples outside a complete half-cycle (before
    the first reversal, after the last) in neither; the default threshold (the median) halves the samples to
    within the longest half-cycle."""
    time, x, v, u = excitation(1000.0, 6.0, seed=11)
    record = identify.Record("rig.csv", time, x, v, u, np.zeros_like(time))
    cycles = identify.half_cycles(time, x)
    for kind, values in (("band", cycles.frequency), ("amplitude", cycles.amplitude)):
        fitted, scored, info = identify.split_masks([record], identify.Split(kind))
        fitted, scored = fitted[0], scored[0]
        assert not np.any(fitted & scored)
        neither = ~(fitted | scored)
        assert np.array_equal(np.flatnonzero(neither), np.r_[0:cycles.reversals[0], cycles.reversals[-1]:len(time)])
        assert np.all(values[fitted] < info["threshold"]) and np.all(values[scored] >= info["threshold"])
        assert abs(int(fitted.sum()) - int(scored.sum())) <= np.max(np.diff(cycles.reversals)), kind
        assert (info["fitted_samples"], info["scored_samples"]) == (int(fitted.sum()), int(scored.sum()))


def test_a_split_fit_never_sees_the_force_of_the_samples_it_scores(tmp_path, capsys):
    """The same fit after the force of every scored sample is changed by 2 kN: the same parameters to the last
    digits written; only the scored error changes."""
    damper = dataclasses.replace(load_damper(BINGHAM), c0b=800.0, fca=60.0, smoothing_velocity=0.02)
    record = simulated(damper, 5000.0, 3.0, seed=12, noise=0.01, levels=(0.0, 0.75, 1.5, 2.25))
    split = identify.parse_split("band")
    first = identify.identify([record], "bingham", split=split)
    scored = np.zeros(len(record), dtype=bool)
    scored[::5] = first.masks[1][0]                      # the fit's samples are every fifth of the record
    spoiled = dataclasses.replace(record, force=np.where(scored, record.force + 2000.0, record.force))
    second = identify.identify([spoiled], "bingham", split=split)
    for name in identify.FITTED["bingham"]:
        assert second.parameters[name] == pytest.approx(first.parameters[name], rel=1e-9), name
    assert second.evaluation.fit.rmse == pytest.approx(first.evaluation.fit.rmse, rel=1e-9)
    assert second.evaluation.holdout.rmse > 10 * first.evaluation.holdout.rmse
    assert first.split["threshold"] == second.split["threshold"]
    # damper-score --split on the written file: the split's scored error, as identify said
    path = write_record(tmp_path / "rig.csv", record)
    out = tmp_path / "split.toml"
    assert main(["identify", str(path), "--model", "bingham", "--columns", COLUMNS, "--velocity", VELOCITY,
                 "--split", "band", "--out", str(out), "--json"]) == 0
    fit = json.loads(capsys.readouterr().out)
    assert fit["split"]["kind"] == "band" and fit["split"]["threshold"] == pytest.approx(first.split["threshold"])
    again = score_json(capsys, out, path, "--split", "band")["records"][0]
    assert again["rmse"] == pytest.approx(fit["holdout"]["rmse"], rel=1e-9)
    assert again["lower"]["rmse"] == pytest.approx(fit["fit"]["rmse"], rel=1e-9)
    assert "half-cycles of the stroke at or above" in out.read_text()


@pytest.mark.parametrize("options, message", [
    (["--split", "band", "--holdout", "0.3"], "error: --split: scores the split's upper part, give either --split "
                                              "or --holdout"),
    (["--split", "wobble"], "error: --split: expected band[:HZ] or amplitude[:M], got 'wobble'"),
    (["--split", "amplitude:-1"], "error: --split: expected amplitude:M with a positive number in m, "
                                  "got 'amplitude:-1'"),
    (["--split", "band:1000"], "rig.csv: no half-cycle at or above the split's 1000 Hz to score (largest 20 Hz)"),
    (["--split", "band:0.1"], "rig.csv: 0 samples to fit at 1000 Hz below the split's 0.1 Hz, expected at least 50"),
    (["--bootstrap", "1"], "error: --bootstrap: expected 0 (none) or at least 2 resamples, got 1"),
    (["--bootstrap", "4", "--blocks", "1"], "error: --blocks: expected at least 2 blocks, got 1"),
])
def test_bad_splits_and_bootstraps_exit_2_in_one_line(tmp_path, capsys, options, message):
    damper = dataclasses.replace(load_damper(BINGHAM), c0b=800.0, fca=60.0)
    path = write_record(tmp_path / "rig.csv", simulated(damper, 1000.0, 1.0, seed=13))
    assert main(["identify", str(path), "--model", "bingham", "--columns", COLUMNS, "--velocity", VELOCITY,
                 *options]) == 2
    error = capsys.readouterr().err
    assert error.count("\n") == 1 and message in error, error
    if "half-cycle" in message:                  # the flag, then the file
        assert error.startswith(f"mrcontrol identify: error: --split: {path}: ")


# -- the block bootstrap -------------------------------------------------------------------------------------------
def test_block_weights_draw_whole_blocks_of_the_fitted_samples():
    weights = [np.r_[np.ones(60), np.zeros(40)], np.ones(50)]
    generator = np.random.default_rng(3)
    for _ in range(20):
        resampled = identify.block_weights(weights, 5, generator)
        assert np.all(resampled[0][60:] == 0)                           # never a sample that is not fitted
        for weight, record_blocks in zip(resampled, (np.split(np.arange(60), 5), np.split(np.arange(50), 5))):
            for block in record_blocks:
                assert np.all(weight[block] == weight[block[0]])          # whole blocks
        assert sum(float(weight.sum()) for weight in resampled) == pytest.approx(110, abs=12)
        assert sum(len(np.unique(np.flatnonzero(w))) for w in resampled) <= 110


def test_the_bootstrap_agrees_with_the_jacobian_on_independent_noise_and_exceeds_it_on_correlated(tmp_path,
                                                                                                   capsys):
    """A Bingham record with 5 % noise: independent noise gives bootstrap standard errors within 0.6-1.6 times
    the Jacobian's (40 resamples: the sampling error of a standard deviation is 1/sqrt(2 * 39) = 11 %); noise
    moving-averaged over 100 samples (20 ms) makes the Jacobian's understate the spread and the bootstrap's
    larger by more than 2 (the variance of a mean of 100 correlated samples is 100 times that of independent
    ones; a regression coefficient's grows likewise)."""
    damper = dataclasses.replace(load_damper(BINGHAM), c0b=800.0, fca=60.0, smoothing_velocity=0.02)
    ratios = {}
    for correlation in (0, 100):
        record = simulated(damper, 1000.0, 6.0, seed=14, noise=0.05, correlation=correlation,
                           levels=(0.0, 0.75, 1.5, 2.25))
        result = identify.identify([record], "bingham", holdout=0.0, bootstrap=40, blocks=20, seed=1)
        boot = result.bootstrap
        assert boot.resamples + boot.failed == 40 and boot.blocks == 20
        ratios[correlation] = {name: boot.standard_errors[name] / result.standard_errors[name]
                               for name in ("c0a", "c0b", "fcb")}
    assert all(0.6 <= ratio <= 1.6 for ratio in ratios[0].values()), ratios
    assert all(ratio > 2.0 for ratio in ratios[100].values()), ratios


def test_the_bootstrap_standard_errors_are_those_the_uncertainty_section_reads(tmp_path, capsys):
    damper = dataclasses.replace(load_damper(BINGHAM), c0b=800.0, fca=60.0)
    path = write_record(tmp_path / "rig.csv", simulated(damper, 2000.0, 3.0, seed=15, noise=0.02))
    out = tmp_path / "boot.toml"
    assert main(["identify", str(path), "--model", "bingham", "--columns", COLUMNS, "--velocity", VELOCITY,
                 "--bootstrap", "8", "--blocks", "6", "--out", str(out), "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    boot = result["bootstrap"]
    assert boot["resamples"] + boot["failed"] == 8 and boot["blocks"] == 6
    notes = load_damper_with_meta(out)[1].notes
    read = standard_errors(notes)
    assert set(read) == set(identify.FITTED["bingham"])
    for name, error in read.items():
        assert error == pytest.approx(boot["standard_errors"][name], rel=5e-3), name     # written to 3 digits
        low, high = boot["intervals"][name]
        assert low <= high and abs(result["parameters"][name] - (low + high) / 2) <= 3 * error, name
    fit_lines = [note for note in notes if note.startswith("FIT: c0a = ")]
    assert "(J^T J); block bootstrap 90 % interval [" in fit_lines[0]
    assert any(note.startswith("CHOICE: block bootstrap") for note in notes)
