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

The step is one CasADi function (:mod:`mrcontrol.closedloop.step`, on the continuous-time
equations of :mod:`mrcontrol.closedloop.equations`), mapped over the horizon with ``mapaccum``
and run chunk by chunk (:mod:`mrcontrol.closedloop.chunks`, with the sub-step checked along the run:
:mod:`mrcontrol.closedloop.substeps`); the vehicle's matrices enter as inputs, so that one built
loop serves every road, seed, noise and perturbed vehicle of a design. ``compile=True``
(the default where a C compiler is found) generates C for it, compiles it once and keeps
it in the on-disk cache of :mod:`mrcontrol.compiled`; ``compile=False`` runs the same
arithmetic on CasADi's virtual machine. This module holds :class:`ClosedLoop`: what the
loop is made of and records, its inputs, and its runs.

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

from .. import compiled
from . import step
from .chunks import CHUNK, ChunkRunner
from ..controllers.base import BuildContext, ControlLaw, Controller
from ..controllers.skyhook import Passive
from ..errors import UserError
from ..limits import MEMORY_ENV, memory_budget
from .equations import (closed_loop_equations, damper_equations, damper_field_names, parameter_values,
                        recorded_signal_names)
from .exponential import INTEGRATORS, Layout, exponential_data, modal_basis, modal_states
from .instruments import Driver, Sensor, random_inputs
from ..response import Response
from .step import UNROLLED_SUBSTEPS
from .substeps import (
    ASSUMED_STROKE_VELOCITY, RK4_STABILITY, STABLE_RATE_STEP, SUBSTEP_GROWTH, SUBSTEP_TRIES, UNSTABLE_SAMPLES,
    default_substeps, needed_substeps, rate_checks, rates_along)
from ..vehicles import Vehicle

__all__ = [
    "BYTES_PER_SIGNAL_SAMPLE", "INTEGRATORS", "MAX_SUBSTEPS", "STARTS", "ClosedLoop", "Response",
    # re-exported: the chunk length and the written-out sub-steps (.chunks, .step), the one memory
    # budget (mrcontrol.limits), the sub-step rules (.substeps)
    "CHUNK", "UNROLLED_SUBSTEPS", "MEMORY_ENV", "memory_budget",
    "ASSUMED_STROKE_VELOCITY", "RK4_STABILITY", "STABLE_RATE_STEP", "SUBSTEP_GROWTH", "SUBSTEP_TRIES",
    "UNSTABLE_SAMPLES", "default_substeps", "needed_substeps", "rate_checks", "rates_along",
]

#: bytes a run holds per recorded signal and sample, an estimate: four doubles (the recorded
#: array, the response's signals, the indices' and the report's work arrays)
BYTES_PER_SIGNAL_SAMPLE = 32
#: most RK4 sub-steps a sample: beyond, the model is not physical (a vanishing mass) or the
#: run would take hours (the project's designs need at most 20)
MAX_SUBSTEPS = 10_000
#: where a run starts (ClosedLoop's ``start``)
STARTS = ("equilibrium", "zero")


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


