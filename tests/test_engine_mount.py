"""Seed 000: the dynamic (and plain) sliding mode controller of the MR engine mount.

References: the surface derivative is checked against a finite difference of the same
surface and against the paper's own coefficient of the engine force, K13 = l3 C_p / (M m_e)
(Eqs. 2.4 and 2.7: the mount's damping passes the engine's acceleration, hence f_e / m_e, to
the body's jerk); the reaching time against the paper's bound t_s <= |s(0)| / epsilon
(Sec. 3.b); the high-frequency measures against the power of sines.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from mrcontrol.closedloop import ClosedLoop
from mrcontrol.controllers import REGISTRY, DynamicSlidingMode, SlidingMode
from mrcontrol.controllers.sliding_mode import (BODY_HEAVE, high_frequency_rms, high_frequency_share, hurwitz,
                                                surface_model)
from mrcontrol.study import load_study
from mrcontrol.errors import UserError
from mrcontrol.params import ParameterError
from mrcontrol.roads.forces import EngineUnbalance
from mrcontrol.vehicles import load_vehicle

ROOT = Path(__file__).resolve().parents[1]
DESIGN = ROOT / "designs/engine_mount.toml"
MODEL = ROOT / "models/engine_mount_halfcar.toml"
LAMBDA = 2 * np.pi * 1.1           # the design file's double pole (rad/s)
SURFACE = (LAMBDA ** 2, 2 * LAMBDA, 1.0)
SAMPLE_TIME = 2e-4                 # the design file's 5 kHz
LAYER_RATE = 2 * np.pi * 200.0     # eta / phi of the design file (rad/s)


@pytest.fixture(scope="module")
def vehicle():
    return load_vehicle(MODEL)


@pytest.fixture(scope="module")
def study():
    return load_study(DESIGN).with_overrides(duration=0.5)


@pytest.fixture(scope="module")
def runs(study):
    """0.5 s of the design file's runs used below, each simulated once."""
    cases = [("road_engine_100hz", "dsmc"), ("road_engine_100hz", "smc"), ("road_engine_25hz_noise", "dsmc"),
             ("road_engine_25hz_noise", "smc"), ("impulse_noise", "dsmc"), ("impulse_noise", "smc"),
             ("impulse", "dsmc")]
    cache = {}
    return {case: study.run(study.scenarios[case[0]], case[1], cache) for case in cases}


def test_registered():
    assert REGISTRY["dsmc"] is DynamicSlidingMode and REGISTRY["smc"] is SlidingMode


def test_hurwitz():
    assert hurwitz(SURFACE) and hurwitz((2.0, 1.0))
    assert not hurwitz((-1.0, 1.0, 1.0)) and not hurwitz((1.0, 0.0, 1.0)) and not hurwitz((1.0, 1.0, 0.0))


# -- the surface derivative from the CasADi model ------------------------------------------------
def test_surface_derivative_is_the_time_derivative_of_the_surface(vehicle):
    """a + b u_a' + K13 f_e equals d/dt of s = L (C x + D u) along x' = A x + B u (central difference)."""
    plant = vehicle.plant()
    inputs = list(plant.input_labels)
    actuator, engine = inputs.index("engine_mount_force"), inputs.index("engine_force")
    model = surface_model(plant, BODY_HEAVE, SURFACE, "engine_mount_force", dynamic=True, disturbance="engine_force")
    rows = [list(plant.output_labels).index(name) for name in BODY_HEAVE]
    weights = np.asarray(SURFACE)
    a_m, b_m, c_m, d_m = (np.asarray(m, float) for m in (plant.A, plant.B, plant.C, plant.D))

    def surface(x, u):
        return weights @ (c_m[rows] @ x + d_m[rows] @ u)

    rng = np.random.default_rng(3)
    for _ in range(5):
        x = rng.normal(size=plant.nstates) * 1e-3
        u = rng.normal(size=plant.ninputs) * 100.0
        u[[i for i, name in enumerate(inputs) if name.endswith("_road_velocity")]] = 0.0
        u_rate = np.zeros(plant.ninputs)
        u_rate[actuator] = rng.normal() * 1e4
        h = 1e-6
        x_rate = a_m @ x + b_m @ u
        numeric = (surface(x + h * x_rate, u + h * u_rate) - surface(x - h * x_rate, u - h * u_rate)) / (2 * h)
        known = u.copy()
        known[engine] = 0.0
        a, b = (float(v) for v in model.function(x, known))
        assert a + b * u_rate[actuator] + model.disturbance_gain * u[engine] == pytest.approx(numeric, rel=1e-6)


