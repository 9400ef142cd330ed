"""The design report of a study: ``mrcontrol report DESIGN.toml --out DIR`` (see docs/report.md).

:func:`build_report` runs a study over its scenarios and road realisations and gathers
everything the report shows in a :class:`Report`; :func:`write_report` writes it into a
folder, whole or not at all: ``report.md``, ``report.html`` (the same blocks), ``results.json``
and the PNG figures. The package, one job per module:

- :mod:`~mrcontrol.report.build`: the orchestration (:func:`build_report`) and the writing
  (:func:`write_report`);
- :mod:`~mrcontrol.report.runs`: the task of each worker (:func:`run_realisation`) and its loop cache;
- :mod:`~mrcontrol.report.compare`: published against reproduced (:class:`Comparison`) and the
  spread over realisations (:class:`Spread`);
- :mod:`~mrcontrol.report.model`: the :class:`Report` and its sections as blocks;
- :mod:`~mrcontrol.report.sections`: the robustness section (with each design's Sobol indices) and the
  exported designs;
- :mod:`~mrcontrol.report.figures`: the figures, PSDs and the comparison chart;
- :mod:`~mrcontrol.report.document`: the blocks and their Markdown and HTML;
- :mod:`~mrcontrol.report.text`: numbers, roads and paths in prose.

The ``[published]`` and ``[report]`` tables are read when the study loads
(:mod:`mrcontrol.study.published`); their types are re-exported here.

Examples
--------
>>> figure = PublishedFigure(label="q_C rms, LQG", value=0.95, scenario="paved", design="LQG",
...                          signal="q_C", index="rms", tolerance=0.10, reference=("paved", "passive"))
>>> Comparison(figure, reproduced=1.03, realisations=(1.03,)).flag
'other side of 1'
>>> print(to_markdown([Heading(2, "Scores"), Paragraph("**2 of 3** agree")]))
## Scores
<BLANKLINE>
**2 of 3** agree
<BLANKLINE>
"""

from ..execution import SerialExecutor, local_executor, loop_cache, run_tasks
from ..study.published import (
    COMFORT_INDICES,
    FIGURE_KINDS,
    PSD_BAND,
    RATIO_TOLERANCE,
    SIGNAL_INDICES,
    VALUE_TOLERANCE,
    FigureRequest,
    Published,
    PublishedFigure,
    PublishedFrequencies,
    ReportOptions,
    read_published,
    read_report_options,
)
from .build import build_report, bump_window, check_report_folder, write_report
from .compare import COMFORT_RATIOS, Comparison, Spread, compare, index_value, reproduce, spread_of
from .document import Heading, Image, Items, Paragraph, Table, heading_jumps, to_html, to_markdown
from .figures import PSD_SEGMENT, FigurePlan, draw_comparison, draw_figure, psd, slug
from .model import COMPARISON_FIGURE, ModelModes, Report, SourceFile, derivative_unit
from .runs import Trace, run_realisation, signal_units

__all__ = [
    "COMFORT_INDICES", "COMFORT_RATIOS", "COMPARISON_FIGURE", "FIGURE_KINDS", "PSD_BAND", "PSD_SEGMENT",
    "RATIO_TOLERANCE", "SIGNAL_INDICES", "VALUE_TOLERANCE", "Comparison", "FigurePlan", "FigureRequest", "Heading",
    "Image", "Items", "ModelModes", "Paragraph", "Published", "PublishedFigure", "PublishedFrequencies", "Report",
    "ReportOptions", "SerialExecutor", "SourceFile", "Spread", "Table", "Trace", "build_report", "bump_window",
    "check_report_folder", "compare", "derivative_unit", "draw_comparison", "draw_figure", "heading_jumps",
    "index_value", "local_executor", "loop_cache", "psd", "read_published", "read_report_options",
    "reproduce", "run_realisation", "run_tasks", "signal_units", "slug", "spread_of", "to_html",
    "to_markdown", "write_report",
]
