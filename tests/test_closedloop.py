"""The closed-loop evaluator against independent calculations."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from mrcontrol.closedloop import ClosedLoop
from mrcontrol.controllers import Skyhook, SkyhookOnOff
from mrcontrol.dampers import load_damper
from mrcontrol.indices import signal_indices
from mrcontrol.roads import ISO8608Road
from mrcontrol.study import load_study
from mrcontrol.study import road_inputs as study_road_inputs
from mrcontrol.vehicles import load_vehicle

ROOT = Path(__file__).resolve().parents[1]
QUARTER = ROOT / "models/sosthene2018_quarter.toml"
SHEN = ROOT / "models/dampers/shen2005.toml"
SCORED = ("body_displacement", "body_acceleration", "suspension_deflection", "tyre_deflection")


def road_inputs(loop, time, seed=1):
    """ISO 8608 class C at 20 m/s under the loop's wheel."""
    return study_road_inputs(loop.vehicle, ISO8608Road("C"), time, 20.0, seed)


def indices_of(response, names=SCORED):
    dt = response.time[1] - response.time[0]
    return signal_indices({n: response[n] for n in names}, dt,
                          {n: response.derivative(n) for n in names if response.derivative(n) is not None})


def largest_relative_difference(a, b):
    return max(abs(a[s][k] / b[s][k] - 1) for s in a for k in a[s])


def test_passive_stationary_rms_equals_the_frequency_domain_calculation():
    # Linear passive quarter car on ISO 8608 class C at 20 m/s: the stationary mean square
    # of an output is the integral of |H(j 2 pi f)|^2 G(f) over the road's band (Newland,
    # Random Vibrations, Eq. 7.13). The simulated mean square of one finite run scatters
    # around it (about 1 / sqrt(bandwidth x duration)); over 8 seeds the mean must lie
    # within 3 standard errors, and that error itself must be small (a few percent).
    vehicle = load_vehicle(QUARTER)
    loop = ClosedLoop(vehicle, sample_time=1e-3)
    road = ISO8608Road("C")
    plant = vehicle.plant()
    frequency = np.linspace(0.2, 200.0, 40000)  # the band 0.01..10 cycles/m at 20 m/s
    response = plant(2j * np.pi * frequency)
    g = road.temporal_psd(frequency, 20.0)
    road_column = plant.input_labels.index("road")
    velocity_column = plant.input_labels.index("road_velocity")
    time = loop.time_grid(40.0)
    runs = [loop.simulate(time, road_inputs(loop, time, seed)) for seed in range(8)]
    for name in ("body_acceleration", "suspension_deflection", "tyre_deflection"):
        row = plant.output_labels.index(name)
        h = response[row, road_column] + 2j * np.pi * frequency * response[row, velocity_column]
        expected = np.trapezoid(np.abs(h) ** 2 * g, frequency)
        found = np.array([np.mean(run[name][5000:] ** 2) for run in runs])  # after 5 s of transient
        standard_error = found.std(ddof=1) / np.sqrt(len(found))
        assert standard_error < 0.05 * expected, name
        assert abs(found.mean() - expected) < 3 * standard_error, name


@pytest.fixture(scope="module")
def skyhook_loops():
    vehicle = load_vehicle(QUARTER)
    damper = load_damper(SHEN)
    loops = {substeps: ClosedLoop(vehicle, dampers={"wheel": damper}, controller=SkyhookOnOff(),
                                  sample_time=1e-3, substeps=substeps)
             for substeps in (None,)}
    loops["default"] = loops.pop(None)
    return vehicle, damper, loops


def test_rk4_closed_loop_matches_a_tight_solve_ivp_within_half_a_percent(skyhook_loops):
    vehicle, damper, loops = skyhook_loops
    loop = loops["default"]
    time = loop.time_grid(2.0)
    inputs = road_inputs(loop, time)
    fast = indices_of(loop.simulate(time, inputs))
    reference = indices_of(loop.simulate_reference(time, inputs, method="LSODA", rtol=1e-9, atol=1e-12))
    assert largest_relative_difference(fast, reference) < 0.005


