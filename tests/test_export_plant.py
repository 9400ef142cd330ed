"""`mrcontrol export --plant --fmu` (issue 22, item 5): the vehicle with its dampers as an FMI 2.0 co-simulation FMU.

The plant FMU must be the evaluator's plant: its sub-step the evaluator's RK4 sub-step operation for operation, its
outputs the loop's signals; fed the evaluator's commands it must give the evaluator's signals, and co-simulated
with the controller FMU (``--fmu``) at the controller's sample time, by a master of FMPy's ``FMU2Slave``, it must
give the indices of ``mrcontrol simulate`` within 1 % (the acceptance of issue 22) for the skyhook of
designs/controllers_quarter.toml and MR-LQG of designs/stutz2011.toml (its rigid paved road), over 2 s. A design
on the exponential integrator (MR-LQG) is checked against its reference run on RK4 (its ``reference_substeps``). The
reference indices are the evaluator's own (``Study.evaluate`` on CasADi's virtual machine, what ``mrcontrol
simulate --duration 2 --no-compile --json`` prints), computed here, not copied. The tests that build FMUs skip,
with the reason, where no C compiler or no FMPy is found; the C is built at -O0.
"""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import numpy as np
import pytest

from mrcontrol.cli import main
from mrcontrol.compiled import compiler_command
from mrcontrol.errors import UserError
from mrcontrol.export import (COSIMULATION_TOLERANCE, cosimulate, cosimulation_agreement, export_design, exported_law,
                              exported_plant, read_road, replay_plant)
from mrcontrol.export.cosimulation import evaluator_run, plant_replay_difference
from mrcontrol.export.plant import plant_outputs, substep_count
from mrcontrol.study import RunOptions, load_study

ROOT = Path(__file__).resolve().parents[1]
QUARTER = ROOT / "designs/controllers_quarter.toml"
STUTZ = ROOT / "designs/stutz2011.toml"

needs_compiler = pytest.mark.skipif(compiler_command() is None, reason="no C compiler found ($CC, cc, gcc, clang)")
try:
    import fmpy
except ImportError:  # pragma: no cover - FMPy is in the test extra
    fmpy = None
needs_fmpy = pytest.mark.skipif(fmpy is None, reason="FMPy is not installed (pip install -e '.[test]')")


def export(study, design, out, **options):
    """export_design with the plant and the tests' defaults: -O0, a short timing loop, 0.2 s of vectors."""
    options = {"duration": 0.2, "optimization": "-O0", "timing": 0.01, "fmu": True, "plant": True, **options}
    return export_design(study, design, out, **options)


# --- the plant as CasADi functions ----------------------------------------------------------------------------


def test_the_plant_is_the_loops_vehicle_with_its_dampers():
    """MR-LQG drives two Bouc-Wen dampers with a command lag: their states are the plant's, its inputs the road
    under each wheel and the two commands, its outputs the scored signals and the law's measurements."""
    law = exported_law(load_study(STUTZ), "MR-LQG")
    plant = exported_plant(law, substeps=10)
    assert plant.identifier == "mr_lqg_plant" and plant.sample_time == 2e-4 and plant.substeps == 10
    assert [(p.name, p.unit) for p in plant.inputs] == [
        ("front_road", "m"), ("front_road_velocity", "m/s"), ("rear_road", "m"), ("rear_road_velocity", "m/s"),
        ("front_command", "V"), ("rear_command", "V")]
    names = [p.name for p in plant.outputs]
    for signal in law.study.signals:
        assert signal in names
    measured_by_the_plant = [m for m in law.law.measurements if m not in ("front_road", "rear_road")]
    assert all(m in names for m in measured_by_the_plant)
    assert not {"front_road", "front_command"} & set(names)                     # inputs are not outputs
    assert plant.state_names[-6:] == ("front_damper_y", "front_damper_h", "front_damper_psi", "rear_damper_y",
                                      "rear_damper_h", "rear_damper_psi")
    assert plant.n_state == 20 and plant.initial_state.shape == (20,)
    np.testing.assert_array_equal(plant.command_start, [0.0, 0.0])
    inputs = [p.name for p in plant.inputs]
    feeds = {names[i]: {inputs[j] for j in plant.feedthrough[i]} for i in range(len(names))}
    assert feeds["front_suspension_deflection"] == set()                      # the state alone
    assert feeds["front_tyre_deflection"] == {"front_road"}
    # the command reaches the force through the damper's command lag (its state psi), not at once
    assert feeds["front_damper_force"] == set() and feeds["driver_acceleration"] == set()


