"""`mrcontrol benchmark`: the suite file, the protocol (train and test roads apart, the same budget for every
family, reproducible), the leaderboard's files and the CI gate on it failing a worse design."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from mrcontrol.benchmark import read_suite, run_benchmark
from mrcontrol.check import compare, read_evaluation
from mrcontrol.cli import main
from mrcontrol.errors import UserError
from mrcontrol.study import RunOptions, Study, load_study

ROOT = Path(__file__).resolve().parents[1]
SUITE = ROOT / "benchmarks/suite.toml"
FAST = RunOptions(compile=False)

#: a suite of one quarter car, short roads: what the tests run (the shipped suite's figures: docs/benchmark.md)
TINY = """
[protocol]
objective = "a_w"
constraints = ["ratio(TYRE.rms) <= 1.5"]
evaluations = 6
quick_evaluations = 5
train_seeds = [1, 2]
test_seeds = [101, 102, 103]

[vehicles.shen_quarter]
file = "{root}/designs/controllers_quarter.toml"
tyres = ["tyre_deflection"]
quick = true

[vehicles.shen_quarter.roads.iso_c_20]
road = {{ kind = "iso8608", class = "C" }}
speed = 20.0
duration = 0.6

[vehicles.shen_quarter.roads.bump]
road = {{ kind = "bump", preset = "seed_002", start = 0.05 }}
speed = 5.0
duration = 0.6

[vehicles.shen_quarter.families.passive_hard]
command = 2.5
[vehicles.shen_quarter.families.add]
skip = "the suite says so"

[families.passive_hard]
controller = "passive"
actuation = "mr"

[families.skyhook]
controller = "skyhook"
actuation = "mr"
gains = {{ c_sky = [{low}, {high}] }}

[families.add]
controller = "add"
actuation = "mr"

[families.sliding_mode]
controller = "smc"
actuation = "mr"
"""


def tiny(tmp_path: Path, low: float = 0.0, high: float = 10000.0, name: str = "suite.toml") -> Path:
    path = tmp_path / name
    path.write_text(TINY.format(root=ROOT.as_posix(), low=low, high=high))
    return path


def timeless(data):
    """``data`` without its ``seconds`` (the wall times of a run), at any depth."""
    if isinstance(data, dict):
        return {key: timeless(value) for key, value in data.items() if key != "seconds"}
    return [timeless(value) for value in data] if isinstance(data, list) else data


@pytest.fixture(scope="module")
def board(tmp_path_factory):
    """The tiny suite's leaderboard, and its folder written."""
    folder = tmp_path_factory.mktemp("benchmark")
    leaderboard = run_benchmark(read_suite(tiny(folder)), options=FAST)
    leaderboard.write(folder / "out")
    return leaderboard, folder / "out"


# -- the suite ------------------------------------------------------------------------------------------------
def test_the_shipped_suite_keeps_training_and_test_roads_apart():
    suite = read_suite(SUITE)
    protocol = suite.protocol
    assert protocol.train_seeds == (1, 2, 3, 4, 5)                    # issue 26: seeds 1-5
    assert protocol.test_seeds == tuple(range(101, 111))              # issue 26: seeds 101-110
    assert not set(protocol.train_seeds) & set(protocol.test_seeds)
    for vehicle in suite.vehicles.values():
        document = suite.document(vehicle.name)
        random = [road for road, table in vehicle.roads.items() if table["road"]["kind"] != "bump"]
        assert random and all(document["scenarios"][road]["seed"] == 1 for road in random)
    assert sorted(v.name for v in suite.vehicles.values() if v.quick) == ["savaresi_quarter", "shen_quarter"]


