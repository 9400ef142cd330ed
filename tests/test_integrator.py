"""The exponential integrator (``integrator = "exponential"``) against exact solutions and RK4 (issue 30, item 1)."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg

from mrcontrol.closedloop import ClosedLoop
from mrcontrol.closedloop.exponential import modal_basis, sample_integration
from mrcontrol.dampers import load_damper
from mrcontrol.errors import UserError
from mrcontrol.indices import signal_indices
from mrcontrol.params import ParameterError
from mrcontrol.roads import ISO8608Road
from mrcontrol.study import RunOptions, load_study, road_inputs
from mrcontrol.vehicles import Vehicle, load_vehicle

ROOT = Path(__file__).resolve().parents[1]
QUARTER = ROOT / "models/sosthene2018_quarter.toml"
FLEXIBLE = ROOT / "models/stutz2011_flexible.toml"
SHEN = ROOT / "models/dampers/shen2005.toml"
BENCHMARK = ROOT / "designs/benchmark_quarter_skyhook.toml"
SCORED = ("body_displacement", "body_acceleration", "suspension_deflection", "tyre_deflection")


def iso_road(loop, time, seed=1):
    """ISO 8608 class C at 20 m/s under every wheel of the loop's vehicle."""
    return road_inputs(loop.vehicle, ISO8608Road("C"), time, 20.0, seed)


def exact_run(loop, time, disturbances):
    """The plant's outputs at every sample but the last, integrated exactly: over each sample
    ``x+ = Phi x + Gamma0 d_k + Gamma1 (d_k+1 - d_k)`` (the disturbance linear between samples;
    ``scipy.linalg.expm`` of the augmented matrix), outputs ``C x + D d``."""
    plant = loop.plant
    a, b, c, d = (np.asarray(m, float) for m in (plant.A, plant.B, plant.C, plant.D))
    n, k = a.shape[0], b.shape[1]
    table = np.array([np.broadcast_to(disturbances.get(name, 0.0), time.shape) for name in plant.input_labels])
    augmented = np.zeros((n + 2 * k, n + 2 * k))
    augmented[:n, :n] = a * loop.sample_time
    augmented[:n, n: n + k] = b * loop.sample_time
    augmented[n: n + k, n + k:] = np.eye(k)
    exponential = scipy.linalg.expm(augmented)
    phi, start, ramp = exponential[:n, :n], exponential[:n, n: n + k], exponential[:n, n + k:]
    x, outputs = np.zeros(n), []
    for i in range(len(time) - 1):
        outputs.append(c @ x + d @ table[:, i])
        x = phi @ x + start @ table[:, i] + ramp @ (table[:, i + 1] - table[:, i])
    return dict(zip(plant.output_labels, np.array(outputs).T))


def largest_relative_difference(found, reference):
    return max(abs(found[s][k] / reference[s][k] - 1) for s in reference for k in reference[s])


def indices_of(response):
    return signal_indices({name: response[name] for name in SCORED}, response.time[1] - response.time[0])


@pytest.mark.parametrize("modal", [True, False])
@pytest.mark.parametrize("substeps", [1, 3])
def test_a_linear_vehicle_without_dampers_is_integrated_exactly(modal, substeps):
    # A passive quarter car (its own passive damper is part of the linear plant: no damper state, no
    # nonlinear force) over 2 s of ISO road: the exponential step equals the exact discrete solution to
    # rounding, in modal coordinates and in the vehicle's own, at any sub-step.
    loop = ClosedLoop(load_vehicle(QUARTER), sample_time=1e-3, substeps=substeps, compile=False,
                      integrator="exponential")
    loop._modal = modal   # the way the vehicle is advanced, chosen (else from its modal basis)
    time = loop.time_grid(2.0)
    road = iso_road(loop, time)
    exact = exact_run(loop, time, road)
    response = loop.simulate(time, road)
    for name in loop.plant.output_labels:
        scale = np.abs(exact[name]).max()
        assert np.abs(response[name] - exact[name]).max() < 1e-11 * scale, name