def test_the_plant_gives_the_derivative_of_each_scored_signal():
    law = exported_law(load_study(STUTZ), "MR-LQG")
    names = plant_outputs(law.loop, ("driver_displacement",), {"driver_displacement": "driver_velocity"})
    assert "driver_velocity" in names
    assert "driver_velocity" not in plant_outputs(law.loop, ("driver_displacement",), {})


@pytest.mark.parametrize(("path", "design", "substeps"), [(QUARTER, "skyhook", 5), (STUTZ, "MR-LQG", 10)])
def test_the_plants_substep_is_the_evaluators_operation_for_operation(path, design, substeps):
    """With h = T / n, width = 1 / n and start = k / n the plant's sub-step gives the evaluator's (its RK4,
    mrcontrol.closedloop.step.rk4_substep) to the bit, on random states, commands and roads."""
    law = exported_law(load_study(path), design)
    plant = exported_plant(law, substeps)
    loop = law.loop
    rng = np.random.default_rng(7)
    n_state, n_command, n_road = plant.n_state, plant.n_commands, plant.n_disturbances
    evaluator = loop.substep(substeps)
    for k in range(substeps):
        state = rng.normal(scale=1e-2, size=n_state)
        command = rng.uniform(0.0, 1.0, size=n_command)
        now, following = rng.normal(scale=1e-2, size=(2, n_road))
        expected = evaluator(state, command, now, following, k / substeps, plant.parameters)
        got = plant.substep(state, command, now, following, k / substeps, 1.0 / substeps,
                            loop.sample_time / substeps, plant.parameters)
        np.testing.assert_array_equal(np.array(got), np.array(expected))


def test_a_step_is_counted_in_substeps():
    assert substep_count(2e-4, 2e-4, 10) == 10
    assert substep_count(4e-4, 2e-4, 10) == 20        # two samples
    assert substep_count(3e-5, 2e-4, 10) == 2         # 1.5 sub-steps: rounded up
    assert substep_count(0.001 * 3, 0.001, 5) == 15   # 0.003 / 0.0002 is 14.999999999999998


# --- the plant FMU --------------------------------------------------------------------------------------------


@needs_fmpy
@needs_compiler
def test_the_plant_fmu_validates_and_declares_its_variables(tmp_path):
    from fmpy import read_model_description
    from fmpy.validation import validate_fmu

    out = tmp_path / "sky"
    result = export(load_study(QUARTER), "skyhook", out, check=True)
    assert result["files"] == ["README.md", "skyhook.c", "skyhook.fmu", "skyhook.h", "skyhook_plant.fmu",
                               "skyhook_road.csv", "skyhook_test.c", "skyhook_vectors.csv"]
    path = out / "skyhook_plant.fmu"
    assert validate_fmu(str(path)) == []
    plant = result["plant"]
    assert plant["path"] == str(path) and plant["substeps"] == 5 and plant["state_size"] == 6
    assert plant["states"][-2:] == ["damper_y", "damper_h"]                    # the Bouc-Wen states live here
    assert plant["fmpy"]["problems"] == [] and plant["fmpy"]["passed"], plant["fmpy"]
    described = read_model_description(str(path))
    variables = {v.name: v for v in described.modelVariables}
    assert [v.name for v in described.modelVariables if v.causality == "input"] == ["road", "road_velocity",
                                                                                     "command"]
    assert variables["road"].variability == "continuous" and variables["command"].variability == "discrete"
    assert variables["command"].unit == "A" and float(variables["command"].start) == 0.0
    assert variables["body_acceleration"].causality == "output" and variables["body_acceleration"].unit == "m/s²"
    assert variables["substeps"].type == "Integer" and int(variables["substeps"].start) == 5
    assert variables["sample_time"].causality == "calculatedParameter"
    assert described.coSimulation.canInterpolateInputs
    dependencies = {u.variable.name: {v.name for v in u.dependencies} for u in described.outputs}
    assert dependencies["damper_force"] == {"command"} and dependencies["suspension_deflection"] == set()
    with zipfile.ZipFile(path) as archive:
        assert set(archive.namelist()) == {
            "modelDescription.xml", "sources/skyhook_plant.h", "sources/skyhook_plant.c",
            "sources/skyhook_plant_outputs.c", "sources/skyhook_plant_fmi2.c", "binaries/linux64/skyhook_plant.so"}
    road = read_road(out / "skyhook_road.csv")                                  # reads back to the same doubles
    run = evaluator_run(exported_law(load_study(QUARTER), "skyhook"), 0.2)
    np.testing.assert_array_equal(road["time"], run.time)
    np.testing.assert_array_equal(road["road"], run.disturbances["road"])
    readme = (out / "README.md").read_text()
    assert "skyhook_plant.fmu" in readme and "skyhook_road.csv" in readme and "the plant FMU" in readme


