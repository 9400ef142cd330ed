"""Two runs at once onto one output, and four processes filling the compile cache (issue 28, item 6).

A report, sweep, front or robustness run holds ``OUT.lock`` beside its output while it runs
(:func:`mrcontrol.journal.output_lock`): a second run onto the same output is refused in one line naming
the first's process, exit 2, and the first's output is whole. The compile cache takes concurrent fills:
each entry is compiled under its own lock and renamed into place.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from mrcontrol import compiled
from mrcontrol.cli import main

ROOT = Path(__file__).resolve().parents[1]
BENCHMARK = ROOT / "designs/benchmark_quarter_skyhook.toml"
#: a process that holds the lock of the output given as its argument until it is killed
HOLDER = textwrap.dedent("""
    import sys, time
    from mrcontrol.journal import output_lock
    with output_lock(sys.argv[1], "mrcontrol report (the first)"):
        print("locked", flush=True)
        time.sleep(120)
""")


def hold(output: Path) -> subprocess.Popen:
    process = subprocess.Popen([sys.executable, "-c", HOLDER, str(output)], stdout=subprocess.PIPE, text=True,
                               cwd=ROOT)
    assert process.stdout.readline().strip() == "locked"
    return process


def test_a_second_report_into_a_locked_folder_is_one_line_exit_2(tmp_path, capsys):
    out = tmp_path / "report"
    first = hold(out)
    try:
        status = main(["report", str(BENCHMARK), "--out", str(out), "--duration", "0.2", "--workers", "1",
                       "--no-compile"])
        captured = capsys.readouterr()
    finally:
        first.kill()
        first.wait()
    assert status == 2 and captured.out == ""
    assert captured.err.splitlines() == [
        f"mrcontrol report: error: {out}: another run is writing it (process {first.pid}, mrcontrol report (the "
        f"first); lock {out}.lock); wait for it to end, or write elsewhere"]
    assert not out.exists()
    # the first is gone (killed: its lock file stays, unlocked): the next report takes the lock over
    assert main(["report", str(BENCHMARK), "--out", str(out), "--duration", "0.2", "--workers", "1",
                 "--no-compile", "--quiet"]) == 0
    assert (out / "results.json").is_file() and not Path(f"{out}.lock").exists()


@pytest.mark.parametrize("command", [
    ["sweep", str(BENCHMARK), "--param", "scenarios.iso_c_20.speed=10:20:2", "--duration", "0.2"],
    ["pareto", str(ROOT / "designs/controllers_quarter.toml"), "--axes", "a_w,tyre_deflection.rms", "--design",
     "skyhook", "--param", "designs.skyhook.c_sky=0:1:2", "--duration", "0.2"],
    ["robust", str(ROOT / "designs/controllers_quarter.toml"), "--samples", "2", "--duration", "0.2"],
])
def test_a_second_sweep_front_or_robustness_run_onto_a_locked_output_is_refused(tmp_path, capsys, command):
    out = tmp_path / "out.csv"
    out.write_text("the first run's\n")
    first = hold(out)
    try:
        status = main([*command, "--no-compile", "--workers", "1", "--out", str(out)])
        err = capsys.readouterr().err
    finally:
        first.kill()
        first.wait()
    assert status == 2 and len(err.splitlines()) == 1 and f"(process {first.pid}, " in err, err
    assert out.read_text() == "the first run's\n"                 # untouched: no journal begun, nothing written
    assert not Path(f"{out}.journal").exists()


def test_two_sweeps_at_once_onto_one_output_one_refused_the_other_whole(tmp_path, capsys):
    out, alone = tmp_path / "s.csv", tmp_path / "alone.csv"
    sweep = ["sweep", str(BENCHMARK), "--param", "scenarios.iso_c_20.seed=1:60:60", "--duration", "2",
             "--no-compile", "--workers", "1", "--quiet"]
    assert main([*sweep, "--out", str(alone)]) == 0

    def start():
        return subprocess.Popen([sys.executable, "-m", "mrcontrol", *sweep, "--out", str(out)], cwd=ROOT,
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)

    processes = [start(), start()]   # at once: each takes the lock after its start (2 s), then runs for 3 s
    results = [(process.wait(timeout=120), *process.communicate()) for process in processes]
    assert sorted(status for status, _, _ in results) == [0, 2], results
    refused = next(err for status, _, err in results if status == 2)
    assert len(refused.splitlines()) == 1 and "another run is writing it (process " in refused
    assert out.read_bytes() == alone.read_bytes()


FILL = textwrap.dedent("""
    import sys, casadi as ca, numpy as np
    from mrcontrol import compiled
    built, build = [], compiled._build
    compiled._build = lambda *args: built.append(args[-1]) or build(*args)
    results = []
    for name in ("shared_a", "shared_b"):
        x = ca.SX.sym("x", 3)
        function = compiled.compiled(ca.Function(name, [x], [ca.sin(x) * 2 + 1]))
        results.append(function(np.ones(3)).full().ravel().tolist())
    print(results)
    print(" ".join(built))
