"""An interrupted sweep, front or robustness run resumes where it stopped (issue 28, item 5).

Each finished task is kept in ``OUT.journal`` beside the output (:mod:`mrcontrol.journal`); ``--resume``
reads it back and runs the rest, and the output is the uninterrupted run's, byte for byte. The runs are
short and on CasADi's virtual machine (compiling is not the point).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from mrcontrol.cli import main
from mrcontrol.errors import UserError
from mrcontrol.journal import Journal, _read, journal_path

ROOT = Path(__file__).resolve().parents[1]
BENCHMARK = ROOT / "designs/benchmark_quarter_skyhook.toml"
CONTROLLERS = ROOT / "designs/controllers_quarter.toml"
#: a sweep of 40 road seeds, each point a fraction of a second on the VM
SWEEP = ["sweep", str(BENCHMARK), "--param", "scenarios.iso_c_20.seed=1:40:40", "--duration", "0.3", "--no-compile"]


def run(capsys, *arguments):
    status = main([*map(str, arguments)])
    captured = capsys.readouterr()
    return status, captured.out, captured.err


def records(path: Path) -> int:
    """The whole records of the journal at ``path`` (0 where it is not there yet)."""
    try:
        lines = path.read_bytes().split(b"\n", 2)
        return len(_read(path, lines[1].decode())[0]) if len(lines) == 3 else 0
    except (OSError, UserError):
        return 0


def test_a_sweep_killed_halfway_resumes_to_the_uninterrupted_csv(tmp_path, capsys):
    whole, resumed = tmp_path / "whole.csv", tmp_path / "resumed.csv"
    assert run(capsys, *SWEEP, "--workers", "1", "--out", whole)[0] == 0
    assert not journal_path(whole).exists()                      # gone once the output is written
    # SIGKILL, which no handler sees: a killed machine, a CI time-out
    process = subprocess.Popen([sys.executable, "-m", "mrcontrol", *SWEEP, "--workers", "2", "--quiet",
                                "--out", str(resumed)], stderr=subprocess.DEVNULL, cwd=ROOT)
    journal = journal_path(resumed)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and records(journal) < 12 and process.poll() is None:
        time.sleep(0.05)
    process.send_signal(signal.SIGKILL)
    process.wait(timeout=10)
    kept = records(journal)
    assert 12 <= kept < 40, f"the sweep was killed after {kept} points, not halfway"
    assert not resumed.exists()
    with open(journal, "ab") as stream:                          # a record cut short by the kill
        stream.write(b"\x00\x00\x00\x00\x00\x00\x10\x00" + b"x" * 40)
    status, out, err = run(capsys, *SWEEP, "--workers", "2", "--out", resumed, "--resume")
    assert status == 0, err
    assert f"{kept}/40 points read back from the journal" in err
    assert resumed.read_bytes() == whole.read_bytes()
    assert not journal.exists() and not Path(f"{resumed}.lock").exists()


def test_an_interrupted_sweep_says_what_it_kept_and_resumes_without_running_it_again(tmp_path, capsys, monkeypatch):
    import mrcontrol.sweep

    whole, out = tmp_path / "whole.csv", tmp_path / "s.csv"
    seeds = "scenarios.iso_c_20.seed=1:8:8"
    assert run(capsys, *SWEEP[:3], seeds, *SWEEP[4:], "--workers", "1", "--out", whole)[0] == 0
    ran = []
    original = mrcontrol.sweep.run_point

    def interrupted(task):
        if len(ran) == 5:
            raise KeyboardInterrupt   # Ctrl-C during the sixth point
        ran.append(task.point)
        return original(task)

    monkeypatch.setattr(mrcontrol.sweep, "run_point", interrupted)
    arguments = [*SWEEP[:3], "scenarios.iso_c_20.seed=1:8:8", *SWEEP[4:], "--workers", "1", "--out", out]
    status, _, err = run(capsys, *arguments)
    assert status == 130 and err.splitlines()[-2:] == [
        f"mrcontrol sweep: 5 finished points kept in {out}.journal; the same command with --resume runs the rest",
        "mrcontrol sweep: interrupted"]
    assert not out.exists() and records(journal_path(out)) == 5
    ran.clear()
    status, _, err = run(capsys, *arguments, "--resume")
    assert status == 0, err
    assert [point["scenarios.iso_c_20.seed"] for point in ran] == [6, 7, 8]   # only the three not kept
    assert out.read_bytes() == whole.read_bytes()


def test_a_journal_of_another_run_is_refused_in_one_line(tmp_path, capsys, monkeypatch):
    import mrcontrol.sweep

    out = tmp_path / "s.csv"
    arguments = [*SWEEP[:3], "scenarios.iso_c_20.seed=1:4:4", *SWEEP[4:], "--workers", "1", "--out", out]
    original, calls = mrcontrol.sweep.run_point, []

    def interrupted(task):
        calls.append(1)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return original(task)

    monkeypatch.setattr(mrcontrol.sweep, "run_point", interrupted)
    assert run(capsys, *arguments)[0] == 130
    monkeypatch.setattr(mrcontrol.sweep, "run_point", original)
    other = [arg if arg != "0.3" else "0.2" for arg in arguments]            # another duration: another run
    status, out_text, err = run(capsys, *other, "--resume")
    assert status == 2 and out_text == ""
    assert err.strip() == (f"mrcontrol sweep: error: {out}.journal: the journal of another run (the design file, "
                           f"its models or the options differ); remove it, or run without --resume")
    status, _, err = run(capsys, *other)                                       # without --resume: afresh
    assert status == 0 and "starting afresh" in err and not journal_path(out).exists()


def test_resume_without_a_journal_runs_everything_and_says_so(tmp_path, capsys):
    out = tmp_path / "s.csv"
    status, _, err = run(capsys, *SWEEP[:3], "scenarios.iso_c_20.seed=1:2:2", *SWEEP[4:], "--workers", "1",
                         "--out", out, "--resume")
    assert status == 0 and f"no {out}.journal to resume from; every task runs" in err and out.is_file()


def test_a_user_error_before_the_first_task_leaves_no_journal(tmp_path, capsys):
    out = tmp_path / "s.csv"   # the sweep's key is checked once the lock is held: nothing has run
    status, _, err = run(capsys, *SWEEP[:3], "designs.skyhook.no_such_gain=1:2:2", *SWEEP[4:], "--out", out)
    assert status == 2 and "no_such_gain" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == []


def test_the_journal_keeps_what_was_written_and_drops_a_record_cut_short(tmp_path):
    path = tmp_path / "j"
    with Journal.open(path, "abc") as journal:
        first, second = journal.batch(3), journal.batch(2)
        first.record(2, [1.0, float("nan"), "x"])
        second.record(0, {"a": (1, 2)})
    size = path.stat().st_size
    with open(path, "ab") as stream:
        stream.write(b"\x00" * 20)
    with Journal.open(path, "abc", resume=True) as journal:
        assert journal.kept == 2 and path.stat().st_size == size            # the torn tail cut off
        first = journal.batch(3)
        assert list(first.done) == [2] and first.done[2][2] == "x"
        assert journal.batch(2).done == {0: {"a": (1, 2)}}
        first.record(0, 5)
    with Journal.open(path, "abc", resume=True) as journal:
        assert journal.batch(3).done.keys() == {0, 2}
        with pytest.raises(UserError, match="batch 1 had 2 tasks, this run's has 4"):
            journal.batch(4)
    with pytest.raises(UserError, match="the journal of another run"):
        Journal.open(path, "abd", resume=True)
    path.write_bytes(b"hello\n")
    with pytest.raises(UserError, match="not a journal of mrcontrol"):
        Journal.open(path, "abc", resume=True)


def test_an_interrupted_front_resumes_to_the_uninterrupted_csv(tmp_path, capsys, monkeypatch):
    import mrcontrol.study.candidates as candidates

    arguments = ["pareto", CONTROLLERS, "--axes", "a_w,ratio(tyre_deflection.rms)", "--design", "skyhook",
                 "--param", "designs.skyhook.c_sky=0:10000:4", "--realisations", "2", "--duration", "0.3",
                 "--no-compile", "--executor", "serial"]
    whole, out = tmp_path / "whole.csv", tmp_path / "front.csv"
    assert run(capsys, *arguments, "--out", whole)[0] == 0
    original, calls = candidates.score_run, []

    def interrupted(*args):
        calls.append(1)
        if len(calls) == 6:
            raise KeyboardInterrupt
        return original(*args)

    monkeypatch.setattr(candidates, "score_run", interrupted)
    status, _, err = run(capsys, *arguments, "--out", out)
    assert status == 130 and "5 finished runs kept in" in err and not out.exists()
    monkeypatch.setattr(candidates, "score_run", original)
    status, _, err = run(capsys, *arguments, "--out", out, "--resume")
    assert status == 0, err
    assert out.read_bytes() == whole.read_bytes()


def test_an_interrupted_robustness_run_resumes_to_the_uninterrupted_table(tmp_path, capsys, monkeypatch):
    import mrcontrol.study.robustness as robustness

    arguments = ["robust", CONTROLLERS, "--samples", "4", "--design", "skyhook", "--duration", "0.3",
                 "--no-compile", "--executor", "serial", "--json"]
    whole, out = tmp_path / "whole.csv", tmp_path / "cars.csv"
    assert run(capsys, *arguments, "--out", whole)[0] == 0
    original, calls = robustness.run_car, []

    def interrupted(*args):
        calls.append(1)
        if len(calls) == 3:
            os.kill(os.getpid(), signal.SIGTERM)   # as a CI runner stops a job
        return original(*args)

    monkeypatch.setattr(robustness, "run_car", interrupted)
    status, _, err = run(capsys, *arguments, "--out", out)
    assert status == 143 and "2 finished car runs kept in" in err and err.splitlines()[-1].endswith("(terminated)")
    monkeypatch.setattr(robustness, "run_car", original)
    status, _, err = run(capsys, *arguments, "--out", out, "--resume")
    assert status == 0, err
    assert out.read_bytes() == whole.read_bytes()
    status, _, err = run(capsys, "robust", CONTROLLERS, "--samples", "2", "--resume")
    assert status == 2 and "--resume: give --out FILE" in err
