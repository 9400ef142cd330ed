"""Scoring a study: every design on each scenario, its indices, their ratios to the baseline, and its
share of what the study's bound achieves.

:func:`evaluate` runs each scenario's designs (the baseline first, on one road realisation for all),
scores every run (:func:`design_figures`: rms, max and d_rms of each scored signal, ISO 2631-1
comfort), refuses a run that diverged and a baseline that leaves a scored signal at zero, and gives
the typed :class:`~mrcontrol.results.Evaluation`. Where the study has a bound, each design gets the
bound's objective on its own run and the fraction of the achievable improvement it reaches
(:func:`achieved_fractions`).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from ..bound import objective_value
from ..errors import UserError
from ..indices import comfort, high_command_fraction, index_ratios, peak, settling_time, signal_indices
from ..response import Response
from ..results import (BoundFigures, ComfortFigures, DamperFigures, DesignResult, Evaluation, Indices, ScenarioResult,
                       SignalResult)

if TYPE_CHECKING:  # pragma: no cover - types only
    from .options import RunOptions
    from .running import LoopStore
    from .schema import Scenario
    from .study import Study

__all__ = ["achieved_fractions", "bound_of", "check_baseline", "design_figures", "evaluate", "fraction_zero"]


def design_figures(study: Study, design: str, scenario: str,
                   response: Response) -> tuple[dict[str, dict[str, float]], dict[str, ComfortFigures]]:
    """``(indices, comfort)`` of one run: signal -> index -> value of each scored signal, and
    comfort signal -> :class:`~mrcontrol.results.ComfortFigures`; a run that diverged is refused."""
    dt = response.time[1] - response.time[0]
    signals = {s: response[s] for s in study.signals}
    derivatives = {s: response.derivative(s) for s in study.signals if response.derivative(s) is not None}
    where = f"{study.file}: design '{design}', scenario '{scenario}'"
    try:
        with np.errstate(over="ignore"):  # an overflow is said below, by signal and index
            scored = signal_indices(signals, dt, derivatives)
    except UserError as error:  # a non-finite sample (indices.GridError)
        raise UserError(f"{where}: {error} (the run diverged)") from None
    for signal, values in scored.items():
        bad = [index for index, value in values.items() if not math.isfinite(value)]
        if bad:
            raise UserError(f"{where}: {bad[0]} of '{signal}' is {values[bad[0]]} (the run overflowed or "
                            f"diverged); expected physical parameters and inputs in SI units")
    try:
        comforts = {s: ComfortFigures.from_json(comfort(response[s], dt, study.weighting)) for s in study.comfort}
    except UserError as error:
        raise UserError(f"{where}: {error}") from None
    return scored, comforts


def check_baseline(study: Study, scenario: Scenario, baseline: dict, warnings: list[str]) -> None:
    """A baseline that leaves a scored signal at zero leaves no ratio to it: say why."""
    still = [s for s in study.signals if any(baseline[s][index] == 0 for index in baseline[s])]
    if still:
        raise UserError(f"{study.file}: scenario '{scenario.name}': the baseline '{study.baseline}' leaves "
                        f"'{still[0]}' at zero over the run ({scenario.duration:g} s), so no ratio to it "
                        f"exists; " + next((w.split(": ", 1)[1] for w in warnings if ": road: " in w),
                                           "does the run end before the road reaches the car?"))


def _response_figures(study: Study, design: str, scenario: Scenario,
                      response: Response) -> tuple[dict[str, float], dict[str, DamperFigures]]:
    """A run's settling times (:func:`~mrcontrol.indices.settling_time`) of the scored signals,
    and each MR damper's peak force and fraction of the time at its highest command."""
    dt = response.time[1] - response.time[0]
    settling = {s: settling_time(response[s], dt) for s in study.signals}
    vehicle = study.vehicle(scenario.model)
    models = study.dampers_on(vehicle) if study.designs[design].actuation == "mr" else {}
    dampers = {site: DamperFigures(peak(response[vehicle.signal(site, "damper_force")]),
                                   high_command_fraction(response[vehicle.signal(site, "command")],
                                                         model.command_range[1]))
               for site, model in models.items()}
    return settling, dampers


