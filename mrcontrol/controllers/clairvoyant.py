"""The clairvoyant optimal bound as a design, and the law that replays a command sequence.

``controller = "clairvoyant"`` is not a causal law: on each scenario's own road the study
solves for the whole command sequence that minimises :attr:`Clairvoyant.objective`
(:mod:`mrcontrol.bound`), then replays it through the evaluator with :class:`Playback`, so
that its indices are computed as every other design's. Savaresi, Poussot-Vassal, Spelta,
Sename & Dugard (2010), "Semi-Active Suspension Control Design for Vehicles", ch. 5;
Poussot-Vassal, Spelta, Sename, Savaresi & Dugard (2010), "A methodology for optimal
semi-active suspension systems performance evaluation", CDC 2010.

A design table reads::

    [designs.bound]
    controller = "clairvoyant"
    actuation = "mr"                 # or "active" (with force_max, or none: unlimited)
    objective = { body_acceleration = 1.0, tyre_deflection = 1e5 }
    warm_start = "skyhook"           # a causal design of the same actuation (default: the
                                     # lowest command, or no force)
    # force_max = 600.0              # N, active only
    # window = 2.0                   # s: solve in windows of this length ...
    # overlap = 0.5                  # s: ... each overlapping the next by this much
    # smoothing = 1e-3               # |x| -> sqrt(x^2 + e^2) inside the NLP only (SI unit of x; 0: none)
    # hessian = "gauss-newton"       # IPOPT's Hessian: "exact" (default), "gauss-newton", "limited-memory"
    # command_hold = 5               # samples: the command is one NLP variable per block (the replay
    #                                # plays it sample by sample on the evaluator)
    # solver_substeps = 5            # RK4 sub-steps of the NLP's step (default the design's)
    # shooting = "single"            # "multiple" (default: IPOPT on states and commands) or "single"
    #                                # (the commands alone, L-BFGS-B on the adjoint gradient)

Examples
--------
>>> import numpy as np
>>> from mrcontrol.closedloop import ClosedLoop
>>> from mrcontrol.vehicles import load_vehicle
>>> loop = ClosedLoop(load_vehicle("models/sosthene2018_quarter.toml"), actuators=("wheel",),
...                   controller=Playback(np.array([[10.0, 20.0, 30.0]])), force_map="active")
>>> loop.simulate(loop.time_grid(0.003))["command"].tolist()
[10.0, 20.0, 30.0]
"""

from __future__ import annotations

import math
from typing import Any

import casadi as ca
import numpy as np

from ..errors import UserError
from .base import BuildContext, ControlLaw, Controller

#: the objective's key for every actuator's force (the others are signal names)
FORCE = "force"
#: IPOPT's Hessian of the Lagrangian (design key ``hessian``): ``exact`` (CasADi's, through
#: ``Opti``: the default), ``gauss-newton`` (the least-squares objective's ``2 J_r' J_r``, the
#: constraints' curvature dropped) or ``limited-memory`` (IPOPT's L-BFGS); the last two on the
#: structured NLP (:func:`mrcontrol.bound._solve_window_structured`)
HESSIANS = ("exact", "gauss-newton", "limited-memory")
#: how the bound is solved (design key ``shooting``): ``multiple`` (IPOPT on the states and the
#: commands, the default) or ``single`` (the commands alone, scipy's L-BFGS-B on the adjoint
#: gradient of the evaluator's step: :func:`mrcontrol.bound._solve_window_single`)
SHOOTINGS = ("multiple", "single")


