"""The design report: outputs, atomicity, published comparison, spread over realisations."""

from __future__ import annotations

import concurrent.futures
import json
import math
from pathlib import Path

import pytest

from mrcontrol import execution, report
from mrcontrol.cli import main
from mrcontrol.study import RunOptions, load_study
from mrcontrol.errors import UserError
from mrcontrol.report import (
    Heading, Image, Items, Paragraph, PublishedFigure, SerialExecutor, Table,
    build_report, compare, heading_jumps, read_published, read_report_options, to_html, to_markdown, write_report,
)
from mrcontrol.results import ComfortFigures, DesignResult, Indices, ScenarioResult, SignalResult
from mrcontrol.report import figures as report_figures

REPO = Path(__file__).resolve().parents[1]
BENCHMARK = REPO / "designs" / "benchmark_quarter_skyhook.toml"

#: a small study: the benchmark's quarter car and damper, two roads, 1 s each, comfort scored
STUDY = f"""
model = "{REPO / 'models' / 'sosthene2018_quarter.toml'}"
sample_rate = 1000.0

[meta]
name = "report test study"
source = "tests/test_report.py"

[dampers]
wheel = "{REPO / 'models' / 'dampers' / 'shen2005.toml'}"

[designs.passive]
controller = "passive"
actuation = "passive"

[designs.skyhook]
controller = "skyhook_on_off"
actuation = "mr"

[scenarios.iso_c]
road = {{ kind = "iso8608", class = "C" }}
speed = 20.0
duration = 1.0
seed = 1

[scenarios.iso_d]
road = {{ kind = "iso8608", class = "D" }}
speed = 20.0
duration = 1.0
seed = 5

[scoring]
signals = ["body_displacement", "body_acceleration"]
baseline = "passive"
comfort = ["body_acceleration"]
"""

PUBLISHED = """
[published]
source = "made-up figures"
tolerance = 0.10

[published.ratios.iso_c.skyhook]
body_displacement = [0.75, 0.50, nan]

[[published.values]]
label = "rms body displacement, passive"
value = { value = 12.5, unit = "mm" }
unit = "m"
scenario = "iso_c"
design = "passive"
signal = "body_displacement"
index = "rms"

[[published.values]]
label = "a_w, class D over class C"
value = 2.0
scenario = "iso_d"
design = "passive"
signal = "body_acceleration"
index = "a_w"
relative_to = { scenario = "iso_c" }

[report]
realisations = 2

[[report.figures]]
title = "Suspension and damper current, first half second"
scenario = "iso_c"
signals = ["suspension_deflection", "command"]   # the passive design has no command
designs = ["skyhook"]
stop = 0.5

[[report.figures]]
title = "Body acceleration PSD, class D"
scenario = "iso_d"
signals = ["body_acceleration"]
kind = "psd"
"""


def write_study(folder: Path, extra: str = PUBLISHED) -> Path:
    path = folder / "study.toml"
    path.write_text(STUDY + extra)
    return path


@pytest.fixture(scope="module")
def study_file(tmp_path_factory) -> Path:
    return write_study(tmp_path_factory.mktemp("study"))


@pytest.fixture(scope="module")
def produced(study_file, tmp_path_factory) -> Path:
    """The report of the small study, written by the command line in this process."""
    out = tmp_path_factory.mktemp("reports") / "out"
    assert main(["report", str(study_file), "--out", str(out), "--workers", "1"]) == 0
    return out


