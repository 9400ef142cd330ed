"""What a design report says of each exported design: its step time, its code sizes, its software-in-the-loop agreement.

:func:`export_figures` exports each design asked (:func:`~mrcontrol.export.writer.export_design` with ``check``,
into a temporary folder: the report keeps the figures, not the C) and reads from the export's result the host's
time per step (``NAME_test``, ``-O2``), the host object's size and, where ``arm-none-eabi-gcc`` is found, the
Cortex-M4F build's (single precision). It then runs the exported C in the loop (:mod:`mrcontrol.study.sil`) on
the report's scenarios, nominal road, in double precision and in single (a second export, not checked), and
says how far each index moved from the CasADi law's run of the report (:func:`mrcontrol.study.sil.index_moves`):
within :data:`~mrcontrol.study.sil.TOLERANCE` in double precision.

A design that does not export (a bound, a design without actuators, a law that calls Python) is kept with the
one line saying why. ``mrcontrol report --export`` (or ``[report] export``) asks for the section; the report
application receives this function from the command line (:func:`mrcontrol.report.build_report`'s
``exporter``), the applications importing none of each other.
"""

from __future__ import annotations

import tempfile
from dataclasses import replace
from pathlib import Path

from ..errors import UserError
from ..results import Evaluation
from ..study import RunOptions, Study
from ..study.sil import TOLERANCE, index_moves
from .writer import export_design

__all__ = ["exportable", "export_figures"]


def exportable(study: Study) -> tuple[str, ...]:
    """The designs of ``study`` that may export: causal (not a bound), driving an actuator."""
    return tuple(name for name, design in study.designs.items()
                 if design.runner.is_law and design.actuation != "passive")


def _in_the_loop(study: Study, design: str, folder: Path, evaluation: Evaluation, options: RunOptions) -> dict:
    """The export in ``folder`` run in the loop on the scenarios of ``evaluation`` that ``design`` ran on, and
    how far its indices moved from ``evaluation``'s."""
    scenarios = [entry.name for entry in evaluation.scenarios if design in [d.name for d in entry.designs]]
    variant = study.only([design]).with_design(replace(study.designs[design], sil=folder))
    try:
        run = variant.evaluate(scenarios, options=replace(options, executor=None, workers=None, progress=None))
    except UserError as error:
        return {"skipped": error.problem}
    return index_moves(evaluation, run, design)


def _figures(study: Study, design: str, evaluation: Evaluation, options: RunOptions, build: Path) -> dict:
    try:
        result = export_design(study, design, build / "double", check=True)
    except UserError as error:
        return {"skipped": error.problem}
    check = result["check"] or {}
    double = _in_the_loop(study, design, build / "double", evaluation, options)
    if "largest_relative" in double:
        double.update(tolerance=TOLERANCE, agrees=bool(double["largest_relative"] <= TOLERANCE))
    export_design(study, design, build / "single", precision="single")
    single = _in_the_loop(study, design, build / "single", evaluation, options)
    return {
        "identifier": result["identifier"], "sample_time": result["sample_time"],
        "inputs": len(result["inputs"]), "outputs": len(result["outputs"]), "state_size": result["state_size"],
        "design_digest": result["design_digest"], "law_digest": result["law_digest"],
        "check": {key: check.get(key) for key in ("max_relative", "max_absolute", "passed", "compiler", "flags")},
        "ns_per_step": check.get("ns_per_step"), "host_size": check.get("host_size"),
        "cortex_m4f": result["cortex_m4f"], "passed": result["passed"],
        "sil": {"double": double, "single": single},
    }


def export_figures(study: Study, designs: tuple[str, ...] | list[str], evaluation: Evaluation,
                   options: RunOptions | None = None) -> dict[str, dict]:
    """Design -> what its export measured and how it ran in the loop (module docstring).

    Parameters
    ----------
    study : Study
        The report's study (its scenarios as the report ran them: their duration).
    designs : sequence of str
        The designs to export.
    evaluation : Evaluation
        The report's nominal runs, which the exported C in the loop is compared with.
    options : RunOptions, optional
        How the runs in the loop are made (they run on CasADi's virtual machine, one after another).

    Returns
    -------
    dict
        Per design: ``identifier``, ``sample_time``, ``inputs``, ``outputs``, ``state_size``, the digests,
        ``check`` (the C against the vectors), ``ns_per_step``, ``host_size``, ``cortex_m4f``, ``passed`` and
        ``sil`` (``double`` and ``single``: :func:`~mrcontrol.study.sil.index_moves`, with ``tolerance`` and
        ``agrees`` in double); or ``skipped`` (why it does not export).
    """
    options = options or RunOptions()
    found: dict[str, dict] = {}
    for design in designs:
        with tempfile.TemporaryDirectory(prefix="mrcontrol-report-export-") as build:
            found[design] = _figures(study, design, evaluation, options, Path(build))
    return found