@needs_fmpy
@needs_compiler
def test_fed_the_evaluators_commands_the_plant_gives_its_signals(tmp_path):
    """The plant alone, each command held over its sample and the road ramped to the next sample, gives every
    signal the evaluator recorded, the Bouc-Wen and lag states too; holding the road instead (no input
    derivatives) moves them by percents, which is what the ramp is for."""
    import mrcontrol.export.cosimulation as cosimulation

    law = exported_law(load_study(STUTZ), "MR-LQG")
    export(law.study, "MR-LQG", tmp_path / "lqg")
    run = evaluator_run(law, 0.2)
    road = {"time": run.time, **run.disturbances}
    commands = {name: run.response[name] for name in ("front_command", "rear_command")}
    replayed = replay_plant(tmp_path / "lqg" / "mr_lqg_plant.fmu", road, commands)
    assert "front_damper_psi" in replayed.signals
    difference = plant_replay_difference(run, replayed)
    assert difference["passed"] and difference["largest"] < 1e-12, difference

    original = cosimulation._set_road
    try:
        cosimulation._set_road = lambda plant, references, table, k, step: plant.fmu.setReal(references,
                                                                                             table[:, k].tolist())
        held = plant_replay_difference(run, replay_plant(tmp_path / "lqg" / "mr_lqg_plant.fmu", road, commands))
    finally:
        cosimulation._set_road = original
    assert held["largest"] > 1e-3 and not held["passed"]


def test_a_design_on_the_exponential_integrator_is_checked_against_its_rk4_reference_run():
    """MR-LQG of designs/stutz2011.toml runs on the exponential integrator at one sub-step, its reference run on RK4
    at its ``reference_substeps`` (10): the run the exported plant (RK4's) is checked against is that one, sample
    for sample the evaluator's run of the design put on RK4 at 10 by overrides; the design's own run differs from
    it by the integrators' difference (1e-5 here, docs/closedloop.md); another key, another reference run."""
    study = load_study(STUTZ)
    law = exported_law(study, "MR-LQG")
    assert (law.loop.integrator, law.loop.substeps) == ("exponential", 1)
    run = evaluator_run(law, 0.1)
    rk4 = load_study(STUTZ, overrides={"designs.MR-LQG.integrator": "rk4", "designs.MR-LQG.substeps": 10})
    rk4, study = rk4.with_overrides(duration=0.1), study.with_overrides(duration=0.1)
    scenario = rk4.scenarios[law.scenario.name]
    expected = rk4.run(scenario, "MR-LQG", options=RunOptions(compile=False))
    own = study.run(scenario, "MR-LQG", options=RunOptions(compile=False))
    assert run.response.substeps == 10
    for name in ("front_damper_h", "body_acceleration", "front_command"):
        np.testing.assert_array_equal(run.response[name], expected[name])
    assert not np.array_equal(own["front_damper_h"], expected["front_damper_h"])
    finer = exported_law(load_study(STUTZ, overrides={"designs.MR-LQG.reference_substeps": 20}), "MR-LQG")
    assert evaluator_run(finer, 0.1).response.substeps == 20