# -- the four kinds of output ---------------------------------------------------------------------
def test_report_writes_markdown_html_json_and_figures(produced):
    results = json.loads((produced / "results.json").read_text())
    assert {"study", "models", "scenarios", "published", "spread"} <= set(results)
    assert len(results["figures"]) == 2 * 2 + 2          # time and PSD per scenario, two of [report]
    for figure in results["figures"]:
        assert (produced / figure["file"]).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    markdown = (produced / "report.md").read_text()
    # read top-down: the summary and its chart first, then the details, the sources last
    headings = ["## Summary", "## Scores", "## Published against reproduced", "## Spread over road realisations",
                "## Natural frequencies", "## Figures", "## Sources and notes"]
    positions = [markdown.index(heading) for heading in headings]
    assert positions == sorted(positions)
    assert markdown.startswith("# Design report: report test study")
    assert [line for line in markdown.splitlines() if line.startswith("## ")][0] == "## Summary"
    summary = markdown[positions[0]:positions[1]]
    assert "**2 of 4 published figures agree**" in summary and "![" in summary
    assert (produced / "published_against_reproduced.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "| iso_c | skyhook |" in summary and "| passive |" not in summary   # designs against the baseline
    levels = [len(line.split(" ")[0]) for line in markdown.splitlines() if line.startswith("#")]
    assert all(b <= a + 1 for a, b in zip(levels, levels[1:]))   # no heading jumps a level
    assert "mrcontrol report" in markdown and "shen2005.toml" in markdown and "ISO 2631-1 comfort" in markdown
    page = (produced / "report.html").read_text()
    assert page.startswith("<!DOCTYPE html>") and page.count("<table>") == markdown.count("\n|---")
    for figure in results["figures"]:
        assert f'<img src="{figure["file"]}"' in page and f"]({figure['file']})" in markdown


def test_results_hold_the_study_evaluation_and_the_seeds(produced, study_file):
    """Scores are Study.evaluate() on the nominal seeds; realisation k uses seed + k."""
    results = json.loads((produced / "results.json").read_text())
    study = load_study(study_file)
    assert results["scenarios"] == json.loads(json.dumps(study.evaluate().to_json()))
    assert results["study"]["scenarios"]["iso_c"]["seeds"] == [1, 2]
    assert results["study"]["scenarios"]["iso_d"]["seeds"] == [5, 6]
    skyhook = load_study(study_file).with_overrides(seed=2).evaluate(["iso_c"]).scenario("iso_c").design("skyhook")
    row = next(s for s in results["spread"] if (s["scenario"], s["design"], s["signal"], s["index"])
               == ("iso_c", "skyhook", "body_displacement", "rms"))
    assert row["values"][1] == skyhook.signals["body_displacement"].ratios.rms
    assert row["mean"] == pytest.approx(sum(row["values"]) / 2)
    assert row["std"] == pytest.approx(abs(row["values"][0] - row["values"][1]) / math.sqrt(2))
    # the published comparisons of the file, nan skipped: 2 ratios + 2 values
    assert [c["label"] for c in results["published"]][2:] == ["rms body displacement, passive",
                                                              "a_w, class D over class C"]
    assert results["published_summary"]["compared"] == 4


def test_modes_of_the_model_in_the_report(produced):
    """Seed 002 quarter car: body mode near 1.4 Hz and wheel hop near 16 Hz (docs/papers.md#seed-002, docs/models.md).

    1.342 and 16.39 Hz are the undamped two-mass frequencies of Table 2's values (the analytic
    formula of tests/test_vehicles.py gives them to 1e-9).
    """
    results = json.loads((produced / "results.json").read_text())
    (model,) = results["models"]
    frequencies = [mode["frequency_hz"] for mode in model["modes"]]
    assert frequencies[0] == pytest.approx(1.34, abs=0.05) and frequencies[1] == pytest.approx(16.4, abs=0.5)
    assert [mode["dominant"] for mode in model["modes"]] == ["body_heave", "wheel"]


# -- whole or not at all ------------------------------------------------------------------------
def test_figures_drawn_by_workers_equal_those_drawn_here(study_file, tmp_path):
    # the report's figures are tasks of its executor (two worker processes here): byte for byte the same PNGs
    built = build_report(load_study(study_file), realisations=1, scenarios=["iso_c"])
    assert built.figures
    here = write_report(built, tmp_path / "here")
    with execution.executor_from("local", 2) as executor:
        there = write_report(built, tmp_path / "there", executor)
    for plan in built.figures:
        assert (here / plan.filename).read_bytes() == (there / plan.filename).read_bytes()
        assert (here / plan.filename).read_bytes().startswith(b"\x89PNG")


def test_failure_while_writing_leaves_the_folder_untouched(study_file, tmp_path, monkeypatch):
    built = build_report(load_study(study_file), realisations=1, scenarios=["iso_c"])
    out = tmp_path / "out"
    out.mkdir()
    (out / "results.json").write_text("{}")                 # a previous report
    calls = []

    def failing(plan, traces, target):   # the figures are drawn into memory, then written with the rest
        calls.append(plan)
        if len(calls) == 2:
            raise RuntimeError("disk full")
        target.write(b"png")

    monkeypatch.setattr(report_figures, "draw_figure", failing)
    with pytest.raises(RuntimeError, match="disk full"):
        write_report(built, out)
    assert sorted(p.name for p in out.iterdir()) == ["results.json"]
    assert (out / "results.json").read_text() == "{}"
    assert [p.name for p in tmp_path.iterdir()] == ["out"]  # no temporary folder left behind
    calls.clear()
    with pytest.raises(RuntimeError):
        write_report(built, tmp_path / "new")
    assert not (tmp_path / "new").exists()


@pytest.mark.parametrize("extra, message", [
    ("[published.ratios.iso_x.skyhook]\nbody_displacement = [1.0, 1.0, 1.0]\n", "published.ratios.iso_x"),
    ("[published.ratios.iso_c.skyhook]\nbody_pitch = [1.0, 1.0, 1.0]\n", "published.ratios.iso_c.skyhook.body_pitch"),
    ("[published.ratios.iso_c.skyhook]\nbody_displacement = [1.0, 1.0]\n", "three ratios"),
    ("[published]\ntolerence = 0.1\n", "unknown key 'published.tolerence'"),
    ("[[published.values]]\nlabel = 'x'\nvalue = 1.0\nscenario = 'iso_c'\ndesign = 'passive'\n"
     "signal = 'body_displacement'\nindex = 'a_w'\n", "published.values[0].signal"),
    ("[[published.values]]\nlabel = 'x'\nvalue = 52.4\nunit = 'mm'\nscenario = 'iso_c'\ndesign = 'passive'\n"
     "signal = 'body_displacement'\nindex = 'rms'\n", "published.values[0].unit"),
    ("[report]\nrealisations = 0\n", "report.realisations"),
    ("[[report.figures]]\ntitle = 't'\nscenario = 'iso_c'\nsignals = ['body_displacement']\nkind = 'bode'\n",
     "report.figures[0].kind"),
])
def test_bad_published_or_report_table_exit_2_and_nothing_written(tmp_path, capsys, extra, message):
    path = write_study(tmp_path, extra)
    out = tmp_path / "out"
    out.mkdir()
    (out / "results.json").write_text("{}")
    assert main(["report", str(path), "--out", str(out), "--workers", "1"]) == 2
    error = capsys.readouterr().err
    assert error.count("\n") == 1 and message in error and str(path) in error
    assert [p.name for p in out.iterdir()] == ["results.json"]


def test_unknown_figure_signal_is_a_user_error(tmp_path):
    path = write_study(tmp_path, "[[report.figures]]\ntitle = 't'\nscenario = 'iso_c'\nsignals = ['nothing']\n")
    with pytest.raises(UserError, match="report.figures.*'nothing'"):
        build_report(load_study(path).with_overrides(duration=0.1), scenarios=["iso_c"])


@pytest.mark.parametrize("arguments, message", [
    (["--realisations", "0"], "--realisations"),
    (["--workers", "0"], "--workers"),
    (["--scenario", "nowhere"], "no scenario 'nowhere'"),
    (["--duration", "-1"], "--duration"),
])
def test_bad_options_exit_2_one_line(tmp_path, capsys, arguments, message):
    assert main(["report", str(BENCHMARK), "--out", str(tmp_path / "out"), *arguments]) == 2
    error = capsys.readouterr().err
    assert error.count("\n") == 1 and message in error
    assert not (tmp_path / "out").exists()


def test_missing_design_file_and_foreign_folder_exit_2(tmp_path, capsys):
    assert main(["report", str(tmp_path / "none.toml"), "--out", str(tmp_path / "out")]) == 2
    assert "none.toml: no such file" in capsys.readouterr().err
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "thesis.tex").write_text("keep me")
    assert main(["report", str(BENCHMARK), "--out", str(foreign), "--duration", "0.05", "--workers", "1"]) == 2
    assert "not a report folder" in capsys.readouterr().err
    assert [p.name for p in foreign.iterdir()] == ["thesis.tex"]