def test_engine_force_coefficient_is_the_papers_k13(vehicle):
    """K13 = l3 C_p / (M m_e): the only path of f_e into sdot (Eqs. 2.4, 2.7); 0 for the plain surface."""
    masses = vehicle.parameters.masses[0]
    dynamic = surface_model(vehicle.plant(), BODY_HEAVE, SURFACE, "engine_mount_force", True, "engine_force")
    expected = SURFACE[2] * masses.damping / (vehicle.parameters.body.mass * masses.mass)
    assert dynamic.disturbance_gain == pytest.approx(expected, rel=1e-9)
    plain = surface_model(vehicle.plant(), BODY_HEAVE[:2], (LAMBDA, 1.0), "engine_mount_force", False,
                          "engine_force")
    assert plain.disturbance_gain == 0.0


# -- reaching and the boundary layer ---------------------------------------------------------------
def _offset_run(vehicle, controller, duration=0.3):
    """An ideal mount actuator, the body released 1 mm above equilibrium, the 100 Hz unbalance."""
    loop = ClosedLoop(vehicle, actuators=("engine",), controller=controller, sample_time=SAMPLE_TIME,
                      force_map="active")
    start = loop.initial_state()
    start[list(loop.plant.state_labels).index("body_heave")] = 1e-3
    loop.initial_state = lambda: start
    time = loop.time_grid(duration)
    force = EngineUnbalance(mass=150.0, eccentricity=4.0e-5, angular_speed=2 * np.pi * 100.0).force(time)
    response = loop.simulate(time, {"engine_force": force})
    s = sum(weight * response[name] for weight, name in zip(SURFACE, BODY_HEAVE))
    return response, s


def _dsmc(bound, margin):
    eta = 0.017967 * bound + margin  # K13 = l3 C_p / (M m_e) of the model file (test_engine_force_coefficient...)
    return DynamicSlidingMode(SURFACE, boundary_layer=eta / LAYER_RATE, disturbance_bound=bound, margin=margin)


def test_surface_reached_in_finite_time_and_held_in_the_boundary_layer(vehicle):
    controller = _dsmc(2400.0, 10.0)  # the design file's f_dis and epsilon
    response, s = _offset_run(vehicle, controller)
    phi = controller.boundary_layer
    inside = np.abs(s) <= phi
    assert abs(s[0]) > 10 * phi
    reached = int(np.argmax(inside))
    assert inside[reached]
    assert response.time[reached] <= abs(s[0]) / controller.margin  # Sec. 3.b: t_s <= |S(0)| / epsilon
    assert np.all(inside[reached:])


def test_without_the_disturbance_bound_the_layer_is_not_held(vehicle):
    """eta below |K13| f_e (42.6 m/s^3 at 100 Hz): the unbalance pushes s out of the layer."""
    controller = _dsmc(0.0, 10.0)
    _, s = _offset_run(vehicle, controller)
    reached = int(np.argmax(np.abs(s) <= controller.boundary_layer))
    assert np.abs(s[reached:]).max() > 3 * controller.boundary_layer


# -- the MR element: current range, dissipation ----------------------------------------------------
def test_coil_current_never_outside_its_range(study):
    """The law's own output (before the loop's saturation) over arbitrary measurements."""
    rng = np.random.default_rng(7)
    for design in ("dsmc", "smc"):
        law = study.closed_loop(design).law
        for _ in range(300):
            measurements = rng.normal(size=len(law.measurements)) * 10.0 ** rng.uniform(-6, 4)
            state = rng.normal(size=len(law.initial_state)) * 3000.0
            _, command = law.function(state, measurements, 0.0)
            assert 0.0 <= float(command) <= 3.0


def test_recorded_current_within_range(runs):
    for response in runs.values():
        current = response["engine_command"]
        assert current.min() >= 0.0 and current.max() <= 3.0


def test_mr_force_never_injects_energy(runs):
    """Force (tension) times the mount's stroke velocity >= 0 at every sample (force ~ sign(v), smoothed)."""
    for response in runs.values():
        power = response["engine_damper_force"] * response["engine_mount_velocity"]
        assert power.min() >= -1e-9


