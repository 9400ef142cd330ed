"""Where batches of closed-loop runs execute: here, or on worker processes started once.

Reports (a task per scenario and road realisation) and sweeps (a task per grid point)
hand their tasks to :func:`run_tasks`, which runs them on any
:class:`concurrent.futures.Executor` (:class:`SerialExecutor` here, :func:`local_executor`
for a pool of processes started once for the whole batch, a Dask client's executor),
gives the results in the order of the tasks, reports progress, and cancels what has
not started when one task fails.

Each process keeps the closed loops it has built in one store, :func:`loop_cache`: a
worker builds (and compiles, or loads from the on-disk cache of
:mod:`mrcontrol.compiled`) each loop once and reuses it for every task that needs it.

Examples
--------
>>> run_tasks(pow, [(2, 3), (3, 2)], SerialExecutor())
[8, 9]
"""

from __future__ import annotations

import concurrent.futures
import concurrent.futures.process
import contextlib
import os
import signal
import sys
import threading
from collections import OrderedDict
from collections.abc import Callable, Hashable, Iterator, Mapping, Sequence

from .errors import UserError

__all__ = ["EXECUTORS", "LOOPS_KEPT", "LoopCache", "SerialExecutor", "clear_loops", "executor_from", "local_executor",
           "loop_cache", "run_tasks", "say_doing"]

#: Closed loops a process keeps (the least recently used goes first when full).
LOOPS_KEPT = 32


class SerialExecutor(concurrent.futures.Executor):
    """An executor that runs each call at once, in this process.

    A call's error is handed to the caller through its future; an interrupt (Ctrl-C, SIGTERM
    raised as an exception) is not an error of the call: it goes up at once, so that nothing
    more runs.
    """

    def submit(self, fn, /, *args, **kwargs):
        future = concurrent.futures.Future()
        try:
            result = fn(*args, **kwargs)
        except Exception as error:  # handed to the caller through the future
            future.set_exception(error)
        else:
            future.set_result(result)
        return future


def local_executor(workers: int | None = None) -> concurrent.futures.Executor:
    """A pool of ``workers`` processes (default ``os.cpu_count()``), or a :class:`SerialExecutor` for 1."""
    workers = workers or os.cpu_count() or 1
    if workers < 1:
        raise UserError(f"workers: expected a whole number >= 1, got {workers}")
    if workers == 1:
        return SerialExecutor()
    return _Pool(workers)


class _Pool(concurrent.futures.ProcessPoolExecutor):
    """A process pool whose workers say what they are doing (:func:`say_doing`) through a pipe to this
    process, where a thread hands it to the listener of the batch running (:func:`run_tasks`).

    Each line is one ``write`` shorter than ``PIPE_BUF``, so the lines of several workers never mix and no
    worker waits on a lock; the pipe does not block a worker (a line that does not fit is dropped). The
    pipe's end is inherited by forked workers only: with another start method the workers say nothing.
    """

    def __init__(self, workers: int):
        self._status_read, status_write = os.pipe()
        os.set_blocking(status_write, False)
        self._status_write: int | None = status_write
        super().__init__(max_workers=workers, initializer=_worker_signals, initargs=(os.getpid(), status_write))
        _quiet_pool_threads()   # from the start: a SIGTERM to the process group ends the workers before this
        #                         process hears it, and the pool's thread then fails on the futures cancelled
        self._status_thread = threading.Thread(target=_read_status, args=(self._status_read,), daemon=True,
                                               name="mrcontrol-status")
        self._status_thread.start()

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        try:
            super().shutdown(wait=wait, cancel_futures=cancel_futures)
        finally:
            if self._status_write is not None:   # the reader sees the end once no worker holds the pipe
                os.close(self._status_write)
                self._status_write = None


#: Linux's ``prctl`` option that has the kernel signal a process when its parent dies
_PR_SET_PDEATHSIG = 1


def _worker_signals(parent: int | None = None, status: int | None = None) -> None:
    """A worker leaves Ctrl-C to the process that started it (which stops the workers), ends on SIGTERM,
    and dies with ``parent`` however the parent ends (SIGKILL included, which no handler of the parent sees):
    on Linux the kernel sends the worker SIGKILL when its parent dies (``prctl(PR_SET_PDEATHSIG)``); a parent
    already gone when this runs ends the worker at once. ``status``: the pipe :func:`say_doing` writes to."""
    global _STATUS_PIPE
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    if status is not None:
        try:
            os.fstat(status)
            _STATUS_PIPE = status
        except OSError:   # not inherited (a start method other than fork): the worker says nothing
            _STATUS_PIPE = None
    if parent is None or not sys.platform.startswith("linux"):
        return
    try:
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
    except (OSError, AttributeError):  # pragma: no cover - a libc without prctl
        return
    if os.getppid() != parent:   # the parent died before the kernel was told
        os._exit(1)


