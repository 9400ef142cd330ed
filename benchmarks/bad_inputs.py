"""Bad inputs tried as a new user would (issue 16), with the outcome of each, by class.

Each case runs ``python -m mrcontrol ...`` in a fresh folder holding a copy of the
project's models, designs and data, with a 4 GB address-space limit and a 120 s
timeout, and is classed by what came out:

- ``error``: exit 2 and one line on standard error, no traceback (what a bad input must give);
- ``warning``: exit 0 with the expected ``warning:`` line (a run that is valid but suspicious);
- ``traceback``, ``runaway`` (killed by the limit or the timeout), ``silent`` (exit 0, no word),
  ``repeated`` (the error printed more than once) or ``other``.

The classes of issue 28 (``cache``, ``workers``, ``outputs``, ``estimates``, ``disk``, ``resume``,
``locks``, ``dask``, ``leftovers``: ``benchmarks/bad_inputs_28.py``) add cases that act on their run (kill
it, fill its disk, start a second one) and say their own outcome: ``ok`` where the run did what it should,
else what went wrong (``left running``, ``different``, ``deleted``, ``half-written``, ...), or ``skipped``
where this machine cannot try it (a small file system needs root; a lost worker needs Dask).

Run: ``python benchmarks/bad_inputs.py [--only CLASS]``; prints a table of class x outcome
and the cases that did not give what they should. Takes several minutes on two cores.
"""

from __future__ import annotations

import argparse
import collections
import os
import re
import resource
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from bad_inputs_28 import Context
from bad_inputs_28 import cases as issue_28_cases

ROOT = Path(__file__).resolve().parents[1]
QUARTER = "designs/benchmark_quarter_skyhook.toml"
CONTROLLERS = "designs/controllers_quarter.toml"
FAST = ["--duration", "0.5"]


def _limit():  # in the child: 4 GB of address space
    resource.setrlimit(resource.RLIMIT_AS, (4 << 30, 4 << 30))


def variant(folder: Path, source: str, name: str, old: str, new: str) -> str:
    """A copy of ``source`` (relative to the folder) with ``old`` replaced by ``new``, beside it."""
    path = folder / source
    text = path.read_text()
    assert old in text, (source, old)
    target = path.with_name(name)
    target.write_text(text.replace(old, new, 1))
    return str(target.relative_to(folder))


