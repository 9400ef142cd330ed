"""Preview control: the achieved fraction of the clairvoyant bound as a function of the road seen ahead, and the
compute of one controller sample.

For each design file, its MR bound's problem (objective, the dampers' range, its smoothing) is run as a preview law
(:func:`mrcontrol.bound.preview.solve_preview`, as a ``controller = "preview"`` design runs it: the receding
horizon by box-constrained iLQR, compiled) on the file's scenario for each preview length ``P``, without noise and
with the preview sensor's noise of ``--noise`` m rms; each run is scored on the bound's objective against the file's
baseline and its bound (the file's own bound design, run by the study: its cached solution where there is one)::

    achieved_fraction = (J_baseline - J_P) / (J_baseline - J_bound)

The compute of a controller sample (the solve over the horizon, its shift, the true model's step; Python's calls
included) is timed around each sample: its mean and largest.

    MRCONTROL_CACHE_DIR=/tmp/mrcache PYTHONPATH=. python benchmarks/preview_curve.py [--file F ...]
        [--preview P ...] [--noise M] [--duration S] [--solver-integrator rk4|exponential] [--solver-substeps N]
        [--max-iterations N] [--json OUT] [--plot PNG] [--results JSON ...]

(``--solver-integrator exponential --solver-substeps 1 --max-iterations 1``: the receding horizon on the
exponential step at one sub-step, one iLQR iteration a sample, the real-time iteration.)

(``--results``: draw ``--plot`` from earlier runs' ``--json``, e.g. the two files run side by side.)

The table and figure of docs/controllers.md ("Preview control") were made with it.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from mrcontrol.bound import BoundOptions, objective_value
from mrcontrol.bound.preview import previewed_road, solve_preview
from mrcontrol.study import RunOptions, load_study
from mrcontrol.study.runners import BOUND

ROOT = Path(__file__).resolve().parents[1]
#: design file -> (its MR bound, its scenario)
FILES = {"designs/controllers_quarter.toml": ("bound_mr", "iso_c_20"),
         "designs/savaresi2010.toml": ("clairvoyant", "iso_c_20")}
PREVIEWS = (0.0, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0)


def measure(path: str, previews, noise: float, duration: float | None, step: dict | None = None) -> dict:
    """The curve of one design file; ``step``: the solver's ``solver_integrator``, ``solver_substeps`` and
    ``max_iterations`` (default the evaluator's RK4 step, converged at every sample)."""
    bound_name, scenario_name = FILES[path]
    study = load_study(ROOT / path).with_overrides(duration=duration)
    scenario = study.scenarios[scenario_name]
    options = RunOptions(compile=True)
    roads: dict = {}
    objective = study.designs[bound_name].controller.problem.objective
    started = time.perf_counter()
    bound = objective_value(study.run(scenario, bound_name, None, roads, options), objective)
    bound_seconds = time.perf_counter() - started
    baseline = objective_value(study.run(scenario, study.baseline, None, roads, options), objective)
    loop = BOUND.loop(study, bound_name, scenario.model)
    moment, road, parameters = study.inputs(scenario, loop, roads)
    limits = BOUND.limits(study, bound_name, loop)
    solver = BoundOptions(shooting="ddp", smoothing=study.designs[bound_name].controller.options.smoothing,
                          **(step or {}))
    rows = []
    for preview in previews:
        for level in (0.0, noise) if noise else (0.0,):
            seen = previewed_road(loop, moment, road, level, scenario.speed, scenario.seed)
            run = solve_preview(loop, moment, road, objective, preview, seen, None, parameters, limits, solver,
                                compile=True)
            fraction = (baseline - run.objective) / (baseline - bound)
            rows.append({"preview": preview, "noise": level, "objective": run.objective, "achieved_fraction": fraction,
                         "ms_per_sample": 1e3 * run.per_sample, "ms_worst_sample": 1e3 * run.worst_sample,
                         "iterations_per_sample": run.iterations, "seconds": run.seconds})
            print(f"{path} P = {preview:g} s, noise {level:g} m: J = {run.objective:.6g}, fraction {fraction:.3f}, "
                  f"{1e3 * run.per_sample:.2f} ms a sample (longest {1e3 * run.worst_sample:.1f}), "
                  f"{run.iterations:.2f} iterations, {run.seconds:.0f} s", flush=True)
    return {"file": path, "bound": bound_name, "scenario": scenario_name, "samples": len(moment) - 1,
            "sample_time": loop.sample_time, "baseline_objective": baseline, "bound_objective": bound,
            "bound_seconds": bound_seconds, "runs": rows}


def plot(results: list[dict], out: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(figsize=(6.4, 4.0))
    for result in results:
        for level in sorted({row["noise"] for row in result["runs"]}):
            runs = [row for row in result["runs"] if row["noise"] == level]
            label = Path(result["file"]).stem + (f", noise {1e3 * level:g} mm rms" if level else "")
            axes.plot([row["preview"] for row in runs], [row["achieved_fraction"] for row in runs], "o-" if not level
                      else "s--", label=label)
    axes.axhline(1.0, color="grey", lw=0.8)
    axes.axhline(0.0, color="grey", lw=0.8)
    axes.set_xscale("symlog", linthresh=0.02)
    axes.set_xlim(0.0, 1.1)
    axes.set_xticks(PREVIEWS, [f"{value:g}" for value in PREVIEWS])
    axes.set_xlabel("preview P (s of road seen ahead)")
    axes.set_ylabel("achieved fraction of the clairvoyant bound")
    axes.set_title("Preview control: MR damper, ISO 8608 class C at 20 m/s")
    axes.legend(fontsize=8)
    figure.tight_layout()
    figure.savefig(out, dpi=120)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--file", action="append", choices=list(FILES), help="only this design file (repeatable)")
    parser.add_argument("--preview", action="append", type=float, help="s (repeatable; default 0 to 1 s)")
    parser.add_argument("--noise", type=float, default=0.0, help="m rms: also run with this preview noise")
    parser.add_argument("--duration", type=float, help="the scenario's duration, s (default the file's)")
    parser.add_argument("--solver-integrator", choices=("rk4", "exponential"), help="the receding horizon's step")
    parser.add_argument("--solver-substeps", type=int, help="its sub-steps a sample (default the design's)")
    parser.add_argument("--max-iterations", type=int, help="iLQR iterations a sample (1: the real-time iteration)")
    parser.add_argument("--json", help="write the results here")
    parser.add_argument("--plot", help="draw the curve here (PNG)")
    parser.add_argument("--results", action="append", help="an earlier run's --json to draw instead (repeatable)")
    args = parser.parse_args()
    if args.results:
        results = [result for path in args.results for result in json.loads(Path(path).read_text())]
    else:
        step = {key: value for key, value in (("solver_integrator", args.solver_integrator),
                                              ("solver_substeps", args.solver_substeps),
                                              ("max_iterations", args.max_iterations)) if value is not None}
        results = [measure(path, args.preview or PREVIEWS, args.noise, args.duration, step)
                   for path in args.file or FILES]
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=2))
    if args.plot:
        plot(results, args.plot)


if __name__ == "__main__":
    main()
