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
import csv
import io
import itertools
import math
import os
import shutil
import tempfile
import warnings
from pathlib import Path
from typing import IO, Iterator

import numpy as np

from .errors import UserError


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
        raise UserError(f"{path}: cannot be written")
    return path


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
    handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".part")
    try:
        with os.fdopen(handle, mode) as stream:
            yield stream
        os.replace(temporary, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(temporary)
        raise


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
    path.parent.mkdir(parents=True, exist_ok=True)
    _remove_stale(path)
    temporary = Path(tempfile.mkdtemp(dir=path.parent, prefix=f".{path.name}.{os.getpid()}.", suffix=".part"))
    try:
        yield temporary
        if path.exists():
            old = Path(tempfile.mkdtemp(dir=path.parent, prefix=f".{path.name}.", suffix=".old"))
            os.replace(path, old / path.name)
            os.replace(temporary, path)
            shutil.rmtree(old)
        else:
            os.replace(temporary, path)
    except BaseException:
        shutil.rmtree(temporary, ignore_errors=True)
        raise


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
    text = read_text(path)
    try:
        return [(number, row) for number, row in enumerate(csv.reader(io.StringIO(text, newline="")), 1)
                if any(cell.strip() for cell in row)]
    except csv.Error as error:
        raise UserError(f"{path}: cannot read ({error})") from None


def read_text(path: str | os.PathLike) -> str:
    """The text of ``path`` (UTF-8, an optional byte-order mark dropped); a missing, unreadable
    or undecodable file is a :class:`~mrcontrol.errors.UserError` naming it."""
    path = Path(path)
    try:
        return path.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise UserError(f"{path}: no such file, cannot read it") from None
    except IsADirectoryError:
        raise UserError(f"{path}: is a folder, cannot read it as a CSV file") from None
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
    text = read_text(path)
    if '"' in text:
        return None
    lines = text.splitlines()
    start = next((i for i, line in enumerate(lines) if line.strip()), None)
    if start is None:
        return None
    header = [name.strip() for name in lines[start].split(",")]
    body = list(filter(str.strip, lines[start + 1:]))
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
    return header, values.reshape(len(body), len(header))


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
