"""Issue 16: nothing runs away, nothing passes silently.

One test (or a parametrised family) per class of bad input: sizes checked before anything
is allocated, numeric edges as one clean line, physical sanity said out loud, road CSV
columns matched by name. The whole list of bad inputs tried, with their outcome, is
``benchmarks/bad_inputs.py``.
"""

from __future__ import annotations

import os
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from mrcontrol import roads
from mrcontrol.cli import main
from mrcontrol.dampers import load_damper, steady_cycle
from mrcontrol.errors import UserError
from mrcontrol.indices import comfort_warnings
from mrcontrol.limits import MEMORY_ENV
from mrcontrol.params import ParameterError
from mrcontrol.roads.checks import road_warnings
from mrcontrol.study import RunOptions, load_study, road_inputs
from mrcontrol.vehicles import load_vehicle

ROOT = Path(__file__).resolve().parents[1]
QUARTER = str(ROOT / "designs/benchmark_quarter_skyhook.toml")
CONTROLLERS = str(ROOT / "designs/controllers_quarter.toml")
QUARTER_MODEL = ROOT / "models/sosthene2018_quarter.toml"
SHEN = str(ROOT / "models/dampers/shen2005.toml")
HUGE = "100000000000"


def one_error_line(capsys, argv) -> str:
    """Run the command line; it must exit 2 with one line on standard error and no traceback."""
    status = main([str(a) for a in argv])
    err = capsys.readouterr().err
    assert status == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


# -- 1. sizes -------------------------------------------------------------------------------
@pytest.mark.parametrize("argv, named", [
    (["sweep", QUARTER, "--param", f"designs.skyhook.command_max=1:2:{HUGE}", "--out", "{tmp}/s.csv"],
     "--param: designs.skyhook.command_max COUNT: 100000000000"),
    (["sweep", QUARTER, "--param", "scenarios.iso_c_20.speed=1:2:30000", "--param",
      "scenarios.iso_c_20.seed=1:100000:100000", "--out", "{tmp}/s.csv"], "--param: grid points"),
    (["gain", QUARTER, "--frequencies", f"1:10:{HUGE}"], "--frequencies: COUNT: 100000000000"),
    (["report", QUARTER, "--realisations", HUGE, "--out", "{tmp}/r"], "--realisations: 100000000000"),
    (["tune", CONTROLLERS, "--design", "skyhook", "--param", "designs.skyhook.c_sky=0:10000",
      "--realisations", HUGE], "--realisations: 100000000000"),
    (["tune", CONTROLLERS, "--design", "skyhook", "--param", "designs.skyhook.c_sky=0:10000",
      "--evaluations", HUGE], "--evaluations: 100000000000"),
    (["pareto", CONTROLLERS, "--axes", "a_w,ratio(tyre_deflection.rms)", "--design", "skyhook", "--param",
      f"designs.skyhook.c_sky=0:10000:{HUGE}", "--out", "{tmp}/f.csv"], "COUNT: 100000000000"),
    (["bench", "--repeats", HUGE], "--repeats: 100000000000"),
    (["bench", "--batch", HUGE], "--batch: 100000000000"),
    (["road", "iso8608", "--class", "C", "--wheels", "100000000", "--out", "{tmp}/r.csv"], "--wheels 100000000"),
    (["road", "iso8608", "--class", "C", "--duration", "1e12", "--out", "{tmp}/r.csv"], "duration 1e+12 s"),
    (["road", "iso8608", "--class", "C", "--band", "1e-12", "10", "--out", "{tmp}/r.csv"], "road's FFT length"),
    (["damper", SHEN, "--amplitude", "0.01", "--frequency", "1e-9"], "a damper cycle of 3.17e+11 RK4 steps"),
])
def test_sizes_are_refused_by_name_before_anything_is_allocated(tmp_path, capsys, argv, named):
    line = one_error_line(capsys, [a.replace("{tmp}", str(tmp_path)) for a in argv])
    assert named in line and "more than the budget of" in line and MEMORY_ENV in line


def test_a_count_in_a_file_is_checked_against_the_budget(tmp_path, capsys):
    design = tmp_path / "many.toml"
    design.write_text(Path(QUARTER).read_text().replace("sample_rate = 1000.0",
                                                        f"sample_rate = 1000.0\nsubsteps = {HUGE}")
                      .replace("../models", str(ROOT / "models")))
    line = one_error_line(capsys, ["simulate", design])
    assert f"many.toml: key 'substeps': {HUGE} would hold" in line
    beam = tmp_path / "beam.toml"
    beam.write_text((ROOT / "models/stutz2011_flexible.toml").read_text()
                    .replace("wheelbase_elements = ", "wheelbase_elements = 100000000 #"))
    assert "key 'beam.wheelbase_elements': expected a whole number 1..100" in one_error_line(capsys, ["modes", beam])


