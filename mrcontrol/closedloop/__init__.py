"""The closed-loop evaluator: one design's vehicle, dampers, sampled law and disturbance, run as one CasADi step.

One job per module:

- :mod:`~mrcontrol.closedloop.loop`: :class:`ClosedLoop`, what a loop is made of and records, its
  inputs and its runs (:meth:`ClosedLoop.simulate`);
- :mod:`~mrcontrol.closedloop.equations`: the continuous-time equations and the recorded signals;
- :mod:`~mrcontrol.closedloop.step`: one controller sample, RK4 sub-steps with the command held;
- :mod:`~mrcontrol.closedloop.exponential`: the exponential integrator (``integrator = "exponential"``):
  the linear vehicle exactly, the dampers by RK4;
- :mod:`~mrcontrol.closedloop.chunks`: a run chunk by chunk, rerun where a chunk needs finer sub-steps;
- :mod:`~mrcontrol.closedloop.substeps`: how many sub-steps the stiffest element needs, checked along a run;
- :mod:`~mrcontrol.closedloop.reference`: the tight-tolerance variable-step solve that checks the fast path;
- :mod:`~mrcontrol.closedloop.instruments`: real sensors and current drivers, states and inputs of the step.

Examples
--------
>>> from mrcontrol.vehicles import load_vehicle
>>> loop = ClosedLoop(load_vehicle("models/sosthene2018_quarter.toml"), sample_time=1e-3)
>>> loop.simulate(loop.time_grid(0.01)).time.shape
(10,)
"""

from .loop import (
    ASSUMED_STROKE_VELOCITY, BYTES_PER_SIGNAL_SAMPLE, CHUNK, INTEGRATORS, MAX_SUBSTEPS, MEMORY_ENV, RK4_STABILITY,
    STABLE_RATE_STEP, STARTS, SUBSTEP_GROWTH, SUBSTEP_TRIES, UNROLLED_SUBSTEPS, UNSTABLE_SAMPLES, ClosedLoop, Response,
    default_substeps, memory_budget, needed_substeps, rate_checks, rates_along,
)

__all__ = ["ASSUMED_STROKE_VELOCITY", "BYTES_PER_SIGNAL_SAMPLE", "CHUNK", "INTEGRATORS", "MAX_SUBSTEPS", "MEMORY_ENV",
           "RK4_STABILITY", "STABLE_RATE_STEP", "STARTS", "SUBSTEP_GROWTH", "SUBSTEP_TRIES", "UNROLLED_SUBSTEPS",
           "UNSTABLE_SAMPLES", "ClosedLoop", "Response", "default_substeps", "memory_budget", "needed_substeps",
           "rate_checks", "rates_along"]
