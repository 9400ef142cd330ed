"""Results that show themselves and tables in columns (issue 29, items 4 and 5).

The HTML tables, the frames and the figures are read back and held against the results they show (each design's
ratio in the HTML is the Evaluation's, to the digits shown; a bar's height is the ratio); the CSV, the frame and
the Parquet file of one table are equal, value for value. pandas is in the test extra; pyarrow is optional (the
Parquet tests skip without it, and its absence is simulated to check the one-line refusal).
"""

from __future__ import annotations

import csv
import math
import sys
from html.parser import HTMLParser
from pathlib import Path
from types import SimpleNamespace

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")

from mrcontrol.cli import main  # noqa: E402 - after the backend
from mrcontrol.errors import UserError  # noqa: E402
from mrcontrol.pareto import Front, Point, write_csv as write_front_csv, write_table as write_front  # noqa: E402
from mrcontrol.results import Evaluation  # noqa: E402
from mrcontrol.robust import write_table as write_robust  # noqa: E402
from mrcontrol.study import RunOptions, load_study  # noqa: E402
from mrcontrol.sweep import SweepResult, sweep, write_csv  # noqa: E402
from mrcontrol.tables import Table, csv_cell, ratio_table  # noqa: E402
from mrcontrol.tune import TuneResult  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
AJAYI = ROOT / "designs/ajayi.toml"
BENCHMARK = ROOT / "designs/benchmark_quarter_skyhook.toml"
FAST = RunOptions(duration=0.3, compile=False)


class Cells(HTMLParser):
    """The rows of an HTML table: each a list of the texts of its ``th`` and ``td`` cells (the header rows too)."""

    def __init__(self, text: str):
        super().__init__()
        self.rows: list[list[str]] = []
        self.cell: list[str] | None = None
        self.feed(text)

    def handle_starttag(self, tag, attrs):
        if tag == "tr":
            self.rows.append([])
        elif tag in ("td", "th"):
            self.cell = []

    def handle_endtag(self, tag):
        if tag in ("td", "th") and self.cell is not None:
            self.rows[-1].append("".join(self.cell))
            self.cell = None

    def handle_data(self, data):
        if self.cell is not None:
            self.cell.append(data)


def body_rows(text: str, header_rows: int) -> list[list[str]]:
    return Cells(text).rows[header_rows:]


def shown(value) -> str:
    """What the HTML shows of a number."""
    return "" if value is None else f"{value:.4g}"


@pytest.fixture(scope="module")
def ajayi():
    """ajayi.toml on two scenarios (five designs, ten scored signals, four comfort signals), 0.3 s, with the runs."""
    study = load_study(AJAYI).with_overrides(duration=0.3).only(["skyhook", "skyhook_20000", "semi_active", "on_off"])
    responses: dict = {}
    evaluation = study.evaluate(["highway_80", "gravel_80"], responses=responses, options=FAST)
    return study, evaluation, responses


# -- Evaluation and ScenarioResult ----------------------------------------------------------------------------------
def test_the_html_table_holds_each_designs_figures_and_ratios(ajayi):
    study, evaluation, _ = ajayi
    text = evaluation._repr_html_()
    rows = body_rows(text, 2)                        # two header rows: the signals, then their figures
    columns = evaluation.table().columns
    assert len(rows) == sum(len(s.designs) for s in evaluation.scenarios) == 10
    for scenario in evaluation.scenarios:
        base = scenario.design(study.baseline)
        for design in scenario.designs:
            (cells,) = [row for row in rows if row[:2] == [scenario.name, design.name]]
            cell = dict(zip(columns, cells))
            for name, signal in design.signals.items():
                assert cell[f"{name}.rms"] == shown(signal.indices.rms)
                assert cell[f"{name}.rms_ratio"] == shown(signal.ratios.rms)
            for name, figures in design.comfort.items():
                assert cell[f"{name}.a_w"] == shown(figures.a_w)
                assert cell[f"{name}.a_w_ratio"] == shown(figures.a_w / base.comfort[name].a_w)
    # the table itself holds the values to the bit
    for row in evaluation.table().dicts():
        design = evaluation.scenario(row["scenario"]).design(row["design"])
        assert all(row[f"{n}.rms_ratio"] == s.ratios.rms for n, s in design.signals.items())
    assert "achieved_fraction" not in columns        # no bound among these designs


