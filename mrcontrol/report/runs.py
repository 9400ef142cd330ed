"""Running a report's realisations: the task each worker runs, and the loop cache it uses.

:func:`run_realisation` scores one scenario with its road seed moved by an offset and
returns the time histories the figures need (:class:`Trace`); each process keeps the
closed loops it built (:func:`mrcontrol.execution.loop_cache`, keyed by the design file and
the study's digest), so a worker builds each design's loop once for every seed.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..errors import UserError
from ..execution import loop_cache
from ..study import RunOptions

if TYPE_CHECKING:  # pragma: no cover
    from ..results import ScenarioResult
    from ..study import Study

__all__ = ["Trace", "run_realisation", "signal_units"]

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


def signal_units(study: Study, model: Path | None = None) -> dict[str, str]:
    """Signal -> SI unit on the vehicle of ``model`` (default the study's): what the vehicle names
    (:meth:`mrcontrol.vehicles.Vehicle.signal_units`), the commands in their damper's unit."""
    vehicle = study.vehicle(model)
    return vehicle.signal_units({site: damper.command_unit for site, damper in study.dampers_on(vehicle).items()})


def _loop_cache(study: Study, digest: str | None = None):
    """This process's cache of closed loops for ``study``: built once, reused across seeds.

    Keyed by the design file and :meth:`Study.digest <mrcontrol.study.Study.digest>` (``digest``,
    if the caller took it).
    """
    return loop_cache((str(Path(study.file).resolve()), digest or study.digest()))


def run_realisation(study: Study, scenario: str, offset: int,
                    trace_signals: dict[str, tuple[str, ...]] | None = None, digest: str | None = None,
                    options: RunOptions | None = None) -> tuple[ScenarioResult, dict[str, Trace]]:
    """Score ``scenario`` with its road seed moved by ``offset``; the task each worker runs.

    Parameters
    ----------
    study : Study
    scenario : str
    offset : int
        The road seed is the scenario's ``seed + offset``; a design that is not a law (its runner's
        ``is_law`` false: a bound, a preview law) runs on the nominal road (``offset = 0``) only.
    trace_signals : dict, optional
        Design -> the signals whose time histories to return.
    digest : str, optional
        ``study.digest()`` (taken once by the caller; computed here if not given).
    options : RunOptions, optional
        How each run is made (``duration``, ``compile``).

    Returns
    -------
    entry : ScenarioResult
        The scenario's result of :meth:`Study.evaluate`.
    traces : dict
        Design -> :class:`Trace` of its ``trace_signals``.
    """
    cache = _loop_cache(study, digest)
    nominal = study.scenarios[scenario]
    moved = study.with_seed_offset(offset, (scenario,))
    if offset:   # a bound is solved on the nominal road only (minutes a road on the half car)
        moved = moved.only(name for name, design in study.designs.items() if design.runner.is_law)
    responses: dict = {}
    entry = moved.evaluate([scenario], cache, responses, options).scenarios[0]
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


