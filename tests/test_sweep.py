"""`mrcontrol sweep` and mrcontrol.sweep: grids, the CSV, serial against parallel, bad input."""

from __future__ import annotations

import csv
import io
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import pytest

from mrcontrol.cli import main
from mrcontrol.cli.progress import Progress
from mrcontrol.study import RunOptions, load_study
from mrcontrol.errors import UserError
from mrcontrol.indices import COMFORT_INDEX_NAMES, INDEX_NAMES
from mrcontrol.study.grid import parse_parameter
from mrcontrol.sweep import sweep

ROOT = Path(__file__).resolve().parents[1]
AJAYI = ROOT / "designs/ajayi.toml"
BENCHMARK = ROOT / "designs/benchmark_quarter_skyhook.toml"


def run(capsys, *arguments):
    status = main(["sweep", *map(str, arguments)])
    captured = capsys.readouterr()
    return status, captured.out, captured.err


def read_rows(path):
    with open(path, newline="") as stream:
        return list(csv.DictReader(stream))


def test_serial_and_parallel_sweeps_agree_to_the_bit(tmp_path, capsys):
    # 2 x 2 grid: a design key (new loop) and a scenario key (the loop is reused)
    arguments = [AJAYI, "--param", "designs.skyhook.c_sky=5000:10000:2",
                 "--param", "scenarios.highway_80.speed=10:20:2", "--scenario", "highway_80",
                 "--design", "skyhook", "--duration", "0.5"]
    serial, parallel = tmp_path / "serial.csv", tmp_path / "parallel.csv"
    assert run(capsys, *arguments, "--workers", "1", "--out", serial)[0] == 0
    status, out, err = run(capsys, *arguments, "--workers", "2", "--out", parallel)
    assert status == 0, err
    assert "8 rows (4 grid points)" in out
    assert serial.read_bytes() == parallel.read_bytes()
    # and each row is what the study itself gives with those overrides
    rows = read_rows(serial)
    assert [(r["designs.skyhook.c_sky"], r["scenarios.highway_80.speed"], r["design"]) for r in rows] == [
        (c, v, d) for c in ("5000", "10000") for v in ("10", "20") for d in ("passive", "skyhook")]
    study = load_study(AJAYI, {"designs.skyhook.c_sky": 10000, "scenarios.highway_80.speed": 20})
    study = study.with_overrides(duration=0.5).only(["skyhook"])
    expected = study.evaluate(["highway_80"]).scenarios[0].designs[1]
    assert expected.name == "skyhook"
    row = rows[-1]
    assert float(row["body_acceleration.rms"]) == expected.signals["body_acceleration"].indices.rms
    assert float(row["upper_body_acceleration.a_w"]) == expected.comfort["upper_body_acceleration"].a_w


def test_a_sweep_on_a_local_dask_cluster_gives_the_serial_csv_to_the_bit(tmp_path, capsys):
    # a real LocalCluster of two worker processes (the dask extra, which the test extra includes)
    pytest.importorskip("distributed")
    arguments = [AJAYI, "--param", "designs.skyhook.c_sky=5000:10000:2", "--scenario", "highway_80",
                 "--design", "skyhook", "--duration", "0.5"]
    serial, on_dask = tmp_path / "serial.csv", tmp_path / "dask.csv"
    assert run(capsys, *arguments, "--executor", "serial", "--out", serial)[0] == 0
    status, out, err = run(capsys, *arguments, "--executor", "dask", "--workers", "2", "--out", on_dask)
    assert status == 0, err
    assert serial.read_bytes() == on_dask.read_bytes()
    status, _, err = run(capsys, *arguments, "--executor", "spark", "--out", tmp_path / "x.csv")
    assert status == 2 and "executor: expected one of serial, local, dask, dask=ADDRESS, got 'spark'" in err
    assert not (tmp_path / "x.csv").exists()