def test_a_scenario_shows_its_own_rows_and_finds_its_baseline(ajayi):
    study, evaluation, _ = ajayi
    scenario = evaluation.scenario("gravel_80")
    assert scenario.baseline == study.baseline
    own = scenario.table().dicts()
    assert own == [row for row in evaluation.table().dicts() if row["scenario"] == "gravel_80"]
    assert len(body_rows(scenario._repr_html_(), 2)) == len(scenario.designs)
    frame = scenario.to_pandas()
    whole = evaluation.to_pandas()
    assert frame.reset_index(drop=True).equals(whole[whole.scenario == "gravel_80"].reset_index(drop=True))


def test_the_bars_are_the_ratios_of_each_design_but_the_baseline(ajayi):
    study, evaluation, _ = ajayi
    figure = evaluation.plot()
    table = evaluation.table()
    quantities = [c for c in table.columns if c.endswith("_ratio")]
    assert len(figure.axes) == len(evaluation.scenarios)
    for axis, scenario in zip(figure.axes, evaluation.scenarios):
        others = [d for d in scenario.designs if d.name != study.baseline]
        heights = [bar.get_height() for bar in axis.patches]
        assert len(heights) == len(others) * len(quantities)
        rows = {row["design"]: row for row in table.dicts() if row["scenario"] == scenario.name}
        expected = [rows[d.name][q] for d in others for q in quantities]
        assert heights == pytest.approx(expected, rel=1e-12)
        assert [label.get_text() for label in axis.get_xticklabels()] == [q.removesuffix("_ratio") for q in quantities]
    single = evaluation.scenario("highway_80").plot()
    assert len(single.axes) == 1 and len(single.axes[0].patches) == len(others) * len(quantities)


def test_a_bound_gives_the_achieved_fraction_column():
    def design(name, rms, ratio, fraction, bounded=True):
        entry = {"name": name, "indices": {"x": {"rms": rms, "max": 1.0, "d_rms": 1.0}},
                 "relative": {"x": {"rms": ratio, "max": 1.0, "d_rms": 1.0}}, "settling_time": {"x": 0.0}}
        return {**entry, "bound": "clairvoyant", "objective": 1.0, "achieved_fraction": fraction} if bounded else entry

    data = {"file": "f.toml", "baseline": "passive", "scenarios": [{"name": "road", "designs": [
        design("passive", 2.0, 1.0, 0.0), design("skyhook", 1.5, 0.75, 0.4), design("clairvoyant", 1.0, 0.5, 1.0),
        design("pid", 1.8, 0.9, None), design("unbounded", 1.9, 0.95, None, bounded=False)]}]}
    evaluation = Evaluation.from_json(data)
    table = evaluation.table()
    assert table.columns[-1] == "achieved_fraction"
    assert table.column("achieved_fraction") == [0.0, 0.4, 1.0, None, None]
    rows = body_rows(evaluation._repr_html_(), 2)
    assert [row[-1] for row in rows] == ["0", "0.4", "1", "", ""]
    assert [row[3] for row in rows] == ["1", "0.75", "0.5", "0.9", "0.95"]


def test_warnings_show_under_the_table():
    evaluation = Evaluation.from_json({"file": "f.toml", "baseline": "p", "scenarios": [{"name": "r", "designs": [
        {"name": "p", "indices": {"x": {"rms": 1.0, "max": 1.0, "d_rms": 1.0}},
         "relative": {"x": {"rms": 1.0, "max": 1.0, "d_rms": 1.0}}, "settling_time": {"x": 0.0}}],
        "warnings": ["design 'p' ran <again>"]}]})
    assert "<li>design &#x27;p&#x27; ran &lt;again&gt;</li>" in evaluation._repr_html_()


# -- Response --
def test_a_response_plots_the_signals_asked_for_and_overlays_another(ajayi):
    study, _, responses = ajayi
    passive, skyhook = responses[("highway_80", study.baseline)], responses[("highway_80", "skyhook")]
    figure = passive.plot(signals=["body_acceleration", "seat_acceleration"], label="passive")
    assert [axis.get_ylabel() for axis in figure.axes] == ["body_acceleration", "seat_acceleration"]
    skyhook.plot(["body_acceleration", "seat_acceleration"], ax=figure.axes, label="skyhook")
    for axis, name in zip(figure.axes, ["body_acceleration", "seat_acceleration"]):
        first, second = axis.get_lines()
        assert np.array_equal(first.get_xdata(), passive.time) and np.array_equal(first.get_ydata(), passive[name])
        assert np.array_equal(second.get_ydata(), skyhook[name]) and first.get_color() != second.get_color()
        assert [t.get_text() for t in axis.get_legend().get_texts()] == ["passive", "skyhook"]
    assert len(passive.plot("body_acceleration").axes) == 1
    assert len(passive.plot().axes) == len(passive.signals)
    with pytest.raises(UserError, match="no signal 'nope'"):
        passive.plot(["nope"])
    with pytest.raises(UserError, match="ax: 2 axes for 1 signals"):
        passive.plot(["body_acceleration"], ax=figure.axes)
    frame = passive.to_pandas()
    assert frame.index.name == "time" and frame["seat_acceleration"].tolist() == passive["seat_acceleration"].tolist()