# -- spread: serial and parallel agree; loops built once per worker -------------------------------
def test_spread_identical_serially_and_in_parallel(monkeypatch):
    study = load_study(BENCHMARK).with_overrides(duration=1.0)
    execution.clear_loops()                                 # the workers build their own loops
    with concurrent.futures.ProcessPoolExecutor(max_workers=2) as pool:
        parallel = build_report(study, realisations=2, options=RunOptions(executor=pool))
    serial = build_report(study, realisations=2, options=RunOptions(executor=SerialExecutor()))
    assert [s.values for s in parallel.spread] == [s.values for s in serial.spread]
    assert parallel.evaluation == serial.evaluation
    assert len(serial.spread) == 4 * 3                      # skyhook: 4 signals x rms / max / d_rms
    assert all(len(set(s.values)) == 2 for s in serial.spread)  # two different roads


def test_each_closed_loop_built_once_across_seeds(monkeypatch):
    from mrcontrol.study import running

    built = []
    original = running.ClosedLoop

    def counting(*args, **kwargs):
        built.append(kwargs.get("controller"))
        return original(*args, **kwargs)

    monkeypatch.setattr(running, "ClosedLoop", counting)
    execution.clear_loops()
    build_report(load_study(BENCHMARK).with_overrides(duration=0.2), realisations=3)
    assert len(built) == 2                                  # passive and skyhook, once each


