"""One controller sample of the closed loop as a CasADi function: measure, command, record, integrate.

:func:`closed_loop_step` is the step the evaluator maps over a run: the controller reads
its measurements (taken before the sample, with the command held since the previous
one, plus noise) and sets the command, saturated to each damper's range; the signals
are recorded after the update; the vehicle and the damper states advance over the
sample by RK4 sub-steps (:func:`rk4_substep`) with the command held and the
disturbance linear in time. :func:`advance` runs the same sub-steps on symbols or
numbers anywhere else. The functions take the :class:`~mrcontrol.closedloop.ClosedLoop`
whose equations (:meth:`~mrcontrol.closedloop.ClosedLoop.equations`) they integrate.

Examples
--------
Two RK4 sub-steps of a passive quarter car at rest on a road that rises by 1 mm:

>>> import numpy as np
>>> from mrcontrol.closedloop import ClosedLoop
>>> from mrcontrol.vehicles import load_vehicle
>>> loop = ClosedLoop(load_vehicle("models/sosthene2018_quarter.toml"), compile=False)
>>> road = np.zeros(len(loop.disturbances))
>>> rise = np.where(np.array(loop.disturbances) == "road", 1e-3, 0.0)
>>> state = advance(loop, np.zeros(loop.plant.nstates), [], road, rise, loop.parameters(), 2)
>>> bool(np.any(np.asarray(state) != 0))
True
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from .exponential import UNROLLED_EXPONENTIAL_SUBSTEPS, modal_states, sample_integration
from .instruments import RANDOM_PER_SENSOR, driver_update, sensor_update

if TYPE_CHECKING:  # pragma: no cover - types only: closedloop imports this module
    from .loop import ClosedLoop

__all__ = ["UNROLLED_SUBSTEPS", "advance", "closed_loop_step", "exponential_step", "instrument_states", "rk4_substep"]

#: up to this many RK4 sub-steps the step is written out rather than looped: the benchmark's
#: 5 sub-steps 6.6 -> 5.2 ms a 10-s run compiled; more would grow the code and the compile time
#: with the sub-steps (a flexible half car at 10 sub-steps: 7 s to compile written out, 1 s looped)
UNROLLED_SUBSTEPS = 8


def rk4_substep(loop: ClosedLoop, substeps: int) -> ca.Function:
    """One of ``substeps`` RK4 sub-steps of a sample, the command held and the disturbance linear in time.

    Parameters
    ----------
    loop : ClosedLoop
        The loop whose equations are integrated.
    substeps : int
        The sub-steps of a sample (the sub-step is ``sample_time / substeps``).

    Returns
    -------
    casadi.Function
        ``(state, command, disturbance_now, disturbance_next, start, parameters) -> state``,
        where ``start`` is the sub-step's start as a fraction of the sample (``k / substeps``).
    """
    rates, _ = loop.equations()
    n_state, n_act = rates.size1_in(0), rates.size1_in(1)
    state, held = ca.SX.sym("state", n_state), ca.SX.sym("command", n_act)
    disturbance_now = ca.SX.sym("disturbance_now", rates.size1_in(2))
    disturbance_next = ca.SX.sym("disturbance_next", rates.size1_in(2))
    start, parameters = ca.SX.sym("start"), ca.SX.sym("parameters", rates.size1_in(3))
    h = loop.sample_time / substeps

    def at(fraction):
        return disturbance_now + (disturbance_next - disturbance_now) * (start + fraction / substeps)

    k1 = rates(state, held, at(0.0), parameters)
    k2 = rates(state + h / 2 * k1, held, at(0.5), parameters)
    k3 = rates(state + h / 2 * k2, held, at(0.5), parameters)
    k4 = rates(state + h * k3, held, at(1.0), parameters)
    return ca.Function(
        "rk4_substep", [state, held, disturbance_now, disturbance_next, start, parameters],
        [state + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)],
        ["state", "command", "disturbance_now", "disturbance_next", "start", "parameters"], ["next_state"],
        {"cse": True})


def advance(loop: ClosedLoop, state, command, disturbance_now, disturbance_next, parameters,
            substeps: int | None = None):
    """The state one sample later.

    Parameters
    ----------
    loop : ClosedLoop
        The loop whose equations are integrated.
    state, command, disturbance_now, disturbance_next, parameters
        CasADi symbols (SX or MX) or numbers: the state at the sample, the command held over
        it, the disturbance at its start and end (linear between) and the loop's parameters.
    substeps : int, optional
        RK4 sub-steps (:meth:`~mrcontrol.closedloop.ClosedLoop.substep`); default the loop's.

    Returns
    -------
    casadi.SX, casadi.MX or casadi.DM
        The state at the next sample.
    """
    substeps = substeps or loop.substeps
    step = loop.substep(substeps)
    for k in range(substeps):
        state = step(state, command, disturbance_now, disturbance_next, k / substeps, parameters)
    return state


def _sample(loop: ClosedLoop, kind) -> ca.Function:
    """The sample without the integration: measure, update the command, record.

    ``(loop_state, disturbance_now, time, noise, parameters) -> (next_law_state, command,
    signals)``, of ``kind`` (SX, or MX for a law that calls Python), with common
    subexpressions once ("cse": the law and its recorded desired forces, the signals
    before and after the command).
    """
    rates, signals = loop.equations()
    law = loop.law
    n_state = rates.size1_in(0)
    n_law, n_act = len(law.initial_state), rates.size1_in(1)
    n_disturbance, n_parameters = rates.size1_in(2), rates.size1_in(3)
    n_instruments = instrument_states(loop)
    n_measured = len(law.measurements)
    loop_state = kind.sym("loop_state", n_state + n_law + n_act + n_instruments)
    state, law_state, held, instruments = ca.vertsplit(
        loop_state, [0, n_state, n_state + n_law, n_state + n_law + n_act, n_state + n_law + n_act + n_instruments])
    disturbance_now = kind.sym("disturbance_now", n_disturbance)
    time = kind.sym("time")
    noise = kind.sym("noise", n_measured + RANDOM_PER_SENSOR * len(loop.sensors))
    parameters = kind.sym("parameters", n_parameters)

    before = signals(state, held, disturbance_now, parameters)
    true = [before[loop.signal_names.index(name)] for name in law.measurements]
    following: list = []
    sensed: list = []
    if loop.sensors:   # each sensed measurement through its sensor, then the scenario's white noise
        offset, streams = 0, ca.vertsplit(noise[n_measured:], RANDOM_PER_SENSOR) if loop.sensors else []
        chains = {name: (number, sensor) for number, (name, sensor) in enumerate(loop.sensors.items())}
        parts = {}
        for name, sensor in loop.sensors.items():
            parts[name] = instruments[offset: offset + sensor.state_size]
            offset += sensor.state_size
        outputs = {}
        for name, (number, sensor) in chains.items():
            update = sensor_update(sensor, loop.sample_time, kind)
            next_part, outputs[name] = update(parts[name], true[law.measurements.index(name)], streams[number])
            following.append(next_part)
            sensed.append(outputs[name])
        true = [outputs.get(name, value) for name, value in zip(law.measurements, true)]
        measured = ca.vertcat(*true) + noise[:n_measured]
    else:
        measured = ca.vertcat(*true) + noise
    next_law_state, command = law.function(law_state, measured, time)
    low, high = loop.command_limits()
    command = ca.fmin(ca.fmax(command, ca.DM(low)), ca.DM(high)) if n_act else kind(0, 1)
    requests = []
    if loop.drivers:   # the law's command through each MR damper's current driver
        offset = sum(sensor.state_size for sensor in loop.sensors.values())
        applied = ca.vertsplit(command)
        sites = list(loop.actuator_models)
        for site, driver in loop.drivers.items():
            i = sites.index(site)
            update = driver_update(driver, loop.sample_time, loop.dampers[site].command_range, kind)
            next_part, applied[i] = update(instruments[offset: offset + driver.state_size], command[i], held[i])
            offset += driver.state_size
            following.append(next_part)
            requests.append(command[i])
        command = ca.vertcat(*applied)
    recorded = signals(state, command, disturbance_now, parameters)
    if law.desired is not None:
        recorded = ca.vertcat(recorded, law.desired(law_state, measured, time))
    recorded = ca.vertcat(recorded, *[bound(recorded[rows]) for _, _, bound, rows in loop.rate_checks])
    outputs_of = [ca.densify(next_law_state), ca.densify(command)]
    if n_instruments or loop.sensors or loop.drivers:
        recorded = ca.vertcat(recorded, *requests, *sensed)
        outputs_of.append(ca.densify(ca.vertcat(kind(0, 1), *following)))
    # dense: the loop's buffers hold every signal of every sample, structural zeros too
    return ca.Function("sample", [loop_state, disturbance_now, time, noise, parameters],
                       [*outputs_of, ca.densify(recorded)], {"cse": True})


def instrument_states(loop: ClosedLoop) -> int:
    """The states of the loop's sensors and drivers, after the held command in the loop's state."""
    return (sum(sensor.state_size for sensor in loop.sensors.values())
            + sum(driver.state_size for driver in loop.drivers.values()))


def _sizes(loop: ClosedLoop) -> tuple[int, ...]:
    """The sizes a sample's function takes: the vehicle's and dampers' states, the actuators, the law's state,
    the disturbances, the parameters, the noise (the law's measurements' and each sensor's random inputs) and
    the instruments' states."""
    rates, _ = loop.equations()
    return (rates.size1_in(0), rates.size1_in(1), len(loop.law.initial_state), rates.size1_in(2),
            rates.size1_in(3), len(loop.law.measurements) + RANDOM_PER_SENSOR * len(loop.sensors),
            instrument_states(loop))


def closed_loop_step(loop: ClosedLoop, substeps: int) -> ca.Function:
    """One controller sample: measure, update the command, record, integrate (RK4).

    Two CasADi functions of SX operations, each with common subexpressions evaluated
    once ("cse": the law and its recorded desired forces, the signals before and
    after the command, the stages of RK4): the sample (measure, command, record) and
    one RK4 sub-step, looped ``substeps`` times by ``mapaccum``, so that the code (and
    the compile time) does not grow with the number of sub-steps; up to
    :data:`UNROLLED_SUBSTEPS` the loop is written out (expanded to SX), which runs faster.

    Parameters
    ----------
    loop : ClosedLoop
        The loop: its equations, law, command limits and rate checks.
    substeps : int
        RK4 sub-steps per sample.

    Returns
    -------
    casadi.Function
        ``closed_loop_step(state, disturbance_now, disturbance_next, time, noise,
        parameters) -> (next_state, signals)``, where ``state`` is the vehicle's and the
        dampers' state, the law's state and the held command.
    """
    # a law that calls Python (a solver's CasADi callback) is an MX function: the sample
    # is then built with MX symbols (it evaluates the callback once per sample; no C code)
    kind = ca.MX if loop.law.function.is_a("MXFunction") else ca.SX
    sample = _sample(loop, kind)
    n_state, n_act, n_law, n_disturbance, n_parameters, n_noise, n_instruments = _sizes(loop)

    integrate = loop.substep(substeps).mapaccum("rk4", substeps)

    arguments = [ca.MX.sym("state", n_state + n_law + n_act + n_instruments),
                 ca.MX.sym("disturbance_now", n_disturbance),
                 ca.MX.sym("disturbance_next", n_disturbance), ca.MX.sym("time"),
                 ca.MX.sym("noise", n_noise), ca.MX.sym("parameters", n_parameters)]
    state, now, following, _, _, values = arguments
    next_law, command, *instruments, recorded = sample(*[arguments[i] for i in (0, 1, 3, 4, 5)])
    states = integrate(state[:n_state], ca.repmat(command, 1, substeps), ca.repmat(now, 1, substeps),
                       ca.repmat(following, 1, substeps), ca.DM(np.arange(substeps) / substeps).T,
                       ca.repmat(values, 1, substeps))
    step = ca.Function("closed_loop_step", arguments, [ca.vertcat(states[:, -1], next_law, command, *instruments),
                                                       recorded],
                       ["state", "disturbance_now", "disturbance_next", "time", "noise", "parameters"],
                       ["next_state", "signals"])
    if kind is ca.SX and substeps <= UNROLLED_SUBSTEPS:
        # a few sub-steps run faster written out (SX, common subexpressions once) than looped
        return step.expand("closed_loop_step", {"cse": True})
    return step


def exponential_step(loop: ClosedLoop, substeps: int) -> ca.Function:
    """One controller sample with the exponential integrator (:mod:`mrcontrol.closedloop.exponential`):
    measure, update the command and record as :func:`closed_loop_step` does, then advance the vehicle
    exactly and its dampers by RK4 over ``substeps`` sub-steps.

    Returns
    -------
    casadi.Function
        ``closed_loop_step(state, disturbance_now, disturbance_next, time, noise, parameters, data)
        -> (next_state, signals)``: :func:`closed_loop_step`'s, with the matrices of
        :func:`~mrcontrol.closedloop.exponential.exponential_data` as ``data``, and ``state`` followed by
        the vehicle's state in modal coordinates (:func:`~mrcontrol.closedloop.exponential.modal_states`);
        written out (SX) up to :data:`~mrcontrol.closedloop.exponential.UNROLLED_EXPONENTIAL_SUBSTEPS`
        sub-steps.
    """
    kind = ca.MX if loop.law.function.is_a("MXFunction") else ca.SX
    sample = _sample(loop, kind)
    n_state, n_act, n_law, n_disturbance, n_parameters, n_noise, n_instruments = _sizes(loop)
    integrate = sample_integration(loop, substeps)
    n_loop, n_modal = n_state + n_law + n_act + n_instruments, modal_states(loop)
    arguments = [ca.MX.sym("state", n_loop + n_modal),
                 ca.MX.sym("disturbance_now", n_disturbance),
                 ca.MX.sym("disturbance_next", n_disturbance), ca.MX.sym("time"),
                 ca.MX.sym("noise", n_noise), ca.MX.sym("parameters", n_parameters),
                 ca.MX.sym("data", integrate.size1_in(5))]
    state, now, following, _, _, values, data = arguments
    next_law, command, *instruments, recorded = sample(state[:n_loop], *[arguments[i] for i in (1, 3, 4, 5)])
    advanced = integrate(ca.vertcat(state[:n_state], state[n_loop:]), command, now, following, values, data)
    step = ca.Function("closed_loop_step", arguments, [ca.vertcat(advanced[:n_state], next_law, command, *instruments,
                                                                  advanced[n_state:]), recorded],
                       ["state", "disturbance_now", "disturbance_next", "time", "noise", "parameters", "data"],
                       ["next_state", "signals"])
    if kind is ca.SX and substeps <= UNROLLED_EXPONENTIAL_SUBSTEPS:
        return step.expand("closed_loop_step", {"cse": True})
    return step
