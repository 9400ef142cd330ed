"""The leaderboard of the benchmark of controllers: its tables, its files, the tuned designs.

:class:`Leaderboard` holds what :func:`~mrcontrol.benchmark.run.run_benchmark` found and writes, into one folder
that appears whole or not at all (:meth:`Leaderboard.write`):

- ``leaderboard.md`` and ``leaderboard.html`` (the report's style, every column sortable by a click): for each
  road, rows the families, columns the vehicles, each cell the held-out a_w ratio, the worst tyre's
  deflection ratio and the achieved fraction, each as mean ± sample standard deviation over the realisations;
  a gain tuned to within the protocol's ``edge`` of its range is marked ``†``, a family that does not apply says
  why; then the tuned gains and each family's sample rate;
- ``leaderboard.json``: the protocol, every cell (``cells``) and each road's mean evaluation (``scenarios``, what
  ``mrcontrol check`` compares against a baseline);
- ``leaderboard.parquet`` (with pyarrow) and ``leaderboard.csv``: one row per family, vehicle and road;
- ``designs/VEHICLE.toml``: each vehicle's design file with every family at its tuned gains and the roads at the
  first held-out seed, which ``mrcontrol simulate`` and ``report`` read.
"""

from __future__ import annotations

import copy
import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from ..errors import UserError
from ..fileio import atomic_directory, atomic_write, check_replaceable_folder
from ..report.document import Heading, Items, Paragraph, Table, to_html, to_markdown
from ..study import load_study
from ..tables import Table as DataTable
from ..tables import import_pyarrow
from ..tune import relocated
from .suite import Suite

if TYPE_CHECKING:  # pragma: no cover - types only
    from .run import Cell

__all__ = ["FIGURES", "Leaderboard", "check_leaderboard_folder"]

#: the figures of a cell, with what the tables call them
FIGURES = (("a_w_ratio", "a_w"), ("tyre_ratio", "tyre"), ("achieved_fraction", "fraction"))

#: a small script that sorts a table of the HTML page by the column clicked (by the first number of each cell)
_SORTING = """
document.querySelectorAll("table").forEach(function (table) {
  table.querySelectorAll("th").forEach(function (head, column) {
    head.style.cursor = "pointer";
    head.title = "sort by this column";
    head.addEventListener("click", function () {
      var body = table.tBodies[0], rows = Array.from(body.rows);
      var up = head.dataset.order !== "up";
      function key(row) {
        var text = row.cells[column].textContent, number = parseFloat(text.replace(/^[^0-9.+-]*/, ""));
        return isNaN(number) ? text : number;
      }
      rows.sort(function (a, b) {
        var x = key(a), y = key(b);
        if (typeof x !== typeof y) { return typeof x === "number" ? -1 : 1; }
        return (x < y ? -1 : x > y ? 1 : 0) * (up ? 1 : -1);
      });
      head.dataset.order = up ? "up" : "down";
      rows.forEach(function (row) { body.appendChild(row); });
    });
  });
});
"""


def check_leaderboard_folder(out: str | os.PathLike) -> Path:
    """``out`` if a leaderboard may be written there (checked before anything runs): a new folder in a writable
    folder, an empty folder or a previous leaderboard (a ``leaderboard.json``)."""
    return check_replaceable_folder(out, "leaderboard.json", "a leaderboard folder", "out")


def _number(value: float, digits: int = 3) -> str:
    return f"{value:.{digits}f}"