@needs_fmpy
@needs_compiler
def test_fmpys_own_master_runs_the_plant_as_ours_does(tmp_path):
    """fmpy.simulate_fmu (the road held over each step: FMPy's derivatives would be those of the segment behind)
    gives, for the outputs that no input moves at once, what our master gives holding the road too."""
    import mrcontrol.export.cosimulation as cosimulation
    from fmpy import simulate_fmu

    law = exported_law(load_study(QUARTER), "skyhook")
    export(law.study, "skyhook", tmp_path / "sky")
    path = tmp_path / "sky" / "skyhook_plant.fmu"
    run = evaluator_run(law, 0.2)
    steps = len(run.time) - 1
    signals = np.zeros(steps + 1, dtype=[(name, float) for name in ("time", "road", "road_velocity", "command")])
    signals["time"] = run.time
    for name in ("road", "road_velocity"):
        signals[name] = run.disturbances[name]
    signals["command"] = np.r_[run.response["command"], run.response["command"][-1]]
    state_only = ["suspension_deflection", "body_velocity", "damper_y", "damper_h"]
    fmpy_result = simulate_fmu(str(path), stop_time=steps * 1e-3, step_size=1e-3, output_interval=1e-3,
                               input=signals, output=state_only)
    original = cosimulation._set_road
    try:
        cosimulation._set_road = lambda plant, references, table, k, step: plant.fmu.setReal(references,
                                                                                             table[:, k].tolist())
        ours = replay_plant(path, {"time": run.time, **run.disturbances}, {"command": run.response["command"]})
    finally:
        cosimulation._set_road = original
    for name in state_only:   # FMPy records after each step, ours before it: one sample apart; FMPy's steps are
        # its communication points' differences (k + 1) T - k T, not T: round-off
        np.testing.assert_allclose(fmpy_result[name][1:steps], ours.signals[name][1:], rtol=1e-11, atol=0)


@needs_fmpy
@needs_compiler
def test_the_substeps_parameter_and_a_longer_step(tmp_path):
    """``substeps`` is settable before initialisation; a step of two samples is the two steps of one (the road
    held), to round-off (FMPy's steps are differences of its communication points)."""
    from fmpy import simulate_fmu

    export(load_study(QUARTER), "skyhook", tmp_path / "sky")
    path = str(tmp_path / "sky" / "skyhook_plant.fmu")
    start = {"road": 0.01, "command": 1.0}
    fine = simulate_fmu(path, stop_time=0.02, step_size=1e-3, output_interval=1e-3, start_values=start,
                        output=["suspension_deflection"])
    coarse = simulate_fmu(path, stop_time=0.02, step_size=2e-3, output_interval=2e-3, start_values=start,
                          output=["suspension_deflection"])
    np.testing.assert_allclose(coarse["suspension_deflection"], fine["suspension_deflection"][::2], rtol=1e-12,
                               atol=0)
    assert fine["suspension_deflection"][-1] != 0.0
    one = simulate_fmu(path, stop_time=0.02, step_size=1e-3, output_interval=1e-3,
                       start_values={**start, "substeps": 1}, output=["suspension_deflection"])
    gap = np.max(np.abs(one["suspension_deflection"] - fine["suspension_deflection"]))
    assert gap > 1e-3 * np.max(np.abs(fine["suspension_deflection"]))   # one sub-step a sample: another integration
    with pytest.raises(Exception, match="fmi2SetInteger"):
        simulate_fmu(path, stop_time=0.002, step_size=1e-3, start_values={"substeps": 0})


# --- the acceptance: the two FMUs co-simulated against the evaluator -----------------------------------------