def test_files_that_are_not_regular_or_too_large_are_refused_by_name(tmp_path, capsys, monkeypatch):
    pipe = tmp_path / "pipe.csv"
    os.mkfifo(pipe)
    assert one_error_line(capsys, ["comfort", pipe]).endswith(
        f"{pipe}: not a regular file (a device, pipe or socket); expected a CSV file")
    assert "/dev/zero: not a regular file" in one_error_line(capsys, ["modes", "/dev/zero"])
    assert f"{tmp_path}: is a folder, expected a TOML file" in one_error_line(capsys, ["simulate", tmp_path])
    big = tmp_path / "big.csv"
    big.write_text("time,acceleration\n" + "0.0,0.0\n" * 100)
    monkeypatch.setenv(MEMORY_ENV, "1600")            # a file read may be 1/16 of it: 100 bytes
    expected = f"{big}: 0.000818 MB (818 bytes), more than the 0.0001 MB a file read may be"
    assert expected in one_error_line(capsys, ["comfort", big])


# -- 2. numeric edges -----------------------------------------------------------------------
def test_a_vanishing_mass_is_an_error_naming_the_model_file(tmp_path, capsys):
    model = tmp_path / "tiny.toml"
    model.write_text(QUARTER_MODEL.read_text().replace("wheel_mass = 28.0", "wheel_mass = 1e-320"))
    with pytest.raises(ParameterError, match=r"tiny.toml: the plant's A matrix is not finite"):
        load_vehicle(model).plant()
    model.write_text(QUARTER_MODEL.read_text().replace("wheel_mass = 28.0", "wheel_mass = 1e-300"))
    assert f"{model}: no mode shapes (not finite)" in one_error_line(capsys, ["modes", model])
    design = tmp_path / "tiny_design.toml"
    design.write_text(Path(QUARTER).read_text().replace("../models/sosthene2018_quarter.toml", str(model))
                      .replace("../models", str(ROOT / "models")))
    line = one_error_line(capsys, ["simulate", design, "--duration", "0.5", "--no-compile"])
    assert f"{model}: " in line and "RK4 sub-steps a sample" in line and "more than 10000" in line


@pytest.mark.parametrize("argv, message", [
    (["road", "iso8608", "--class", "C", "--speed", "1e-300", "--out", "{tmp}/r.csv"], "road's FFT length"),
    (["road", "iso8608", "--class", "C", "--sample-rate", "1e300", "--out", "{tmp}/r.csv"],
     "duration 10 s at 1e+300 Hz"),
    (["gain", QUARTER, "--frequencies", "1:1e999:3"], "expected 0 < START < STOP (Hz, finite)"),
    (["damper", SHEN, "--amplitude", "1e300", "--frequency", "1"], "RK4 steps"),
])
def test_huge_and_tiny_values_are_one_line(tmp_path, capsys, argv, message):
    assert message in one_error_line(capsys, [a.replace("{tmp}", str(tmp_path)) for a in argv])


def test_comfort_figures_that_overflow_are_an_error(tmp_path, capsys):
    record = tmp_path / "huge.csv"
    record.write_text("time,acceleration\n" + "".join(f"{t * 1e-3},1e200\n" for t in range(2000)))
    line = one_error_line(capsys, ["comfort", record])
    assert f"{record}: the comfort figures overflow" in line


def test_a_workers_error_reaches_the_user_once(tmp_path):
    done = subprocess.run([sys.executable, "-m", "mrcontrol", "sweep", QUARTER, "--param",
                           "scenarios.iso_c_20.speed=1e-300,20", "--duration", "0.5", "--executor", "local",
                           "--workers", "2", "--out", str(tmp_path / "s.csv")],
                          capture_output=True, text=True, timeout=300, cwd=ROOT,
                          env={**os.environ, "PYTHONPATH": str(ROOT)})
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2 and "Traceback" not in done.stderr, done.stderr
    errors = [line for line in lines if "error" in line]
    assert len(errors) == 1 and "scenario 'iso_c_20': the road's FFT length" in errors[0], done.stderr
    assert not (tmp_path / "s.csv").exists()


