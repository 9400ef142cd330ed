"""The estimate a long batch says at its start (issue 28, item 3), measured on a rate that a pool's first burst
of results does not fake (found by the catalogue of benchmarks/bad_inputs.py: a report of 100 000 realisations
said nothing, its first results having come back together at 0 s each)."""

from __future__ import annotations

import io

import pytest

import mrcontrol.cli.progress as progress_module
from mrcontrol.cli.progress import Progress
from mrcontrol.errors import UserError


class Clock:
    def __init__(self):
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def run(monkeypatch, burst: int, each: float, total: int = 1000, limit: float | None = None) -> str:
    """A batch of ``total`` whose first ``burst`` results come at once at 5 s, then one every ``each`` s; what it
    says until half of it is done."""
    clock = Clock()
    monkeypatch.setattr(progress_module.time, "monotonic", clock)
    stream = io.StringIO()
    progress = Progress(total, stream, label="report", unit="runs", limit=limit)
    progress.begin(0, total)
    clock.now = 5.0
    for done in range(1, burst + 1):
        progress(done, total)
    for done in range(burst + 1, total // 2):
        clock.now += each
        progress(done, total)
    return stream.getvalue()


def test_a_burst_of_first_results_does_not_hide_a_long_batch(monkeypatch):
    said = run(monkeypatch, burst=300, each=0.1)
    line = next(line for line in said.splitlines() if "to run" in line)
    # 5 s, then 700 runs left at 0.1 s each after the burst's 300: about 75 s in all (not the burst's 0 s each)
    assert line.startswith("report: 1000 runs to run, about") and "(0.1 s each)" in line, line


def test_the_estimate_is_refused_under_a_limit_whatever_the_burst(monkeypatch):
    with pytest.raises(UserError, match="1000 runs would take about 1.9 h at the rate of the first"):
        run(monkeypatch, burst=300, each=10.0, limit=3600.0)


def test_a_short_batch_says_no_estimate(monkeypatch):
    assert "to run" not in run(monkeypatch, burst=10, each=0.01)   # 5 s + 990 x 0.01 s: under a minute
