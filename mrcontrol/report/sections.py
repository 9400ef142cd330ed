"""The report's sections beyond the scores: robustness on sampled cars, and the exported designs.

:class:`Robustness` holds a report's runs on the cars sampled from the file's ``[uncertainty]``
(:func:`mrcontrol.study.robustness.run_cars`) and, where ``[uncertainty] sensitivity = true``, each
design's Sobol indices (the cars are then Saltelli's design: ``samples`` base points, ``samples (d + 2)``
cars for ``d`` parameters; the statistics are taken over its ``2 samples`` independent cars, ``A`` and
``B``). :func:`robustness_blocks` and :func:`export_blocks` write the two sections (:mod:`.document`'s
blocks), which :meth:`mrcontrol.report.model.Report.blocks` places.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..study import Study
from ..study.robustness import most_influential
from .document import Heading, Image, Items, Paragraph, Table
from .text import number, plural

__all__ = ["ROBUSTNESS_FIGURE", "Robustness", "export_blocks", "robustness_blocks"]

#: the box plots of the robustness section, one per scenario
ROBUSTNESS_FIGURE = "robustness_{scenario}.png"


@dataclass(frozen=True)
class Robustness:
    """A report's runs on sampled cars: the cars (key -> value), each car's figures (scenario -> design ->
    figures), the headline ``(signal, index)`` and the nominal car's headline of each design; with
    ``sensitivity``, the cars are Saltelli's design and its first ``independent`` cars (``A`` and ``B``)
    are those the statistics are taken over."""

    cars: tuple[dict, ...]
    figures: tuple[dict, ...]
    headline: tuple[str, str]
    nominal: dict[str, dict[str, float]]
    #: scenario -> design -> key -> ``{"first": S_i, "total": ST_i}`` (:func:`mrcontrol.study.robustness.sensitivity`)
    sensitivity: dict = field(default_factory=dict)
    #: the cars the statistics are taken over (None: every car)
    independent: int | None = None

    def values(self, scenario: str, design: str) -> list[float]:
        """The headline figure of ``design`` on each independent car."""
        signal, index = self.headline
        return [car[scenario][design]["indices"][signal][index] for car in self.figures[: self.independent]]

    def most_influential(self, scenario: str, design: str) -> str | None:
        """The uncertain parameter of the highest total Sobol index of ``design`` (None without sensitivity)."""
        return most_influential(self.sensitivity.get(scenario, {}).get(design, {}))

    def to_json(self) -> dict:
        return {"headline": f"{self.headline[0]}.{self.headline[1]}", "cars": list(self.cars),
                "nominal": self.nominal,
                "values": {scenario: {design: self.values(scenario, design) for design in designs}
                           for scenario, designs in self.nominal.items()},
                **({"sensitivity": self.sensitivity,
                    "most_influential": {scenario: {design: self.most_influential(scenario, design)
                                                    for design in designs}
                                         for scenario, designs in self.nominal.items()}}
                   if self.sensitivity else {})}


def robustness_blocks(found: Robustness, study: Study) -> list:
    """The Robustness section: each design's headline ratio across the sampled cars (nominal car, mean, 95th
    percentile, worst, how often it beats the baseline, a box plot per scenario) and, with sensitivity, the
    parameter that moves it most."""
    keys = ", ".join(f"`{p.key}` {p.distribution.describe()}" for p in study.uncertainty.parameters)
    signal, index = found.headline
    cars = len(found.cars) if found.independent is None else found.independent
    design_text = (f"{plural(cars, 'car')} sampled from the file's [uncertainty] ({keys}; scrambled Sobol' points, "
                   "seed 0)")
    if found.sensitivity:
        design_text = (f"the {plural(len(found.cars), 'car')} of Saltelli's design on the file's [uncertainty] "
                       f"({keys}; scrambled Sobol' points, seed 0; the statistics over its {cars} independent "
                       "cars, the Sobol indices of the headline figure over all: Saltelli et al. 2010)")
    blocks: list = [Heading(2, "Robustness"), Paragraph(
        f"Every causal design, designed on the nominal car, run on {design_text}, each car on the nominal road "
        f"of every scenario with the baseline on the same car; `{signal}` {index.replace('_', ' ')} to the "
        "baseline. `mrcontrol robust` gives every index, the percentiles and the Sobol indices "
        "(docs/robustness.md).")]
    columns: tuple[str, ...] = ("design", "nominal car", "mean", "95th percentile", "worst", "beats the baseline")
    if found.sensitivity:
        columns += ("most influential (total Sobol index)",)
    for scenario, designs in found.nominal.items():
        rows = []
        for design, nominal in designs.items():
            values = np.asarray(found.values(scenario, design), float)
            row: tuple = (design, number(nominal), number(float(values.mean())),
                          number(float(np.percentile(values, 95))), number(float(values.max())),
                          f"{100 * float(np.mean(values < 1.0)):.0f} %")
            if found.sensitivity:
                key = found.most_influential(scenario, design)
                total = found.sensitivity[scenario][design][key]["total"] if key else None
                row += (f"`{key}` ({number(total)})" if key else "none moves it",)
            rows.append(row)
        blocks += [Heading(3, f"Scenario {scenario}"), Table(columns, tuple(rows)),
                   Image(ROBUSTNESS_FIGURE.format(scenario=scenario), f"{signal} {index} across the cars")]
    return blocks


def export_blocks(exports: dict[str, dict]) -> list:
    """With ``--export`` or ``[report] export``: each exported design's step time, code sizes and its C in the
    loop against its CasADi law (design -> :func:`mrcontrol.export.export_figures`' figures)."""
    if not exports:
        return []
    blocks: list = [Heading(2, "Exported designs"), Paragraph(
        "Each design's law exported as C99 by `mrcontrol export --check` (docs/export.md) and measured on the "
        "machine that made this report: the time per step of the compiled law (its test replaying the "
        "vectors, -O2), the code size of its object on this host and, where arm-none-eabi-gcc is found, for a "
        "Cortex-M4F (the single-precision law, text / data / bss bytes). Then the exported C runs in the "
        "loop in place of the CasADi law (software in the loop) on every scenario of this report, nominal "
        "road: the largest relative move of any index (rms, max and d_rms of each scored signal, the comfort "
        "figures) from the CasADi law's, in double precision (within 1e-9 or it fails) and in single.")]
    rows = []
    skipped = []
    for design, found in exports.items():
        if "skipped" in found:
            skipped.append(f"{design}: {found['skipped']}")
            continue
        host, cortex = found.get("host_size") or {}, found.get("cortex_m4f") or {}
        sil = found.get("sil") or {}
        rows.append((design, f"{found['inputs']} / {found['outputs']} / {found['state_size']}",
                     number(found["sample_time"] * 1e3), number((found.get("check") or {}).get("max_relative")),
                     number(found.get("ns_per_step")), str(host["text"]) if "text" in host else "-",
                     f"{cortex['text']} / {cortex['data']} / {cortex['bss']}" if "text" in cortex else "-",
                     _in_the_loop(sil.get("double") or {}), _in_the_loop(sil.get("single") or {})))
    if rows:
        blocks.append(Table(("design", "in / out / states", "sample time (ms)", "C against its vectors (rel.)",
                             "host ns per step", "host text (B)", "Cortex-M4F text / data / bss (B)",
                             "in the loop, double: largest move (rel.)",
                             "in the loop, single: largest move (rel.)"), tuple(rows)))
    notes = [f"{design}: Cortex-M4F not built ({found['cortex_m4f']['skipped']})"
             for design, found in exports.items() if "skipped" in (found.get("cortex_m4f") or {})]
    notes += [f"{design}, in the loop ({precision}): {moves['skipped']}" for design, found in exports.items()
              for precision, moves in (found.get("sil") or {}).items() if "skipped" in moves]
    if skipped or notes:
        blocks.append(Items(tuple(skipped + notes)))
    return blocks


def _in_the_loop(moves: dict) -> str:
    """A design's largest index move in the loop, with its verdict in double precision."""
    if "largest_relative" not in moves:
        return "-"
    text = number(moves["largest_relative"])
    if "agrees" in moves:
        text += " ✓" if moves["agrees"] else " ✗ beyond 1e-9"
    return text
