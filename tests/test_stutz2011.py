"""Seed 001 (Stutz & Rochinha 2011): reference model, model-following VSC, LQG, clipped law, design file.

Reference values come from independent computations named beside each check: scipy's
Riccati solver, the algebraic gain identity ``K = R^-1 (B'P + N')``, python-control's
``forced_response`` of the continuous reference model, and the sliding-mode dynamics of
Eq. (32) with ``S1 = S2 = I`` (``e_pos' = -e_pos`` on the surface).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import control
import numpy as np
import pytest
import scipy.integrate
import scipy.linalg

from mrcontrol.closedloop import ClosedLoop
from mrcontrol.controllers import LQG, ModelFollowingVSC, ReferenceLQR
from mrcontrol.controllers.lqg import design_kalman, design_lqg
from mrcontrol.controllers.lqr import design_reference_model
from mrcontrol.controllers.nominal import nominal_model
from mrcontrol.controllers.vsc import design_vsc
from mrcontrol.dampers import load_damper
from mrcontrol.study import load_study
from mrcontrol.errors import UserError
from mrcontrol.roads import PAVED
from mrcontrol.vehicles import load_vehicle

ROOT = Path(__file__).resolve().parents[1]
DESIGN = ROOT / "designs" / "stutz2011.toml"
# the weights of designs/stutz2011.toml (r4 and p3 recovered in docs/stutz2011.md)
R = (1.0, 2.0, 2.35e4, 1e-6)
P = (1.0, 2.0, 2e3, 2.5e4, 1e-6)


@pytest.fixture(scope="module")
def rigid():
    return load_vehicle(ROOT / "models" / "stutz2011_rigid.toml")


@pytest.fixture(scope="module")
def nominal(rigid):
    """The nominal model of the MR and active designs: passive dampers removed."""
    return nominal_model(rigid, removed_dampers=("front", "rear"))


def _riccati_gain(a, b, cost):
    """The LQR gain from scipy's Riccati solver and K = R^-1 (B'P + N')."""
    q, r, n = cost
    p = scipy.linalg.solve_continuous_are(a, b, q, r, s=n)
    return np.linalg.solve(r, b.T @ p + n.T), p


@pytest.mark.parametrize("cost", ["vehicle", "body"])
def test_reference_gain_matches_an_independent_riccati_solution(nominal, cost):
    reference = design_reference_model(nominal, *R, cost=cost)
    states = nominal.body + nominal.wheels if cost == "vehicle" else nominal.body
    a = nominal.block(states, states)
    b = nominal.input_block(states, nominal.forces)
    gain, riccati = _riccati_gain(a, b, reference.cost)
    columns = len(states)
    np.testing.assert_allclose(reference.gain[:, :columns], gain, rtol=1e-8, atol=1e-8 * abs(gain).max())
    np.testing.assert_allclose(reference.riccati, riccati, rtol=1e-8, atol=1e-10 * abs(riccati).max())
    # the cross term is not zero: the accelerations depend on the control force
    assert abs(reference.cost[2]).max() > 0


def test_lqg_gain_matches_an_independent_riccati_solution(nominal):
    design = design_lqg(nominal, PAVED, 20.0, P)
    n_u = len(design.forces)
    gain, _ = _riccati_gain(design.augmented.A, design.augmented.B[:, :n_u], design.cost)
    np.testing.assert_allclose(design.gain, gain, rtol=1e-8, atol=1e-8 * abs(gain).max())


def test_closed_loops_are_stable(rigid, nominal):
    reference = design_reference_model(nominal, *R)
    assert (reference.closed_loop().poles().real < 0).all()
    # the whole nominal vehicle under the reference model's law
    states = nominal.body + nominal.wheels
    a = nominal.block(states, states) - nominal.input_block(states, nominal.forces) @ reference.gain
    assert (np.linalg.eigvals(a).real < 0).all()
    lqg = design_lqg(nominal, PAVED, 20.0, P)
    poles = lqg.closed_loop().poles()
    assert (poles.real < 0).all()
    # the road filter's pole -a v stays (uncontrollable, stable)
    assert np.isclose(poles.real, -0.45 * 20.0).any()


def test_kalman_filter_error_dynamics_are_stable(nominal):
    design = design_lqg(nominal, PAVED, 20.0, P)
    controller = LQG(*P, estimator="kalman")
    names, noise = controller.measurements(nominal)
    kalman = design_kalman(design, 5e-4, names, noise)
    error = (np.eye(len(design.states)) - kalman.gain @ kalman.C) @ kalman.Ad
    assert np.abs(np.linalg.eigvals(error)).max() < 1.0


