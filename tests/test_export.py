"""`mrcontrol export` (issue 22): a design's law as portable C, its vectors, its check, its FMU.

The vectors must be what the law was fed (the measurements before each sample's update, with the noise) and
the CasADi function replayed on them must give the evaluator's outputs to round-off; the C, compiled with
``-std=c99 -Wall -Wextra -Werror -pedantic``, must give them within 1e-12 in double precision for every
causal kind of controller; the FMU must pass FMPy's validation and reproduce them in co-simulation. The
tests that compile skip, with the reason, where no C compiler (or FMPy, or arm-none-eabi-gcc) is found. FMPy
(in the test extra) is the reference FMI tool: it validates the FMU's modelDescription.xml and co-simulates
the FMU on the vectors, as any importing tool would. The
evaluator runs on CasADi's virtual machine (compile=False) and over short runs; the C of the tests is built at
-O0 (the figures of docs/export.md come from benchmarks/export_speed.py at -O2).
"""

from __future__ import annotations

import json
import math
import os
import re
import shutil
import subprocess
import zipfile
from dataclasses import replace
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from mrcontrol.cli import main
from mrcontrol.compiled import compiler_command
from mrcontrol.controllers import Controller, SkyhookOnOff
from mrcontrol.errors import UserError
from mrcontrol.export import (TOLERANCE, c_identifier, closed_loop_vectors, export_design, exported_law,
                              generated_code, replay)
from mrcontrol.export.build import WARNINGS
from mrcontrol.export.vectors import read_vectors
from mrcontrol.study import load_study

ROOT = Path(__file__).resolve().parents[1]
QUARTER = ROOT / "designs/controllers_quarter.toml"
STUTZ = ROOT / "designs/stutz2011.toml"
KALMAN = {"designs.MR-LQG.estimator": "kalman"}

needs_compiler = pytest.mark.skipif(compiler_command() is None, reason="no C compiler found ($CC, cc, gcc, clang)")
try:
    import fmpy
    FMPY_HEADERS = Path(fmpy.__file__).parent / "c-code"
except ImportError:  # pragma: no cover - FMPy is in the test extra
    fmpy = None
    FMPY_HEADERS = None
needs_fmpy = pytest.mark.skipif(fmpy is None, reason="FMPy is not installed (pip install -e '.[test]')")
needs_arm = pytest.mark.skipif(shutil.which("arm-none-eabi-gcc") is None,
                               reason="arm-none-eabi-gcc not found: no Cortex-M4F build "
                                      "(apt-get install gcc-arm-none-eabi libnewlib-arm-none-eabi)")

#: one design of every causal kind the project has: (file, design, overrides); the MPCs at a short horizon
#: (the same unrolled solver, a smaller QP: the test compiles in seconds)
EVERY_KIND = [
    ("designs/savaresi2010.toml", "passive_soft", {}),               # passive with a command: no input
    ("designs/controllers_quarter.toml", "skyhook_on_off", {}),
    ("designs/controllers_quarter.toml", "skyhook", {}),
    ("designs/controllers_quarter.toml", "groundhook", {}),
    ("designs/controllers_quarter.toml", "hybrid", {}),
    ("designs/ajayi.toml", "on_off", {}),                            # hybrid on/off
    ("designs/savaresi2010.toml", "add", {}),
    ("designs/savaresi2010.toml", "sh_add", {}),
    ("designs/savaresi2010.toml", "pdd", {}),
    ("designs/sosthene2018.toml", "fuzzy", {}),
    ("designs/darus2009.toml", "pid_active", {}),
    ("designs/darus2009.toml", "pid_mr", {}),                        # the inverse damper model
    ("designs/stutz2011.toml", "VSC", {}),
    ("designs/stutz2011.toml", "MR-VSC", {}),
    ("designs/stutz2011.toml", "LQG", {}),
    ("designs/stutz2011.toml", "MR-LQG", {}),
    ("designs/stutz2011.toml", "MR-LQG", KALMAN),                     # with its Kalman filter
    ("designs/engine_mount.toml", "dsmc", {}),
    ("designs/engine_mount.toml", "smc", {}),
    ("designs/controllers_quarter.toml", "mpc_active", {"designs.mpc_active.horizon": 5}),
    ("designs/controllers_quarter.toml", "mpc_mr", {"designs.mpc_mr.horizon": 5}),
    ("designs/controllers_quarter.toml", "mpc_passive", {"designs.mpc_passive.horizon": 5}),
]


