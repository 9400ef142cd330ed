"""Seed 003: the discrete PID, its closed loops on the four Darus cars, and the 1-DOF skyhook."""

from __future__ import annotations

import json
import math
from pathlib import Path

import control
import numpy as np
import pytest

from mrcontrol.cli import main
from mrcontrol.closedloop import ClosedLoop
from mrcontrol.controllers import PID, REGISTRY, Skyhook
from mrcontrol.controllers.base import BuildContext
from mrcontrol.study import load_study
from mrcontrol.errors import UserError
from mrcontrol.params import Section
from mrcontrol.vehicles import Vehicle, load_vehicle, read_parameters

ROOT = Path(__file__).resolve().parents[1]
DESIGN = ROOT / "designs/darus2009.toml"
MODELS = {name: ROOT / f"models/darus2009_{name}.toml" for name in ("quarter", "half_pitch", "half_roll", "full")}
BUMP = {"kind": "bump", "preset": "seed_001", "start": 0.2}  # 0.1 m, 0.5 m half-sine (seed 001 Eq. 57)


def design_pid(name: str) -> PID:
    return load_study(DESIGN).designs[name].controller


def law_of(controller, vehicle, force_map="active", sample_time=1e-3):
    loop = ClosedLoop(vehicle, actuators=vehicle.corner_names, controller=controller, force_map=force_map,
                      sample_time=sample_time)
    return loop


# -- the law ---------------------------------------------------------------------------------
def test_law_is_its_transfer_function():
    # the built CasADi law, fed an error sequence, gives the output of C(z) (python-control)
    vehicle = load_vehicle(MODELS["quarter"])
    pid = PID(kp=20000.0, ki=8000.0, kd=1500.0)
    loop = law_of(pid, vehicle)
    law = loop.law
    y = np.random.default_rng(3).standard_normal(300) * 0.01   # body displacement; e = -y
    state, u = law.initial_state, []
    for k, value in enumerate(y):
        state, command = law.function(state, [value], k * law.sample_time)
        u.append(float(command))
    transfer = pid.transfer_function(20000.0, 8000.0, 1500.0, law.sample_time)
    expected = control.forced_response(transfer, U=-y).outputs
    np.testing.assert_allclose(u, expected, rtol=1e-9, atol=1e-9 * np.abs(expected).max())


def test_back_calculation_holds_the_integral_at_its_analytic_limit():
    # constant error e and a saturated actuator |u| <= F: the integral settles where
    # Ki e + (F - (Kp e + I)) / T_t = 0, i.e. I* = F + (Ki T_t - Kp) e (Astrom & Hagglund 2006, Sec. 3.5)
    vehicle = load_vehicle(MODELS["quarter"])
    kp, ki, limit, tracking = 1000.0, 5000.0, 50.0, 0.05
    pid = PID(kp=kp, ki=ki, kd=0.0, force_limit=limit, tracking_time=tracking)
    law = law_of(pid, vehicle).law
    error = 0.2                           # y = -0.2 m
    state = law.initial_state
    for k in range(5000):
        state, command = law.function(state, [-error], k * law.sample_time)
    assert float(command) == pytest.approx(limit)
    assert float(state[0]) == pytest.approx(limit + (ki * tracking - kp) * error, rel=1e-6)
    # without anti-windup the integral would have grown to T Ki e k = 5000 N s... by now
    assert float(state[0]) < 0.01 * ki * error * 5.0


def test_relative_gains_scale_with_each_corner_stiffness():
    pid = PID(kp=0.5, ki=0.2, kd=0.1, relative=True)
    half, full = load_vehicle(MODELS["half_pitch"]), load_vehicle(MODELS["full"])
    context = BuildContext(None, {}, "active", 1e-3, (), vehicle=half, design_vehicle=half)
    # k_s per corner of Ikenaga et al. (2000): front 19 960 N/m, twice that on a half car's axle; rear 17 500 N/m
    assert pid.gains(context, "front") == pytest.approx((0.5 * 39920.0, 0.2 * 39920.0, 0.1 * 39920.0))
    context = BuildContext(None, {}, "active", 1e-3, (), vehicle=full, design_vehicle=full)
    assert pid.gains(context, "rear_left") == pytest.approx((0.5 * 17500.0, 0.2 * 17500.0, 0.1 * 17500.0))


def test_bad_parameters_are_user_errors():
    assert REGISTRY["pid"] is PID
    with pytest.raises(UserError, match="error"):
        PID(kp=1.0, error="wheel_displacement")
    with pytest.raises(UserError, match="kd"):
        PID(kp=1.0, kd=-1.0)
    with pytest.raises(UserError, match="force_limit"):
        PID(kp=1.0, force_limit=0.0)


# -- closed loops ----------------------------------------------------------------------------
@pytest.mark.parametrize("model", list(MODELS))
def test_active_closed_loop_poles_inside_the_unit_circle(model):
    # the design's gains on the linear plant (ZOH at the sample time) with the discrete law:
    # y = P u, u = C(z) (0 - y) per corner
    pid = design_pid("pid_active")
    vehicle = load_vehicle(MODELS[model])
    loop = law_of(pid, vehicle)
    context = BuildContext(None, {}, "active", loop.sample_time, (), vehicle=vehicle, design_vehicle=vehicle)
    corners = vehicle.corner_names
    plant = loop.plant[[vehicle.signal(c, "body_displacement") for c in corners],
                       [vehicle.signal(c, "suspension_force") for c in corners]]
    discrete = control.c2d(control.ss(plant), loop.sample_time, method="zoh")
    controller = control.append(*[control.ss(pid.transfer_function(*pid.gains(context, c), loop.sample_time))
                                  for c in corners])
    closed = control.feedback(discrete, controller)
    radii = np.sort(np.abs(closed.poles()))[::-1]
    if model == "full":
        # four integrators on four body-corner displacements of a rigid body, whose warp
        # combination z_fl - z_fr - z_rl + z_rr is identically zero: the integrators' warp
        # combination has no input and stays where it starts (z = 1, marginal; docs/darus2009.md)
        assert radii[0] == pytest.approx(1.0, abs=1e-9)
        warp = np.array([1.0, -1.0, -1.0, 1.0])   # front_left, front_right, rear_left, rear_right
        np.testing.assert_allclose(warp @ plant.C, 0.0, atol=1e-12)
        radii = radii[1:]
    assert radii[0] < 1.0
    # and the passive car is what it should be: its own poles map inside too (sanity)
    assert np.abs(np.exp(np.linalg.eigvals(plant.A) * loop.sample_time)).max() < 1.0