def test_sliding_mode_is_invariant_to_a_matched_disturbance(nominal):
    """On s = e_pos + e_vel = 0 the error obeys e_pos' = -e_pos whatever disturbance enters through B_p."""
    design = design_vsc(nominal, nominal, R)
    a, b = design.reference.A, design.plant_input
    known = np.zeros(4)
    start = np.array([0.05, 0.02, -0.05, -0.02])          # on the surface: s = 0

    def disturbance(t):                                      # a force through B_p, within rho
        return np.linalg.solve(design.surface @ b, [1.0 * np.sin(3 * t), 0.8 * np.cos(2 * t)])

    def simulate(part, disturbed):
        def rates(t, e):
            u = np.asarray(design.force(e, known, part)).ravel()
            return a @ e + b @ (u + (disturbance(t) if disturbed else 0.0))
        return scipy.integrate.solve_ivp(rates, (0.0, 3.0), start, t_eval=np.linspace(0, 3, 31),
                                         method="LSODA", rtol=1e-8, atol=1e-10)

    clean, disturbed = simulate("full", False), simulate("full", True)
    analytic = start[:2, None] * np.exp(-clean.t)             # Eq. (32) with S1 = S2 = I
    np.testing.assert_allclose(clean.y[:2], analytic, atol=1e-6)
    assert abs(disturbed.y[:2] - analytic).max() < 2e-3      # the boundary layer delta = 1e-3
    # without the nonlinear part the same disturbance moves the error far more
    linear = simulate("linear", True)
    assert abs(linear.y[:2] - analytic).max() > 10 * abs(disturbed.y[:2] - analytic).max()


def test_sampled_reference_model_follows_its_continuous_prediction(rigid):
    """The VSC law's reference state against control.forced_response under the same wheel motions."""
    controller = ModelFollowingVSC(*R)
    law = ClosedLoop(rigid, actuators=("front", "rear"), controller=controller, force_map="active",
                     sample_time=5e-4).law
    time = np.arange(0.0, 2.0, 5e-4)
    motions = {"front_wheel": (0.01, 1.5, 0.0), "rear_wheel": (0.008, 1.2, 0.5)}
    wheels = {}
    for wheel, (amplitude, frequency, phase) in motions.items():
        angle = 2 * np.pi * frequency * time + phase
        wheels[f"{wheel}_displacement"] = amplitude * np.sin(angle)
        wheels[f"{wheel}_velocity"] = amplitude * 2 * np.pi * frequency * np.cos(angle)
    state = np.asarray(law.initial_state, float)
    recorded = []
    for k, t in enumerate(time):
        measured = np.array([wheels[name][k] if name in wheels else 0.0 for name in law.measurements])
        recorded.append(state)
        state, _ = law.function(state, measured, t)
        state = np.asarray(state).ravel()
    recorded = np.array(recorded).T
    reference = law.design.reference.closed_loop()
    inputs = np.array([wheels[name] for name in reference.input_labels])
    expected = control.forced_response(reference, time, inputs).states
    assert abs(expected).max() > 1e-3
    assert abs(recorded - expected).max() / abs(expected).max() < 0.01


@pytest.mark.parametrize("controller", [ModelFollowingVSC(*R), LQG(*P, sensors="centre")])
def test_clipped_law_asks_for_zero_or_two_volts_with_the_paper_sign(rigid, controller):
    damper = load_damper(ROOT / "models" / "dampers" / "lai_liao2002.toml")
    loop = ClosedLoop(rigid, dampers={"front": damper, "rear": damper}, controller=controller,
                      force_map="clipped", sample_time=5e-4)
    law = loop.law
    rng = np.random.default_rng(1)
    scale = np.array([2000.0 if "force" in name else 0.5 for name in law.measurements])
    measured = rng.standard_normal((len(law.measurements), 400)) * scale[:, None]
    states = rng.standard_normal((len(law.initial_state), 400)) * 0.05
    _, commands = law.function.map(400)(states, measured, 0.0)
    commands = np.asarray(commands)
    assert set(np.unique(commands)) <= {0.0, 2.0}
    assert (commands == 2.0).any() and (commands == 0.0).any()
    # Eq. (38) with u the force on the body: V = Vmax when (u - u_MR) u_MR > 0, u_MR the
    # damper's force on the body (-tension) -- the same as (F_d - F) F > 0 in tension
    if isinstance(controller, LQG):
        gain = law.design.design.gain
        index = [law.measurements.index(name) for name in law.design.design.states]
        body_force = -gain @ measured[index]
        for i, corner in enumerate(("front", "rear")):
            on_body = -measured[law.measurements.index(f"{corner}_damper_force")]
            expected = np.where((body_force[i] - on_body) * on_body > 0, 2.0, 0.0)
            np.testing.assert_array_equal(commands[i], expected)


