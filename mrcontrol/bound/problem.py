"""What a clairvoyant bound minimises (:class:`BoundProblem`) and how it is solved (:class:`BoundOptions`).

The problem is the objective (a weighted sum of the mean squares of the evaluator's recorded
signals) and the command limits; the options are the solver's alone (windows, iterations, the
smoothing of the model's kinks inside the NLP, the Hessian, command blocks, the NLP's sub-steps,
single or multiple shooting). A design table of ``controller = "clairvoyant"`` holds both
(docs/controllers.md); :func:`mrcontrol.bound.solve_bound` takes them apart.

Examples
--------
>>> BoundOptions(shooting="single").solver_keys()["shooting"]
'single'
>>> BoundProblem({"body_acceleration": -1.0})
Traceback (most recent call last):
...
mrcontrol.errors.UserError: clairvoyant: objective needs weights >= 0, at least one > 0; got {'body_acceleration': -1.0}
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..closedloop.exponential import INTEGRATORS
from ..errors import UserError
from ..params import Section

__all__ = ["FORCE", "HESSIANS", "SHOOTINGS", "SMOOTHING", "BoundOptions", "BoundProblem", "objective_rows",
           "objective_value"]

#: the objective's key for every actuator's force (the others are signal names)
FORCE = "force"
#: IPOPT's Hessian of the Lagrangian (design key ``hessian``): ``exact`` (CasADi's, through
#: ``Opti``: the default), ``gauss-newton`` (the least-squares objective's ``2 J_r' J_r``, the
#: constraints' curvature dropped) or ``limited-memory`` (IPOPT's L-BFGS); the last two on the
#: structured NLP (:mod:`mrcontrol.bound.structured`)
HESSIANS = ("exact", "gauss-newton", "limited-memory")
#: how the bound is solved (design key ``shooting``): ``multiple`` (IPOPT on the states and the
#: commands, the default), ``single`` (the commands alone, scipy's L-BFGS-B on the adjoint
#: gradient of the evaluator's step: :mod:`mrcontrol.bound.single`) or ``ddp`` (the commands alone,
#: box-constrained iLQR: a backward Riccati sweep and a forward line search on the step,
#: :mod:`mrcontrol.bound.ddp`)
SHOOTINGS = ("multiple", "single", "ddp")
#: the smoothing of ``|x|`` inside the NLP (design key ``smoothing``), in the SI unit of each argument
#: (m for a Bouc-Wen hysteretic variable, m/s for a relative velocity): ``benchmarks/clairvoyant_bound.py``
SMOOTHING = 1e-3


def _whole(value: Any) -> bool:
    return not isinstance(value, bool) and int(value) == value


@dataclass(frozen=True)
class BoundProblem:
    """What the bound minimises and the limit of an ideal actuator's force.

    Parameters
    ----------
    objective : dict of str to float
        Weight of the mean square of each signal over the run (signal names; ``force`` for
        every actuator's force), each >= 0, at least one > 0.
    force_max : float, optional
        N: the limit of an ideal actuator's force (``actuation = "active"``; default unlimited).
    """

    objective: dict[str, float]
    force_max: float | None = None

    def __post_init__(self):
        objective = self.objective
        if not objective or any(not (math.isfinite(w) and w >= 0) for w in objective.values()) \
                or not any(w > 0 for w in objective.values()):
            raise UserError(f"clairvoyant: objective needs weights >= 0, at least one > 0; got {objective!r}")
        if self.force_max is not None and not self.force_max > 0:
            raise UserError(f"clairvoyant: force_max must be positive (N), got {self.force_max!r}")
        object.__setattr__(self, "objective", dict(objective))

    @classmethod
    def from_section(cls, section: Section) -> BoundProblem:
        """The ``objective`` table and ``force_max`` of a design table."""
        table = section.section("objective")
        objective = {key: table.nonnegative(key, "") for key in table.keys()}
        table.done()
        if not any(w > 0 for w in objective.values()):
            raise section.error("objective", "a table of weights >= 0, at least one > 0", objective)
        force_max = section.positive("force_max", "N") if "force_max" in section else None
        return cls(objective, force_max)

    def limits(self, limits: tuple[np.ndarray, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        """The command limits: ``limits`` (the actuators' own, ``ClosedLoop.command_limits``), or
        ``+-force_max`` where the problem sets it."""
        low, high = limits
        if self.force_max is None:
            return low, high
        return np.full_like(low, -self.force_max), np.full_like(high, self.force_max)


@dataclass(frozen=True)
class BoundOptions:
    """How the bound is solved; none of these changes what it minimises.

    Parameters
    ----------
    window, overlap : float, optional
        s: solve in windows of ``window`` that overlap by ``overlap`` (default: the whole run at once).
    max_iterations : int
        The solver's iteration limit (per window).
    smoothing : float
        ``e`` of the smoothed ``|x| -> sqrt(x^2 + e^2)`` (and ``sign``) of the damper model inside
        the NLP only (:func:`mrcontrol.bound.smoothed`), in the SI unit of each argument (m, m/s);
        0: the true model. The solution is scored and replayed on the true model.
    hessian : str
        IPOPT's Hessian of the Lagrangian (:data:`HESSIANS`): ``exact`` (CasADi's, the default),
        ``gauss-newton`` or ``limited-memory`` (the structured NLP: docs/controllers.md).
    command_hold : int
        Samples over which the NLP holds each command (1: every sample its own).
    solver_substeps : int, optional
        Sub-steps of the NLP's step (default the design's ``substeps``); the bound is always
        scored and replayed on the evaluator's.
    solver_integrator : str, optional
        ``single`` and ``ddp`` (and preview control) only: the integrator of the NLP's step
        (:data:`~mrcontrol.closedloop.INTEGRATORS`; default the loop's own, RK4 unless the design says
        otherwise). ``exponential``: the vehicle advanced exactly and the dampers' damping diagonal too
        (:mod:`mrcontrol.closedloop.exponential`), so that a stiff Bouc-Wen damper needs no RK4 sub-step of its
        own (on the rigid half car of seed 001 one sub-step a sample where RK4 takes ten: docs/controllers.md);
        the commands found are scored and replayed on the evaluator's step.
    shooting : str
        :data:`SHOOTINGS`: ``multiple`` (IPOPT, the default), ``single`` (L-BFGS-B on the
        commands alone) or ``ddp`` (box-constrained iLQR on the commands alone, its own Gauss-Newton
        model of the objective); for the last two ``max_iterations`` is the solver's limit and
        ``hessian`` does not apply.
    tolerance : float, optional
        ``single`` and ``ddp``: the solver stops where an iteration improves the objective by less than this
        fraction of it (default :data:`~mrcontrol.bound.single.SINGLE_TOLERANCE`,
        :data:`~mrcontrol.bound.ddp.DDP_TOLERANCE`); a looser one stops sooner, above the bound by about as
        much (docs/controllers.md measures it on the rigid half car).
    """

    window: float | None = None
    overlap: float = 0.0
    max_iterations: int = 300
    smoothing: float = SMOOTHING
    hessian: str = "exact"
    command_hold: int = 1
    solver_substeps: int | None = None
    shooting: str = "multiple"
    tolerance: float | None = None
    solver_integrator: str | None = None

    def __post_init__(self):
        window, overlap = self.window, self.overlap
        if window is not None and not (window > 0 and 0 <= overlap < window):
            raise UserError(f"clairvoyant: expected window > 0 s and 0 <= overlap < window, got window = "
                            f"{window!r}, overlap = {overlap!r}")
        if not (math.isfinite(self.smoothing) and self.smoothing >= 0):
            raise UserError(f"clairvoyant: smoothing must be >= 0 (SI unit of each |x|), got {self.smoothing!r}")
        if self.hessian not in HESSIANS:
            raise UserError(f"clairvoyant: hessian must be one of {', '.join(HESSIANS)}, got {self.hessian!r}")
        if not _whole(self.command_hold) or self.command_hold < 1:
            raise UserError(f"clairvoyant: command_hold must be a whole number of samples >= 1, "
                            f"got {self.command_hold!r}")
        if self.solver_substeps is not None and (not _whole(self.solver_substeps) or self.solver_substeps < 1):
            raise UserError(f"clairvoyant: solver_substeps must be a whole number >= 1, got {self.solver_substeps!r}")
        if self.shooting not in SHOOTINGS:
            raise UserError(f"clairvoyant: shooting must be one of {', '.join(SHOOTINGS)}, got {self.shooting!r}")
        if self.shooting != "multiple" and self.hessian != "exact":
            solver = "L-BFGS-B" if self.shooting == "single" else "iLQR: its own Gauss-Newton model"
            raise UserError(f"clairvoyant: hessian {self.hessian!r} is multiple shooting's (IPOPT's); shooting = "
                            f"{self.shooting!r} takes none ({solver})")
        if self.tolerance is not None:
            if self.shooting == "multiple":
                raise UserError("clairvoyant: tolerance is single shooting's and iLQR's (L-BFGS-B's ftol, iLQR's "
                                "stop); multiple shooting (IPOPT) has its own")
            if not (math.isfinite(self.tolerance) and 0 < self.tolerance < 1):
                raise UserError(f"clairvoyant: tolerance must be a fraction of the objective in (0, 1), got "
                                f"{self.tolerance!r}")
            object.__setattr__(self, "tolerance", float(self.tolerance))
        if self.solver_integrator is not None:
            if self.solver_integrator not in INTEGRATORS:
                raise UserError(f"clairvoyant: solver_integrator must be one of {', '.join(INTEGRATORS)}, got "
                                f"{self.solver_integrator!r}")
            if self.shooting == "multiple" and self.solver_integrator != "rk4":
                raise UserError(f"clairvoyant: solver_integrator {self.solver_integrator!r} is single shooting's and "
                                f"iLQR's; shooting = 'multiple' takes the design's own step")
        object.__setattr__(self, "smoothing", float(self.smoothing))
        object.__setattr__(self, "command_hold", int(self.command_hold))
        if self.solver_substeps is not None:
            object.__setattr__(self, "solver_substeps", int(self.solver_substeps))

    @classmethod
    def from_section(cls, section: Section, shooting: str = "multiple") -> BoundOptions:
        """The solver's keys of a design table (each optional; ``shooting`` where the table has none)."""
        arguments: dict[str, Any] = {"shooting": shooting}
        if "window" in section:
            arguments["window"] = section.positive("window", "s")
        if "overlap" in section:
            arguments["overlap"] = section.nonnegative("overlap", "s")
        if "smoothing" in section:
            arguments["smoothing"] = section.number(
                "smoothing", "", minimum=0.0, expected="a number >= 0 in the SI unit of each smoothed |x| (m, m/s)")
        for key in ("max_iterations", "command_hold", "solver_substeps"):
            if key in section:
                arguments[key] = section.integer(key, minimum=1)
        if "hessian" in section:
            arguments["hessian"] = section.string("hessian", choices=HESSIANS)
        if "shooting" in section:
            arguments["shooting"] = section.string("shooting", choices=SHOOTINGS)
        if "tolerance" in section:
            arguments["tolerance"] = section.positive("tolerance", "")
        if "solver_integrator" in section:
            arguments["solver_integrator"] = section.string("solver_integrator", choices=INTEGRATORS)
        return cls(**arguments)

    def solver_keys(self) -> dict[str, Any]:
        """The options by name (what a cached solution is keyed by, with the compile choice)."""
        return {name: getattr(self, name) for name in self.__dataclass_fields__}