def test_the_flexible_car_without_dampers_takes_one_sub_step_and_is_exact():
    # Seed 001's flexible half car (26 states, bending modes up to 320 Hz), passive, sampled at 100 Hz: RK4
    # needs 9 sub-steps a sample for its fastest mode; the exponential step needs one, and is exact.
    vehicle = load_vehicle(FLEXIBLE)
    rk4 = ClosedLoop(vehicle, sample_time=0.01, compile=False)
    loop = ClosedLoop(vehicle, sample_time=0.01, compile=False, integrator="exponential")
    assert rk4.substeps == 9 and loop.substeps == 1 and loop.modal
    time = loop.time_grid(3.0)
    road = road_inputs(vehicle, ISO8608Road("C"), time, 20.0, 1)
    exact = exact_run(loop, time, road)
    response = loop.simulate(time, road)
    for name in ("driver_acceleration", "seat_base_acceleration", "front_suspension_deflection"):
        assert np.abs(response[name] - exact[name]).max() < 1e-10 * np.abs(exact[name]).max(), name


def test_a_perturbed_vehicle_gets_its_own_exponential_through_the_parameters():
    vehicle = load_vehicle(QUARTER)
    heavier = Vehicle(replace(vehicle.parameters, body=replace(vehicle.parameters.body, mass=320.0)))
    damper = load_damper(SHEN)
    loop = ClosedLoop(vehicle, dampers={"wheel": damper}, compile=False, integrator="exponential")
    direct = ClosedLoop(heavier, dampers={"wheel": damper}, compile=False, integrator="exponential")
    time = loop.time_grid(1.0)
    road = iso_road(loop, time)
    found = loop.simulate(time, road, parameters=loop.parameters(heavier))
    expected = direct.simulate(time, road)
    assert np.allclose(found["body_acceleration"], expected["body_acceleration"], rtol=1e-9, atol=1e-9)
    assert not np.allclose(found["body_acceleration"], loop.simulate(time, road)["body_acceleration"])


def test_a_passive_mr_quarter_car_agrees_with_converged_rk4():
    # The benchmark's quarter car with the Shen MR damper at its lowest current, 2 s of ISO road, at the
    # default sub-step against RK4 at 64 sub-steps (converged: its signals within 2e-12 of 32 sub-steps').
    # The default is one sub-step a sample: the Bouc-Wen variable's damping diagonal is advanced exactly, and
    # what is left explicit is slow (RK4 needs 5 for the damper's rate). Tolerance 1e-6: what compiled and
    # virtual-machine loops are held to (tests/test_compiled.py), so that any error of the method beyond
    # rounding fails, and 5000 times tighter than the issue's 0.5 %; measured 3.3e-8 on the signals' peaks
    # (RK4 itself at 5 sub-steps: 1.4e-8).
    vehicle, damper = load_vehicle(QUARTER), load_damper(SHEN)
    loop = ClosedLoop(vehicle, dampers={"wheel": damper}, sample_time=1e-3, integrator="exponential")
    reference = ClosedLoop(vehicle, dampers={"wheel": damper}, sample_time=1e-3, substeps=64)
    assert loop.substeps == 1
    assert ClosedLoop(vehicle, dampers={"wheel": damper}, sample_time=1e-3).substeps == 5
    time = loop.time_grid(2.0)
    road = iso_road(loop, time)
    difference = largest_relative_difference(indices_of(loop.simulate(time, road)),
                                             indices_of(reference.simulate(time, road)))
    assert difference < 1e-6


