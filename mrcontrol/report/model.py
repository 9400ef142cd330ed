"""The report's content (:class:`Report`) and its sections as blocks, read top-down.

:meth:`Report.blocks` gives, in order: the title and how the report was produced; the
**summary** (one table of every scenario and design against the baseline on the headline
indices, how many published figures agree and the worst disagreements with links to their
rows, then the chart of published against reproduced); the scores of each scenario (with
``d_rms`` defined and in its own unit); the published figures beside the reproduced ones;
the spread over road realisations; the natural frequencies (with the published ones where
``[published.frequencies]`` gives them); the figures; the sources and notes of every file.
:meth:`Report.to_json` is ``results.json``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from .. import params
from ..results import Evaluation
from ..study import Study
from ..study.published import SIGNAL_INDICES, Published, PublishedFigure, PublishedFrequencies
from ..study.scoring import fraction_zero
from ..vehicles import Mode
from .compare import COMFORT_RATIOS, Comparison, Spread
from .document import Heading, Image, Items, Paragraph, Table
from .figures import FigurePlan
from .runs import Trace
from .sections import Robustness, export_blocks, robustness_blocks
from .text import describe_road, number, percent, plural, sentence, shown

__all__ = ["COMPARISON_FIGURE", "HEADLINE_INDEX", "WORST_SHOWN", "ModelModes", "Report", "SourceFile", "anchor",
           "derivative_unit"]

#: the file of the chart of published against reproduced figures
COMPARISON_FIGURE = "published_against_reproduced.png"
#: how many of the worst disagreements the summary names
WORST_SHOWN = 5
#: the index of each scored signal the summary shows (the comfort signals: a_w)
HEADLINE_INDEX = "rms"


def derivative_unit(unit: str) -> str:
    """The unit of the time derivative of a signal in ``unit`` (the unit of its ``d_rms``).

    >>> derivative_unit("m"), derivative_unit("m/s"), derivative_unit("m/s²"), derivative_unit("")
    ('m/s', 'm/s²', 'm/s³', '1/s')
    """
    if not unit:
        return "1/s"
    for power, following in (("/s³", "/s⁴"), ("/s²", "/s³"), ("/s", "/s²")):
        if unit.endswith(power):
            return unit[: -len(power)] + following
    return f"{unit}/s"


@dataclass(frozen=True)
class SourceFile:
    """A model or damper file the study reads, with its ``[meta]``."""

    path: str
    role: str
    meta: params.Meta


@dataclass(frozen=True)
class ModelModes:
    """The natural frequencies of one vehicle file (passive vehicle), and the published ones."""

    path: str
    name: str
    modes: tuple[Mode, ...]
    published: PublishedFrequencies | None = None


def anchor(number: int) -> str:
    """The anchor of row ``number`` (1-based) of the published table."""
    return f"published-{number}"




@dataclass(frozen=True)
class Report:
    """Everything a design report shows (see :func:`mrcontrol.report.build_report`)."""

    study: Study
    command: str
    date: str
    realisations: int
    seeds: dict[str, tuple[int, ...]]
    files: tuple[SourceFile, ...]
    models: tuple[ModelModes, ...]
    evaluation: Evaluation
    published: Published
    comparisons: tuple[Comparison, ...]
    not_compared: tuple[tuple[PublishedFigure, str], ...]
    spread: tuple[Spread, ...]
    figures: tuple[FigurePlan, ...]
    not_drawn: tuple[tuple[str, str], ...] = ()
    traces: dict[str, dict[str, Trace]] = field(default_factory=dict, repr=False)
    #: scenario -> signal -> SI unit (from the scenario's vehicle)
    units: dict[str, dict[str, str]] = field(default_factory=dict, repr=False)
    #: with ``[uncertainty]``: the sampled cars and each one's figures (:func:`mrcontrol.study.robustness.run_cars`)
    robustness: Robustness | None = None
    #: with ``--export`` or ``[report] export``: design -> what its export measured and how its C ran in the loop
    #: (:func:`mrcontrol.export.export_figures`)
    exports: dict[str, dict] = field(default_factory=dict)

    @property
    def title(self) -> str:
        return f"Design report: {self.study.meta.name or Path(self.study.file).stem}"

    def summary(self) -> dict:
        """How many published figures agree, are within tolerance, lie on the wrong side of 1."""
        return {"compared": len(self.comparisons),
                "within_tolerance": sum(c.within_tolerance for c in self.comparisons),
                "wrong_side_of_1": sum(c.wrong_side for c in self.comparisons),
                "agree": sum(c.agrees for c in self.comparisons),
                "not_compared": len(self.not_compared)}

    def to_json(self) -> dict:
        """The machine-readable content of the report (``results.json``)."""
        study = self.study
        return {
            "study": {
                "file": str(study.file), "name": study.meta.name, "source": study.meta.source,
                "notes": list(study.meta.notes), "baseline": study.baseline, "signals": list(study.signals),
                "comfort": list(study.comfort), "weighting": study.weighting,
                "designs": {name: {"controller": design.controller.name, "actuation": design.actuation,
                                   "force_map": design.force_map, "sample_time": design.sample_time}
                            for name, design in study.designs.items()},
                "scenarios": {name: {"model": shown(study.scenarios[name].model),
                                     "speed": study.scenarios[name].speed,
                                     "duration": study.scenarios[name].duration,
                                     "seeds": list(seeds)} for name, seeds in self.seeds.items()},
            },
            "command": self.command,
            "date": self.date,
            "realisations": self.realisations,
            "files": [{"path": f.path, "role": f.role, "name": f.meta.name, "source": f.meta.source,
                       "notes": list(f.meta.notes)} for f in self.files],
            "models": [{"file": m.path, "name": m.name,
                        "modes": [{"frequency_hz": mode.frequency_hz, "damped_frequency_hz": mode.damped_frequency_hz,
                                   "damping_ratio": mode.damping_ratio, "dominant": mode.dominant,
                                   "energy_share": mode.energy_share} for mode in m.modes]}
                       for m in self.models],
            "scenarios": self.evaluation.to_json(),
            "published": [c.to_json() for c in self.comparisons],
            "published_source": self.published.source,
            "published_summary": self.summary(),
            "published_not_compared": [{"label": figure.label, "reason": reason}
                                       for figure, reason in self.not_compared],
            "spread": [s.to_json() for s in self.spread],
            "figures": [{"file": f.filename, "title": f.title, "scenario": f.scenario, "kind": f.kind,
                         "signals": list(f.signals), "designs": list(f.designs)} for f in self.figures],
            **({"robustness": self.robustness.to_json()} if self.robustness is not None else {}),
            **({"exports": self.exports} if self.exports else {}),
        }

    def worst(self, count: int = WORST_SHOWN) -> list[int]:
        """The numbers (1-based, as the published table's rows) of the ``count`` worst disagreements."""
        found = sorted((c for c in enumerate(self.comparisons, 1) if not c[1].agrees),
                       key=lambda item: -item[1].severity)
        return [number for number, _ in found[:count]]

    def blocks(self) -> list:
        """The report as blocks (:class:`Heading`, :class:`Paragraph`, :class:`Table`, ...), in order."""
        return (self._head_blocks() + self._summary_blocks() + self._warning_blocks() + self._score_blocks()
                + self._published_blocks()
                + self._spread_blocks() + self._robustness_blocks() + self._export_blocks() + self._mode_blocks()
                + self._figure_blocks() + self._source_blocks())

    def _unit(self, scenario: str, signal: str) -> str:
        return self.units.get(scenario, {}).get(signal, "")

    # -- sections ------------------------------------------------------------------------------------
    def _head_blocks(self) -> list:
        study = self.study
        designs = ", ".join(name for name in study.designs if name != study.baseline)
        return [Heading(1, self.title), Paragraph(
            f"Design file `{shown(study.file)}`: {designs} against the baseline {study.baseline} on "
            f"{plural(len(self.seeds), 'scenario')}. Produced by `{self.command}` on {self.date}, with "
            f"{plural(self.realisations, 'road realisation')} per scenario (one for a scenario the seed does not "
            "change: a bump or a deterministic road without noise). Sources and notes of every file are at the "
            "end.")]

    def _summary_blocks(self) -> list:
        study = self.study
        blocks: list = [Heading(2, "Summary")]
        counted: dict[tuple[str, str], tuple[int, int]] = {}
        for c in self.comparisons:
            key = (c.figure.scenario, c.figure.design)
            agree, total = counted.get(key, (0, 0))
            counted[key] = (agree + c.agrees, total + 1)
        header = ["scenario", "design"] + [f"`{s}` {HEADLINE_INDEX} ratio" for s in study.signals]
        header += [f"`{s}` a_w ratio" for s in study.comfort]
        if self.comparisons:
            header.append("published figures agreeing")
        rows: list[tuple[str, ...]] = []
        for entry in self.evaluation.scenarios:
            baseline = entry.design(study.baseline)
            for scored in entry.designs:
                if scored.name == study.baseline:
                    continue
                row = [entry.name, scored.name]
                row += [number(getattr(scored.signals[s].ratios, HEADLINE_INDEX)) for s in study.signals]
                row += [number(scored.comfort[s].a_w / baseline.comfort[s].a_w) for s in study.comfort]
                if self.comparisons:
                    agree, total = counted.get((entry.name, scored.name), (0, 0))
                    row.append(f"{agree} of {total}" if total else "-")
                rows.append(tuple(row))
        blocks.append(Paragraph(f"Each design against {study.baseline} on the same road (nominal seed): the "
                                f"{HEADLINE_INDEX} of each scored signal over the baseline's"
                                + (", and the ISO 2631-1 a_w of each comfort signal" if study.comfort else "")
                                + "; below 1 is better than the baseline."))
        blocks.append(Table(tuple(header), tuple(rows)))
        if not self.comparisons:
            return blocks + [Paragraph("No published figures to compare (the design file has no [published] "
                                       "table, or none of its scenarios ran).")]
        counts = self.summary()
        text = (f"**{counts['agree']} of {counts['compared']} published figures agree** with their reproduction "
                f"(within tolerance and on the published side of 1): {counts['within_tolerance']} within tolerance, "
                f"{counts['wrong_side_of_1']} on the other side of 1.")
        if self.published.source:
            text += f" Published: {sentence(self.published.source)}"
        blocks.append(Paragraph(text))
        worst = self.worst()
        if worst:
            blocks.append(Paragraph("The worst disagreements (|difference| over the tolerance):"))
            items = []
            for place in worst:
                c = self.comparisons[place - 1]
                items.append(f"[#{place} {c.figure.label}](#{anchor(place)}): published {number(c.figure.value)}, "
                             f"reproduced {number(c.reproduced)} ({c.flag}"
                             + ("; the row gives a note)" if c.figure.note else ")"))
            blocks.append(Items(tuple(items)))
        blocks.append(Image(COMPARISON_FIGURE, "Published against reproduced: one marker per figure; the grey band "
                                               f"is the tolerance ±{self.published.tolerance:g} of the ratios, the "
                                               "dotted lines mark 1 (a marker upper left or lower right lies on the "
                                               "other side of 1); crosses do not agree, labels are the rows below"))
        return blocks

    def _warning_blocks(self) -> list:
        """What the runs said out loud (a flat road, a controller sampled too slowly, a finer
        sub-step...), as on standard error: right after the summary, which they may qualify."""
        said = [warning for entry in self.evaluation.scenarios for warning in entry.warnings]
        if not said:
            return []
        return [Heading(2, "Warnings"),
                Paragraph("What the runs of the nominal seed said (also in `results.json`, key `warnings` of each "
                          "scenario); the figures above and below are computed all the same:"),
                Items(tuple(dict.fromkeys(said)))]

    def _score_blocks(self) -> list:
        study = self.study
        blocks: list = [Heading(2, "Scores"), Paragraph(
            "Per design: the rms, the largest absolute value (max) and **d_rms**, the rms of the signal's time "
            "derivative (the model's own derivative output where it has one, else second-order central "
            "differences; mrcontrol.indices.d_rms), in the unit of that derivative; then each over the same index "
            f"of {study.baseline} on the same road.")]
        for entry in self.evaluation.scenarios:
            name = entry.name
            scenario = study.scenarios[name]
            blocks.append(Heading(3, f"Scenario {name}"))
            road = describe_road(scenario.road, scenario.speed)
            blocks.append(Paragraph(f"{road[:1].upper()}{road[1:]}, for {number(scenario.duration)} s, seed "
                                    f"{scenario.seed}, vehicle `{shown(scenario.model)}`."))
            for scored in entry.designs:
                blocks.append(Heading(4, scored.name))
                rows: list[tuple[str, ...]] = []
                for signal, result in scored.signals.items():
                    values, ratio = result.indices, result.ratios
                    unit = self._unit(name, signal)
                    rows.append((f"`{signal}`", unit or "-", number(values.rms), number(values.max),
                                 number(values.d_rms), derivative_unit(unit) if unit else "-",
                                 *(number(getattr(ratio, i)) for i in SIGNAL_INDICES)))
                blocks.append(Table(("signal", "unit", "rms", "max", "d_rms", "d_rms unit", "rms ratio", "max ratio",
                                     "d_rms ratio"), tuple(rows)))
            if study.comfort:
                blocks.append(Heading(4, f"ISO 2631-1 comfort ({study.weighting})"))
                baseline = entry.design(study.baseline)
                rows = []
                for scored in entry.designs:
                    for signal, found in scored.comfort.items():
                        rows.append((scored.name, f"`{signal}`", number(found.a_w), number(found.vdv),
                                     number(found.mtvv), number(found.crest_factor), found.band,
                                     number(found.a_w / baseline.comfort[signal].a_w)))
                blocks.append(Table(("design", "signal", "a_w (m/s²)", "VDV (m/s^1.75)", "MTVV (m/s²)",
                                     "crest factor", "band", "a_w ratio"), tuple(rows)))
            bounded = [scored for scored in entry.designs if scored.bound is not None]
            if bounded:
                blocks.append(Heading(4, "How far each design is from the clairvoyant bound"))
                bound_rows = tuple((scored.name, scored.bound.bound, number(scored.bound.objective),
                                    number(scored.bound.achieved_fraction)) for scored in bounded
                                   if scored.bound is not None)
                blocks.append(Table(("design", "bound", "objective J", "achieved fraction"), bound_rows))
                zeros = dict.fromkeys(fraction_zero(study, scored.bound.bound) for scored in bounded
                                      if scored.bound is not None)
                zero = next(iter(zeros))
                fraction = (f"(J_{zero} - J) / (J_{zero} - J_bound): 0 for {zero}" if len(zeros) == 1 else
                            f"(J_0 - J) / (J_0 - J_bound), J_0 that of each bound's zero ({', '.join(zeros)}): 0 "
                            f"for it")
                blocks.append(Paragraph(f"J is the bound's objective (weighted mean squares) on each design's run; "
                                        f"the achieved fraction is {fraction}, 1 for the bound."))
        return blocks

    def _published_blocks(self) -> list:
        blocks: list = [Heading(2, "Published against reproduced")]
        if not self.comparisons and not self.not_compared:
            return blocks + [Paragraph("The design file has no [published] table.")]
        blocks.append(Paragraph(
            f"Tolerance: ±{number(self.published.tolerance)} for ratios to the baseline, relative for other values; "
            "a ratio must also lie on the published side of 1. Reproduced on the nominal road"
            + (f"; min–max over the {self.realisations} realisations beside it." if self.realisations > 1 else ".")))
        header: tuple[str, ...] = ("#", "figure", "published", "reproduced", "difference", "tolerance", "flag",
                                   "source / note")
        if self.realisations > 1:
            header = header[:4] + ("realisations min–max",) + header[4:]
        rows = []
        for row_number, c in enumerate(self.comparisons, 1):
            figure = c.figure
            unit = f" {figure.unit}" if figure.unit else ""
            tolerance = (f"±{percent(figure.tolerance)[1:]}" if figure.relative_tolerance
                         else f"±{number(figure.tolerance)}")
            difference = number(c.difference) + (f" ({percent(c.relative_difference)})"
                                                  if figure.relative_tolerance and c.relative_difference is not None
                                                  else "")
            row = [str(row_number), figure.label, number(figure.value) + unit, number(c.reproduced) + unit]
            if self.realisations > 1:
                row.append(f"{number(min(c.realisations))}–{number(max(c.realisations))}")
            row += [difference, tolerance, "✗ " + c.flag if c.flag else "✓",
                    " — ".join(text for text in (figure.source, figure.note) if text)]
            rows.append(tuple(row))
        if rows:
            blocks.append(Table(header, tuple(rows), tuple(anchor(n) for n in range(1, len(rows) + 1))))
        if self.not_compared:
            blocks.append(Paragraph("Not compared:"))
            blocks.append(Items(tuple(f"{figure.label}: {reason}" for figure, reason in self.not_compared)))
        return blocks

    def _spread_blocks(self) -> list:
        blocks: list = [Heading(2, "Spread over road realisations")]
        if self.realisations == 1:
            return blocks + [Paragraph("One road realisation per scenario: run with `--realisations N` (or set "
                                       "[report] realisations) to see how much of each ratio is the road's "
                                       "randomness.")]
        blocks.append(Paragraph(f"Each scenario run with {self.realisations} road seeds (seed, seed + 1, ...); "
                                "each cell: mean ± sample std [min, max] of the ratio to the baseline. A "
                                "difference between designs smaller than this spread is the road's, not the "
                                "model's."
                                + (" A clairvoyant bound is solved on the nominal road only (each solve takes "
                                   "minutes): it has no spread." if self.study.bounds() else "")))
        for scenario, seeds in self.seeds.items():
            if len(seeds) == 1:  # the seed does not change this scenario: nothing spreads
                blocks.append(Paragraph(f"Scenario {scenario}: the same for every seed (no random road, no "
                                        "noise), run once."))
                continue
            blocks.append(Heading(3, f"Scenario {scenario} (seeds {seeds[0]}–{seeds[-1]})"))
            rows: dict[tuple[str, str], dict[str, str]] = {}
            for s in self.spread:
                if s.scenario == scenario:
                    rows.setdefault((s.design, s.signal), {})[s.index] = (
                        f"{number(s.mean)} ± {number(s.std)} [{number(s.min)}, {number(s.max)}]")
            signal_rows = [(d, f"`{sig}`", *(cells.get(i, "") for i in SIGNAL_INDICES))
                           for (d, sig), cells in rows.items() if sig in self.study.signals]
            blocks.append(Table(("design", "signal", "rms ratio", "max ratio", "d_rms ratio"), tuple(signal_rows)))
            comfort_rows = [(d, f"`{sig}`", *(cells.get(i, "") for i in COMFORT_RATIOS))
                            for (d, sig), cells in rows.items() if any(i in cells for i in COMFORT_RATIOS)]
            if comfort_rows:
                blocks.append(Table(("design", "comfort signal", "a_w ratio", "VDV ratio", "MTVV ratio"),
                                    tuple(comfort_rows)))
        return blocks

    def _robustness_blocks(self) -> list:
        """With ``[uncertainty]``: each design's headline ratio across the sampled cars."""
        return robustness_blocks(self.robustness, self.study) if self.robustness is not None else []

    def _export_blocks(self) -> list:
        """With ``--export`` or ``[report] export``: each exported design's figures."""
        return export_blocks(self.exports)

    def _mode_blocks(self) -> list:
        blocks: list = [Heading(2, "Natural frequencies"),
                  Paragraph("The passive vehicle of each file; the dominant degree of freedom holds the largest share "
                            "of the mode's kinetic energy. Where the design file's [published.frequencies] gives "
                            "the paper's undamped frequencies (lowest first), they stand beside the model's.")]
        for model in self.models:
            blocks.append(Heading(3, f"{model.name or model.path} (`{model.path}`)"))
            header = ["mode", "undamped (Hz)"]
            published = model.published
            if published is not None:
                header += ["published (Hz)", "difference", "flag"]
            header += ["damped (Hz)", "damping ratio", "dominant DOF"]
            rows = []
            for n, m in enumerate(model.modes, 1):
                row = [str(n), number(m.frequency_hz)]
                if published is not None:
                    if n <= len(published.values):
                        value = published.values[n - 1]
                        relative = (m.frequency_hz - value) / value
                        row += [number(value), percent(relative),
                                "✓" if abs(relative) <= published.tolerance else "✗ beyond tolerance"]
                    else:
                        row += ["-", "-", ""]
                row += [number(m.damped_frequency_hz), number(m.damping_ratio),
                        f"{m.dominant} ({number(100 * m.energy_share)} %)"]
                rows.append(tuple(row))
            blocks.append(Table(tuple(header), tuple(rows)))
            if published is not None:
                note = " — ".join(text for text in (published.source, published.note) if text)
                blocks.append(Paragraph(f"Published{f' ({note})' if note else ''}; tolerance "
                                        f"±{percent(published.tolerance)[1:]}."))
        return blocks

    def _figure_blocks(self) -> list:
        blocks: list = [Heading(2, "Figures"), Paragraph(
            "Every design overlaid. A bump's own time histories show the event: from "
            "0.1 s before the front wheel reaches it to 0.25 s after the last signal settled within 2 % of its "
            "peak. PSDs: Welch's method (Hann window, 4 s segments, 0.25 Hz resolution, half overlap), drawn "
            f"over {number(self.study.report.psd_band[0])}-{number(self.study.report.psd_band[1])} Hz "
            "([report] psd_band).")]
        for plan in self.figures:
            blocks += [Heading(3, plan.title), Image(plan.filename, plan.title)]
        if self.not_drawn:
            blocks.append(Paragraph("Not drawn:"))
            blocks.append(Items(tuple(f"{title}: {reason}" for title, reason in self.not_drawn)))
        return blocks

    def _source_blocks(self) -> list:
        study, meta = self.study, self.study.meta
        blocks: list = [Heading(2, "Sources and notes"), Heading(3, "Design file")]
        if meta.source:
            blocks.append(Paragraph(f"Source: {sentence(meta.source)}"))
        designs = "; ".join(f"{name}: {d.controller.name}, {d.actuation}, {number(1 / d.sample_time)} Hz"
                            for name, d in study.designs.items())
        blocks.append(Paragraph(f"Designs: {designs}. Baseline: {study.baseline}. Scored signals: "
                                f"{', '.join(study.signals)}."
                                + (f" ISO 2631-1 comfort ({study.weighting}) of {', '.join(study.comfort)}."
                                   if study.comfort else "")))
        if meta.notes:
            blocks.append(Items(tuple(meta.notes)))
        blocks.append(Heading(3, "Model and damper files"))
        blocks.append(Items(tuple(((f"`{f.path}` ({f.role}): {sentence(f.meta.name or 'no name')} "
                                    f"Source: {sentence(f.meta.source or 'not given')}"), f.meta.notes)
                                  for f in self.files)))
        return blocks
