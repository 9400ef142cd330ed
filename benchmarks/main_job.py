"""The README's main job timed beside the hand-written C reference (issue 30, item 4).

The main job is ``mrcontrol report designs/stutz2011.toml --out DIR`` (every scenario, every design, its 20
road realisations and its clairvoyant bounds). It is timed as a user runs it, a fresh process each time:

- **cold**: with an empty cache folder (``MRCONTROL_CACHE_DIR`` a new folder): every loop compiled, every bound
  solved;
- **warm**: again on the same cache folder (loops loaded, bounds' solutions read back);

and, just before each, the benchmark's hand-written C quarter car (``mrcontrol.speed.c_reference``: the 10-s run
of ``designs/benchmark_quarter_skyhook.toml``, ``-O2``, the median of ``--repeats``), so that the figures to hold
are the ratios measured in one run on a machine whose speed changes by 2x from hour to hour: issue 30 asks the
warm job in at most 5 000 C runs and the cold one in at most 15 000.

    python benchmarks/main_job.py [--repeats 20] [--skip-cold] [--json]

Needs a C compiler (the reference, and the compiled loops the job uses by default).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DESIGN = "designs/stutz2011.toml"
#: issue 30's figures: the main job in C-reference runs
WARM_TARGET, COLD_TARGET = 5000, 15000


def c_run_ms(repeats: int) -> float:
    """The hand-written C reference's median 10-s run, ms (the same call ``mrcontrol bench`` makes)."""
    from mrcontrol import speed

    study = speed._study()
    loop = study.closed_loop("skyhook")
    time_grid, inputs = speed._road(study, loop, seed=1)
    found = speed.c_reference(loop.vehicle, loop.dampers["wheel"], time_grid,
                              {"road": inputs["road"], "road_velocity": inputs["road_velocity"]}, loop.substeps,
                              repeats)
    if found is None:
        raise SystemExit("main_job: no C compiler found (the reference and the compiled loops need one)")
    return found[0]


def report_seconds(cache: Path, out: Path) -> float:
    """Wall time of ``mrcontrol report`` in a fresh process on the cache folder ``cache``; the process dies with
    this script however it ends (SIGKILL included: ``mrcontrol.execution``'s worker set-up, the kernel's
    parent-death signal), and with it its own workers."""
    from mrcontrol import execution

    environment = {**os.environ, "MRCONTROL_CACHE_DIR": str(cache)}
    parent = os.getpid()
    started = time.perf_counter()
    subprocess.run([sys.executable, "-m", "mrcontrol", "report", DESIGN, "--out", str(out)], cwd=ROOT,
                   env=environment, check=True, stdout=subprocess.DEVNULL,
                   preexec_fn=lambda: execution._worker_signals(parent))
    return time.perf_counter() - started


def measure(repeats: int = 20, cold: bool = True) -> dict:
    """The job cold (unless ``cold`` is false: then on the cache folder of the environment) and warm, each after
    a C reference measurement; the ratios."""
    result: dict = {"design": DESIGN, "cores": os.cpu_count()}
    with tempfile.TemporaryDirectory() as folder:
        cache = Path(folder) / "cache" if cold else Path(os.environ.get("MRCONTROL_CACHE_DIR", Path(folder)))
        passes = (("cold", folder + "/cold"), ("warm", folder + "/warm")) if cold else (("warm", folder + "/warm"),)
        if not cold:
            report_seconds(cache, Path(folder) / "first")   # the cache made warm, untimed
        for name, out in passes:
            c_ms = c_run_ms(repeats)
            seconds = report_seconds(cache, Path(out))
            result[f"{name}_s"] = seconds
            result[f"{name}_c_ms"] = c_ms
            result[f"{name}_over_c"] = seconds * 1e3 / c_ms
    result["targets"] = {"warm_over_c": WARM_TARGET, "cold_over_c": COLD_TARGET}
    return result


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=20, help="C reference runs per measurement (median)")
    parser.add_argument("--skip-cold", action="store_true",
                        help="time the warm job only (on MRCONTROL_CACHE_DIR, made warm by an untimed first run)")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    result = measure(args.repeats, cold=not args.skip_cold)
    if args.json:
        print(json.dumps(result, indent=1))
        return 0
    for name, target in (("cold", COLD_TARGET), ("warm", WARM_TARGET)):
        if f"{name}_s" in result:
            print(f"{name}: {result[f'{name}_s']:.1f} s = {result[f'{name}_over_c']:.0f} C reference runs "
                  f"({result[f'{name}_c_ms']:.2f} ms each; issue 30's target {target})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