def test_halving_the_substep_changes_the_indices_by_less_than_a_tenth_of_a_percent(skyhook_loops):
    vehicle, damper, loops = skyhook_loops
    loop = loops["default"]
    finer = ClosedLoop(vehicle, dampers={"wheel": damper}, controller=SkyhookOnOff(),
                       sample_time=1e-3, substeps=2 * loop.substeps)
    time = loop.time_grid(10.0)
    inputs = road_inputs(loop, time)
    difference = largest_relative_difference(indices_of(loop.simulate(time, inputs)),
                                             indices_of(finer.simulate(time, inputs)))
    assert difference < 0.001


def test_commands_stay_in_range_and_follow_the_on_off_law(skyhook_loops):
    vehicle, damper, loops = skyhook_loops
    loop = loops["default"]
    time = loop.time_grid(2.0)
    response = loop.simulate(time, road_inputs(loop, time))
    command = response["command"]
    low, high = damper.command_range
    assert set(np.unique(command)) <= {low, high}
    # velocities do not depend on the command, so the law reads exactly what is recorded
    sky = response["body_velocity"] * response["suspension_velocity"] > 0
    assert np.array_equal(command == high, sky)


def test_ideal_skyhook_force_is_exactly_c_times_body_velocity():
    vehicle = load_vehicle(QUARTER)
    loop = ClosedLoop(vehicle, actuators=("wheel",), controller=Skyhook(c_sky=2500.0), force_map="active")
    time = loop.time_grid(1.0)
    response = loop.simulate(time, road_inputs(loop, time))
    assert np.allclose(response["damper_force"], 2500.0 * response["body_velocity"], rtol=1e-12, atol=0)
    assert np.abs(response["damper_force"]).max() > 10.0


def test_perturbed_parameters_reuse_the_built_loop():
    from dataclasses import replace

    from mrcontrol.vehicles import Vehicle

    vehicle = load_vehicle(QUARTER)
    heavier = Vehicle(replace(vehicle.parameters, body=replace(vehicle.parameters.body, mass=320.0)))
    loop = ClosedLoop(vehicle)
    time = loop.time_grid(2.0)
    inputs = road_inputs(loop, time)
    direct = ClosedLoop(heavier).simulate(time, inputs)
    reused = loop.simulate(time, inputs, parameters=loop.parameters(heavier))
    assert np.allclose(direct["body_acceleration"], reused["body_acceleration"], rtol=1e-12, atol=1e-12)
    assert not np.allclose(direct["body_acceleration"], loop.simulate(time, inputs)["body_acceleration"])


def test_a_diverging_run_is_a_clear_error_not_a_nan_table():
    from mrcontrol.errors import UserError

    vehicle = load_vehicle(QUARTER)
    loop = ClosedLoop(vehicle, dampers={"wheel": load_damper(SHEN)}, controller=SkyhookOnOff(), substeps=1)
    time = loop.time_grid(1.0)
    # one 1 ms RK4 step against the Bouc-Wen rate of ~1e4 1/s is unstable (rate * h ~ 10 > 2.78)
    with pytest.raises(UserError, match="diverged at t = .* s"):
        loop.simulate(time, {"road": 0.05 * np.sin(2 * np.pi * 3 * time)})


# -- sub-steps that follow what the run reaches (issue 11) --------------------------------------------
FAST_BUMP = ROOT / "tests/data/fast_bump_design.toml"