def bound_of(study: Study, design: str, present=None) -> str | None:
    """The bound that ``design`` is measured against: the bound of the same actuation (and
    ``keep_passive``); for the car's own passive dampers, which every bound's actuation can play,
    else the study's first bound; ``None`` without one (an ideal actuator where the study bounds
    only MR dampers: a bound of what it does not have would make its fraction a number without
    meaning). ``present``: the designs run on the scenario (a bound may run on some scenarios only),
    default every one."""
    bounds = [n for n in study.bounds() if present is None or n in present]
    spec = study.designs[design]
    same = [n for n in bounds if (study.designs[n].actuation, study.designs[n].keep_passive)
            == (spec.actuation, spec.keep_passive)]
    found = same or (bounds if spec.actuation == "passive" else [])
    return found[0] if found else None


def fraction_zero(study: Study, bound: str) -> str:
    """The design whose run is the zero of ``bound``'s achieved fractions: its ``fraction_baseline``, else the
    study's baseline."""
    return study.designs[bound].controller.fraction_baseline or study.baseline


def achieved_fractions(study: Study, responses: dict[str, Response]) -> dict[str, BoundFigures]:
    """``design -> BoundFigures`` over one scenario's ``responses`` (design -> Response), for a
    study with a bound (else empty).

    ``achieved_fraction = (J_baseline - J_design) / (J_baseline - J_bound)``, each ``J`` the bound's
    objective on that design's run: 0 for the baseline (the bound's ``fraction_baseline``, default the
    study's), 1 for the bound; ``None`` when the bound does no better than the baseline.
    """
    result = {}
    for design, response in responses.items():
        bound = bound_of(study, design, responses)
        if bound is None:
            continue
        objective = study.designs[bound].controller.problem.objective
        value = objective_value(response, objective)
        baseline = objective_value(responses[fraction_zero(study, bound)], objective)
        best = objective_value(responses[bound], objective)
        fraction = (baseline - value) / (baseline - best) if baseline - best > 1e-12 * abs(baseline) else None
        result[design] = BoundFigures(bound, value, fraction)
    return result


def _warned(warnings: list[str], scenario: str, design: str, response: Response) -> None:
    """A run's notes among the scenario's warnings: a road's once per scenario, the rest per design."""
    for note in response.notes:
        text = f"scenario '{scenario}': {note}" if note.startswith("road: ") else \
            f"design '{design}', scenario '{scenario}': {note}"
        if text not in warnings:
            warnings.append(text)


def _scenario_result(study: Study, name: str, options: RunOptions, store: LoopStore, responses: dict | None,
                     count) -> ScenarioResult:
    """Every design of the study that runs on scenario ``name``, scored; ``count()`` after each run."""
    scenario = study.scenarios[name]
    scored: dict[str, dict[str, dict[str, float]]] = {}
    comforts: dict[str, dict[str, ComfortFigures]] = {}
    warnings: list[str] = []
    roads: dict = {}
    runs: dict[str, Response] = {}
    present = study.designs_on(name)
    # the baseline first: a baseline that does not move is said before the other designs run
    for design in sorted(present, key=lambda design: design != study.baseline):
        response = runs[design] = study.run(scenario, design, store, roads, options)
        count()
        _warned(warnings, name, design, response)
        if responses is not None:
            responses[(name, design)] = response
        scored[design], comforts[design] = design_figures(study, design, name, response)
        if design == study.baseline:
            check_baseline(study, scenario, scored[design], warnings)
    runs = {design: runs[design] for design in present}   # the file's order
    fractions = achieved_fractions(study, runs)
    entries = []
    for design in present:
        ratios = index_ratios(scored[design], scored[study.baseline])
        settling, dampers = _response_figures(study, design, scenario, runs[design])
        signals = {s: SignalResult(s, Indices.from_json(scored[design][s]), Indices.from_json(ratios[s]), settling[s])
                   for s in scored[design]}
        entries.append(DesignResult(design, signals, comforts[design], dampers, fractions.get(design)))
    return ScenarioResult(name, tuple(entries), tuple(warnings))


def evaluate(study: Study, scenarios: list[str] | None, options: RunOptions, store: LoopStore | None = None,
             responses: dict | None = None) -> Evaluation:
    """Score every design of ``study`` on each of ``scenarios`` (default all): :meth:`Study.evaluate`."""
    loops: LoopStore = {} if store is None else store
    chosen = scenarios or list(study.scenarios)
    total, done = sum(len(study.designs_on(name)) for name in chosen), [0]

    def count() -> None:
        done[0] += 1
        if options.progress is not None:
            options.progress(done[0], total)

    results = tuple(_scenario_result(study, name, options, loops, responses, count) for name in chosen)
    return Evaluation(str(study.file), study.baseline, results)
