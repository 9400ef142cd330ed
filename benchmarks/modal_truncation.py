"""Whether seed 001's flexible body may drop more bending modes (issue 30, item 1): each scored index of
every design of designs/stutz2011.toml on its flexible scenarios with the beam truncated at lower
frequencies (the model's ``beam.max_bending_frequency``, 350 Hz as given), against the model as given,
and the run's cost, both on the exponential integrator.

The truncation is a key of the vehicle file; a design file cannot set it on one of its vehicles alone
(a ``model.`` override sets every vehicle file of the study, and the rigid one has no beam), so the
loops are built here on the truncated vehicle with each design's own controller, dampers and sub-steps.

Run: python benchmarks/modal_truncation.py [--cutoffs 250 150 100 60] [--duration 10] [--json]
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DESIGN = ROOT / "designs/stutz2011.toml"
FLEXIBLE = ("paved_flexible", "asphalt_flexible", "bump_flexible")


def _loop(study, name: str, vehicle):
    from mrcontrol.closedloop import ClosedLoop

    spec = study.designs[name]
    dampers = study.dampers_on(vehicle) if spec.actuation == "mr" else {}
    actuators = tuple(study.damper_keys(vehicle)) or vehicle.corner_names if spec.actuation == "active" else ()
    design_vehicle = study.vehicle(spec.design_model) if spec.design_model else None
    return ClosedLoop(vehicle, dampers=dampers, actuators=actuators, controller=spec.controller,
                      force_map=spec.force_map, sample_time=spec.sample_time, substeps=spec.substeps,
                      design_vehicle=design_vehicle, keep_passive=spec.keep_passive, integrator="exponential")


def measure(cutoffs, duration: float) -> dict:
    from mrcontrol.indices import signal_indices
    from mrcontrol.study import load_study, road_inputs
    from mrcontrol.study.load import vehicle_from

    study = load_study(DESIGN).with_overrides(duration=duration)
    causal = [name for name, design in study.designs.items() if not design.runner.is_bound]
    rows = {}
    for cutoff in [None, *cutoffs]:
        found, seconds = {}, []
        for scenario_name in FLEXIBLE:
            scenario = study.scenarios[scenario_name]
            overrides = () if cutoff is None else (("beam.max_bending_frequency", float(cutoff)),)
            vehicle = vehicle_from(scenario.model, overrides)
            for name in causal:
                loop = _loop(study, name, vehicle)
                grid = loop.time_grid(scenario.duration)
                road = road_inputs(vehicle, scenario.road, grid, scenario.speed, scenario.seed)
                loop.simulate(grid, road)
                started = time.perf_counter()
                response = loop.simulate(grid, road)
                seconds.append(time.perf_counter() - started)
                indices = signal_indices({signal: response[signal] for signal in study.signals}, loop.sample_time)
                for signal, values in indices.items():
                    for index, value in values.items():
                        found[(scenario_name, name, signal, index)] = value
        rows[cutoff] = {"states": vehicle.plant().nstates, "indices": found, "seconds": statistics.median(seconds)}
    given = rows[None]
    table = []
    for cutoff, row in rows.items():
        worst, where = 0.0, ""
        for key, value in given["indices"].items():
            difference = abs(row["indices"][key] / value - 1) if value else 0.0
            if difference > worst:
                worst, where = difference, "/".join(key)
        table.append({"max_bending_frequency_hz": 350.0 if cutoff is None else cutoff, "states": row["states"],
                      "median_run_s": row["seconds"], "largest_difference": worst, "where": where})
    return {"duration_s": duration, "rows": table}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cutoffs", type=float, nargs="*", default=[250.0, 150.0, 100.0, 60.0])
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    result = measure(args.cutoffs, args.duration)
    if args.json:
        print(json.dumps(result, indent=1))
        return 0
    print(f"{'cut-off Hz':>10} {'states':>6} {'median run s':>12} {'largest difference':>18}  where")
    for row in result["rows"]:
        print(f"{row['max_bending_frequency_hz']:>10g} {row['states']:>6} {row['median_run_s']:>12.4f} "
              f"{row['largest_difference']:>18.2e}  {row['where']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