def test_csv_columns_and_baseline_ratios(tmp_path):
    rows = sweep(load_study(BENCHMARK), ["scenarios.iso_c_20.speed=10:20:2"], options=RunOptions(duration=0.3))
    study = load_study(BENCHMARK)
    expected = ["scenarios.iso_c_20.speed", "scenario", "design"]
    for signal in study.signals:
        expected += [f"{signal}.{i}" for i in INDEX_NAMES] + [f"{signal}.{i}_ratio" for i in INDEX_NAMES]
    assert list(rows[0]) == expected
    assert [(r["scenarios.iso_c_20.speed"], r["design"]) for r in rows] == [
        (10, "passive"), (10, "skyhook"), (20, "passive"), (20, "skyhook")]
    for row in rows:
        ratio = row["body_displacement.rms_ratio"]
        assert ratio == (1.0 if row["design"] == "passive" else pytest.approx(
            row["body_displacement.rms"] / next(r["body_displacement.rms"] for r in rows
                                               if r["design"] == "passive" and r[expected[0]] == row[expected[0]])))
    # the CSV holds the same, floats round-tripping exactly
    from mrcontrol.sweep import write_csv

    write_csv(rows, tmp_path / "out.csv")
    read = read_rows(tmp_path / "out.csv")
    assert list(read[0]) == expected
    assert [float(r["body_acceleration.max"]) for r in read] == [r["body_acceleration.max"] for r in rows]


def test_comfort_columns_and_units_and_wildcards(tmp_path, capsys):
    out = tmp_path / "speed.csv"
    status, _, err = run(capsys, AJAYI, "--param", "scenarios.*.speed=36:72:2 km/h", "--scenario", "gravel_80",
                         "--design", "skyhook", "--duration", "0.5", "--workers", "1", "--out", out)
    assert status == 0, err
    rows = read_rows(out)
    assert list(rows[0])[:3] == ["scenarios.*.speed [km/h]", "scenario", "design"]
    for signal in load_study(AJAYI).comfort:
        assert all(f"{signal}.{index}" in rows[0] for index in COMFORT_INDEX_NAMES)
    # 72 km/h is 20 m/s: the km/h value reached the scenario
    study = load_study(AJAYI, {"scenarios.gravel_80.speed": 20.0}).with_overrides(duration=0.5).only(["skyhook"])
    skyhook = study.evaluate(["gravel_80"]).scenario("gravel_80").design("skyhook")
    assert float(rows[-1]["seat_acceleration.a_w"]) == skyhook.comfort["seat_acceleration"].a_w


def test_a_damper_key_sweep_builds_each_loop_from_its_damper():
    # the on/off skyhook of seed 004 switches to the damper's command_max: two values, two loops
    rows = sweep(load_study(AJAYI), ["dampers.corners.command_max=5000:20000:2"], scenarios=["highway_80"],
                 designs=["on_off"], options=RunOptions(duration=0.5))
    on_off = {r["dampers.corners.command_max"]: r for r in rows if r["design"] == "on_off"}
    for c_max, row in on_off.items():
        study = load_study(AJAYI, {"dampers.corners.command_max": c_max}).with_overrides(duration=0.5)
        assert study.closed_loop("on_off").dampers["front"].command_range == (0.0, c_max)
        direct = study.only(["on_off"]).evaluate(["highway_80"]).scenario("highway_80").design("on_off")
        assert row["body_acceleration.rms"] == direct.signals["body_acceleration"].indices.rms
    assert on_off[5000]["body_acceleration.rms"] != on_off[20000]["body_acceleration.rms"]


