"""The exported controllers' figures: the host's time per step and the Cortex-M4F's code size, against the targets.

For each case the design is exported as ``mrcontrol export DESIGN.toml --design NAME --check --json`` does
(:func:`mrcontrol.export.export_design`, the same function): the double-precision C compiled with the system's
compiler (``-std=c99 -Wall -Wextra -Werror -pedantic -O2``) replays the vectors (the largest relative
difference from the evaluator's outputs is given) and times ``NAME_step`` over them (``--timing`` seconds of
repeated runs), and the single-precision C is compiled for a Cortex-M4F (``-mcpu=cortex-m4 -mthumb
-mfloat-abi=hard -mfpu=fpv4-sp-d16 -O2``) where ``arm-none-eabi-gcc`` is found, its text, data and bss read by
``arm-none-eabi-size``, and the stack ``NAME_step`` takes there: each function's frame (GCC's
``-fcallgraph-info=su``) summed along the deepest chain of calls below it (the C library's functions counted 0;
the work arrays of CasADi's code are on it). The cases are the issue's: skyhook (``controllers_quarter``), MR-LQG
(``stutz2011``,
rigid) as the file has it (``estimator = "road_known"``: it measures the road and keeps no filter) and with its
Kalman filter (``estimator = "kalman"``), and the semi-active MPC (``controllers_quarter`` ``mpc_passive``).

    PYTHONPATH=. python benchmarks/export_speed.py [--json] [--timing S] [--single] [--case NAME ...]

``--single`` also exports each case in single precision and gives the largest difference of its outputs from
the evaluator's (by output: an on/off law's command may switch at another sample near its threshold).

The table of docs/export.md was made with it.
"""

from __future__ import annotations

import argparse
import json
import re
import tempfile
import time
from pathlib import Path

from mrcontrol.export import export_design
from mrcontrol.export.build import arm_compiler
from mrcontrol.study import load_study

ROOT = Path(__file__).resolve().parents[1]
#: name -> (design file, design, overrides, host target in ns, Cortex-M4F text target in bytes)
CASES = {
    "skyhook": ("designs/controllers_quarter.toml", "skyhook", {}, 50.0, 2 * 1024),
    "MR-LQG": ("designs/stutz2011.toml", "MR-LQG", {}, 1000.0, 8 * 1024),
    "MR-LQG kalman": ("designs/stutz2011.toml", "MR-LQG", {"designs.MR-LQG.estimator": "kalman"}, 1000.0, 8 * 1024),
    "mpc_passive": ("designs/controllers_quarter.toml", "mpc_passive", {}, 100_000.0, 48 * 1024),
}


def cortex_m4f_stack(source: Path, identifier: str) -> int | None:
    """The bytes of stack ``NAME_step`` of the single-precision ``source`` takes on a Cortex-M4F (module
    docstring), or None where ``arm-none-eabi-gcc`` is not found."""
    compiler = arm_compiler()
    if compiler is None:
        return None
    build = source.parent / "stack"
    build.mkdir()
    compiler.run(["-fcallgraph-info=su", "-c", str(source), "-o", str(build / "law.o")], source.name, build)
    graph = (build / "law.ci").read_text()
    nodes = re.findall(r'node: \{ title: "([^"]+)" label: "[^"]*?(\d+) bytes', graph)
    frames = {title: int(size) for title, size in nodes}
    calls: dict[str, set[str]] = {}
    for caller, callee in re.findall(r'edge: \{ sourcename: "([^"]+)" targetname: "([^"]+)"', graph):
        calls.setdefault(caller, set()).add(callee)

    def deepest(function: str, seen: frozenset = frozenset()) -> int:
        below = [deepest(callee, seen | {function}) for callee in calls.get(function, ()) if callee not in seen]
        return frames.get(function, 0) + max(below, default=0)

    step = next(title for title in frames if title.split(":")[-1] == f"{identifier}_step")
    return deepest(step)


def measure(name: str, timing: float, single: bool) -> dict:
    path, design, overrides, host_target, text_target = CASES[name]
    start = time.perf_counter()
    study = load_study(ROOT / path, overrides)
    with tempfile.TemporaryDirectory() as folder:
        result = export_design(study, design, Path(folder) / "out", check=True, timing=timing)
        exported = export_design(study, design, Path(folder) / "single", precision="single", check=single,
                                 timing=timing)
        floats = exported["check"] if single else None
        stack = cortex_m4f_stack(Path(folder) / "single" / f"{exported['identifier']}.c", exported["identifier"])
    check, cortex = result["check"], result["cortex_m4f"] or {}
    return {"case": name, "file": path, "design": design, "overrides": overrides, "inputs": len(result["inputs"]),
            "outputs": len(result["outputs"]), "states": result["state_size"],
            "max_relative": check["max_relative"], "passed": check["passed"],
            "ns_per_step": check["ns_per_step"], "host_target_ns": host_target,
            "text": cortex.get("text"), "data": cortex.get("data"), "bss": cortex.get("bss"), "stack": stack,
            "text_target": text_target, "cortex_m4f": cortex.get("skipped", "built"), "calls": cortex.get("calls"),
            "single": None if floats is None else {key: floats[key] for key in (
                "max_relative", "max_absolute", "max_absolute_by_output", "ns_per_step")},
            "output_names": [port["name"] for port in result["outputs"]],
            "seconds": time.perf_counter() - start}


def table(rows: list[dict]) -> str:
    lines = ["| case | in / out / states | C vs evaluator (rel.) | host ns / step (target) | Cortex-M4F text B "
             "(target) | data / bss B | stack B |", "|---|---|---|---|---|---|---|"]
    for row in rows:
        host = f"{row['ns_per_step']:.4g} (< {row['host_target_ns']:g}) " + \
            ("ok" if row["ns_per_step"] < row["host_target_ns"] else "MISSED")
        if row["text"] is None:
            text, rest = row["cortex_m4f"], "-"
        else:
            text = f"{row['text']} (< {row['text_target']}) " + ("ok" if row["text"] < row["text_target"] else "MISSED")
            rest = f"{row['data']} / {row['bss']}"
        stack = "-" if row["stack"] is None else row["stack"]
        lines.append(f"| {row['case']} | {row['inputs']} / {row['outputs']} / {row['states']} | "
                     f"{row['max_relative']:.3g} | {host} | {text} | {rest} | {stack} |")
    singles = [row for row in rows if row["single"]]
    if singles:
        lines += ["", "| case (single precision) | largest difference, relative / absolute | by output (absolute) "
                      "| host ns / step |", "|---|---|---|---|"]
        for row in singles:
            floats = row["single"]
            by_output = ", ".join(f"{name} {value:.3g}" for name, value in zip(row["output_names"],
                                                                              floats["max_absolute_by_output"]))
            lines.append(f"| {row['case']} | {floats['max_relative']:.3g} / {floats['max_absolute']:.3g} | "
                         f"{by_output} | {floats['ns_per_step']:.4g} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--timing", type=float, default=1.0, help="s of repeated runs timing the step")
    parser.add_argument("--case", action="append", choices=list(CASES), help="only this case (repeatable)")
    parser.add_argument("--single", action="store_true",
                        help="also export in single precision and give its largest difference")
    args = parser.parse_args()
    rows = [measure(name, args.timing, args.single) for name in (args.case or CASES)]
    print(json.dumps(rows, indent=2) if args.json else table(rows))


if __name__ == "__main__":
    main()
