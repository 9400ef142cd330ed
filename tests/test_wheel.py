"""The wheel carries the model library (issue 29 item 1): built from the clone, installed into a fresh virtual
environment outside it, and the tour's commands run there by name (``bench`` included), the copied examples too.

The fresh environment takes mrcontrol from the wheel alone; its dependencies are those of the environment running
the tests (a ``.pth`` line naming its site-packages, read after the fresh one's own), so that the test downloads
nothing. ``mrcontrol`` must import from the fresh environment, not from the clone.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """``(python, work)``: the fresh environment's interpreter and a folder outside the clone to run it in."""
    base = tmp_path_factory.mktemp("wheel")
    dist = base / "dist"
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps", "-w",
                    str(dist), str(ROOT)], check=True, cwd=base)
    wheels = list(dist.glob("mrcontrol-*.whl"))
    assert len(wheels) == 1
    environment = base / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(environment)], check=True)
    python = environment / "bin" / "python"
    site = subprocess.run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                          check=True, capture_output=True, text=True).stdout.strip()
    # the dependencies from the running environment; its editable mrcontrol is not on this path (no .pth of it
    # is read: only the fresh site-packages' own .pth files are)
    Path(site, "dependencies.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--target", site,
                    str(wheels[0])], check=True)
    work = base / "work"
    work.mkdir()
    return python, work


def _run(installed, *arguments, python=False) -> str:
    interpreter, work = installed
    env = {key: value for key, value in os.environ.items() if key not in ("PYTHONPATH",)}
    head = [str(interpreter), "-c"] if python else [str(interpreter), "-m", "mrcontrol"]
    done = subprocess.run([*head, *arguments], cwd=work, env=env, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    return done.stdout


def test_the_package_runs_from_the_wheel_not_the_clone(installed):
    where = _run(installed, "import mrcontrol; print(mrcontrol.__file__); print(mrcontrol.designs.path('stutz2011'))",
                 python=True).split()
    assert ROOT not in Path(where[0]).parents and Path(where[0]).parent.name == "mrcontrol"
    assert Path(where[1]).is_file() and ROOT not in Path(where[1]).parents


def test_the_tours_commands_run_by_name(installed):
    modes = json.loads(_run(installed, "modes", "stutz2011_rigid", "--json"))
    assert modes["model"] == "stutz2011_rigid" and len(modes["frequencies_hz"]) > 3
    loops = _run(installed, "damper", "lai_liao2002", "--amplitude", "0.01", "--frequency", "2", "--command", "0",
                 "--command", "1")
    assert loops.startswith("Lai & Liao (2002) MR damper")
    result = json.loads(_run(installed, "simulate", "benchmark_quarter_skyhook", "--duration", "0.5", "--json"))
    assert {design["name"] for design in result["scenarios"][0]["designs"]} == {"passive", "skyhook"}
    bench = json.loads(_run(installed, "bench", "--repeats", "1", "--batch", "0", "--no-reference", "--json",
                            "--quiet"))
    assert bench["design"] == "designs/benchmark_quarter_skyhook.toml" and bench["c_difference"] < 1e-9
    names = json.loads(_run(installed, "examples", "--json"))
    assert "dyke_mr_damper_white_noise_0-50Hz" in names["records"] and "shen2005" in names["dampers"]


def test_more_of_the_tour_by_name(installed):
    """The tour's road, simulate with its signals, comfort, sweep, report and export, each by name, shortened."""
    work = installed[1]
    _run(installed, "road", "iso8608", "--class", "C", "--speed", "20", "--duration", "1", "--model",
         "sosthene2018_quarter", "--out", "road.csv")
    assert (work / "road.csv").read_text().startswith("time,")
    _run(installed, "simulate", "ajayi", "--scenario", "highway_80", "--duration", "1", "--signals-out", "seat.csv",
         "--signal", "seat_acceleration")
    comfort = json.loads(_run(installed, "comfort", "seat.csv", "--weighting", "Wk", "--json"))
    assert comfort["weighting"] == "Wk" and comfort["a_w"] > 0   # ISO 2631-1 figures of the seat record
    _run(installed, "sweep", "ajayi", "--param", "designs.*.c_sky=5000:20000:2", "--duration", "0.5", "--scenario",
         "highway_80", "--out", "gain.csv")
    assert len((work / "gain.csv").read_text().splitlines()) > 2
    _run(installed, "report", "benchmark_quarter_skyhook", "--duration", "1", "--out", "report")
    assert (work / "report" / "report.md").is_file() and (work / "report" / "results.json").is_file()
    _run(installed, "export", "controllers_quarter", "--design", "skyhook", "--out", "sky")
    assert (work / "sky" / "skyhook.c").is_file()


def test_examples_copy_the_library_out_and_run_from_there(installed):
    copied = json.loads(_run(installed, "examples", "ex", "--json"))
    assert "designs/controllers_quarter.toml" in copied["files"] and "models/dampers/shen2005.toml" in copied["files"]
    work = installed[1]
    result = json.loads(_run(installed, "simulate", str(work / "ex/designs/benchmark_quarter_skyhook.toml"),
                             "--duration", "0.5", "--json"))
    assert result["file"].endswith("ex/designs/benchmark_quarter_skyhook.toml")
    failed = subprocess.run([str(installed[0]), "-m", "mrcontrol", "examples", "ex"], cwd=work, capture_output=True,
                            text=True)
    assert failed.returncode != 0 and "not an empty folder" in failed.stderr and "Traceback" not in failed.stderr