def test_without_pandas_one_line_says_how_to_install_it(ajayi, monkeypatch):
    _, evaluation, responses = ajayi
    monkeypatch.setitem(sys.modules, "pandas", None)          # import pandas: ImportError
    for frame in (evaluation.to_pandas, evaluation.scenarios[0].to_pandas, next(iter(responses.values())).to_pandas,
                  evaluation.table().to_pandas, SweepResult([{"a": 1.0}]).to_pandas, Front([]).to_pandas):
        with pytest.raises(UserError) as error:
            frame()
        assert "pip install pandas" in str(error.value) and "\n" not in str(error.value)


# -- sweeps --
@pytest.fixture(scope="module")
def swept():
    return sweep(load_study(AJAYI), ["scenarios.highway_80.speed=10:20:2"], ["highway_80"], designs=["skyhook"],
                 options=FAST)


def test_a_sweep_shows_its_designs_against_the_baseline_at_each_point(swept):
    pandas = pytest.importorskip("pandas")
    assert isinstance(swept, SweepResult) and swept.baseline == "passive"
    speed = "scenarios.highway_80.speed"
    table = swept.table()
    assert table.columns[:3] == (speed, "scenario", "design")
    for row, entry in zip(swept, table.dicts()):
        base = next(r for r in swept if r["design"] == "passive" and r[speed] == row[speed])
        assert entry["seat_acceleration.a_w_ratio"] == row["seat_acceleration.a_w"] / base["seat_acceleration.a_w"]
        assert entry["body_acceleration.rms_ratio"] == row["body_acceleration.rms_ratio"]
    rows = body_rows(swept._repr_html_(), 2)
    assert [row[2] for row in rows] == [row["design"] for row in swept]
    assert [row[4] for row in rows] == [shown(row["body_acceleration.rms_ratio"]) for row in swept]
    figure = swept.plot(indices=("rms_ratio",), signals=["body_acceleration"])
    (axis,) = [a for a in figure.axes if a.get_visible()]
    lines = {line.get_label(): list(line.get_ydata()) for line in axis.get_lines()}
    assert lines["skyhook highway_80"] == [r["body_acceleration.rms_ratio"] for r in swept if r["design"] == "skyhook"]
    assert isinstance(swept.to_pandas(), pandas.DataFrame)


def test_a_sweeps_frame_is_its_csv(swept, tmp_path):
    pandas = pytest.importorskip("pandas")
    write_csv(swept, tmp_path / "rows.csv")
    frame = swept.to_pandas()
    pandas.testing.assert_frame_equal(frame, pandas.read_csv(tmp_path / "rows.csv"))
    assert list(frame.columns) == list(swept[0])
    with open(tmp_path / "rows.csv", newline="") as stream:
        assert [row["body_acceleration.max"] for row in csv.DictReader(stream)] == [
            repr(row["body_acceleration.max"]) for row in swept]


def test_a_sweeps_parquet_file_is_its_csv(swept, tmp_path):
    pandas = pytest.importorskip("pandas")
    pytest.importorskip("pyarrow")
    swept.write(tmp_path / "rows.parquet")
    swept.write(tmp_path / "rows.csv")
    back = pandas.read_parquet(tmp_path / "rows.parquet")
    pandas.testing.assert_frame_equal(back, pandas.read_csv(tmp_path / "rows.csv"))
    assert back["seat_acceleration.band"].tolist() == [row["seat_acceleration.band"] for row in swept]
    assert back["body_acceleration.rms"].tolist() == [row["body_acceleration.rms"] for row in swept]


