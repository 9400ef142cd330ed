"""What a long run keeps beside its output: a lock while it runs, and a journal of the tasks it finished.

A sweep, a front or a robustness run writes its output once, at its end. While it runs,
:class:`Journal` appends each finished task's result to ``OUT.journal`` beside the output; a run
interrupted (Ctrl-C, SIGTERM, a killed process or machine) leaves the journal, and the same command
with ``--resume`` reads it: the finished tasks are taken from it, only the others run, and the output
is the one an uninterrupted run writes, byte for byte (a result read back is the object that was
written: pickled). The journal names the run it belongs to (``identity``: a digest of the design file,
its models and the options, :meth:`mrcontrol.study.Study.fingerprint`); one of another run is refused.
A record is framed by its length and SHA-256, so the record a crash cut short is dropped on reading.
The journal holds the results of this user's own runs and is read like the cache of compiled loops:
from a folder of theirs, trusted.

:func:`output_lock` keeps two runs from writing one output at once: the second is refused in one
line naming the first's process (``OUT.lock``, a POSIX ``flock``: the kernel releases it however the
first ends, so a lock left by a killed run is taken over).

Examples
--------
>>> import pathlib, tempfile
>>> path = pathlib.Path(tempfile.mkdtemp()) / "out.csv.journal"
>>> with Journal.open(path, "run-1") as journal:
...     batch = journal.batch(3)
...     batch.record(0, {"x": 1.5})
>>> with Journal.open(path, "run-1", resume=True) as journal:
...     journal.batch(3).done
{0: {'x': 1.5}}
"""

from __future__ import annotations

import contextlib
import errno
import hashlib
import os
import pickle
import struct
import time
from collections.abc import Iterator
from pathlib import Path

from .errors import UserError

__all__ = ["JOURNAL_SUFFIX", "LOCK_SUFFIX", "Batch", "Journal", "journal_path", "output_lock"]

#: the journal of output ``OUT`` is ``OUT.journal``; its lock ``OUT.lock``
JOURNAL_SUFFIX = ".journal"
LOCK_SUFFIX = ".lock"
#: the first line of a journal, then the run's identity on the second
_MAGIC = b"mrcontrol journal 1\n"
#: how a lock's note begins (``process PID, COMMAND``)
_LOCK_NOTE = b"process "
#: a record: its payload's length and SHA-256, then the payload (a pickle)
_FRAME = struct.Struct(">Q32s")
#: the longest a finished task waits for its record to reach the disk (fsync), s
SYNC_EVERY = 1.0

#: the errors of a disk that cannot take more (full, over quota, read-only)
_FULL = (errno.ENOSPC, errno.EDQUOT, errno.EROFS)


def journal_path(output: str | os.PathLike) -> Path:
    """The journal of ``output``: beside it, ``OUT.journal``."""
    return Path(f"{os.fspath(output).rstrip('/')}{JOURNAL_SUFFIX}")


class Batch:
    """One batch of tasks in a journal (:meth:`Journal.batch`): the results found, and :meth:`record`."""

    def __init__(self, journal: Journal, number: int, total: int, done: dict):
        self.journal, self.number, self.total, self.done = journal, number, total, done

    def record(self, index: int, result) -> None:
        """Keep task ``index``'s ``result``."""
        self.journal._append((self.number, index, self.total, result))


class Journal:
    """The tasks of one run finished so far, in a file (module docstring); :meth:`open` it.

    The run's batches of tasks (:func:`mrcontrol.execution.run_tasks`, once per batch) are numbered
    in the order the run asks for them (:meth:`batch`), each task by its place in its batch.
    """

    def __init__(self, path: Path, identity: str, stream, found: dict):
        self.path, self.identity, self.stream, self.found = path, identity, stream, found
        self.batches = 0
        self.recorded = 0
        self._synced = time.monotonic()

    @classmethod
    def open(cls, path: str | os.PathLike, identity: str, *, resume: bool = False) -> Journal:
        """The journal at ``path`` of the run ``identity``: with ``resume``, its records are read (a journal
        of another run refused); else, or where there is none, a new one (replacing any there)."""
        path = Path(path)
        found: dict = {}
        if not _ours(path, _MAGIC):   # a file of that name that is not a journal: the user's, never replaced
            raise UserError(f"{path}: exists and is not a journal of mrcontrol; move it, or write elsewhere")
        if resume and path.exists():
            found, end = _read(path, identity)
            try:
                stream = open(path, "r+b", buffering=0)
                stream.truncate(end)   # the record a crash cut short goes
                stream.seek(end)
            except OSError as error:
                raise UserError(f"{path}: cannot be written ({error.strerror or error})") from None
            return cls(path, identity, stream, found)
        try:
            stream = open(path, "wb", buffering=0)
        except OSError as error:
            raise UserError(f"{path}: cannot be written ({error.strerror or error})") from None
        try:
            stream.write(_MAGIC + identity.encode() + b"\n")
        except OSError as error:   # a full disk: no journal without its header is left behind
            with contextlib.suppress(OSError):
                stream.close()
            with contextlib.suppress(OSError):
                path.unlink()
            raise UserError(f"{path}: cannot be written ({error.strerror or error})") from None
        return cls(path, identity, stream, found)

    def __enter__(self) -> Journal:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    @property
    def kept(self) -> int:
        """Tasks finished and kept: those read back and those recorded since."""
        return len(self.found) + self.recorded

    def batch(self, total: int) -> Batch:
        """The next batch of ``total`` tasks: the results the journal has of it (refused where the journal's
        batch of that number had another count: not this run)."""
        number = self.batches
        self.batches += 1
        done = {}
        for (batch, index), (count, result) in self.found.items():
            if batch != number:
                continue
            if count != total or not 0 <= index < total:
                raise UserError(f"{self.path}: the journal of another run (batch {number} had {count} tasks, this "
                                f"run's has {total}); remove it, or run without --resume")
            done[index] = result
        return Batch(self, number, total, done)

    def _append(self, record: tuple) -> None:
        payload = pickle.dumps(record, protocol=pickle.HIGHEST_PROTOCOL)
        try:
            self.stream.write(_FRAME.pack(len(payload), hashlib.sha256(payload).digest()) + payload)
            if time.monotonic() - self._synced >= SYNC_EVERY:
                os.fsync(self.stream.fileno())
                self._synced = time.monotonic()
        except OSError as error:
            hint = "" if error.errno not in _FULL else ": free space and --resume"
            raise UserError(f"{self.path}: cannot be written ({error.strerror or error}); the tasks finished before "
                            f"are kept in it{hint}") from None
        self.recorded += 1

    def close(self) -> None:
        """Write what is kept to the disk and close the file (it stays, for ``--resume``)."""
        if self.stream.closed:
            return
        with contextlib.suppress(OSError):
            os.fsync(self.stream.fileno())
        with contextlib.suppress(OSError):
            self.stream.close()

    def remove(self) -> None:
        """Close and delete the journal: its run's output is written."""
        self.close()
        with contextlib.suppress(FileNotFoundError):
            self.path.unlink()


