"""The clairvoyant optimal bound: its checks (collapsed range, exact LQ, warm starts, causal designs)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
import scipy.sparse
import scipy.sparse.linalg

from mrcontrol.closedloop import ClosedLoop
from mrcontrol.bound import objective_rows, objective_value, solve_bound
from mrcontrol.controllers import Passive
from mrcontrol.dampers import load_damper
from mrcontrol.designs import load_study, road_inputs
from mrcontrol.errors import UserError
from mrcontrol.roads import ISO8608Road
from mrcontrol.vehicles import load_vehicle

ROOT = Path(__file__).resolve().parents[1]
SOSTHENE = load_vehicle(ROOT / "models/sosthene2018_quarter.toml")
SHEN = load_damper(ROOT / "models/dampers/shen2005.toml")
SAVARESI = ROOT / "designs/savaresi2010.toml"
RIDE = {"body_acceleration": 1.0, "suspension_deflection": 1e4, "tyre_deflection": 1e5, "force": 1e-6}


def iso_road(loop, duration, seed=4):
    time = loop.time_grid(duration)
    return time, road_inputs(loop.vehicle, ISO8608Road("C"), time, 20.0, seed)


def test_a_collapsed_command_range_gives_the_passive_damper():
    # a range of one value leaves one sequence: the bound must be that passive damper, run by the evaluator
    damper = dataclasses.replace(SHEN, command_range=(1.0, 1.0))
    loop = ClosedLoop(SOSTHENE, dampers={"wheel": damper}, controller=Passive())
    time, road = iso_road(loop, 0.5)
    solution = solve_bound(loop, time, road, {"body_acceleration": 1.0, "tyre_deflection": 1e5})
    passive = objective_value(loop.simulate(time, road), {"body_acceleration": 1.0, "tyre_deflection": 1e5})
    assert np.all(solution.commands == 1.0)
    assert solution.objective == pytest.approx(passive, rel=1e-9)


def exact_lq(loop, time, road, objective):
    """The finite-horizon LQ optimum on the known road by one sparse KKT solve (scipy, no IPOPT).

    The evaluator's step with an unlimited ideal actuator is affine, x+ = Phi x + Gamma u + Psi0 d + Psi1 d+,
    and its signals s = C x + D u + E d: the objective is a least-squares problem in (x_1..x_N, u_0..u_N-1)
    under the step's equality constraints.
    """
    time, table, _ = loop._inputs(time, road, None, 0)
    rates, signals = loop.equations()
    n, m, q = rates.size1_in(0), rates.size1_in(1), rates.size1_in(2)
    p = loop.parameters()
    x, u, d0, d1 = (ca.SX.sym(name, size) for name, size in (("x", n), ("u", m), ("d0", q), ("d1", q)))
    step = loop.advance(x, u, d0, d1, p)
    jac = ca.Function("step_jacobians", [x, u, d0, d1], [ca.jacobian(step, v) for v in (x, u, d0, d1)])
    phi, gamma, psi0, psi1 = (np.asarray(j) for j in jac(np.zeros(n), np.zeros(m), np.zeros(q), np.zeros(q)))
    recorded = signals(x, u, d0, p)
    out = ca.Function("out", [x, u, d0], [ca.jacobian(recorded, v) for v in (x, u, d0)])
    c, dd, e = (np.asarray(j) for j in out(np.zeros(n), np.zeros(m), np.zeros(q)))
    rows = objective_rows(loop.signal_names, set(loop.sites), objective)
    w = np.sqrt(np.array([weight for _, weight in rows]))
    idx = [row for row, _ in rows]
    c, dd, e = w[:, None] * c[idx], w[:, None] * dd[idx], w[:, None] * e[idx]
    steps = len(time) - 1
    x0 = loop.initial_state()[:n]
    # unknowns z = [x_1 .. x_N, u_0 .. u_{N-1}]; residual r_k = C x_k + D u_k + E d_k (k = 0..N-1)
    nx, nu = n * steps, m * steps
    eye = scipy.sparse.eye(steps, format="csr")
    shift = scipy.sparse.eye(steps, k=-1, format="csr")       # x_k from x_1..x_N (k >= 1)
    residual_x = scipy.sparse.kron(shift, scipy.sparse.csr_matrix(c))
    residual_u = scipy.sparse.kron(eye, scipy.sparse.csr_matrix(dd))
    residual = scipy.sparse.hstack([residual_x, residual_u]).tocsr()
    offset = (e @ table[:, :-1]).T.ravel()
    offset[: len(idx)] += c @ x0
    # constraints x_{k+1} - Phi x_k - Gamma u_k = Psi0 d_k + Psi1 d_{k+1}
    dynamics_x = scipy.sparse.eye(nx) - scipy.sparse.kron(shift, scipy.sparse.csr_matrix(phi))
    dynamics_u = -scipy.sparse.kron(eye, scipy.sparse.csr_matrix(gamma))
    dynamics = scipy.sparse.hstack([dynamics_x, dynamics_u]).tocsr()
    right = (psi0 @ table[:, :-1] + psi1 @ table[:, 1:]).T.ravel()
    right[:n] += phi @ x0
    hessian = 2 * residual.T @ residual / steps
    gradient = 2 * residual.T @ offset / steps
    kkt = scipy.sparse.bmat([[hessian, dynamics.T], [dynamics, None]], format="csc")
    solution = scipy.sparse.linalg.spsolve(kkt, np.concatenate([-gradient, right]))
    z = solution[: nx + nu]
    cost = float(np.sum(np.square(residual @ z + offset)) / steps)
    return cost, z[nx:].reshape(steps, m).T


def test_unlimited_active_is_the_exact_finite_horizon_lq():
    loop = ClosedLoop(SOSTHENE, actuators=("wheel",), controller=Passive(), force_map="active")
    time, road = iso_road(loop, 1.0)
    solution = solve_bound(loop, time, road, RIDE)
    cost, forces = exact_lq(loop, time, road, RIDE)
    assert solution.objective == pytest.approx(cost, rel=1e-2)
    assert np.abs(solution.commands - forces).max() < 1e-2 * np.abs(forces).max()
    replayed = objective_value(_replay(loop, solution.commands, time, road), RIDE)
    assert replayed == pytest.approx(solution.objective, rel=1e-9)


def _replay(loop, commands, time, road):
    from mrcontrol.controllers import Playback

    again = ClosedLoop(loop.vehicle, actuators=tuple(loop.sites), controller=Playback(commands), force_map="active")
    return again.simulate(time, road)


@pytest.fixture(scope="module")
def short_study():
    return load_study(SAVARESI).with_overrides(duration=1.0)


def test_three_warm_starts_agree(short_study):
    from mrcontrol.bound import bound_loop

    scenario = short_study.scenarios["iso_c_20"]
    loop = bound_loop(short_study, "clairvoyant")
    time, road, _ = short_study.inputs(scenario, loop)
    costs = []
    for warm in ("passive_soft", "skyhook", "add"):
        commands = short_study.run(scenario, warm)["command"][None, :]
        costs.append(solve_bound(loop, time, road, {"body_acceleration": 1.0}, commands).objective)
    assert max(costs) <= 1.01 * min(costs)


def test_no_causal_design_beats_the_bound(short_study):
    scenario = short_study.scenarios["iso_c_20"]
    objective = short_study.designs["clairvoyant"].controller.objective
    cache: dict = {}
    bound = objective_value(short_study.run(scenario, "clairvoyant", cache), objective)
    for name in short_study.designs:
        if name != "clairvoyant":
            assert objective_value(short_study.run(scenario, name, cache), objective) > bound, name


@pytest.fixture(scope="module")
def quarter_study():
    return load_study(ROOT / "designs/controllers_quarter.toml").with_overrides(duration=0.5)


def test_no_causal_design_of_controllers_quarter_beats_its_bound(quarter_study):
    # each design against the bound of its own actuation (bound_mr: the Shen damper; bound_active: +-600 N)
    from mrcontrol.bound import bound_of

    scenario = quarter_study.scenarios["iso_c_20"]
    cache: dict = {}
    bounds = {}
    for name, design in quarter_study.designs.items():
        if design.controller.name == "clairvoyant":
            continue
        bound = bound_of(quarter_study, name)
        objective = quarter_study.designs[bound].controller.objective
        if bound not in bounds:
            bounds[bound] = objective_value(quarter_study.run(scenario, bound, cache), objective)
        assert objective_value(quarter_study.run(scenario, name, cache), objective) > bounds[bound], name
    assert set(bounds) == {"bound_mr", "bound_active"}


def test_the_mr_bound_agrees_from_three_warm_starts(quarter_study):
    # the Shen damper's hysteresis smoothed inside the NLP: three starts reach one optimum of the true model
    from mrcontrol.bound import bound_loop

    study = quarter_study.with_overrides(duration=0.3)
    scenario = study.scenarios["iso_c_20"]
    loop = bound_loop(study, "bound_mr")
    time, road, _ = study.inputs(scenario, loop)
    costs = []
    for warm in ("skyhook", "groundhook", "mpc_mr"):
        commands = study.run(scenario, warm)["command"][None, :]
        costs.append(solve_bound(loop, time, road, RIDE, commands).objective)
    assert max(costs) <= 1.01 * min(costs)


def test_smoothing_stays_inside_the_nlp():
    # the NLP's model is smoothed, the bound's objective is the true model's: the evaluator's replay gives
    # it to round-off, and the smoothed model's own objective is close to it (the smoothing costs little)
    from mrcontrol.bound import _advance, smoothed
    from mrcontrol.controllers import Playback

    loop = ClosedLoop(SOSTHENE, dampers={"wheel": SHEN}, controller=Passive())
    time, road = iso_road(loop, 0.3)
    solution = solve_bound(loop, time, road, RIDE, smoothing=1e-3)
    again = ClosedLoop(SOSTHENE, dampers={"wheel": SHEN}, controller=Playback(solution.commands))
    assert objective_value(again.simulate(time, road), RIDE) == pytest.approx(solution.objective, rel=1e-9)
    assert solution.model_objective == pytest.approx(solution.objective, rel=1e-3)
    assert solution.model_objective != solution.objective            # the NLP did run on another model
    # a model without |x| (an ideal actuator) is left as it is: the bounds of other designs do not move
    ideal = ClosedLoop(SOSTHENE, actuators=("wheel",), controller=Passive(), force_map="active")
    advance = _advance(ideal)
    assert smoothed(advance, 1e-3) is advance


def test_smoothed_replaces_abs_and_sign_by_their_smooth_forms():
    from mrcontrol.bound import smoothed

    x, y = ca.SX.sym("x"), ca.SX.sym("y")
    f = ca.Function("f", [x, y], [ca.fabs(x) * y + ca.sign(y) * ca.exp(x), x * y])
    g = smoothed(f, 0.1)
    for a, b in ((0.0, 0.0), (0.3, -2.0), (-1.5, 0.05)):
        s = np.hypot(a, 0.1)
        expected = s * b + b / np.hypot(b, 0.1) * np.exp(a)
        assert float(g(a, b)[0]) == pytest.approx(expected, rel=1e-12)
        assert float(g(a, b)[1]) == a * b
    assert smoothed(f, 0.0) is f


def test_objective_keys_must_be_signals():
    loop = ClosedLoop(SOSTHENE, actuators=("wheel",), controller=Passive(), force_map="active")
    with pytest.raises(UserError, match="key 'body_jerk'"):
        objective_rows(loop.signal_names, set(loop.sites), {"body_jerk": 1.0})


def test_a_clairvoyant_design_cannot_be_simulated_as_a_causal_law():
    from mrcontrol.controllers import Clairvoyant

    with pytest.raises(UserError, match="solved on each road"):
        ClosedLoop(SOSTHENE, actuators=("wheel",), controller=Clairvoyant({"body_acceleration": 1.0}),
                   force_map="active")


def test_simulate_json_gives_each_designs_achieved_fraction(capsys):
    from mrcontrol.cli import main
    import json

    assert main(["simulate", str(SAVARESI), "--duration", "1", "--json"]) == 0
    designs = {d["name"]: d for d in json.loads(capsys.readouterr().out)["scenarios"][0]["designs"]}
    assert designs["passive_hard"]["achieved_fraction"] == 0.0          # the baseline
    assert designs["clairvoyant"]["achieved_fraction"] == pytest.approx(1.0)
    for name, entry in designs.items():
        assert entry["bound"] == "clairvoyant"
        assert entry["achieved_fraction"] <= 1.0, name
    # the fraction from its definition, (J_baseline - J) / (J_baseline - J_bound)
    j = {name: entry["objective"] for name, entry in designs.items()}
    expected = (j["passive_hard"] - j["skyhook"]) / (j["passive_hard"] - j["clairvoyant"])
    assert designs["skyhook"]["achieved_fraction"] == pytest.approx(expected, rel=1e-12)
    # and the objective is the bound's: the mean square of the body acceleration
    rms = designs["skyhook"]["indices"]["body_acceleration"]["rms"]
    assert j["skyhook"] == pytest.approx(rms ** 2, rel=1e-9)


@pytest.mark.parametrize("old, new, words", [
    ("objective = { body_acceleration = 1.0 }", "objective = { body_jerk = 1.0 }",
     "key 'designs.clairvoyant.objective.body_jerk': expected a signal name"),
    ('warm_start = "skyhook"', 'warm_start = "clairvoyant"', "key 'designs.clairvoyant.warm_start'"),
    ('warm_start = "skyhook"', 'warm_start = "skyhook"\nforce_max = 100.0', "designs.clairvoyant.force_max"),
    ('warm_start = "skyhook"', 'warm_start = "skyhook"\nsmoothing = -0.001', "key 'designs.clairvoyant.smoothing'"),
    ('warm_start = "skyhook"', 'warm_start = "skyhook"\nhessian = "newton"', "key 'designs.clairvoyant.hessian'"),
    ('warm_start = "skyhook"', 'warm_start = "skyhook"\ncommand_hold = 0', "key 'designs.clairvoyant.command_hold'"),
    ('warm_start = "skyhook"', 'warm_start = "skyhook"\nsolver_substeps = 2.5',
     "key 'designs.clairvoyant.solver_substeps'"),
])
def test_bad_bound_keys_give_one_line(tmp_path, capsys, old, new, words):
    from mrcontrol.cli import main

    text = SAVARESI.read_text().replace('"../models/', f'"{ROOT}/models/')
    assert old in text
    path = tmp_path / "study.toml"
    path.write_text(text.replace(old, new, 1))
    assert main(["simulate", str(path), "--duration", "0.1"]) == 2
    error = capsys.readouterr().err
    assert words in error and len(error.strip().splitlines()) == 1


# the structured NLP (hessian = "gauss-newton" / "limited-memory"), command blocking, the NLP's sub-steps

@pytest.mark.parametrize("hessian", ["gauss-newton", "limited-memory"])
def test_structured_hessians_give_the_exact_finite_horizon_lq(hessian):
    # the same reference as the exact Hessian's: one sparse KKT solve of the affine step (scipy, no IPOPT)
    loop = ClosedLoop(SOSTHENE, actuators=("wheel",), controller=Passive(), force_map="active")
    time, road = iso_road(loop, 0.5)
    solution = solve_bound(loop, time, road, RIDE, hessian=hessian)
    cost, forces = exact_lq(loop, time, road, RIDE)
    assert solution.objective == pytest.approx(cost, rel=1e-6)
    assert np.abs(solution.commands - forces).max() < 1e-3 * np.abs(forces).max()


def test_gauss_newton_reaches_the_exact_hessians_optimum_on_a_bounded_damper():
    # the Shen damper (its hysteresis smoothed in the NLP), 0.2 s: Gauss-Newton and the exact Hessian
    # (CasADi's, through Opti: an independent assembly of the same NLP) find the same optimum
    loop = ClosedLoop(SOSTHENE, dampers={"wheel": SHEN}, controller=Passive())
    time, road = iso_road(loop, 0.2)
    exact = solve_bound(loop, time, road, RIDE)
    newton = solve_bound(loop, time, road, RIDE, hessian="gauss-newton")
    assert newton.objective == pytest.approx(exact.objective, rel=1e-4)
    assert newton.model_objective == pytest.approx(exact.model_objective, rel=1e-4)
    passive = objective_value(loop.simulate(time, road), RIDE)
    assert newton.objective < passive


@pytest.mark.parametrize("hessian", ["exact", "gauss-newton"])
def test_a_held_command_is_one_value_per_block_and_costs_at_least_the_free_one(hessian):
    loop = ClosedLoop(SOSTHENE, actuators=("wheel",), controller=Passive(), force_map="active")
    time, road = iso_road(loop, 0.3)
    free = solve_bound(loop, time, road, RIDE, limits=(-50.0, 50.0), hessian=hessian)
    held = solve_bound(loop, time, road, RIDE, limits=(-50.0, 50.0), hessian=hessian, command_hold=4)
    blocks = held.commands[0, : 4 * (held.commands.shape[1] // 4)].reshape(-1, 4)
    assert np.all(blocks == blocks[:, :1])
    assert held.objective > free.objective          # a restricted sequence (the blocks) cannot do better
    assert held.objective < 1.01 * free.objective   # and a 4-ms hold loses little here (measured 0.03 %)
    replayed = objective_value(_replay(loop, held.commands, time, road), RIDE)
    assert replayed == pytest.approx(held.objective, rel=1e-9)


def test_the_nlps_substeps_are_scored_on_the_evaluators():
    # the NLP on 2 RK4 sub-steps of the Shen damper's loop (5): the objective returned is the replay's,
    # whatever the NLP reached (on 2 sub-steps it does not converge: docs/controllers.md)
    from mrcontrol.controllers import Playback

    loop = ClosedLoop(SOSTHENE, dampers={"wheel": SHEN}, controller=Passive())
    time, road = iso_road(loop, 0.2)
    solution = solve_bound(loop, time, road, RIDE, hessian="gauss-newton", solver_substeps=2, max_iterations=20)
    again = ClosedLoop(SOSTHENE, dampers={"wheel": SHEN}, controller=Playback(solution.commands))
    assert objective_value(again.simulate(time, road), RIDE) == pytest.approx(solution.objective, rel=1e-9)


@pytest.mark.parametrize("keys, words", [({"hessian": "newton"}, "hessian"), ({"command_hold": 0}, "command_hold"),
                                         ({"command_hold": 1.5}, "command_hold")])
def test_bad_structured_options_are_refused(keys, words):
    loop = ClosedLoop(SOSTHENE, actuators=("wheel",), controller=Passive(), force_map="active")
    time, road = iso_road(loop, 0.01)
    with pytest.raises(UserError, match=words):
        solve_bound(loop, time, road, RIDE, **keys)