class TimeSweep(Controller):
    """A law that reads the time and keeps a state: the command sweeps its range with ``t``, the state
    integrates the body velocity (a test of the ``t`` input and of a law's state)."""

    name = "test_time_sweep"

    def __init__(self, period: float = 0.05):
        self.period = period

    def build(self, context):
        time, state = ca.SX.sym("t"), ca.SX.sym("x", 1)
        (corner,) = context.actuators
        low, high = context.actuators[corner].command_range
        velocity = context.signal(corner, "body_velocity")
        command = low + (high - low) * (0.5 + 0.5 * ca.sin(2 * math.pi * time / self.period)) + 100 * state
        return context.law(self.name, state, time, [state + velocity * context.sample_time], [command],
                           np.zeros(1))


class WrappedMX(Controller):
    """The on/off skyhook's law called from an MX function (a law CasADi generates as functions calling
    each other, with work vectors), as a law of MX operations without a callback is."""

    name = "test_wrapped_mx"

    def build(self, context):
        law = SkyhookOnOff().build(context)
        inner = law.function
        symbols = [ca.MX.sym(inner.name_in(i), inner.sparsity_in(i)) for i in range(3)]
        function = ca.Function(self.name, symbols, inner.call(symbols), ["state", "measurements", "t"],
                               ["next_state", "command"])
        return replace(law, function=function)


def study_with(controller: Controller, name: str):
    study = load_study(QUARTER)
    return study.with_design(replace(study.designs["skyhook_on_off"], name=name, controller=controller))


def export(study, design, out, **options):
    """export_design with the tests' defaults: a short run, -O0, a short timing loop."""
    options = {"duration": 0.2, "optimization": "-O0", "timing": 0.01, **options}
    return export_design(study, design, out, **options)


# --- the law and its vectors -----------------------------------------------------------------------------


def test_identifiers():
    assert c_identifier("MR-LQG") == "mr_lqg"
    assert c_identifier("mpc_passive") == "mpc_passive"
    assert c_identifier("for") == "for_"
    assert re.fullmatch(r"[a-z_][a-z0-9_]*", c_identifier("3 böse Namen!"))


def test_the_vectors_are_what_the_law_was_fed_not_what_was_recorded():
    """The Kalman filter measures accelerations, which the command moves: the evaluator records them after
    the sample's update but the law reads them before it. The vectors hold what the law read: the CasADi
    function replayed on them gives the evaluator's commands exactly, and its state the evaluator's."""
    store: dict = {}
    law = exported_law(load_study(STUTZ, KALMAN), "MR-LQG", store)
    assert law.n_state == 12 and not law.uses_time
    vectors = closed_loop_vectors(law, duration=0.3, store=store)
    assert vectors.samples == 1500 and vectors.inputs.shape == (1500, 10) and vectors.outputs.shape == (1500, 4)
    assert replay(law, vectors).max_relative == 0.0
    # the recorded (after the update) accelerations are not what the law read
    response = law.study.with_overrides(duration=0.3).run(law.scenario, "MR-LQG", store)
    column = [port.name for port in law.inputs].index("front_body_acceleration")
    assert not np.array_equal(vectors.inputs[:, column], response["front_body_acceleration"])
    # the law's state along the run, the CasADi function's from its initial state, is the evaluator's
    states, _ = law.function.mapaccum("states", vectors.samples)(law.initial_state, vectors.inputs.T)
    states = np.array(states).T
    np.testing.assert_array_equal(states[:-1], vectors.law_states[1:])