# -- 3. physical sanity ---------------------------------------------------------------------
def test_road_warnings():
    time = roads.time_grid(2.0, 100.0)
    late = roads.Bump(0.1, 0.5, start=5.0)
    assert road_warnings(late, late.realise(time, speed=20.0), 20.0) == [
        "road: the bump reaches the first wheel at 5 s, after the end of the run (2 s)",
        "road: flat over the run (every wheel's profile is constant)"]
    narrow = roads.Bump(0.1, 0.1, start=0.5)        # 0.1 m at 20 m/s: 5 ms, under two samples of 10 ms
    assert any("under two samples" in w for w in road_warnings(narrow, narrow.realise(time, speed=20.0), 20.0))
    high = roads.ISO8608Road("C", band=(30.0, 40.0))   # 600..800 Hz at 20 m/s, Nyquist 50 Hz
    found = road_warnings(high, high.realise(time, speed=20.0), 20.0)
    assert "all above half the sampling rate (50 Hz)" in found[0] and "flat over the run" in found[-1]
    usual = roads.ISO8608Road("C")                    # 0.2..200 Hz: partly above 50 Hz, never flat
    assert road_warnings(usual, usual.realise(time, speed=20.0), 20.0) == [
        "road: the band's upper edge 10 cycles/m at 20 m/s is 200 Hz, above half the sampling rate (50 Hz): "
        "realised up to 50 Hz only"]
    fine = roads.time_grid(2.0, 1000.0)
    assert road_warnings(usual, usual.realise(fine, speed=20.0), 20.0) == []
    early = roads.Bump(0.1, 0.5, start=0.5)
    assert road_warnings(early, early.realise(fine, speed=20.0, wheel_delays=(0.0, 0.126)), 20.0, (0.0, 0.126)) == []


def test_the_road_command_says_its_warnings(tmp_path, capsys):
    out = tmp_path / "r.csv"
    assert main(["road", "bump", "--preset", "seed_001", "--start", "20", "--duration", "2", "--json",
                 "--out", str(out)]) == 0
    captured = capsys.readouterr()
    assert "mrcontrol road: warning: road: the bump reaches the first wheel at 20 s" in captured.err
    import json

    assert json.loads(captured.out)["warnings"][0].startswith("road: the bump reaches the first wheel at 20 s")


def test_a_controller_sampled_below_the_vehicles_modes_is_warned():
    vm = RunOptions(compile=False)
    study = load_study(QUARTER).with_overrides(duration=0.5)
    assert "warnings" not in study.evaluate(options=vm).to_json()["scenarios"][0]       # 1 kHz: no word
    slow = load_study(QUARTER, {"designs.skyhook.sample_rate": 100.0}).with_overrides(duration=0.5)
    warnings = slow.evaluate(options=vm).to_json()["scenarios"][0]["warnings"]
    # the quarter car's wheel hop is 16.39 Hz (mrcontrol modes): the bound is 163.9 Hz; the passive design has no
    # controller; at 100 Hz the road's 200 Hz top is above Nyquist too
    assert warnings == [
        "scenario 'iso_c_20': road: the band's upper edge 10 cycles/m at 20 m/s is 200 Hz, above half the sampling "
        "rate (50 Hz): realised up to 50 Hz only",
        "design 'skyhook', scenario 'iso_c_20': the controller samples at 100 Hz, below 163.9 Hz: "
        "10 x the highest natural frequency (16.39 Hz) of the vehicle it acts on (docs/closedloop.md)"]


def test_a_flat_road_is_not_warned_where_an_engine_force_drives_the_car():
    # designs/engine_mount.toml's impulse scenario: no road on purpose (seed 003 Sec. 4), an engine impulse at 0.05 s
    study = load_study(ROOT / "designs/engine_mount.toml")
    study = replace(study, designs={study.baseline: study.designs[study.baseline]})
    vm = RunOptions(compile=False)
    warnings = study.with_overrides(duration=0.2).evaluate(["impulse"], options=vm).scenarios[0].warnings
    assert not any("flat over the run" in w for w in warnings), warnings
    # ended before the impulse: nothing drives the car, and the error says why
    with pytest.raises(UserError, match="flat over the run"):
        study.with_overrides(duration=0.04).evaluate(["impulse"], options=vm)


def test_a_road_warning_is_said_once_per_scenario():
    study = load_study(QUARTER, {"scenarios.iso_c_20.road": {"kind": "iso8608", "class": "C",
                                                             "band": [0.01, 40.0]}})
    warnings = (study.with_overrides(duration=0.5).evaluate(options=RunOptions(compile=False))
                .to_json()["scenarios"][0]["warnings"])
    assert warnings == ["scenario 'iso_c_20': road: the band's upper edge 40 cycles/m at 20 m/s is 800 Hz, above "
                        "half the sampling rate (500 Hz): realised up to 500 Hz only"]


