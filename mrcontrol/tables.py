"""Tables of results: HTML for a notebook, a pandas frame, and CSV or Parquet by the file's suffix.

A :class:`Table` is named columns and rows of cells (numbers, words, ``None`` for none). The results
(:class:`~mrcontrol.results.Evaluation`, a sweep's rows, a front, a tuning's candidates) give theirs and
show themselves with it: ``_repr_html_`` in Jupyter, ``to_pandas()``; the applications write theirs with
:meth:`Table.write` (CSV, or Parquet for a ``.parquet`` path: the same columns, the same values).
:func:`ratio_table` is the table of designs against the baseline that the results share, and
:func:`ratio_figure` draws it as bars.

pandas and pyarrow are optional: what needs one says so in one line, with its ``pip install``
(:func:`import_pandas`, :func:`check_table_path`, which the commands call before anything runs).

Examples
--------
>>> table = Table(("design", "x.rms", "x.rms_ratio"), (("passive", 2.0, 1.0), ("skyhook", 1.5, 0.75)), keys=1)
>>> table.dicts()[1]
{'design': 'skyhook', 'x.rms': 1.5, 'x.rms_ratio': 0.75}
>>> "<td>0.75</td>" in table.to_html()
True
>>> table.to_pandas().loc[1, "x.rms_ratio"]
np.float64(0.75)
"""

from __future__ import annotations

import csv
import html
import importlib.util
import itertools
import math
import operator
import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import UserError
from .fileio import atomic_write

__all__ = ["HTML_ROWS", "PARQUET_SUFFIX", "Table", "check_table_path", "csv_cell", "import_pandas",
           "import_pyarrow", "is_parquet", "columns_of", "ratio_figure", "ratio_table", "write_parquet",
           "write_rows"]

#: the suffix of a table written as Parquet (any other: CSV)
PARQUET_SUFFIX = ".parquet"
#: the rows an HTML table shows before it says how many more there are
HTML_ROWS = 60


def import_pandas(what: str = "to_pandas()"):
    """The ``pandas`` module, or one line saying that ``what`` needs it.

    Raises
    ------
    UserError
        pandas is not installed.
    """
    try:
        import pandas
    except ImportError:
        raise UserError(f"{what} needs pandas: pip install pandas") from None
    return pandas


def import_pyarrow(path: str | os.PathLike = "Parquet"):
    """The ``pyarrow`` module (with ``pyarrow.parquet`` loaded), or one line saying that ``path`` needs it."""
    try:
        import pyarrow
        import pyarrow.parquet  # noqa: F401 - loaded as pyarrow.parquet
    except ImportError:
        raise UserError(f"{path}: Parquet needs pyarrow (pip install pyarrow); write a .csv instead") from None
    return pyarrow


def is_parquet(path: str | os.PathLike) -> bool:
    """Whether a table written to ``path`` is Parquet (its suffix is ``.parquet``, in any case)."""
    return Path(path).suffix.lower() == PARQUET_SUFFIX


def check_table_path(path: str | os.PathLike, parameter: str | None = "out") -> None:
    """Refuse, before anything runs, a ``.parquet`` ``path`` where pyarrow is not installed.

    >>> check_table_path("rows.csv")
    """
    if is_parquet(path) and importlib.util.find_spec("pyarrow") is None:
        raise UserError(f"{path}: Parquet needs pyarrow (pip install pyarrow); write a .csv instead",
                        parameter=parameter)


def csv_cell(value) -> str:
    """A cell's CSV text: a float in its shortest round-trip form, nothing for ``None``.

    >>> csv_cell(0.1), csv_cell(None), csv_cell(3), csv_cell("Wk")
    ('0.1', '', '3', 'Wk')
    """
    if isinstance(value, float):
        return repr(float(value))
    return "" if value is None else str(value)


def _html_cell(value) -> str:
    if isinstance(value, float):
        return f"{value:.4g}"
    return "" if value is None else html.escape(str(value))