def test_the_vectors_carry_the_measurement_noise():
    study = load_study(QUARTER, {"scenarios.iso_c_20.noise": 0.01})
    store: dict = {}
    law = exported_law(study, "skyhook", store)
    vectors = closed_loop_vectors(law, duration=0.2, store=store)
    clean = closed_loop_vectors(exported_law(load_study(QUARTER), "skyhook", {}), duration=0.2)
    assert replay(law, vectors).max_relative == 0.0
    gap = vectors.inputs - clean.inputs
    assert 0.005 < float(np.std(gap[1:, 0])) < 0.02   # body velocity: the noise the law saw, and what it did


def test_the_law_reads_the_time_where_it_uses_it():
    study = study_with(TimeSweep(), "sweep")
    law = exported_law(study, "sweep")
    assert law.uses_time and law.inputs[-1].name == "t" and law.inputs[-1].unit == "s" and law.n_state == 1
    vectors = closed_loop_vectors(law, duration=0.1)
    np.testing.assert_array_equal(vectors.inputs[:, -1], vectors.time)
    assert replay(law, vectors).max_relative == 0.0
    assert not exported_law(load_study(QUARTER), "skyhook").uses_time


def test_inputs_and_outputs_are_named_with_their_units():
    law = exported_law(load_study(STUTZ), "MR-LQG")
    units = {port.name: port.unit for port in (*law.inputs, *law.outputs)}
    assert units["front_body_velocity"] == "m/s" and units["front_road"] == "m" and units["front_damper_force"] == "N"
    assert units["front_command"] == "V" and units["front_desired_force"] == "N"
    assert [port.name for port in law.outputs] == ["front_command", "rear_command", "front_desired_force",
                                                   "rear_desired_force"]
    np.testing.assert_array_equal(law.limits, [[0.0, 0.0], [2.0, 2.0]])


# --- the C ----------------------------------------------------------------------------------------------


def test_the_generated_code_is_the_law_alone_static_and_portable():
    law = exported_law(load_study(STUTZ, KALMAN), "MR-LQG")
    code = generated_code(law.function, "double")
    assert code.entry == "casadi_f0"
    text = re.sub(r"/\*.*?\*/", "", code.code, flags=re.S)
    assert "#include" not in text and "malloc" not in text
    assert "mr_lqg_law_n_in" not in text and "checkout" not in text and "sparsity" not in text
    for line in text.splitlines():   # every file-scope definition is static; data is const
        if line and not line[0].isspace() and not line.startswith(("#", "}")):
            assert line.startswith("static"), line
            if "(" not in line.split("=")[0]:
                assert line.startswith("static const"), line
    single = generated_code(law.function, "single").code
    assert "fmaxf(" in single and not re.search(r"\bfmax\(", single)
    assert not re.search(r"(?<![\w.])\d+\.\d*(?:e[+-]\d+)?(?![\w.f])", re.sub(r"/\*.*?\*/|#[^\n]*", "", single,
                                                                               flags=re.S))


@needs_compiler
@pytest.mark.parametrize(("path", "design", "overrides"), EVERY_KIND,
                         ids=[f"{d}{'-' + '-'.join(map(str, o.values())) if o else ''}" for _, d, o in EVERY_KIND])
def test_every_causal_kind_exports_and_its_c_gives_the_evaluators_outputs(tmp_path, path, design, overrides):
    result = export(load_study(ROOT / path, overrides), design, tmp_path / "out", check=True)
    name = c_identifier(design)
    assert result["files"] == sorted(["README.md", f"{name}.c", f"{name}.h", f"{name}_test.c",
                                      f"{name}_vectors.csv"])
    assert result["vectors"]["replay"]["max_relative"] == 0.0
    check = result["check"]
    assert check["flags"].split()[:5] == list(WARNINGS)
    assert check["passed"] and check["max_relative"] <= TOLERANCE, check
    assert result["passed"]


