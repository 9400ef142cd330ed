"""``mrcontrol export``'s work: a design's law written as C, its vectors, its check, its FMU, in one folder.

:func:`export_design` checks what it is given first (the precision, the output folder, a C compiler where
``check`` or ``fmu`` needs one), builds the law (:func:`~mrcontrol.export.law.exported_law`), runs the
vectors (:func:`~mrcontrol.export.vectors.closed_loop_vectors`) and replays them through the CasADi function
(round-off, or a bug), generates the C (:mod:`~mrcontrol.export.csource`), and writes into a temporary
folder renamed into place (:func:`mrcontrol.fileio.atomic_directory`: the folder appears whole or not at
all): ``NAME.h``, ``NAME.c``, ``NAME_test.c``, ``NAME_vectors.csv``, ``README.md`` and, with ``fmu``,
``NAME.fmu``. With ``check`` the C is compiled and replays the vectors (:func:`~mrcontrol.export.build.check_law`),
the single-precision law is compiled for a Cortex-M4F where ``arm-none-eabi-gcc`` is found, and the FMU,
where FMPy is installed, is validated and co-simulated on the vectors. A failed check still writes the
folder (whole) and says so in the result (``passed``).
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import re
import tempfile
from pathlib import Path

import casadi as ca
import numpy as np

from .. import __version__
from ..errors import UserError
from ..fileio import atomic_directory
from ..study import Study
from .build import OPTIMIZATION, TOLERANCE, Compiler, check_law, cortex_m4f_sizes, host_compiler
from .csource import PRECISIONS, GeneratedCode, generated_code, header_text, source_text, test_text
from .cosimulation import EvaluatorRun, evaluator_run, plant_check, write_road
from .fmu import write_fmu, write_plant_fmu
from .law import ExportedLaw, exported_law
from .plant import ExportedPlant, exported_plant
from .vectors import DURATION, Difference, Vectors, closed_loop_vectors, difference, replay, write_vectors

__all__ = ["check_output_folder", "check_plant_request", "export_design", "fmpy_check", "readme_text"]


def check_output_folder(path: str | os.PathLike) -> Path:
    """``path`` if an export may be written there: not a file, below a folder that can be written
    (checked before anything is computed; the error names the path given)."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise UserError(f"{path}: is a file; expected a folder to write the export in", parameter="out")
    parent = path.resolve().parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise UserError(f"{path}: {parent} is a file, not a folder", parameter="out")
    if not os.access(parent, os.W_OK | os.X_OK) or (path.exists() and not os.access(path, os.W_OK | os.X_OK)):
        raise UserError(f"{path}: cannot be written (no write permission in {parent})", parameter="out")
    if path.is_dir() and any(path.iterdir()) and not _is_export(path):   # replaced whole: only an export of ours
        raise UserError(f"{path}: exists and is not an export (no README.md of mrcontrol export); give a new or "
                        f"empty folder, or an earlier export", parameter="out")
    return path


def _is_export(folder: Path) -> bool:
    """Whether ``folder`` is an earlier export (its ``README.md`` begins as :func:`readme_text` writes it)."""
    try:
        with open(folder / "README.md", encoding="utf-8", errors="replace") as stream:
            first = stream.readline()
    except OSError:
        return False
    return re.match(r"^# [a-z_][a-z0-9_]*: the controller of design '", first) is not None


def _file_digest(path: Path) -> str:
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except OSError:
        return ""


def _provenance(law: ExportedLaw, precision: str, vectors: Vectors, duration: float) -> list[str]:
    return [f"design '{law.design}' of {law.study.file} (sha256 {_file_digest(law.study.file)[:16]}...)",
            f"design digest {law.digest()}",
            f"law digest {law.law_digest()}",
            f"mrcontrol {__version__}, CasADi {ca.__version__}, {precision} precision; vectors: scenario "
            f"'{vectors.scenario}', first {duration:g} s"]