def objective_rows(signal_names: Sequence[str], sites, objective: Mapping[str, float], where: str = "objective",
                   prefix: str = "") -> list[tuple[int, float]]:
    """``(row, weight)`` of each objective term among ``signal_names``; ``force`` is every site's
    ``damper_force`` (the actuator's force, tension).

    >>> objective_rows(["body_acceleration", "front_damper_force"], {"front"}, {"force": 2.0})
    [(1, 2.0)]
    """
    rows = []
    for key, weight in objective.items():
        if key == FORCE:
            names = [name for name in signal_names if name.endswith("damper_force")]
            names = [n for n in names if n == "damper_force" or n[: -len("_damper_force")] in sites]
        else:
            if key not in signal_names:
                raise UserError(f"{where}: key '{prefix}{key}': expected a signal name or '{FORCE}'; signals: "
                                f"{', '.join(signal_names)}")
            names = [key]
        rows += [(list(signal_names).index(name), float(weight)) for name in names]
    return rows


def objective_value(response, objective: Mapping[str, float]) -> float:
    """``sum_i w_i mean(s_i^2)`` over the samples of ``response`` (a :class:`~mrcontrol.response.Response`):
    the bound's objective on any run."""
    sites = {name[: -len("_damper_force")] for name in response.signals if name.endswith("_damper_force")}
    names = list(response.signals)
    total = 0.0
    for row, weight in objective_rows(names, sites, objective):
        total += weight * float(np.mean(np.square(response.signals[names[row]])))
    return total