@pytest.mark.parametrize("model", list(MODELS))
@pytest.mark.parametrize("design", ["pid_active", "pid_mr"])
def test_closed_loop_over_a_bump_is_bounded_and_settles(model, design):
    study = load_study(DESIGN, {f"scenarios.{model}.road": BUMP, f"scenarios.{model}.duration": 4.0})
    response = study.run(study.scenarios[model], design)
    body = response["body_displacement"]
    assert np.all(np.isfinite(body))
    peak = np.abs(body).max()
    assert 0.001 < peak < 0.1          # the bump (0.1 m high) moves the body, which stays below it
    assert np.abs(body[response.time > 3.0]).max() < 0.05 * peak


def test_full_car_with_equal_sides_is_the_half_car():
    # same bump under both sides (wheels sharing x see the same road), rear delayed by the wheelbase;
    # relative gains give each half-car axle the gains of its two full-car corners together
    overrides = {}
    for scenario in ("half_pitch", "full"):
        overrides[f"scenarios.{scenario}.road"] = BUMP
        overrides[f"scenarios.{scenario}.duration"] = 2.0
    study = load_study(DESIGN, overrides)
    half = study.run(study.scenarios["half_pitch"], "pid_active")
    full = study.run(study.scenarios["full"], "pid_active")
    for signal in ("body_acceleration", "pitch", "body_displacement"):
        scale = np.abs(half[signal]).max()
        assert scale > 0
        np.testing.assert_allclose(full[signal], half[signal], rtol=0, atol=1e-9 * scale)
    np.testing.assert_allclose(full["roll"], 0.0, atol=1e-12)
    # and each full-car front corner gives half of the half car's front force
    np.testing.assert_allclose(full["front_left_command"] + full["front_right_command"], half["front_command"],
                               rtol=0, atol=1e-9 * np.abs(half["front_command"]).max())


# -- skyhook transmissibility (Karnopp 1974; seed 003 Sec. 2.6) -------------------------------
def one_dof_vehicle(mass, stiffness) -> Vehicle:
    """A quarter car made one-DOF: a tiny wheel on a very stiff (and damped) tyre follows the road."""
    data = {"body": {"mass": mass},
            "corners": {"wheel": {"wheel_mass": 0.01, "suspension_stiffness": stiffness, "suspension_damping": 0.0,
                                  "tyre_stiffness": 3.0e7, "tyre_damping": 1.0e3}}}
    return Vehicle(read_parameters(Section(data, "test.toml")))


@pytest.mark.parametrize("ratio", [0.5, 1.0, math.sqrt(2.0), 2.0, 3.0])
def test_ideal_skyhook_transmissibility(ratio):
    mass, stiffness, zeta = 300.0, 30000.0, 0.3
    c_sky = 2 * zeta * math.sqrt(stiffness * mass)
    omega = ratio * math.sqrt(stiffness / mass)
    loop = ClosedLoop(one_dof_vehicle(mass, stiffness), actuators=("wheel",), controller=Skyhook(c_sky=c_sky),
                      force_map="active", sample_time=2e-4)
    periods = 2 * math.pi / omega
    # transient decays as exp(-zeta omega_n t): 8 s is 24 time constants; fit the last 4 periods
    duration = 8.0 + 4 * periods
    time = loop.time_grid(duration)
    amplitude = 0.01
    response = loop.simulate(time, {"road": amplitude * np.sin(omega * time),
                                    "road_velocity": amplitude * omega * np.cos(omega * time)})
    t = response.time
    window = t >= t[-1] - 4 * periods
    basis = np.column_stack([np.sin(omega * t[window]), np.cos(omega * t[window])])
    coefficients, *_ = np.linalg.lstsq(basis, response["body_displacement"][window], rcond=None)
    measured = np.hypot(*coefficients) / amplitude
    expected = abs(1.0 / (1 - ratio ** 2 + 2j * zeta * ratio))
    # the sampled skyhook force lags by half a sample (0.1 ms): a phase of at most omega T / 2 = 1.5e-3 rad
    assert measured == pytest.approx(expected, rel=2e-3)


# -- the design file -------------------------------------------------------------------------
def test_design_file_runs(capsys):
    status = main(["simulate", str(DESIGN), "--duration", "1", "--json"])
    captured = capsys.readouterr()
    assert status == 0, captured.err
    data = json.loads(captured.out)
    assert [s["name"] for s in data["scenarios"]] == ["quarter", "half_pitch", "half_roll", "full"]
    for scenario in data["scenarios"]:
        designs = {d["name"]: d for d in scenario["designs"]}
        assert set(designs) == {"passive", "pid_active", "pid_mr", "bound_mr"}
        for design in designs.values():
            assert np.isfinite(design["indices"]["body_acceleration"]["rms"])
        # the ideal MR dampers' clairvoyant bound on each car (issue 24): pid_mr gets its share, below 1
        assert 0.0 < designs["pid_mr"]["achieved_fraction"] < 1.0
