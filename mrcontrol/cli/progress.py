"""Progress of long runs on standard error: a bar on a terminal, plain periodic lines elsewhere,
nothing with ``--quiet`` (:func:`add_quiet_option`).

A batch (:func:`mrcontrol.execution.run_tasks`) that will take more than :data:`ESTIMATE_OVER` says at
its start how many runs it makes and about how long they take at the rate of its first runs; on a
terminal the bar is drawn again every second with the time passed and what a worker is doing in a task
that takes long (``compiling closed_loop``, ``solving bound_mr: window 2/5``:
:func:`mrcontrol.execution.say_doing`). A run estimated longer than its ``limit`` is refused in one line
(:func:`ci_limit`: an hour under ``CI=true``, unless ``--yes``, :func:`add_yes_option`).
"""

from __future__ import annotations

import os
import shutil
import sys
import threading
import time

from ..errors import UserError

__all__ = ["CI_LIMIT", "ESTIMATE_OVER", "PROGRESS_AFTER", "RATE_AFTER", "Progress", "add_quiet_option",
           "add_yes_option", "ci_limit", "duration_text"]

#: seconds of silence before the progress of a command whose runs are often short (simulate, gain)
PROGRESS_AFTER = 3.0
#: a batch estimated longer than this, s, says so at its start
ESTIMATE_OVER = 60.0
#: under ``CI=true``, a run estimated longer than this, s, is refused without ``--yes``
CI_LIMIT = 3600.0
#: the rate of a batch is measured over this long, this long after its first run finished, s (a report's first
#: hundreds of 100 000 realisations came back at once, and their rate of 0 s each said nothing of its 20 min)
RATE_AFTER = 1.0


def duration_text(seconds: float) -> str:
    """A duration as a person says it.

    >>> duration_text(42.0), duration_text(754.0), duration_text(11000.0)
    ('42 s', '13 min', '3.1 h')
    """
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 5400:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"


def ci_limit(args) -> float | None:
    """The longest run ``args`` may start (``--yes``: any), s: :data:`CI_LIMIT` under ``CI=true``, else none."""
    if getattr(args, "yes", False) or os.environ.get("CI", "").lower() != "true":
        return None
    return CI_LIMIT


