"""What an identification writes: the force-velocity loops figure and the damper file."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..dampers import Damper
from ..fileio import atomic_write, figure_format
from .fit import Identification
from .model import PREYIELD_VELOCITY, FitEvaluation, holdout_start, parameter_unit, parameter_values
from .residual import ResidualFit
from .validate import Score

__all__ = ["GreyBox", "command_levels", "damper_file_text", "draw_loops", "held_out_text", "write_damper_file"]


# -- the figure ---------------------------------------------------------------------------
def command_levels(command: np.ndarray, spacing: float) -> np.ndarray:
    """Each command rounded to the nearest multiple of ``spacing``: the levels the loops are coloured by.

    >>> command_levels(np.array([0.01, 2.24, 2.27, -0.3]), 0.5)
    array([ 0. ,  2. ,  2.5, -0.5])
    """
    return np.round(command / spacing) * spacing


def draw_loops(path, records, predictions: dict, damper: Damper, holdout: float, title: str = "",
               seconds: float = 2.0, scored: Sequence[np.ndarray] | None = None,
               validation: Sequence[Score] = ()) -> None:
    """Measured and modelled force against displacement and velocity, one colour per command level.

    The first ``seconds`` of the held-out part of the first record (the whole part if
    ``holdout`` is 0); one row for the measurement, one per entry of ``predictions``
    (label -> per-record force arrays). With ``scored`` (per record, the samples a split
    scored), the first ``seconds`` of the record, its scored samples only. Each
    ``validation`` record adds two rows, its first ``seconds`` measured and modelled.
    Written whole or not at all.
    """
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    record = records[0]
    begin = holdout_start(record, holdout) if holdout > 0 and scored is None else 0
    window = slice(begin, min(len(record), begin + max(2, int(round(seconds / record.sample_time)))))
    chosen = np.ones(len(record), dtype=bool) if scored is None else np.asarray(scored[0], dtype=bool)
    part = "held-out" if holdout > 0 else ("scored" if scored is not None else "recorded")
    blocks = [(record, window, chosen, [("measured", record.force)] + [(label, forces[0]) for label, forces in
                                                                       predictions.items()], part)]
    for item in validation:
        if item.record is None or item.predicted is None:
            continue
        stop = min(len(item.record), max(2, int(round(seconds / item.record.sample_time))))
        blocks.append((item.record, slice(0, stop), np.ones(len(item.record), dtype=bool),
                       [(f"measured\n{Path(item.file).name}", item.record.force),
                        (f"validation, not fitted\n(rmse {item.errors.rmse:.0f} N)", item.predicted)], "validation"))
    rows = sum(len(block[3]) for block in blocks)
    figure = Figure(figsize=(10, 3.0 * rows), layout="constrained")
    axes = figure.subplots(rows, 2, squeeze=False)
    row = 0
    for block_record, block_window, block_chosen, block_rows, name in blocks:
        axes[row][0].set_title(f"{name} samples {block_record.time[block_window][0]:.1f}-"
                               f"{block_record.time[block_window][-1]:.1f} s of {Path(block_record.file).name}",
                               loc="left", fontsize="medium")
        for label, force in block_rows:
            _loops(axes[row], block_record, block_window, block_chosen, force, damper, label, legend=row == 0)
            row += 1
    low = min(item.get_ylim()[0] for item in axes.ravel())
    high = max(item.get_ylim()[1] for item in axes.ravel())
    for item in axes.ravel():         # one force scale: the rows compare
        item.set_ylim(low, high)
    axes[-1][0].set(xlabel="displacement [mm]")
    axes[-1][1].set(xlabel="velocity [m/s]")
    figure.suptitle(title)
    with atomic_write(path, "wb") as stream:
        figure.savefig(stream, format=figure_format(path), dpi=110)


def _loops(row, record, window: slice, chosen: np.ndarray, force: np.ndarray, damper: Damper, label: str,
           legend: bool) -> None:
    """One row of :func:`draw_loops`: ``force`` against displacement and velocity over the samples of ``window``
    that ``chosen`` keeps, one colour per command level."""
    import matplotlib

    low, high = damper.command_range
    spacing = (high - low) / 4 if high > low else 1.0
    keep = chosen[window]
    levels = command_levels(np.clip(record.command[window][keep], low, high), spacing)
    colours = matplotlib.colormaps["viridis"]
    unique = np.unique(levels)
    for index, level in enumerate(unique):
        at = levels == level
        colour = colours(index / max(1, len(unique) - 1) * 0.9)
        row[0].plot(record.displacement[window][keep][at] * 1e3, force[window][keep][at], ".", ms=1.5,
                    color=colour, label=f"{level:g} {damper.command_unit}")
        row[1].plot(record.velocity[window][keep][at], force[window][keep][at], ".", ms=1.5, color=colour)
    row[0].set(ylabel=f"{label}\nforce [N]")
    for item in row:
        item.grid(True, alpha=0.3)
    if legend:
        row[0].legend(title=damper.command_name, markerscale=6, fontsize="small")


# -- the file ---------------------------------------------------------------------------
def damper_file_text(result: Identification, source: str, command_line: str, date: str,
                     validation: Sequence[Score] = (), residual: GreyBox | None = None) -> str:
    """The damper parameter file of a fit, in the format :func:`mrcontrol.dampers.load_damper` reads.

    Every parameter in SI with its unit; a fitted one with its bounds and standard error
    (in a comment on its line and in ``[meta].notes``), a held one marked so. With a block
    bootstrap, each ``FIT:`` line ends with the bootstrap's interval and standard error (the one
    :func:`mrcontrol.study.uncertainty.standard_errors` reads: the last on the line). The errors of
    each ``validation`` record (:mod:`~.validate`) follow, one ``VALIDATION:`` note each. With a
    ``residual`` (:class:`GreyBox`) the file is the grey box: ``model = "grey_box"``, the physical
    model's keys as its ``[physical]`` table, the network's as ``[network]``, and the grey box's errors.
    """
    damper = result.damper
    values = parameter_values(damper)
    low, high = damper.command_range
    def line(key, value, comment):
        return f"{f'{key} = {value!r}':<40} # {comment}"

    lines = [f"# {result.model} damper identified by mrcontrol identify from measured records; SI units.",
             f"# Command line: {command_line}",
             f'model = "{result.model}"', "",
             line("command_min", low, f"{damper.command_unit}, the records' lowest command (at least 0)"),
             line("command_max", high, f"{damper.command_unit}, 99.5th percentile of the records' command")]
    notes = []
    for name, value in values.items():
        unit = parameter_unit(damper, name)
        if name in result.fitted:
            low_bound, high_bound = result.bounds[name]
            error = result.standard_errors[name]
            at_bound = ""
            if abs(value - low_bound) <= 1e-6 * max(abs(high_bound), 1.0):
                at_bound = " (at its lower bound)"
            elif abs(value - high_bound) <= 1e-6 * max(abs(high_bound), 1.0):
                at_bound = " (at its upper bound)"
            text = f"bounds [{low_bound:.6g}, {high_bound:.6g}]{at_bound}, standard error {error:.3g}"
            comment = f"{unit or '-'}, fitted: {text}"
            if result.bootstrap is not None:
                low_end, high_end = result.bootstrap.intervals[name]
                spread = result.bootstrap.standard_errors[name]
                text += (f" (J^T J); block bootstrap {result.bootstrap.level * 100:g} % interval [{low_end:.6g}, "
                         f"{high_end:.6g}], standard error {spread:.3g}")
                comment += f"; bootstrap standard error {spread:.3g}"
            notes.append(f"FIT: {name} = {value:.8g} {unit}, {text}")
        else:
            comment = f"{unit or '-'}, held at the start's value (not fitted)"
        lines.append(line(name, value, comment))
    evaluation = result.evaluation
    notes += [
        f"FIT: errors: fit rmse {evaluation.fit.rmse:.4g} N (nrmse {evaluation.fit.nrmse:.4g}), held-out rmse "
        f"{evaluation.holdout.rmse:.4g} N (nrmse {evaluation.holdout.nrmse:.4g}) {held_out_text(result)}, "
        f"pre-yield (|v| < {PREYIELD_VELOCITY} m/s, held out) rmse {evaluation.preyield.rmse:.4g} N.",
        f"FIT: output error (simulated force), CasADi + IPOPT with Gauss-Newton Hessian, {result.rate:.1f} Hz, "
        f"RK4 with {result.substeps} sub-steps per sample, {result.iterations} iterations, {result.starts} "
        f"start(s), {result.seconds:.1f} s.",
        "CHOICE: standard errors from sigma^2 (J^T J)^-1 with sigma^2 the residual variance; the residuals are "
        "correlated in time, so they understate the uncertainty.",
        "CHOICE: parameters marked 'held' are not identifiable apart from the fitted ones (mrcontrol.identify).",
    ]
    if result.bootstrap is not None:
        boot = result.bootstrap
        notes.append(f"CHOICE: block bootstrap (mrcontrol.identify.bootstrap): {boot.resamples} resamples of "
                     f"{boot.blocks} contiguous blocks per record ({boot.block_seconds:.3g} s of fitted samples "
                     f"each), refitted from the optimum; the standard error last on each FIT line is their "
                     f"standard deviation, the interval their {boot.level * 100:g} % percentiles"
                     + (f" ({boot.failed} refits failed and are left out)." if boot.failed else "."))
    notes += [score.note() for score in validation]
    name = result.model
    if residual is not None:
        lines = [f"# grey_box damper: a {result.model} model identified by mrcontrol identify from measured records, "
                 "plus a residual network fitted to its force error; SI units.", lines[1],
                 'model = "grey_box"', "", "[physical]", *lines[2:], "", "[network]",
                 *residual.lines()]
        notes += residual.notes()
        name = f"grey_box ({result.model} and a {residual.fit.hidden}-unit residual network)"
    lines += ["", "[meta]",
              f'name = "{name} identified from {", ".join(Path(r.file).name for r in result.records)}"',
              f"source = {_toml_string(source)}",
              "notes = ["]
    lines += [f"  {_toml_string(note)}," for note in notes]
    lines += ["]", f"# written {date}", ""]
    return "\n".join(lines)


@dataclass(frozen=True)
class GreyBox:
    """A fitted residual (:class:`~.residual.ResidualFit`) with the grey box's errors on the fit's samples and
    on each validation record: what a grey-box file writes beside its physical model's."""

    fit: ResidualFit
    evaluation: FitEvaluation
    validation: tuple[Score, ...] = ()

    def lines(self) -> list[str]:
        """The ``[network]`` table's keys."""
        network = self.fit.network

        def numbers(values) -> str:
            return "[" + ", ".join(repr(float(v)) for v in values) + "]"
        return ["inputs = [" + ", ".join(f'"{name}"' for name in network.inputs) + "]   "
                "# SI: m, m/s, the command's unit, the states' own",
                f"input_mean = {numbers(network.input_mean)}",
                f"input_scale = {numbers(network.input_scale)}",
                f"input_low = {numbers(network.input_low)}   # the range fitted: each input held within it",
                f"input_high = {numbers(network.input_high)}",
                f"hidden_weights = {numbers(network.hidden_weights)}   # {self.fit.hidden} rows of "
                f"{len(network.inputs)}",
                f"hidden_bias = {numbers(network.hidden_bias)}",
                f"output_weights = {numbers(network.output_weights)}",
                f"output_bias = {float(network.output_bias)!r}",
                f"output_scale = {float(network.output_scale)!r}   # N",
                ]

    def notes(self) -> list[str]:
        """The grey box's ``FIT:`` notes and its ``VALIDATION:`` ones."""
        fit, evaluation = self.fit, self.evaluation
        return [f"FIT: residual network (mrcontrol.identify.residual): {fit.hidden} tanh units of "
                f"{', '.join(fit.inputs)}, fitted on the physical model's {fit.samples} fitted samples "
                f"(rmse {fit.rmse_before:.4g} -> {fit.rmse_after:.4g} N), {fit.evaluations} evaluations, "
                f"{fit.seconds:.1f} s; it adds at most {fit.network.residual_bound():.4g} N to the physical force.",
                f"FIT: grey box errors: fit rmse {evaluation.fit.rmse:.4g} N (nrmse {evaluation.fit.nrmse:.4g}), "
                f"held-out rmse {evaluation.holdout.rmse:.4g} N (nrmse {evaluation.holdout.nrmse:.4g}), pre-yield "
                f"rmse {evaluation.preyield.rmse:.4g} N (the physical model's alone: the FIT lines above).",
                *(f"GREY BOX {score.note()}" for score in self.validation)]

    def to_json(self) -> dict:
        """The ``residual`` entry of ``mrcontrol identify --residual N --json``."""
        return {**self.fit.to_json(), "fit": self.evaluation.fit.to_json(),
                "holdout": self.evaluation.holdout.to_json(), "preyield": self.evaluation.preyield.to_json(),
                "validation": [score.to_json() for score in self.validation]}


def held_out_text(result: Identification) -> str:
    """Which samples were held out: ``on the last 0.3 of each record`` or the split's scored part."""
    split = result.split
    if split is None:
        return f"on the last {result.holdout:g} of each record"
    threshold = split["threshold"] * (1e3 if split["unit"] == "m" else 1.0)
    unit = "mm" if split["unit"] == "m" else split["unit"]
    return (f"on the half-cycles of the stroke at or above {threshold:.4g} {unit} ({split['quantity']}; "
            f"--split {split['kind']}, {split['scored_samples']} samples scored, {split['fitted_samples']} fitted)")


def _toml_string(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def write_damper_file(path: str | Path, result: Identification, source: str, command_line: str, date: str,
                      validation: Sequence[Score] = (), residual: GreyBox | None = None) -> None:
    """Write :func:`damper_file_text` whole or not at all."""
    with atomic_write(path) as stream:
        stream.write(damper_file_text(result, source, command_line, date, validation, residual))