def _master(plant_path: Path, controller_path: Path, road: dict) -> dict:
    """A master of the test's own (FMU2Slave, no package code): the controller first at each sample, the road
    ramped to the next sample; the plant's outputs after the command."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    slaves = []
    for path in (plant_path, controller_path):
        described = read_model_description(str(path))
        fmu = FMU2Slave(guid=described.guid, unzipDirectory=extract(str(path)),
                        modelIdentifier=described.coSimulation.modelIdentifier, instanceName=path.stem)
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        slaves.append((fmu, {v.name: v for v in described.modelVariables}))
    (plant, on_plant), (controller, on_controller) = slaves
    time = road["time"]
    step = time[1] - time[0]
    roads = [name for name in road if name != "time"]
    inputs = [name for name, v in on_controller.items() if v.causality == "input"]
    commands = [name for name, v in on_plant.items() if v.causality == "input" and name not in roads]
    outputs = [name for name, v in on_plant.items() if v.causality == "output"]
    recorded = {name: np.empty(len(time) - 1) for name in outputs}
    for k in range(len(time) - 1):
        plant.setReal([on_plant[n].valueReference for n in roads], [road[n][k] for n in roads])
        plant.setRealInputDerivatives([on_plant[n].valueReference for n in roads], [1] * len(roads),
                                      [(road[n][k + 1] - road[n][k]) / step for n in roads])
        measured = [road[n][k] if n in roads else plant.getReal([on_plant[n].valueReference])[0] for n in inputs]
        controller.setReal([on_controller[n].valueReference for n in inputs], measured)
        controller.doStep(time[k], step)
        plant.setReal([on_plant[n].valueReference for n in commands],
                      controller.getReal([on_controller[n].valueReference for n in commands]))
        values = plant.getReal([on_plant[n].valueReference for n in outputs])
        for name, value in zip(outputs, values):
            recorded[name][k] = value
        plant.doStep(time[k], step)
    for fmu, _ in slaves:
        fmu.terminate()
        fmu.freeInstance()
    return recorded


@needs_fmpy
@needs_compiler
@pytest.mark.parametrize(("path", "design"), [(QUARTER, "skyhook"), (STUTZ, "MR-LQG")], ids=["skyhook", "mr_lqg"])
def test_the_two_fmus_cosimulated_give_the_evaluators_indices(tmp_path, path, design):
    """The acceptance of issue 22, item 5: co-simulated at the controller's sample time over the first 2 s of the
    design's first scenario, the plant FMU and the controller FMU give every index of ``mrcontrol simulate``
    (rms, max, d_rms of each scored signal, the comfort figures) within 1 % (measured: 0, to the bit, for the
    skyhook; 5.4e-7 for MR-LQG, which runs on the exponential integrator while its plant and reference run are
    RK4's)."""
    study = load_study(path)
    result = export(study, design, tmp_path / "out", duration=2.0, check=True)
    agreement = result["plant"]["fmpy"]["cosimulation"]
    assert agreement["passed"] and agreement["largest_relative"] <= COSIMULATION_TOLERANCE, agreement
    law = exported_law(study, design)
    name = law.identifier
    folder = tmp_path / "out"
    # the evaluator as `mrcontrol simulate DESIGN --duration 2 --no-compile --json` scores it
    evaluation = study.only([study.baseline, design]).evaluate([law.scenario.name],
                                                               options=RunOptions(duration=2.0, compile=False))
    (entry,) = [d for d in evaluation.scenarios[0].designs if d.name == design]
    run = evaluator_run(law, 2.0)
    ours = cosimulate(folder / f"{name}_plant.fmu", folder / f"{name}.fmu", folder / f"{name}_road.csv")
    theirs = _master(folder / f"{name}_plant.fmu", folder / f"{name}.fmu", read_road(folder / f"{name}_road.csv"))
    for signal in study.signals:
        np.testing.assert_array_equal(ours.signals[signal], theirs[signal])    # the package's master is the test's
    figures = cosimulation_agreement(law, run, ours)
    for signal, result_of in entry.signals.items():
        for index in ("rms", "max", "d_rms"):
            expected = getattr(result_of.indices, index)
            got = figures["signals"][signal][index]["cosimulation"]
            assert abs(got - expected) <= COSIMULATION_TOLERANCE * abs(expected), (signal, index, got, expected)
    for signal, comfort in entry.comfort.items():
        got = figures["comfort"][signal]["a_w"]["cosimulation"]
        assert abs(got - comfort.a_w) <= COSIMULATION_TOLERANCE * comfort.a_w


@needs_fmpy
@needs_compiler
def test_the_agreement_fails_with_another_law(tmp_path):
    """The check can fail: the plant co-simulated with the skyhook of twice the gain is not the evaluator's run
    of the design, and its indices say so (beyond 1 %)."""
    study = load_study(QUARTER)
    export(study, "skyhook", tmp_path / "nominal")
    export_design(load_study(QUARTER, {"designs.skyhook.c_sky": 5000.0}), "skyhook", tmp_path / "stiffer", fmu=True,
                  duration=0.2, optimization="-O0")
    law = exported_law(study, "skyhook")
    run = evaluator_run(law, 1.0)
    other = cosimulate(tmp_path / "nominal" / "skyhook_plant.fmu", tmp_path / "stiffer" / "skyhook.fmu",
                       {"time": run.time, **run.disturbances})
    figures = cosimulation_agreement(law, run, other)
    assert not figures["passed"] and figures["largest_relative"] > COSIMULATION_TOLERANCE


@needs_fmpy
@needs_compiler
def test_a_master_that_holds_the_road_misses_the_tolerance(tmp_path):
    """Without the road's derivatives the plant holds the road over each sample (half a sample late on average):
    over 2 s the skyhook's tyre deflection rms moves by 1.7 % (docs/export.md), beyond the 1 % of the check."""
    import mrcontrol.export.cosimulation as cosimulation

    study = load_study(QUARTER)
    export(study, "skyhook", tmp_path / "sky")
    law = exported_law(study, "skyhook")
    run = evaluator_run(law, 2.0)
    original = cosimulation._set_road
    try:
        cosimulation._set_road = lambda plant, references, table, k, step: plant.fmu.setReal(references,
                                                                                             table[:, k].tolist())
        held = cosimulate(tmp_path / "sky" / "skyhook_plant.fmu", tmp_path / "sky" / "skyhook.fmu",
                          {"time": run.time, **run.disturbances})
    finally:
        cosimulation._set_road = original
    figures = cosimulation_agreement(law, run, held)
    assert not figures["passed"]
    assert figures["signals"]["tyre_deflection"]["rms"]["relative"] > COSIMULATION_TOLERANCE


@needs_fmpy
@needs_compiler
def test_fmus_that_do_not_connect_are_refused_in_one_line(tmp_path):
    export(load_study(QUARTER), "skyhook", tmp_path / "sky")
    export(load_study(STUTZ), "MR-LQG", tmp_path / "lqg")
    run = evaluator_run(exported_law(load_study(QUARTER), "skyhook"), 0.01)
    with pytest.raises(UserError, match="do not connect") as error:
        cosimulate(tmp_path / "sky" / "skyhook_plant.fmu", tmp_path / "lqg" / "mr_lqg.fmu",
                   {"time": run.time, **run.disturbances})
    assert "\n" not in str(error.value)
    with pytest.raises(UserError, match="no disturbance 'front_road'"):
        cosimulate(tmp_path / "sky" / "skyhook_plant.fmu", tmp_path / "sky" / "skyhook.fmu",
                   {"time": run.time, "front_road": run.time * 0})


# --- bad input and the command ----------------------------------------------------------------------------------


def run_command(capsys, *arguments):
    try:
        status = main(["export", *map(str, arguments)])
    except SystemExit as exit:   # argparse's usage errors
        status = exit.code
    captured = capsys.readouterr()
    return status, captured.out, captured.err


@pytest.mark.parametrize(("arguments", "words"), [
    (["--design", "skyhook", "--plant"], "--plant: the plant is exported as an FMI 2.0 co-simulation FMU only"),
    (["--design", "bound_mr", "--plant", "--fmu"], "--design: "),
    (["--plant", "--fmu"], "the following arguments are required: --design"),
])
def test_bad_plant_requests_are_one_line_and_exit_2(tmp_path, capsys, arguments, words):
    status, printed, err = run_command(capsys, QUARTER, "--out", tmp_path / "out", *arguments)
    assert status == 2 and words in err and len(err.strip().splitlines()) == 1 and not printed, err
    assert not (tmp_path / "out").exists()


def test_the_plant_without_the_fmu_is_refused_from_python_too(tmp_path):
    with pytest.raises(UserError) as error:
        export_design(load_study(QUARTER), "skyhook", tmp_path / "out", plant=True)
    assert error.value.parameter == "plant" and not list(tmp_path.iterdir())


@needs_fmpy
@needs_compiler
def test_the_command_prints_the_plants_figures(tmp_path, capsys):
    out = tmp_path / "sky"
    status, printed, err = run_command(capsys, QUARTER, "--design", "skyhook", "--out", out, "--fmu", "--plant",
                                       "--json")
    assert status == 0, err
    result = json.loads(printed)
    assert result["fmu"]["path"] == str(out / "skyhook.fmu")                   # the keys there were, unchanged
    plant = result["plant"]
    assert plant["path"] == str(out / "skyhook_plant.fmu") and plant["fmpy"] is None   # not checked
    assert [p["name"] for p in plant["inputs"]] == ["road", "road_velocity", "command"]
    status, printed, err = run_command(capsys, QUARTER, "--design", "skyhook", "--out", out, "--fmu", "--plant",
                                       "--check")
    assert status == 0, err
    assert "plant FMU: " in printed and "indices within 0 relative: passed" in printed
