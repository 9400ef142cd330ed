"""Files that appear whole or not at all.

Examples
--------
>>> import pathlib, tempfile
>>> folder = pathlib.Path(tempfile.mkdtemp())
>>> with atomic_write(folder / "out.csv") as stream:
...     _ = stream.write("time,value\\n")
>>> (folder / "out.csv").read_text()
'time,value\\n'
"""

from __future__ import annotations

import contextlib
import contextvars
import csv
import errno
import io
import itertools
import math
import os
import shutil
import stat
import tempfile
import warnings
from pathlib import Path
from typing import IO
from collections.abc import Iterator, Mapping

import numpy as np

from .errors import UserError
from .limits import MEMORY_ENV, file_limit

#: the errors of a disk that cannot take more (full, over quota, read-only): said in one line
_FULL = (errno.ENOSPC, errno.EDQUOT, errno.EROFS)

__all__ = ["FIGURE_FORMATS", "atomic_directory", "atomic_write", "check_folder_writable", "check_input_file",
           "check_output_file", "check_replaceable_folder", "figure_format", "finite_number",
           "numeric_table", "read_csv_rows", "read_csv_rows_of", "read_numeric_csv", "read_text", "written_together"]


def check_folder_writable(folder: Path, shown: str | os.PathLike) -> None:
    """Refuse, in one line naming ``shown``, a folder in which no file can be made: one that refuses new
    files although it exists (``/proc``), a read-only file system, a full disk. Checked by making (and
    removing) an empty temporary file there (the permission bits say nothing for root or a read-only mount),
    and by the file system's free blocks (an empty file needs none: a full disk still makes it)."""
    try:
        handle, probe = tempfile.mkstemp(dir=folder, prefix=".mrcontrol-probe-")
    except OSError as error:
        raise UserError(f"{shown}: cannot write into {folder} ({error.strerror or error})") from None
    os.close(handle)
    with contextlib.suppress(OSError):
        os.unlink(probe)
    if _free_bytes(folder) == 0:   # an empty file takes no block: a full disk still makes one
        raise UserError(f"{shown}: cannot write into {folder} ({os.strerror(errno.ENOSPC)})")


def check_replaceable_folder(out: str | os.PathLike, marker: str, what: str, parameter: str) -> Path:
    """``out`` if a command may write its folder there (checked before anything runs): a new folder in a writable
    folder, an empty folder, or ``what`` written before (a folder holding the file ``marker``), which is replaced;
    else one line naming ``out`` and the command's ``parameter``."""
    path = Path(out)
    if path.exists() and (not path.is_dir() or (any(path.iterdir()) and not (path / marker).is_file())):
        raise UserError(f"{path} exists and is not {what} (no {marker}); give a new folder or remove it",
                        parameter=parameter)
    parent = path.resolve().parent
    if not parent.is_dir() or not os.access(parent, os.W_OK | os.X_OK):
        raise UserError(f"{path}: cannot write into {parent}", parameter=parameter)
    try:
        check_folder_writable(parent, path)
    except UserError as error:
        raise UserError(error.problem, parameter=parameter) from None
    return path


def _free_bytes(folder: Path) -> int | None:
    """The bytes this process may still write on ``folder``'s file system (root: the reserved blocks too),
    or None where that is not known (no statvfs; a file system that counts no blocks: ramfs, an unbounded
    tmpfs)."""
    try:
        status = os.statvfs(folder)
    except (OSError, AttributeError):   # pragma: no cover - not POSIX
        return None
    if status.f_blocks == 0:
        return None
    blocks = status.f_bfree if hasattr(os, "geteuid") and os.geteuid() == 0 else status.f_bavail
    return blocks * status.f_frsize


#: the formats a figure is written in, by its file's suffix
FIGURE_FORMATS = ("png", "pdf", "svg")


def figure_format(path: str | os.PathLike) -> str:
    """The format of the figure file ``path`` by its suffix (:data:`FIGURE_FORMATS`), refused in one line
    otherwise (a ``.txt`` got PNG data under its name).

    >>> figure_format("loops.PNG"), figure_format("front.svg")
    ('png', 'svg')
    >>> figure_format("loops.txt")
    Traceback (most recent call last):
    ...
    mrcontrol.errors.UserError: loops.txt: expected a figure file ending in .png, .pdf or .svg
    """
    suffix = Path(path).suffix.lower().lstrip(".")
    if suffix not in FIGURE_FORMATS:
        raise UserError(f"{path}: expected a figure file ending in " + ", ".join(f".{f}" for f in FIGURE_FORMATS[:-1])
                        + f" or .{FIGURE_FORMATS[-1]}")
    return suffix