class _QuietPoolThreads:
    """A ``threading.excepthook`` silent for the process pool's own threads only: every other
    thread's error still goes to the hook it replaced."""

    def __init__(self, previous: Callable[[threading.ExceptHookArgs], object]):
        self.previous = previous

    def __call__(self, arguments: threading.ExceptHookArgs) -> None:
        if type(arguments.thread).__module__ != concurrent.futures.process.__name__:
            self.previous(arguments)


def _quiet_pool_threads() -> None:
    """Silence the errors of the process pools' own threads (:class:`_QuietPoolThreads`), once per process."""
    if not isinstance(threading.excepthook, _QuietPoolThreads):
        threading.excepthook = _QuietPoolThreads(threading.excepthook)


def _stop_workers(executor: concurrent.futures.Executor) -> None:
    """End a process pool's workers at once (the tasks they run are abandoned).

    The pool's own threads may then fail on the queues of the ended workers, or on the futures
    cancelled (Python 3.11's pool sets an error on a cancelled future and fails): the process is
    being interrupted, so what they would print is not said.
    """
    processes = list((getattr(executor, "_processes", None) or {}).values())
    if processes:
        _quiet_pool_threads()
    for process in processes:
        process.terminate()


#: what ``--executor`` takes: here, a local process pool, a local Dask cluster, a Dask scheduler
EXECUTORS = ("serial", "local", "dask", "dask=ADDRESS")


@contextlib.contextmanager
def executor_from(spec: str | None = None, workers: int | None = None) -> Iterator[concurrent.futures.Executor]:
    """The executor ``spec`` names, started for the ``with`` block and stopped after it.

    ``"serial"``: this process; ``"local"`` (the default): :func:`local_executor` of
    ``workers`` processes; ``"dask"``: a ``distributed.LocalCluster`` of ``workers``
    single-threaded processes on this machine; ``"dask=ADDRESS"``: the Dask scheduler at
    ``ADDRESS`` (``tcp://host:8786``), through ``distributed.Client(ADDRESS).get_executor()``
    (needs the ``dask`` extra: ``pip install 'mrcontrol[dask]'``).

    Examples
    --------
    >>> with executor_from("serial") as executor:
    ...     run_tasks(divmod, [(7, 2)], executor)
    [(3, 1)]
    """
    spec = spec or "local"
    if spec == "serial":
        yield SerialExecutor()
        return
    if spec == "local":
        with local_executor(workers) as pool:
            yield pool
        return
    if spec != "dask" and not spec.startswith("dask="):
        raise UserError(f"executor: expected one of {', '.join(EXECUTORS)}, got {spec!r}")
    try:
        import distributed
    except ImportError:
        raise UserError("executor: dask needs the dask extra (pip install 'mrcontrol[dask]')") from None
    address = spec.partition("=")[2]
    if spec.startswith("dask=") and not address:
        raise UserError("executor: dask=ADDRESS needs the scheduler's address, e.g. dask=tcp://host:8786")
    with contextlib.ExitStack() as stack:
        if address:
            try:
                client = stack.enter_context(distributed.Client(address, timeout="10s"))
            except OSError as error:
                raise UserError(f"executor: no Dask scheduler at {address} ({error})") from None
        else:
            cluster = stack.enter_context(distributed.LocalCluster(
                n_workers=workers or os.cpu_count() or 1, threads_per_worker=1, processes=True,
                dashboard_address=None))
            client = stack.enter_context(distributed.Client(cluster))
        yield client.get_executor()


#: where this process, a worker of a :class:`_Pool`, writes what it is doing (None: the parent's listener)
_STATUS_PIPE: int | None = None
#: the listener of the batch running in this process: ``listener(worker, text)`` (:func:`run_tasks`)
_LISTENER: Callable[[int, str], None] | None = None
#: the longest line a worker says (a pipe's write of at most PIPE_BUF bytes is whole)
_STATUS_BYTES = 512


def say_doing(text: str) -> None:
    """Say what this process is doing now, inside a task that takes long (``"compiling closed_loop"``,
    ``"solving the clairvoyant bound: window 2/5"``), and ``""`` when it is done with it (each text with
    its ``""``, in a ``finally``: they nest, the building of a loop around its compiling): to the
    progress of the batch running, in this process or, from a worker of :func:`local_executor`, in the
    process that started it. Nothing where no one listens (a Dask worker, a call outside a batch)."""
    if _STATUS_PIPE is not None:
        line = f"{os.getpid()}\t{text}".replace("\n", " ").encode("utf-8", "replace")[:_STATUS_BYTES - 1] + b"\n"
        with contextlib.suppress(OSError):   # a full pipe (BlockingIOError) or a parent gone: unsaid
            os.write(_STATUS_PIPE, line)
        return
    listener = _LISTENER
    if listener is not None:
        with contextlib.suppress(Exception):
            listener(os.getpid(), text)


def _read_status(handle: int) -> None:
    """The thread that hands the workers' lines (:func:`say_doing`) to the listener, until the pipe ends."""
    pending = b""
    try:
        while True:
            chunk = os.read(handle, 4096)
            if not chunk:
                return
            pending += chunk
            *lines, pending = pending.split(b"\n")
            for line in lines:
                worker, _, text = line.decode("utf-8", "replace").partition("\t")
                listener = _LISTENER
                if listener is not None and worker.isdigit():
                    with contextlib.suppress(Exception):
                        listener(int(worker), text)
    except OSError:
        return
    finally:
        with contextlib.suppress(OSError):
            os.close(handle)


