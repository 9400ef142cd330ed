"""The sample rate each family of the benchmark needs (issue 26, "sampling as a design choice").

Each causal family that applies to a vehicle of the suite (by default the quick ones, the quarter cars) is run
with its tuned gains (a leaderboard's JSON: by default the committed quick baseline; a family it has no gains for,
such as the full suite's MPCs or any family of the bigger cars, at the middle of its ranges) on the first training
realisation of each random road, sampled at each rate (by default 1, 2, 5 and 10 kHz); each run is compared with
the same family at the fastest rate. Printed for each family: the relative change of its a_w (the
vehicle's first comfort signal) and of its worst tyre's deflection rms at each rate, and the rate it needs: the
lowest rate at which both are within ``--within`` (CHOICE: 1 %) of the fastest rate's.

The runs are compiled (the suite scores compiled loops); a family's sub-steps are the vehicle's at every rate
(the RK4 sub-step shrinks with the sample time).

    PYTHONPATH=. python benchmarks/family_rates.py [--vehicle NAME ...] [--rate HZ ...] [--within 0.01] [--json OUT]

The table of docs/benchmark.md ("The rate each family needs") was made with it.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from mrcontrol.benchmark.run import refusal
from mrcontrol.benchmark.suite import Suite, read_suite
from mrcontrol.study import RunOptions, Study
from mrcontrol.study.candidates import score_run

SUITE = "benchmarks/suite.toml"
GAINS = "benchmarks/baselines/benchmark_quick.json"


def tuned_gains(path: str) -> dict[tuple[str, str], dict[str, float]]:
    """(vehicle, family) -> dotted gain name -> value, from a leaderboard's JSON."""
    cells = json.loads(Path(path).read_text())["cells"]
    return {(cell["vehicle"], cell["family"]): cell["gains"] for cell in cells if cell["applies"]}


def measure(suite: Suite, vehicle: str, rates: list[float], gains: dict, within: float) -> list[dict]:
    entry = suite.vehicles[vehicle]
    every = list(suite.families)
    families = [name for name, family in suite.families.items()
                if family.table["controller"] not in ("clairvoyant", "preview")
                and refusal(suite, entry, name, every) is None]
    study = Study.from_document(suite.document(vehicle, families), entry.file)
    roads = [road for road, scenario in study.scenarios.items() if scenario.random]
    signal = study.comfort[0]
    rows = []
    for family in families:
        values = dict(gains.get((vehicle, family), {}))
        for gain in suite.families[family].gains:
            values.setdefault(f"designs.{family}.{gain.key}", 0.5 * (gain.low + gain.high))
        figures = {}
        start = time.perf_counter()
        for rate in rates:
            sampled = study.with_values({**values, f"designs.{family}.sample_rate": rate})
            for road in roads:
                found = score_run(sampled, family, road, 0, f"rates-{vehicle}-{family}-{rate}", {},
                                  RunOptions(compile=True))
                figures[(rate, road)] = (found[signal]["a_w"], max(found[t]["rms"] for t in entry.tyres))
        fastest = max(rates)
        changes = {rate: max(max(abs(figures[(rate, r)][i] / figures[(fastest, r)][i] - 1.0) for i in (0, 1))
                             for r in roads) for rate in rates}
        needed = min(rate for rate in rates if all(changes[r] <= within for r in rates if r >= rate))
        rows.append({"vehicle": vehicle, "family": family, "changes": {f"{r:g}": changes[r] for r in rates},
                     "needed": needed, "seconds": time.perf_counter() - start})
        print(f"{vehicle:18s} {family:16s} " + "  ".join(f"{r / 1000:g} kHz {changes[r]:7.2%}" for r in rates)
              + f"   needs {needed / 1000:g} kHz", flush=True)
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rate", type=float, action="append", help="Hz (repeatable; default 1, 2, 5, 10 kHz)")
    parser.add_argument("--within", type=float, default=0.01, help="relative change allowed (default 0.01)")
    parser.add_argument("--gains", default=GAINS, help="a leaderboard JSON whose tuned gains are run")
    parser.add_argument("--vehicle", action="append", help="a vehicle of the suite (default: the quick ones)")
    parser.add_argument("--json", help="write the rows here")
    args = parser.parse_args()
    rates = sorted(args.rate or [1000.0, 2000.0, 5000.0, 10000.0])
    suite = read_suite(SUITE)
    vehicles = args.vehicle or [name for name, v in suite.vehicles.items() if v.quick]
    gains = tuned_gains(args.gains)
    rows = [row for vehicle in vehicles for row in measure(suite, vehicle, rates, gains, args.within)]
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