@dataclass(frozen=True)
class Table:
    """Named columns and rows of cells.

    Attributes
    ----------
    columns : tuple of str
    rows : tuple of tuple
        Each as long as ``columns``; ``None`` where a row has no value.
    keys : int
        How many leading columns name a row (scenario, design, the parameters): the HTML shows them as
        row headers.
    caption : str
    grouped : bool
        The HTML groups the columns after the keys by their ``<signal>.`` prefix (a header row of the
        signals above one of the indices).
    """

    columns: tuple[str, ...]
    rows: tuple[tuple, ...]
    keys: int = 0
    caption: str = ""
    grouped: bool = False

    @classmethod
    def from_dicts(cls, rows: Iterable[Mapping], columns: Sequence[str] | None = None, keys: int = 0,
                   caption: str = "", grouped: bool = False) -> Table:
        """From rows of ``{column: value}`` (a missing column: ``None``); ``columns`` default to every
        column in the order they first appear."""
        rows = list(rows)
        if columns is None:
            columns = columns_of(rows)
        try:   # every row has every column (a sweep's rows): picked in C
            cells = tuple(map(operator.itemgetter(*columns), rows)) if len(columns) > 1 else tuple(
                (row[columns[0]],) for row in rows) if columns else tuple(() for _ in rows)
        except KeyError:
            cells = tuple(tuple(row.get(name) for name in columns) for row in rows)
        return cls(tuple(columns), cells, keys, caption, grouped)

    def dicts(self) -> list[dict]:
        """The rows as ``{column: value}``."""
        return [dict(zip(self.columns, row)) for row in self.rows]

    def column(self, name: str) -> list:
        """The values of column ``name``, row by row."""
        index = self.columns.index(name)
        return [row[index] for row in self.rows]

    def to_pandas(self):
        """The table as a ``pandas.DataFrame`` (needs pandas), one column per column."""
        pandas = import_pandas()
        return pandas.DataFrame(list(self.rows), columns=list(self.columns))

    def write(self, path: str | os.PathLike) -> None:
        """:meth:`write_parquet` for a ``.parquet`` ``path``, else :meth:`write_csv`."""
        if is_parquet(path):
            self.write_parquet(path)
        else:
            self.write_csv(path)

    def write_csv(self, path: str | os.PathLike) -> None:
        """The table as CSV (each cell :func:`csv_cell`), written whole or not at all."""
        with atomic_write(path) as stream:
            writer = csv.writer(stream, lineterminator="\n")
            writer.writerow(self.columns)
            writer.writerows([csv_cell(value) for value in row] for row in self.rows)

    def write_parquet(self, path: str | os.PathLike) -> None:
        """The table as Parquet (needs pyarrow), the columns of the CSV (:func:`write_parquet`)."""
        write_parquet(self.columns, self.rows, range(len(self.columns)), path)

    def to_html(self, max_rows: int = HTML_ROWS) -> str:
        """An HTML ``<table>``: numbers to 4 significant digits, the first ``max_rows`` rows (and how many
        more there are)."""
        parts = ['<table class="mrcontrol-table">']
        if self.caption:
            parts.append(f"<caption>{html.escape(self.caption)}</caption>")
        parts.append(f"<thead>{self._header()}</thead><tbody>")
        for row in self.rows[:max_rows]:
            heads = "".join(f"<th>{_html_cell(value)}</th>" for value in row[:self.keys])
            cells = "".join(f"<td>{_html_cell(value)}</td>" for value in row[self.keys:])
            parts.append(f"<tr>{heads}{cells}</tr>")
        if len(self.rows) > max_rows:
            parts.append(f'<tr><td colspan="{len(self.columns)}">... {len(self.rows) - max_rows} more rows '
                         f"(to_pandas() has every row)</td></tr>")
        parts.append("</tbody></table>")
        return "\n".join(parts)

    def _repr_html_(self) -> str:
        return self.to_html()

    def _header(self) -> str:
        """One row of column names, or (:attr:`grouped`) two: the ``<group>.`` prefixes of the columns after the
        keys, each spanning its columns' names, above those names."""
        if not self.grouped:
            return "<tr>" + "".join(f"<th>{html.escape(name)}</th>" for name in self.columns) + "</tr>"
        top = [f'<th rowspan="2">{html.escape(name)}</th>' for name in self.columns[:self.keys]]
        bottom = []
        groups: list[list] = []   # [group, span, leaf] (a column of no group: rowspan 2)
        for name in self.columns[self.keys:]:
            group, _, leaf = name.rpartition(".")
            if group and groups and groups[-1][0] == group:
                groups[-1][1] += 1
            else:
                groups.append([group, 1, leaf])
            if group:
                bottom.append(f"<th>{html.escape(leaf)}</th>")
        top += [f'<th colspan="{span}">{html.escape(group)}</th>' if group
                else f'<th rowspan="2">{html.escape(leaf)}</th>' for group, span, leaf in groups]
        return f"<tr>{''.join(top)}</tr><tr>{''.join(bottom)}</tr>"


def columns_of(rows: Iterable[Mapping]) -> list[str]:
    """Every column of ``rows``, in the order they first appear.

    >>> columns_of([{"a": 1, "b": 2}, {"a": 3, "c": 4}, {"a": 5, "b": 6}])
    ['a', 'b', 'c']
    """
    seen: dict[str, None] = {}
    for names in dict.fromkeys(map(tuple, rows)):   # each set of columns once (a sweep's rows: one or two)
        seen.update(dict.fromkeys(names))
    return list(seen)