def cases(folder: Path) -> list[tuple[str, str, list[str], str]]:
    """``(class, what, argv, expected)``: expected is "error" or a warning's pattern."""
    v = lambda *a: variant(folder, *a)  # noqa: E731
    (folder / "sub").mkdir()
    os.mkfifo(folder / "pipe.csv")
    (folder / "rear_front.csv").write_text("time,rear,front\n0,0,0\n1,0.01,0\n10,0,0.01\n")
    (folder / "extra.csv").write_text("time,wheel,other\n0,0,0\n1,0.01,0\n10,0,0.01\n")
    (folder / "wrong.csv").write_text("time,front\n0,0\n1,0.01\n10,0\n")
    (folder / "slow.csv").write_text("time,acceleration\n" + "".join(f"{t},{(-1) ** t}\n" for t in range(40)))
    (folder / "short.csv").write_text("time,acceleration\n"
                                      + "".join(f"{t * 1e-3},{(-1) ** t}\n" for t in range(17)))
    (folder / "huge.csv").write_text("time,acceleration\n" + "".join(f"{t * 1e-3},1e200\n" for t in range(2000)))
    return [
        # 1. sizes
        ("size", "duration typo", ["simulate", QUARTER, "--duration", "1e9"], "error"),
        ("size", "sweep COUNT", ["sweep", QUARTER, "--param", "designs.skyhook.command_max=1:2:100000000000",
                                 "--out", "s.csv"], "error"),
        ("size", "sweep grid product", ["sweep", QUARTER, "--param", "scenarios.iso_c_20.speed=1:2:30000",
                                        "--param", "scenarios.iso_c_20.seed=1:100000:100000", "--out", "s.csv"],
         "error"),
        ("size", "gain --frequencies COUNT", ["gain", QUARTER, "--frequencies", "1:10:10000000000"], "error"),
        ("size", "report --realisations", ["report", QUARTER, "--realisations", "100000000000", "--out", "r"],
         "error"),
        ("size", "tune --realisations", ["tune", CONTROLLERS, "--design", "skyhook", "--param",
                                         "designs.skyhook.c_sky=0:10000", "--realisations", "100000000000"],
         "error"),
        ("size", "tune --evaluations", ["tune", CONTROLLERS, "--design", "skyhook", "--param",
                                        "designs.skyhook.c_sky=0:10000", "--evaluations", "100000000000"],
         "error"),
        ("size", "pareto COUNT", ["pareto", CONTROLLERS, "--axes", "a_w,ratio(tyre_deflection.rms)", "--design",
                                  "skyhook", "--param", "designs.skyhook.c_sky=0:10000:100000000000",
                                  "--out", "f.csv"], "error"),
        ("size", "pareto grid product", ["pareto", CONTROLLERS, "--axes", "a_w,ratio(tyre_deflection.rms)",
                                         "--design", "skyhook", "--param", "designs.skyhook.c_sky=0:10000:100000",
                                         "--param", "designs.skyhook.c_min=0:100:100000", "--out", "f.csv"],
         "error"),
        ("size", "bench --repeats", ["bench", "--repeats", "100000000000"], "error"),
        ("size", "bench --batch", ["bench", "--batch", "100000000000"], "error"),
        ("size", "road --wheels", ["road", "iso8608", "--class", "C", "--wheels", "100000000", "--out", "r.csv"],
         "error"),
        ("size", "road FFT length (band low edge)", ["road", "iso8608", "--class", "C", "--band", "1e-12", "10",
                                                     "--out", "r.csv"], "error"),
        ("size", "damper cycle length", ["damper", "models/dampers/shen2005.toml", "--amplitude", "0.01",
                                         "--frequency", "1e-9"], "error"),
        ("size", "count in a file (realisations)", ["report", v(QUARTER, "realisations.toml", "[scoring]",
                                                    "[report]\nrealisations = 100000000000\n\n[scoring]"),
                                                    "--out", "r"], "error"),
        ("size", "count in a file (substeps)", ["simulate", v(QUARTER, "substeps.toml", "sample_rate = 1000.0",
                                                "sample_rate = 1000.0\nsubsteps = 100000000000")], "error"),
        ("size", "count in a file (beam elements)", ["modes", v("models/stutz2011_flexible.toml", "beam.toml",
                                                     "wheelbase_elements = ", "wheelbase_elements = 100000000 #")],
         "error"),
        ("size", "device as a model", ["modes", "/dev/zero"], "error"),
        ("size", "device as a CSV", ["comfort", "/dev/zero"], "error"),
        ("size", "device as a road file", ["simulate", QUARTER, "--road-file", "/dev/urandom"], "error"),
        ("size", "pipe as a CSV", ["comfort", "pipe.csv"], "error"),
        ("size", "folder as a design", ["simulate", "sub"], "error"),
        ("size", "folder as a check file", ["check", "sub", "--against", "sub"], "error"),
        # 2. numeric edges
        ("numeric", "duration inf", ["simulate", QUARTER, "--duration", "inf"], "error"),
        ("numeric", "duration nan", ["simulate", QUARTER, "--duration", "nan"], "error"),
        ("numeric", "duration 0", ["simulate", QUARTER, "--duration", "0"], "error"),
        ("numeric", "duration 1e-300", ["simulate", QUARTER, "--duration", "1e-300"], "error"),
        ("numeric", "road --duration inf", ["road", "iso8608", "--class", "C", "--duration", "inf", "--out",
                                            "r.csv"], "error"),
        ("numeric", "road --duration 1e12", ["road", "iso8608", "--class", "C", "--duration", "1e12", "--out",
                                             "r.csv"], "error"),
        ("numeric", "road --speed 1e-300", ["road", "iso8608", "--class", "C", "--speed", "1e-300", "--out",
                                            "r.csv"], "error"),
        ("numeric", "road --sample-rate 1e300", ["road", "iso8608", "--class", "C", "--sample-rate", "1e300",
                                                 "--out", "r.csv"], "error"),
        ("numeric", "speed 1e-300 in a file", ["simulate", v(QUARTER, "slow.toml", "speed = 20.0",
                                               "speed = 1e-300")] + FAST, "error"),
        ("numeric", "speed 1e300 in a file", ["simulate", v(QUARTER, "fast.toml", "speed = 20.0",
                                              "speed = 1e300")] + FAST, "error"),
        ("numeric", "sample rate 1e-300", ["simulate", v(QUARTER, "rate0.toml", "sample_rate = 1000.0",
                                           "sample_rate = 1e-300")], "error"),
        ("numeric", "sample rate 1e12", ["simulate", v(QUARTER, "rate1.toml", "sample_rate = 1000.0",
                                         "sample_rate = 1e12")], "error"),
        ("numeric", "vanishing mass", ["simulate", QUARTER.replace("benchmark_quarter_skyhook", "tiny"),
                                       ] + FAST, "error"),
        ("numeric", "vanishing mass (modes)", ["modes", "models/tiny_quarter.toml"], "error"),
        ("numeric", "huge stiffness", ["modes", v("models/sosthene2018_quarter.toml", "stiff_quarter.toml",
                                                  "tyre_stiffness = 275358.0", "tyre_stiffness = 1e308")],
         r"warning: .*tyre_stiffness.* above 1e\+07 N/m"),   # valid, no car's: warned (mrcontrol/sanity.py)
        ("numeric", "damper --frequency inf", ["damper", "models/dampers/shen2005.toml", "--amplitude", "0.01",
                                               "--frequency", "inf"], "error"),
        ("numeric", "damper --amplitude 1e300", ["damper", "models/dampers/shen2005.toml", "--amplitude",
                                                 "1e300", "--frequency", "1"], "error"),
        ("numeric", "damper --frequency 1e12", ["damper", "models/dampers/shen2005.toml", "--amplitude",
                                                "0.01", "--frequency", "1e12"], "error|above 10 m/s"),
        ("numeric", "gain --frequencies 1:inf:3", ["gain", QUARTER, "--frequencies", "1:1e999:3"], "error"),
        ("numeric", "gain --frequencies 1e-12:1:2", ["gain", QUARTER, "--frequencies", "1e-12:1:2"], "error"),
        ("numeric", "comfort values that overflow", ["comfort", "huge.csv"], "error"),
        ("numeric", "sweep --workers 0", ["sweep", QUARTER, "--param", "scenarios.iso_c_20.speed=10:20:2",
                                          "--workers", "0", "--out", "s.csv"], "error"),
        ("numeric", "sweep value the worker rejects (once)",
         ["sweep", QUARTER, "--param", "scenarios.iso_c_20.speed=1e-300,20", "--duration", "0.5",
          "--executor", "local", "--workers", "2", "--out", "s.csv"], "error"),
        ("numeric", "report error in a worker (once)",
         ["report", v(QUARTER, "worker.toml", "speed = 20.0", "speed = 1e-300"), "--executor", "local",
          "--workers", "2", "--duration", "0.5", "--out", "r"], "error"),
        # 3. physical sanity
        ("sanity", "bump after the run", ["simulate", v(QUARTER, "late.toml",
                                          'road = { kind = "iso8608", class = "C" }',
                                          'road = { kind = "bump", preset = "seed_001", start = 20.0 }')] + FAST,
         "error|bump"),
        ("sanity", "band above half the sampling rate", ["road", "iso8608", "--class", "C", "--band", "30", "40",
                                                         "--sample-rate", "100", "--duration", "2",
                                                         "--out", "r.csv"], "half the sampling rate"),
        ("sanity", "bump after the run (road)", ["road", "bump", "--preset", "seed_001", "--start", "20",
                                                 "--duration", "2", "--out", "r.csv"], "after the end"),
        ("sanity", "controller at 1 Hz", ["simulate", v(QUARTER, "slowctl.toml", 'controller = "skyhook_on_off"',
                                          'controller = "skyhook_on_off"\nsample_rate = 1.0')], "natural frequency"),
        ("sanity", "comfort record at 1 Hz", ["comfort", "slow.csv"], "sampl"),
        ("sanity", "comfort record of 16 ms", ["comfort", "short.csv"], "short"),
        ("sanity", "damper cycle not settled", ["damper", v("models/dampers/lai_liao2002.toml", "slow_lag.toml",
                                                "time_constant = ", "time_constant = 100.0 #"),
                                                "--amplitude", "0.01", "--frequency", "10", "--command", "1"],
         "did not settle"),
        ("sanity", "speed 1e300 (road command)", ["road", "iso8608", "--class", "C", "--speed", "1e300", "--out",
                                                  "r.csv"], "nothing of it is realised"),
        # 4. road CSV columns
        ("columns", "time,rear,front for a half car", ["simulate", "designs/stutz2011.toml", "--scenario",
                                                       "paved_rigid", "--road-file", "rear_front.csv"]
         + FAST, "ok"),
        ("columns", "an extra column", ["simulate", QUARTER, "--road-file", "extra.csv"] + FAST, "error"),
        ("columns", "a missing column", ["simulate", "designs/stutz2011.toml", "--road-file", "wrong.csv"] + FAST,
         "error"),
    ]