class _DataCallback(ca.Callback):
    """The exponential step's data from the loop's parameters, in numpy, as a CasADi function."""

    def __init__(self, loop: ClosedLoop, substeps: int, n_parameters: int, n_data: int):
        ca.Callback.__init__(self)
        self.loop, self.substeps, self.sizes = loop, substeps, (n_parameters, n_data)
        self.construct("exponential_data", {})

    def get_n_in(self):
        return 1

    def get_n_out(self):
        return 1

    def get_sparsity_in(self, i):
        return ca.Sparsity.dense(self.sizes[0], 1)

    def get_sparsity_out(self, i):
        return ca.Sparsity.dense(self.sizes[1], 1)

    def eval(self, arg):
        return [ca.DM(exponential_data(self.loop, np.asarray(arg[0], float).ravel(), self.substeps))]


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
        indices by less than 0.1 % and that a tight solve_ivp agrees within 0.5 %. With
        ``integrator = "exponential"``, the dampers' rates and their coupling alone
        (:func:`~mrcontrol.closedloop.substeps.default_substeps`).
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
    sensors : dict, optional
        Measured signal -> :class:`~mrcontrol.closedloop.instruments.Sensor`: the measuring chain
        between that signal and the law (default: none, the law reads the signal itself). Only the
        signals the law measures are kept; each records ``<signal>_measured``, what the law read.
    drivers : dict, optional
        MR damper site -> :class:`~mrcontrol.closedloop.instruments.Driver`: its current driver
        (default: none, the saturated command reaches the damper at once); each records
        ``command_request``, the law's command, beside ``command``, the damper's.
    damper_parameters : dict, optional
        MR damper site -> names of its parameters (:func:`.equations.damper_field_names`) that
        are inputs of the loop, after the vehicle's matrices (:meth:`parameters`): the plant's
        damper takes them, the law keeps the nominal damper it was designed on, so that one
        built loop runs every sampled damper (mrcontrol.study's ``[uncertainty]``).
    integrator : {"rk4", "exponential"}
        How a sample is integrated: ``"rk4"`` (the default, and the reference), ``substeps`` RK4
        sub-steps of the whole loop; ``"exponential"``, the linear vehicle advanced exactly (its
        matrix exponential) and the dampers' states by RK4 over ``substeps`` sub-steps, which
        then follow the dampers' rates alone (:mod:`mrcontrol.closedloop.exponential`).
        :meth:`advance` and :meth:`substep` stay RK4 on either (the bound's step, the reference).
    """

    #: the continuous-time equations, built once by :meth:`equations`
    _equations: tuple[ca.Function, ca.Function]

    def __init__(self, vehicle: Vehicle, dampers: dict | None = None, actuators: tuple[str, ...] = (),
                 controller: Controller | None = None, force_map: str = "clipped",
                 sample_time: float = 1e-3, substeps: int | None = None, compile: bool | None = None,
                 design_vehicle: Vehicle | None = None, keep_passive: bool = True, start: str = "equilibrium",
                 sensors: dict[str, Sensor] | None = None, drivers: dict[str, Driver] | None = None,
                 damper_parameters: dict[str, tuple[str, ...]] | None = None, integrator: str = "rk4"):
        if integrator not in INTEGRATORS:
            raise UserError(f"integrator: expected one of {', '.join(INTEGRATORS)}, got {integrator!r}")
        #: how a sample is integrated (:data:`~mrcontrol.closedloop.exponential.INTEGRATORS`)
        self.integrator = integrator
        self.vehicle = vehicle
        self.dampers = dict(dampers or {})
        sites = vehicle.actuator_sites()
        for site in list(self.dampers) + list(actuators):
            if site not in sites:
                raise UserError(f"no corner or actuated mount named '{site}'; sites: {', '.join(sites)}")
        self.sites = {site: sites[site]
                      for site in list(self.dampers) + [a for a in actuators if a not in self.dampers]}
        self.actuator_models = {site: self.dampers.get(site) for site in self.sites}
        #: MR damper site -> its parameters that are inputs (the plant's damper takes them)
        self.damper_parameters = self._checked_damper_parameters(damper_parameters or {})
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
        #: the recorded signals, in order (:func:`mrcontrol.closedloop.equations.recorded_signal_names`),
        #: then each law's desired forces and each damper's rate bound
        self.signal_names = recorded_signal_names(self)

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
        #: measured signal -> its sensor, in the order of the law's measurements (the signals it measures only)
        chains = sensors or {}
        self.sensors = {name: chains[name] for name in dict.fromkeys(self.law.measurements) if name in chains}
        #: MR damper site -> its current driver, in the order of the sites
        self.drivers = {site: (drivers or {})[site] for site, model in self.actuator_models.items()
                        if model is not None and site in (drivers or {})}
        self._derivatives = _derivative_names(self.signal_names)
        #: whether the sub-step was given (else it follows what each run reaches)
        self.fixed_substeps = substeps is not None
        self.substeps = self._checked_substeps(substeps)
        self._substep_functions: dict[int, ca.Function] = {}
        self._runner = ChunkRunner(self)
        #: for each damper with internal states: its site, its state Jacobian, a bound of that
        #: Jacobian's spectral radius and the rows of the signals they take
        #: (:func:`mrcontrol.closedloop.substeps.rate_checks`)
        self.rate_checks = rate_checks(self)
        # each damper's rate bound at every sample, recorded beside the signals (rates_along)
        self.signal_names += tuple(self.vehicle.signal(site, "damper_rate_bound") for site, *_ in self.rate_checks)
        # what each driver was asked and what each sensed signal read (instruments.py)
        self.signal_names += tuple(self.vehicle.signal(site, "command_request") for site in self.drivers)
        self.signal_names += tuple(f"{name}_measured" for name in self.sensors)

    def _checked_damper_parameters(self, given: dict[str, tuple[str, ...]]) -> dict[str, tuple[str, ...]]:
        """The damper parameters given as inputs, of MR dampers the loop has, each a field of its model."""
        chosen = {site: tuple(names) for site, names in given.items() if site in self.dampers and names}
        for site, names in chosen.items():
            known = damper_field_names(self.dampers[site])
            for name in names:
                if name not in known:
                    raise UserError(f"damper at '{site}' ({self.dampers[site].name}) has no parameter {name!r}; "
                                    f"parameters: {', '.join(known)}")
        return chosen

    def _checked_substeps(self, substeps: int | None) -> int:
        """The RK4 sub-steps a sample: ``substeps``, else enough for the fastest element; at most MAX_SUBSTEPS."""
        if substeps is not None and (isinstance(substeps, bool) or int(substeps) != substeps or substeps < 1):
            raise UserError(f"substeps must be a whole number >= 1, got {substeps}")
        chosen = int(substeps) if substeps is not None else default_substeps(self)
        if chosen > MAX_SUBSTEPS:
            raise UserError(f"{self.vehicle.parameters.file or 'the vehicle'}: {chosen:.3g} RK4 sub-steps a sample "
                            f"at {1 / self.sample_time:g} Hz, more than {MAX_SUBSTEPS}: "
                            + ("lower substeps" if self.fixed_substeps else
                               "the fastest element is too fast (a mass or inertia too small, or a stiffness or "
                               "damping too large); expected physical values in SI units"))
        return chosen

    # -- sub-steps (mrcontrol.closedloop.substeps) ----------------------------------
    def rates_along(self, recorded: np.ndarray, floor: float = 0.0) -> np.ndarray:
        """The fastest damper dynamics (1/s) at each recorded sample (:func:`.substeps.rates_along`)."""
        return rates_along(self, recorded, floor)

    # -- sizes ----------------------------------------------------------------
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

    # -- the equations (mrcontrol.closedloop.equations) ---------------------------------------
    def parameters(self, vehicle: Vehicle | None = None, dampers: dict | None = None) -> np.ndarray:
        """The matrices of ``vehicle`` (default: this one), as the loop's parameter input, then the
        :attr:`damper_parameters` of ``dampers`` (site -> damper; default the loop's own)
        (:func:`mrcontrol.closedloop.equations.parameter_values`).

        A perturbed vehicle must keep the nominal one's structure (the same connections):
        its non-zero entries must sit where the nominal ones do.
        """
        return parameter_values(self, vehicle, dampers)

    def damper_function(self) -> ca.Function:
        """The dampers on their own, the strokes and stroke velocities given, built once
        (:func:`mrcontrol.closedloop.equations.damper_equations`): ``(damper_state, outputs, command,
        parameters) -> (damper_rates, forces)``."""
        if not hasattr(self, "_dampers_function"):
            self._dampers_function = damper_equations(self)
        return self._dampers_function

    # -- the exponential integrator (mrcontrol.closedloop.exponential) -------------------------------
    @property
    def modal(self) -> bool:
        """Whether the exponential integrator advances the vehicle in modal coordinates (its nominal
        plant has a well-conditioned modal basis, :func:`~mrcontrol.closedloop.exponential.modal_basis`)."""
        if not hasattr(self, "_modal"):
            self._modal = modal_basis(np.asarray(self.plant.A, float)) is not None
        return self._modal

    def exponential_layout(self, substeps: int, modal: bool | None = None) -> Layout:
        """Where the exponential step's matrices sit in its data input, at ``substeps``, modal or not
        (default :attr:`modal`; built once each)."""
        key = (substeps, self.modal if modal is None else modal)
        layouts = self.__dict__.setdefault("_layouts", {})
        if key not in layouts:
            layouts[key] = Layout(self, *key)
        return layouts[key]

    def exponential_data(self, parameters: np.ndarray | None = None, substeps: int | None = None) -> np.ndarray:
        """The exponential step's data input for the plant of ``parameters`` (default :meth:`parameters`)
        at ``substeps`` (default :attr:`substeps`): :func:`~mrcontrol.closedloop.exponential.exponential_data`."""
        values = self.parameters() if parameters is None else np.ravel(np.asarray(parameters, float))
        return exponential_data(self, values, substeps or self.substeps)

    def equations(self) -> tuple[ca.Function, ca.Function]:
        """The continuous-time closed loop with the command held, as two CasADi functions,
        built once (:func:`mrcontrol.closedloop.equations.closed_loop_equations`).

        ``rates(state, command, disturbance, parameters) -> d state / dt`` and
        ``signals(state, command, disturbance, parameters) -> recorded signals``, where
        ``state`` is the vehicle's state followed by every damper's internal state.
        """
        if not hasattr(self, "_equations"):
            self._equations = closed_loop_equations(self)
        return self._equations

    def command_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """The range each site's command is saturated to.

        Returns
        -------
        low, high : ndarray
            One entry per site (:attr:`sites`, in order): an MR damper's ``command_range``; an
            ideal actuator's force is unbounded (``-inf``, ``inf``).
        """
        models = self.actuator_models.values()
        low = np.array([m.command_range[0] if m is not None else -np.inf for m in models])
        high = np.array([m.command_range[1] if m is not None else np.inf for m in models])
        return low, high

    # -- the step (mrcontrol.closedloop.step) ------------------------------------------------
    def substep(self, substeps: int) -> ca.Function:
        """One of ``substeps`` RK4 sub-steps of a sample, the command held and the disturbance
        linear in time, built once (:func:`mrcontrol.step.rk4_substep`): ``(state, command,
        disturbance_now, disturbance_next, start, parameters) -> state``, where ``start`` is the
        sub-step's start as a fraction of the sample (``k / substeps``). The evaluator's step loops
        it with ``mapaccum``; called on symbols or numbers it integrates the same way anywhere
        else (:meth:`advance`)."""
        if substeps not in self._substep_functions:
            self._substep_functions[substeps] = step.rk4_substep(self, substeps)
        return self._substep_functions[substeps]

    def advance(self, state, command, disturbance_now, disturbance_next, parameters, substeps: int | None = None):
        """The state one sample later: ``substeps`` (default :attr:`substeps`) RK4 sub-steps
        (:meth:`substep`) with ``command`` held and the disturbance linear from
        ``disturbance_now`` to ``disturbance_next``; on CasADi symbols (SX or MX) or numbers
        (:func:`mrcontrol.step.advance`)."""
        return step.advance(self, state, command, disturbance_now, disturbance_next, parameters, substeps)

    # -- running (mrcontrol.closedloop.chunks) -----------------------------------------------------
    def function(self, steps: int, substeps: int | None = None) -> ca.Function:
        """The loop over ``steps`` samples with ``substeps`` (default :attr:`substeps`) sub-steps
        each, built once per length, then reused: ``(state, disturbance_now,
        disturbance_next, time, noise, parameters) -> (states, signals)`` with one column per
        sample, but the start state and the parameters, one column for the whole chunk (with the
        exponential integrator, its data are computed from the parameters at each call).

        A compiled loop is built for :data:`CHUNK` samples only (and compiled once, or
        loaded from the cache); :meth:`simulate` runs a shorter final chunk through it
        and keeps the samples it asked for (:meth:`mrcontrol.closedloop.chunks.ChunkRunner.function`).
        """
        substeps = substeps or self.substeps
        function = self._runner.function(steps, substeps)
        if self.integrator != "exponential":
            return function
        # the exponential step takes its data beside the parameters: computed here from them (numpy, on
        # CasADi's virtual machine); the runs hand them over themselves (ChunkRunner)
        data = _DataCallback(self, substeps, function.size1_in(5), function.size1_in(6))
        arguments = [ca.MX.sym(function.name_in(i), function.sparsity_in(i)) for i in range(6)]
        wrapped = ca.Function("closed_loop", arguments, function(*arguments, data(arguments[5])),
                              [function.name_in(i) for i in range(6)], ["states", "signals"])
        wrapped.callback = data   # kept alive with the function
        return wrapped

    def initial_state(self) -> np.ndarray:
        """Vehicle at rest in its static equilibrium, dampers at their initial state, commands low (then the
        instruments' states and, with the exponential integrator, the vehicle's in modal coordinates)."""
        parts = [np.zeros(self.plant.nstates)]
        parts += [m.initial_state() for m in self.actuator_models.values() if m is not None]
        parts.append(np.asarray(self.law.initial_state, float))
        parts.append(np.array([m.command_range[0] if m is not None else 0.0 for m in self.actuator_models.values()]))
        # the instruments' states after the held command: each sensor's at zero (the signals' value at
        # rest, about the equilibrium), each driver's delay line at the lowest command
        parts += [np.zeros(sensor.state_size) for sensor in self.sensors.values()]
        parts += [np.full(driver.state_size, self.dampers[site].command_range[0])
                  for site, driver in self.drivers.items()]
        # the exponential integrator's vehicle state in modal coordinates, last (at rest: zero)
        parts.append(np.zeros(modal_states(self)))
        return np.concatenate([np.ravel(p) for p in parts])

    # -- a run's inputs and response ---------------------------------------------------
    def input_table(self, time, disturbances: dict[str, np.ndarray] | None = None,
                    noise: np.ndarray | float | None = None,
                    seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The inputs of a run, checked: its time grid, disturbances and measurement noise as arrays.

        Parameters
        ----------
        time : array_like
            Sample times, uniform at :attr:`sample_time` (from :meth:`time_grid`), at least two.
        disturbances : dict of str to array_like, optional
            Plant inputs other than the actuators by name (:attr:`disturbances`), each sampled
            on ``time`` or a constant; absent ones are 0.
        noise : float or ndarray, optional
            Measurement noise: a standard deviation for every measurement (white, Gaussian,
            drawn from ``seed``), or an array ``(n_measurements, len(time) - 1)``.
        seed : int
            Seed of the noise.

        Returns
        -------
        time : ndarray
            The sample times, as floats.
        table : ndarray
            The disturbances, ``(len(disturbances), len(time))``, in the order of :attr:`disturbances`.
        noise : ndarray
            The noise of each measurement of the law at every sample but the last,
            ``(n_measurements, len(time) - 1)``.
        """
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
        noise = np.asarray(noise, float)[:, :steps]
        if self.sensors and noise.shape[0] == measurements:   # the sensors' own random inputs, from the seed
            noise = np.vstack([noise, random_inputs(len(self.sensors), steps, seed)])
        return time, table, noise

    def response_of(self, time, recorded, substeps: int | None = None, notes: tuple[str, ...] = ()) -> Response:
        """The response of a run from its recorded signals, checked to be finite.

        Parameters
        ----------
        time : ndarray
            The run's sample times (:meth:`input_table`); the signals are at every one but the last.
        recorded : array_like
            The recorded signals, ``(len(signal_names), len(time) - 1)``, rows in the order of
            :attr:`signal_names`.
        substeps : int, optional
            The RK4 sub-steps the run was integrated with (default :attr:`substeps`).
        notes : tuple of str
            What the run had to do or could not (:attr:`Response.notes`).

        Returns
        -------
        Response
            The signals by name, with the model's derivative pairs.

        Raises
        ------
        UserError
            Where a signal is not finite: the run diverged (the first such sample is named).
        """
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
        # each signal a row of the run's array (a view, not copied: most signals are never read)
        signals = {name: recorded[i] for i, name in enumerate(self.signal_names)}
        return Response(time[:-1].copy(), signals, self._derivatives, substeps, tuple(notes))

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
        time, table, noise = self.input_table(time, disturbances, noise, seed)
        parameters = self.parameters() if parameters is None else parameters
        return self._runner.run(table, time, noise, parameters)

    def simulate_reference(self, time: np.ndarray, disturbances: dict[str, np.ndarray] | None = None,
                           noise: np.ndarray | float | None = None, seed: int = 0,
                           method: str = "LSODA", rtol: float = 1e-9, atol: float = 1e-12) -> Response:
        """The same closed loop with scipy's variable-step ``solve_ivp`` between samples
        (:func:`mrcontrol.closedloop.reference.simulate_reference`: the slow path that checks :meth:`simulate`)."""
        from .reference import simulate_reference

        return simulate_reference(self, time, disturbances, noise, seed, method, rtol, atol)