def test_a_clairvoyant_bound_runs_on_the_nominal_road_only(monkeypatch, tmp_path, solve_counter):
    # designs/savaresi2010.toml's bound, 0.3 s, 3 realisations: one solve (the nominal road), its fractions
    # in the score tables; the causal designs' spread over the 3 roads, none for the bound (an empty cache
    # folder: no solution of an earlier run)
    monkeypatch.setenv("MRCONTROL_CACHE_DIR", str(tmp_path))
    solved = solve_counter
    study = load_study(REPO / "designs" / "savaresi2010.toml").with_overrides(duration=0.3)
    built = build_report(study, realisations=3, scenarios=["iso_c_20"],
                         options=RunOptions(compile=False, executor=SerialExecutor()))
    assert len(solved) == 1
    nominal = built.evaluation.scenarios[0]
    assert nominal.design("clairvoyant").bound.achieved_fraction == 1.0
    spread_designs = {s.design for s in built.spread}
    assert "clairvoyant" not in spread_designs and "skyhook" in spread_designs
    assert all(len(s.values) == 3 for s in built.spread)
    assert "solved on the nominal road only" in to_markdown(built.blocks())


# -- published against reproduced: the arithmetic ---------------------------------------------
def entry(name: str, values: dict[str, float], a_w: dict[str, float] | None = None) -> ScenarioResult:
    """A scenario of Study.evaluate() with one signal 'x' whose rms per design is ``values``."""
    def design(design: str, rms: float) -> DesignResult:
        comfort = ComfortFigures("Wk", 1.0, (a_w or {}).get(design, 1.0), 1.0, 1.0, 1.0, "not uncomfortable")
        return DesignResult(design, {"x": SignalResult("x", Indices(rms, rms, rms), Indices(1, 1, 1), 0.0)},
                            {"x": comfort})

    return ScenarioResult(name, tuple(design(d, rms) for d, rms in values.items()))


def test_a_figure_of_a_design_on_the_nominal_road_only_is_reproduced_there():
    # a clairvoyant bound runs on realisation 0 only: a published figure of it (or relative to it) is
    # reproduced from the realisations that ran it, not refused by the others
    runs = {"road": [entry("road", {"passive": 2.0, "bound": 1.0}), entry("road", {"passive": 4.0}),
                     entry("road", {"passive": 3.0})]}
    of_bound = compare(PublishedFigure("f", 0.5, "road", "bound", "x", "rms", 0.1, reference=("road", "passive")),
                       runs)
    assert of_bound.realisations == pytest.approx((0.5,)) and of_bound.agrees
    to_bound = compare(PublishedFigure("g", 2.0, "road", "passive", "x", "rms", 0.1, reference=("road", "bound")),
                       runs)
    assert to_bound.realisations == pytest.approx((2.0,))


