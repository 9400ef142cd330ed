"""How a design runs on a scenario: a causal law simulated by the evaluator, or a bound solved and replayed.

Every design of a study has a runner (:attr:`~mrcontrol.study.schema.Design.runner`), chosen by
its kind where the kinds are registered (:data:`mrcontrol.study.kinds.KINDS`); the study asks
the runner, never the design's name. A runner gives

- ``run(study, scenario, design, options, store, roads)``: the design's
  :class:`~mrcontrol.response.Response` on the scenario's road;
- ``sine_response(study, design, scenario, frequency, road, options, store)``: its response to a sine road
  (the frequency benchmark, :mod:`mrcontrol.frequency`), or ``None`` where it has none;
- ``requires(design)``: the other designs its run needs; ``is_bound``: whether it is a bound, which
  the other designs are measured against; ``is_law``: whether it is a causal law the evaluator runs in its
  loop (one that exports, runs on sampled cars and on every road of a report; the others are solved on a
  report's nominal road only).

:data:`CAUSAL` simulates the design's closed loop. :data:`BOUND` solves the clairvoyant bound of a
:class:`Clairvoyant` design on the scenario's road (:mod:`mrcontrol.bound`, its solution kept in the
cache folder), warm-started from a causal design's commands, and replays the commands through the
evaluator (:class:`~mrcontrol.controllers.Playback`), so that its indices are those of every other
design. Savaresi, Poussot-Vassal, Spelta, Sename & Dugard (2010), "Semi-Active Suspension Control
Design for Vehicles", ch. 5; Poussot-Vassal et al. (2010), CDC. :data:`PREVIEW` runs a :class:`Preview`
design: the bound's solver in a receding horizon on the road a preview sensor reads ahead
(:mod:`mrcontrol.bound.preview`), replayed the same way; it is measured against the bound like a causal law.

A clairvoyant design table reads::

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
    # solver_substeps = 5            # sub-steps of the NLP's step (default the design's)
    # shooting = "single"            # "multiple" (default: IPOPT on states and commands), "single"
    #                                # (the commands alone, L-BFGS-B on the adjoint gradient) or "ddp"
    #                                # (the commands alone, box-constrained iLQR)
    # solver_integrator = "exponential"  # single shooting and iLQR: the NLP's step on the exponential
    #                                # integrator (default the evaluator's); scored and replayed on the evaluator's

A preview design table reads::

    [designs.preview_02]
    controller = "preview"
    actuation = "mr"                 # or "active" (with force_max, or none: unlimited)
    objective = { body_acceleration = 1.0, tyre_deflection = 1e5 }
    preview = 0.2                    # s of road seen ahead of the front wheels (0: one sample)
    # preview_noise = 0.001          # m rms: the preview sensor's white noise (seeded by the scenario's seed)
    # terminal = "riccati"           # the cost-to-go after the horizon: "none" (default) or the Riccati
    #                                # solution of the step linearised at rest
    # max_iterations = 300           # iLQR iterations per controller sample (it stops where it gains nothing)
    # smoothing, command_hold, solver_substeps, solver_integrator: as a clairvoyant design's
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from functools import partial
from typing import TYPE_CHECKING, ClassVar, Protocol

import numpy as np

from ..bound import CONVERGED, BoundOptions, BoundProblem, objective_rows, solve_bound, solve_cached
from ..bound.cache import preview_cached, solution_key
from ..bound.preview import previewed_road
from ..compiled import cache_folder, say
from ..controllers import Controller, Passive, Playback
from ..errors import UserError
from ..response import Response
from . import running
from .options import RunOptions

if TYPE_CHECKING:  # pragma: no cover - types only
    from ..closedloop import ClosedLoop
    from .schema import Design, Scenario
    from .study import LoopStore, Study

__all__ = ["BOUND", "CAUSAL", "PREVIEW", "BoundRunner", "CausalRunner", "Clairvoyant", "Preview", "PreviewRunner",
           "Runner", "SineRoad"]

#: ``road(loop) -> (time, disturbances)``: the sine road of the frequency asked on a loop's grid
#: (:func:`mrcontrol.frequency.sine_run`)
SineRoad = Callable[["ClosedLoop"], tuple[np.ndarray, dict]]


class Runner(Protocol):
    """How the designs of one kind run (module docstring)."""

    is_bound: bool
    is_law: bool

    def accepts(self, controller: object) -> bool: ...

    def requires(self, design: Design) -> tuple[str, ...]: ...

    def run(self, study: Study, scenario: Scenario, design: str, options: RunOptions,
            store: LoopStore | None = None, roads: dict | None = None) -> Response: ...

    def sine_response(self, study: Study, design: str, scenario: Scenario, frequency: float, road: SineRoad,
                      options: RunOptions, store: LoopStore | None = None) -> Response | None: ...


class CausalRunner:
    """A causal law: the design's closed loop simulated on the scenario's road, its oddities said."""

    is_bound = False
    is_law = True

    def accepts(self, controller: object) -> bool:
        return isinstance(controller, Controller)

    def requires(self, design: Design) -> tuple[str, ...]:
        return ()

    def run(self, study: Study, scenario: Scenario, design: str, options: RunOptions,
            store: LoopStore | None = None, roads: dict | None = None) -> Response:
        """Simulate ``design`` over ``scenario`` (``roads`` keeps realised roads by sample time)."""
        loop = study.closed_loop(design, scenario.model, store, scenario.start, options)
        try:
            time, disturbances, parameters = study.inputs(scenario, loop, roads)
            # the disturbances (road displacement and velocity at each wheel) are recorded signals too
            response = loop.simulate(time, disturbances, noise=scenario.noise, seed=scenario.seed,
                                     parameters=parameters)
        except UserError as error:
            raise UserError(f"{study.file}: design '{design}', scenario '{scenario.name}': {error}") from None
        notes = running.oddities(study, scenario, design, loop, time, disturbances)
        return replace(response, notes=response.notes + tuple(notes)) if notes else response

    def sine_response(self, study: Study, design: str, scenario: Scenario, frequency: float, road: SineRoad,
                      options: RunOptions, store: LoopStore | None = None) -> Response | None:
        """The design's loop on the sine road, from rest."""
        loop = study.closed_loop(design, scenario.model, store, options=options)
        return loop.simulate(*road(loop))