def test_plot_draws_a_png(tmp_path, capsys):
    figure = tmp_path / "sweep.png"
    status, _, err = run(capsys, BENCHMARK, "--param", "scenarios.iso_c_20.speed=10:20:2", "--duration", "0.3",
                         "--workers", "1", "--out", tmp_path / "s.csv", "--plot", figure,
                         "--plot-index", "rms", "--plot-signal", "body_acceleration")
    assert status == 0, err
    assert figure.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("param, message", [
    ("designs.skyhook.c_skyy=1:2:2", "unknown key 'designs.skyhook.c_skyy'"),
    ("designs.nosuch.c_sky=1:2:2", "no table 'designs.nosuch'"),
    ("model.corners.front.stiffnes=1:2:2", "unknown key"),
    ("designs.*.c_skyy=1:2:2", "no table of the design file matches"),
    ("meta.name=1:2:2", "expected a name under"),
    ("dampers.*.command_max=1:2:2", "name the site of a damper key"),
    ("dampers.wheel.command_max=1:2:2", "no site 'wheel' in [dampers] (corners)"),
    ("dampers.corners.command_maxx=1:2:2", "unknown key"),
    ("designs.skyhook.c_sky=5000:20000", "expected NAME=START:STOP:COUNT"),
    ("designs.skyhook.c_sky=5000:x:3", "STOP must be a number"),
    ("designs.skyhook.c_sky=5000:20000:0", "COUNT must be a whole number >= 1"),
    ("designs.skyhook.c_sky=5000:20000:2.5", "COUNT must be a whole number >= 1"),
    ("scenarios.highway_80.speed=0:20:2", "expected a positive number in m/s"),
    ("scenarios.highway_80.speed=20:80:2 furlong/h", "a unit that converts to m/s"),
])
def test_bad_parameters_are_one_line_exit_2_nothing_written(tmp_path, capsys, param, message):
    out = tmp_path / "out.csv"
    status, stdout, err = run(capsys, AJAYI, "--param", param, "--out", out, "--duration", "0.2")
    assert status == 2
    assert len(err.strip().splitlines()) == 1 and message in err, err
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_bad_scenario_design_and_folder(tmp_path, capsys):
    out = tmp_path / "out.csv"
    for extra, message in ((["--scenario", "moon"], "no scenario 'moon'"),
                           (["--design", "lqr"], "no design 'lqr'")):
        status, _, err = run(capsys, AJAYI, "--param", "designs.skyhook.c_sky=1:2:2", "--out", out, *extra)
        assert status == 2 and len(err.strip().splitlines()) == 1 and message in err, err
    status, _, err = run(capsys, AJAYI, "--param", "designs.skyhook.c_sky=1:2:2", "--out", tmp_path / "no/out.csv")
    assert status == 2 and "no folder" in err
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(UserError, match="each name once"):
        sweep(load_study(AJAYI), ["designs.skyhook.c_sky=1:2:2", "designs.skyhook.c_sky=3:4:2"])


def test_parse_parameter():
    assert parse_parameter("scenarios.a.seed=1:5:3").values == (1, 3, 5)
    assert parse_parameter("scenarios.a.seed=1:2:3").values == (1.0, 1.5, 2.0)
    assert parse_parameter("x=2.5:2.5:1").values == (2.5,)
    assert parse_parameter("model.corners.*.tyre_stiffness=150:250:3 kN/m").column == \
        "model.corners.*.tyre_stiffness [kN/m]"
    # a list of values (the horizons of docs/controllers.md), whole when every one is written whole
    assert parse_parameter("designs.mpc_passive.horizon=1,5,20").values == (1, 5, 20)
    listed = parse_parameter("scenarios.*.speed=36,72.5 km/h")
    assert (listed.values, listed.unit) == ((36.0, 72.5), "km/h")
    with pytest.raises(UserError, match="every value must be a number"):
        parse_parameter("designs.mpc_passive.horizon=1,five")


def test_any_executor(tmp_path):
    grid = {"scenarios.iso_c_20.seed": [1, 2, 3]}
    study = load_study(BENCHMARK)
    with ProcessPoolExecutor(max_workers=2) as executor:
        parallel = sweep(study, grid, options=RunOptions(executor=executor, duration=0.2))
    assert parallel == sweep(study, grid, options=RunOptions(duration=0.2))
    assert parallel[0]["body_displacement.rms"] != parallel[2]["body_displacement.rms"]  # the seed reached the road


def test_progress_bar_on_a_terminal_and_plain_lines_elsewhere():
    class Terminal(io.StringIO):
        def isatty(self):
            return True

    terminal, plain = Terminal(), io.StringIO()
    for stream in (terminal, plain):
        progress = Progress(20, stream)
        for done in range(1, 21):
            progress(done, 20)
    assert terminal.getvalue().count("\r") == 21 and "[" + "#" * 30 + "] 20/20" in terminal.getvalue()
    lines = plain.getvalue().splitlines()
    assert len(lines) == 10 and lines[-1].startswith("sweep: 20/20 points") and "\r" not in plain.getvalue()


def test_quiet_says_nothing_and_a_delayed_progress_nothing_before_its_time():
    for progress in (Progress(20, io.StringIO(), quiet=True), Progress(20, io.StringIO(), after=60.0)):
        for done in range(1, 21):
            progress(done, 20)
        assert progress.stream.getvalue() == ""
    delayed = Progress(2, io.StringIO(), label="simulate", unit="runs", after=0.01)
    time.sleep(0.02)
    delayed(2, 2)
    assert delayed.stream.getvalue() == "simulate: 2/2 runs, 0 s\n"


