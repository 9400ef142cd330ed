"""Physical sanity (issue 28, item 8): a 1e30 kg body, a 1e6 m bump, a 1e6 noise level are valid numbers
but no road vehicle's; each is said in one ``warning:`` line naming the file and the key, and the run goes
on (the rules and their sources: :mod:`mrcontrol.sanity`, docs/development.md)."""

from __future__ import annotations

import warnings
from pathlib import Path

import pytest

from mrcontrol.cli import main
from mrcontrol.sanity import SanityWarning, check
from mrcontrol.study import load_study
from mrcontrol.study.load import instruments_of
from mrcontrol.vehicles import load_vehicle

ROOT = Path(__file__).resolve().parents[1]
BENCH = ROOT / "designs/benchmark_quarter_skyhook.toml"
QUARTER = ROOT / "models/sosthene2018_quarter.toml"
RIGID = ROOT / "models/stutz2011_rigid.toml"


def variant(tmp_path: Path, source: Path, old: str, new: str, name: str = "variant.toml") -> Path:
    """A copy of ``source`` in ``tmp_path`` with ``old`` replaced by ``new`` (and its relative paths made whole)."""
    text = source.read_text()
    assert old in text, old
    target = tmp_path / name
    target.write_text(text.replace(old, new, 1).replace('"../models/', f'"{ROOT}/models/'))
    return target


def warned(capsys) -> tuple[list[str], str]:
    """The warning lines on standard error, and what came out on standard output."""
    captured = capsys.readouterr()
    return [line for line in captured.err.splitlines() if ": warning: " in line], captured.out


@pytest.mark.parametrize("source, old, new, key, said", [
    (QUARTER, "mass = 280.0", "mass = 1e30", "body.mass", "= 1e+30 kg, above 44000 kg, the heaviest road vehicle"),
    (QUARTER, "mass = 280.0", "mass = 0.5", "body.mass", "= 0.5 kg, below 12 kg, a quarter of the smallest adult"),
    (QUARTER, "wheel_mass = 28.0", "wheel_mass = 28e3", "corners.wheel.wheel_mass",
     "= 28000 kg, above 11500 kg, the heaviest load of one axle"),
    (RIGID, "mass = 6.7", "mass = 6.7e6", "masses.driver.mass", "= 6.7e+06 kg, above 44000 kg"),
])
def test_an_absurd_mass_is_one_warning_naming_the_file_and_key_and_the_run_goes_on(tmp_path, capsys, source, old,
                                                                                   new, key, said):
    model = variant(tmp_path, source, old, new)
    assert main(["modes", str(model)]) == 0
    lines, out = warned(capsys)
    assert len(lines) == 1 and lines[0].startswith(f"mrcontrol modes: warning: {model}: key '{key}' {said}"), lines
    assert lines[0].endswith("; check the value and its unit") and "undamped Hz" in out     # the modes were given


def test_a_bump_of_a_million_metres_is_warned_by_the_road_command_and_in_a_design_file(tmp_path, capsys):
    out = tmp_path / "r.csv"
    assert main(["road", "bump", "--height", "1e6", "--width", "1", "--duration", "1", "--out", str(out)]) == 0
    (line,), _ = warned(capsys)
    assert line.startswith("mrcontrol road: warning: options: key 'height' = 1e+06 m, beyond +-0.2 m, twice the "
                           "highest road hump UK law allows (100 mm, The Highways (Road Humps) Regulations 1999)")
    assert out.is_file()                                                   # the run went on
    design = variant(tmp_path, BENCH, 'road = { kind = "iso8608", class = "C" }',
                     'road = { kind = "bump", shape = "one_minus_cos", height = -0.5, width = 5.0, start = 0.1 }')
    assert main(["simulate", str(design), "--duration", "0.3", "--no-compile"]) == 0
    (line,) = [line for line in warned(capsys)[0] if f"{design}: key" in line]   # (and the loop's own notes)
    assert line.startswith(f"mrcontrol simulate: warning: {design}: key 'scenarios.iso_c_20.road.height' = -0.5 m, "
                           f"beyond +-0.2 m")