def _read(path: Path, identity: str) -> tuple[dict, int]:
    """``((batch, index) -> (count, result), where the last whole record ends)`` of the journal at ``path``."""
    try:
        data = path.read_bytes()
    except OSError as error:
        raise UserError(f"{path}: cannot read ({error.strerror or error})") from None
    header = _MAGIC + identity.encode() + b"\n"
    if not data.startswith(_MAGIC):
        raise UserError(f"{path}: not a journal of mrcontrol; remove it, or run without --resume")
    if not data.startswith(header):
        raise UserError(f"{path}: the journal of another run (the design file, its models or the options differ); "
                        f"remove it, or run without --resume")
    found: dict = {}
    position = len(header)
    while position + _FRAME.size <= len(data):
        length, digest = _FRAME.unpack_from(data, position)
        payload = data[position + _FRAME.size: position + _FRAME.size + length]
        if len(payload) != length or hashlib.sha256(payload).digest() != digest:
            break   # cut short by a crash: this record and anything after it are not kept
        try:
            batch, index, count, result = pickle.loads(payload)
        except Exception:   # a record this version cannot read: as if cut short
            break
        found[(batch, index)] = (count, result)
        position += _FRAME.size + length
    return found, position


def _ours(path: Path, start: bytes) -> bool:
    """Whether ``path`` is absent, empty or begins with ``start`` (a file this module wrote: a journal's
    header, a lock's note), so that it may be replaced or removed; any other file is a user's."""
    try:
        with open(path, "rb") as stream:
            head = stream.read(len(start))
    except FileNotFoundError:
        return True
    except OSError:
        return False
    return head == b"" or start.startswith(head) or head.startswith(start)


def _owner(lock: Path) -> str:
    try:
        text = lock.read_text(encoding="utf-8", errors="replace").strip()
    except OSError:
        text = ""
    return text or "another process"


@contextlib.contextmanager
def output_lock(output: str | os.PathLike, command: str = "mrcontrol") -> Iterator[Path]:
    """Hold ``OUT.lock`` beside ``output`` for the ``with`` block: a run already holding it is said in one
    line (a :class:`~mrcontrol.errors.UserError` naming its process and ``command``), never waited for.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> out = pathlib.Path(tempfile.mkdtemp()) / "s.csv"
    >>> with output_lock(out, "mrcontrol sweep"):
    ...     with output_lock(out, "mrcontrol sweep"):
    ...         pass
    Traceback (most recent call last):
    ...
    mrcontrol.errors.UserError: ...s.csv: another run is writing it (process ..., mrcontrol sweep; lock ...
    """
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX: no lock (each output is still written whole)
        yield Path(f"{os.fspath(output)}{LOCK_SUFFIX}")
        return
    lock = Path(f"{os.fspath(output).rstrip('/')}{LOCK_SUFFIX}")
    if not _ours(lock, _LOCK_NOTE):   # a file of that name that no run of mrcontrol wrote: never truncated
        raise UserError(f"{output}: {lock} exists and is not a lock of mrcontrol; move it, or write elsewhere")
    while True:
        try:
            handle = os.open(lock, os.O_RDWR | os.O_CREAT, 0o666)
        except OSError as error:
            raise UserError(f"{output}: cannot make its lock {lock} ({error.strerror or error})") from None
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(handle)
            raise UserError(f"{output}: another run is writing it ({_owner(lock)}; lock {lock}); wait for it to "
                            f"end, or write elsewhere") from None
        try:   # the file locked may have been removed by the run that held it, just before: take the new one
            same = os.stat(lock).st_ino == os.fstat(handle).st_ino
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(handle)
    try:
        os.ftruncate(handle, 0)
        os.write(handle, _LOCK_NOTE + f"{os.getpid()}, {command}\n".encode())
    except OSError:   # the lock holds without its note
        pass
    try:
        yield lock
    finally:
        with contextlib.suppress(OSError):
            os.unlink(lock)
        os.close(handle)
