"""Software in the loop: each case's exported C run by the evaluator in place of its CasADi law, on every
scenario of its design file at the file's durations, and how far each index moved.

For each case the design is exported in double and in single precision (:func:`mrcontrol.export.export_design`,
as ``mrcontrol export`` does) and run in the loop as ``mrcontrol simulate DESIGN.toml --sil DIR`` does
(:func:`mrcontrol.study.sil.agreement`: the exported C through its shim, then the CasADi law, both on CasADi's
virtual machine); the largest relative move of any index (rms, max, d_rms of each scored signal and the comfort
figures) is given per precision, with the time of the two runs.

    PYTHONPATH=. python benchmarks/sil_agreement.py [--json] [--duration S] [--case NAME ...]

The table of docs/export.md ("Software in the loop") was made with it.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

from mrcontrol.export import export_design
from mrcontrol.study import RunOptions, load_study
from mrcontrol.study.sil import agreement, with_exports

ROOT = Path(__file__).resolve().parents[1]
#: name -> (design file, design, overrides, scenarios: None for every one the design runs on). pid_mr runs on the
#: quarter car only: its law on the half car is another (designed on it), which its export cannot stand for
CASES = {
    "skyhook": ("designs/controllers_quarter.toml", "skyhook", {}, None),
    "MR-LQG": ("designs/stutz2011.toml", "MR-LQG", {}, None),
    "MR-LQG kalman": ("designs/stutz2011.toml", "MR-LQG", {"designs.MR-LQG.estimator": "kalman"}, None),
    "pid_mr": ("designs/darus2009.toml", "pid_mr", {}, ["quarter"]),
}


def _timed(study, scenarios, options) -> tuple[dict, float]:
    start = time.perf_counter()
    found = agreement(study, scenarios, options)
    return found, time.perf_counter() - start


def measure(name: str, duration: float | None) -> dict:
    path, design, overrides, scenarios = CASES[name]
    study = load_study(ROOT / path, overrides)
    options = RunOptions(compile=False, duration=duration)
    found: dict = {"case": name, "file": path, "design": design, "overrides": overrides}
    with tempfile.TemporaryDirectory() as folder:
        for precision in ("double", "single"):
            out = Path(folder) / precision
            export_design(study, design, out, precision=precision)
            result, seconds = _timed(with_exports(study, out).only([design]), scenarios, options)
            moves = result[design]
            found[precision] = {"largest_relative": moves["largest_relative"], "agrees": moves["agrees"],
                                "scenarios": list(moves["scenarios"]), "seconds": seconds}
    return found


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--case", action="append", choices=list(CASES), help="only this case (repeatable)")
    parser.add_argument("--duration", type=float, help="every scenario's duration, s (default the file's)")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    rows = [measure(name, args.duration) for name in args.case or CASES]
    if args.json:
        print(json.dumps(rows, indent=2))
        return
    print(f"{'case':<16} {'scenarios':>9} {'double: largest move':>21} {'single: largest move':>21} "
          f"{'s (both runs, double)':>22}")
    for row in rows:
        print(f"{row['case']:<16} {len(row['double']['scenarios']):>9} {row['double']['largest_relative']:>21.3g} "
              f"{row['single']['largest_relative']:>21.3g} {row['double']['seconds']:>22.1f}")


if __name__ == "__main__":
    main()