def test_the_fast_bump_runs_at_the_default_sub_step_as_with_16():
    """Issue 11's case: an unscaled Lai & Liao damper over a 50 mm, 1 m haversine bump at 45 km/h,
    5 kHz. The default sub-step (for 1 m/s) diverged; now the run is run again with the sub-step
    for what it reached, and every index is within 0.5 % of 16 sub-steps (measured: 1e-6)."""
    from dataclasses import replace

    study = load_study(FAST_BUMP)
    scenario = study.scenarios["bump"]
    sixteen = replace(study, designs={k: replace(d, substeps=16) for k, d in study.designs.items()})
    for design in ("mr_high", "skyhook"):
        found, reference = study.run(scenario, design), sixteen.run(scenario, design)
        assert largest_relative_difference(indices_of(found, study.signals),
                                           indices_of(reference, study.signals)) < 0.005
    # the skyhook's first run diverged: it was run again with twice the sub-steps, and said so
    assert found.substeps > study.closed_loop("skyhook").substeps and "diverged" in found.notes[0]
    warnings = study.evaluate().scenarios[0].warnings
    assert any(w.startswith("design 'skyhook', scenario 'bump': ") for w in warnings)


def test_a_divergence_at_a_set_sub_step_names_design_and_scenario():
    from dataclasses import replace
    from mrcontrol.errors import UserError

    study = load_study(FAST_BUMP)
    pinned = replace(study, designs={k: replace(d, substeps=1) for k, d in study.designs.items()})
    with pytest.raises(UserError, match=r"fast_bump_design.toml: design 'skyhook', scenario 'bump': "
                                        r"the simulation diverged at t = 0\.\d+ s"):
        pinned.run(pinned.scenarios["bump"], "skyhook")


def test_seed_001_without_its_substeps_key_gives_the_same_indices():
    """designs/stutz2011.toml's MR designs have their reference run on RK4 at 10 sub-steps (reference_substeps;
    they run on the exponential integrator); on RK4 without the key the sub-step follows the run and the indices
    agree within 0.5 % (issue 11), here over 0.6 s of each road."""
    from dataclasses import replace

    on_rk4 = {f"designs.{design}.{key}": value for design in ("MR-LQG", "MR-VSC")
              for key, value in (("integrator", "rk4"), ("substeps", 10))}
    study = load_study(ROOT / "designs/stutz2011.toml", overrides=on_rk4).with_overrides(duration=0.6)
    free = replace(study, designs={k: replace(d, substeps=None) for k, d in study.designs.items()})
    for name in ("paved_rigid", "bump_rigid"):
        scenario = study.scenarios[name]
        for design in ("MR-LQG", "MR-VSC"):
            assert study.designs[design].substeps == 10
            found, pinned = free.run(scenario, design), study.run(scenario, design)
            assert largest_relative_difference(indices_of(found, study.signals),
                                               indices_of(pinned, study.signals)) < 0.005


def test_a_start_from_zero_leaves_the_preload_unbalanced():
    """start = "zero": at rest where the springs alone carry the weight; the Shen damper's
    accumulator force k1 (0 - x0) then extends the suspension to k1 x0 / (k_s + k1) (static
    balance of the suspension spring and the damper's k1 term); from the equilibrium nothing moves."""
    from dataclasses import replace
    from mrcontrol.roads import Bump

    study = load_study(ROOT / "designs/benchmark_quarter_skyhook.toml").with_overrides(duration=6.0)
    quiet = replace(study.scenarios["iso_c_20"], road=Bump(height=1e-9, width=1.0, start=100.0))
    damper = load_damper(SHEN)
    ks = load_vehicle(QUARTER).parameters.corners[0].suspension_stiffness
    from_zero = study.run(replace(quiet, start="zero"), "skyhook")
    assert from_zero["suspension_deflection"][-1] == pytest.approx(damper.k1 * damper.x0 / (ks + damper.k1), rel=0.01)
    assert from_zero["damper_force"][0] == pytest.approx(damper.static_force(), rel=1e-9)  # the whole force
    at_rest = study.run(quiet, "skyhook")
    assert np.abs(at_rest["suspension_deflection"]).max() < 1e-9