@contextlib.contextmanager
def _listening(progress) -> Iterator[None]:
    """``progress.status(worker, text)``, where it has one, hears :func:`say_doing` during the block."""
    global _LISTENER
    listener = getattr(progress, "status", None)
    if listener is None:
        yield
        return
    previous, _LISTENER = _LISTENER, listener
    try:
        yield
    finally:
        _LISTENER = previous


def run_tasks(function: Callable, arguments: Sequence[tuple], executor: concurrent.futures.Executor | None = None,
              progress: Callable[[int, int], None] | None = None, journal=None) -> list:
    """``[function(*a) for a in arguments]`` on ``executor`` (default: here, one after another).

    ``progress(done, total)`` is called as tasks finish (and ``progress.begin(done, total)`` first, where it
    has one; ``progress.status(worker, text)`` hears what a task says it is doing, :func:`say_doing`). When
    a task raises, the tasks not yet started are cancelled and its exception is raised here; an interrupt,
    or an error of ``progress`` or ``journal`` (a run refused, a full disk), stops the workers at once.

    ``journal`` (a :class:`mrcontrol.journal.Journal`): this batch's tasks found in it are not run again,
    their results read back; every task that finishes is recorded in it.
    """
    total = len(arguments)
    results: list = [None] * total
    batch = journal.batch(total) if journal is not None else None
    found = dict(batch.done) if batch is not None else {}
    for index, result in found.items():
        results[index] = result
    pending = [index for index in range(total) if index not in found]
    done = len(found)
    begin = getattr(progress, "begin", None)
    if begin is not None:
        begin(done, total)
    elif progress and done:
        progress(done, total)
    if executor is None:
        executor = SerialExecutor()
    end = getattr(progress, "end", None)
    with _listening(progress), contextlib.ExitStack() as stack:
        if end is not None:
            stack.callback(end)
        if isinstance(executor, SerialExecutor):   # one after another: each kept and said as it finishes
            for index in pending:
                results[index] = function(*arguments[index])
                done += 1
                if batch is not None:
                    batch.record(index, results[index])
                if progress:
                    progress(done, total)
            return results
        futures: dict = {}
        own = False   # whether the error is this process's (progress, journal), not a task's
        try:
            for index in pending:
                futures[executor.submit(function, *arguments[index])] = index
            for future in concurrent.futures.as_completed(futures):
                own = False
                result = future.result()
                own = True
                index = futures[future]
                results[index] = result
                done += 1
                if batch is not None:
                    batch.record(index, result)
                if progress:
                    progress(done, total)
        except BaseException as error:
            stop = own or not isinstance(error, Exception)   # an interrupt, a refusal: the running tasks are not
            if stop:                                         # waited for
                _stop_workers(executor)
            for future in futures:
                future.cancel()
            if isinstance(error, concurrent.futures.process.BrokenProcessPool):
                raise UserError("a worker process ended abruptly (killed, or out of memory?)"
                                + ("; the finished tasks are kept in the journal: the same command with --resume "
                                   "runs the rest" if batch else "")) from None
            raise
    return results


class LoopCache:
    """The ``cache`` of :meth:`mrcontrol.designs.Study.evaluate`, over this process's store.

    The study keys its loops by ``(design, model)``; this view adds ``scope`` (what
    identifies the study: its file and a digest, or a sweep) and the ``overrides`` that
    can change that design's loop (every override but the scenarios' and the other
    designs'), so a loop is reused across tasks that differ only in scenario keys.
    """

    def __init__(self, store: OrderedDict, scope: Hashable, overrides: Mapping | None = None):
        self.store, self.scope, self.overrides = store, scope, dict(overrides or {})

    def _key(self, key):
        design, *model = key
        own = tuple(sorted((name, repr(value)) for name, value in self.overrides.items()
                           if not name.startswith("scenarios.")
                           and not (name.startswith("designs.") and name.split(".")[1] != design)))
        return (self.scope, design, tuple(model), own)

    def __contains__(self, key) -> bool:
        return self._key(key) in self.store

    def __getitem__(self, key):
        full = self._key(key)
        self.store.move_to_end(full)
        return self.store[full]

    def __setitem__(self, key, loop) -> None:
        self.store[self._key(key)] = loop
        while len(self.store) > LOOPS_KEPT:
            self.store.popitem(last=False)

    def __len__(self) -> int:
        return sum(1 for key in self.store if key[0] == self.scope)


#: the closed loops built in this process
_STORE: OrderedDict = OrderedDict()


def loop_cache(scope: Hashable, overrides: Mapping | None = None) -> LoopCache:
    """This process's closed loops for ``scope`` (see :class:`LoopCache`)."""
    return LoopCache(_STORE, scope, overrides)


def clear_loops() -> None:
    """Forget every closed loop this process has built."""
    _STORE.clear()
