"""The report's figures: time histories, PSDs and the published-against-reproduced chart.

Every figure is drawn with matplotlib's object interface (no global state, Agg) into one
PNG. Time histories and PSDs draw one axis per signal with every design overlaid (more
than 10 designs do not repeat a colour, :func:`mrcontrol.plotting.line_styles`); a PSD is
Welch's estimate (:func:`mrcontrol.indices.welch_psd`, segments of :data:`PSD_SEGMENT` s)
drawn over the ``[report] psd_band`` (0.5-80 Hz unless the file asks otherwise).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, BinaryIO

import numpy as np

from ..indices import welch_psd
from ..plotting import line_styles
from ..study.published import PSD_BAND, FigureRequest

if TYPE_CHECKING:  # pragma: no cover
    from .compare import Comparison
    from .runs import Trace

__all__ = ["PSD_SEGMENT", "SLUG_LENGTH", "FigurePlan", "draw_comparison", "draw_figure", "draw_robustness",
           "figure_png", "psd", "slug"]

#: length of a Welch segment, s (0.25 Hz resolution)
PSD_SEGMENT = 4.0
#: a file name's part taken from a title: at most this many characters, cut between words
SLUG_LENGTH = 40


@dataclass(frozen=True)
class FigurePlan(FigureRequest):
    """A figure to draw from the traces of one scenario: what is drawn, and its file."""

    filename: str = ""
    #: the band a PSD draws, Hz
    band: tuple[float, float] = PSD_BAND


def slug(text: str, limit: int = SLUG_LENGTH) -> str:
    """``text`` as a file name's part: letters, digits, ``.``, ``-``, words joined by ``_``,
    at most ``limit`` characters and never cut inside a word.

    >>> slug("Acceleration of point B, rigid body, impact bump (Fig. 10)")
    'Acceleration_of_point_B_rigid_body'
    """
    kept = "".join(char if char.isascii() and (char.isalnum() or char in ".-") else " " for char in text)
    words = kept.split()
    chosen: list[str] = []
    for word in words:
        if chosen and len("_".join(chosen + [word])) > limit:
            break
        chosen.append(word[:limit] if not chosen else word)
    return "_".join(chosen) or "figure"


def psd(values: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """One-sided PSD by Welch's method (:func:`mrcontrol.indices.welch_psd`, segments of
    :data:`PSD_SEGMENT` s at most).

    Examples
    --------
    >>> t = np.arange(0.0, 8.0, 1e-3)
    >>> frequency, density = psd(np.sin(2 * np.pi * 5.0 * t), 1e-3)
    >>> float(frequency[density.argmax()])
    5.0
    """
    return welch_psd(values, dt, PSD_SEGMENT)


def draw_figure(plan: FigurePlan, traces: dict[str, Trace], path: Path | BinaryIO) -> None:
    """Draw ``plan`` (one axis per signal, every design overlaid) into the PNG ``path`` (or a binary file)."""
    from matplotlib.figure import Figure

    figure = Figure(figsize=(8.0, 0.8 + 2.0 * len(plan.signals)), layout="constrained")
    axes = figure.subplots(len(plan.signals), 1, sharex=True, squeeze=False)[:, 0]
    styles = line_styles(len(plan.designs))
    low, high = plan.band
    for axis, signal in zip(axes, plan.signals):
        unit = next((traces[d].units.get(signal, "") for d in plan.designs if traces[d].units), "")
        for design, style in zip(plan.designs, styles):
            time, values = traces[design].window(signal, plan.start, plan.stop)
            if plan.kind == "time":
                axis.plot(time, values, label=design, linewidth=0.8, **style)
            elif values.size >= 8:
                frequency, density = psd(values, float(time[1] - time[0]))
                inside = (frequency >= low) & (frequency <= high)
                axis.loglog(frequency[inside], density[inside], label=design, linewidth=0.8, **style)
            else:
                axis.text(0.5, 0.5, "too few samples for a PSD", transform=axis.transAxes, ha="center")
        if plan.kind == "time":
            axis.set_ylabel(f"{signal}\n({unit})" if unit else signal, fontsize=8)
        else:
            axis.set_ylabel(f"{signal}\n(({unit})²/Hz)" if unit else f"{signal}\n(1/Hz)", fontsize=8)
            axis.set_xlim(low, high)
        axis.grid(True, which="both", linewidth=0.3)
    axes[0].legend(fontsize=8, loc="upper right", ncols=2 if len(plan.designs) > 6 else 1)
    axes[-1].set_xlabel("time (s)" if plan.kind == "time" else "frequency (Hz)")
    figure.suptitle(plan.title, fontsize=10)
    figure.savefig(path, dpi=100, format="png")


def figure_png(plan: FigurePlan, traces: dict[str, Trace]) -> bytes:
    """:func:`draw_figure`'s PNG as bytes: a task a worker runs (the report's folder is written by the
    process that holds it, so the figures reach it from any executor, a remote Dask worker too)."""
    import io

    buffer = io.BytesIO()
    draw_figure(plan, traces, buffer)
    return buffer.getvalue()


def draw_comparison(comparisons: list[Comparison], tolerance: float, path: Path,
                    labelled: dict[int, str] | None = None) -> None:
    """Published (x) against reproduced (y), one marker per figure, into the PNG ``path``.

    The line y = x and the band ``|y - x| <= tolerance`` (the absolute tolerance of the ratios
    to the baseline) are drawn, and the lines x = 1 and y = 1 (a marker in the upper-left or
    lower-right quarter lies on the other side of 1). Filled markers agree, crosses do not;
    ``labelled`` (index into ``comparisons`` -> text) names the worst ones.
    """
    from matplotlib.figure import Figure

    figure = Figure(figsize=(6.4, 6.0), layout="constrained")
    axis = figure.subplots()
    x = np.array([c.figure.value for c in comparisons], dtype=float)
    y = np.array([c.reproduced for c in comparisons], dtype=float)
    top = float(max(np.max(x), np.max(y))) * 1.05 if comparisons else 2.0
    bottom = min(0.0, float(min(np.min(x), np.min(y)))) if comparisons else 0.0
    line = np.array([bottom, top])
    axis.fill_between(line, line - tolerance, line + tolerance, color="0.88", label=f"±{tolerance:g} (tolerance)")
    axis.plot(line, line, color="0.4", linewidth=0.8, label="reproduced = published")
    axis.axhline(1.0, color="0.6", linewidth=0.6, linestyle=":")
    axis.axvline(1.0, color="0.6", linewidth=0.6, linestyle=":")
    agrees = np.array([c.agrees for c in comparisons], dtype=bool)
    if agrees.any():
        axis.scatter(x[agrees], y[agrees], s=14, color="tab:blue", label=f"agrees ({int(agrees.sum())})")
    if (~agrees).any():
        axis.scatter(x[~agrees], y[~agrees], s=22, marker="x", color="tab:red",
                     label=f"does not agree ({int((~agrees).sum())})")
    for index, text in (labelled or {}).items():
        axis.annotate(text, (x[index], y[index]), xytext=(4, 4), textcoords="offset points", fontsize=7)
    axis.set_xlim(bottom, top)
    axis.set_ylim(bottom, top)
    axis.set_aspect("equal")
    axis.set_xlabel("published")
    axis.set_ylabel("reproduced (nominal road)")
    axis.grid(True, linewidth=0.3)
    axis.legend(fontsize=8, loc="upper left")
    figure.suptitle("Published against reproduced", fontsize=10)
    figure.savefig(path, dpi=100)


def draw_robustness(values: dict[str, list[float]], nominal: dict[str, float], label: str, title: str,
                    path: Path) -> None:
    """Box plots of each design's ``values`` across the sampled cars (whiskers 5th-95th percentile, the
    cars beyond as points), its nominal car's value as a cross, the baseline's 1 as a line."""
    from matplotlib.figure import Figure

    names = list(values)
    figure = Figure(figsize=(max(5.0, 0.9 * len(names) + 2), 3.6), layout="constrained")
    axis = figure.subplots()
    axis.boxplot([values[name] for name in names], whis=(5, 95), showmeans=True)
    axis.set_xticks(range(1, len(names) + 1), names, rotation=30, ha="right", fontsize=8)
    axis.plot(range(1, len(names) + 1), [nominal[name] for name in names], "x", color="black", label="nominal car")
    axis.axhline(1.0, color="grey", linewidth=0.8, linestyle="--")
    axis.set_ylabel(label, fontsize=8)
    axis.set_title(title, fontsize=9)
    axis.legend(fontsize=7)
    axis.grid(True, axis="y", alpha=0.3)
    with open(path, "wb") as stream:
        figure.savefig(stream, format="png", dpi=120)