@dataclass(frozen=True)
class Clairvoyant:
    """A clairvoyant design's table: the bound's problem, the solver's options and the causal
    design whose commands start the solver (module docstring).

    Parameters
    ----------
    problem : BoundProblem
        The objective and an ideal actuator's ``force_max``.
    options : BoundOptions
        How it is solved.
    warm_start : str, optional
        The causal design of the same actuation, ``keep_passive`` and sample rate whose commands
        start the solver (default: the lowest commands, or no force).
    fraction_baseline : str, optional
        The causal design whose run is the achieved fraction's zero (its ``fraction_baseline`` key; default
        the file's baseline): a damper that cannot beat the car's own passive damper, whatever its command,
        leaves no fraction against it, but has one against its own lowest command.
    """

    problem: BoundProblem
    options: BoundOptions = field(default_factory=BoundOptions)
    warm_start: str | None = None
    fraction_baseline: str | None = None
    #: its kind's name in a design file
    name: ClassVar[str] = "clairvoyant"

    @classmethod
    def from_section(cls, section) -> Clairvoyant:
        """Read a design table (module docstring)."""
        problem = BoundProblem.from_section(section)
        warm_start = section.string("warm_start") if "warm_start" in section else None
        zero = section.string("fraction_baseline") if "fraction_baseline" in section else None
        return cls(problem, BoundOptions.from_section(section), warm_start, zero)