def test_ratio_difference_tolerance_and_side_of_one():
    runs = {"road": [entry("road", {"passive": 2.0, "A": 1.2, "B": 2.1, "C": 1.8}),
                     entry("road", {"passive": 2.0, "A": 1.0, "B": 2.3, "C": 1.6})]}

    def ratio(design, published):
        figure = PublishedFigure("f", published, "road", design, "x", "rms", 0.10, reference=("road", "passive"))
        return compare(figure, runs)

    within = ratio("A", 0.54)                               # 1.2 / 2 = 0.60
    assert within.reproduced == pytest.approx(0.60) and within.difference == pytest.approx(0.06)
    assert within.realisations == pytest.approx((0.60, 0.50))
    assert within.within_tolerance and not within.wrong_side and within.agrees and within.flag == ""
    beyond = ratio("A", 0.45)                               # 0.60 - 0.45 = 0.15 > 0.10
    assert beyond.difference == pytest.approx(0.15) and not beyond.within_tolerance and not beyond.agrees
    side = ratio("B", 0.98)                                 # 2.1 / 2 = 1.05: worse than passive, paper better
    assert side.within_tolerance and side.wrong_side and not side.agrees and side.flag == "other side of 1"
    both = ratio("B", 0.90)
    assert both.flag == "beyond tolerance, other side of 1"
    neutral = ratio("C", 1.0)                               # a published 1 has no side
    assert not neutral.wrong_side and neutral.difference == pytest.approx(-0.10) and neutral.within_tolerance
    record = side.to_json()
    assert {"label", "published", "reproduced", "difference", "within_tolerance"} <= set(record)
    assert record["wrong_side_of_1"] and record["realisations_max"] == pytest.approx(1.15)


def test_value_relative_tolerance_and_relative_to_another_run():
    # Sosthene et al. (2018) Table 4 (docs/papers.md#seed-002): rms body displacement 0.0524 m passive;
    # 0.0465 m is -11.26 %
    runs = {"paved": [entry("paved", {"passive": 0.0465}, {"passive": 0.5}),
                      entry("paved", {"passive": 0.0500}, {"passive": 0.4})],
            "rough": [entry("rough", {"passive": 0.1}, {"passive": 1.1}),
                      entry("rough", {"passive": 0.1}, {"passive": 1.0})]}
    value = PublishedFigure("rms z_s", 0.0524, "paved", "passive", "x", "rms", 0.10, relative_tolerance=True)
    found = compare(value, runs)
    assert found.relative_difference == pytest.approx((0.0465 - 0.0524) / 0.0524)
    assert not found.within_tolerance and not found.wrong_side      # absolute values have no side of 1
    assert compare(PublishedFigure("rms z_s", 0.0524, "paved", "passive", "x", "rms", 0.12,
                                   relative_tolerance=True), runs).agrees
    ratio = PublishedFigure("a_w rough / paved", 2.0, "rough", "passive", "x", "a_w", 0.10,
                            relative_tolerance=True, reference=("paved", "passive"))
    found = compare(ratio, runs)
    assert found.realisations == pytest.approx((1.1 / 0.5, 1.0 / 0.4))  # realisation k paired with k
    assert found.difference == pytest.approx(0.2) and found.allowed == pytest.approx(0.2)
    assert found.within_tolerance


def test_read_published_and_report_tables(study_file):
    study = load_study(study_file)          # the tables are read and typed when the study loads
    published = study.published
    assert published.source == "made-up figures" and published.tolerance == 0.10
    ratios = [f for f in published.figures if not f.relative_tolerance]
    assert [(f.index, f.value) for f in ratios] == [("rms", 0.75), ("max", 0.50)]   # nan: not published
    assert all(f.reference == ("iso_c", "passive") for f in ratios)
    rms, a_w = [f for f in published.figures if f.relative_tolerance]
    assert rms.value == pytest.approx(0.0125) and rms.reference is None            # 12.5 mm in SI
    assert a_w.reference == ("iso_c", "passive") and a_w.tolerance == 0.10
    options = study.report
    assert options.realisations == 2 and options.psd_band == (0.5, 80.0)
    assert options.figures[0].designs == ("skyhook",) and options.figures[0].stop == 0.5
    assert options.figures[1].designs == ("passive", "skyhook") and options.figures[1].kind == "psd"


# -- the renderer -------------------------------------------------------------------------------
def test_markdown_and_html_from_the_same_blocks():
    blocks = [Heading(2, "Scores <1>"), Paragraph("**2 of 3** agree, `x` a|b"),
              Table(("a|b", "c"), (("1", "<2>"),)), Image("f.png", "Figure"), Items(("one", ("two", ("sub",))))]
    markdown = to_markdown(blocks)
    assert "| a\\|b | c |\n|---|---|\n| 1 | <2> |" in markdown
    assert "![Figure](f.png)" in markdown and "- two\n  - sub" in markdown
    page = to_html(blocks, "T")
    assert "<h2>Scores &lt;1&gt;</h2>" in page and "<strong>2 of 3</strong>" in page and "<code>x</code>" in page
    assert "<td>&lt;2&gt;</td>" in page and '<img src="f.png" alt="Figure">' in page
    assert "<li>two<ul><li>sub</li></ul></li>" in page