def classify(result: subprocess.CompletedProcess | None, expected: str) -> str:
    if result is None:
        return "runaway"
    err = result.stderr
    if "Traceback" in err:
        return "runaway" if "MemoryError" in err else "traceback"
    if result.returncode in (-9, 137) or "MemoryError" in err:
        return "runaway"
    lines = [line for line in err.splitlines() if line.strip() and "warning" not in line]
    if result.returncode == 2:
        if len(lines) > 1:
            return "repeated"
        return "error" if "error" in expected else "other"
    if result.returncode == 0:
        if expected == "ok":
            return "ok"
        if expected != "error" and re.search(expected.replace("error|", ""), err):
            return "warning"
        return "silent"
    return "other"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", help="only this class")
    args = parser.parse_args()
    folder = Path(tempfile.mkdtemp(prefix="mrcontrol-bad-"))
    for name in ("models", "designs", "data", "benchmarks"):
        shutil.copytree(ROOT / name, folder / name)
    variant(folder, "models/sosthene2018_quarter.toml", "tiny_quarter.toml", "wheel_mass = 28.0",
            "wheel_mass = 1e-300")
    variant(folder, QUARTER, "tiny.toml", "sosthene2018_quarter.toml", "tiny_quarter.toml")
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    table: dict[str, collections.Counter] = collections.defaultdict(collections.Counter)
    wrong = []
    context = Context(folder, env, classify, _limit)
    for kind, what, argv, expected in cases(folder) + issue_28_cases(folder):
        if args.only and kind != args.only:
            continue
        if callable(argv):   # a case of issue 28 that acts on its run: it says its own outcome
            outcome, tail = argv(context)
        else:
            result = context.run(argv, timeout=120, preexec_fn=_limit)
            outcome = classify(result, expected)
            tail = "" if result is None else (result.stderr.strip().splitlines() or [""])[-1][:160]
        table[kind][outcome] += 1
        good = outcome == ("ok" if expected == "ok" else "warning" if "error" not in expected else "error") or (
            expected.startswith("error|") and outcome in ("error", "warning"))
        mark = "skip" if outcome == "skipped" else "ok  " if good else "BAD "
        print(f"{mark} {kind:<9} {outcome:<12} {what}: {tail}", flush=True)
        if not good and outcome != "skipped":
            wrong.append(what)
    outcomes = sorted({o for counts in table.values() for o in counts})
    print("\n| class | " + " | ".join(outcomes) + " | total |")
    print("|---|" + "---|" * (len(outcomes) + 1))
    for kind, counts in table.items():
        print(f"| {kind} | " + " | ".join(str(counts[o]) for o in outcomes) + f" | {sum(counts.values())} |")
    skipped = sum(counts["skipped"] for counts in table.values())
    print(f"\n{sum(sum(c.values()) for c in table.values())} bad inputs, {len(wrong)} not as they should be"
          + (f", {skipped} skipped (this machine cannot try them)" if skipped else ""))
    shutil.rmtree(folder, ignore_errors=True)
    return 1 if wrong else 0


if __name__ == "__main__":
    sys.exit(main())