def test_mrcontrol_sweep_writes_parquet_with_the_csvs_columns(tmp_path, capsys):
    pandas = pytest.importorskip("pandas")
    pytest.importorskip("pyarrow")
    common = ["sweep", str(BENCHMARK), "--param", "scenarios.iso_c_20.speed=10:20:2", "--duration", "0.2",
              "--workers", "1", "--no-compile", "--quiet"]
    assert main([*common, "--out", str(tmp_path / "a.parquet")]) == 0
    assert main([*common, "--out", str(tmp_path / "a.csv")]) == 0
    capsys.readouterr()
    pandas.testing.assert_frame_equal(pandas.read_parquet(tmp_path / "a.parquet"), pandas.read_csv(tmp_path / "a.csv"))


@pytest.mark.parametrize("command", [
    ["sweep", str(BENCHMARK), "--param", "scenarios.iso_c_20.speed=10:20:2"],
    ["pareto", str(BENCHMARK), "--axes", "body_acceleration.rms,tyre_deflection.rms"],
    ["robust", str(ROOT / "designs/controllers_quarter.toml"), "--samples", "2"]])
def test_parquet_without_pyarrow_is_one_line_before_anything_runs(command, tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "pyarrow", None)       # find_spec: None; import pyarrow: ImportError
    ran = []
    monkeypatch.setattr("mrcontrol.study.load_study", lambda *a, **k: ran.append(a))   # not reached
    out = tmp_path / "rows.parquet"
    status = main([*command, "--out", str(out)])
    err = capsys.readouterr().err
    assert status == 2 and "pip install pyarrow" in err and err.count("\n") == 1 and "Traceback" not in err
    assert f"--out {out}: Parquet needs pyarrow" in err
    assert not ran and not out.exists() and list(tmp_path.iterdir()) == []


def test_writing_parquet_without_pyarrow_is_one_line(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "pyarrow", None)
    with pytest.raises(UserError, match=r"rows.parquet: Parquet needs pyarrow \(pip install pyarrow\)"):
        SweepResult([{"a": 1.0}]).write(tmp_path / "rows.parquet")
    assert list(tmp_path.iterdir()) == []


# -- fronts --
AXES = ("a_w", "ratio(tyre_deflection.rms)")
POINTS = [Point("passive", "passive", (), "baseline", "passive", 1.0, 1.0, True, True),
          Point("skyhook", "skyhook", (("designs.skyhook.c_sky", 0.0),), "family", "mr", 1.2, 0.9, True, False),
          Point("skyhook", "skyhook", (("designs.skyhook.c_sky", 5000.0),), "family", "mr", 0.7, 1.1, True, True),
          Point("passive_command", "passive_command", (("command", 2.5),), "passive", "mr", math.nan, 0.8),
          Point("lqr", "lqr", (), "design", "active", 0.2, 0.5, True, True)]


def test_a_front_shows_its_points_and_its_frame_and_parquet_are_its_csv(tmp_path):
    pandas = pytest.importorskip("pandas")
    front = Front(POINTS, AXES, "f.toml")
    rows = body_rows(front._repr_html_(), 1)
    assert [row[:2] for row in rows] == [[p.family, p.design] for p in POINTS]
    assert [row[4] for row in rows] == ["1", "1.2", "0.7", "nan", "0.2"]
    assert [row[6:] for row in rows] == [[str(int(p.front)), str(int(p.overall))] for p in POINTS]
    write_front_csv(front, AXES, tmp_path / "front.csv")
    text = (tmp_path / "front.csv").read_text()
    assert text.splitlines()[:3] == ["family,design,kind,parameters,a_w,ratio(tyre_deflection.rms),front,overall",
                                     "passive,passive,baseline,,1.0,1.0,1,1",
                                     "skyhook,skyhook,family,designs.skyhook.c_sky=0.0,1.2,0.9,1,0"]
    pandas.testing.assert_frame_equal(front.to_pandas(), pandas.read_csv(tmp_path / "front.csv"), check_dtype=False)
    figure = front.plot()
    assert len(figure.axes) == 2     # an active design: a second panel of the others
    pytest.importorskip("pyarrow")
    write_front(front, AXES, tmp_path / "front.parquet")
    pandas.testing.assert_frame_equal(pandas.read_parquet(tmp_path / "front.parquet"),
                                      pandas.read_csv(tmp_path / "front.csv"))