def test_a_scenario_without_randomness_runs_once(tmp_path):
    # a bump without noise gives the same run for every seed: its spread has one value
    text = BENCHMARK.read_text().replace('"../models/', f'"{REPO}/models/')
    text += """
[scenarios.bump]
road = { kind = "bump", height = 0.05, width = 0.5, start = 0.2 }
speed = 10.0
duration = 1.0
"""
    path = tmp_path / "study.toml"
    path.write_text(text)
    study = load_study(path).with_overrides(duration=1.0)
    assert study.scenarios["iso_c_20"].random and not study.scenarios["bump"].random
    built = report.build_report(study, realisations=3)
    assert len(built.seeds["bump"]) == 1 and len(built.seeds["iso_c_20"]) == 3
    text = report.to_markdown(built.blocks())
    assert "Scenario bump: the same for every seed" in text and "Scenario iso_c_20 (seeds 1–3)" in text


# -- outputs checked first, stale temporary folders, clean interrupts (issue 16) ---------------------
def test_a_bad_out_is_refused_before_anything_runs(tmp_path, capsys, monkeypatch):
    target = tmp_path / "a_file"
    target.write_text("x")
    ran = []
    monkeypatch.setattr(report, "build_report", lambda *args, **kwargs: ran.append(1))
    assert main(["report", str(BENCHMARK), "--out", str(target)]) == 2
    assert "exists and is not a report folder" in capsys.readouterr().err and not ran


def test_a_stale_part_folder_of_a_crashed_write_is_removed(tmp_path):
    from mrcontrol.fileio import atomic_directory

    dead = 2 ** 22 + 12345                                   # above the usual pid range: no such process
    stale = tmp_path / f".out.{dead}.abc.part"
    stale.mkdir()
    alive = tmp_path / f".out.{__import__('os').getpid()}.def.part"   # a write in progress: kept
    alive.mkdir()
    with atomic_directory(tmp_path / "out") as folder:
        (folder / "a.txt").write_text("a")
    assert not stale.exists() and alive.exists() and (tmp_path / "out" / "a.txt").is_file()


def test_an_interrupted_report_stops_its_workers_and_leaves_nothing(tmp_path):
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "report"
    # the child takes Ctrl-C whatever this process was started with (a background job of a non-interactive
    # shell, `cmd &`, inherits SIGINT ignored, and so would the report: it then ran to its end)
    process = subprocess.Popen([sys.executable, "-m", "mrcontrol", "report", str(BENCHMARK), "--out", str(out),
                                "--realisations", "3000", "--workers", "2"],
                               stderr=subprocess.PIPE, text=True, start_new_session=True,
                               preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    time.sleep(6.0)
    process.send_signal(signal.SIGINT)
    _, err = process.communicate(timeout=30)
    assert process.returncode == 130 and err.strip().splitlines()[-1] == "mrcontrol report: interrupted"
    assert "Traceback" not in err
    assert not out.exists() and not list(tmp_path.glob(".report.*"))
    time.sleep(0.5)
    assert _in_group(process.pid) == []                      # no worker outlives it


def _in_group(group: int) -> list[int]:
    """The processes of process group ``group`` (Linux: from /proc)."""
    from pathlib import Path

    if not Path("/proc/self/stat").exists():
        pytest.skip("no /proc to list processes")
    found = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[2]) == group and fields[0] != "Z":  # the group id; a zombie has ended
            found.append(int(stat.parent.name))
    return found


def test_version_plain_help_and_a_scenario_that_does_not_swallow_the_design(capsys):
    import mrcontrol

    with pytest.raises(SystemExit) as stop:
        main(["--version"])
    assert stop.value.code == 0 and capsys.readouterr().out.strip() == f"mrcontrol {mrcontrol.__version__}"
    with pytest.raises(SystemExit):
        main(["check", "--help"])
    assert "`" not in capsys.readouterr().out               # no reStructuredText markup on a terminal
    # --scenario takes one name: the design file after it is the positional argument, not a scenario
    assert main(["report", "--scenario", "nowhere", str(BENCHMARK), "--out", "unused"]) == 2
    assert "no scenario 'nowhere'" in capsys.readouterr().err


