"""How a study is run, apart from what it models: :class:`RunOptions`, passed beside a study.

A study (:class:`~mrcontrol.study.Study`) is what a design file says; how its runs are made —
compiled to C or on CasADi's virtual machine, with every scenario shortened, on which executor
and how many workers, with what progress callback — is given beside it, by the command line or
the caller, and never stored in it.

Examples
--------
>>> options = RunOptions(compile=False, duration=0.5)
>>> options.compiles(None), options.for_tasks() == RunOptions(compile=False, duration=0.5)
(False, True)
"""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import Executor
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

from ..errors import UserError

if TYPE_CHECKING:  # pragma: no cover
    from ..journal import Journal

__all__ = ["RunOptions"]


@dataclass(frozen=True)
class RunOptions:
    """How to run a study.

    Parameters
    ----------
    compile : bool, optional
        Compile the closed loops to C (``None``: the design file's ``compile`` key, else
        :func:`mrcontrol.compiled.default_compile`, compiled where a C compiler is found).
    duration : float, optional
        s: every scenario's duration (as ``--duration``; ``None`` keeps the file's).
    executor : concurrent.futures.Executor, optional
        Where batches of runs go (a report's realisations, a sweep's points, a tune's candidates);
        default: here, one after another.
    workers : int, optional
        Processes of a local executor the caller starts (``mrcontrol.execution.executor_from``).
    progress : callable, optional
        ``progress(done, total)`` as runs (or tasks) finish.
    journal : mrcontrol.journal.Journal, optional
        Where the finished tasks of each batch are kept, and read back from when a run resumes
        (:func:`mrcontrol.execution.run_tasks`); none by default.
    """

    compile: bool | None = None
    duration: float | None = None
    executor: Executor | None = None
    workers: int | None = None
    progress: Callable[[int, int], None] | None = None
    journal: Journal | None = None

    def __post_init__(self):
        if self.duration is not None and not self.duration > 0:
            raise UserError(f"must be positive, got {self.duration} s", parameter="duration")
        if self.workers is not None and not (isinstance(self.workers, int) and self.workers >= 1):
            raise UserError(f"expected a whole number >= 1, got {self.workers}", parameter="workers")

    def compiles(self, file_choice: bool | None) -> bool:
        """Whether loops are compiled: this option, else ``file_choice`` (the design file's
        ``compile`` key), else :func:`mrcontrol.compiled.default_compile`."""
        if self.compile is not None:
            return bool(self.compile)
        if file_choice is not None:
            return bool(file_choice)
        from ..compiled import default_compile

        return default_compile()

    def for_tasks(self) -> RunOptions:
        """The options a task takes to a worker: how each run is made, not where batches go."""
        return replace(self, executor=None, workers=None, progress=None, journal=None)
