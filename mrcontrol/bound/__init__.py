"""The clairvoyant optimal bound: the best command sequence on a known road, numerics only.

With the whole road known in advance, the command at every sample is a decision variable:

``min_U  sum_i w_i mean_k s_i(x_k, u_k, d_k)^2``  subject to  ``x_{k+1} = F(x_k, u_k, d_k, d_{k+1})``,
``x_0`` the loop's initial state and ``u_k`` within the damper's command range (``mr``), within
``+-force_max`` or free (``active``),

where ``F`` is the evaluator's own step (:meth:`ClosedLoop.advance`: the command held over the
sample, ``substeps`` RK4 steps, the disturbance interpolated linearly) and ``s_i`` the
evaluator's recorded signals (:meth:`ClosedLoop.equations`), so that the bound is the lowest
objective any command sequence reaches *in the evaluator*; no causal law can go below it.
Savaresi et al. (2010), ch. 5; Poussot-Vassal et al., CDC 2010.

This package knows closed loops, not studies: a study's design runs a bound through its runner
(:mod:`mrcontrol.study.runners`), which solves it on each scenario's road and replays it through
the evaluator. One module per job:

- :mod:`~mrcontrol.bound.problem`: what is minimised (:class:`BoundProblem`) apart from how
  (:class:`BoundOptions`); the objective's rows and value;
- :mod:`~mrcontrol.bound.common`: the step as one function, the smoothed kinks, trajectories,
  command blocks and scaling, the states' ranges;
- :mod:`~mrcontrol.bound.exact`, :mod:`~mrcontrol.bound.structured`, :mod:`~mrcontrol.bound.single`,
  :mod:`~mrcontrol.bound.ddp`: the four formulations (multiple shooting with the exact Hessian; the
  structured NLP with a Gauss-Newton or limited-memory Hessian; single shooting by L-BFGS-B on the
  adjoint gradient; box-constrained iLQR);
- :mod:`~mrcontrol.bound.solve`: :func:`solve_bound`, at once or in windows;
- :mod:`~mrcontrol.bound.preview`: :func:`solve_preview`, the iLQR in a receding horizon on the road a
  preview sensor reads ahead (preview control, between a causal law and the bound);
- :mod:`~mrcontrol.bound.cache`: solutions and preview runs kept in the cache folder.

A damper model with kinks (the Bouc-Wen hysteresis' ``|x|``) is smoothed inside the NLP only
(:func:`smoothed`, the option ``smoothing``): IPOPT stalls on the kinks, and the bound is the
true model's objective on the commands found.

Examples
--------
The quarter car with an ideal actuator that may only push up to 50 N, on a 0.2-s bump:

>>> import numpy as np
>>> from mrcontrol.closedloop import ClosedLoop
>>> from mrcontrol.controllers import Passive
>>> from mrcontrol.vehicles import load_vehicle
>>> loop = ClosedLoop(load_vehicle("models/sosthene2018_quarter.toml"), actuators=("wheel",),
...                   controller=Passive(), force_map="active")
>>> time = loop.time_grid(0.2)
>>> road = {"road": np.where(time > 0.05, 0.01, 0.0)}
>>> solution = solve_bound(loop, time, road, {"body_acceleration": 1.0}, limits=(-50.0, 50.0))
>>> passive = objective_value(loop.simulate(time, road), {"body_acceleration": 1.0})
>>> bool(solution.objective < passive), bool(np.abs(solution.commands).max() <= 50.0 + 1e-6)
(True, True)
"""

from .cache import solve_cached
from .common import smoothed, state_limits
from .problem import FORCE, HESSIANS, SHOOTINGS, SMOOTHING, BoundOptions, BoundProblem, objective_rows, objective_value
from .preview import PreviewSolution, solve_preview
from .solve import BoundSolution, solve_bound

__all__ = ["CONVERGED", "FORCE", "HESSIANS", "SHOOTINGS", "SMOOTHING", "BoundOptions", "BoundProblem",
           "BoundSolution", "PreviewSolution", "objective_rows", "objective_value", "smoothed", "solve_bound",
           "solve_cached", "solve_preview", "state_limits"]

#: the solvers' statuses of a converged bound (IPOPT's; L-BFGS-B's success is said as IPOPT's first)
CONVERGED = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