def test_comfort_records_too_short_or_too_slow_are_warned(tmp_path, capsys):
    assert comfort_warnings(10000, 1e-3) == []
    assert comfort_warnings(2000, 1e-3) == ["the record is 2 s long, shorter than one period (2.5 s) of the 0.4 Hz "
                                            "lower band limit f1 of Wk (ISO 2631-1 Table A.2)"]
    slow = tmp_path / "slow.csv"
    slow.write_text("time,acceleration\n" + "".join(f"{t},{(-1) ** t}\n" for t in range(40)))
    assert main(["comfort", str(slow), "--json"]) == 0
    captured = capsys.readouterr()
    assert "warning: " in captured.err and "sampled at 1 Hz, below 200 Hz" in captured.err
    import json

    assert json.loads(captured.out)["warnings"] == comfort_warnings(40, 1.0)


def test_a_damper_cycle_that_did_not_settle_is_said(capsys, monkeypatch):
    damper = load_damper(ROOT / "models/dampers/lai_liao2002.toml")
    assert steady_cycle(damper, 0.01, 2.0, 1.0).settled
    assert not steady_cycle(damper, 0.01, 2.0, 1.0, max_periods=2).settled
    import functools

    import mrcontrol.dampers

    monkeypatch.setattr(mrcontrol.dampers, "steady_cycle", functools.partial(steady_cycle, max_periods=2))
    assert main(["damper", str(ROOT / "models/dampers/lai_liao2002.toml"), "--amplitude", "0.01", "--frequency",
                 "2", "--command", "1", "--json"]) == 0
    captured = capsys.readouterr()
    assert "warning: the cycle at 1 V did not settle: after 2 periods" in captured.err
    assert '"settled": false' in captured.out


# -- 4. road CSV columns --------------------------------------------------------------------
def test_road_columns_are_matched_by_name(tmp_path):
    vehicle = load_vehicle(ROOT / "models/stutz2011_rigid.toml")
    time = np.linspace(0.0, 1.0, 11)
    forward, backward = tmp_path / "forward.csv", tmp_path / "backward.csv"
    forward.write_text("time,front,rear\n0,0.01,-0.02\n2,0.03,0.04\n")
    backward.write_text("time,rear,front\n0,-0.02,0.01\n2,0.04,0.03\n")
    one = road_inputs(vehicle, roads.CsvRoad(forward), time, 20.0, 0)
    other = road_inputs(vehicle, roads.CsvRoad(backward), time, 20.0, 0)
    for name in one:
        np.testing.assert_array_equal(one[name], other[name])
    assert one["front_road"][0] == 0.01 and one["rear_road"][0] == -0.02
    positional = tmp_path / "positional.csv"
    positional.write_text("time,wheel_1,wheel_2\n0,0.01,-0.02\n2,0.03,0.04\n")
    np.testing.assert_array_equal(road_inputs(vehicle, roads.CsvRoad(positional), time, 20.0, 0)["rear_road"],
                                  one["rear_road"])


@pytest.mark.parametrize("header, message", [
    ("time,front,rear,trailer", "line 1: column 'trailer' is no wheel of the vehicle (its wheels: front, rear)"),
    ("time,front", "line 1: no column for wheel 'rear' (columns: front;"),
    ("time,wheel_1,wheel_2,wheel_3", "line 1: 3 positional columns (wheel_1, wheel_2, wheel_3) for 2 wheels"),
])
def test_an_extra_or_missing_road_column_is_named(tmp_path, header, message):
    path = tmp_path / "road.csv"
    width = header.count(",")
    path.write_text(header + "\n" + "0" + ",0" * width + "\n2" + ",0.01" * width + "\n")
    vehicle = load_vehicle(ROOT / "models/stutz2011_rigid.toml")
    with pytest.raises(UserError, match=rf"{path}: " + message.replace("(", r"\(").replace(")", r"\)")):
        road_inputs(vehicle, roads.CsvRoad(path), np.linspace(0.0, 1.0, 11), 20.0, 0)


