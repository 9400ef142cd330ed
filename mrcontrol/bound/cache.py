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

A preview law's run (:func:`preview_cached`, ``preview-DIGEST.npz``) is kept the same way, under the bound's
digest and what the receding horizon adds: its length, its terminal cost, the road as the preview sensor read
it, and its warm start (each plan starts from the last, so the run follows from where the first began).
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
from .preview import PreviewSolution, solve_preview
from .solve import BoundSolution, solve_bound

__all__ = ["preview_cached", "solution_key", "solve_cached"]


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


def _read(path: Path, kind) -> object | None:
    """The ``kind`` (a dataclass of arrays and numbers) kept at ``path``; ``None`` where none can be read."""
    import dataclasses

    try:
        with np.load(path) as stored:
            values = {}
            for field in dataclasses.fields(kind):
                value = stored[field.name]
                values[field.name] = value if value.ndim else value.item()
            return kind(**values)
    except (OSError, KeyError, ValueError, TypeError):
        return None


def _write(path: Path, solution) -> None:
    """Keep ``solution`` at ``path``, whole or not at all: a cache folder that cannot take it (read-only, a
    full disk) leaves no part of it, and is said once; the solution stands, unkept."""
    from ..compiled import say

    temporary = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=".bound-", suffix=".part")
        with os.fdopen(handle, "wb") as stream:
            np.savez(stream, **{name: getattr(solution, name) for name in solution.__dataclass_fields__})
        os.replace(temporary, path)
    except OSError as error:
        if temporary is not None:
            with contextlib.suppress(OSError):
                os.unlink(temporary)
        say(f"cannot keep a bound's solution in the cache folder {path.parent} ({error.strerror or error}): it "
            f"is solved again next time")


def solve_cached(loop: ClosedLoop, time, disturbances, objective: dict, warm, parameters, limits,
                 options: BoundOptions, compile: bool = False) -> BoundSolution:
    """:func:`~mrcontrol.bound.solve_bound`, its solution kept in the cache folder (module docstring). ``warm``:
    the warm start's commands, or a function that gives them, called only where no solution is kept (a warm start
    is a run of another design)."""
    from ..compiled import cache_folder

    key = solution_key(loop, time, disturbances, objective, None, parameters, limits, options, compile)
    path = cache_folder() / f"bound-{key}.npz"
    found = _read(path, BoundSolution)
    if isinstance(found, BoundSolution):
        return found
    if callable(warm):
        warm = warm()
    solution = solve_bound(loop, time, disturbances, objective, warm, parameters, limits, options, compile=compile)
    _write(path, solution)
    return solution


def preview_cached(loop: ClosedLoop, time, disturbances, previewed, objective: dict, warm, parameters, limits,
                   options: BoundOptions, preview: float, terminal: bool, compile: bool = False) -> PreviewSolution:
    """:func:`~mrcontrol.bound.preview.solve_preview`, its run kept in the cache folder under the bound's key
    and what the preview adds (its length, the terminal cost, the road as previewed, the warm start: a
    receding horizon's plans start from it, so unlike a bound's optimum its run follows from it)."""
    from ..compiled import cache_folder

    digest = hashlib.sha256(solution_key(loop, time, disturbances, objective, warm, parameters, limits, options,
                                         compile).encode())
    _, seen, _ = loop.input_table(time, previewed, None, 0)
    digest.update(repr((float(preview), bool(terminal))).encode())
    for array in (seen, np.zeros(0) if warm is None else np.asarray(warm, float)):
        digest.update(np.ascontiguousarray(array, float).tobytes())
    path = cache_folder() / f"preview-{digest.hexdigest()[:32]}.npz"
    found = _read(path, PreviewSolution)
    if isinstance(found, PreviewSolution):
        return found
    solution = solve_preview(loop, time, disturbances, objective, preview, previewed, warm, parameters, limits,
                             options, terminal, compile)
    _write(path, solution)
    return solution
