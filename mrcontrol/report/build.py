"""Running a study for its report (:func:`build_report`) and writing the report (:func:`write_report`).

:func:`build_report` plans the figures, hands one task per scenario and road realisation
to an executor (:func:`mrcontrol.report.runs.run_realisation`), compares the published
figures (:mod:`mrcontrol.report.compare`) and gathers everything in a
:class:`~mrcontrol.report.model.Report`; :func:`write_report` writes it into a folder,
whole or not at all.
"""

from __future__ import annotations

import concurrent.futures
import datetime
import json
import math
import os
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import numpy as np

from .. import params
from ..errors import UserError
from ..execution import run_tasks
from ..fileio import atomic_directory, check_replaceable_folder
from ..results import Evaluation, ScenarioResult
from ..roads import Bump
from ..study import RunOptions, Study, pick_scenarios
from ..study.published import FIGURE_KINDS
from ..study.robustness import headline, run_cars, sensitivity
from ..study.uncertainty import sobol_design
from ..vehicles import modes
from . import figures as drawing
from .compare import compare, spread_of
from .document import to_html, to_markdown
from .figures import FigurePlan, slug
from .model import COMPARISON_FIGURE, ModelModes, Report, SourceFile
from .runs import run_realisation, signal_units
from .sections import ROBUSTNESS_FIGURE, Robustness
from .text import shown

__all__ = ["BUMP_LEAD", "BUMP_TAIL", "Exporter", "build_report", "bump_window", "check_report_folder", "write_report"]

#: a bump's time history starts this long before the front wheel reaches the bump, s
BUMP_LEAD = 0.1
#: and ends this long after the last plotted signal settled (2 % of its peak), s
BUMP_TAIL = 0.25


def _files(study: Study) -> tuple[list[SourceFile], list[ModelModes]]:
    """The vehicle and damper files of the study, and the modes of each vehicle file."""
    roles: dict[str, list[str]] = {}
    original: dict[str, Path] = {}
    for path, role in ([(study.model, "study model")]
                       + [(s.model, f"scenario {s.name}") for s in study.scenarios.values()]
                       + [(d.design_model, f"design model of {d.name}") for d in study.designs.values()
                          if d.design_model is not None]):
        found = roles.setdefault(shown(path), [])
        original.setdefault(shown(path), Path(path))
        if role not in found and not (role.startswith("scenario") and "study model" in found):
            found.append(role)
    files, models = [], []
    for name, found in roles.items():
        vehicle = study.vehicle(original[name])
        meta = vehicle.parameters.meta
        files.append(SourceFile(name, "vehicle: " + ", ".join(found), meta))
        models.append(ModelModes(name, meta.name, tuple(modes(vehicle)),
                                 study.published.frequencies_of(original[name])))
    sites: dict[str, list[str]] = {}
    for site, damper_file in study.dampers.items():
        sites.setdefault(shown(damper_file), []).append(site)
    for name, where in sites.items():
        # load_study validated the file (with its overrides); only its [meta] is wanted here
        files.append(SourceFile(name, "damper at " + ", ".join(where), params.load(name).meta()))
    return files, models


def bump_window(study: Study, scenario: str, entry: ScenarioResult,
                signals: tuple[str, ...]) -> tuple[float, float | None]:
    """The part of a bump's run its time history shows: from :data:`BUMP_LEAD` before the front
    wheel reaches the bump to :data:`BUMP_TAIL` after the last of ``signals`` settled within 2 % of
    its peak (:func:`mrcontrol.indices.settling_time`, every design); the whole run for another road."""
    road = study.scenarios[scenario].road
    if not isinstance(road, Bump):
        return 0.0, None
    settled = [design.signals[s].settling_time for design in entry.designs for s in signals if s in design.signals]
    duration = study.scenarios[scenario].duration
    stop = min(duration, max(settled, default=duration) + BUMP_TAIL)
    start = max(0.0, road.start - BUMP_LEAD)
    return (start, stop) if stop > start else (0.0, None)


def _plans(study: Study, names: list[str]) -> tuple[list[FigurePlan], list[FigurePlan], list[tuple[str, str]]]:
    """The figures of ``names``: each scenario's own (time histories, PSDs), those of ``[[report.figures]]``,
    and the ones not drawn (their scenario not run) with why."""
    options = study.report
    own, plans, not_drawn = [], [], []
    for name in names:
        for kind in FIGURE_KINDS:
            own.append(FigurePlan(f"Scenario {name}: {'time histories' if kind == 'time' else 'PSDs (Welch)'}",
                                  name, study.signals, study.designs_on(name), kind,
                                  filename=f"{slug(name)}_{kind}.png", band=options.psd_band))
    for number, request in enumerate(options.figures, 1):
        if request.scenario not in names:
            not_drawn.append((request.title, f"scenario {request.scenario} not run"))
            continue
        designs = tuple(d for d in request.designs if d in study.designs)   # --design may leave some out
        if not designs:
            not_drawn.append((request.title, f"design {request.designs[0]} not run"))
            continue
        plans.append(FigurePlan(**{**vars(request), "designs": designs},
                                filename=f"figure_{number}_{slug(request.title)}.png", band=options.psd_band))
    return own, plans, not_drawn