@dataclass(frozen=True)
class Leaderboard:
    """What a benchmark found (:func:`~mrcontrol.benchmark.run.run_benchmark`)."""

    suite: Suite
    quick: bool
    evaluations: int
    vehicles: tuple[str, ...]
    families: tuple[str, ...]
    cells: dict = field(repr=False)
    #: vehicle -> the tuned ``designs.FAMILY.KEY`` values
    tuned: dict = field(repr=False)
    #: each road's mean evaluation (``{"name": "VEHICLE/ROAD", "designs": [...]}``)
    scenarios: tuple = field(repr=False)
    seconds: float = 0.0
    command: str = ""

    def cell(self, vehicle: str, family: str) -> Cell:
        return self.cells[(vehicle, family)]

    def roads(self) -> list[str]:
        """Every road of the vehicles run, in the order they first appear."""
        found: list[str] = []
        for vehicle in self.vehicles:
            found += [road for road in self.suite.vehicles[vehicle].roads if road not in found]
        return found

    # -- JSON and rows -----------------------------------------------------------------------------------------
    def to_json(self) -> dict:
        protocol = self.suite.protocol
        return {"suite": str(self.suite.file), "name": self.suite.name, "quick": self.quick,
                "command": self.command, "seconds": self.seconds,
                "protocol": {"objective": protocol.objective, "constraints": list(protocol.constraints),
                             "evaluations": self.evaluations, "train_seeds": list(protocol.train_seeds),
                             "test_seeds": list(protocol.test_seeds), "seed": protocol.seed, "edge": protocol.edge},
                "vehicles": list(self.vehicles), "families": list(self.families),
                "cells": [self.cell(v, f).to_json() for f in self.families for v in self.vehicles],
                "scenarios": copy.deepcopy(list(self.scenarios))}

    def rows(self) -> list[dict]:
        """One row per family, vehicle and road (a family that does not apply: one row, its reason)."""
        rows = []
        for family in self.families:
            for vehicle in self.vehicles:
                cell = self.cell(vehicle, family)
                base = {"family": family, "vehicle": vehicle, "road": None, "applies": cell.applies,
                        "reason": cell.reason, "sample_rate": cell.sample_rate,
                        "gains": ";".join(f"{k.split('.')[-1]}={v:.6g}" for k, v in (cell.gains or {}).items()),
                        "at_edge": ";".join(cell.at_edge),
                        "feasible": None if cell.tuning is None else cell.tuning.feasible}
                if not cell.applies:
                    rows.append(base)
                    continue
                for road, figures in (cell.roads or {}).items():
                    row = {**base, "road": road, "realisations": figures["a_w_ratio"].count}
                    for name, _ in FIGURES:
                        value = figures[name]
                        row[f"{name}_mean"] = None if value is None else value.mean
                        row[f"{name}_std"] = None if value is None else value.std
                    rows.append(row)
        return rows

    def table(self) -> DataTable:
        """:meth:`rows` as a :class:`~mrcontrol.tables.Table` (``to_pandas()``, CSV, Parquet)."""
        return DataTable.from_dicts(self.rows(), keys=3, caption=self.suite.name)

    def _repr_html_(self) -> str:
        return "\n".join(block.html() for block in self.blocks())

    # -- the tables --------------------------------------------------------------------------------------------
    def _text(self, cell: Cell, road: str) -> str:
        if not cell.applies:
            return "n/a"
        figures = (cell.roads or {}).get(road)
        if figures is None:
            return "—"
        parts = []
        for name, label in FIGURES:
            value = figures[name]
            if value is not None:
                spread = f" ± {_number(value.std)}" if value.count > 1 else ""
                parts.append(f"{label} {_number(value.mean)}{spread}")
        infeasible = cell.tuning is not None and not cell.tuning.feasible
        return " · ".join(parts) + (" †" if cell.at_edge else "") + (" (infeasible)" if infeasible else "")

    def blocks(self) -> list:
        """The leaderboard as report blocks (:mod:`mrcontrol.report.document`)."""
        protocol = self.suite.protocol
        title = f"{self.suite.name}{' (quick)' if self.quick else ''}"
        blocks: list = [Heading(1, title)]
        if self.command:
            blocks.append(Paragraph(f"`{self.command}` ({self.seconds:.0f} s)"))
        blocks.append(Items((
            f"Tuned: `{protocol.objective}` under " + (", ".join(f"`{c}`" for c in protocol.constraints) or "nothing")
            + f" (`TYRE`: each tyre of the vehicle), {self.evaluations} evaluations per family (`mrcontrol tune`, "
            f"seed {protocol.seed}), on road seeds {protocol.train_seeds[0]}-{protocol.train_seeds[-1]} of each "
            "random road.",
            f"Scored on held-out seeds {protocol.test_seeds[0]}-{protocol.test_seeds[-1]} of each random road and "
            "once on each deterministic road: `a_w` is the ratio of ISO 2631-1 a_w (the vehicle's first comfort "
            "signal) to the baseline's, `tyre` the worst tyre's deflection-rms ratio, `fraction` the achieved "
            "fraction of the clairvoyant bound; mean ± sample standard deviation over the realisations.",
            "† a tuned gain within " + f"{100 * protocol.edge:g} % of an end of its range; (infeasible): no "
            "candidate met the constraints, the least violating is shown.",
        )))
        for road in self.roads():
            blocks.append(Heading(2, f"Road `{road}`"))
            rows = [tuple([f"`{family}`"] + [self._text(self.cell(v, family), road) for v in self.vehicles])
                    for family in self.families]
            blocks.append(Table(("family", *self.vehicles), tuple(rows)))
        blocks.append(Heading(2, "Tuned gains and sample rates"))
        rows = []
        for family in self.families:
            cells = []
            for vehicle in self.vehicles:
                cell = self.cell(vehicle, family)
                if not cell.applies:
                    cells.append("n/a")
                    continue
                gains = ", ".join(f"{k.split('.')[-1]} = {v:.4g}" + (" †" if k.split(".")[-1] in cell.at_edge else "")
                                  for k, v in (cell.gains or {}).items())
                cells.append(f"{gains or 'no free gain'} ({cell.sample_rate:g} Hz)")
            rows.append(tuple([f"`{family}`"] + cells))
        blocks.append(Table(("family", *self.vehicles), tuple(rows)))
        reasons = [f"`{cell.family}` on `{cell.vehicle}`: {cell.reason}" for cell in
                   (self.cell(v, f) for f in self.families for v in self.vehicles) if not cell.applies]
        if reasons:
            blocks += [Heading(2, "Families that do not apply"), Items(tuple(reasons))]
        return blocks

    def markdown(self) -> str:
        return to_markdown(self.blocks())

    def html(self) -> str:
        return to_html(self.blocks(), self.suite.name, script=_SORTING)

    # -- the files ---------------------------------------------------------------------------------------------
    def tuned_document(self, vehicle: str, target: Path) -> dict:
        """The design document of ``vehicle`` at its tuned gains, its roads at the first held-out seed, its
        relative paths rewritten for a file in ``target``."""
        families = [f for f in self.families if self.cell(vehicle, f).applies]
        document = self.suite.document(vehicle, families)
        for name, value in self.tuned[vehicle].items():
            _, family, key = name.split(".", 2)
            document["designs"][family][key] = float(value)
        for table in document["scenarios"].values():
            table["seed"] = self.suite.protocol.test_seeds[0]
        document["report"] = {"realisations": len(self.suite.protocol.test_seeds)}
        return relocated(document, self.suite.vehicles[vehicle].file.resolve().parent, target)

    def write(self, out: str | Path) -> list[str]:
        """Write the leaderboard's files and the tuned design files into folder ``out`` (replaced whole); returns
        what was not written and why (the Parquet file without pyarrow)."""
        import tomli_w

        out = Path(out)
        target = out.resolve() / "designs"
        with atomic_directory(out) as folder:
            (folder / "designs").mkdir()
            for vehicle in self.vehicles:
                path = folder / "designs" / f"{vehicle}.toml"
                with atomic_write(path) as stream:
                    stream.write(f"# Written by mrcontrol benchmark from {self.suite.file.name}: the families of "
                                 f"vehicle {vehicle} at their tuned gains\n")
                    stream.write(tomli_w.dumps(self.tuned_document(vehicle, target)))
                load_study(path)   # what simulate reads
            with atomic_write(folder / "leaderboard.md") as stream:
                stream.write(self.markdown())
            with atomic_write(folder / "leaderboard.html") as stream:
                stream.write(self.html())
            with atomic_write(folder / "leaderboard.json") as stream:
                stream.write(json.dumps(self.to_json(), indent=1) + "\n")
            table = self.table()
            table.write_csv(folder / "leaderboard.csv")
            try:
                import_pyarrow("leaderboard.parquet")
            except UserError as error:   # pyarrow is optional: the CSV has the same rows
                return [f"not written: {error}"]
            table.write_parquet(folder / "leaderboard.parquet")
        return []