@pytest.mark.parametrize("edit, words", [
    (("test_seeds = [101, 102, 103]", "test_seeds = [2, 3, 4]"), "apart from train_seeds"),
    (("train_seeds = [1, 2]", "train_seeds = [1, 3]"), "consecutive seeds"),
    (("train_seeds = [1, 2]", "train_seeds = [1.5, 2.5]"), "whole road seeds"),
    (("evaluations = 6", "evaluations = 6\nbudget = 3"), "unknown key 'protocol.budget'"),
    (("quick_evaluations = 5", "quick_evaluations = 4"), "at least 5 (5 per free gain of family 'skyhook'"),
    (("[vehicles.shen_quarter.families.add]", "[vehicles.shen_quarter.families.fuzzy]"),
     "vehicles.shen_quarter.families.fuzzy"),
    (("command = 2.5", "command = 2.5\n[vehicles.shen_quarter.families.skyhook]\nc_sky = 1.0"),
     "a free gain of family 'skyhook' is tuned"),
    (("gains = {{ c_sky = [{low}, {high}] }}", "gains = {{ c_sky = [{high}, {low}] }}"), "LOW below HIGH"),
    (("tyres = [\"tyre_deflection\"]", "tyres = []"), "at least one tyre"),
    (("controllers_quarter.toml", "nowhere.toml"), "an existing design file"),
    (("quick = true", "quick = true\nsubsteps = 0"),
     "key 'vehicles.shen_quarter.substeps': expected a whole number >= 1"),
])
def test_a_bad_suite_is_refused_naming_the_key(tmp_path, edit, words):
    text = TINY.replace(*edit).format(root=ROOT.as_posix(), low=0.0, high=1.0)
    path = tmp_path / "suite.toml"
    path.write_text(text)
    with pytest.raises(UserError, match=words.replace("(", r"\(").replace(".", r"\.")) as error:
        read_suite(path)
    assert str(path) in str(error.value)


def test_a_vehicles_substeps_are_every_familys(tmp_path):
    path = tmp_path / "suite.toml"
    path.write_text(TINY.replace("quick = true", "quick = true\nsubsteps = 7").format(root=ROOT.as_posix(), low=0.0,
                                                                                        high=1.0))
    suite = read_suite(path)
    families = ["passive_hard", "skyhook", "add"]
    study = Study.from_document(suite.document("shen_quarter", families), suite.vehicles["shen_quarter"].file)
    assert {name: study.designs[name].substeps for name in families} == dict.fromkeys(families, 7)
    unset = Study.from_document(read_suite(tiny(tmp_path, name="unset.toml")).document("shen_quarter", families),
                                suite.vehicles["shen_quarter"].file)
    assert all(unset.designs[name].substeps != 7 for name in families)


@pytest.mark.parametrize("key, options, compiled", [
    ("", RunOptions(), False),                              # the tunes on CasADi's virtual machine by default
    ("tune_compiled = true", RunOptions(), None),           # compiled as the scoring is (None: the file's, else C)
    ("tune_compiled = true", RunOptions(compile=False), False),   # --no-compile holds for the tunes too
])
def test_a_vehicle_says_whether_its_tunes_run_compiled(tmp_path, monkeypatch, key, options, compiled):
    path = tmp_path / "suite.toml"
    path.write_text(TINY.replace("quick = true", f"quick = true\n{key}").format(root=ROOT.as_posix(), low=0.0,
                                                                                 high=1.0))
    seen = []

    class Stop(BaseException):
        """The option is what this checks, not the tune."""

    def recording(*args, options, **kwargs):
        seen.append(options.compile)
        raise Stop

    monkeypatch.setattr("mrcontrol.benchmark.run.tune", recording)
    with pytest.raises(Stop):
        run_benchmark(read_suite(path), options=options)
    assert seen == [compiled]


# -- the protocol -----------------------------------------------------------------------------------------------
def test_every_family_is_tuned_or_says_why_it_does_not_apply(board):
    leaderboard, _ = board
    assert leaderboard.families == ("passive_hard", "skyhook", "add", "sliding_mode")
    assert leaderboard.cell("shen_quarter", "add").reason == "the suite says so"
    # the sliding-mode law of designs/engine_mount.toml needs its surface: its design refuses the car
    assert "designs.sliding_mode.surface" in leaderboard.cell("shen_quarter", "sliding_mode").reason
    skyhook = leaderboard.cell("shen_quarter", "skyhook")
    assert skyhook.tuning.evaluations <= 6                             # the protocol's budget
    assert 0.0 <= skyhook.gains["designs.skyhook.c_sky"] <= 10000.0
    assert leaderboard.cell("shen_quarter", "passive_hard").gains == {}
    for family in ("passive_hard", "skyhook"):
        figures = leaderboard.cell("shen_quarter", family).roads
        assert figures["iso_c_20"]["a_w_ratio"].count == 3              # the three held-out seeds
        assert figures["bump"]["a_w_ratio"].count == 1                  # a deterministic road: once