@needs_compiler
def test_the_files_of_an_export(tmp_path):
    out = tmp_path / "lqg"
    result = export(load_study(STUTZ), "MR-LQG", out, check=True)
    header = (out / "mr_lqg.h").read_text()
    for text in ("#define MR_LQG_SAMPLE_TIME 0.0002", "#define MR_LQG_N_IN 16", "#define MR_LQG_N_OUT 4",
                 "typedef double mr_lqg_real;", "void mr_lqg_init(mr_lqg_state *s);",
                 "void mr_lqg_step(mr_lqg_state *s, const mr_lqg_real in[MR_LQG_N_IN], "
                 "mr_lqg_real out[MR_LQG_N_OUT]);"):
        assert text in header, text
    source = (out / "mr_lqg.c").read_text()
    assert re.findall(r"#include\s*(\S+)", source) == ['"mr_lqg.h"', "<math.h>"]
    lines = (out / "mr_lqg_vectors.csv").read_text().splitlines()
    assert lines[0].split(",")[:3] == ["time [s]", "front_body_displacement [m]", "rear_body_displacement [m]"]
    assert lines[0].split(",")[-1] == "rear_desired_force [N]" and len(lines) == 1 + 1000
    # the vectors read back to the same doubles
    law = exported_law(load_study(STUTZ), "MR-LQG")
    again = read_vectors(out / "mr_lqg_vectors.csv", law)
    vectors = closed_loop_vectors(law, duration=0.2)
    np.testing.assert_array_equal(again.inputs, vectors.inputs)
    np.testing.assert_array_equal(again.outputs, vectors.outputs)
    np.testing.assert_array_equal(again.time, vectors.time)
    readme = (out / "README.md").read_text()
    for text in ("0.0002 s", "`front_road`", "| V |", "design digest", result["design_digest"],
                 str(load_study(STUTZ).file), "initial state: none"):
        assert text in readme, text


@needs_compiler
def test_the_exported_law_is_reentrant_and_has_no_mutable_data(tmp_path):
    """Two controllers stepped in turn each give the evaluator's outputs (no state shared between them),
    and the object has no data or bss symbol."""
    out = tmp_path / "lqg"
    export(load_study(STUTZ, KALMAN), "MR-LQG", out)
    driver = tmp_path / "twice.c"
    driver.write_text("""#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include "mr_lqg.h"
int main(void) {
  char line[4096];
  FILE *file = fopen("mr_lqg_vectors.csv", "r");
  mr_lqg_state a, b;
  mr_lqg_real in[MR_LQG_N_IN], out_a[MR_LQG_N_OUT], out_b[MR_LQG_N_OUT];
  double worst = 0.0;
  if (!file || !fgets(line, sizeof line, file)) return 2;
  mr_lqg_init(&a);
  mr_lqg_init(&b);
  while (fgets(line, sizeof line, file)) {
    char *cursor = line;
    double row[1 + MR_LQG_N_IN + MR_LQG_N_OUT];
    int j;
    for (j = 0; j < 1 + MR_LQG_N_IN + MR_LQG_N_OUT; ++j) { row[j] = strtod(cursor, &cursor); ++cursor; }
    for (j = 0; j < MR_LQG_N_IN; ++j) in[j] = row[1 + j];
    mr_lqg_step(&a, in, out_a);
    mr_lqg_step(&b, in, out_b);
    for (j = 0; j < MR_LQG_N_OUT; ++j) {
      double e = row[1 + MR_LQG_N_IN + j];
      if (fabs(out_a[j] - e) > worst) worst = fabs(out_a[j] - e);
      if (fabs(out_b[j] - e) > worst) worst = fabs(out_b[j] - e);
    }
  }
  printf("%.17g\\n", worst);
  return 0;
}
""")
    (cc,) = compiler_command()[:1]
    subprocess.run([cc, *WARNINGS, "-c", "mr_lqg.c", "-o", str(tmp_path / "law.o")], cwd=out, check=True)
    subprocess.run([cc, *WARNINGS, "-I", str(out), str(driver), str(tmp_path / "law.o"), "-lm", "-o",
                    str(tmp_path / "twice")], cwd=out, check=True)
    worst = float(subprocess.run([str(tmp_path / "twice")], cwd=out, check=True, capture_output=True,
                                 text=True).stdout)
    assert worst == 0.0
    if shutil.which("nm"):
        symbols = subprocess.run(["nm", str(tmp_path / "law.o")], capture_output=True, text=True).stdout
        kinds = {line.split()[-2] for line in symbols.splitlines() if len(line.split()) >= 2}
        assert not kinds & set("dDbBcC"), symbols


