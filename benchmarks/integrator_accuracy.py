"""Accuracy of the exponential integrator against RK4 on every design file (issue 30, item 1).

Each design file is scored three ways (``Study.evaluate``, what ``mrcontrol simulate --json`` prints),
on the same roads:

- ``rk4``: the file as it is (the default path, every design's own sub-steps);
- ``exponential``: ``integrator = "exponential"`` for every design (the file-level key, set by
  ``load_study``'s overrides);
- ``converged``: RK4 with every causal design's sub-steps ``--factor`` times (default 4) those its loop
  takes on its scenarios (a bound keeps its own: its cached solution is replayed).

For each file it gives the largest relative difference of any index (rms, max and d_rms of every scored
signal of every design on every scenario) of ``exponential`` against ``rk4`` and against ``converged``,
and of ``rk4`` against ``converged`` (how far the default path itself is from convergence), with where;
and the wall time of each scoring (compiled loops, cache warm after the first).

Run: python benchmarks/integrator_accuracy.py [designs/x.toml ...] [--factor 4] [--duration S] [--json]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _score(path: Path, overrides: dict, duration: float | None) -> tuple[dict, float]:
    from mrcontrol.study import RunOptions, load_study

    study = load_study(path, overrides=overrides).with_overrides(duration=duration)
    started = time.perf_counter()
    results = study.evaluate(None, options=RunOptions(compile=None))
    return results.to_json(), time.perf_counter() - started


def _indices(result: dict) -> dict:
    """``(scenario, design, signal, index) -> value`` of a scoring's JSON."""
    found = {}
    for scenario in result["scenarios"]:
        for design in scenario["designs"]:
            for signal, values in design.get("indices", {}).items():
                for index, value in values.items():
                    found[(scenario["name"], design["name"], signal, index)] = value
    return found


def _worst(found: dict, reference: dict) -> tuple[float, str]:
    """The largest relative difference between two scorings' indices, and where."""
    worst, where = 0.0, ""
    for key, value in reference.items():
        other = found[key]
        scale = max(abs(value), abs(other))
        difference = abs(other - value) / scale if scale else 0.0
        if difference > worst:
            worst, where = difference, "/".join(key)
    return worst, where


def _converged_substeps(path: Path, factor: int, duration: float | None) -> dict:
    """``designs.NAME.substeps`` -> ``factor`` times the most sub-steps its loops take on its scenarios."""
    from mrcontrol.study import RunOptions, load_study

    study = load_study(path).with_overrides(duration=duration)
    overrides = {}
    for name, design in study.designs.items():
        if design.runner.is_bound:
            continue
        most = 0
        for scenario in study.scenarios.values():
            if design.scenarios is not None and scenario.name not in design.scenarios:
                continue
            loop = study.closed_loop(name, scenario.model, start=scenario.start, options=RunOptions(compile=False))
            most = max(most, loop.substeps)
        overrides[f"designs.{name}.substeps"] = factor * most
    return overrides


def measure(path: Path, factor: int = 4, duration: float | None = None) -> dict:
    """The three scorings of design file ``path`` and their largest index differences."""
    rk4, rk4_s = _score(path, {}, duration)
    exponential, exponential_s = _score(path, {"integrator": "exponential"}, duration)
    converged, converged_s = _score(path, _converged_substeps(path, factor, duration), duration)
    rk4, exponential, converged = _indices(rk4), _indices(exponential), _indices(converged)
    figures = {"file": str(path.relative_to(ROOT) if path.is_absolute() else path), "indices": len(rk4),
               "seconds": {"rk4": rk4_s, "exponential": exponential_s, "converged": converged_s}}
    for name, (found, reference) in {"exponential_vs_rk4": (exponential, rk4),
                                     "exponential_vs_converged": (exponential, converged),
                                     "rk4_vs_converged": (rk4, converged)}.items():
        worst, where = _worst(found, reference)
        figures[name] = {"difference": worst, "where": where}
    return figures


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("files", nargs="*", type=Path)
    parser.add_argument("--factor", type=int, default=4, help="the converged RK4's sub-steps over the design's")
    parser.add_argument("--duration", type=float, help="every scenario's duration, s (default the file's)")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    files = args.files or sorted((ROOT / "designs").glob("*.toml"))
    table = []
    for path in files:
        print(f"integrator_accuracy: {path}", file=sys.stderr, flush=True)
        table.append(measure(path.resolve(), args.factor, args.duration))
    if args.json:
        print(json.dumps(table, indent=1))
        return 0
    print(f"{'file':<40} {'indices':>7}  {'exp vs rk4':>10}  {'exp vs conv':>11}  {'rk4 vs conv':>11}  "
          "where (exp vs rk4)")
    for row in table:
        figures = [row[key]["difference"] for key in ("exponential_vs_rk4", "exponential_vs_converged",
                                                      "rk4_vs_converged")]
        print(f"{row['file']:<40} {row['indices']:>7}  {figures[0]:>10.2e}  {figures[1]:>11.2e}  {figures[2]:>11.2e}  "
              f"{row['exponential_vs_rk4']['where']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
