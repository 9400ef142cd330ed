"""A 100 000-row sweep result written as Parquet and read back (issue 29, item 5), against the CSV.

The rows: a real sweep of designs/ajayi.toml (highway_80, 0.3 s, its five designs on two speeds: 59 columns, its
floats, the comfort bands as words), repeated with a distinct seed column and every float moved by a few parts in
10^9 until there are ROWS rows, as a grid of that size gives them. Timed, the best of REPEATS: the rows
(``SweepResult.write``) to a ``.parquet`` file and back into a pandas frame (``pandas.read_parquet``), and, once,
the same to and from CSV; the frame read back from Parquet is checked equal to the CSV's. Each time is the wall
time and this process's CPU time (on a machine that others share, the CPU time is what the work takes; the
load average is printed beside them). Needs pandas and pyarrow.

Run: python benchmarks/parquet_speed.py [--rows N] [--repeats N]
"""

from __future__ import annotations

import argparse
import functools
import os
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DESIGN = ROOT / "designs/ajayi.toml"


def sweep_rows(count: int):
    """``count`` rows shaped as a sweep of ajayi.toml gives them (a :class:`~mrcontrol.sweep.SweepResult`)."""
    from mrcontrol.study import RunOptions, load_study
    from mrcontrol.sweep import SweepResult, sweep

    found = sweep(load_study(DESIGN), ["scenarios.highway_80.speed=10:20:2"], ["highway_80"],
                  options=RunOptions(duration=0.3, compile=False))
    rows = []
    for number in range(count):
        row = found[number % len(found)]
        scale = 1.0 + 1e-9 * (number // len(found))
        rows.append({"scenarios.highway_80.seed": number // len(found),
                     **{key: value * scale if isinstance(value, float) else value for key, value in row.items()}})
    return SweepResult(rows, found.baseline, found.parameters, found.file)


def best_of(repeats: int, action) -> tuple[float, float, object]:
    """The shortest wall time and CPU time of ``repeats`` calls of ``action`` and what the last returned."""
    walls, cpus, value = [], [], None
    for _ in range(repeats):
        wall, cpu = time.perf_counter(), time.process_time()
        value = action()
        walls.append(time.perf_counter() - wall)
        cpus.append(time.process_time() - cpu)
    return min(walls), min(cpus), value


def measure(count: int, repeats: int) -> dict:
    import pandas

    rows = sweep_rows(count)
    found: dict = {"rows": len(rows), "load_average": os.getloadavg()[0] if hasattr(os, "getloadavg") else None}
    with tempfile.TemporaryDirectory() as folder:
        frames = {}
        for kind, times in (("parquet", repeats), ("csv", 1)):
            path = Path(folder) / f"rows.{kind}"
            read = functools.partial(pandas.read_parquet if kind == "parquet" else pandas.read_csv, path)
            write = functools.partial(rows.write, path)
            found[f"{kind}_write_s"], found[f"{kind}_write_cpu_s"], _ = best_of(times, write)
            found[f"{kind}_read_s"], found[f"{kind}_read_cpu_s"], frames[kind] = best_of(times, read)
            found[f"{kind}_bytes"] = path.stat().st_size
    pandas.testing.assert_frame_equal(frames["parquet"], frames["csv"])
    found["columns"] = len(frames["parquet"].columns)
    print(f"{found['rows']} rows x {found['columns']} columns (Parquet: best of {repeats}; load average "
          f"{found['load_average']:.1f} on {os.cpu_count()} cores):")
    for kind in ("parquet", "csv"):
        wall, cpu = found[f"{kind}_write_s"] + found[f"{kind}_read_s"], found[f"{kind}_write_cpu_s"] + found[
            f"{kind}_read_cpu_s"]
        found[f"{kind}_s"], found[f"{kind}_cpu_s"] = wall, cpu
        print(f"  {kind:7s} write {found[f'{kind}_write_s']:.3f} s + read {found[f'{kind}_read_s']:.3f} s = "
              f"{wall:.3f} s wall; CPU {found[f'{kind}_write_cpu_s']:.3f} + {found[f'{kind}_read_cpu_s']:.3f} = "
              f"{cpu:.3f} s; {found[f'{kind}_bytes'] / 1e6:.1f} MB")
    print("  the Parquet file read back equals the CSV: yes; written and read back under a second: "
          f"{'yes' if found['parquet_s'] < 1.0 else 'no'} (wall), {'yes' if found['parquet_cpu_s'] < 1.0 else 'no'} "
          "(CPU)")
    return found


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rows", type=int, default=100_000)
    parser.add_argument("--repeats", type=int, default=3)
    arguments = parser.parse_args()
    measure(arguments.rows, arguments.repeats)