def test_the_method_is_fourth_order():
    # Halving the sub-step divides the error (the largest of each scored signal against RK4 at 64
    # sub-steps, relative to its range) by sixteen: measured orders 3.99 and 3.93 from 4 to 8 to 16
    # sub-steps (errors 1.4e-10, 8.6e-12, 5.6e-13; at 32 the rounding of the reference is reached).
    vehicle, damper = load_vehicle(QUARTER), load_damper(SHEN)
    reference = ClosedLoop(vehicle, dampers={"wheel": damper}, sample_time=1e-3, substeps=64)
    time = reference.time_grid(2.0)
    road = iso_road(reference, time)
    exact = reference.simulate(time, road)
    errors = []
    for substeps in (4, 8, 16):
        loop = ClosedLoop(vehicle, dampers={"wheel": damper}, sample_time=1e-3, substeps=substeps,
                          integrator="exponential")
        response = loop.simulate(time, road)
        errors.append(max(np.abs(response[n] - exact[n]).max() / np.abs(exact[n]).max() for n in SCORED))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all((orders > 3.6) & (orders < 4.4)), orders


def test_the_loop_function_computes_its_data_from_the_parameters():
    # ClosedLoop.function keeps its six inputs (mrcontrol.export follows a run through it): the exponential
    # step's data are computed from the parameters given, and the run is the evaluator's, bit for bit.
    loop = ClosedLoop(load_vehicle(QUARTER), dampers={"wheel": load_damper(SHEN)}, compile=False,
                      integrator="exponential")
    time, table, noise = loop.input_table(loop.time_grid(0.05), iso_road(loop, loop.time_grid(0.05)))
    steps = len(time) - 1
    _, signals = loop.function(steps)(loop.initial_state(), table[:, :steps], table[:, 1:], time[:steps][None],
                                      noise, loop.parameters())
    response = loop.simulate(time, {name: table[i] for i, name in enumerate(loop.disturbances)})
    assert np.array_equal(np.asarray(signals)[loop.signal_names.index("body_acceleration")],
                          response["body_acceleration"])


def test_a_sub_step_costs_fewer_operations_than_rk4s_on_the_flexible_car():
    # What the exponential step saves, counted (not timed: the machine is shared): one sample of seed 001's
    # MR-VSC on the flexible car, the integration alone. At its reference run's 10 sub-steps: measured 23 042
    # operations against RK4's 31 230 (0.74; 18 118 before the dampers' damping diagonal was taken in: its
    # Jacobian and phi functions cost about 500 operations a sub-step); at one sub-step, which the damping
    # diagonal allows on the stiff Lai & Liao dampers (tests below; RK4 takes ten), 5 252: 0.17 of RK4's ten
    # (the time, mrcontrol bench: docs/closedloop.md).
    study = load_study(ROOT / "designs/stutz2011.toml", overrides={"designs.MR-VSC.integrator": "rk4",
                                                                   "designs.MR-VSC.substeps": 10})
    scenario = study.scenarios["paved_flexible"]
    rk4 = study.closed_loop("MR-VSC", scenario.model, options=RunOptions(compile=False))
    exponential = load_study(ROOT / "designs/stutz2011.toml", overrides={"designs.MR-VSC.substeps": 10}).closed_loop(
        "MR-VSC", scenario.model, options=RunOptions(compile=False))
    assert exponential.integrator == "exponential" and exponential.substeps == rk4.substeps == 10
    theirs = 10 * rk4.substep(10).n_instructions()
    assert sample_integration(exponential, 10).n_instructions() < 0.8 * theirs
    assert sample_integration(exponential, 1).n_instructions() < 0.2 * theirs