# -- robust --
def test_robusts_parquet_file_is_its_csv(tmp_path):
    pandas = pytest.importorskip("pandas")
    pytest.importorskip("pyarrow")
    figures = [{"road": {"passive": {"indices": {"x": {"rms_ratio": 1.0, "a_w": 0.5 + n}}, "achieved_fraction": None},
                         "skyhook": {"indices": {"x": {"rms_ratio": 0.8 - n / 10, "a_w": 0.4}},
                                     "achieved_fraction": 0.25 * n}}} for n in range(3)]
    result = SimpleNamespace(cars=tuple({"model.body.mass": 300.0 + n} for n in range(3)), figures=tuple(figures),
                             scenarios=("road",))
    write_robust(result, tmp_path / "cars.csv")
    write_robust(result, tmp_path / "cars.parquet")
    csv_frame = pandas.read_csv(tmp_path / "cars.csv")
    assert list(csv_frame.columns) == ["sample", "model.body.mass", "scenario", "design", "x.rms_ratio", "x.a_w",
                                       "achieved_fraction"]
    pandas.testing.assert_frame_equal(pandas.read_parquet(tmp_path / "cars.parquet"), csv_frame)


# -- tuning --
def test_a_tuning_shows_its_best_point_and_its_candidates():
    pandas = pytest.importorskip("pandas")
    candidates = ({"designs.skyhook.c_sky": 1000.0, "objective": 0.7, "tyre <= 1": 0.9, "feasible": True},
                  {"designs.skyhook.c_sky": 9000.0, "objective": 0.4, "tyre <= 1": 1.3, "feasible": False},
                  {"designs.skyhook.c_sky": 4000.0, "objective": 0.5, "tyre <= 1": 1.0, "feasible": True})
    result = TuneResult("skyhook", {"designs.skyhook.c_sky": 4000.0}, 0.5, {"tyre <= 1": 1.0}, 3, 2.0, "a_w", True,
                        candidates)
    assert result == TuneResult("skyhook", {"designs.skyhook.c_sky": 4000.0}, 0.5, {"tyre <= 1": 1.0}, 3, 2.0,
                                "a_w", True)      # the candidates are not compared
    frame = result.to_pandas()
    assert list(frame.columns) == ["candidate", "designs.skyhook.c_sky", "objective", "tyre <= 1", "feasible"]
    assert frame.objective.tolist() == [0.7, 0.4, 0.5] and frame.candidate.tolist() == [1, 2, 3]
    assert isinstance(frame, pandas.DataFrame)
    cells = Cells(result._repr_html_()).rows
    assert ["designs.skyhook.c_sky", "4000"] in cells and ["objective a_w", "0.5"] in cells
    assert ["2", "9000", "0.4", "1.3", "False"] in cells
    figure = result.plot()
    order, against = figure.axes
    best = [line for line in order.get_lines() if line.get_label() == "best feasible so far"][0]
    assert list(best.get_ydata()) == [0.7, 0.7, 0.5]      # the infeasible 0.4 is not a best
    infeasible = [line for line in against.get_lines() if line.get_label() == "infeasible"][0]
    assert list(infeasible.get_xdata()) == [9000.0] and list(infeasible.get_ydata()) == [0.4]


# -- the table --
def test_a_tables_html_escapes_and_stops_after_its_rows():
    table = Table(("design", "x<y"), tuple((f"d&{n}", float(n)) for n in range(70)), keys=1, caption="a <b>")
    text = table.to_html()
    assert "<caption>a &lt;b&gt;</caption>" in text and "<th>x&lt;y</th>" in text and "<th>d&amp;0</th>" in text
    rows = body_rows(text, 1)
    assert len(rows) == 61 and rows[-1] == ["... 10 more rows (to_pandas() has every row)"]
    assert len(body_rows(table.to_html(max_rows=100), 1)) == 70


def test_the_ratio_table_takes_each_a_w_to_its_own_baseline():
    rows = [{"p": p, "scenario": "r", "design": d, "x.rms": 1.0, "x.rms_ratio": 1.0, "seat.a_w": a}
            for p, d, a in [(1, "passive", 2.0), (1, "skyhook", 1.0), (2, "passive", 4.0), (2, "skyhook", 3.0)]]
    table = ratio_table(rows, ["p", "scenario", "design"], "passive")
    assert table.column("seat.a_w_ratio") == [1.0, 0.5, 1.0, 0.75]
    assert ratio_table(rows, ["p", "scenario", "design"], None).column("seat.a_w_ratio") == [None] * 4


def test_csv_cells_round_trip():
    assert [csv_cell(v) for v in (0.1 + 0.2, None, 3, "Wk", math.nan, np.float64(0.5))] == [
        "0.30000000000000004", "", "3", "Wk", "nan", "0.5"]