def write_parquet(names: Sequence[str], rows: Sequence, keys: Sequence, path: str | os.PathLike) -> None:
    """Columns ``names`` of ``rows`` (each column ``row[key]``, its key of ``keys``: the rows dicts or sequences)
    as a Parquet file (needs pyarrow), written whole or not at all.

    A column whose first value is a float is a column of doubles (an int among them a double, as pyarrow reads
    them too); else each column is as pyarrow reads it (ints int64, words strings); ``None``, a missing value,
    null; a column that mixes numbers and words the words of the CSV (:func:`csv_cell`). The words are
    dictionary-encoded (the only columns that repeat: encoding the others only costs time).
    """
    pyarrow = import_pyarrow(path)
    _write_arrays(pyarrow, names, _arrow_columns(pyarrow, rows, keys), path)


def _write_arrays(pyarrow, names: Sequence[str], arrays: list, path: str | os.PathLike) -> None:
    words = [name for name, array in zip(names, arrays) if pyarrow.types.is_string(array.type)]
    data = pyarrow.Table.from_arrays(arrays, names=list(names))
    with atomic_write(path, "wb") as stream:
        pyarrow.parquet.write_table(data, stream, use_dictionary=words)


def write_rows(rows: Sequence[Mapping], path: str | os.PathLike, columns: Sequence[str] | None = None) -> None:
    """Rows of ``{column: value}`` as CSV, or as Parquet for a ``.parquet`` ``path`` (:func:`write_parquet`), the
    same columns (``columns``, default :func:`columns_of`; a missing value empty, null), written whole or not at all.

    >>> import pathlib, tempfile
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "rows.csv"
    >>> write_rows([{"design": "passive", "x.rms": 0.1}, {"design": "skyhook"}], path)
    >>> path.read_text()
    'design,x.rms\\npassive,0.1\\nskyhook,\\n'
    """
    rows = list(rows)
    if not is_parquet(path):
        Table.from_dicts(rows, columns).write_csv(path)
        return
    pyarrow = import_pyarrow(path)
    if columns is None and rows and set(map(len, rows)) == {len(rows[0])}:
        names = list(rows[0])
        try:   # as many columns in every row as in the first, and each of its: the same columns (a sweep's rows)
            _write_arrays(pyarrow, names, _arrow_columns(pyarrow, rows, names, strict=True), path)
            return
        except KeyError:
            pass
    names = list(columns) if columns is not None else columns_of(rows)
    _write_arrays(pyarrow, names, _arrow_columns(pyarrow, rows, names), path)


def _arrow_columns(pyarrow, rows: Sequence, keys: Sequence, strict: bool = False) -> list:
    """The pyarrow array of ``row[key]`` of every row for each key; the columns whose first value is a float read
    together through numpy (pyarrow's own reading of Python objects takes longer). ``strict``: a row without a
    key raises KeyError (else its value is null)."""
    first = rows[0] if rows else None
    numbers = [key for key in keys if first is not None and isinstance(_cell(first, key), float)]
    found: dict = {}
    if len(numbers) > 1:
        try:
            flat = np.fromiter(itertools.chain.from_iterable(map(operator.itemgetter(*numbers), rows)), dtype=float,
                               count=len(rows) * len(numbers))
            block = flat.reshape(-1, len(numbers)).T.copy()   # a row per column: each contiguous
            found = {key: pyarrow.array(column) for key, column in zip(numbers, block)}
        except (TypeError, ValueError, KeyError):   # None, a word, a missing value: column by column
            found = {}
    return [found[key] if key in found else _arrow_column(pyarrow, rows, key, strict) for key in keys]


def _cell(row, key):
    return row.get(key) if isinstance(row, Mapping) else row[key]


def _arrow_column(pyarrow, rows: Sequence, key, strict: bool):
    """The pyarrow array of ``row[key]`` of every row (see :func:`_arrow_columns`)."""
    get = operator.itemgetter(key)
    if rows and isinstance(_cell(rows[0], key), float):
        try:
            return pyarrow.array(np.fromiter(map(get, rows), dtype=float, count=len(rows)))
        except (TypeError, ValueError):   # None, a word: as below
            pass
        except KeyError:
            if strict:
                raise
    try:
        values = list(map(get, rows))
    except KeyError:
        if strict:
            raise
        values = [row.get(key) for row in rows]
    try:
        return pyarrow.array(values)
    except (pyarrow.ArrowInvalid, pyarrow.ArrowTypeError):
        return pyarrow.array([None if value is None else csv_cell(value) for value in values])