# -- the tables checked when the study loads (issue 15) ---------------------------------------------
@pytest.mark.parametrize("extra, message", [
    ("[published]\ntolerence = 0.1\n", "unknown key 'published.tolerence'"),
    ("[published.ratios.iso_c.skyhook]\nbody_pitch = [1.0, 1.0, 1.0]\n", "published.ratios.iso_c.skyhook.body_pitch"),
    ("[report]\npsd_band = [80.0, 0.5]\n", "report.psd_band"),
    ("[[published.frequencies]]\nmodel = 'nowhere.toml'\nvalues = [1.0]\n", "published.frequencies[0].model"),
])
def test_a_bad_published_or_report_table_fails_simulate_at_once(tmp_path, capsys, extra, message):
    path = write_study(tmp_path, extra)
    assert main(["simulate", str(path), "--json"]) == 2
    captured = capsys.readouterr()
    assert captured.err.count("\n") == 1 and message in captured.err and str(path) in captured.err
    assert captured.out == "" and "Traceback" not in captured.err


def test_notes_frequencies_and_band_of_the_tables(tmp_path):
    """A ratio row may carry a note; [[published.frequencies]] names a vehicle file of the study."""
    path = write_study(tmp_path, f"""
[published.ratios.iso_c.skyhook]
body_displacement = {{ ratios = [0.75, nan, 0.5], note = "a maximum is one extreme of one record" }}

[[published.frequencies]]
model = "{REPO / 'models' / 'sosthene2018_quarter.toml'}"
values = [1.34, 16.4]
source = "Table 2"

[report]
psd_band = [1.0, 40.0]
""")
    study = load_study(path)
    assert [(f.index, f.value, f.note) for f in study.published.figures] == [
        ("rms", 0.75, "a maximum is one extreme of one record"),
        ("d_rms", 0.5, "a maximum is one extreme of one record")]
    (frequencies,) = study.published.frequencies
    assert frequencies.values == (1.34, 16.4) and study.published.frequencies_of(study.model) == frequencies
    assert study.report.psd_band == (1.0, 40.0)
    # the raw readers themselves, on a table that is not in a file
    assert read_published({}, study).figures == () and read_report_options({}, study).realisations == 1
    with pytest.raises(UserError, match="published.ratios.iso_c.skyhook.body_displacement.ratios"):
        read_published({"ratios": {"iso_c": {"skyhook": {"body_displacement": {"ratios": [1.0]}}}}}, study)


def test_the_report_defines_d_rms_with_its_unit_and_shows_published_frequencies(tmp_path):
    path = write_study(tmp_path, f"""
[published.ratios.iso_c.skyhook]
body_displacement = {{ ratios = [0.75, 0.5, 0.6], note = "made-up reason" }}

[[published.frequencies]]
model = "{REPO / 'models' / 'sosthene2018_quarter.toml'}"
values = [1.34, 16.4]
source = "Table 2"
""")
    built = build_report(load_study(path).with_overrides(duration=0.3), scenarios=["iso_c"])
    text = to_markdown(built.blocks())
    assert "**d_rms**, the rms of the signal's time derivative" in text
    # units from the vehicle: a displacement in m, its d_rms in m/s; an acceleration's d_rms in m/s³
    assert "| `body_displacement` | m |" in text and "| m/s |" in text
    assert "| `body_acceleration` | m/s² |" in text and "| m/s³ |" in text
    assert "ISO8608Road" not in text and "A random road of ISO 8608 class C at 20 m/s, for 0.3 s" in text
    # Table 2's two-mass frequencies (1.342, 16.39 Hz, test_modes_of_the_model_in_the_report) beside the model's
    assert "| mode | undamped (Hz) | published (Hz) | difference | flag |" in text
    assert "| 1 | 1.342 | 1.34 | +0.1 % | ✓ |" in text
    assert "made-up reason" in text and '<a id="published-1"></a>' in text
    assert heading_jumps(built.blocks()) == []


