"""The closed-loop evaluator: vehicle, dampers, sampled controller and disturbance in one CasADi step.

One step of the closed loop covers one controller sample ``T``:

1. the controller reads its measurements (taken just before the sample, with the
   command held since the previous one, plus measurement noise) and sets the
   command, saturated to each damper's range;
2. the signals are recorded at the sample time (after the update, so that the
   recorded command, damper force and accelerations agree);
3. the linear vehicle (about its static equilibrium, which carries each damper's
   force at rest, ``Damper.static_force``: the recorded ``damper_force`` is the force
   about that preload) and the damper states are advanced by ``substeps`` fixed
   RK4 sub-steps with the command held and the disturbance (road, road velocity,
   external forces) interpolated linearly between samples.

The step is one CasADi function, mapped over the horizon with ``mapaccum``; the
vehicle's matrices enter as inputs, so that one built loop serves every road,
seed, noise and perturbed vehicle of a design. ``compile=True`` (the default where a C
compiler is found) generates C for it, compiles it once and keeps it in the on-disk cache
of :mod:`mrcontrol.compiled`; ``compile=False`` runs the same arithmetic on CasADi's
virtual machine.

Examples
--------
A passive quarter car over a half-sine bump:

>>> import numpy as np
>>> from mrcontrol.vehicles import load_vehicle
>>> loop = ClosedLoop(load_vehicle("models/sosthene2018_quarter.toml"), sample_time=1e-3)
>>> time = loop.time_grid(1.0)
>>> road = np.where((time > 0.1) & (time < 0.125), 0.05 * np.sin(np.pi * (time - 0.1) / 0.025), 0.0)
>>> response = loop.simulate(time, {"road": road})
>>> round(float(abs(response["body_displacement"]).max()), 4)  # m
0.006
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from . import compiled
from .controllers.base import BuildContext, ControlLaw, Controller
from .controllers.skyhook import Passive
from .errors import UserError
from .limits import MEMORY_ENV, memory_budget  # noqa: F401 - the one budget, re-exported
from .response import Response
from .substeps import (  # noqa: F401 - the sub-step rules, re-exported
    ASSUMED_STROKE_VELOCITY, RK4_STABILITY, STABLE_RATE_STEP, SUBSTEP_GROWTH, SUBSTEP_TRIES, UNSTABLE_SAMPLES,
    default_substeps, needed_substeps, rate_checks, rates_along)
from .vehicles import Vehicle


#: up to this many RK4 sub-steps the step is written out rather than looped: the benchmark's
#: 5 sub-steps 6.6 -> 5.2 ms a 10-s run compiled; more would grow the code and the compile time
#: with the sub-steps (a flexible half car at 10 sub-steps: 7 s to compile written out, 1 s looped)
UNROLLED_SUBSTEPS = 8

#: bytes a run holds per recorded signal and sample, an estimate: four doubles (the recorded
#: array, the response's signals, the indices' and the report's work arrays)
BYTES_PER_SIGNAL_SAMPLE = 32
#: most RK4 sub-steps a sample: beyond, the model is not physical (a vanishing mass) or the
#: run would take hours (the project's designs need at most 20)
MAX_SUBSTEPS = 10_000
#: where a run starts (ClosedLoop's ``start``)
STARTS = ("equilibrium", "zero")

#: samples per call of the built loop (longer runs chain calls, carrying the state)
CHUNK = 2000


def _padded(values: np.ndarray, count: int) -> np.ndarray:
    """``values`` (samples along the last axis) with the last sample repeated ``count`` times."""
    values = np.asarray(values, float)
    if count <= 0:
        return values
    last = values[..., -1:] if values.shape[-1] else np.zeros(values.shape[:-1] + (1,))
    return np.concatenate([values, np.repeat(last, count, axis=-1)], axis=-1)


def _sparsity(mask: np.ndarray) -> ca.Sparsity:
    """The CasADi sparsity of the true entries of ``mask`` (non-zeros in column-major order)."""
    rows, columns = np.nonzero(mask)
    return ca.Sparsity.triplet(mask.shape[0], mask.shape[1], rows.tolist(), columns.tolist())


def _derivative_names(names) -> dict[str, str]:
    """Pairs (signal, its derivative) the model gives by name: ``x_displacement`` and
    ``x_velocity``, ``x_velocity`` and ``x_acceleration``, ``x_deflection`` and ``x_velocity``
    (a suspension's or a mount's stroke), ``pitch`` and ``pitch_rate``, ``pitch_rate`` and
    ``pitch_acceleration``."""
    names = set(names)
    pairs = {}
    for name in names:
        for position, rate in (("_displacement", "_velocity"), ("_velocity", "_acceleration"),
                               ("_deflection", "_velocity")):
            if name.endswith(position):
                other = name[: -len(position)] + rate
                if other in names:
                    pairs[name] = other
        if name in ("pitch", "roll") and f"{name}_rate" in names:
            pairs[name] = f"{name}_rate"
        if name.endswith("_rate") and name[:-5] + "_acceleration" in names:
            pairs[name] = name[:-5] + "_acceleration"
    return pairs


class ClosedLoop:
    """A vehicle with its dampers, actuators and controller, ready to simulate.

    Parameters
    ----------
    vehicle : Vehicle
        The vehicle model.
    dampers : dict, optional
        Site (corner or actuated mount) -> MR damper model. A corner's passive damper is
        removed where an MR damper sits.
    actuators : tuple of str, optional
        Sites with an ideal force actuator (the "active" variants); their passive damper stays.
    controller : Controller, optional
        Default: :class:`~mrcontrol.controllers.skyhook.Passive` (MR dampers at their lowest command).
    force_map : str
        How the controller's desired forces become commands: "clipped", "inverse" or "active".
    sample_time : float
        The controller's sample time, s; also the spacing of the recorded signals.
    substeps : int, optional
        RK4 sub-steps per sample. Default: enough for the fastest element (the damper's
        internal dynamics over its working range, ``Damper.fastest_rate``, or the vehicle's
        fastest mode) to have ``rate * h <= 2.5``, inside RK4's stability limit of 2.78 on
        the negative real axis; the tests check that halving the sub-step changes the
        indices by less than 0.1 % and that a tight solve_ivp agrees within 0.5 %.
    compile : bool, optional
        Generate C code for the loop and compile it, kept in the on-disk cache of
        :mod:`mrcontrol.compiled` (faster; the first build of a loop compiles). Default
        :func:`mrcontrol.compiled.default_compile`: compiled when a C compiler is found.
    design_vehicle : Vehicle, optional
        The model the controller is designed on (seed 001 designs on the rigid body and
        drives the flexible one); default ``vehicle``.
    keep_passive : bool
        Whether the corners of ``actuators`` keep their passive dampers (the default: the
        actuator adds its force) or lose them (the actuator is the whole suspension force).
        MR dampers always replace the passive ones.
    start : {"equilibrium", "zero"}
        ``"equilibrium"``: the run starts at rest in the static equilibrium that carries each
        damper's force at rest (its accumulator preload); ``"zero"``: at rest where the
        springs alone carry the weight, the dampers' preload unbalanced, as on a test rig or
        in a simulation from rest (the recorded ``damper_force`` is then the whole force).
    """

    #: the continuous-time equations, built once by :meth:`equations`
    _equations: tuple[ca.Function, ca.Function]

    def __init__(self, vehicle: Vehicle, dampers: dict | None = None, actuators: tuple[str, ...] = (),
                 controller: Controller | None = None, force_map: str = "clipped",
                 sample_time: float = 1e-3, substeps: int | None = None, compile: bool | None = None,
                 design_vehicle: Vehicle | None = None, keep_passive: bool = True, start: str = "equilibrium"):
        self.vehicle = vehicle
        self.dampers = dict(dampers or {})
        sites = vehicle.actuator_sites()
        for site in list(self.dampers) + list(actuators):
            if site not in sites:
                raise UserError(f"no corner or actuated mount named '{site}'; sites: {', '.join(sites)}")
        self.sites = {site: sites[site]
                      for site in list(self.dampers) + [a for a in actuators if a not in self.dampers]}
        self.actuator_models = {site: self.dampers.get(site) for site in self.sites}
        replaced = list(self.dampers) + ([] if keep_passive else list(actuators))
        removed = tuple(dict.fromkeys(site for site in replaced if site in vehicle.corner_names))
        self.plant = vehicle.plant(removed_dampers=removed)
        self.removed_dampers = removed
        self.sample_time = float(sample_time)
        if not self.sample_time > 0:
            raise UserError(f"sample_time must be positive, got {sample_time}")
        self.compile = compiled.default_compile() if compile is None else bool(compile)
        if start not in STARTS:
            raise UserError(f"start: expected one of {', '.join(STARTS)}, got {start!r}")
        self.start = start

        inputs = list(self.plant.input_labels)
        self.force_inputs = [inputs.index(force) for force, _, _ in self.sites.values()]
        self.disturbances = tuple(name for i, name in enumerate(inputs) if i not in self.force_inputs)
        outputs = list(self.plant.output_labels)
        extra = []
        for site, model in self.actuator_models.items():
            extra += [vehicle.signal(site, "damper_force"), vehicle.signal(site, "command")]
            if model is not None:
                extra += [vehicle.signal(site, f"damper_{name}") for name in model.state_names]
        # a corner without an MR damper or actuator records its passive damper's force as its
        # damper_force, so that damper forces compare across every design of a study
        self._passive_forces = [outputs.index(vehicle.signal(corner, "passive_force"))
                                for corner in vehicle.corner_names if corner not in self.sites]
        extra += [vehicle.signal(corner, "damper_force") for corner in vehicle.corner_names if corner not in self.sites]
        # the disturbances too (road displacement and velocity at each wheel, external
        # forces): the designs that assume the road known (seed 001's LQG) measure them
        self.signal_names = tuple(outputs + extra + list(self.disturbances))

        context = BuildContext(self.plant, self.actuator_models, force_map, self.sample_time,
                               self.signal_names, corner_signal=vehicle.signal, vehicle=vehicle,
                               design_vehicle=design_vehicle, removed_dampers=removed)
        self.law: ControlLaw = (controller or Passive()).build(context)
        if self.law.function.is_a("MXFunction"):   # it calls Python (a solver's callback): no C code
            if compile:
                raise UserError("this controller calls a solver from Python (solver = 'osqp'): its loop cannot be "
                                "compiled; build it with compile = false")
            self.compile = False
        # what the law asked of each damper before its force map (Stutz & Rochinha's Fig. 12)
        self.signal_names += tuple(vehicle.signal(site, "desired_force") for site in self.law.desired_sites)
        self._derivatives = _derivative_names(self.signal_names)
        #: whether the sub-step was given (else it follows what each run reaches)
        self.fixed_substeps = substeps is not None
        if substeps is not None and (isinstance(substeps, bool) or int(substeps) != substeps or substeps < 1):
            raise UserError(f"substeps must be a whole number >= 1, got {substeps}")
        self.substeps = int(substeps) if substeps is not None else self._default_substeps()
        if self.substeps > MAX_SUBSTEPS:
            raise UserError(f"{vehicle.parameters.file or 'the vehicle'}: {self.substeps:.3g} RK4 sub-steps a sample "
                            f"at {1 / self.sample_time:g} Hz, more than {MAX_SUBSTEPS}: "
                            + ("lower substeps" if self.fixed_substeps else
                               "the fastest element is too fast (a mass or inertia too small, or a stiffness or "
                               "damping too large); expected physical values in SI units"))
        self._steps: dict[int, ca.Function] = {}
        self._substep_functions: dict[int, ca.Function] = {}
        self._built: dict[tuple[int, int], ca.Function] = {}
        self._buffers: dict[tuple[int, int], tuple] = {}
        self._rate_checks = self._trajectory_rates()
        # each damper's rate bound at every sample, recorded beside the signals (rates_along)
        self.signal_names += tuple(self.vehicle.signal(site, "damper_rate_bound") for site, *_ in self._rate_checks)

    # -- sizes ----------------------------------------------------------------
    # -- sub-steps (mrcontrol.substeps) ---------------------------------------------
    def _default_substeps(self) -> int:
        return default_substeps(self)

    def _trajectory_rates(self) -> list[tuple[str, ca.Function, ca.Function, list[int]]]:
        return rate_checks(self)

    def rates_along(self, recorded: np.ndarray, floor: float = 0.0) -> np.ndarray:
        """The fastest damper dynamics (1/s) at each recorded sample (:func:`mrcontrol.substeps.rates_along`)."""
        return rates_along(self, recorded, floor)

    def _needed(self, block: np.ndarray, count: int) -> tuple[int, bool, str]:
        return needed_substeps(self, block, count)

    def time_grid(self, duration: float) -> np.ndarray:
        """The sample times of a run of ``duration`` seconds.

        Checked before anything is allocated: a finite positive duration of at least one
        sample, whose run (its signals, inputs and road, about :data:`BYTES_PER_SIGNAL_SAMPLE`
        bytes per signal and sample) fits in :func:`memory_budget`.
        """
        if not (math.isfinite(duration) and duration > 0):
            raise UserError(f"duration must be a positive number of seconds, got {duration}")
        samples = duration / self.sample_time
        if samples < 0.5:
            raise UserError(f"duration {duration:g} s is shorter than one sample ({self.sample_time:g} s)")
        size = (samples + 1) * (len(self.signal_names) + 3 * len(self.disturbances)) * BYTES_PER_SIGNAL_SAMPLE
        if size > memory_budget():
            raise UserError(f"duration {duration:g} s at {1 / self.sample_time:g} Hz would hold about "
                            f"{size / 1e9:.3g} GB of signals, more than the budget of {memory_budget() / 1e9:.3g} GB "
                            f"(${MEMORY_ENV}, bytes; default half the machine's memory)")
        return np.arange(int(round(samples)) + 1) * self.sample_time

    def _pattern(self) -> list[np.ndarray]:
        """Where the parameters sit: the non-zeros of the acceleration rows of ``A`` and of
        ``B``, ``C``, ``D`` (the kinematic rows ``q' = v`` are structure, not parameters)."""
        half = self.plant.nstates // 2
        a, b, c, d = (np.asarray(m, float) for m in (self.plant.A, self.plant.B, self.plant.C, self.plant.D))
        return [a[half:] != 0, b[half:] != 0, c != 0, d != 0]

    def parameters(self, vehicle: Vehicle | None = None) -> np.ndarray:
        """The matrices of ``vehicle`` (default: this one), as the loop's parameter input.

        A perturbed vehicle must keep the nominal one's structure (the same connections):
        its non-zero entries must sit where the nominal ones do.
        """
        plant = self.plant if vehicle is None else vehicle.plant(removed_dampers=self.removed_dampers)
        half = plant.nstates // 2
        matrices = [np.asarray(m, float) for m in (plant.A[half:], plant.B[half:], plant.C, plant.D)]
        pattern = self._pattern()
        if vehicle is not None:
            top = np.asarray(plant.A[:half]) - np.asarray(self.plant.A[:half])
            if (matrices[0].shape != pattern[0].shape or np.any(top != 0)
                    or any(np.any(m[~mask] != 0) for m, mask in zip(matrices, pattern))):
                raise UserError("a perturbed vehicle must have the nominal vehicle's structure")
        return np.concatenate([m.T[mask.T] for m, mask in zip(matrices, pattern)])

    # -- the equations -----------------------------------------------------------
    def equations(self) -> tuple[ca.Function, ca.Function]:
        """The continuous-time closed loop with the command held, as two CasADi functions.

        ``rates(state, command, disturbance, parameters) -> d state / dt`` and
        ``signals(state, command, disturbance, parameters) -> recorded signals``, where
        ``state`` is the vehicle's state followed by every damper's internal state.
        """
        if hasattr(self, "_equations"):
            return self._equations
        plant = self.plant
        n, n_in = plant.nstates, plant.ninputs
        pattern = self._pattern()
        counts = [int(mask.sum()) for mask in pattern]
        parameters = ca.SX.sym("parameters", sum(counts))
        pieces = ca.vertsplit(parameters, list(np.cumsum([0] + counts)))
        acceleration_rows, b, c, d = (
            ca.SX(_sparsity(mask), piece) for mask, piece in zip(pattern, pieces))
        a = ca.vertcat(ca.DM(np.asarray(plant.A[: n // 2], float)), acceleration_rows)
        b = ca.vertcat(ca.SX(n // 2, n_in), b)
        outputs = list(plant.output_labels)
        stroke_rows = [outputs.index(stroke) for _, stroke, _ in self.sites.values()]
        velocity_rows = [outputs.index(velocity) for _, _, velocity in self.sites.values()]
        models = list(self.actuator_models.values())
        damper_sizes = [0 if m is None else len(m.state_names) for m in models]
        # the vehicle's static equilibrium carries each damper's force at rest (the gas
        # accumulator's preload of the Bouc-Wen models): the plant sees the force about it
        static_forces = [0.0 if m is None or self.start == "zero" else float(m.static_force()) for m in models]
        disturbance_index = [list(plant.input_labels).index(name) for name in self.disturbances]

        state = ca.SX.sym("state", n + sum(damper_sizes))
        command = ca.SX.sym("command", len(models))
        disturbance = ca.SX.sym("disturbance", len(disturbance_index))
        x = state[:n]
        strokes = ca.mtimes(c[stroke_rows, :], x)
        velocities = ca.mtimes(c[velocity_rows, :], x)
        damper_rates: list[ca.SX] = []
        tensions: list[ca.SX] = []
        damper_states: list[ca.SX] = []
        offset = n
        for i, model in enumerate(models):
            if model is None:  # an ideal actuator: the command is the force on the body
                tensions.append(-command[i])
                damper_states.append([])
                continue
            own = state[offset: offset + damper_sizes[i]]
            offset += damper_sizes[i]
            rate, force = model.equations(own, strokes[i], velocities[i], command[i])
            damper_rates.append(rate)
            tensions.append(force - static_forces[i])
            damper_states.append(ca.vertsplit(own))
        u = [None] * n_in
        for i, index in enumerate(self.force_inputs):
            u[index] = -tensions[i]
        for i, index in enumerate(disturbance_index):
            u[index] = disturbance[i]
        u = ca.vertcat(*u)
        rates = ca.vertcat(ca.mtimes(a, x) + ca.mtimes(b, u), *damper_rates)
        extra = []
        for i in range(len(models)):
            extra += [tensions[i], command[i], *damper_states[i]]
        outputs = ca.mtimes(c, x) + ca.mtimes(d, u)
        extra += [outputs[row] for row in self._passive_forces]
        # dense: a structurally zero signal (a removed damper's force) still takes its row
        signals = ca.densify(ca.vertcat(outputs, *extra, disturbance))
        arguments = [state, command, disturbance, parameters]
        names = ["state", "command", "disturbance", "parameters"]
        self._equations = (ca.Function("rates", arguments, [rates], names, ["rates"]),
                           ca.Function("signals", arguments, [signals], names, ["signals"]))
        return self._equations

    def _limits(self) -> tuple[np.ndarray, np.ndarray]:
        models = self.actuator_models.values()
        low = np.array([m.command_range[0] if m is not None else -np.inf for m in models])
        high = np.array([m.command_range[1] if m is not None else np.inf for m in models])
        return low, high

    def substep(self, substeps: int) -> ca.Function:
        """One of ``substeps`` RK4 sub-steps of a sample, the command held and the disturbance
        linear in time: ``(state, command, disturbance_now, disturbance_next, start,
        parameters) -> state``, where ``start`` is the sub-step's start as a fraction of the
        sample (``k / substeps``). The evaluator's step loops it with ``mapaccum``; called on
        symbols or numbers it integrates the same way anywhere else (:meth:`advance`)."""
        if substeps in self._substep_functions:
            return self._substep_functions[substeps]
        rates, _ = self.equations()
        n_state, n_act = rates.size1_in(0), rates.size1_in(1)
        state, held = ca.SX.sym("state", n_state), ca.SX.sym("command", n_act)
        disturbance_now = ca.SX.sym("disturbance_now", rates.size1_in(2))
        disturbance_next = ca.SX.sym("disturbance_next", rates.size1_in(2))
        start, parameters = ca.SX.sym("start"), ca.SX.sym("parameters", rates.size1_in(3))
        h = self.sample_time / substeps

        def at(fraction):
            return disturbance_now + (disturbance_next - disturbance_now) * (start + fraction / substeps)

        k1 = rates(state, held, at(0.0), parameters)
        k2 = rates(state + h / 2 * k1, held, at(0.5), parameters)
        k3 = rates(state + h / 2 * k2, held, at(0.5), parameters)
        k4 = rates(state + h * k3, held, at(1.0), parameters)
        self._substep_functions[substeps] = ca.Function(
            "rk4_substep", [state, held, disturbance_now, disturbance_next, start, parameters],
            [state + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)],
            ["state", "command", "disturbance_now", "disturbance_next", "start", "parameters"], ["next_state"],
            {"cse": True})
        return self._substep_functions[substeps]

    def advance(self, state, command, disturbance_now, disturbance_next, parameters, substeps: int | None = None):
        """The state one sample later: ``substeps`` (default :attr:`substeps`) RK4 sub-steps
        (:meth:`substep`) with ``command`` held and the disturbance linear from
        ``disturbance_now`` to ``disturbance_next``; on CasADi symbols (SX or MX) or numbers."""
        substeps = substeps or self.substeps
        step = self.substep(substeps)
        for k in range(substeps):
            state = step(state, command, disturbance_now, disturbance_next, k / substeps, parameters)
        return state

    def _step(self, substeps: int) -> ca.Function:
        """One controller sample: measure, update the command, record, integrate (RK4).

        Two CasADi functions of SX operations, each with common subexpressions evaluated
        once ("cse": the law and its recorded desired forces, the signals before and
        after the command, the stages of RK4): the sample (measure, command, record) and
        one RK4 sub-step, looped ``substeps`` times by ``mapaccum``, so that the code (and
        the compile time) does not grow with the number of sub-steps; up to
        :data:`UNROLLED_SUBSTEPS` the loop is written out (expanded to SX), which runs faster.
        """
        rates, signals = self.equations()
        law = self.law
        # a law that calls Python (a solver's CasADi callback) is an MX function: the sample
        # is then built with MX symbols (it evaluates the callback once per sample; no C code)
        kind = ca.MX if law.function.is_a("MXFunction") else ca.SX
        n_state = rates.size1_in(0)
        n_law, n_act = len(law.initial_state), rates.size1_in(1)
        n_disturbance, n_parameters = rates.size1_in(2), rates.size1_in(3)
        loop_state = kind.sym("loop_state", n_state + n_law + n_act)
        state, law_state, held = ca.vertsplit(loop_state, [0, n_state, n_state + n_law, n_state + n_law + n_act])
        disturbance_now = kind.sym("disturbance_now", n_disturbance)
        time = kind.sym("time")
        noise = kind.sym("noise", len(law.measurements))
        parameters = kind.sym("parameters", n_parameters)

        before = signals(state, held, disturbance_now, parameters)
        measured = ca.vertcat(*[before[self.signal_names.index(name)] for name in law.measurements]) + noise
        next_law_state, command = law.function(law_state, measured, time)
        low, high = self._limits()
        command = ca.fmin(ca.fmax(command, ca.DM(low)), ca.DM(high)) if n_act else kind(0, 1)
        recorded = signals(state, command, disturbance_now, parameters)
        if law.desired is not None:
            recorded = ca.vertcat(recorded, law.desired(law_state, measured, time))
        recorded = ca.vertcat(recorded, *[bound(recorded[rows]) for _, _, bound, rows in self._rate_checks])
        # dense: the loop's buffers hold every signal of every sample, structural zeros too
        sample = ca.Function("sample", [loop_state, disturbance_now, time, noise, parameters],
                             [ca.densify(next_law_state), ca.densify(command), ca.densify(recorded)], {"cse": True})

        integrate = self.substep(substeps).mapaccum("rk4", substeps)

        arguments = [ca.MX.sym("state", n_state + n_law + n_act), ca.MX.sym("disturbance_now", n_disturbance),
                     ca.MX.sym("disturbance_next", n_disturbance), ca.MX.sym("time"),
                     ca.MX.sym("noise", len(law.measurements)), ca.MX.sym("parameters", n_parameters)]
        loop, now, following, _, _, values = arguments
        next_law, command, recorded = sample(*[arguments[i] for i in (0, 1, 3, 4, 5)])
        states = integrate(loop[:n_state], ca.repmat(command, 1, substeps), ca.repmat(now, 1, substeps),
                           ca.repmat(following, 1, substeps), ca.DM(np.arange(substeps) / substeps).T,
                           ca.repmat(values, 1, substeps))
        step = ca.Function("closed_loop_step", arguments, [ca.vertcat(states[:, -1], next_law, command), recorded],
                           ["state", "disturbance_now", "disturbance_next", "time", "noise", "parameters"],
                           ["next_state", "signals"])
        if kind is ca.SX and substeps <= UNROLLED_SUBSTEPS:
            # a few sub-steps run faster written out (SX, common subexpressions once) than looped
            return step.expand("closed_loop_step", {"cse": True})
        return step

    def function(self, steps: int, substeps: int | None = None) -> ca.Function:
        """The loop over ``steps`` samples with ``substeps`` (default :attr:`substeps`) RK4
        sub-steps each, built once per length, then reused: ``(state, disturbance_now,
        disturbance_next, time, noise, parameters) -> (states, signals)`` with one column per
        sample, but the start state and the parameters, one column for the whole chunk.

        A compiled loop is built for :data:`CHUNK` samples only (and compiled once, or
        loaded from the cache); :meth:`simulate` runs a shorter final chunk through it
        and keeps the samples it asked for.
        """
        substeps = substeps or self.substeps
        if self.compile:
            steps = CHUNK
        if (substeps, steps) not in self._built:
            if substeps not in self._steps:
                self._steps[substeps] = self._step(substeps)
            step = self._steps[substeps]
            mapped = step.mapaccum("closed_loop_samples", steps)
            arguments = [ca.MX.sym(step.name_in(i), step.size1_in(i), 1 if i in (0, 5) else steps) for i in range(6)]
            # the parameters are the same at every sample: repeated inside, not handed over per sample
            loop = ca.Function("closed_loop", arguments,
                               mapped(*arguments[:5], ca.repmat(arguments[5], 1, steps)),
                               [step.name_in(i) for i in range(6)], ["states", "signals"])
            self._built[(substeps, steps)] = compiled.compiled(loop) if self.compile else loop
        return self._built[(substeps, steps)]

    def _buffer(self, steps: int, substeps: int):
        """The function buffer of :meth:`function` (made once: making one costs a millisecond)."""
        key = (substeps, self.function(steps, substeps).size2_in(3))
        if key not in self._buffers:
            self._buffers[key] = self.function(steps, substeps).buffer()
        return self._buffers[key]

    def _chunk(self, state, inputs, values, recorded, start: int, length: int, substeps: int) -> np.ndarray:
        """Run the samples ``start .. start + length`` from ``state`` with ``substeps``: their signals
        are written into ``recorded`` in place; returns the state after each sample."""
        buffer, evaluate = self._buffer(length, substeps)
        states = np.empty((len(state), length), order="F")
        buffer.set_arg(0, state.data)
        for index, part in enumerate(inputs, start=1):
            block = part[:, start: start + length]
            buffer.set_arg(index, block.ravel(order="F").data if block.size else block.data)
        buffer.set_arg(5, values.data)
        buffer.set_res(0, states.ravel(order="F").data)  # views of F-ordered arrays: written in place
        buffer.set_res(1, recorded[:, start: start + length].ravel(order="F").data)
        evaluate()
        return states

    def initial_state(self) -> np.ndarray:
        """Vehicle at rest in its static equilibrium, dampers at their initial state, commands low."""
        parts = [np.zeros(self.plant.nstates)]
        parts += [m.initial_state() for m in self.actuator_models.values() if m is not None]
        parts.append(np.asarray(self.law.initial_state, float))
        parts.append(np.array([m.command_range[0] if m is not None else 0.0 for m in self.actuator_models.values()]))
        return np.concatenate([np.ravel(p) for p in parts])

    # -- running ----------------------------------------------------------------
    def _inputs(self, time, disturbances, noise, seed) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        time = np.asarray(time, float)
        steps = len(time) - 1
        if steps < 1:
            raise UserError("a run needs at least two samples")
        if not np.allclose(np.diff(time), self.sample_time, rtol=1e-6, atol=0):
            raise UserError(f"the time grid must be uniform at the sample time {self.sample_time} s")
        disturbances = dict(disturbances or {})
        unknown = set(disturbances) - set(self.disturbances)
        if unknown:
            raise UserError(f"no disturbance input named {sorted(unknown)}; inputs: {', '.join(self.disturbances)}")
        table = np.zeros((len(self.disturbances), len(time)))
        for i, name in enumerate(self.disturbances):
            if name in disturbances:
                table[i] = np.broadcast_to(np.asarray(disturbances[name], float), time.shape)
        measurements = len(self.law.measurements)
        if noise is None or np.isscalar(noise):
            level = 0.0 if noise is None else float(np.asarray(noise))
            noise = (np.random.default_rng(seed).standard_normal((measurements, steps)) * level
                     if level else np.zeros((measurements, steps)))
        return time, table, np.asarray(noise, float)[:, :steps]

    def _response(self, time, recorded, substeps: int | None = None, notes: tuple[str, ...] = ()) -> Response:
        substeps = substeps or self.substeps
        recorded = np.asarray(recorded)
        bad = ~np.isfinite(recorded)
        if bad.any():
            column = int(np.argmax(bad.any(axis=0)))  # the first sample with a non-finite signal
            row = int(np.argmax(bad[:, column]))
            raise UserError(
                f"the simulation diverged at t = {time[column]:.4f} s ({self.signal_names[row]} is not finite) "
                f"with {substeps} RK4 sub-step(s) of {self.sample_time / substeps:.3g} s: "
                "the parameters, the gains or the sub-step are out of the range this loop can integrate")
        recorded = np.ascontiguousarray(recorded)  # each signal's samples side by side in memory
        signals = {name: recorded[i] for i, name in enumerate(self.signal_names)}
        return Response(time[:-1].copy(), signals, self._derivatives, substeps, tuple(notes))

    def _run_checked(self, table, time, noise, parameters) -> Response:
        """Run chunk by chunk (:data:`CHUNK` samples); where the sub-step is the default and a
        chunk calls for more sub-steps (:meth:`_needed`), that chunk is run again, from the same
        state, with the sub-step that keeps ``rate * h`` within :data:`STABLE_RATE_STEP`.

        The chunks' inputs and signals are arrays of the whole run, column-major: each chunk's
        columns are one block of memory that CasADi's function buffer reads or writes in place
        (no conversion through DM, which would cost more than the simulation itself).
        """
        steps = len(time) - 1
        # a compiled loop has one length: the last chunk's padding is computed and dropped
        lengths = [CHUNK if self.compile else min(CHUNK, steps - start) for start in range(0, steps, CHUNK)]
        pad = sum(lengths) - steps
        inputs = [np.asfortranarray(_padded(part, pad)) for part in
                  (table[:, :steps], table[:, 1: steps + 1], time[:steps].reshape(1, -1), noise[:, :steps])]
        values = np.ascontiguousarray(np.ravel(parameters), dtype=float)
        recorded = np.empty((len(self.signal_names), sum(lengths)), order="F")
        state, start, used, reruns, said = np.array(self.initial_state(), float), 0, self.substeps, [], []
        for length in lengths:
            real = min(length, steps - start)
            substeps = self.substeps  # the sub-steps of the chunk's last run
            for attempt in range(SUBSTEP_TRIES):
                states = self._chunk(state, inputs, values, recorded, start, length, substeps)
                needed, diverged, why = self._needed(recorded[:, start: start + real], substeps)
                if needed <= substeps:
                    break
                if self.fixed_substeps or attempt == SUBSTEP_TRIES - 1:  # run as asked, or given up: say so
                    if not diverged:
                        said.append(f"from t = {time[start]:.4g} s {why} with {substeps} RK4 sub-step(s) "
                                    + ("set for this design" if self.fixed_substeps else
                                       f"after {SUBSTEP_TRIES} runs") + f"; {needed} would hold it")
                    break
                reruns.append((time[start], substeps, needed, why))
                substeps = needed
            state = np.array(states[:, real - 1])  # mapaccum gives the state after every sample
            used = max(used, substeps)
            start += length
        notes = said[:1] + ([f"{len(said)} stretches of {CHUNK} samples did so"] if len(said) > 1 else [])
        if reruns:
            first = reruns[0]
            notes.append(f"{len({t for t, *_ in reruns})} of {len(lengths)} stretches of {CHUNK} samples were run "
                         f"again with more RK4 sub-steps (up to {used}); the first, from t = {first[0]:.4g} s, "
                         f"because at {first[1]} {first[3]}")
        return self._response(time, recorded[:, :steps], used, tuple(notes))

    def simulate(self, time: np.ndarray, disturbances: dict[str, np.ndarray] | None = None,
                 noise: np.ndarray | float | None = None, seed: int = 0,
                 parameters: np.ndarray | None = None) -> Response:
        """Run the loop over ``time`` (from :meth:`time_grid`).

        Parameters
        ----------
        time : ndarray
            Sample times, uniform at :attr:`sample_time`, from 0.
        disturbances : dict of str to ndarray
            Plant inputs other than the actuators by name (``front_road``,
            ``front_road_velocity``, ``engine_force``...), sampled on ``time``; absent ones are 0.
        noise : float or ndarray, optional
            Measurement noise: a standard deviation for every measurement (white, Gaussian,
            drawn from ``seed``), or an array ``(n_measurements, len(time) - 1)``.
        seed : int
            Seed of the noise.
        parameters : ndarray, optional
            The loop's parameters (:meth:`parameters` of a perturbed vehicle).

        Returns
        -------
        Response
            The signals at every sample but the last.
        """
        time, table, noise = self._inputs(time, disturbances, noise, seed)
        parameters = self.parameters() if parameters is None else parameters
        return self._run_checked(table, time, noise, parameters)

    def simulate_reference(self, time: np.ndarray, disturbances: dict[str, np.ndarray] | None = None,
                           noise: np.ndarray | float | None = None, seed: int = 0,
                           method: str = "LSODA", rtol: float = 1e-9, atol: float = 1e-12) -> Response:
        """The same closed loop with scipy's variable-step ``solve_ivp`` between samples
        (:func:`mrcontrol.reference.simulate_reference`: the slow path that checks :meth:`simulate`)."""
        from .reference import simulate_reference

        return simulate_reference(self, time, disturbances, noise, seed, method, rtol, atol)