def test_evaluate_reports_its_progress_and_sweep_quiet_hides_it(tmp_path, capsys):
    study = load_study(BENCHMARK).with_overrides(duration=0.2)
    calls = []
    study.evaluate(options=RunOptions(compile=False, progress=lambda done, total: calls.append((done, total))))
    total = len(study.scenarios) * len(study.designs)
    assert calls == [(k, total) for k in range(1, total + 1)]
    out = tmp_path / "g.csv"
    argv = ["sweep", str(BENCHMARK), "--param", "scenarios.iso_c_20.speed=15:20:2", "--duration", "0.2",
            "--workers", "1", "--no-compile", "--out", str(out)]
    assert main(argv) == 0 and "sweep: 2/2 points" in capsys.readouterr().err
    assert main(argv + ["--quiet"]) == 0 and capsys.readouterr().err == ""


def test_a_plot_of_15_lines_repeats_no_colour(tmp_path, monkeypatch):
    """matplotlib's default cycle has 10 colours; 15 designs take tab20's (mrcontrol.plotting)."""
    from matplotlib.figure import Figure

    from mrcontrol import sweep
    from mrcontrol.study.grid import Parameter

    drawn = []
    monkeypatch.setattr(Figure, "savefig", lambda figure, *args, **kwargs: drawn.append(figure))
    parameter = Parameter("designs.skyhook.c_sky", (1.0, 2.0))
    rows = [{"design": f"design_{n}", "scenario": "road", parameter.column: value, "x.rms": n * value}
            for n in range(15) for value in parameter.values]
    sweep.plot(rows, [parameter], tmp_path / "plot.png", indices=("rms",))
    (axis,) = [axis for axis in drawn[0].axes if axis.get_visible()]
    styles = {(line.get_color() if isinstance(line.get_color(), str) else tuple(line.get_color()), line.get_linestyle())
              for line in axis.get_lines()}
    assert len(axis.get_lines()) == 15 and len(styles) == 15


def _children(parent: int) -> list[int]:
    """The processes whose parent is ``parent`` (Linux: from /proc)."""
    found = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == parent and fields[0] != "Z":
            found.append(int(stat.parent.name))
    return found


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="no /proc to list processes")
def test_workers_die_with_a_parent_killed_by_sigkill(tmp_path):
    # issue 28: a CI step's time-out sends SIGKILL to the sweep, which no handler sees; its workers must not
    # run on, re-parented to init (they did for more than ten minutes)
    import signal
    import subprocess
    import sys

    process = subprocess.Popen([sys.executable, "-m", "mrcontrol", "sweep", str(BENCHMARK), "--param",
                                "scenarios.iso_c_20.seed=1:400:400", "--workers", "2", "--no-compile", "--quiet",
                                "--out", str(tmp_path / "s.csv")], stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 60
    workers: list[int] = []
    while time.monotonic() < deadline and len(workers) < 2:
        time.sleep(0.2)
        workers = _children(process.pid)
    assert len(workers) >= 2, "the sweep started no workers within 60 s"
    process.send_signal(signal.SIGKILL)
    process.wait(timeout=10)
    deadline = time.monotonic() + 5
    while time.monotonic() < deadline and any(_alive(pid) for pid in workers):
        time.sleep(0.1)
    assert not [pid for pid in workers if _alive(pid)], "workers outlived their parent by 5 s"
    assert not (tmp_path / "s.csv").exists()


def test_a_sweep_of_one_designs_keys_runs_the_others_once_and_gives_every_designs_rows_at_every_point():
    """savaresi2010's groundhook gain over three points: the groundhook (and the baseline, for its ratios) at each
    point, every other design (the clairvoyant bound among them) once; the rows equal, in order and to the bit, those of
    every design scored at every point (Study.evaluate of each point's variant: the definition of a sweep)."""
    from mrcontrol.sweep import grid_points, prepare, rows_of, run_tasks

    study = load_study(ROOT / "designs/savaresi2010.toml").with_overrides(duration=0.3)
    options = RunOptions(compile=False)
    tasks = prepare(study, ["designs.groundhook.c_ground=1000:3000:3"], options=options)
    assert grid_points(tasks) == 3 and len(tasks) == 4 and tasks[0].shared
    assert set(tasks[0].designs) == set(study.designs) - {"groundhook"}
    assert all(task.designs == (study.baseline, "groundhook") for task in tasks[1:])
    rows = run_tasks(tasks, options)
    expected = []
    for value in (1000.0, 2000.0, 3000.0):
        point = {"designs.groundhook.c_ground": value}
        expected += rows_of(study.with_values(point).evaluate(None, options=options), point)
    assert rows == expected