@needs_compiler
def test_a_time_varying_law_and_an_mx_law_export(tmp_path):
    sweep = export(study_with(TimeSweep(), "sweep"), "sweep", tmp_path / "sweep", check=True)
    assert sweep["inputs"][-1] == {"name": "t", "unit": "s"} and sweep["check"]["passed"]
    mx = export(study_with(WrappedMX(), "wrapped"), "wrapped", tmp_path / "mx", check=True)
    assert mx["check"]["passed"] and mx["check"]["max_relative"] == 0.0
    assert "casadi_f1" in (tmp_path / "mx" / "wrapped.c").read_text()   # the MX function calls the SX one


@needs_compiler
def test_single_precision_reports_its_difference(tmp_path):
    result = export(load_study(QUARTER), "skyhook", tmp_path / "sky", precision="single", check=True)
    assert "typedef float skyhook_real;" in (tmp_path / "sky" / "skyhook.h").read_text()
    check = result["check"]
    assert check["tolerance"] is None and check["passed"] and math.isfinite(check["max_relative"])
    lqg = export(load_study(STUTZ, KALMAN), "MR-LQG", tmp_path / "lqg", precision="single", check=True)
    assert lqg["check"]["passed"] and lqg["check"]["max_absolute"] > 0   # float differs, and says by how much


@needs_arm
@needs_compiler
def test_the_cortex_m4f_build_gives_its_sizes(tmp_path):
    result = export(load_study(QUARTER), "skyhook", tmp_path / "sky", check=True)
    cortex = result["cortex_m4f"]
    assert "-mfpu=fpv4-sp-d16" in cortex["flags"] and cortex["data"] == 0 and cortex["bss"] == 0
    assert 0 < cortex["text"] < 2048
    assert not [call for call in cortex.get("calls", []) if call.startswith("__aeabi_d")]  # float throughout


def test_without_the_cross_compiler_one_line_says_so(tmp_path, monkeypatch):
    from mrcontrol.export import build

    monkeypatch.setattr(build.shutil, "which", lambda name: None)
    assert build.cortex_m4f_sizes(tmp_path / "x.c", tmp_path, "x") == {
        "skipped": "arm-none-eabi-gcc not found on PATH: no Cortex-M4F build "
                   "(apt-get install gcc-arm-none-eabi libnewlib-arm-none-eabi)"}


# --- the FMU --------------------------------------------------------------------------------------------


@needs_fmpy
@needs_compiler
@pytest.mark.parametrize(("path", "design", "overrides"), [
    (QUARTER, "skyhook", {}), (STUTZ, "MR-LQG", KALMAN), (ROOT / "designs/savaresi2010.toml", "passive_soft", {})],
    ids=["skyhook", "mr_lqg-kalman", "passive_soft"])
def test_the_fmu_validates_and_reproduces_the_law(tmp_path, path, design, overrides):
    result = export(load_study(path, overrides), design, tmp_path / "out", fmu=True, check=True)
    name = c_identifier(design)
    fmu_path = tmp_path / "out" / f"{name}.fmu"
    assert fmu_path.is_file()
    from fmpy import read_model_description
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(fmu_path)) == []
    cosimulation = result["fmu"]["fmpy"]
    assert cosimulation["problems"] == [] and cosimulation["passed"], cosimulation
    assert cosimulation["difference"]["max_relative"] <= TOLERANCE
    described = read_model_description(str(fmu_path))
    variables = {v.name: v for v in described.modelVariables}
    law = exported_law(load_study(path, overrides), design)
    for port in law.inputs:
        assert variables[port.name].causality == "input" and (variables[port.name].unit or "") == port.unit
    for port in law.outputs:
        assert variables[port.name].causality == "output" and variables[port.name].unit == port.unit
    assert variables["sample_time"].unit == "s"
    assert sum(v.causality == "parameter" for v in described.modelVariables) == law.n_state
    with zipfile.ZipFile(fmu_path) as archive:
        assert set(archive.namelist()) == {"modelDescription.xml", f"sources/{name}.h", f"sources/{name}.c",
                                           f"sources/{name}_fmi2.c", f"binaries/linux64/{name}.so"}