def test_the_cells_are_the_ratios_of_the_runs_on_the_held_out_seeds(board):
    """The a_w ratio of a cell is the mean over seeds 101-103 of the design's a_w over the baseline's, each
    seed a plain evaluation of the tuned design file (an independent path: simulate's)."""
    leaderboard, out = board
    study = load_study(out / "designs/shen_quarter.toml")
    assert study.designs["skyhook"].controller.c_sky == pytest.approx(
        leaderboard.cell("shen_quarter", "skyhook").gains["designs.skyhook.c_sky"], rel=1e-12)
    ratios = []
    for seed in (101, 102, 103):
        entry = study.with_overrides(seed=seed).evaluate(["iso_c_20"], options=FAST).scenarios[0]
        ratios.append(entry.design("skyhook").comfort["body_acceleration"].a_w
                      / entry.design("baseline").comfort["body_acceleration"].a_w)
    found = leaderboard.cell("shen_quarter", "skyhook").roads["iso_c_20"]["a_w_ratio"]
    assert found.mean == pytest.approx(sum(ratios) / 3, rel=1e-9)
    assert found.low == pytest.approx(min(ratios), rel=1e-9) and found.high == pytest.approx(max(ratios), rel=1e-9)


def test_a_gain_at_the_edge_of_its_range_is_marked(board):
    """A tuned gain within the protocol's edge (1 % of its range's span) of an end is marked, in the cell and in the
    tables; one inside is not."""
    import dataclasses

    from mrcontrol.benchmark.run import _edges
    from mrcontrol.tune import Bound, TuneResult

    bounds = [Bound("designs.skyhook.c_sky", 0.0, 1000.0), Bound("designs.hybrid.alpha", 0.0, 1.0)]
    for c_sky, alpha, marked in [(0.0, 0.5, ("c_sky",)), (995.0, 0.5, ("c_sky",)), (500.0, 0.011, ()),
                                 (500.0, 0.009, ("alpha",)), (989.0, 1.0, ("alpha",))]:
        result = TuneResult("x", {"designs.skyhook.c_sky": c_sky, "designs.hybrid.alpha": alpha}, 0.0, {}, 1, 0.0)
        assert _edges(result, bounds, 0.01) == marked, (c_sky, alpha)
    leaderboard, _ = board
    cell = leaderboard.cell("shen_quarter", "skyhook")
    assert cell.at_edge == () and leaderboard.markdown().count("†") == 1      # the legend alone
    edged = dataclasses.replace(leaderboard, cells={**leaderboard.cells, ("shen_quarter", "skyhook"):
                                                    dataclasses.replace(cell, at_edge=("c_sky",))})
    text = edged.markdown()
    # the legend, the cell on each of the two roads and the gains table
    assert f"c_sky = {cell.gains['designs.skyhook.c_sky']:.4g} †" in text and text.count("†") == 4


def test_the_benchmark_is_reproducible_and_its_gate_fails_a_worse_design(board, tmp_path):
    """Run again, the leaderboard is the same figure for figure; a skyhook held to c_sky <= 1 N s/m (no skyhook:
    a worse design) fails the gate on the first leaderboard."""
    leaderboard, out = board
    again = timeless(run_benchmark(read_suite(tiny(tmp_path)), options=FAST).to_json())
    first = timeless(leaderboard.to_json())
    first.pop("suite"), again.pop("suite")
    assert again == first
    baseline = read_evaluation(out / "leaderboard.json")
    changes, worse = compare(first, baseline, 0.01)
    assert changes and not worse
    poorer = run_benchmark(read_suite(tiny(tmp_path, 0.0, 1.0, "poorer.toml")), options=FAST).to_json()
    changes, worse = compare(poorer, baseline, 0.01)
    assert {change.design for change in worse} == {"skyhook"}


