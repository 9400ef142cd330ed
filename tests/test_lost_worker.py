"""A worker lost mid-sweep (issue 28, item 7).

On a Dask ``LocalCluster`` of three workers, one worker killed (SIGKILL) while the sweep runs: Dask runs
its tasks again on the others (and the nanny starts a new worker), and the sweep's rows are complete and
the serial sweep's to the bit. A local process pool cannot reschedule: a worker lost there is one line
(exit 2), the finished points kept in the journal for ``--resume``.
"""

from __future__ import annotations

import os
import signal
from pathlib import Path

import pytest

from mrcontrol.cli import main
from mrcontrol.study import RunOptions, load_study
from mrcontrol.sweep import sweep

ROOT = Path(__file__).resolve().parents[1]
BENCHMARK = ROOT / "designs/benchmark_quarter_skyhook.toml"
GRID = {"scenarios.iso_c_20.seed": list(range(1, 25))}
OPTIONS = RunOptions(compile=False, duration=0.5)


def test_a_dask_worker_killed_mid_sweep_leaves_the_serial_result():
    distributed = pytest.importorskip("distributed", reason="needs the dask extra (pip install 'mrcontrol[dask]')")
    study = load_study(BENCHMARK)
    serial = sweep(study, GRID, options=OPTIONS)
    killed: list[int] = []
    cluster_options = {"n_workers": 3, "threads_per_worker": 1, "processes": True, "dashboard_address": None}
    with distributed.LocalCluster(**cluster_options) as cluster, distributed.Client(cluster) as client:
        pids = client.run(os.getpid)                     # worker address -> its process
        victim = sorted(pids)[0]

        def progress(done: int, total: int) -> None:
            if done == 6 and not killed:                 # a quarter of the way: a worker dies, as an OOM kill does
                os.kill(pids[victim], signal.SIGKILL)
                killed.append(pids[victim])

        rows = sweep(study, GRID, options=RunOptions(compile=False, duration=0.5, executor=client.get_executor(),
                                                     progress=progress))
        assert killed and victim not in client.run(os.getpid)   # it did die (its nanny started another)
    assert rows == serial


def test_a_local_worker_killed_mid_sweep_is_one_line_and_resumes(tmp_path, capsys, monkeypatch):
    import mrcontrol.cli.progress as progress_module

    out = tmp_path / "s.csv"
    arguments = ["sweep", str(BENCHMARK), "--param", "scenarios.iso_c_20.seed=1:24:24", "--duration", "0.5",
                 "--no-compile", "--workers", "2", "--out", str(out)]
    original = progress_module.Progress.__call__
    killed: list[int] = []

    def killing(self, done, total):
        if done == 4 and not killed:                     # a worker of the pool dies (OOM, kill -9)
            import multiprocessing

            pid = multiprocessing.active_children()[0].pid
            os.kill(pid, signal.SIGKILL)
            killed.append(pid)
        return original(self, done, total)

    monkeypatch.setattr(progress_module.Progress, "__call__", killing)
    assert main(arguments) == 2
    err = capsys.readouterr().err
    assert killed and err.splitlines()[-1] == ("mrcontrol sweep: error: a worker process ended abruptly (killed, or "
                                               "out of memory?); the finished tasks are kept in the journal: the same "
                                               "command with --resume runs the rest")
    assert not out.exists() and Path(f"{out}.journal").exists()
    monkeypatch.setattr(progress_module.Progress, "__call__", original)
    assert main([*arguments, "--resume"]) == 0
    whole = tmp_path / "whole.csv"
    assert main([*arguments[:-1], str(whole), "--workers", "1"]) == 0
    assert out.read_bytes() == whole.read_bytes()
