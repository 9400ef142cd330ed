"""The benchmark of controllers: every family on every vehicle, tuned the same way, scored on held-out roads.

:func:`~mrcontrol.benchmark.suite.read_suite` reads a suite file, :func:`~mrcontrol.benchmark.run.run_benchmark`
tunes and scores it, :class:`~mrcontrol.benchmark.leaderboard.Leaderboard` writes the table (``mrcontrol
benchmark``, docs/benchmark.md).
"""

from .leaderboard import Leaderboard, check_leaderboard_folder
from .run import Cell, Statistics, run_benchmark
from .suite import Family, Gain, Protocol, Suite, SuiteVehicle, read_suite

__all__ = ["Cell", "Family", "Gain", "Leaderboard", "Protocol", "Statistics", "Suite", "SuiteVehicle",
           "check_leaderboard_folder", "read_suite", "run_benchmark"]
