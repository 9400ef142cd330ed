"""Running a report's realisations: the task each worker runs, and the loop cache it uses.

:func:`run_realisation` scores one scenario with its road seed moved by an offset and
returns the time histories the figures need (:class:`Trace`); each process keeps the
closed loops it built (:func:`mrcontrol.execution.loop_cache`, keyed by the design file and
:func:`study_digest`), so a worker builds each design's loop once for every seed.
"""

from __future__ import annotations

import hashlib
import pickle
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..errors import UserError
from ..execution import loop_cache

if TYPE_CHECKING:  # pragma: no cover
    from ..designs import Study
    from ..results import ScenarioResult

_EPSILON = 1e-12


@dataclass(frozen=True)
class Trace:
    """Time histories of some signals of one run, with the SI unit of each (``""`` where unknown)."""

    time: np.ndarray
    signals: dict[str, np.ndarray]
    units: dict[str, str] = field(default_factory=dict)

    def window(self, signal: str, start: float = 0.0, stop: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """``(time, values)`` of ``signal`` between ``start`` and ``stop`` (s)."""
        keep = self.time >= start - _EPSILON
        if stop is not None:
            keep &= self.time <= stop + _EPSILON
        return self.time[keep], self.signals[signal][keep]


def is_random(scenario) -> bool:
    """Whether the seed changes a scenario's run: a random road or measurement noise. A
    bump or a deterministic road without noise is the same for every seed, and runs once."""
    return getattr(scenario.road, "random", False) or scenario.noise > 0


def signal_units(study: Study, model: Path | None = None) -> dict[str, str]:
    """Signal -> SI unit on the vehicle of ``model`` (default the study's): what the vehicle names
    (:meth:`mrcontrol.vehicles.Vehicle.signal_units`), the commands in their damper's unit."""
    vehicle = study.vehicle(model)
    return vehicle.signal_units({site: damper.command_unit for site, damper in study.dampers_on(vehicle).items()})


def study_digest(study: Study) -> str:
    """A digest of what ``study``'s loops are built from (overrides change it).

    The same whenever it is taken: a controller's ``build`` leaves it as constructed
    (mrcontrol.controllers.base), so building or running the study does not change the pickle.
    """
    try:
        return hashlib.sha256(pickle.dumps((study.model, study.dampers, study.designs, study.model_overrides,
                                            study.damper_overrides, study.compile))).hexdigest()
    except (pickle.PicklingError, TypeError, AttributeError):
        return str(id(study.designs))


def _loop_cache(study: Study, digest: str | None = None):
    """This process's cache of closed loops for ``study``: built once, reused across seeds.

    Keyed by the design file and :func:`study_digest` (``digest``, if the caller took it).
    """
    return loop_cache((str(Path(study.file).resolve()), digest or study_digest(study)))


def run_realisation(study: Study, scenario: str, offset: int,
                    trace_signals: dict[str, tuple[str, ...]] | None = None,
                    digest: str | None = None) -> tuple[ScenarioResult, dict[str, Trace]]:
    """Score ``scenario`` with its road seed moved by ``offset``; the task each worker runs.

    Parameters
    ----------
    study : Study
    scenario : str
    offset : int
        The road seed is the scenario's ``seed + offset``; a clairvoyant design runs on the
        nominal road (``offset = 0``) only.
    trace_signals : dict, optional
        Design -> the signals whose time histories to return.
    digest : str, optional
        :func:`study_digest` of ``study`` (taken once by the caller; computed here if not given).

    Returns
    -------
    entry : ScenarioResult
        The scenario's result of :meth:`Study.evaluate`.
    traces : dict
        Design -> :class:`Trace` of its ``trace_signals``.
    """
    cache = _loop_cache(study, digest)
    nominal = study.scenarios[scenario]
    shifted = replace(nominal, seed=nominal.seed + offset)
    moved = replace(study, scenarios={**study.scenarios, scenario: shifted})
    if offset:   # a clairvoyant bound is solved on the nominal road only (minutes a road on the half car)
        moved = replace(moved, designs={name: design for name, design in study.designs.items()
                                        if design.controller.name != "clairvoyant"})
    responses: dict = {}
    entry = moved.evaluate([scenario], cache, responses).scenarios[0]
    traces = {}
    units = signal_units(study, nominal.model) if trace_signals else {}
    for design, names in (trace_signals or {}).items():
        response = responses[(scenario, design)]
        missing = [name for name in names if name not in response.signals]
        if missing:
            raise UserError(f"{study.file}: key 'report.figures': no signal {missing[0]!r} in scenario "
                            f"'{scenario}', design '{design}'; signals: {', '.join(response.signals)}")
        traces[design] = Trace(np.asarray(response.time), {name: np.asarray(response[name]) for name in names},
                               {name: units.get(name, "") for name in names})
    return entry, traces