def _realisations(study: Study, counts: dict[str, int], traced: dict, options: RunOptions):
    """Every scenario's realisations run on ``options``' executor (a task each): ``(scenario ->
    its results, seed by seed; scenario -> its nominal run's traces)``."""
    tasks = [(name, k) for name, count in counts.items() for k in range(count)]
    digest, worker = study.digest(), options.for_tasks()
    results = run_tasks(run_realisation, [(study, name, k, traced[name] if k == 0 else None, digest, worker)
                                          for name, k in tasks], options.executor, options.progress)
    runs: dict[str, list[ScenarioResult]] = {name: [] for name in counts}
    traces = {}
    for (name, k), (entry, trace) in zip(tasks, results):
        runs[name].append(entry)
        if k == 0:
            traces[name] = trace
    return runs, traces


#: ``exporter(study, designs, evaluation, options) -> design -> figures``: what :func:`build_report` asks of each
#: exported design (:func:`mrcontrol.export.export_figures`, handed in by the command line)
Exporter = Callable[[Study, tuple[str, ...], Evaluation, RunOptions], dict]


def build_report(study: Study, realisations: int | None = None, scenarios: list[str] | None = None,
                 command: str = "", options: RunOptions | None = None, exports: list[str] | None = None,
                 exporter: Exporter | None = None) -> Report:
    """Run ``study`` and gather its report.

    Parameters
    ----------
    study : Study
        As :func:`mrcontrol.study.load_study` gives it; its ``[published]`` and ``[report]`` tables
        were checked when it loaded.
    realisations : int, optional
        Road realisations per scenario (seeds ``seed .. seed + N - 1``); default ``[report]
        realisations``, else 1. Realisation 0 is the nominal road of the score tables.
    scenarios : list of str, optional
        Only these scenarios (default all); published figures and figures of the others are listed
        as not compared / not drawn.
    command : str
        The command line shown in the report.
    options : RunOptions, optional
        How the runs are made (``duration``: every scenario's, ``compile``), the ``executor`` the
        realisations run on (:func:`~mrcontrol.report.runs.run_realisation`; default here, one after
        another; the results do not depend on it) and ``progress(done, total)`` as the runs
        (scenario and realisation) finish.
    exports : list of str, optional
        The designs of the section of exported designs (default ``[report] export``; none: no section).
    exporter : callable, optional
        How they are exported and measured (:data:`Exporter`: :func:`mrcontrol.export.export_figures`, which
        the command line hands in); needed where there are designs to export.

    Returns
    -------
    Report

    Raises
    ------
    mrcontrol.errors.UserError
        An unknown scenario or figure signal, a bad count.
    """
    run_options = options or RunOptions()
    study = study.with_overrides(duration=run_options.duration)
    published, report_options = study.published, study.report
    count = report_options.realisations_or(realisations)
    names = pick_scenarios(study, scenarios)
    exported = _exported(study, exports, exporter)
    own, plans, not_drawn = _plans(study, names)
    traced: dict[str, dict[str, tuple[str, ...]]] = {name: {} for name in names}
    for plan in own + plans:
        for design in plan.designs:
            wanted = traced[plan.scenario].get(design, ())
            traced[plan.scenario][design] = tuple(dict.fromkeys(wanted + plan.signals))
    counts = {name: count if study.scenarios[name].random else 1 for name in names}
    runs, traces = _realisations(study, counts, traced, run_options)
    seeds = {name: tuple(study.scenarios[name].seed + k for k in range(counts[name])) for name in names}
    # the scenarios' own time histories of a bump: the window around the event (figures of
    # [[report.figures]] keep the window the file gives)
    for number, plan in enumerate(own):
        if plan.kind == "time":
            start, stop = bump_window(study, plan.scenario, runs[plan.scenario][0], plan.signals)
            own[number] = replace(plan, start=start, stop=stop)
    plans = own + plans

    comparisons, not_compared = [], []
    for figure in published.figures:
        missing = [s for s in figure.scenarios if s not in runs]
        absent = [d for d in figure.designs if d not in study.designs]   # --design left it out
        if missing:
            not_compared.append((figure, f"scenario {missing[0]} not run"))
        elif absent:
            not_compared.append((figure, f"design {absent[0]} not run"))
        else:
            comparisons.append(compare(figure, runs))
    files, models = _files(study)
    evaluation = Evaluation(str(study.file), study.baseline, tuple(runs[name][0] for name in names))
    robustness = _robustness(study, names, evaluation, run_options) if study.uncertainty else None
    figures = exporter(study, exported, evaluation, run_options) if exported and exporter is not None else {}
    return Report(
        study=study, command=command,
        date=datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC"),
        realisations=count, seeds=seeds, files=tuple(files), models=tuple(models), evaluation=evaluation,
        published=published, comparisons=tuple(comparisons), not_compared=tuple(not_compared),
        spread=tuple(spread_of(study, runs, seeds)), figures=tuple(plans), not_drawn=tuple(not_drawn),
        traces=traces, units={name: signal_units(study, study.scenarios[name].model) for name in names},
        robustness=robustness, exports=figures)


