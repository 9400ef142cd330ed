"""`mrcontrol tune` and `mrcontrol pareto`: the objective language, a tune against a fine grid,
the tuned design file, the fronts, bad input."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import pytest

from mrcontrol.cli import main
from mrcontrol.study import RunOptions, load_study
from mrcontrol.errors import UserError
from mrcontrol.pareto import non_dominated, pareto
from mrcontrol.sweep import sweep
from mrcontrol.study.objectives import parse_constraint, parse_objective
from mrcontrol.tune import parse_bound, tune, tuned_file

ROOT = Path(__file__).resolve().parents[1]
QUARTER = ROOT / "designs/controllers_quarter.toml"
SHORT = 0.5  # s: every run here; the 10-s figures are in docs/tuning.md


def run(capsys, *arguments):
    status = main([*map(str, arguments)])
    captured = capsys.readouterr()
    return status, captured.out, captured.err


# -- the objective language ------------------------------------------------------------------------
RUN = {"design": {"body_acceleration": {"rms": 2.0, "max": 5.0, "a_w": 1.5},
                  "tyre_deflection": {"rms": 0.004}},
       "baseline": {"body_acceleration": {"rms": 4.0, "max": 4.0, "a_w": 2.0},
                    "tyre_deflection": {"rms": 0.002}}}


@pytest.mark.parametrize("text, expected", [
    ("body_acceleration.rms", 2.0),
    ("a_w", 1.5),                                            # of the comfort signal
    ("body_acceleration.rms + 0.5 * tyre_deflection.rms", 2.002),
    ("ratio(body_acceleration.rms)", 0.5),
    ("ratio(tyre_deflection.rms) - 1", 1.0),
    ("ratio(body_acceleration.rms + body_acceleration.max)", 7.0 / 8.0),
    ("-(a_w) * 2 / 4", -0.75),
    ("2 * ratio(a_w) + ratio(body_acceleration.max)", 2 * 0.75 + 1.25),
])
def test_objectives_compute_what_they_say(text, expected):
    assert parse_objective(text).value(RUN, "body_acceleration") == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("text, words", [
    ("__import__('os').system('true')", "only function is ratio"),
    ("open('x')", "only function is ratio"),
    ("body_acceleration.speed", "unknown index 'speed'"),
    ("rms", "unknown name 'rms'"),
    ("a_w +", "not an expression"),
    ("a_w < 1", "a comparison"),
    ("'a_w'", "is not a number"),
    ("ratio(ratio(a_w))", "inside ratio"),
    ("ratio(a_w, a_w)", "one expression"),
    ("a_w ** 2", "not allowed"),
    ("(lambda: 1)()", "only function"),
    ("", "expected an expression"),
])
def test_bad_objectives_are_refused_in_one_line(text, words):
    with pytest.raises(UserError) as error:
        parse_objective(text)
    assert words in str(error.value) and "\n" not in str(error.value)


def test_constraints():
    constraint = parse_constraint("ratio(tyre_deflection.rms) <= 1.05")
    assert (constraint.symbol, constraint.bound) == ("<=", 1.05)
    assert constraint.holds(1.05) and not constraint.holds(1.06)
    assert constraint.violation(1.05) == 0 and constraint.violation(1.155) == pytest.approx(0.1)
    assert parse_constraint("a_w > -2").bound == -2.0
    for text in ("a_w", "a_w <= tyre_deflection.rms", "0 < a_w < 1", "a_w == 1"):
        with pytest.raises(UserError):
            parse_constraint(text)


def test_expressions_are_checked_against_the_study():
    study = load_study(QUARTER)
    parse_objective("a_w + tyre_deflection.max").check(study, "objective")
    with pytest.raises(UserError, match="no 'seat_acceleration'"):
        parse_objective("seat_acceleration.rms").check(study, "objective")
    with pytest.raises(UserError, match="comfort has no 'tyre_deflection'"):
        parse_objective("tyre_deflection.a_w").check(study, "objective")


def test_bounds():
    assert parse_bound("c_sky=0:10000", "skyhook").key == "c_sky"
    for spec in ("designs.hybrid.alpha=0:1", "designs.skyhook.c_sky=5:1", "c_sky=0:x", "c_sky=1:2:3"):
        with pytest.raises(UserError):
            parse_bound(spec, "skyhook")


# -- a tune that can fail: the known optimum of a cheap case ----------------------------------------
@pytest.fixture(scope="module")
def grid():
    """The skyhook of QUARTER over c_sky = 0, 500, ..., 10000 N s/m (SHORT runs, seed 1): c_sky -> row."""
    rows = sweep(load_study(QUARTER), {"designs.skyhook.c_sky": [500.0 * k for k in range(21)]}, designs=["skyhook"],
                 options=RunOptions(duration=SHORT, compile=False))
    return {r["designs.skyhook.c_sky"]: r for r in rows if r["design"] == "skyhook"}


def test_tune_finds_the_optimum_a_fine_grid_brackets(grid):
    # Asking for the tyre-deflection ratio the skyhook has at c_sky = 6000 N s/m: every gain below
    # gives a higher ratio and every gain above a lower one (checked on the grid), so the optimum
    # of (ratio - target)^2 is at 6000, inside the bounds, and is 0 there.
    ratios = {c: row["tyre_deflection.rms_ratio"] for c, row in grid.items()}
    target = ratios[6000.0]
    assert all(r > target for c, r in ratios.items() if c < 6000) and all(r < target for c, r in ratios.items()
                                                                          if c > 6000), "pick another target"
    best_grid = min((r - target) ** 2 for c, r in ratios.items() if c != 6000.0)
    objective = f"(ratio(tyre_deflection.rms) - {target!r}) * (ratio(tyre_deflection.rms) - {target!r})"
    result = tune(load_study(QUARTER), "skyhook", ["designs.skyhook.c_sky=0:10000"], objective, realisations=1,
                  evaluations=20, options=RunOptions(duration=SHORT, compile=False))
    assert result.evaluations <= 22
    assert result.objective < best_grid / 10   # far better than any other grid point
    assert result.parameters["designs.skyhook.c_sky"] == pytest.approx(6000.0, abs=250.0)


def test_constraints_bind_and_the_tuned_file_simulates_as_the_override(tmp_path, capsys):
    # Unconstrained, a_w is lowest at the lowest gains here; the tyre ratio at most its value at
    # 3000 N s/m leaves only c_sky >= 3000 (checked on the grid), where the grid's best a_w is at 3000.
    # 2-s runs: at 0.5 s a_w is too bumpy in c_sky for a budget of 40 (the clipped law is piecewise
    # constant in the gain at a fine scale).
    rows = sweep(load_study(QUARTER), {"designs.skyhook.c_sky": [1000.0 * k for k in range(11)]},
                 designs=["skyhook"], options=RunOptions(duration=2.0, compile=False))
    grid = {r["designs.skyhook.c_sky"]: r for r in rows if r["design"] == "skyhook"}
    ratios = {c: row["tyre_deflection.rms_ratio"] for c, row in grid.items()}
    limit = ratios[3000.0]
    feasible = {c: row["body_acceleration.a_w"] for c, row in grid.items() if ratios[c] <= limit}
    assert min(feasible) == 3000.0 and min(feasible, key=feasible.get) == 3000.0
    assert min(row["body_acceleration.a_w"] for row in grid.values()) < feasible[3000.0]   # the constraint binds
    out = tmp_path / "sub" / "tuned.toml"
    out.parent.mkdir()
    constraint = f"ratio(tyre_deflection.rms) <= {limit!r}"
    status, printed, err = run(capsys, "tune", QUARTER, "--design", "skyhook", "--param", "c_sky=0:10000",
                               "--objective", "a_w", "--constraint", constraint,
                               "--realisations", "1", "--duration", "2", "--evaluations", "40",
                               "--executor", "serial", "--no-compile", "--out", out, "--json")
    assert status == 0, err
    import json

    result = json.loads(printed)
    assert set(result) == {"design", "parameters", "objective", "constraints", "evaluations", "seconds"}
    c_sky = result["parameters"]["designs.skyhook.c_sky"]
    assert result["constraints"][constraint] <= limit
    assert result["objective"] <= feasible[3000.0]     # at least as good as the grid's best feasible point
    assert 3000.0 <= c_sky < 3500.0
    assert "tune:" in err  # progress on standard error
    # the tuned file: relative paths rewritten, loads, and scores as the original with the override
    tuned = load_study(out).with_overrides(duration=SHORT)
    assert tuned.designs["skyhook"].controller.c_sky == c_sky
    original = load_study(QUARTER, {"designs.skyhook.c_sky": c_sky}).with_overrides(duration=SHORT)
    keep = ("passive", "skyhook")

    def scores(study):
        from dataclasses import replace
        study = replace(study, designs={n: d for n, d in study.designs.items() if n in keep})
        return [d.signals for d in study.evaluate(options=RunOptions(compile=False)).scenarios[0].designs]

    assert scores(tuned) == scores(original)
    assert run(capsys, "simulate", out, "--duration", "0.2", "--no-compile")[0] == 0


# -- pareto -------------------------------------------------------------------------------------------
def test_non_dominated_against_brute_force():
    import random

    generator = random.Random(4)
    points = [(generator.random(), generator.random()) for _ in range(60)] + [(0.5, 0.5), (0.5, 0.5)]
    flags = non_dominated(points)
    for (x, y), flag in zip(points, flags):
        beaten = any(a <= x and b <= y and (a, b) != (x, y) for a, b in points)
        assert flag == (not beaten)
    assert non_dominated([(1.0, 1.0), (math.nan, 0.0)]) == [True, False]


def test_pareto_families_passive_family_and_the_csv(tmp_path, capsys):
    small = tmp_path / "small.toml"
    text = QUARTER.read_text().replace('"../models/', f'"{ROOT}/models/')
    start, stop = text.index("[designs.groundhook]"), text.index("[scenarios.iso_c_20]")
    kept = text[:start] + text[stop:]
    if "# -- the clairvoyant bounds" in kept:          # the bound's block warm-starts from a design cut here
        kept = kept[: kept.index("# -- the clairvoyant bounds")]
    small.write_text(kept)                             # passive, skyhook_on_off, skyhook
    front, figure = tmp_path / "front.csv", tmp_path / "front.png"
    status, printed, err = run(capsys, "pareto", small, "--axes", "a_w,ratio(tyre_deflection.rms)",
                               "--realisations", "1", "--duration", SHORT, "--executor", "serial",
                               "--no-compile", "--out", front, "--plot", figure)
    assert status == 0, err
    assert figure.stat().st_size > 0
    with open(front, newline="") as stream:
        rows = list(csv.DictReader(stream))
    kinds = {}
    for row in rows:
        kinds.setdefault((row["family"], row["kind"]), []).append(row)
    assert {k: len(v) for k, v in kinds.items()} == {("passive", "baseline"): 1, ("skyhook_on_off", "design"): 1,
                                                     ("skyhook", "family"): 9, ("passive_command", "passive"): 9}
    assert kinds[("passive", "baseline")][0]["ratio(tyre_deflection.rms)"] == "1.0"
    # skyhook at c_sky = 0 asks for no force: the damper at its lowest command, the passive family's first point
    sky0 = kinds[("skyhook", "family")][0]
    low = kinds[("passive_command", "passive")][0]
    assert sky0["parameters"] == "designs.skyhook.c_sky=0.0" and low["parameters"] == "command=0.0"
    assert (sky0["a_w"], sky0["ratio(tyre_deflection.rms)"]) == (low["a_w"], low["ratio(tyre_deflection.rms)"])
    assert kinds[("passive_command", "passive")][-1]["parameters"] == "command=2.5"   # the Shen damper's 2.5 A
    # the flags: front within the family, overall across every point
    points = [(float(r["a_w"]), float(r["ratio(tyre_deflection.rms)"])) for r in rows]
    for i, row in enumerate(rows):
        family = [p for p, r in zip(points, rows) if r["family"] == row["family"]]
        x, y = points[i]
        dominated = any(a <= x and b <= y and (a < x or b < y) for a, b in family)
        assert row["front"] == str(int(not dominated))
        dominated = any(a <= x and b <= y and (a < x or b < y) for a, b in points)
        assert row["overall"] == str(int(not dominated))
    assert "points" in printed


def test_pareto_of_one_design_over_its_grid():
    points = pareto(load_study(QUARTER), "a_w,tyre_deflection.rms", "hybrid", ["designs.hybrid.alpha=0:1:3"],
                    realisations=1, options=RunOptions(duration=SHORT, compile=False))
    assert [p.settings for p in points] == [(("designs.hybrid.alpha", v),) for v in (0.0, 0.5, 1.0)]
    assert all(p.family == "hybrid" and math.isfinite(p.x) and math.isfinite(p.y) for p in points)


# -- bad input: one line, exit 2 ------------------------------------------------------------------------
@pytest.mark.parametrize("arguments, words", [
    (["tune", QUARTER, "--design", "skyhook", "--param", "c_sky=0:1e4", "--objective", "os.system"],
     "unknown index 'system'"),
    (["tune", QUARTER, "--design", "nope", "--param", "c_sky=0:1e4"], "no design 'nope'"),
    (["tune", QUARTER, "--design", "passive", "--param", "c_sky=0:1e4"], "the baseline"),
    (["tune", QUARTER, "--design", "skyhook", "--param", "c_ground=0:1e4"], "has no 'c_ground'"),
    (["tune", QUARTER, "--design", "skyhook", "--param", "c_sky=-5:1e4"], "c_sky"),
    (["tune", QUARTER, "--design", "skyhook", "--param", "c_sky=0:1e4", "--constraint", "a_w"], "EXPR <= NUMBER"),
    (["tune", QUARTER, "--design", "skyhook", "--param", "c_sky=0:1e4", "--out", "/no/such/t.toml"], "no folder"),
    (["pareto", QUARTER, "--axes", "a_w", "--out", "f.csv"], "two expressions"),
    (["pareto", QUARTER, "--axes", "a_w,speed", "--out", "f.csv"], "unknown name"),
    (["pareto", QUARTER, "--axes", "a_w,a_w", "--param", "designs.skyhook.c_sky=0:1:2", "--out", "f.csv"],
     "--design"),
    (["pareto", QUARTER, "--axes", "a_w,a_w", "--design", "skyhook", "--param", "designs.hybrid.alpha=0:1:2",
      "--out", "f.csv"], "designs.skyhook.KEY"),
    (["pareto", QUARTER, "--axes", "a_w,a_w", "--out", "/no/such/f.csv"], "no folder"),
])
def test_bad_input_exits_2_with_one_line(capsys, arguments, words, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)   # the relative outputs (f.csv) are written nowhere but here
    status, printed, err = run(capsys, *arguments)
    assert status == 2
    assert words in err and err.count("\n") == 1 and "Traceback" not in err


def test_tuned_file_refuses_a_missing_folder(tmp_path):
    with pytest.raises(UserError, match="no folder"):
        tuned_file(QUARTER, "skyhook", {"designs.skyhook.c_sky": 1.0}, tmp_path / "no" / "t.toml")


def test_no_feasible_candidate_exits_2(capsys):
    status, printed, err = run(capsys, "tune", QUARTER, "--design", "skyhook", "--param", "c_sky=0:10000",
                               "--constraint", "ratio(tyre_deflection.rms) <= 0.5", "--realisations", "1",
                               "--duration", "0.2", "--evaluations", "6", "--executor", "serial", "--no-compile")
    assert status == 2 and "no candidate met every constraint" in err and printed == ""


def test_pareto_on_worker_processes_gives_the_serial_csv(tmp_path, capsys):
    common = ["pareto", QUARTER, "--axes", "a_w,tyre_deflection.max", "--design", "skyhook",
              "--param", "designs.skyhook.c_sky=1000,4000,8000", "--realisations", "2", "--duration", "0.3",
              "--no-compile"]
    serial, pooled = tmp_path / "serial.csv", tmp_path / "pooled.csv"
    assert run(capsys, *common, "--executor", "serial", "--out", serial)[0] == 0
    assert run(capsys, *common, "--executor", "local", "--workers", "2", "--out", pooled)[0] == 0
    assert serial.read_bytes() == pooled.read_bytes()


def test_a_scenario_the_seed_does_not_change_runs_once_for_every_realisation(tmp_path):
    from mrcontrol.study.candidates import Candidates

    bump = tmp_path / "bump.toml"
    text = QUARTER.read_text().replace('"../models/', f'"{ROOT}/models/')
    text = text.replace('road = { kind = "iso8608", class = "C", resolution = 64 }',
                        'road = { kind = "bump", preset = "seed_002", start = 0.1 }')
    bump.write_text(text)
    totals = []
    options = RunOptions(duration=SHORT, compile=False, progress=lambda done, total: totals.append(total))
    study = load_study(bump)
    assert not study.scenarios["iso_c_20"].random
    runs, = Candidates(study, ("iso_c_20",), 3, options).runs([(study, "skyhook")])
    # one run of the baseline and one of the candidate, standing for the three realisations
    assert set(totals) == {2} and len(runs) == 3 and runs[0] is runs[2]
    random = load_study(QUARTER)
    assert random.scenarios["iso_c_20"].random
    candidates = Candidates(random, ("iso_c_20",), 3, options)
    totals.clear()
    runs, = candidates.runs([(random, "skyhook")])
    assert set(totals) == {6} and len(runs) == 3 and runs[0] != runs[1]     # seeds 1, 2, 3: three roads, each
    assert len({id(run["baseline"]) for run in runs}) == 3                   # with its own baseline run
    # the baseline runs once per realisation, not once per candidate: two candidates in one batch take 3
    # baseline runs and 2 x 3 of their own (9), where a baseline run beside each candidate's took 2 x 3 of
    # each (12); the baseline runs are halved, and both candidates read the same ones
    other = random.with_values({"designs.skyhook.c_sky": 2000.0})
    totals.clear()
    first, second, baseline = Candidates(random, ("iso_c_20",), 3, options).runs(
        [(random, "skyhook"), (other, "skyhook"), (random, random.baseline)])
    assert len(set(totals)) == 1
    baseline_runs = totals[0] - 2 * 3
    assert baseline_runs == 3 and 2 * baseline_runs == 2 * 3
    assert all(a["baseline"] is b["baseline"] for a, b in zip(first, second))
    assert first != second and [run["design"] for run in first] == [run["design"] for run in runs]
    # the baseline as a candidate (the very study object) reuses the baseline's runs: no run of its own
    assert all(run["design"] is run["baseline"] is a["baseline"] for run, a in zip(baseline, first))
    # and a later batch of the same candidates runs no baseline again (a tune's generations)
    totals.clear()
    again, = candidates.runs([(other, "skyhook")])
    assert set(totals) == {3} and all(a["baseline"] is b["baseline"] for a, b in zip(again, runs))
    assert [run["design"] for run in again] == [run["design"] for run in second]