def test_reference_lqr_drives_the_vehicle_with_the_reference_gain(rigid, nominal):
    """The law is -G x with x read at the CG; read above the axles it is the same on a rigid body."""
    centre = ClosedLoop(rigid, actuators=("front", "rear"), controller=ReferenceLQR(*R, sensors="centre"),
                        force_map="active", sample_time=5e-4)
    law = centre.law
    # the actuators keep the passive dampers here: the nominal model keeps them too
    reference = design_reference_model(nominal_model(rigid), *R)
    state = np.linspace(-0.1, 0.1, len(reference.body + reference.wheels))
    measured = np.array([state[(reference.body + reference.wheels).index(name)] for name in law.measurements])
    _, command = law.function(law.initial_state, measured, 0.0)
    expected = -reference.gain @ state
    np.testing.assert_allclose(np.asarray(command).ravel(), expected, rtol=1e-12)
    corners = ClosedLoop(rigid, actuators=("front", "rear"), controller=ReferenceLQR(*R), force_map="active",
                         sample_time=5e-4)
    outputs = list(corners.plant.output_labels)
    x = np.linalg.lstsq(corners.plant.C[[outputs.index(n) for n in reference.body + reference.wheels]],
                        state, rcond=None)[0]                # a vehicle state with those body and wheel states
    signals = dict(zip(outputs, corners.plant.C @ x))
    measured = np.array([signals[name] for name in corners.law.measurements])
    _, command = corners.law.function(corners.law.initial_state, measured, 0.0)
    np.testing.assert_allclose(np.asarray(command).ravel(), expected, rtol=1e-9)


def test_bad_inputs_are_user_errors(rigid):
    flexible = load_vehicle(ROOT / "models" / "stutz2011_flexible.toml")
    with pytest.raises(UserError, match="rigid body"):
        nominal_model(flexible)
    with pytest.raises(UserError, match="r4"):
        design_reference_model(nominal_model(rigid), 1.0, 2.0, 2.35e4, 0.0)
    with pytest.raises(UserError, match="designs.VSC.part"):
        load_study(DESIGN, {"designs.VSC.part": "bogus"})
    with pytest.raises(UserError, match="designs.LQG.estimator"):
        load_study(DESIGN, {"designs.LQG.estimator": "magic"})


def test_design_file_runs_with_its_five_designs_and_the_bounds():
    result = subprocess.run([sys.executable, "-m", "mrcontrol", "simulate", str(DESIGN), "--scenario", "bump_rigid",
                             "--duration", "2", "--json"], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    scenario = json.loads(result.stdout)["scenarios"][0]
    assert scenario["name"] == "bump_rigid"
    names = [design["name"] for design in scenario["designs"]]
    # the bounds on the rigid scenarios: the MR dampers' and the ideal actuators'
    assert names == ["passive", "LQG", "VSC", "MR-LQG", "MR-VSC", "bound", "bound_active"]
    fractions = {design["name"]: design.get("achieved_fraction") for design in scenario["designs"]}
    bounds = {design["name"]: design.get("bound") for design in scenario["designs"]}
    assert fractions["passive"] == 0.0 and fractions["bound"] == 1.0 and fractions["bound_active"] == 1.0
    assert bounds == {"passive": "bound", "LQG": "bound_active", "VSC": "bound_active", "MR-LQG": "bound",
                      "MR-VSC": "bound", "bound": "bound", "bound_active": "bound_active"}
    assert all(fractions[name] < 1.0 for name in ("MR-LQG", "MR-VSC", "LQG", "VSC"))   # none beats its bound
    objectives = {design["name"]: design["objective"] for design in scenario["designs"]}
    assert objectives["bound_active"] < objectives["bound"]   # the ideal actuators can do what the dampers can
    for design in scenario["designs"]:
        for signal, ratios in design["relative"].items():
            assert all(np.isfinite(list(ratios.values()))), (design["name"], signal)