""")


@pytest.mark.skipif(compiled.compiler_command() is None, reason="no C compiler")
def test_four_processes_filling_the_compile_cache_at_once_leave_it_valid(tmp_path):
    cache = tmp_path / "cache"
    environment = {**os.environ, compiled.CACHE_ENV: str(cache)}
    environment.pop(compiled.COMPILE_ENV, None)
    processes = [subprocess.Popen([sys.executable, "-c", FILL], env=environment, stdout=subprocess.PIPE,
                                  stderr=subprocess.PIPE, text=True, cwd=ROOT) for _ in range(4)]
    outputs = [process.communicate(timeout=120) for process in processes]
    assert [process.returncode for process in processes] == [0] * 4, outputs
    assert len({out.splitlines()[0] for out, _ in outputs}) == 1 and all(err == "" for _, err in outputs), outputs
    built = " ".join(out.splitlines()[1] if len(out.splitlines()) > 1 else "" for out, _ in outputs).split()
    assert sorted(built) == ["shared_a", "shared_b"], outputs    # each compiled by one process, the others wait
    libraries = sorted(cache.glob("*.so"))
    assert [path.name.split("-")[0] for path in libraries] == ["shared_a", "shared_b"]   # each compiled once
    for library in libraries:
        sidecar = library.with_suffix(".json")
        assert compiled._valid(library, sidecar) and json.loads(sidecar.read_text())["function"] in library.name
    owned, foreign = compiled.cache_contents()   # of this cache folder: every file one the cache wrote
    assert foreign == [] and not list(cache.glob(".build-*")) and not list(cache.glob("*.part"))


def test_a_lock_left_by_a_killed_run_is_taken_over(tmp_path):
    from mrcontrol.journal import output_lock

    out = tmp_path / "s.csv"
    first = hold(out)
    first.send_signal(signal.SIGKILL)
    first.wait()
    assert Path(f"{out}.lock").exists()                           # left behind, but no one holds it
    started = time.monotonic()
    with output_lock(out, "mrcontrol sweep") as lock:
        assert lock.read_text() == f"process {os.getpid()}, mrcontrol sweep\n"
    assert time.monotonic() - started < 1 and not lock.exists()


@pytest.mark.parametrize("suffix", [".lock", ".journal"])
def test_a_users_file_named_like_a_lock_or_journal_survives_byte_for_byte(tmp_path, capsys, suffix):
    out = tmp_path / "s.csv"
    own = Path(f"{out}{suffix}")
    own.write_bytes(b"my notes on the sweep\n")
    status = main(["sweep", str(ROOT / "designs/benchmark_quarter_skyhook.toml"), "--param",
                   "scenarios.iso_c_20.seed=1:2:2", "--duration", "0.2", "--no-compile", "--workers", "1",
                   "--out", str(out)])
    err = capsys.readouterr().err
    assert status == 2 and err.count("\n") == 1 and "is not a" in err and str(own) in err
    assert own.read_bytes() == b"my notes on the sweep\n" and not out.exists()