class Clairvoyant(Controller):
    """The clairvoyant optimal bound (module docstring).

    Parameters
    ----------
    objective : dict of str to float
        Weight of the mean square of each signal over the run (signal names; ``force`` for
        every actuator's force), each >= 0, at least one > 0.
    warm_start : str, optional
        The causal design whose commands start the solver.
    force_max : float, optional
        N: the limit of an ideal actuator's force (``actuation = "active"``).
    window, overlap : float, optional
        s: solve in windows of ``window`` that overlap by ``overlap`` (default: the whole run at once).
    max_iterations : int
        IPOPT's iteration limit.
    smoothing : float
        ``e`` of the smoothed ``|x| -> sqrt(x^2 + e^2)`` (and ``sign``) of the damper model inside
        the NLP only (:func:`mrcontrol.bound.smoothed`), in the SI unit of each argument (m, m/s);
        0: the true model. The solution is scored and replayed on the true model.
    hessian : str
        IPOPT's Hessian of the Lagrangian (:data:`HESSIANS`): ``exact`` (CasADi's,
        the default), ``gauss-newton`` or ``limited-memory`` (the structured NLP: docs/controllers.md).
    command_hold : int
        Samples over which the NLP holds each command (1: every sample its own).
    solver_substeps : int, optional
        RK4 sub-steps of the NLP's step (default the design's ``substeps``); the bound is always
        scored and replayed on the evaluator's.
    shooting : str
        :data:`SHOOTINGS`: ``multiple`` (IPOPT, the default) or ``single`` (L-BFGS-B on the
        commands alone; ``max_iterations`` is then its limit, ``hessian`` does not apply).
    """

    name = "clairvoyant"

    def __init__(self, objective: dict, warm_start: str | None = None, force_max: float | None = None,
                 window: float | None = None, overlap: float = 0.0, max_iterations: int = 300,
                 smoothing: float = 1e-3, hessian: str = "exact", command_hold: int = 1,
                 solver_substeps: int | None = None, shooting: str = "multiple"):
        if not objective or any(not (math.isfinite(w) and w >= 0) for w in objective.values()) \
                or not any(w > 0 for w in objective.values()):
            raise UserError(f"clairvoyant: objective needs weights >= 0, at least one > 0; got {objective!r}")
        if force_max is not None and not force_max > 0:
            raise UserError(f"clairvoyant: force_max must be positive (N), got {force_max!r}")
        if window is not None and not (window > 0 and 0 <= overlap < window):
            raise UserError(f"clairvoyant: expected window > 0 s and 0 <= overlap < window, got window = "
                            f"{window!r}, overlap = {overlap!r}")
        if not (math.isfinite(smoothing) and smoothing >= 0):
            raise UserError(f"clairvoyant: smoothing must be >= 0 (SI unit of each |x|), got {smoothing!r}")
        self.objective = dict(objective)
        self.warm_start, self.force_max = warm_start, force_max
        self.window, self.overlap, self.max_iterations = window, overlap, max_iterations
        if hessian not in HESSIANS:
            raise UserError(f"clairvoyant: hessian must be one of {', '.join(HESSIANS)}, got {hessian!r}")
        if isinstance(command_hold, bool) or int(command_hold) != command_hold or command_hold < 1:
            raise UserError(f"clairvoyant: command_hold must be a whole number of samples >= 1, got {command_hold!r}")
        if solver_substeps is not None and (isinstance(solver_substeps, bool) or int(solver_substeps) != solver_substeps
                                            or solver_substeps < 1):
            raise UserError(f"clairvoyant: solver_substeps must be a whole number >= 1, got {solver_substeps!r}")
        if shooting not in SHOOTINGS:
            raise UserError(f"clairvoyant: shooting must be one of {', '.join(SHOOTINGS)}, got {shooting!r}")
        if shooting == "single" and hessian != "exact":
            raise UserError(f"clairvoyant: hessian {hessian!r} is multiple shooting's (IPOPT's); shooting = 'single' "
                            f"takes none (L-BFGS-B)")
        self.smoothing, self.shooting = float(smoothing), shooting
        self.hessian, self.command_hold = hessian, int(command_hold)
        self.solver_substeps = None if solver_substeps is None else int(solver_substeps)

    @classmethod
    def from_section(cls, section) -> Clairvoyant:
        """Read a design table (module docstring)."""
        table = section.section("objective")
        objective = {key: table.nonnegative(key, "") for key in table.keys()}
        table.done()
        if not any(w > 0 for w in objective.values()):
            raise section.error("objective", "a table of weights >= 0, at least one > 0", objective)
        arguments: dict[str, Any] = {"objective": objective}
        if "warm_start" in section:
            arguments["warm_start"] = section.string("warm_start")
        for key in ("force_max", "window"):
            if key in section:
                arguments[key] = section.positive(key, "N" if key == "force_max" else "s")
        if "overlap" in section:
            arguments["overlap"] = section.nonnegative("overlap", "s")
        if "smoothing" in section:
            arguments["smoothing"] = section.number(
                "smoothing", "", minimum=0.0, expected="a number >= 0 in the SI unit of each smoothed |x| (m, m/s)")
        if "max_iterations" in section:
            arguments["max_iterations"] = section.integer("max_iterations", minimum=1)
        if "hessian" in section:
            arguments["hessian"] = section.string("hessian", choices=HESSIANS)
        if "command_hold" in section:
            arguments["command_hold"] = section.integer("command_hold", minimum=1)
        if "solver_substeps" in section:
            arguments["solver_substeps"] = section.integer("solver_substeps", minimum=1)
        if "shooting" in section:
            arguments["shooting"] = section.string("shooting", choices=SHOOTINGS)
        return cls(**arguments)

    def build(self, context: BuildContext) -> ControlLaw:
        raise UserError("a clairvoyant design is solved on each road before it is replayed: run it from a "
                        "design file (mrcontrol simulate), or solve it with mrcontrol.bound.solve_bound")


class Playback(Controller):
    """Plays back ``commands[:, k]`` at sample ``k`` (one row per actuator), then holds the last.

    The law's state is the sample counter; the sequence is a CasADi linear lookup on it, exact
    at the whole numbers.
    """

    name = "playback"

    def __init__(self, commands: np.ndarray):
        self.commands = np.atleast_2d(np.asarray(commands, float))

    def build(self, context: BuildContext) -> ControlLaw:
        rows, steps = self.commands.shape
        if rows != len(context.actuators):
            raise UserError(f"playback: {rows} command rows for {len(context.actuators)} actuators")
        counter = ca.SX.sym("sample")
        if steps == 1:
            command = ca.DM(self.commands[:, 0])
        else:
            lookup = ca.interpolant("playback", "linear", [np.arange(steps, dtype=float)],
                                    np.ravel(self.commands, order="F"))
            command = lookup(ca.fmin(counter, steps - 1))
        # a call to the lookup (not an SX expression): the step cannot share it, so no desired force
        return context.law(self.name, counter, ca.SX.sym("t"), counter + 1, command, np.zeros(1))