def fmpy_check(path: Path, law: ExportedLaw, vectors: Vectors, precision: str = "double") -> dict:
    """FMPy's validation of the FMU at ``path`` and its co-simulation on the vectors' inputs: the outputs
    after each step (the commands computed at its start) against the evaluator's, within
    :data:`~mrcontrol.export.build.TOLERANCE` in double precision (reported in single);
    ``{"skipped": why}`` where FMPy is not installed."""
    try:
        from fmpy import simulate_fmu
        from fmpy.validation import validate_fmu
    except ImportError:
        return {"skipped": "FMPy is not installed (pip install fmpy, or the test extra): the FMU is not validated"}
    problems = [str(problem) for problem in validate_fmu(str(path))]
    measured = [port.name for port in law.inputs if not (law.uses_time and port is law.inputs[-1])]
    n = vectors.samples
    signals = None
    if measured:
        signals = np.zeros(n, dtype=[("time", np.float64)] + [(name, np.float64) for name in measured])
        signals["time"] = vectors.time
        for i, name in enumerate(measured):
            signals[name] = vectors.inputs[:, i]
    outputs = [port.name for port in law.outputs]
    result = simulate_fmu(str(path), start_time=0.0, stop_time=n * law.sample_time, step_size=law.sample_time,
                          output_interval=law.sample_time, input=signals, output=outputs, fmi_type="CoSimulation",
                          validate=True)
    got = np.column_stack([result[name] for name in outputs])
    start = difference(law.initial_outputs[None, :], got[:1])
    shifted = difference(vectors.outputs, got[1: n + 1])
    return {"problems": problems, "steps": int(len(result) - 1),
            "outputs_before_the_first_step": start.to_json(), "difference": shifted.to_json(),
            "tolerance": TOLERANCE if precision == "double" else None,
            "passed": bool(not problems and len(result) == n + 1 and start.max_absolute == 0.0
                           and (precision == "single" or shifted.max_relative <= TOLERANCE))}


def _table(rows: list[list[str]]) -> list[str]:
    return ["| " + " | ".join(row) + " |" for row in rows[:1]] + ["|" + "---|" * len(rows[0])] + \
        ["| " + " | ".join(row) + " |" for row in rows[1:]]


def readme_text(law: ExportedLaw, precision: str, vectors: Vectors, result: dict) -> str:
    """``README.md`` of the folder: the interface, inputs and outputs in order with units, the sample
    time, the initial state, where the law came from, and the figures measured."""
    name, upper = law.identifier, law.identifier.upper()
    ctype = "double" if precision == "double" else "float"
    inputs = [["in[]", "name", "unit", "what"]] + [
        [str(i), f"`{port.name}`", port.unit or "1", port.description] for i, port in enumerate(law.inputs)]
    outputs = [["out[]", "name", "unit", "what"]] + [
        [str(i), f"`{port.name}`", port.unit or "1", port.description] for i, port in enumerate(law.outputs)]
    state = ", ".join(repr(float(v)) for v in law.initial_state) or "none (the law keeps no state)"
    lines = [f"# {name}: the controller of design '{law.design}'", "",
             f"Exported by `mrcontrol export` (mrcontrol {__version__}, CasADi {ca.__version__}) from design "
             f"`{law.design}` of `{law.study.file}`.", "",
             f"- design file: `{law.study.file}`, sha256 `{_file_digest(law.study.file)}`",
             f"- design digest: `{law.digest()}` (its table, vehicle, dampers and overrides)",
             f"- law digest: `{law.law_digest()}` (what the exported function computes)",
             f"- built for the vehicle of scenario `{law.scenario.name}` (`{law.scenario.model}`)",
             f"- precision: {precision} (`{name}_real` is `{ctype}`)", "",
             "## Interface", "",
             "```c",
             f'#include "{name}.h"',
             f"{name}_state s;",
             f"{name}_init(&s);                     /* once, before the first sample */",
             f"/* every {upper}_SAMPLE_TIME = {law.sample_time:g} s: */",
             f"{name}_step(&s, in, out);            /* in[{upper}_N_IN] measured now -> out[{upper}_N_OUT] */",
             "```", "",
             f"- sample time: {law.sample_time:g} s ({1 / law.sample_time:g} Hz); call `{name}_step` once per "
             f"sample with the measurements taken at that sample, and apply the commands until the next one "
             f"(a zero-order hold, as the evaluator does).",
             f"- sizes: {upper}_N_IN = {law.n_in}, {upper}_N_OUT = {law.n_out}, {upper}_N_STATE = {law.n_state}.",
             "- the commands are already saturated to each damper's range; the desired forces are what the "
             "law asked of each damper before its force map (for logging).",
             f"- initial state: {state}.",
             "- portable C99 (`-std=c99 -Wall -Wextra -Werror -pedantic`), `<math.h>` only, no heap, no mutable "
             "globals; re-entrant: one `" + name + "_state` per controller instance.", "",
             "## Inputs", "", *_table(inputs), "",
             "## Outputs", "", *_table(outputs), "",
             "## Files", "",
             f"- `{name}.h`, `{name}.c`: the law (CasADi's generated code inside `{name}_step`).",
             f"- `{name}_vectors.csv`: {vectors.samples} samples of the closed-loop run of scenario "
             f"`{vectors.scenario}` (the first {vectors.samples * law.sample_time:g} s): time, every input "
             f"the law read, every output it gave (the evaluator's), each column's unit in its header.",
             f"- `{name}_test.c`: replays the vectors and prints the largest difference and the time per step:",
             "", "  ```sh",
             f"  cc -std=c99 -Wall -Wextra -Werror -pedantic -O2 {name}.c {name}_test.c -lm -o {name}_test",
             f"  ./{name}_test {name}_vectors.csv",
             "  ```", ""]
    lines += _fmu_files(name, result)
    lines += ["## Verified", "",
              f"- the CasADi function replayed on the vectors in Python: largest relative difference "
              f"{result['vectors']['replay']['max_relative']:.3g} from the evaluator's outputs."]
    check = result.get("check")
    if check:
        verdict = ("within" if check["passed"] else "NOT within") + f" {TOLERANCE:g}" \
            if check["tolerance"] is not None else "(single precision: reported, not bounded)"
        lines += [f"- compiled with `{check['compiler']} {check['flags']}` and replayed: largest relative "
                  f"difference {check['max_relative']:.3g}, absolute {check['max_absolute']:.3g} {verdict}; "
                  f"{check['ns_per_step']:.3g} ns per step on the host that exported it"
                  + (f"; its object: text {size['text']} B, data {size['data']} B, bss {size['bss']} B."
                     if "text" in (size := check.get("host_size") or {}) else ".")]
    else:
        lines += ["- not compiled here: `mrcontrol export ... --check` compiles and replays the vectors."]
    cortex = result.get("cortex_m4f")
    if cortex and "text" in cortex:
        lines += [f"- Cortex-M4F (single precision, `{cortex['flags']}`): text {cortex['text']} B, data "
                  f"{cortex['data']} B, bss {cortex['bss']} B."]
    elif cortex:
        lines += [f"- Cortex-M4F: {cortex['skipped']}."]
    lines += [*_fmu_verified(result), ""]
    return "\n".join(lines)


