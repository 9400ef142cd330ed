"""The clairvoyant bound's solvers side by side (issue 24): box-constrained iLQR against single shooting and IPOPT.

Each case is a design file's bound, its loop, limits, road and warm start taken from the file
(``BOUND.loop``, ``BOUND.limits``, ``study.inputs``, the ``warm_start`` design's commands), solved by
each solver asked in one process, one after the other, on the same inputs:

- ``half``: the bound ``bound`` of ``designs/stutz2011.toml`` on ``paved_rigid`` (the rigid half car of
  seed 001, the Lai & Liao dampers, 20 states, 10 RK4 sub-steps at 5 kHz, 10 s: 50 000 samples; the
  file's options: ``command_hold = 5``, warm start MR-LQG); reference 15.54261 (single shooting
  converged, 455 iterations at ``ftol`` 1e-12: docs/controllers.md);
- ``quarter_mr``: the bound ``bound_mr`` of ``designs/controllers_quarter.toml`` (the Shen damper,
  6 states, 5 sub-steps at 1 kHz, 10 s: 10 000 samples, warm start skyhook); reference 4.01780
  (IPOPT, the exact Hessian, converged);
- ``quarter_active``: the bound ``bound_active`` of the same file (+-600 N ideal actuator); reference
  IPOPT's.

Solvers: ``exponential`` (single shooting on the exponential integrator's step at one sub-step a sample,
``solver_integrator = "exponential"``), ``single`` (``shooting = "single"``, L-BFGS-B on the evaluator's RK4
step), ``ddp`` (``shooting = "ddp"``, :mod:`mrcontrol.bound.ddp`) and ``ipopt`` (``shooting = "multiple"``,
the exact Hessian), each with the file's other options (its ``command_hold``, smoothing, tolerance; the last
three on the evaluator's RK4 step and sub-steps). The compiled sweeps are built (or loaded from the cache
folder) before the clock starts: ``build_seconds`` is that, a solve's ``seconds`` the rest. For each: the
objective (the true model's on the commands found), its relative distance to the reference, iterations,
status, wall time, and its time as a ratio of the first solver's (this two-core machine is shared: ratios in
one run are what compares).

    MRCONTROL_CACHE_DIR=/tmp/mrcache python benchmarks/bound_solvers.py [--case half|quarter_mr|quarter_active|all]
        [--solvers exponential,single,ddp,ipopt] [--duration S] [--max-iterations N] [--no-compile] [--json]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time
from pathlib import Path

import numpy as np

from mrcontrol.bound import BoundOptions, solve_bound
from mrcontrol.bound.problem import objective_rows
from mrcontrol.study import load_study
from mrcontrol.study.runners import BOUND

ROOT = Path(__file__).resolve().parents[1]
#: the case: design file, bound design, scenario, reference objective (None: IPOPT's, measured in the run)
CASES = {"half": ("stutz2011.toml", "bound", "paved_rigid", 15.54261),
         "quarter_mr": ("controllers_quarter.toml", "bound_mr", "iso_c_20", 4.01780),
         "quarter_active": ("controllers_quarter.toml", "bound_active", "iso_c_20", None)}
SHOOTING = {"ddp": "ddp", "single": "single", "exponential": "single", "ipopt": "multiple"}
#: each solver's step: the evaluator's RK4 at the file's solver sub-steps, or (``exponential``) single shooting
#: on the exponential integrator's step at one sub-step a sample (``solver_integrator``)
RK4_STEP = {"solver_integrator": None, "solver_substeps": None}
STEP = {"ddp": RK4_STEP, "single": RK4_STEP, "exponential": {"solver_integrator": "exponential", "solver_substeps": 1},
        "ipopt": RK4_STEP}


def inputs(file: str, design: str, scenario_name: str, duration: float | None):
    """``(loop, time, road, parameters, objective, warm, limits, options)`` of bound ``design`` of
    ``designs/FILE`` on its scenario, as :meth:`BoundRunner.run` gives them to the solver."""
    study = load_study(ROOT / "designs" / file)
    if duration is not None:
        study = study.with_overrides(duration=duration)
    scenario = study.scenarios[scenario_name]
    loop = BOUND.loop(study, design, scenario.model)
    time_grid, road, parameters = study.inputs(scenario, loop)
    bound = study.designs[design].controller
    warm = BOUND.warm_commands(study, scenario, design, loop, _run_options(), None, None)
    return (loop, time_grid, road, parameters, bound.problem.objective, warm, BOUND.limits(study, design, loop),
            bound.options)


def _run_options():
    from mrcontrol.study import RunOptions

    return RunOptions()


def build(solver: str, loop, objective, options: BoundOptions, compile: bool) -> float:
    """Seconds to build (or load from the cache folder) the solver's compiled sweeps."""
    started = time.perf_counter()
    rows = objective_rows(loop.signal_names, set(loop.sites), objective)
    if solver == "ddp":
        from mrcontrol.bound.ddp import ddp_functions

        ddp_functions(loop, rows, options.smoothing, options.solver_substeps, compile)
    elif solver in ("single", "exponential"):
        from mrcontrol.bound.single import sweep_functions

        sweep_functions(loop, rows, options.smoothing, options.solver_substeps, compile, options.solver_integrator,
                        loop.parameters())
    return time.perf_counter() - started