# -- the files ---------------------------------------------------------------------------------------------------
def test_the_leaderboard_folder_holds_every_file(board):
    leaderboard, out = board
    names = {path.name for path in out.iterdir()}
    assert {"leaderboard.md", "leaderboard.html", "leaderboard.json", "leaderboard.csv", "designs"} <= names
    text = (out / "leaderboard.md").read_text()
    assert "| `skyhook` |" in text and "n/a" in text and "the suite says so" in text
    html = (out / "leaderboard.html").read_text()
    assert "<script>" in html and "sort by this column" in html
    assert "<table>" in leaderboard._repr_html_() and leaderboard.table().column("family")[0] == "passive_hard"
    rows = list(csv.DictReader((out / "leaderboard.csv").open()))
    assert {(row["family"], row["road"]) for row in rows if row["applies"] == "True"} == {
        (family, road) for family in ("passive_hard", "skyhook") for road in ("iso_c_20", "bump")}
    data = json.loads((out / "leaderboard.json").read_text())
    assert data["protocol"]["train_seeds"] == [1, 2] and data["protocol"]["test_seeds"] == [101, 102, 103]
    tuned = load_study(out / "designs/shen_quarter.toml")
    assert tuned.scenarios["iso_c_20"].seed == 101                      # at the first held-out seed
    assert set(tuned.designs) == {"baseline", "passive_hard", "skyhook"}


def test_parquet_has_the_rows_of_the_csv(board):
    pytest.importorskip("pyarrow")
    import pyarrow.parquet

    _, out = board
    table = pyarrow.parquet.read_table(out / "leaderboard.parquet")
    assert table.num_rows == len(list(csv.DictReader((out / "leaderboard.csv").open())))


def test_the_command_refuses_bad_input_in_one_line(tmp_path, capsys):
    assert main(["benchmark", str(tmp_path / "none.toml"), "--out", str(tmp_path / "out")]) == 2
    assert "no such suite file" in capsys.readouterr().err
    taken = tmp_path / "taken"
    taken.mkdir()
    (taken / "notes.txt").write_text("mine")
    assert main(["benchmark", str(tiny(tmp_path)), "--out", str(taken)]) == 2
    err = capsys.readouterr().err
    assert "--out" in err and "not a leaderboard folder" in err and (taken / "notes.txt").exists()
    assert main(["benchmark", str(tiny(tmp_path)), "--vehicle", "lorry", "--out", str(tmp_path / "new")]) == 2
    err = capsys.readouterr().err
    assert "--vehicle" in err and "no vehicle 'lorry'; vehicles: shen_quarter" in err
    assert not (tmp_path / "new").exists()


def test_the_command_writes_the_leaderboard(tmp_path, capsys):
    status = main(["benchmark", str(tiny(tmp_path)), "--quick", "--out", str(tmp_path / "out"), "--workers", "1",
                   "--no-compile", "--quiet"])
    assert status == 0
    data = json.loads((tmp_path / "out/leaderboard.json").read_text())
    assert data["quick"] and data["protocol"]["evaluations"] == 5      # quick_evaluations
    assert "leaderboard.md" in capsys.readouterr().out



def test_an_interrupted_benchmark_resumes_to_the_uninterrupted_leaderboard(tmp_path, capsys, monkeypatch):
    """Ctrl-C during the scoring keeps the finished tasks (the tunes' batches and the first realisations) in
    OUT.journal; --resume reads them back, runs the rest, and writes the uninterrupted leaderboard."""
    import mrcontrol.benchmark.run

    suite = tiny(tmp_path)
    arguments = ["benchmark", str(suite), "--workers", "1", "--no-compile", "--quiet"]
    assert main([*arguments, "--out", str(tmp_path / "whole")]) == 0
    original, calls = mrcontrol.benchmark.run.score_realisation, []

    def interrupted(*task):
        if len(calls) == 2:
            raise KeyboardInterrupt   # Ctrl-C during the third realisation
        calls.append(task[1:3])
        return original(*task)

    monkeypatch.setattr(mrcontrol.benchmark.run, "score_realisation", interrupted)
    out = tmp_path / "resumed"
    assert main([*arguments, "--out", str(out)]) == 130
    assert "the same command with --resume runs the rest" in capsys.readouterr().err and not out.exists()
    calls.clear()
    assert main([*arguments, "--out", str(out), "--resume"]) == 0
    assert len(calls) == 2 and ("iso_c_20", 0) not in calls     # the realisations kept were not run again
    whole = timeless(json.loads((tmp_path / "whole/leaderboard.json").read_text()))
    resumed = timeless(json.loads((out / "leaderboard.json").read_text()))
    assert {key: value for key, value in resumed.items() if key != "command"} == {
        key: value for key, value in whole.items() if key != "command"}