def ratio_table(rows: Sequence[Mapping], keys: Sequence[str], baseline: str | None, caption: str = "") -> Table:
    """The table of designs against the baseline: for each row the ``keys`` (``design`` among them), each scored
    signal's ``rms`` and ``rms_ratio``, each comfort signal's ``a_w`` and ``a_w_ratio`` (to the baseline's row
    with the same keys but the design), and ``achieved_fraction`` where a row has one.

    ``rows`` are flat, as a sweep's: ``<signal>.rms``, ``<signal>.rms_ratio``, ``<comfort signal>.a_w``.

    >>> rows = [{"design": "passive", "x.rms": 2.0, "x.rms_ratio": 1.0, "seat.a_w": 0.5},
    ...         {"design": "skyhook", "x.rms": 1.5, "x.rms_ratio": 0.75, "seat.a_w": 0.4}]
    >>> ratio_table(rows, ["design"], "passive").dicts()[1]
    {'design': 'skyhook', 'x.rms': 1.5, 'x.rms_ratio': 0.75, 'seat.a_w': 0.4, 'seat.a_w_ratio': 0.8}
    """
    names = list(dict.fromkeys(name for row in rows for name in row))
    signals = [name[:-len(".rms_ratio")] for name in names if name.endswith(".rms_ratio")]
    comfort = [name[:-len(".a_w")] for name in names if name.endswith(".a_w")]
    columns = list(keys) + [f"{s}.{i}" for s in signals for i in ("rms", "rms_ratio")]
    columns += [f"{s}.{i}" for s in comfort for i in ("a_w", "a_w_ratio")]
    if "achieved_fraction" in names:
        columns.append("achieved_fraction")
    others = [key for key in keys if key != "design"]
    bases = {tuple(row.get(key) for key in others): row for row in rows if row.get("design") == baseline}
    table = []
    for row in rows:
        base = bases.get(tuple(row.get(key) for key in others), {})
        entry = dict(row)
        for signal in comfort:
            entry[f"{signal}.a_w_ratio"] = _ratio(row.get(f"{signal}.a_w"), base.get(f"{signal}.a_w"))
        table.append(entry)
    return Table.from_dicts(table, columns, len(keys), caption, grouped=True)


def _ratio(value, base) -> float | None:
    if value is None or base is None:
        return None
    return value / base if base != 0 else math.nan


def ratio_figure(table: Table, baseline: str | None = None, title: str = ""):
    """Bars of each design's ratios to the baseline (every ``*_ratio`` column of ``table``: a group of bars per
    signal), one panel per scenario, a line at 1 (the baseline's, whose bars are left out); returns the
    ``matplotlib.figure.Figure``.

    >>> table = ratio_table([{"scenario": "road", "design": "passive", "x.rms": 2.0, "x.rms_ratio": 1.0},
    ...                      {"scenario": "road", "design": "skyhook", "x.rms": 1.5, "x.rms_ratio": 0.75}],
    ...                     ["scenario", "design"], "passive")
    >>> figure = ratio_figure(table, "passive")
    >>> [float(bar.get_height()) for bar in figure.axes[0].patches]
    [0.75]
    """
    from matplotlib.figure import Figure

    from .plotting import line_styles

    quantities = [name for name in table.columns[table.keys:] if name.endswith("_ratio")]
    rows = [row for row in table.dicts() if row.get("design") != baseline]
    scenarios = list(dict.fromkeys(row.get("scenario") for row in rows)) or [None]
    designs = list(dict.fromkeys(row["design"] for row in rows))
    styles = line_styles(len(designs))
    wide = min(14.0, max(6.0, 0.25 * len(quantities) * max(1, len(designs)) + 2.0))
    figure = Figure(figsize=(wide, 1.0 + 3.4 * len(scenarios)), layout="constrained")
    axes = figure.subplots(len(scenarios), 1, squeeze=False)[:, 0]
    width = 0.8 / max(1, len(designs))
    for axis, scenario in zip(axes, scenarios):
        for number, (design, style) in enumerate(zip(designs, styles)):
            found = next((row for row in rows if row["design"] == design and row.get("scenario") == scenario), {})
            heights = [math.nan if found.get(q) is None else found[q] for q in quantities]
            positions = [i + (number - (len(designs) - 1) / 2) * width for i in range(len(quantities))]
            axis.bar(positions, heights, width, label=design, color=style["color"])
        axis.axhline(1.0, color="k", linewidth=0.8, linestyle="--", label=baseline or "baseline")
        axis.set_xticks(range(len(quantities)), [q.removesuffix("_ratio") for q in quantities], fontsize=8,
                        rotation=25 if len(quantities) > 3 else 0, ha="right" if len(quantities) > 3 else "center")
        axis.set_ylabel(f"ratio to {baseline}" if baseline else "ratio to the baseline")
        axis.set_title(f"scenario {scenario}" if scenario is not None else "", fontsize=9)
        axis.grid(True, axis="y", alpha=0.3)
    axes[0].legend(fontsize=7)
    if title:
        figure.suptitle(title, fontsize=10)
    return figure