def _fmu_files(name: str, result: dict) -> list[str]:
    """README's lines on the FMUs of the folder (none without ``--fmu``)."""
    lines = []
    if result.get("fmu"):
        lines += [f"- `{name}.fmu`: an FMI 2.0 co-simulation FMU of the law (modelDescription.xml, sources/, "
                  f"binaries/linux64/{name}.so); `fmi2DoStep(t, h)` takes the samples of `[t, t + h)` with the "
                  "inputs set for `t`, and the outputs after it are the commands to hold over it.", ""]
    plant = result.get("plant")
    if plant:
        inputs, outputs = (", ".join(f"`{port['name']}`" for port in plant[key]) for key in ("inputs", "outputs"))
        lines += [f"- `{plant['identifier']}.fmu`: the plant, the vehicle with its dampers, as an FMI 2.0 "
                  f"co-simulation FMU: inputs {inputs}; outputs {outputs}; {plant['substeps']} RK4 sub-steps per "
                  f"{plant['sample_time']:g} s inside `fmi2DoStep` (docs/export.md, 'The plant FMU').",
                  f"- `{Path(plant['road']).name}`: the road of the vectors' run (time, each disturbance), the plant's "
                  "input: `mrcontrol.export.cosimulate(plant_fmu, controller_fmu, road_csv)` co-simulates the two.", ""]
    return lines


def _fmu_verified(result: dict) -> list[str]:
    """README's lines on what FMPy found of the FMUs (none where they were not checked)."""
    lines = []
    cosimulation = (result.get("fmu") or {}).get("fmpy")
    if cosimulation and "problems" in cosimulation:
        lines += [f"- FMPy: {len(cosimulation['problems'])} problem(s) in validation; co-simulated on the vectors, "
                  f"largest relative difference {cosimulation['difference']['max_relative']:.3g}."]
    checked = (result.get("plant") or {}).get("fmpy")
    if checked and "problems" in checked:
        agreement = checked["cosimulation"]
        lines += [f"- the plant FMU: {len(checked['problems'])} problem(s) in FMPy's validation; fed the evaluator's "
                  f"commands, its outputs differ from the evaluator's signals by {checked['replay']['largest']:.3g} "
                  f"of their peaks; co-simulated with `{result['identifier']}.fmu` (FMPy's FMU2Slave, "
                  f"{agreement['samples']} samples) its indices differ from the evaluator's by "
                  f"{agreement['largest_relative']:.3g} relative at most "
                  + ("(within 1 %)." if agreement["passed"] else "(NOT within 1 %).")]
    return lines