def _exported(study: Study, exports: list[str] | None, exporter: Exporter | None) -> tuple[str, ...]:
    """The designs the report exports (``exports``, else ``[report] export``), each a causal design of the file
    (checked before anything runs), and an exporter to measure them."""
    if exports is None:   # the file's [report] export, but those --design left out
        exports = [name for name in study.report.export if name in study.designs]
    chosen = tuple(dict.fromkeys(exports))
    causal = [name for name, design in study.designs.items() if design.runner.is_law]
    for name in chosen:
        if name not in causal:
            raise UserError(f"{study.file}: no causal design '{name}' to export; causal designs: "
                            f"{', '.join(causal)}", parameter="exports")
    if chosen and exporter is None:
        raise UserError(f"exporting {', '.join(chosen)} needs an exporter: build_report(..., "
                        "exporter=mrcontrol.export.export_figures)", parameter="exporter")
    return chosen


def _robustness(study: Study, names: list[str], evaluation: Evaluation, options: RunOptions) -> Robustness:
    """The causal designs on ``[uncertainty] samples`` cars (Sobol' points, seed 0), each scenario's nominal road;
    with ``[uncertainty] sensitivity``, on Saltelli's design of ``samples`` base points, and the Sobol indices of
    each design's headline figure."""
    causal = study.only([name for name, design in study.designs.items() if design.runner.is_law])
    uncertainty = study.uncertainty
    if uncertainty.sensitivity:
        cars = uncertainty.values(sobol_design(uncertainty.samples, len(uncertainty.parameters), "sobol", 0))
    else:
        cars = uncertainty.cars(uncertainty.samples, "sobol", 0)
    figures = run_cars(causal, cars, names, 1, options)
    signal, index = headline(study)
    nominal: dict[str, dict[str, float]] = {}
    for entry in evaluation.scenarios:
        base = entry.design(study.baseline)
        nominal[entry.name] = {}
        for design in figures[0][entry.name]:
            result = entry.design(design)
            if index == "a_w_ratio":
                value = result.comfort[signal].a_w / base.comfort[signal].a_w
            else:
                value = result.signals[signal].ratios.rms
            nominal[entry.name][design] = value
    if not uncertainty.sensitivity:
        return Robustness(tuple(cars), tuple(figures), (signal, index), nominal)
    return Robustness(tuple(cars), tuple(figures), (signal, index), nominal,
                      sensitivity(figures, uncertainty.keys, (signal, index), names), 2 * uncertainty.samples)


def _jsonable(value):
    """``value`` with numpy scalars as Python numbers and non-finite floats as ``None``."""
    if isinstance(value, dict):
        return {str(key): _jsonable(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(item) for item in value]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    return value


def check_report_folder(out_dir: str | os.PathLike) -> Path:
    """``out_dir`` if a report may be written there (checked before anything runs): a new folder
    in a writable folder, an empty folder or a previous report (a ``results.json``)."""
    return check_replaceable_folder(out_dir, "results.json", "a report folder", "out_dir")


def write_report(report: Report, out_dir: str | os.PathLike,
                 executor: concurrent.futures.Executor | None = None) -> Path:
    """Write ``report`` into ``out_dir`` whole or not at all; returns the folder.

    An existing ``out_dir`` is replaced only if it holds a previous report (a ``results.json``)
    or nothing; on any failure it is left as it was. ``executor``: where the scenarios' figures are
    drawn (a task each, :func:`~mrcontrol.report.figures.figure_png`; default here, one after another).
    """
    out = check_report_folder(out_dir)
    blocks = report.blocks()
    pictures = run_tasks(drawing.figure_png, [(plan, report.traces[plan.scenario]) for plan in report.figures],
                         executor)
    with atomic_directory(out) as folder:
        for plan, picture in zip(report.figures, pictures):
            (folder / plan.filename).write_bytes(picture)
        if report.robustness is not None:
            found = report.robustness
            for scenario, designs in found.nominal.items():
                drawing.draw_robustness({design: found.values(scenario, design) for design in designs},
                                        designs, f"{found.headline[0]} {found.headline[1]}",
                                        f"{scenario}: {len(found.cars)} sampled cars",
                                        folder / ROBUSTNESS_FIGURE.format(scenario=scenario))
        if report.comparisons:
            drawing.draw_comparison(list(report.comparisons), report.published.tolerance, folder / COMPARISON_FIGURE,
                                    {number - 1: f"#{number}" for number in report.worst()})
        (folder / "report.md").write_text(to_markdown(blocks), encoding="utf-8")
        (folder / "report.html").write_text(to_html(blocks, report.title), encoding="utf-8")
        (folder / "results.json").write_text(
            json.dumps(_jsonable(report.to_json()), indent=2, allow_nan=False) + "\n", encoding="utf-8")
    return out