def test_a_noise_of_a_million_is_warned_in_a_scenario_and_in_a_sensor(tmp_path, capsys):
    design = variant(tmp_path, BENCH, "seed = 1", "seed = 1\nnoise = 1e6")
    with open(design, "a") as stream:
        stream.write("\n[sensors.body_velocity]\nnoise_density = 1e6\n")
    assert main(["simulate", str(design), "--duration", "0.3", "--no-compile"]) == 0
    lines, out = warned(capsys)
    assert [line.split(", ")[0] for line in lines] == [
        f"mrcontrol simulate: warning: {design}: key 'scenarios.iso_c_20.noise' = 1e+06",
        f"mrcontrol simulate: warning: {design}: key 'sensors.body_velocity.noise_density' = 1e+06"]
    assert "scenario iso_c_20" in out                                  # the run went on: its table

def test_each_warning_is_said_once_however_often_the_file_is_read(tmp_path, capsys):
    model = variant(tmp_path, QUARTER, "mass = 280.0", "mass = 1e30")
    design = variant(tmp_path, BENCH, '"../models/sosthene2018_quarter.toml"', f'"{model}"', "design.toml")
    assert main(["sweep", str(design), "--param", "scenarios.iso_c_20.speed=10:20:3", "--duration", "0.3",
                 "--no-compile", "--workers", "1", "--quiet", "--out", str(tmp_path / "s.csv")]) == 0
    assert len(warned(capsys)[0]) == 1                                # three grid points, one line


def test_the_files_of_the_project_are_sane():
    # every model, design and instruments file shipped: not one warning (the bounds hold what is real)
    with warnings.catch_warnings():
        warnings.simplefilter("error", SanityWarning)
        for model in sorted((ROOT / "models").glob("*.toml")):
            load_vehicle(model)
        studies = [load_study(design) for design in sorted((ROOT / "designs").glob("*.toml"))]
        for instruments in sorted((ROOT / "designs/instruments").glob("*.toml")):
            instruments_of(next(s for s in studies if s.file.name == "controllers_quarter.toml"), instruments)


def test_the_bounds_are_where_the_rules_say():
    def said(dotted, value, table=None):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            check("f.toml", dotted, table or {}, value, "kg")
        return [str(w.message) for w in caught]

    assert said("body.mass", 44e3) == [] and said("body.mass", 12.0) == [] and said("body.mass", 280.0) == []
    assert said("body.mass", 44001.0) and said("body.mass", 11.9)
    assert said("corners.front.wheel_mass", 11.5e3) == [] and said("corners.front.wheel_mass", 11.6e3)
    assert said("masses.engine.mass", 150.0) == [] and said("masses.engine.mass", 5e4)
    assert said("scenarios.x.road.height", -0.3, {"kind": "bump"}) and said("height", 0.2, {"kind": "bump"}) == []
    assert said("scenarios.x.road.height", -0.3, {"kind": "sine"}) == []   # only a bump's height
    assert said("scenarios.x.noise", 1.0) == [] and said("scenarios.x.noise", 1.01)
    assert said("sensors.body_acceleration.noise_density", 2.4517e-3) == []
    assert said("body_mass", 1e30) == [] and said("xbody.mass", 1e30) == []   # whole names, not their letters


def test_a_tyre_or_spring_stiffer_than_any_cars_is_warned_and_the_models_are_not():
    """issue 16's case: a 1e308 N/m tyre gave modes of 3e152 Hz without a word (benchmarks/bad_inputs.py)."""
    def said(dotted, value):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            check("f.toml", dotted, {}, value, "N/m")
        return [str(w.message) for w in caught]

    assert said("corners.front.tyre_stiffness", 351000.0) == [] and said("corners.rear.tyre_stiffness", 1e7) == []
    assert "351 kN/m" in said("corners.front.tyre_stiffness", 1e308)[0]
    assert said("corners.wheel.suspension_stiffness", 1.1e7) and said("corners.wheel.suspension_stiffness", 4e4) == []
