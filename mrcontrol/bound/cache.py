"""Bounds' solutions kept in the cache folder, keyed by everything they follow from.

The same bound asked again, in this run or the next (a report written again), is read back
instead of solved (:func:`solve_cached`): ``bound-DIGEST.npz`` in
:func:`mrcontrol.compiled.cache_folder`, under a digest (:func:`solution_key`) of what defines the
optimum and how it is sought: this package's code (the solvers' tolerances with it), CasADi's and
scipy's versions, the evaluator's step and signals (the vehicle, the dampers, the sample time, the
sub-steps), the time grid and the road's realisation, the parameters, the limits, the objective and
the solver's options. **Not the warm start** (issue 24): a warm start is where the solver begins, not
what it minimises, so a design whose warm-start design changed (its gains tuned, another causal
design named) reads back the bound it had. The problem is not convex, so another warm start may
converge to another local optimum within the solver's tolerance (0.006 % apart on the Shen damper,
docs/controllers.md): the kept solution is the one found first. An entry is written to a temporary
name and renamed into place, so it is whole or absent; one that cannot be read is solved again.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import tempfile
from pathlib import Path

import casadi as ca
import numpy as np

from ..closedloop import ClosedLoop
from .common import IPOPT_OPTIONS, step_function
from .ddp import DDP_TOLERANCE
from .problem import BoundOptions
from .single import SINGLE_TOLERANCE
from .solve import BoundSolution, solve_bound

__all__ = ["solution_key", "solve_cached"]


def solution_key(loop: ClosedLoop, time, disturbances, objective: dict, warm, parameters, limits,
                 options: BoundOptions, compile: bool) -> str:
    """A digest of what a bound's optimum follows from and of the solver's options (module docstring);
    ``warm`` is taken and left out of it."""
    import scipy

    del warm   # where the solver starts, not what it minimises (module docstring)
    digest = hashlib.sha256()
    for source in sorted(Path(__file__).parent.glob("*.py")):
        digest.update(source.read_bytes())
    # the solvers' tolerances (also in the code digested above, said here for the reader)
    keys = {**options.solver_keys(), "compile": compile, "tolerances": (IPOPT_OPTIONS, SINGLE_TOLERANCE, DDP_TOLERANCE)}
    for text in (ca.__version__, scipy.__version__, step_function(loop).serialize(), loop.equations()[1].serialize(),
                 repr(sorted(objective.items())), repr(sorted(keys.items()))):
        digest.update(text.encode())
    _, table, _ = loop.input_table(time, disturbances, None, 0)
    for array in (np.asarray(time, float), table, np.asarray(parameters, float), *limits):
        digest.update(np.ascontiguousarray(array, float).tobytes())
    return digest.hexdigest()[:32]


def _read(path: Path) -> BoundSolution | None:
    try:
        with np.load(path) as stored:
            return BoundSolution(stored["commands"], float(stored["objective"]), str(stored["status"]),
                                 int(stored["iterations"]), float(stored["seconds"]), float(stored["model_objective"]))
    except (OSError, KeyError, ValueError):
        return None


def _write(path: Path, solution: BoundSolution) -> None:
    """Keep ``solution`` at ``path``, whole or not at all: a cache folder that cannot take it (read-only, a
    full disk) leaves no part of it, and is said once; the solution stands, unkept."""
    from ..compiled import say

    temporary = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=".bound-", suffix=".part")
        with os.fdopen(handle, "wb") as stream:
            np.savez(stream, commands=solution.commands, objective=solution.objective, status=solution.status,
                     iterations=solution.iterations, seconds=solution.seconds,
                     model_objective=solution.model_objective)
        os.replace(temporary, path)
    except OSError as error:
        if temporary is not None:
            with contextlib.suppress(OSError):
                os.unlink(temporary)
        say(f"cannot keep a bound's solution in the cache folder {path.parent} ({error.strerror or error}): it "
            f"is solved again next time")


def solve_cached(loop: ClosedLoop, time, disturbances, objective: dict, warm, parameters, limits,
                 options: BoundOptions, compile: bool = False) -> BoundSolution:
    """:func:`~mrcontrol.bound.solve_bound`, its solution kept in the cache folder (module docstring)."""
    from ..compiled import cache_folder

    key = solution_key(loop, time, disturbances, objective, warm, parameters, limits, options, compile)
    path = cache_folder() / f"bound-{key}.npz"
    found = _read(path)
    if found is not None:
        return found
    solution = solve_bound(loop, time, disturbances, objective, warm, parameters, limits, options, compile=compile)
    _write(path, solution)
    return solution