def test_the_warnings_of_the_runs_are_in_the_report_after_its_summary(tmp_path):
    # the on/off skyhook sampled at 100 Hz, below 10 x the car's 16.4 Hz wheel hop (docs/closedloop.md)
    path = write_study(tmp_path, "").read_text().replace("sample_rate = 1000.0", "sample_rate = 100.0")
    slow = tmp_path / "slow.toml"
    slow.write_text(path)
    built = build_report(load_study(slow).with_overrides(duration=0.5), scenarios=["iso_c"])
    text = to_markdown(built.blocks())
    assert text.index("## Summary") < text.index("## Warnings") < text.index("## Scores")
    assert "design 'skyhook', scenario 'iso_c': the controller samples at 100 Hz, below 163.9 Hz" in text
    said = built.to_json()["scenarios"]["scenarios"][0]["warnings"]
    assert any(w.startswith("design 'skyhook', scenario 'iso_c': the controller samples") for w in said)
    assert "above half the sampling rate (50 Hz)" in text   # ISO 8608's band reaches 200 Hz at 20 m/s
    fine = build_report(load_study(write_study(tmp_path, "")).with_overrides(duration=0.5), scenarios=["iso_c"])
    assert "## Warnings" not in to_markdown(fine.blocks())


def test_vehicle_signal_units_name_rotations_forces_and_commands():
    from mrcontrol.vehicles import load_vehicle

    units = load_vehicle(REPO / "models" / "stutz2011_rigid.toml").signal_units({"front": "V", "rear": "V"})
    assert (units["pitch"], units["pitch_rate"], units["pitch_acceleration"]) == ("rad", "rad/s", "rad/s²")
    assert (units["driver_displacement"], units["seat_base_acceleration"]) == ("m", "m/s²")
    assert (units["front_tyre_deflection"], units["front_road"], units["front_road_velocity"]) == ("m", "m", "m/s")
    assert units["front_passive_force"] == units["front_damper_force"] == units["front_suspension_force"] == "N"
    assert units["front_command"] == "V"


def test_a_bump_shows_the_event_window():
    """From 0.1 s before the bump to 0.25 s after the last settling time (docs/report.md)."""
    study = load_study(BENCHMARK)
    from dataclasses import replace

    from mrcontrol.roads import Bump

    bump = replace(study.scenarios["iso_c_20"], name="bump", road=Bump(height=0.05, width=0.5, start=0.5),
                   duration=10.0)
    study = replace(study, scenarios={"bump": bump})
    def settling(name, times):
        return DesignResult(name, {s: SignalResult(s, Indices(1, 1, 1), Indices(1, 1, 1), t)
                                   for s, t in times.items()})

    entry = ScenarioResult("bump", (settling("passive", {"a": 1.2, "b": 0.9}),
                                    settling("skyhook", {"a": 1.5, "b": 2.0})))
    assert report.bump_window(study, "bump", entry, ("a",)) == pytest.approx((0.4, 1.75))
    assert report.bump_window(study, "bump", entry, ("a", "b")) == pytest.approx((0.4, 2.25))
    random = load_study(BENCHMARK)
    assert report.bump_window(random, "iso_c_20", entry, ("a",)) == (0.0, None)   # a random road: all of it


def test_figure_names_are_cut_between_words():
    assert report.slug("MR-VSC front damper: desired and delivered force, voltage") == "MR-VSC_front_damper_desired_and"
    assert report.slug("x" * 50) == "x" * 40 and report.slug("???") == "figure"


def test_links_and_anchors_in_both_renderers():
    blocks = [Paragraph("see [row 2](#published-2) and a [bracket"),
              Table(("a",), (("1",), ("2",)), ("", "published-2"))]
    markdown, page = to_markdown(blocks), to_html(blocks, "T")
    assert "[row 2](#published-2)" in markdown and '| <a id="published-2"></a>2 |' in markdown
    assert '<a href="#published-2">row 2</a> and a [bracket' in page and '<tr id="published-2"><td>2</td>' in page


def test_a_note_on_one_index_of_a_ratio_row(tmp_path):
    path = write_study(tmp_path, """
[published.ratios.iso_c.skyhook]
note = "for the whole design"
body_displacement = { ratios = [0.75, 0.5, 0.6], note = { max = "one extreme of one record" } }
""")
    notes = [f.note for f in load_study(path).published.figures]
    assert notes == ["for the whole design", "one extreme of one record; for the whole design", "for the whole design"]
    bad = write_study(tmp_path, '[published.ratios.iso_c.skyhook]\nbody_displacement = { ratios = [1, 1, 1], '
                                'note = { peak = "x" } }\n')
    with pytest.raises(UserError, match="published.ratios.iso_c.skyhook.body_displacement.note.peak"):
        load_study(bad)