def check_output_file(path: str | os.PathLike) -> Path:
    """``path`` if a file may be written there: not a folder, in an existing folder that can be
    written (checked before a command computes anything; the error names the path given)."""
    path = Path(path)
    if path.is_dir():
        raise UserError(f"{path}: is a folder; expected the name of a file to write")
    folder = path.resolve().parent
    if not folder.is_dir():
        raise UserError(f"{path}: no folder {folder} to write it in")
    if not os.access(folder, os.W_OK | os.X_OK) or (path.exists() and not os.access(path, os.W_OK)):
        raise UserError(f"{path}: cannot be written ({_why_not(folder)})")
    check_folder_writable(folder, path)
    return path


def _why_not(folder: Path) -> str:
    """Why nothing may be written in ``folder``: its file system mounted read-only, or no permission."""
    try:
        read_only = bool(os.statvfs(folder).f_flag & os.ST_RDONLY)
    except (OSError, AttributeError):   # pragma: no cover - not POSIX
        read_only = False
    return os.strerror(errno.EROFS) if read_only else os.strerror(errno.EACCES)


@contextlib.contextmanager
def atomic_write(path: str | os.PathLike, mode: str = "w") -> Iterator[IO]:
    """Open a temporary file beside ``path``; move it onto ``path`` only on success.

    Parameters
    ----------
    path : path-like
        The file to write. Its folder must exist.
    mode : {"w", "wb"}
        Text or binary.
    """
    path = Path(path)
    check_output_file(path)
    try:
        handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".part")
    except OSError as error:
        raise UserError(f"{path}: cannot be written ({error.strerror or error})") from None
    try:
        with os.fdopen(handle, mode) as stream:
            yield stream
        os.chmod(temporary, 0o666 & ~_umask())   # a file like any other, not mkstemp's 0600
        pending = _TOGETHER.get()
        if pending is None:
            os.replace(temporary, path)
        else:   # in place with the others at the end of written_together()
            pending.append((temporary, path))
    except BaseException as error:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(temporary)
        if isinstance(error, OSError) and error.errno in _FULL:
            raise UserError(f"{path}: cannot be written ({error.strerror}); nothing was written") from None
        raise


#: the files written whole (:func:`atomic_write`) in the :func:`written_together` block running, waiting for its end
_TOGETHER: contextvars.ContextVar[list[tuple[str, Path]] | None] = contextvars.ContextVar("together", default=None)


@contextlib.contextmanager
def written_together() -> Iterator[None]:
    """The files :func:`atomic_write` writes in the block appear together at its end, or none of them.

    A command with two outputs (a sweep's CSV and its figure) that meets a full disk on the second leaves
    neither, not the first alone: each is written to its temporary name, and the names are moved into place
    only once every file is whole (a rename takes no space).

    Examples
    --------
    >>> import pathlib, tempfile
    >>> folder = pathlib.Path(tempfile.mkdtemp())
    >>> with written_together():
    ...     with atomic_write(folder / "a.csv") as stream:
    ...         _ = stream.write("a\\n")
    ...     (folder / "a.csv").exists()
    False
    >>> sorted(path.name for path in folder.iterdir())
    ['a.csv']
    """
    pending: list[tuple[str, Path]] = []
    token = _TOGETHER.set(pending)
    try:
        yield
    except BaseException:
        for temporary, _ in pending:
            with contextlib.suppress(OSError):
                os.unlink(temporary)
        raise
    finally:
        _TOGETHER.reset(token)
    for temporary, path in pending:
        os.replace(temporary, path)


@contextlib.contextmanager
def atomic_directory(path: str | os.PathLike) -> Iterator[Path]:
    """Fill a temporary folder beside ``path``; it replaces ``path`` only on success.

    Parameters
    ----------
    path : path-like
        The folder to produce. An existing folder of that name is replaced whole.

    Yields
    ------
    pathlib.Path
        The temporary folder to write into.
    """
    path = Path(path).resolve()
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        _remove_stale(path)
        temporary = Path(tempfile.mkdtemp(dir=path.parent, prefix=f".{path.name}.{os.getpid()}.", suffix=".part"))
        os.chmod(temporary, 0o777 & ~_umask())   # a folder like any other, not mkdtemp's 0700
    except OSError as error:
        raise UserError(f"{path}: cannot be written ({error.strerror or error})") from None
    try:
        yield temporary
        if path.exists():
            old = Path(tempfile.mkdtemp(dir=path.parent, prefix=f".{path.name}.", suffix=".old"))
            os.replace(path, old / path.name)
            os.replace(temporary, path)
            shutil.rmtree(old)
        else:
            os.replace(temporary, path)
    except BaseException as error:
        shutil.rmtree(temporary, ignore_errors=True)
        if isinstance(error, OSError) and error.errno in _FULL:
            raise UserError(f"{path}: cannot be written ({error.strerror}); nothing was written") from None
        raise