@needs_fmpy
@needs_compiler
def test_a_single_precision_fmu_validates_and_has_its_own_guid(tmp_path):
    from fmpy import read_model_description

    single = export(load_study(QUARTER), "skyhook", tmp_path / "single", fmu=True, check=True, precision="single")
    assert single["fmu"]["fmpy"]["problems"] == [] and single["fmu"]["fmpy"]["passed"]
    export(load_study(QUARTER), "skyhook", tmp_path / "double", fmu=True)
    guids = {read_model_description(str(tmp_path / kind / "skyhook.fmu")).guid for kind in ("single", "double")}
    assert len(guids) == 2


@needs_fmpy
@needs_compiler
def test_the_fmu_wrapper_builds_against_the_standards_headers(tmp_path):
    """The FMI types and prototypes the wrapper declares are the standard's (FMPy's copy of fmi2Functions.h)."""
    export(load_study(STUTZ, KALMAN), "MR-LQG", tmp_path / "out", fmu=True)
    with zipfile.ZipFile(tmp_path / "out" / "mr_lqg.fmu") as archive:
        archive.extractall(tmp_path / "fmu")
    (cc,) = compiler_command()[:1]
    sources = tmp_path / "fmu" / "sources"
    subprocess.run([cc, *WARNINGS, "-DMRCONTROL_FMI2_HEADERS", "-I", str(FMPY_HEADERS), "-I", str(sources), "-c",
                    str(sources / "mr_lqg_fmi2.c"), "-o", str(tmp_path / "w.o")], check=True)


@needs_fmpy
@needs_compiler
def test_the_fmu_takes_every_sample_of_a_longer_step_and_its_initial_state(tmp_path):
    """A communication step of several samples runs them all (the inputs held); the initial state is a
    parameter."""
    from fmpy import simulate_fmu

    export(study_with(TimeSweep(), "sweep"), "sweep", tmp_path / "out", fmu=True)
    fmu_path = str(tmp_path / "out" / "sweep.fmu")
    fine = simulate_fmu(fmu_path, stop_time=0.02, step_size=0.001, output_interval=0.001, output=["command"])
    coarse = simulate_fmu(fmu_path, stop_time=0.02, step_size=0.004, output_interval=0.004, output=["command"])
    np.testing.assert_array_equal(coarse["command"][1:], fine["command"][4::4])   # no input: only t moves it
    moved = simulate_fmu(fmu_path, stop_time=0.002, step_size=0.001, output_interval=0.001, output=["command"],
                         start_values={"initial_state_0": 1e-3})
    assert moved["command"][1] == pytest.approx(fine["command"][1] + 0.1)


# --- bad input ------------------------------------------------------------------------------------------


@pytest.mark.parametrize(("design", "overrides", "words"), [
    ("nope", {}, "no design 'nope'"),
    ("bound_mr", {}, "is a bound, not a causal law"),
    ("passive", {}, "drives no actuator"),
    ("mpc_passive", {"designs.mpc_passive.solver": "osqp", "designs.mpc_passive.horizon": 5},
     "calls Python at every sample"),
])
def test_what_cannot_export_is_refused_in_one_line(tmp_path, design, overrides, words):
    with pytest.raises(UserError) as error:
        export(load_study(QUARTER, overrides), design, tmp_path / "out")
    message = str(error.value)
    assert words in message and "\n" not in message and error.value.parameter == "design"
    assert not (tmp_path / "out").exists() and not list(tmp_path.iterdir())


def test_an_output_folder_that_cannot_be_written_is_refused_before_anything_runs(tmp_path, monkeypatch):
    (tmp_path / "file").write_text("")
    for out, words in ((tmp_path / "file", "is a file"), (tmp_path / "file" / "below", "is a file, not a folder")):
        with pytest.raises(UserError, match=words):
            export(load_study(QUARTER), "skyhook", out)
    monkeypatch.setattr(os, "access", lambda path, mode: False)   # a folder without write permission (root
    with pytest.raises(UserError, match="cannot be written"):    # writes anywhere: the check is what is tested)
        export(load_study(QUARTER), "skyhook", tmp_path / "out")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]


