"""Whether two JSON outputs of mrcontrol (``simulate --json``, a report's ``results.json``) hold the
same figures: every number within a relative tolerance, every other value equal.

Run: python benchmarks/same_results.py A.json B.json [--rtol 1e-6] [--numbers]
Prints the largest relative difference and where it is; exit 1 when it passes the tolerance or the
two differ in shape. ``--numbers``: a text that differs (a note added to a row, a figure's file name)
is counted and listed, not failed on; the numbers and the shape must still agree.
"""

from __future__ import annotations

import argparse
import json
import math
import sys

#: keys that hold when or how a run was made, not what it found
IGNORED = {"date", "command", "seconds"}


def differences(a, b, where="$"):
    """``(relative difference, path)`` of every pair of numbers; ``(inf, path)`` where the shapes differ."""
    if isinstance(a, dict) and isinstance(b, dict):
        if set(a) - IGNORED != set(b) - IGNORED:
            yield math.inf, f"{where}: keys {sorted(set(a) ^ set(b))}"
            return
        for key in a:
            if key not in IGNORED:
                yield from differences(a[key], b[key], f"{where}.{key}")
    elif isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            yield math.inf, f"{where}: lengths {len(a)} and {len(b)}"
            return
        for i, (x, y) in enumerate(zip(a, b)):
            yield from differences(x, y, f"{where}[{i}]")
    elif isinstance(a, (int, float)) and isinstance(b, (int, float)) and not isinstance(a, bool):
        if math.isnan(a) or math.isnan(b):  # the same only where both are NaN
            yield (0.0 if math.isnan(a) and math.isnan(b) else math.inf), where
            return
        scale = max(abs(a), abs(b))
        yield (abs(a - b) / scale if scale else 0.0), where
    elif a != b:
        kind = "text" if isinstance(a, str) and isinstance(b, str) else "value"
        yield math.inf, f"{where}: {kind} {a!r} against {b!r}"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("a")
    parser.add_argument("b")
    parser.add_argument("--rtol", type=float, default=1e-6)
    parser.add_argument("--numbers", action="store_true", help="texts that differ are listed, not failed on")
    args = parser.parse_args(argv)
    with open(args.a) as first, open(args.b) as second:
        found = list(differences(json.load(first), json.load(second)))
    if args.numbers:
        texts = [where for value, where in found if value == math.inf and ": text " in where]
        found = [(value, where) for value, where in found if where not in texts]
        print(f"{len(texts)} texts differ" + "".join(f"\n  {where[:160]}" for where in texts[:10])
              + ("\n  ..." if len(texts) > 10 else ""))
    worst, where = max(found, default=(0.0, "$"))
    count = sum(1 for value, _ in found if value != math.inf)
    print(f"{count} numbers compared; largest relative difference {worst:.3g} at {where}")
    return 0 if worst <= args.rtol else 1


if __name__ == "__main__":
    sys.exit(main())