def export_design(study: Study, design: str, out: str | os.PathLike, precision: str = "double", fmu: bool = False,
                  check: bool = False, duration: float = DURATION, optimization: str = OPTIMIZATION,
                  timing: float = 0.2, plant: bool = False) -> dict:
    """Export ``design`` of ``study`` into folder ``out`` (module docstring).

    Parameters
    ----------
    precision : {"double", "single"}
        ``NAME_real``'s type.
    fmu : bool
        Also write ``NAME.fmu``.
    check : bool
        Compile and replay the vectors (and the Cortex-M4F build, the FMU's co-simulation).
    duration : float
        s: the vectors' run.
    optimization : str
        The host compiler's optimisation flag (the time per step is measured with it).
    timing : float
        s: how long the compiled test times the step.
    plant : bool
        Also write ``NAME_plant.fmu``, the vehicle with its dampers as an FMI 2.0 co-simulation FMU, and
        ``NAME_road.csv``, its road over the vectors' run (needs ``fmu``); with ``check``, FMPy validates it,
        replays it on the evaluator's commands and co-simulates it with ``NAME.fmu``
        (:func:`~mrcontrol.export.cosimulation.plant_check`).

    Returns
    -------
    dict
        What was written and measured (``mrcontrol export --json``); ``passed`` is False where a check failed.
    """
    out = _checked_arguments(precision, duration, out)
    check_plant_request(plant, fmu)
    compiler = _compiler_for(check, fmu, optimization)
    store: dict = {}
    law = exported_law(study, design, store)
    vectors = closed_loop_vectors(law, duration, store)
    run = evaluator_run(law, duration, store) if plant else None   # the plant's sub-steps, parameters and road
    model = None if run is None else exported_plant(law, run.response.substeps, run.parameters,
                                                    run.response.derivatives)
    replayed = replay(law, vectors)
    code = generated_code(law.function, precision)
    provenance = _provenance(law, precision, vectors, duration)
    result = _summary(study, design, out, precision, law, vectors, replayed, duration)
    with contextlib.ExitStack() as stack:
        try:
            folder = stack.enter_context(atomic_directory(out))
        except OSError as error:
            raise UserError(f"{out}: cannot be written ({error.strerror or error})", parameter="out") from None
        build = Path(stack.enter_context(tempfile.TemporaryDirectory(prefix="mrcontrol-export-")))
        _write_sources(folder, law, precision, code, provenance, vectors)
        if check:
            assert compiler is not None
            result["check"] = check_law(folder, build, law.identifier, precision, compiler, timing)
            result["cortex_m4f"] = _cortex_m4f(law, precision, folder, build, provenance)
        if fmu:
            assert compiler is not None
            result["fmu"] = _fmu(study, design, out, folder, build, law, vectors, compiler, precision, check)
        if model is not None and run is not None and compiler is not None:
            result["plant"] = _plant(out, folder, build, law, model, run, compiler, provenance, duration, check)
        result["passed"] = _verdict(result, replayed)
        result["files"] = sorted(p.name for p in folder.iterdir())
        (folder / "README.md").write_text(readme_text(law, precision, vectors, result), encoding="utf-8")
        result["files"] = sorted(p.name for p in folder.iterdir())
    return result


def _checked_arguments(precision: str, duration: float, out: str | os.PathLike) -> Path:
    """The output folder, once the precision, the duration and the folder are checked (before anything runs)."""
    if precision not in PRECISIONS:
        raise UserError(f"expected one of {', '.join(PRECISIONS)}, got {precision!r}", parameter="precision")
    if not (isinstance(duration, (int, float)) and duration > 0):
        raise UserError(f"must be positive, got {duration} s", parameter="duration")
    return check_output_folder(out)


def check_plant_request(plant: bool, fmu: bool) -> None:
    """``plant`` asks for the plant FMU: it is written as an FMU only, so ``fmu`` must be asked too (one line)."""
    if plant and not fmu:
        raise UserError("the plant is exported as an FMI 2.0 co-simulation FMU only: ask for the FMU too (--fmu)",
                        parameter="plant")