# -- chattering ------------------------------------------------------------------------------------
def test_high_frequency_measures_of_sines():
    """Sines of amplitudes 1 and 0.2 at 10 and 300 Hz: share 0.04 / 1.04, rms 0.2 / sqrt(2) above 100 Hz."""
    time = np.arange(0.0, 2.0, 1e-4)
    signal = 3.0 + np.sin(2 * np.pi * 10 * time) + 0.2 * np.sin(2 * np.pi * 300 * time)
    assert high_frequency_share(signal, 1e-4, 100.0) == pytest.approx(0.04 / 1.04, rel=0.01)
    assert high_frequency_rms(signal, 1e-4, 100.0) == pytest.approx(0.2 / np.sqrt(2), rel=0.01)
    assert high_frequency_share(np.ones(100), 1e-4, 100.0) == 0.0
    with pytest.raises(UserError, match="cutoff"):
        high_frequency_share(signal, 1e-4, 6000.0)


@pytest.mark.parametrize("scenario", ["road_engine_25hz_noise", "impulse_noise", "road_engine_100hz"])
def test_dynamic_form_has_less_high_frequency_current_and_force(runs, scenario):
    """Above 500 Hz (2.5 x the top of the engine band) the integrator's current and force chatter less."""
    dynamic, plain = runs[(scenario, "dsmc")], runs[(scenario, "smc")]
    for name in ("engine_command", "engine_damper_force"):
        assert (high_frequency_rms(dynamic[name], SAMPLE_TIME, 500.0)
                < high_frequency_rms(plain[name], SAMPLE_TIME, 500.0))


# -- the design file -------------------------------------------------------------------------------
def test_design_file_runs():
    result = subprocess.run([sys.executable, "-m", "mrcontrol", "simulate", str(DESIGN), "--duration", "0.5",
                             "--scenario", "impulse", "--scenario", "road_engine_100hz_mass", "--json"],
                            capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert result.returncode == 0, result.stderr
    scenarios = json.loads(result.stdout)["scenarios"]
    assert [s["name"] for s in scenarios] == ["impulse", "road_engine_100hz_mass"]
    for scenario in scenarios:
        assert [d["name"] for d in scenario["designs"]] == ["passive_mount", "mr_3a", "dsmc", "smc", "bound_mr"]
        for design in scenario["designs"]:
            assert np.isfinite(design["indices"]["body_acceleration"]["rms"])
            assert design["bound"] == "bound_mr" and np.isfinite(design["achieved_fraction"])   # every MR design
        fractions = {d["name"]: d["achieved_fraction"] for d in scenario["designs"]}
        assert fractions["passive_mount"] == 0.0 and fractions["bound_mr"] == 1.0


# -- bad input ---------------------------------------------------------------------------------------
def test_surface_not_hurwitz_is_a_parameter_error():
    with pytest.raises(ParameterError, match="designs.dsmc.*Hurwitz"):
        load_study(DESIGN, {"designs.dsmc.surface": [1.0, -1.0, 1.0]})


def test_unknown_key_and_wrong_current_map_are_parameter_errors():
    with pytest.raises(ParameterError, match="designs.dsmc.gain"):
        load_study(DESIGN, {"designs.dsmc.gain": 1.0})
    with pytest.raises(ParameterError, match="current_map"):
        load_study(DESIGN, {"designs.dsmc.current_map": "linear"})


def test_boundary_layer_too_thin_for_the_sample_rate(vehicle):
    controller = DynamicSlidingMode(SURFACE, boundary_layer=1e-3, disturbance_bound=2400.0, margin=10.0)
    with pytest.raises(UserError, match="too thin"):
        ClosedLoop(vehicle, actuators=("engine",), controller=controller, sample_time=SAMPLE_TIME,
                   force_map="active")


def test_cli_bad_surface_exits_2(tmp_path):
    text = DESIGN.read_text().replace("surface = [47.77, 13.82, 1.0]", "surface = [47.77, 13.82]")
    bad = tmp_path / "engine_mount.toml"
    bad.write_text(text.replace('"../models/', f'"{ROOT}/models/'))
    result = subprocess.run([sys.executable, "-m", "mrcontrol", "simulate", str(bad), "--duration", "0.1"],
                            capture_output=True, text=True, cwd=ROOT, timeout=60)
    assert result.returncode == 2
    assert "Traceback" not in result.stderr and "surface" in result.stderr
