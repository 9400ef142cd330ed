"""No traceback on any interrupt (issue 28, item 8): a SIGTERM to a report of 100 000 realisations printed a
``concurrent.futures`` InvalidStateError traceback before "interrupted". The report is sent SIGTERM alone
(``kill PID``) or with its whole process group, as a CI runner stops a job: the workers then hear it first,
and the pool's own threads fail on futures whose workers are gone (:func:`mrcontrol.execution._stop_workers`
keeps them quiet). The SIGINT of a report is tests/test_report.py's."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BENCHMARK = ROOT / "designs/benchmark_quarter_skyhook.toml"


def in_group(group: int) -> list[int]:
    """The live processes of process group ``group`` (Linux: from /proc)."""
    found = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[2]) == group and fields[0] != "Z":   # the group id; a zombie has ended
            found.append(int(stat.parent.name))
    return found


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="no /proc to list processes")
@pytest.mark.parametrize("whom", ["process", "group"])
def test_a_sigterm_to_a_report_of_100000_realisations_is_interrupted_without_a_traceback(tmp_path, whom):
    out = tmp_path / "report"
    process = subprocess.Popen([sys.executable, "-m", "mrcontrol", "report", str(BENCHMARK), "--out", str(out),
                                "--realisations", "100000", "--workers", "2", "--duration", "0.3", "--no-compile",
                                "--yes"], stderr=subprocess.PIPE, text=True, start_new_session=True)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and len(in_group(process.pid)) < 3:   # the report and its two workers
        time.sleep(0.2)
    time.sleep(2.0)                                                         # realisations running
    if whom == "group":
        os.killpg(process.pid, signal.SIGTERM)
    else:
        process.send_signal(signal.SIGTERM)
    _, err = process.communicate(timeout=60)
    assert process.returncode == 143, err
    assert err.strip().splitlines()[-1] == "mrcontrol report: interrupted (terminated)", err
    assert "Traceback" not in err and "InvalidStateError" not in err, err
    assert not out.exists() and not list(tmp_path.glob(".report.*"))
    time.sleep(0.5)
    assert in_group(process.pid) == []                      # no worker outlives it