class BoundRunner:
    """A clairvoyant bound: solved on each scenario's own road, then replayed (module docstring)."""

    is_bound = True
    is_law = False

    def accepts(self, controller: object) -> bool:
        return isinstance(controller, Clairvoyant)

    def requires(self, design: Design) -> tuple[str, ...]:
        named = (design.controller.warm_start, design.controller.fraction_baseline)
        return tuple(dict.fromkeys(name for name in named if name is not None))

    @staticmethod
    def loop(study: Study, design: str, model=None, controller: Controller | None = None) -> ClosedLoop:
        """The loop of ``design`` (plant, dampers, sample time, sub-steps) with ``controller`` (default
        :class:`~mrcontrol.controllers.Passive`, unused by a solve), on CasADi's virtual machine: a
        replay's loop carries its own road's sequence, and compiling it would compile once per road."""
        spec = study.designs[design]
        return running.build_loop(study, replace(spec, controller=controller or Passive(), runner=CAUSAL),
                                  model or study.model, compile=False, ideal=True)

    @staticmethod
    def limits(study: Study, design: str, loop: ClosedLoop) -> tuple[np.ndarray, np.ndarray]:
        """The command limits of ``design``: the dampers' ranges, or ``+-force_max`` of ideal actuators."""
        spec = study.designs[design]
        if spec.controller.problem.force_max is not None and spec.actuation != "active":
            raise UserError(f"{study.file}: key 'designs.{design}.force_max': only with actuation = 'active'")
        return spec.controller.problem.limits(loop.command_limits())

    @staticmethod
    def warm_design(study: Study, design: str) -> str | None:
        """The design's ``warm_start``, checked (a causal design of the bound's actuation, ``keep_passive`` and
        sample rate), or ``None``."""
        spec = study.designs[design]
        name = spec.controller.warm_start
        if name is None:
            return None
        where = f"{study.file}: key 'designs.{design}.warm_start'"
        if name not in study.designs or study.designs[name].runner.is_bound:
            causal = [n for n, d in study.designs.items() if not d.runner.is_bound]
            raise UserError(f"{where}: expected a causal design of this file ({', '.join(causal)}), got {name!r}")
        other = study.designs[name]
        if ((other.actuation, other.keep_passive, other.sample_time)
                != (spec.actuation, spec.keep_passive, spec.sample_time)):
            raise UserError(f"{where}: design '{name}' must have the bound's actuation, keep_passive and sample rate")
        return name

    def warm_commands(self, study: Study, scenario: Scenario, design: str, loop: ClosedLoop, options: RunOptions,
                      store: LoopStore | None, roads: dict | None) -> np.ndarray | None:
        """The commands of the design's ``warm_start`` on the scenario (``None`` without one)."""
        name = self.warm_design(study, design)
        if name is None:
            return None
        response = study.run(scenario, name, store, roads, options)
        return np.vstack([response[loop.vehicle.signal(site, "command")] for site in loop.sites])

    def run(self, study: Study, scenario: Scenario, design: str, options: RunOptions,
            store: LoopStore | None = None, roads: dict | None = None) -> Response:
        """Solve the bound on ``scenario``'s road and replay it; ``store`` keeps the closed loops of
        the causal design it starts from."""
        spec = study.designs[design]
        bound = spec.controller
        loop = self.loop(study, design, scenario.model)
        time, disturbances, parameters = study.inputs(scenario, loop, roads)
        objective_rows(loop.signal_names, set(loop.sites), bound.problem.objective, str(study.file),
                       f"designs.{design}.objective.")
        self.warm_design(study, design)   # checked now; run only where the solution is not kept
        warm = partial(self.warm_commands, study, scenario, design, loop, options, store, roads)
        limits, compiles = self.limits(study, design, loop), options.compiles(study.compile)
        note = self.longer_record(study, scenario, design, loop, limits, compiles)
        if note:
            say(note)
        solution = solve_cached(loop, time, disturbances, bound.problem.objective, warm, parameters, limits,
                                bound.options, compiles)
        replayed = self.loop(study, design, scenario.model, Playback(solution.commands))
        response = replayed.simulate(time, disturbances, noise=scenario.noise, seed=scenario.seed,
                                     parameters=parameters)
        if solution.status not in CONVERGED:
            response = replace(response, notes=(*response.notes, (
                f"clairvoyant bound: the solver stopped ({solution.status}) after {solution.iterations} iterations "
                f"({solution.seconds:.0f} s): its objective is that of the best sequence found, above the bound by "
                f"how much more iterations (max_iterations) would gain")))
        return response

    @staticmethod
    def longer_record(study: Study, scenario: Scenario, design: str, loop: ClosedLoop, limits, compile: bool
                      ) -> str | None:
        """What a bound on a record longer than the file's own scenario will cost, said before it is solved:
        the file's own record's solve time where its solution is kept in the cache folder, scaled by the
        samples (a bound's iterations each sweep the record), or the ratio alone; ``None`` on the file's
        record or a shorter one."""
        own = study.document.get("scenarios", {}).get(scenario.name, {}).get("duration")
        if not isinstance(own, int | float) or isinstance(own, bool) or not scenario.duration > own * (1 + 1e-9):
            return None
        times = scenario.duration / own
        bound = study.designs[design].controller
        head = (f"design '{design}', scenario '{scenario.name}': the clairvoyant bound over {scenario.duration:g} s, "
                f"{times:.3g} times the file's {own:g} s")
        tail = "; 'simulate --design NAME' runs the designs named without it"
        kept = None
        with contextlib.suppress(OSError, UserError, ValueError):
            time, disturbances, parameters = study.inputs(replace(scenario, duration=float(own)), loop, {})
            key = solution_key(loop, time, disturbances, bound.problem.objective, None, parameters, limits,
                               bound.options, compile)
            with np.load(cache_folder() / f"bound-{key}.npz") as stored:
                kept = float(stored["seconds"])
        if kept is None:
            return f"{head}: expect about {times:.3g} times the solve of the file's own record{tail}"
        expected = kept * times
        said = f"{expected:.0f} s" if expected < 120 else f"{expected / 60:.0f} min"
        return (f"{head}: the file's own took {kept:.0f} s here, so expect about {said} (about as many "
                f"iterations, each over {times:.3g} times the samples){tail}")

    def sine_response(self, study: Study, design: str, scenario: Scenario, frequency: float, road: SineRoad,
                      options: RunOptions, store: LoopStore | None = None) -> Response | None:
        """The bound's steady state on a sine road, a periodic optimum.

        Solved over one period (``P = round(1 / (f T))`` samples; the state at its end equals the
        free state at its start), warm-started from the design's causal ``warm_start`` over its
        last period, and replayed from rest over the benchmark's settling time and window, each
        sample taking the command of its phase in the period, so that the gain is measured as every
        design's. The period rounded to whole samples puts the periodic constraint up to half a
        sample off the road's phase (1 % of the period at 20 Hz and 1 kHz). A bound by single
        shooting has none (``None``): its start state is not a variable.
        """
        bound = study.designs[design].controller
        if bound.options.shooting != "multiple":   # the periodic optimum's start state is a variable
            return None
        loop = self.loop(study, design, scenario.model)
        time, disturbances = road(loop)
        samples = max(2, int(round(1.0 / (frequency * loop.sample_time))))
        one = {name: values[: samples + 1] for name, values in disturbances.items()}
        warm = None
        if bound.warm_start is not None:
            causal = study.closed_loop(bound.warm_start, scenario.model, store, options=options)
            response = causal.simulate(time, disturbances)
            start = (int((len(time) - 1) // samples) - 1) * samples
            warm = np.vstack([response[loop.vehicle.signal(site, "command")][start: start + samples]
                              for site in loop.sites])
        solution = solve_bound(loop, time[: samples + 1], one, bound.problem.objective, warm,
                               limits=self.limits(study, design, loop),
                               options=BoundOptions(max_iterations=bound.options.max_iterations,
                                                    smoothing=bound.options.smoothing),
                               periodic=True)
        phase = np.mod(time[:-1], 1.0 / frequency) / loop.sample_time
        commands = solution.commands[:, np.clip(np.round(phase).astype(int), 0, samples - 1)]
        return self.loop(study, design, scenario.model, Playback(commands)).simulate(time, disturbances)


@dataclass(frozen=True)
class Preview:
    """A preview design's table (module docstring): the bound's problem, the road seen ahead, the preview
    sensor's noise, the terminal cost and the solver's options (``shooting = "ddp"``).

    Parameters
    ----------
    problem : BoundProblem
        The objective and an ideal actuator's ``force_max``.
    preview : float
        s of road seen ahead (:func:`~mrcontrol.bound.preview.preview_steps`).
    preview_noise : float
        m rms: the preview sensor's white noise (:func:`~mrcontrol.bound.preview.previewed_road`).
    terminal : str
        ``none`` or ``riccati`` (:func:`~mrcontrol.bound.preview.riccati_terminal`).
    options : BoundOptions
        The solver's, ``max_iterations`` per controller sample.
    """

    problem: BoundProblem
    preview: float
    preview_noise: float = 0.0
    terminal: str = "none"
    options: BoundOptions = field(default_factory=lambda: BoundOptions(shooting="ddp"))
    #: its kind's name in a design file
    name: ClassVar[str] = "preview"
    #: the values of ``terminal``
    TERMINALS: ClassVar[tuple[str, ...]] = ("none", "riccati")

    @classmethod
    def from_section(cls, section) -> Preview:
        """Read a design table (module docstring)."""
        problem = BoundProblem.from_section(section)
        preview = section.nonnegative("preview", "s")
        noise = section.nonnegative("preview_noise", "m", 0.0)
        terminal = section.string("terminal", "none", choices=cls.TERMINALS)
        for key in ("window", "overlap", "hessian", "shooting", "warm_start"):
            if key in section:
                raise section.error(key, "no such key in a preview design (one horizon at a time, by "
                                         "box-constrained iLQR from the lowest commands)")
        return cls(problem, preview, noise, terminal, BoundOptions.from_section(section, shooting="ddp"))


class PreviewRunner:
    """A preview law: the receding horizon run on each scenario's road as previewed, then replayed
    (module docstring)."""

    is_bound = False
    is_law = False

    def accepts(self, controller: object) -> bool:
        return isinstance(controller, Preview)

    def requires(self, design: Design) -> tuple[str, ...]:
        return ()

    def run(self, study: Study, scenario: Scenario, design: str, options: RunOptions,
            store: LoopStore | None = None, roads: dict | None = None) -> Response:
        """Run the receding horizon on ``scenario``'s road (its reading noisy by ``preview_noise``, seeded
        by the scenario's seed) and replay its commands through the evaluator."""
        law = study.designs[design].controller
        loop = BOUND.loop(study, design, scenario.model)
        time, disturbances, parameters = study.inputs(scenario, loop, roads)
        objective_rows(loop.signal_names, set(loop.sites), law.problem.objective, str(study.file),
                       f"designs.{design}.objective.")
        previewed = previewed_road(loop, time, disturbances, law.preview_noise, scenario.speed, scenario.seed)
        run = preview_cached(loop, time, disturbances, previewed, law.problem.objective, None, parameters,
                             BOUND.limits(study, design, loop), law.options, law.preview, law.terminal == "riccati",
                             options.compiles(study.compile))
        replayed = BOUND.loop(study, design, scenario.model, Playback(run.commands))
        return replayed.simulate(time, disturbances, noise=scenario.noise, seed=scenario.seed, parameters=parameters)

    def sine_response(self, study: Study, design: str, scenario: Scenario, frequency: float, road: SineRoad,
                      options: RunOptions, store: LoopStore | None = None) -> Response | None:
        """None: a receding horizon has no periodic steady state to measure."""
        return None


#: the runner of causal laws, of clairvoyant bounds and of preview laws
CAUSAL = CausalRunner()
BOUND = BoundRunner()
PREVIEW = PreviewRunner()