def test_a_missing_compiler_is_one_line_and_nothing_is_written(tmp_path, monkeypatch):
    monkeypatch.setenv("CC", "no-such-compiler-here")
    for flag in ("check", "fmu"):
        with pytest.raises(UserError) as error:
            export(load_study(QUARTER), "skyhook", tmp_path / "out", **{flag: True})
        assert error.value.parameter == flag and "needs a C compiler" in str(error.value)
        assert "no-such-compiler-here" in str(error.value)
    assert not list(tmp_path.iterdir())


def test_a_failing_export_leaves_no_folder(tmp_path, monkeypatch):
    from mrcontrol.export import writer

    def broken(*args, **kwargs):
        raise UserError("compiling x.c failed: boom")

    monkeypatch.setattr(writer, "check_law", broken)
    (tmp_path / "out").mkdir()   # an earlier export (any other folder is refused before work: test_user_folders)
    (tmp_path / "out" / "README.md").write_text("# skyhook: the controller of design 'skyhook'\n")
    (tmp_path / "out" / "old.txt").write_text("kept")
    with pytest.raises(UserError, match="boom"):
        export(load_study(QUARTER), "skyhook", tmp_path / "out", check=True)
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["README.md", "old.txt"]   # untouched
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]           # no temporary folder left


# --- the command ----------------------------------------------------------------------------------------


def run(capsys, *arguments):
    try:
        status = main(["export", *map(str, arguments)])
    except SystemExit as exit:   # argparse's usage errors
        status = exit.code
    captured = capsys.readouterr()
    return status, captured.out, captured.err


@needs_compiler
def test_the_command_writes_checks_and_prints_json(tmp_path, capsys):
    out = tmp_path / "sky"
    status, printed, err = run(capsys, QUARTER, "--design", "skyhook", "--out", out, "--check", "--json")
    assert status == 0, err
    result = json.loads(printed)
    assert result["check"]["passed"] and result["check"]["max_relative"] == 0.0
    assert result["check"]["ns_per_step"] > 0 and result["vectors"]["samples"] == 2000
    assert (out / "skyhook_vectors.csv").is_file() and (out / "README.md").is_file()
    status, printed, err = run(capsys, QUARTER, "--design", "skyhook", "--out", out)
    assert status == 0 and "exported design 'skyhook'" in printed and "vectors: 2000 samples" in printed


@pytest.mark.parametrize(("arguments", "words"), [
    (["--design", "bound_mr"], "--design: "),
    (["--design", "nope"], "no design 'nope'"),
    (["--design", "skyhook", "--precision", "half"], "invalid choice: 'half'"),
])
def test_the_command_refuses_bad_input_in_one_line_with_exit_2(tmp_path, capsys, arguments, words):
    status, printed, err = run(capsys, QUARTER, "--out", tmp_path / "out", *arguments)
    assert status == 2 and words in err and len(err.strip().splitlines()) == 1 and not printed
    assert not (tmp_path / "out").exists()


def test_the_commands_precisions_are_the_exports():
    from mrcontrol.cli import export as command
    from mrcontrol.export import PRECISIONS

    assert command.PRECISIONS == PRECISIONS


def test_the_command_names_an_output_folder_that_is_a_file(tmp_path, capsys):
    (tmp_path / "sky").write_text("")
    status, _, err = run(capsys, QUARTER, "--design", "skyhook", "--out", tmp_path / "sky")
    assert status == 2 and err.strip() == f"mrcontrol export: error: --out: {tmp_path / 'sky'}: is a file; " \
                                          "expected a folder to write the export in"


# --- the MPC's outlined law (issue 22, "numbers to reach") ---------------------------------------------


@pytest.mark.parametrize(("design", "horizon"), [("mpc_passive", 20), ("mpc_passive", 1), ("mpc_mr", 20),
                                                 ("mpc_active", 5)])