def _plant(out: Path, folder: Path, build: Path, law: ExportedLaw, plant: ExportedPlant, run: EvaluatorRun,
           compiler: Compiler, provenance: list[str], duration: float, check: bool) -> dict:
    """``NAME_plant.fmu`` and ``NAME_road.csv`` written and, with ``check``, the plant checked by FMPy
    (:func:`~mrcontrol.export.cosimulation.plant_check`)."""
    where = build / "plant"
    where.mkdir()
    path = write_plant_fmu(folder, where, plant, compiler, provenance, duration)
    road = folder / f"{law.identifier}_road.csv"
    write_road(road, run.time, run.disturbances, {port.name: port.unit for port in plant.inputs})
    result = {**plant.describe(), "path": str(out / path.name), "road": str(out / road.name), "fmpy": None}
    if check:
        result["fmpy"] = plant_check(law, path, folder / f"{law.identifier}.fmu", run)
    return result


def _compiler_for(check: bool, fmu: bool, optimization: str) -> Compiler | None:
    """The host compiler where ``check`` or ``fmu`` needs one (none found: one line naming the option)."""
    if not (check or fmu):
        return None
    try:
        return host_compiler("checking the export" if check else "building the FMU", optimization)
    except UserError as error:
        raise UserError(error.problem, parameter="check" if check else "fmu") from None


def _summary(study: Study, design: str, out: Path, precision: str, law: ExportedLaw, vectors: Vectors,
             replayed: Difference, duration: float) -> dict:
    """The result's description of the law and its vectors, before anything is written or checked."""
    return {
        "design": design, "file": str(study.file), "identifier": law.identifier, "out": str(out),
        "precision": precision, "sample_time": law.sample_time,
        "inputs": [{"name": p.name, "unit": p.unit} for p in law.inputs],
        "outputs": [{"name": p.name, "unit": p.unit} for p in law.outputs],
        "state_size": law.n_state, "initial_state": law.initial_state.tolist(),
        "design_digest": law.digest(), "law_digest": law.law_digest(),
        "vectors": {"scenario": vectors.scenario, "samples": vectors.samples, "duration": duration,
                    "replay": replayed.to_json(), "notes": list(vectors.notes)},
        "check": None, "cortex_m4f": None, "fmu": None, "plant": None,
    }


def _write_sources(folder: Path, law: ExportedLaw, precision: str, code: GeneratedCode, provenance: list[str],
                   vectors: Vectors) -> None:
    """``NAME.h``, ``NAME.c`` (CasADi's ``code``), ``NAME_test.c`` and ``NAME_vectors.csv`` into ``folder``."""
    name = law.identifier
    (folder / f"{name}.h").write_text(header_text(law, precision, provenance), encoding="utf-8")
    (folder / f"{name}.c").write_text(source_text(law, precision, code, provenance), encoding="utf-8")
    (folder / f"{name}_test.c").write_text(test_text(law), encoding="utf-8")
    write_vectors(folder / f"{name}_vectors.csv", law, vectors)


def _fmu(study: Study, design: str, out: Path, folder: Path, build: Path, law: ExportedLaw, vectors: Vectors,
         compiler: Compiler, precision: str, check: bool) -> dict:
    """``NAME.fmu`` written (from the checked law's object where ``check`` built it) and, with ``check``,
    FMPy's validation and co-simulation of it."""
    path = write_fmu(folder, build, law, compiler, f"the controller of design '{design}' of {study.file}",
                     vectors.samples * law.sample_time, build / f"{law.identifier}.o", precision)
    result: dict = {"path": str(out / path.name)}
    if check:
        result["fmpy"] = fmpy_check(path, law, vectors, precision)
    return result


def _verdict(result: dict, replayed: Difference) -> bool:
    """Whether every check passed; the CasADi function must give the evaluator's outputs on the vectors
    before any C is judged (its ``passed`` set in ``result``)."""
    result["vectors"]["replay"]["passed"] = replayed.max_relative <= TOLERANCE
    checks = [result["vectors"]["replay"], result["check"], (result["fmu"] or {}).get("fmpy"),
              (result.get("plant") or {}).get("fmpy")]
    return all(c.get("passed", True) for c in checks if c)


def _cortex_m4f(law: ExportedLaw, precision: str, folder: Path, build: Path, provenance: list[str]) -> dict:
    """The Cortex-M4F sizes of the single-precision law (generated apart where the export is double)."""
    if precision == "single":
        return cortex_m4f_sizes(folder / f"{law.identifier}.c", build / "m4f", law.identifier)
    single = build / "single"
    single.mkdir(exist_ok=True)
    code = generated_code(law.function, "single")
    (single / f"{law.identifier}.h").write_text(header_text(law, "single", provenance), encoding="utf-8")
    (single / f"{law.identifier}.c").write_text(source_text(law, "single", code, provenance), encoding="utf-8")
    return cortex_m4f_sizes(single / f"{law.identifier}.c", build / "m4f", law.identifier)