def test_a_single_wheel_reads_its_name_or_road(tmp_path):
    vehicle = load_vehicle(QUARTER_MODEL)
    time = np.linspace(0.0, 1.0, 11)
    for name in ("wheel", "road"):
        path = tmp_path / f"{name}.csv"
        path.write_text(f"time,{name}\n0,0.01\n2,0.03\n")
        assert road_inputs(vehicle, roads.CsvRoad(path), time, 20.0, 0)["road"][0] == 0.01


def test_road_model_writes_the_columns_of_the_car_that_reads_it(tmp_path, capsys):
    out = tmp_path / "road.csv"
    assert main(["road", "iso8608", "--class", "C", "--duration", "1", "--model",
                 str(ROOT / "models/darus2009_full.toml"), "--out", str(out)]) == 0
    assert out.read_text().splitlines()[0] == "time,front_left,front_right,rear_left,rear_right"


# -- 5. the tour's pieces -------------------------------------------------------------------
def test_allowed_here_lists_every_key_the_reader_knows(tmp_path, capsys):
    design = tmp_path / "typo.toml"
    design.write_text(Path(QUARTER).read_text().replace("sample_rate = 1000.0", "sample_rate = 1000.0\nsubstep = 3")
                      .replace("../models", str(ROOT / "models")))
    line = one_error_line(capsys, ["simulate", design])
    # substeps and compile are read only when present, [sensors], [actuator] and [uncertainty] optional (issue 23):
    # they are allowed all the same; integrator (issue 30) has a default
    assert line.endswith("unknown key 'substep' (allowed here: actuator, compile, dampers, designs, integrator, meta, "
                         "model, published, report, sample_rate, scenarios, scoring, sensors, substeps, uncertainty)")


def test_simulate_signals_out_writes_what_comfort_reads(tmp_path, capsys):
    out = tmp_path / "seat.csv"
    assert main(["simulate", QUARTER, "--duration", "3", "--no-compile", "--signals-out", str(out),
                 "--signal", "body_acceleration"]) == 0
    capsys.readouterr()
    lines = out.read_text().splitlines()
    assert lines[0] == "time,body_acceleration" and len(lines) == 1 + 3000
    study = load_study(QUARTER).with_overrides(duration=3.0)
    response = study.run(study.scenarios["iso_c_20"], "skyhook",       # the first design that is not the baseline
                         options=RunOptions(compile=False))
    np.testing.assert_array_equal([float(line.split(",")[1]) for line in lines[1:]], response["body_acceleration"])
    assert main(["comfort", str(out), "--json"]) == 0
    import json

    assert json.loads(capsys.readouterr().out)["duration"] == 3.0
    assert "no signal 'seat_acceleration'" in one_error_line(
        capsys, ["simulate", QUARTER, "--duration", "0.5", "--signals-out", tmp_path / "x.csv", "--signal",
                 "seat_acceleration"])
    assert not (tmp_path / "x.csv").exists()
    assert f"--signals-out {tmp_path}: is a folder" in one_error_line(
        capsys, ["simulate", QUARTER, "--signals-out", tmp_path])


def quarter_on(tmp_path, name: str, road: str) -> Path:
    """The quarter-car design file with its ISO 8608 road replaced by ``road``, written as ``name``."""
    design = tmp_path / name
    design.write_text(Path(QUARTER).read_text().replace('road = { kind = "iso8608", class = "C" }', road)
                      .replace("../models", str(ROOT / "models")))
    return design


def test_indices_that_overflow_are_an_error_naming_design_scenario_and_signal(tmp_path, capsys):
    design = quarter_on(tmp_path, "overflow.toml", 'road = { kind = "bump", height = 1e200, width = 5.0 }')
    assert main(["simulate", str(design), "--duration", "1", "--no-compile"]) == 2
    err = capsys.readouterr().err
    warning, line = err.strip().splitlines()   # the bump said absurd as it is read (issue 28), then the error
    assert "Traceback" not in err and "key 'scenarios.iso_c_20.road.height' = 1e+200 m, beyond +-0.2 m" in warning
    assert line.endswith("overflow.toml: design 'passive', scenario 'iso_c_20': rms of 'body_displacement' is inf "
                         "(the run overflowed or diverged); expected physical parameters and inputs in SI units")


def test_a_bump_after_the_run_is_said_in_the_error_it_causes(tmp_path, capsys):
    design = quarter_on(tmp_path, "late.toml", 'road = { kind = "bump", preset = "seed_001", start = 20.0 }')
    line = one_error_line(capsys, ["simulate", design, "--duration", "1", "--no-compile"])
    assert line.endswith("so no ratio to it exists; road: the bump reaches the first wheel at 20 s, after the end of "
                         "the run (1 s)")