def test_the_mpcs_outlined_law_is_the_evaluators_to_the_bit(design, horizon):
    """The law the export writes (ControlLaw.codegen: the QP's iterations, the band's envelope and the inverse
    model's intervals called as functions) gives the evaluator's next state, commands and desired forces to
    the last bit, on the states and measurements of a run and on points far from them; its repeated parts
    are calls (written once), except for a one-move QP, whose unrolled SX folds products a call would not."""
    store: dict = {}
    exported = exported_law(load_study(QUARTER, {f"designs.{design}.horizon": horizon}), design, store)
    law = exported.law
    vectors = closed_loop_vectors(exported, duration=0.5, store=store)
    rng = np.random.default_rng(22)
    picks = rng.integers(0, vectors.samples, 3000)
    measured = vectors.inputs[picks].T * rng.lognormal(0.0, 1.0, (vectors.inputs.shape[1], 1)) \
        * rng.lognormal(0.0, 0.2, (vectors.inputs.shape[1], picks.size))
    states = vectors.law_states[picks].T * rng.lognormal(0.0, 0.5, (law.initial_state.size, picks.size)) \
        if law.initial_state.size else np.zeros((0, picks.size))
    time = np.zeros(picks.size)
    evaluator = [*law.function.map(picks.size)(states, measured, time), law.desired.map(picks.size)(states, measured,
                                                                                                     time)]
    outlined = law.codegen.map(picks.size)(states, measured, time)
    for expected, got in zip(evaluator, outlined):
        np.testing.assert_array_equal(np.array(got), np.array(expected))
    called = {function.name() for function in law.codegen.find_functions()}
    assert ("mpc_admm_iteration" in called) == (horizon > 1)
    assert "inverse_interval" in called if design == "mpc_passive" else "inverse_interval" not in called
    assert law.codegen.n_instructions() < law.function.n_instructions() / (10 if horizon > 1 else 1)


@needs_arm
@needs_compiler
def test_the_semi_active_mpc_fits_a_cortex_m4f(tmp_path):
    """mpc_passive as the file has it (horizon 20, 26 ADMM iterations): its single-precision C is under the
    issue's 48 kB of Cortex-M4F text (it was 361 kB written out), float throughout, and its double-precision C
    still gives the evaluator's outputs."""
    result = export(load_study(QUARTER), "mpc_passive", tmp_path / "mpc", check=True)
    assert result["vectors"]["replay"]["max_relative"] == 0.0
    assert result["check"]["passed"] and result["check"]["max_relative"] <= TOLERANCE
    cortex = result["cortex_m4f"]
    assert cortex["text"] < 48 * 1024 and cortex["data"] == 0 and cortex["bss"] == 0, cortex
    assert not [call for call in cortex.get("calls", []) if call.startswith("__aeabi_d")]


@pytest.mark.parametrize("path", sorted((ROOT / "models/dampers").glob("*.toml")), ids=lambda path: path.stem)
def test_the_outlined_inverse_model_is_the_inverse_model_to_the_bit(path):
    """Every damper file's inverse model with its intervals called as one function (what an exported MPC
    writes) gives the inverse model's command to the bit, steady and through a command lag, on random states,
    strokes, velocities and forces: the differences of the edges' forces are formed where they are
    expressions (the valve's ``(x + y) - y`` is ``x`` there, not in numbers)."""
    from mrcontrol.dampers import load_damper

    damper = load_damper(path)
    rng = np.random.default_rng(22)
    count, states = 4000, len(damper.state_names)
    arguments = (rng.standard_normal((states, count)) * 10.0 ** rng.uniform(-4, 0, (states, count)),
                 rng.standard_normal(count) * 0.02, rng.standard_normal(count) * 10.0 ** rng.uniform(-4, 0.5, count),
                 rng.standard_normal(count) * 10.0 ** rng.uniform(0, 3.5, count))
    for lag in (None, 1e-3):
        inverse, outlined = damper.inverse_model(lag), damper.inverse_model(lag, True)
        expected = np.array(inverse.map(count)(*arguments))
        np.testing.assert_array_equal(np.array(outlined.map(count)(*arguments)), expected)
        assert outlined.n_instructions() <= inverse.n_instructions()