def test_a_passive_design_records_its_damper_force():
    # a corner's own passive damper gives damper_force = c (v_s - v_u) (tension), so that a study
    # can score damper_force on the passive baseline too (issue 13)
    study = load_study(ROOT / "designs/benchmark_quarter_skyhook.toml").with_overrides(duration=0.5)
    response = study.run(study.scenarios["iso_c_20"], "passive")
    c = load_vehicle(QUARTER).parameters.corners[0].suspension_damping
    np.testing.assert_allclose(response["damper_force"], c * response["suspension_velocity"], rtol=1e-12, atol=1e-12)
    mr = study.run(study.scenarios["iso_c_20"], "skyhook")
    assert np.all(mr["passive_force"] == 0.0)          # replaced by the MR damper
    assert np.abs(mr["damper_force"]).max() > 100.0


@pytest.mark.parametrize("duration, message", [
    (float("inf"), r"duration must be a positive number of seconds, got inf"),
    (1e-9, r"duration 1e-09 s is shorter than one sample \(0.001 s\)"),
    (1e9, r"duration 1e\+09 s at 1000 Hz would hold about .* GB of signals, more than the budget of .* GB"),
])
def test_durations_are_checked_before_anything_is_allocated(duration, message):
    # issue 16: an infinite, tiny or huge duration is one clear error naming design and scenario
    from mrcontrol.errors import UserError

    study = load_study(ROOT / "designs/benchmark_quarter_skyhook.toml").with_overrides(duration=duration)
    with pytest.raises(UserError, match=r"design 'skyhook', scenario 'iso_c_20': " + message):
        study.run(study.scenarios["iso_c_20"], "skyhook")


def test_the_memory_budget_can_be_set(monkeypatch):
    from mrcontrol import closedloop
    from mrcontrol.errors import UserError

    loop = ClosedLoop(load_vehicle(QUARTER))
    monkeypatch.setenv(closedloop.MEMORY_ENV, "1e5")
    assert closedloop.memory_budget() == 1e5
    with pytest.raises(UserError, match=r"more than the budget of 0.0001 GB \(\$MRCONTROL_MEMORY_BUDGET"):
        loop.time_grid(10.0)
    monkeypatch.setenv(closedloop.MEMORY_ENV, "lots")
    with pytest.raises(UserError, match="expected a positive number of bytes, got 'lots'"):
        closedloop.memory_budget()


def test_a_damper_jacobian_that_overflows_asks_for_more_substeps_not_a_traceback():
    """Found by the benchmark's full suite: a run about to diverge recorded finite samples where the damper's state
    Jacobian had already overflowed; the eigenvalues of an infinite matrix raised numpy's LinAlgError. Such a
    sample counts as infinitely fast: the stretch is run again with SUBSTEP_GROWTH times the sub-steps."""
    from types import SimpleNamespace

    import casadi as ca

    from mrcontrol.closedloop.substeps import SUBSTEP_GROWTH, UNSTABLE_SAMPLES, needed_substeps, rates_along

    arguments = ca.SX.sym("a", 4)   # the damper's one state, stroke, velocity, command
    jacobian = ca.Function("jacobian", [arguments], [-ca.exp(arguments[0])])   # d(state rate)/d(state)
    names = ["wheel_damper_state", "stroke", "velocity", "wheel_command", "wheel_damper_rate_bound"]
    loop = SimpleNamespace(rate_checks=[("wheel", jacobian, None, [0, 1, 2, 3])], signal_names=names,
                           vehicle=SimpleNamespace(signal=lambda site, name: f"{site}_{name}"), sample_time=1e-3)
    samples = 3 * UNSTABLE_SAMPLES
    state = np.full(samples, 2.0)
    state[UNSTABLE_SAMPLES:] = 800.0            # exp(800) overflows: the Jacobian is -inf there
    recorded = np.vstack([state, np.zeros((3, samples)), np.full(samples, 1e9)])
    rates = rates_along(loop, recorded)
    assert rates[0] == pytest.approx(np.exp(2.0), rel=1e-12)     # |eigenvalue| of the 1x1 Jacobian -e^2
    assert np.isinf(rates[UNSTABLE_SAMPLES:]).all()
    needed, diverged, why = needed_substeps(loop, recorded, 2)
    assert (needed, diverged) == (SUBSTEP_GROWTH * 2, False) and "stability limit" in why
