"""Sampling as a design choice: the frequency benchmark of designs/savaresi2010.toml at the sample rates ECUs use.

For each rate (1, 2, 5 and 10 kHz by default) every causal law of the file is sampled at it (the file's top-level
``sample_rate``; the bound is left out: it is the same optimum at every rate) and ``mrcontrol gain``'s benchmark is
run on its 30 default frequencies. Printed for each rate, against the published ordering (Savaresi et al. 2010,
ch. 6; Savaresi & Spelta 2007, ASME J. Dyn. Syst. Meas. Control 129(4)):

- the frequencies where skyhook's and ADD's body-acceleration gains cross (published: once, skyhook below ADD
  below the crossover and ADD below skyhook above it);
- the mean body-acceleration gain of skyhook and ADD between 3 and 8 Hz (issue 26: 165 against 142 at 1 kHz,
  ADD above skyhook there, against the published ordering);
- SH-ADD's largest ratio to the lower of the two over the frequencies (published: within a few per cent);
- the comfort band index of each law relative to passive_hard.

    PYTHONPATH=. python benchmarks/savaresi_sampling.py [--rate HZ ...] [--json OUT]

The table of docs/benchmark.md ("Sampling as a design choice") was made with it.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from mrcontrol.frequency import crossover, gain_benchmark
from mrcontrol.study import RunOptions, load_study

FILE = "designs/savaresi2010.toml"
SIGNAL = "body_acceleration"
LAWS = ("passive_soft", "passive_hard", "skyhook", "groundhook", "add", "sh_add", "pdd")


def measure(rate: float) -> dict:
    study = load_study(FILE, {"sample_rate": rate}).only(LAWS)
    start = time.perf_counter()
    result = gain_benchmark(study, options=RunOptions())
    seconds = time.perf_counter() - start
    frequencies = np.asarray(result["frequencies_hz"])
    gains = {entry["name"]: np.asarray(entry["gain"][SIGNAL]) for entry in result["designs"]}
    band = (frequencies >= 3.0) & (frequencies <= 8.0)
    lower = np.minimum(gains["skyhook"], gains["add"])
    return {"rate_hz": rate, "seconds": seconds,
            "crossovers_hz": crossover(result, "skyhook", "add", SIGNAL),
            "mean_gain_3_8_hz": {name: float(gains[name][band].mean()) for name in ("skyhook", "add", "sh_add")},
            "sh_add_over_lower": float((gains["sh_add"] / lower).max()),
            "sh_add_over_lower_at_hz": float(frequencies[int(np.argmax(gains["sh_add"] / lower))]),
            "comfort_index": {entry["name"]: entry["indices"]["comfort"] for entry in result["designs"]}}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rate", type=float, action="append", help="Hz (repeatable; default 1000 2000 5000 10000)")
    parser.add_argument("--json", help="write the figures as JSON")
    args = parser.parse_args()
    found = []
    for rate in args.rate or (1000.0, 2000.0, 5000.0, 10000.0):
        entry = measure(rate)
        found.append(entry)
        mean = entry["mean_gain_3_8_hz"]
        print(f"{rate:7.0f} Hz: skyhook/ADD cross at {', '.join(f'{f:.2f}' for f in entry['crossovers_hz'])} Hz; "
              f"3-8 Hz mean gain skyhook {mean['skyhook']:.1f}, ADD {mean['add']:.1f}, SH-ADD {mean['sh_add']:.1f}; "
              f"SH-ADD / lower up to {entry['sh_add_over_lower']:.3f} (at {entry['sh_add_over_lower_at_hz']:.2f} Hz); "
              "comfort " + ", ".join(f"{k} {v:.3f}" for k, v in entry["comfort_index"].items())
              + f" ({entry['seconds']:.0f} s)", flush=True)
    if args.json:
        with open(args.json, "w", encoding="utf-8") as stream:
            json.dump(found, stream, indent=1)


if __name__ == "__main__":
    main()