def _umask() -> int:
    """This process's umask (read by setting it and setting it back)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _remove_stale(path: Path) -> None:
    """Remove the temporary folders of earlier writes of ``path`` whose process is gone (a crash)."""
    for stale in path.parent.glob(f".{path.name}.*.part"):
        owner = stale.name[len(path.name) + 2:].split(".", 1)[0]
        if owner.isdigit() and not _alive(int(owner)) and stale.is_dir():
            shutil.rmtree(stale, ignore_errors=True)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def read_csv_rows(path: str | os.PathLike) -> list[tuple[int, list[str]]]:
    """The non-blank rows of a CSV file with their line numbers (from 1).

    A missing, unreadable or undecodable file is a :class:`~mrcontrol.errors.UserError`
    naming it.
    """
    return read_csv_rows_of(read_text(path), path)


def read_csv_rows_of(text: str, path: str | os.PathLike) -> list[tuple[int, list[str]]]:
    """:func:`read_csv_rows` of the ``text`` of file ``path`` (named in an error)."""
    try:
        return [(number, row) for number, row in enumerate(csv.reader(io.StringIO(text, newline="")), 1)
                if any(cell.strip() for cell in row)]
    except csv.Error as error:
        raise UserError(f"{path}: cannot read ({error})") from None


def check_input_file(path: str | os.PathLike, what: str = "a file") -> Path:
    """``path`` if it is a regular file no larger than :func:`mrcontrol.limits.file_limit`.

    Every reader of a user's file (parameter and design files, CSV records, JSON results)
    goes through this check first: a missing file, a folder, a device, a pipe or a socket,
    or a file larger than the bound is one :class:`~mrcontrol.errors.UserError` naming it
    (``what`` says what was expected, e.g. ``"a TOML file"``).

    Examples
    --------
    >>> check_input_file("/dev/zero", "a CSV file")
    Traceback (most recent call last):
    ...
    mrcontrol.errors.UserError: /dev/zero: not a regular file (a device, pipe or socket); expected a CSV file
    """
    path = Path(path)
    try:
        status = path.stat()
    except FileNotFoundError:
        raise UserError(f"{path}: no such file, cannot read it") from None
    except OSError as error:
        raise UserError(f"{path}: cannot read ({error.strerror or error})") from None
    if stat.S_ISDIR(status.st_mode):
        raise UserError(f"{path}: is a folder, expected {what}")
    if not stat.S_ISREG(status.st_mode):
        raise UserError(f"{path}: not a regular file (a device, pipe or socket); expected {what}")
    limit = file_limit()
    if status.st_size > limit:
        raise UserError(f"{path}: {status.st_size / 1e6:.4g} MB ({status.st_size} bytes), more than the "
                        f"{limit / 1e6:.4g} MB a file read may be (1/16 of the memory budget, ${MEMORY_ENV})")
    return path


def read_text(path: str | os.PathLike, what: str = "a CSV file") -> str:
    """The text of ``path`` (UTF-8, an optional byte-order mark dropped), checked first by
    :func:`check_input_file`; a missing, unreadable or undecodable file is a
    :class:`~mrcontrol.errors.UserError` naming it."""
    path = check_input_file(path, what)
    try:
        return path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as error:
        raise UserError(f"{path}: cannot read ({error})") from None


def numeric_table(path: str | os.PathLike) -> tuple[list[str], np.ndarray] | None:
    """A CSV file's header and its rows of finite numbers, read by numpy in one pass.

    Returns None where the file is anything else (a short row, a cell that is not a finite
    number, quotes, no header): the caller then reads it row by row with
    :func:`read_csv_rows`, which finds the line and column to name. Blank lines are skipped.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "road.csv"
    >>> _ = path.write_text("time,front\\n0,0.0\\n\\n0.1,0.01\\n")
    >>> header, table = numeric_table(path)
    >>> header, table.tolist()
    (['time', 'front'], [[0.0, 0.0], [0.1, 0.01]])
    >>> _ = path.write_text("time,front\\n0,0.0\\n0.1,x\\n")
    >>> numeric_table(path) is None
    True
    """
    fast = _fast_table(read_text(path))
    return None if fast is None else (list(fast[0]), fast[1])


def _fast_table(text: str) -> tuple[tuple[str, ...], np.ndarray, np.ndarray] | None:
    """``(header, values, line numbers)`` of a CSV text of finite numbers, else None (:func:`numeric_table`)."""
    if '"' in text:
        return None
    lines = text.splitlines()
    start = next((i for i, line in enumerate(lines) if line.strip()), None)
    if start is None:
        return None
    header = tuple(name.strip() for name in lines[start].split(","))
    if len(set(header)) != len(header) or not all(header):
        return None
    numbers = [i + 1 for i, line in enumerate(lines[start + 1:], start + 1) if line.strip()]
    body = [lines[i - 1] for i in numbers]
    if not body or set(map(str.count, body, itertools.repeat(","))) != {len(header) - 1}:
        return None
    try:
        with warnings.catch_warnings():  # a cell that is not a number: an error or, in older numpy, a warning
            warnings.simplefilter("ignore", DeprecationWarning)
            values = np.fromstring(",".join(body), sep=",")
    except ValueError:
        return None
    if values.size != len(body) * len(header) or not np.isfinite(values).all():
        return None
    return header, values.reshape(len(body), len(header)), np.array(numbers, dtype=int)


def read_numeric_csv(path: str | os.PathLike, expected: str, units: Mapping[str, str] | None = None
                     ) -> tuple[tuple[str, ...], np.ndarray, np.ndarray]:
    """A CSV file of numbers: its header, its rows of finite numbers and their line numbers.

    The one reader of the numeric CSV files (road profiles, acceleration records): the fast
    :func:`numeric_table`, else row by row with :func:`read_csv_rows`, which names the line
    and column of what is wrong. The header must have distinct, non-empty names; every row
    as many cells as the header, each a finite number. What the columns must be (their
    names, how many rows, time increasing) is the caller's to check.

    Parameters
    ----------
    path : path-like
        The file.
    expected : str
        The header the file should have, for messages (``"time,acceleration"``).
    units : mapping, optional
        Column -> its unit, for messages (``{"time": "s", "*": "m"}``: ``"*"`` for every other column).

    Returns
    -------
    header : tuple of str
    values : numpy.ndarray, shape (rows, columns)
    lines : numpy.ndarray of int
        The line (from 1) of each row.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "record.csv"
    >>> _ = path.write_text("time,acceleration\\n0,0.5\\n\\n0.1,x\\n")
    >>> read_numeric_csv(path, "time,acceleration", {"time": "s", "acceleration": "m/s^2"})
    Traceback (most recent call last):
    ...
    mrcontrol.errors.UserError: ...record.csv: line 4, column 'acceleration': expected a number in m/s^2, got 'x'
    """
    units = units or {}
    text = read_text(path)
    fast = _fast_table(text)
    if fast is not None:
        return fast
    rows = read_csv_rows_of(text, path)
    if not rows:
        raise UserError(f"{path}: empty, expected a header row '{expected}'")
    header = tuple(name.strip() for name in rows[0][1])
    if len(set(header)) != len(header) or not all(header):
        raise UserError(f"{path}: line {rows[0][0]}: column names must be distinct and non-empty, got "
                        f"'{','.join(header)}'; expected '{expected}'")
    values = []
    for line, row in rows[1:]:
        if len(row) != len(header):
            raise UserError(f"{path}: line {line}: {len(row)} values, expected {len(header)} ({','.join(header)})")
        numbers = []
        for column, cell in zip(header, row):
            value = finite_number(cell)
            if value is None:
                unit = units.get(column, units.get("*"))
                raise UserError(f"{path}: line {line}, column '{column}': expected a number"
                                f"{' in ' + unit if unit else ''}, got {cell.strip()!r}")
            numbers.append(value)
        values.append(numbers)
    table = np.array(values, dtype=float).reshape(len(values), len(header))
    return header, table, np.array([line for line, _ in rows[1:]], dtype=int)


def finite_number(text: str) -> float | None:
    """``text`` as a finite float, or ``None`` (not a number, infinite or NaN).

    >>> finite_number(" 1.5"), finite_number("nan"), finite_number("abc")
    (1.5, None, None)
    """
    try:
        value = float(text)
    except ValueError:
        return None
    return value if math.isfinite(value) else None