def test_the_damping_diagonal_lets_one_sub_step_hold_the_stiff_bouc_wen_damper():
    # Seed 001's rigid half car, MR-LQG on the paved road (the Lai & Liao dampers: their Bouc-Wen variable's
    # rate reaches 7e4 1/s at the road's 3 m/s strokes, so RK4 takes 10 sub-steps of 20 us a 200-us sample).
    # The exponential integrator takes the variable's damping diagonal exactly (ETDRK4 with it frozen over the
    # sub-step): one sub-step a sample, against RK4 at 10 (converged: within 5.5e-7 of RK4 at 40 on the whole
    # 10 s, docs/closedloop.md's table of stutz2011). Measured on these 0.4 s: 1.6e-6 (7.7e-6 on the 10 s, the
    # flexible car's smooth law within 1.3e-5, docs/closedloop.md); tolerance 1e-4, 50 times the error and
    # 50 times under the 0.5 %.
    study = load_study(ROOT / "designs/stutz2011.toml").with_overrides(duration=0.4)
    scenario = study.scenarios["paved_rigid"]

    def scored(overrides):
        changed = load_study(ROOT / "designs/stutz2011.toml", overrides=overrides).with_overrides(duration=0.4)
        response = changed.run(changed.scenarios["paved_rigid"], "MR-LQG", options=RunOptions(compile=False))
        names = ("body_acceleration", "pitch_acceleration", "front_suspension_deflection",
                 "rear_suspension_deflection", "front_tyre_deflection", "rear_tyre_deflection", "front_damper_force")
        return response, signal_indices({name: response[name] for name in names}, response.time[1] - response.time[0])

    exponential, found = scored({})   # the file's: the exponential integrator at one sub-step a sample
    rk4, reference = scored({"designs.MR-LQG.integrator": "rk4", "designs.MR-LQG.substeps": 10})
    assert exponential.substeps == 1 and rk4.substeps == 10
    assert largest_relative_difference(found, reference) < 1e-4
    loop = study.closed_loop("MR-LQG", scenario.model, options=RunOptions(compile=False))
    assert (loop.integrator, loop.substeps, study.designs["MR-LQG"].reference_substeps) == ("exponential", 1, 10)


def test_the_design_key_at_file_level_and_per_design():
    study = load_study(BENCHMARK, overrides={"integrator": "exponential", "designs.passive.integrator": "rk4"})
    assert study.designs["skyhook"].integrator == "exponential"
    assert study.designs["passive"].integrator == "rk4"
    assert study.closed_loop("skyhook", options=RunOptions(compile=False)).integrator == "exponential"
    assert all(design.integrator == "rk4" for design in load_study(BENCHMARK).designs.values())


@pytest.mark.parametrize("key, value", [("integrator", "euler"), ("integrator", 4),
                                        ("designs.skyhook.integrator", "RK4"),
                                        ("designs.skyhook.integrator", True)])
def test_a_bad_integrator_is_refused_in_one_line_naming_file_and_key(key, value):
    with pytest.raises(ParameterError) as error:
        load_study(BENCHMARK, overrides={key: value})
    message = str(error.value)
    assert "\n" not in message
    assert "benchmark_quarter_skyhook.toml" in message and f"'{key}'" in message


@pytest.mark.parametrize("value", [0, 2.5, "ten"])
def test_a_bad_reference_substeps_is_refused_in_one_line_naming_file_and_key(value):
    key = "designs.MR-LQG.reference_substeps"
    with pytest.raises(ParameterError) as error:
        load_study(ROOT / "designs/stutz2011.toml", overrides={key: value})
    message = str(error.value)
    assert "\n" not in message and "stutz2011.toml" in message and f"'{key}'" in message


def test_a_bad_integrator_is_refused_by_the_loop():
    with pytest.raises(UserError, match="integrator: expected one of rk4, exponential"):
        ClosedLoop(load_vehicle(QUARTER), integrator="exact")


def test_the_modal_basis_of_a_defective_matrix_is_refused():
    # a double eigenvalue with one eigenvector (a critically damped mode): no basis; the vehicle is then
    # advanced in its own coordinates
    assert modal_basis(np.array([[0.0, 1.0], [-1.0, -2.0]])) is None
    basis, inverse, blocks = modal_basis(np.array([[0.0, 1.0], [-1.0, -0.5]]))
    assert np.allclose(basis @ scipy.linalg.block_diag(*blocks) @ inverse, [[0.0, 1.0], [-1.0, -0.5]])