def run_case(name: str, solvers: list[str], duration: float | None, max_iterations: int | None,
             compile: bool) -> dict:
    file, design, scenario, reference = CASES[name]
    loop, time_grid, road, parameters, objective, warm, limits, options = inputs(file, design, scenario, duration)
    result: dict = {"file": f"designs/{file}", "design": design, "scenario": scenario,
                    "samples": len(time_grid) - 1, "states": int(loop.equations()[0].size1_in(0)),
                    "commands": len(loop.sites), "substeps": loop.substeps, "command_hold": options.command_hold,
                    "reference": reference if duration is None else None, "solvers": {}}
    for solver in solvers:
        chosen = dataclasses.replace(options, shooting=SHOOTING[solver], hessian="exact", **STEP[solver])
        if max_iterations is not None:
            chosen = dataclasses.replace(chosen, max_iterations=max_iterations)
        elif SHOOTING[solver] == "single":   # the file's limit is IPOPT's (300); L-BFGS-B takes up to 455 here
            chosen = dataclasses.replace(chosen, max_iterations=1000)
        built = build(solver, loop, objective, chosen, compile)
        started = time.perf_counter()
        solution = solve_bound(loop, time_grid, road, objective, warm, parameters, limits, chosen, compile=compile)
        seconds = time.perf_counter() - started
        result["solvers"][solver] = {"objective": solution.objective, "model_objective": solution.model_objective,
                                     "iterations": solution.iterations, "status": solution.status,
                                     "seconds": seconds, "build_seconds": built}
    if result["reference"] is None and "ipopt" in result["solvers"]:
        result["reference"] = result["solvers"]["ipopt"]["objective"]
    first = next(iter(result["solvers"].values()), None)
    for entry in result["solvers"].values():
        if result["reference"] is not None:
            entry["relative_to_reference"] = entry["objective"] / result["reference"] - 1
        entry["time_ratio_to_first"] = entry["seconds"] / first["seconds"]
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--case", choices=(*CASES, "all"), default="all")
    parser.add_argument("--solvers", default="ddp,single", help="comma-separated: ddp, single, ipopt")
    parser.add_argument("--duration", type=float, help="s: the record's length (default the file's; no reference)")
    parser.add_argument("--max-iterations", type=int, help="every solver's limit (default the file's; single 1000)")
    parser.add_argument("--no-compile", action="store_true", help="the sweeps on CasADi's virtual machine")
    parser.add_argument("--json", action="store_true", help="print the results as JSON")
    arguments = parser.parse_args()
    solvers = [s.strip() for s in arguments.solvers.split(",") if s.strip()]
    unknown = [s for s in solvers if s not in SHOOTING]
    if unknown:
        parser.error(f"unknown solvers {unknown}; expected {', '.join(SHOOTING)}")
    started = time.perf_counter()
    results = {name: run_case(name, solvers, arguments.duration, arguments.max_iterations, not arguments.no_compile)
               for name in (CASES if arguments.case == "all" else (arguments.case,))}
    results["wall_seconds"] = time.perf_counter() - started
    if arguments.json:
        print(json.dumps(results, indent=2))
        return
    for name, case in results.items():
        if not isinstance(case, dict):
            continue
        print(f"{name}: {case['file']} {case['design']} on {case['scenario']}, {case['samples']} samples, "
              f"{case['states']} states x {case['substeps']} sub-steps, hold {case['command_hold']}, "
              f"reference {case['reference']}")
        print(f"  {'solver':<8} {'objective':>12} {'rel. to ref.':>13} {'iter':>5} {'seconds':>9} {'ratio':>6} "
              f"{'build s':>8}  status")
        for solver, entry in case["solvers"].items():
            relative = entry.get("relative_to_reference")
            print(f"  {solver:<8} {entry['objective']:>12.7f} {'' if relative is None else f'{relative:.2e}':>13} "
                  f"{entry['iterations']:>5} {entry['seconds']:>9.2f} {entry['time_ratio_to_first']:>6.2f} "
                  f"{entry['build_seconds']:>8.2f}  {entry['status']}")
    print(f"wall {results['wall_seconds']:.1f} s")


if __name__ == "__main__":
    np.set_printoptions(precision=6)
    main()