class Progress:
    """A progress bar on a terminal (standard error); elsewhere a plain line every tenth of the way.

    Call it as ``progress(done, total)``; ``unit`` names what is counted. ``quiet``: nothing
    at all. ``after``: seconds of silence first, so that a run shorter than that says nothing
    (a command whose runs are often short, such as ``simulate``). ``limit``: a batch estimated
    longer than that, s, is refused (a :class:`~mrcontrol.errors.UserError`), quiet or not.

    A batch of :func:`mrcontrol.execution.run_tasks` calls :meth:`begin` first (the estimate is made
    on its runs; on a terminal the bar is then drawn every second) and :meth:`status` as its workers
    say what they are doing.

    Examples
    --------
    >>> import io
    >>> stream = io.StringIO()
    >>> progress = Progress(2, stream, label="report", unit="runs")
    >>> progress(1, 2); progress(2, 2)
    >>> stream.getvalue().splitlines()[-1]
    'report: 2/2 runs, 0 s'
    """

    WIDTH = 30
    #: seconds between two drawings of the bar on a terminal while nothing finishes
    TICK = 1.0

    def __init__(self, total: int, stream=None, label: str = "sweep", unit: str = "points", *,
                 quiet: bool = False, after: float = 0.0, limit: float | None = None):
        self.stream = stream or sys.stderr
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.total, self.label, self.unit, self.start, self.tenths = total, label, unit, time.monotonic(), 0
        self.quiet, self.after, self.limit = quiet, after, limit
        self.done = 0
        self.lock = threading.RLock()
        #: worker -> what it says it is doing, the latest last, each with since when (they nest)
        self.doing: dict[int, list[tuple[str, float]]] = {}
        #: the batch begun: the tasks done at its start (read back from a journal), when it began, when its
        #: first task finished, and whether its estimate was made
        self.base: int | None = None
        self.began = self.first = 0.0
        #: (when, how many had finished): where the batch's rate is measured from
        self.mark: tuple[float, int] | None = None
        self.estimated = False
        self.ticker: threading.Thread | None = None
        if self.tty and total and not after and not quiet:
            self(0, total)

    # -- a batch ----------------------------------------------------------------------
    def begin(self, done: int, total: int) -> None:
        """A batch of ``total`` tasks starts, ``done`` of them already finished (a journal's)."""
        with self.lock:
            self.base, self.began, self.first, self.mark, self.estimated = done, time.monotonic(), 0.0, None, False
            self.doing.clear()
            self.total, self.done = total, done
            self.tenths = done * 10 // max(total, 1)
            if self.quiet or not total:
                return
            if self.tty and not self.after:
                self._draw(done, total)
                if self.ticker is None or not self.ticker.is_alive():
                    self.ticker = threading.Thread(target=self._tick, daemon=True, name="mrcontrol-progress")
                    self.ticker.start()
            elif done and not self.tty:
                self.stream.write(f"{self.label}: {done}/{total} {self.unit} read back from the journal\n")
                self.stream.flush()

    def end(self) -> None:
        """The batch is over (finished or not): the bar is no longer drawn, its line ended."""
        with self.lock:
            ended, self.base = self.base is not None, None   # the ticker stops
            self.doing.clear()
            if ended and self.tty and not self.quiet and self.done < self.total:
                self.stream.write("\n")
                self.stream.flush()

    def status(self, worker: int, text: str) -> None:
        """Worker ``worker`` says what it is doing (``""``: it is done with it)."""
        with self.lock:
            said = self.doing.setdefault(worker, [])
            if text:
                said.append((text, time.monotonic()))
            elif said:
                said.pop()
            if not said:
                del self.doing[worker]

    def _tick(self) -> None:
        while True:
            time.sleep(self.TICK)
            with self.lock:
                if self.base is None or self.done >= self.total:
                    self.ticker = None
                    return
                self._draw(self.done, self.total)

    def _estimate(self, done: int, total: int) -> None:
        """Once the first runs of the batch have finished: the time the batch takes at their rate, said where
        it is over :data:`ESTIMATE_OVER`, refused where it is over ``limit``. The rate is measured over
        :data:`RATE_AFTER` s from :data:`RATE_AFTER` s after the first run finished: a pool gives its first
        results together (those finished while the tasks were handed out), at no time each."""
        if self.base is None or self.estimated:
            return
        now = time.monotonic()
        ran, runs = done - self.base, total - self.base
        if ran >= 1 and not self.first:
            self.first = now
        if self.first and self.mark is None and now - self.first >= RATE_AFTER:
            self.mark = (now, ran)   # the rate is measured from here on, after the first results
        wanted = min(runs, max(3, min(10, runs // 20)))
        if ran < wanted or runs <= 0 or ran >= runs:
            return
        if self.mark is None or now - self.mark[0] < RATE_AFTER or ran == self.mark[1]:
            return
        self.estimated = True
        each = (now - self.mark[0]) / (ran - self.mark[1])
        whole = (now - self.began) + each * (total - done)
        if self.limit is not None and whole > self.limit:
            raise UserError(f"{runs} {self.unit} would take about {duration_text(whole)} at the rate of the first "
                            f"{ran} ({each:.3g} s each): over {duration_text(self.limit)}, the most a run may take "
                            f"under CI=true; give --yes to run it")
        if whole > ESTIMATE_OVER and not self.quiet:
            if self.tty:
                self.stream.write("\r\033[K")
            self.stream.write(f"{self.label}: {runs} {self.unit} to run, about {duration_text(whole)} at the rate "
                              f"of the first {ran} ({each:.3g} s each)\n")

    # -- drawing ----------------------------------------------------------------------
    def _draw(self, done: int, total: int) -> None:
        elapsed = time.monotonic() - self.start
        filled = self.WIDTH * done // max(total, 1)
        left = f", ~{elapsed / done * (total - done):.0f} s left" if 0 < done < total and self.base is None else ""
        if self.base is not None and 0 < done - self.base and done < total:
            passed = time.monotonic() - self.began
            left = f", ~{passed / (done - self.base) * (total - done):.0f} s left"
        line = (f"\r{self.label} [{'#' * filled}{'.' * (self.WIDTH - filled)}] "
                f"{done}/{total} {self.unit}, {elapsed:.0f} s{left}")
        if self.doing and done < total:
            now = time.monotonic()
            said = max(self.doing.values(), key=lambda said: said[-1][1])   # the worker that spoke last
            text = ": ".join(text for text, _ in said)
            others = len(self.doing) - 1
            more = f"; {others} other worker{'s' * (others > 1)} busy" if others else ""
            width = shutil.get_terminal_size((120, 24)).columns
            line += f"; {text} ({now - said[-1][1]:.0f} s{more})"
            line = line[: max(width, 40)]
        self.stream.write(line + "\033[K")
        if done == total:
            self.stream.write("\n")
        self.stream.flush()

    def __call__(self, done: int, total: int) -> None:
        with self.lock:
            self.done, self.total = done, total
            self._estimate(done, total)
            elapsed = time.monotonic() - self.start
            if self.quiet or elapsed < self.after:
                return
            if self.tty:
                self._draw(done, total)
                return
            if done * 10 // max(total, 1) > self.tenths or done == total:
                self.tenths = done * 10 // max(total, 1)
                self.stream.write(f"{self.label}: {done}/{total} {self.unit}, {elapsed:.0f} s\n")
            self.stream.flush()


def add_quiet_option(parser) -> None:
    """``--quiet``: the commands that show progress on standard error."""
    parser.add_argument("--quiet", action="store_true",
                        help="no progress on standard error (errors and warnings are still said)")


def add_yes_option(parser) -> None:
    """``--yes``: the commands whose runs may be long (an estimate over an hour is refused under ``CI=true``)."""
    parser.add_argument("--yes", action="store_true",
                        help="run even where the run is estimated at over an hour under CI=true (refused without)")
