"""The clairvoyant optimal bound: its checks (collapsed range, exact LQ, warm starts, causal designs), by
multiple and by single shooting, and the design-file path (a design on some scenarios, the cached solutions)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
import scipy.sparse
import scipy.sparse.linalg

from mrcontrol.closedloop import ClosedLoop
from mrcontrol.bound import BoundOptions, BoundProblem, objective_rows, objective_value, solve_bound, state_limits
from mrcontrol.bound.common import step_function, trajectory
from mrcontrol.bound.single import CHUNK, sweep, sweep_functions
from mrcontrol.controllers import Passive
from mrcontrol.dampers import load_damper
from mrcontrol.study import RunOptions, load_study, road_inputs
from mrcontrol.study.runners import BOUND
from mrcontrol.errors import UserError
from mrcontrol.params import ParameterError
from mrcontrol.roads import ISO8608Road
from mrcontrol.vehicles import load_vehicle

ROOT = Path(__file__).resolve().parents[1]
SOSTHENE = load_vehicle(ROOT / "models/sosthene2018_quarter.toml")
SHEN = load_damper(ROOT / "models/dampers/shen2005.toml")
LAI_LIAO = load_damper(ROOT / "models/dampers/lai_liao2002.toml")
STUTZ = ROOT / "designs/stutz2011.toml"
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
    time, table, _ = loop.input_table(time, road, None, 0)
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
    scenario = short_study.scenarios["iso_c_20"]
    loop = BOUND.loop(short_study, "clairvoyant")
    time, road, _ = short_study.inputs(scenario, loop)
    costs = []
    for warm in ("passive_soft", "skyhook", "add"):
        commands = short_study.run(scenario, warm)["command"][None, :]
        costs.append(solve_bound(loop, time, road, {"body_acceleration": 1.0}, commands).objective)
    assert max(costs) <= 1.01 * min(costs)


def test_no_causal_design_beats_the_bound(short_study):
    scenario = short_study.scenarios["iso_c_20"]
    objective = short_study.designs["clairvoyant"].controller.problem.objective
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
    from mrcontrol.study.scoring import bound_of

    scenario = quarter_study.scenarios["iso_c_20"]
    cache: dict = {}
    bounds = {}
    for name, design in quarter_study.designs.items():
        if design.runner.is_bound:
            continue
        bound = bound_of(quarter_study, name)
        objective = quarter_study.designs[bound].controller.problem.objective
        if bound not in bounds:
            bounds[bound] = objective_value(quarter_study.run(scenario, bound, cache), objective)
        assert objective_value(quarter_study.run(scenario, name, cache), objective) > bounds[bound], name
    assert set(bounds) == {"bound_mr", "bound_active"}


def test_the_mr_bound_agrees_from_three_warm_starts(quarter_study):
    # the Shen damper's hysteresis smoothed inside the NLP: three starts reach one optimum of the true model
    study = quarter_study.with_overrides(duration=0.3)
    scenario = study.scenarios["iso_c_20"]
    loop = BOUND.loop(study, "bound_mr")
    time, road, _ = study.inputs(scenario, loop)
    costs = []
    for warm in ("skyhook", "groundhook", "mpc_mr"):
        commands = study.run(scenario, warm)["command"][None, :]
        costs.append(solve_bound(loop, time, road, RIDE, commands).objective)
    assert max(costs) <= 1.01 * min(costs)


def test_smoothing_stays_inside_the_nlp():
    # the NLP's model is smoothed, the bound's objective is the true model's: the evaluator's replay gives
    # it to round-off, and the smoothed model's own objective is close to it (the smoothing costs little)
    from mrcontrol.bound import smoothed
    from mrcontrol.controllers import Playback

    loop = ClosedLoop(SOSTHENE, dampers={"wheel": SHEN}, controller=Passive())
    time, road = iso_road(loop, 0.3)
    solution = solve_bound(loop, time, road, RIDE, options=BoundOptions(smoothing=1e-3))
    again = ClosedLoop(SOSTHENE, dampers={"wheel": SHEN}, controller=Playback(solution.commands))
    assert objective_value(again.simulate(time, road), RIDE) == pytest.approx(solution.objective, rel=1e-9)
    assert solution.model_objective == pytest.approx(solution.objective, rel=1e-3)
    assert solution.model_objective != solution.objective            # the NLP did run on another model
    # a model without |x| (an ideal actuator) is left as it is: the bounds of other designs do not move
    ideal = ClosedLoop(SOSTHENE, actuators=("wheel",), controller=Passive(), force_map="active")
    advance = step_function(ideal)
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


def test_a_clairvoyant_design_cannot_run_as_a_causal_law():
    # a bound is no controller: a design refuses a controller its runner does not take (and the other way round)
    from mrcontrol.study import Design
    from mrcontrol.study.runners import CAUSAL, Clairvoyant

    assert Design("passive", Passive(), "mr", "clipped", 1e-3).runner is CAUSAL
    bound = Clairvoyant(BoundProblem({"body_acceleration": 1.0}))
    with pytest.raises(TypeError, match="design 'bound': Clairvoyant does not run on CausalRunner"):
        Design("bound", bound, "active", "active", 1e-3)                 # the default runner: CAUSAL
    with pytest.raises(TypeError, match="design 'passive': Passive does not run on BoundRunner"):
        Design("passive", Passive(), "mr", "clipped", 1e-3, runner=BOUND)
    assert Design("bound", bound, "active", "active", 1e-3, runner=BOUND).runner.is_bound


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


def test_a_fraction_baseline_is_the_fractions_zero():
    """``fraction_baseline``: the design named is the fraction's zero in place of the file's baseline, by the same
    definition; the file's baseline then has a fraction of its own."""
    study = load_study(SAVARESI, {"designs.clairvoyant.fraction_baseline": "passive_soft"}).with_overrides(duration=1.0)
    assert study.designs["clairvoyant"].requires == ("skyhook", "passive_soft")
    designs = {d.name: d for d in study.evaluate(None).scenarios[0].designs}
    j = {name: design.bound.objective for name, design in designs.items()}
    assert designs["passive_soft"].achieved_fraction == 0.0 and designs["clairvoyant"].achieved_fraction == 1.0
    for name in ("passive_hard", "skyhook", "groundhook"):
        expected = (j["passive_soft"] - j[name]) / (j["passive_soft"] - j["clairvoyant"])
        assert designs[name].achieved_fraction == pytest.approx(expected, rel=1e-12)
    assert designs["passive_hard"].achieved_fraction != 0.0   # the file's baseline, no longer the zero


@pytest.mark.parametrize("old, new, words", [
    ('warm_start = "skyhook"', 'warm_start = "skyhook"\nfraction_baseline = "stiff"',
     "key 'designs.clairvoyant.fraction_baseline': expected a causal design of this file"),
    ('warm_start = "skyhook"', 'warm_start = "skyhook"\nfraction_baseline = "clairvoyant"',
     "key 'designs.clairvoyant.fraction_baseline': expected a causal design of this file"),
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
    assert_one_line(tmp_path, capsys, SAVARESI, old, new, words, "0.1")


def assert_one_line(tmp_path, capsys, design_file, old, new, words, duration):
    """``simulate`` of ``design_file`` with ``old`` replaced by ``new`` fails in one line that says ``words``."""
    from mrcontrol.cli import main

    text = design_file.read_text().replace('"../models/', f'"{ROOT}/models/')
    assert old in text
    path = tmp_path / "study.toml"
    path.write_text(text.replace(old, new, 1))
    assert main(["simulate", str(path), "--duration", duration]) == 2
    error = capsys.readouterr().err
    assert words in error and len(error.strip().splitlines()) == 1


def test_single_shooting_gives_the_exact_finite_horizon_lq():
    # an unlimited ideal actuator: the sparse KKT solve above, reached by L-BFGS-B on the commands alone
    loop = ClosedLoop(SOSTHENE, actuators=("wheel",), controller=Passive(), force_map="active")
    time, road = iso_road(loop, 0.5)
    solution = solve_bound(loop, time, road, RIDE, options=BoundOptions(shooting="single", max_iterations=5000))
    cost, forces = exact_lq(loop, time, road, RIDE)
    assert solution.objective == pytest.approx(cost, rel=1e-6)   # measured 3.5e-10, 12 iterations
    assert solution.objective >= cost * (1 - 1e-9)               # nothing goes below the exact optimum


# the structured NLP (hessian = "gauss-newton" / "limited-memory"), command blocking, the NLP's sub-steps

@pytest.mark.parametrize("hessian", ["gauss-newton", "limited-memory"])
def test_structured_hessians_give_the_exact_finite_horizon_lq(hessian):
    # the same reference as the exact Hessian's: one sparse KKT solve of the affine step (scipy, no IPOPT)
    loop = ClosedLoop(SOSTHENE, actuators=("wheel",), controller=Passive(), force_map="active")
    time, road = iso_road(loop, 0.5)
    solution = solve_bound(loop, time, road, RIDE, options=BoundOptions(hessian=hessian))
    cost, forces = exact_lq(loop, time, road, RIDE)
    assert solution.objective == pytest.approx(cost, rel=1e-6)
    assert np.abs(solution.commands - forces).max() < 1e-3 * np.abs(forces).max()


def test_gauss_newton_reaches_the_exact_hessians_optimum_on_a_bounded_damper():
    # the Shen damper (its hysteresis smoothed in the NLP), 0.2 s: Gauss-Newton and the exact Hessian
    # (CasADi's, through Opti: an independent assembly of the same NLP) find the same optimum
    loop = ClosedLoop(SOSTHENE, dampers={"wheel": SHEN}, controller=Passive())
    time, road = iso_road(loop, 0.2)
    exact = solve_bound(loop, time, road, RIDE)
    newton = solve_bound(loop, time, road, RIDE, options=BoundOptions(hessian="gauss-newton"))
    assert newton.objective == pytest.approx(exact.objective, rel=1e-4)
    assert newton.model_objective == pytest.approx(exact.model_objective, rel=1e-4)
    passive = objective_value(loop.simulate(time, road), RIDE)
    assert newton.objective < passive


@pytest.mark.parametrize("hessian", ["exact", "gauss-newton"])
def test_a_held_command_is_one_value_per_block_and_costs_at_least_the_free_one(hessian):
    loop = ClosedLoop(SOSTHENE, actuators=("wheel",), controller=Passive(), force_map="active")
    time, road = iso_road(loop, 0.3)
    free = solve_bound(loop, time, road, RIDE, limits=(-50.0, 50.0), options=BoundOptions(hessian=hessian))
    held = solve_bound(loop, time, road, RIDE, limits=(-50.0, 50.0),
                       options=BoundOptions(hessian=hessian, command_hold=4))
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
    solution = solve_bound(loop, time, road, RIDE,
                           options=BoundOptions(hessian="gauss-newton", solver_substeps=2, max_iterations=20))
    again = ClosedLoop(SOSTHENE, dampers={"wheel": SHEN}, controller=Playback(solution.commands))
    assert objective_value(again.simulate(time, road), RIDE) == pytest.approx(solution.objective, rel=1e-9)


@pytest.mark.parametrize("keys, words", [({"hessian": "newton"}, "hessian"), ({"command_hold": 0}, "command_hold"),
                                         ({"command_hold": 1.5}, "command_hold")])
def test_bad_structured_options_are_refused(keys, words):
    # refused where the options are made, before any solve
    with pytest.raises(UserError, match=words):
        BoundOptions(**keys)


# single shooting (shooting = "single"), the dampers' invariant state ranges, a design run on some scenarios
# only (scenarios), the solutions kept in the cache folder: issue 12's rigid half car of seed 001

def test_the_adjoint_gradient_is_the_finite_difference_one():
    # 0.7 s at 1 kHz: two chunks, the second padded; central differences on the true cost, at commands
    # inside the range (where the cost is smooth in them), in both chunks and across their boundary
    loop = ClosedLoop(SOSTHENE, dampers={"wheel": SHEN}, controller=Passive())
    time, road = iso_road(loop, 0.7)
    _, table, _ = loop.input_table(time, road, None, 0)
    steps = len(time) - 1
    assert CHUNK < steps < 2 * CHUNK
    rows = objective_rows(loop.signal_names, set(loop.sites), RIDE)
    weights = np.array([w for _, w in rows]) / steps
    functions = sweep_functions(loop, rows, 0.0, None, compile=False)
    commands = 1.25 + np.sin(np.arange(steps) / 7.0)[None, :]
    start = loop.initial_state()[: step_function(loop).size1_in(0)]
    cost, gradient = sweep(functions, start, commands, table, loop.parameters(), weights)
    # the cost is the evaluator's: the recorded signals of the same run
    states = trajectory(step_function(loop), start, commands, table, loop.parameters())
    _, signals = loop.equations()
    recorded = np.asarray(signals.map(steps)(states[:, :-1], commands, table[:, :-1],
                                             np.tile(loop.parameters()[:, None], steps)))
    assert cost == pytest.approx(sum(w * np.sum(recorded[r] ** 2) for r, w in rows) / steps, rel=1e-12)
    for k in (3, CHUNK - 1, CHUNK, steps - 2):
        step = 1e-6
        up, down = commands.copy(), commands.copy()
        up[0, k] += step
        down[0, k] -= step
        numeric = (sweep(functions, start, up, table, loop.parameters(), weights)[0]
                   - sweep(functions, start, down, table, loop.parameters(), weights)[0]) / (2 * step)
        assert gradient[0, k] == pytest.approx(numeric, rel=1e-4, abs=1e-9 * abs(cost)), k


def test_single_shooting_reaches_multiple_shootings_optimum_on_the_shen_damper():
    # two independent solvers of one problem: IPOPT with CasADi's exact Hessian on states and commands,
    # and L-BFGS-B on the commands alone (0.3 s, the hysteresis smoothed in both; measured 6.6e-9 apart)
    loop = ClosedLoop(SOSTHENE, dampers={"wheel": SHEN}, controller=Passive())
    time, road = iso_road(loop, 0.3)
    multiple = solve_bound(loop, time, road, RIDE)
    single = solve_bound(loop, time, road, RIDE, options=BoundOptions(shooting="single", max_iterations=2000))
    assert single.objective == pytest.approx(multiple.objective, rel=1e-3)
    assert single.objective < objective_value(loop.simulate(time, road), RIDE)
    # what it returns is what the evaluator replays
    from mrcontrol.controllers import Playback

    again = ClosedLoop(SOSTHENE, dampers={"wheel": SHEN}, controller=Playback(single.commands))
    assert objective_value(again.simulate(time, road), RIDE) == pytest.approx(single.objective, rel=1e-9)


def test_single_shooting_with_a_collapsed_range_is_the_passive_damper():
    damper = dataclasses.replace(SHEN, command_range=(1.0, 1.0))
    loop = ClosedLoop(SOSTHENE, dampers={"wheel": damper}, controller=Passive())
    time, road = iso_road(loop, 0.3)
    solution = solve_bound(loop, time, road, RIDE, options=BoundOptions(shooting="single"))
    assert np.all(solution.commands == 1.0)
    assert solution.objective == pytest.approx(objective_value(loop.simulate(time, road), RIDE), rel=1e-9)


def test_bouc_wen_states_stay_in_their_invariant_range():
    # Lai & Liao's damper driven hard from rest (3 m/s strokes, the paved road's, at 2 V and 0 V): the
    # hysteretic variable h approaches (A / (beta + gamma))^(1/n) and never passes it; psi stays in 0-2 V
    # (A = 58, beta = 2059020 m^-2, gamma = 136320 m^-2, n = 2, 0-2 V: seed 001 Table 2, lai_liao2002.toml)
    limits = LAI_LIAO.state_limits()
    assert limits[1] == pytest.approx((-(58.0 / (2059020.0 + 136320.0)) ** 0.5, (58.0 / (2059020.0 + 136320.0)) ** 0.5))
    assert limits[0] == (-np.inf, np.inf) and limits[2] == (0.0, 2.0)
    function = LAI_LIAO.function()
    state, h_largest, step = LAI_LIAO.initial_state(), 0.0, 2e-6
    for k in range(40000):
        t = k * step
        stroke, velocity = 0.02 * np.sin(150.0 * t), 3.0 * np.cos(150.0 * t)
        command = 2.0 if (k // 5000) % 2 == 0 else 0.0
        rate, _ = function(state, stroke, velocity, command)
        state = state + step * np.asarray(rate).ravel()
        h_largest = max(h_largest, abs(state[1]))
    assert 0.99 * limits[1][1] < h_largest <= limits[1][1] * (1 + 1e-6)
    # Bouc-Wen without gamma is not invariant there: no limit is claimed
    no_gamma = dataclasses.replace(LAI_LIAO.inner, gamma=0.0)
    assert no_gamma.state_limits()[1] == (-np.inf, np.inf)


def test_the_loops_state_limits_are_its_dampers():
    loop = ClosedLoop(SOSTHENE, dampers={"wheel": SHEN}, controller=Passive())
    low, high = state_limits(loop)
    assert len(low) == step_function(loop).size1_in(0)
    assert np.all(np.isinf(low[:loop.plant.nstates]))
    assert np.all(np.isfinite(low[loop.plant.nstates:]) == [np.isfinite(a) for a, _ in SHEN.state_limits()])


@pytest.fixture(scope="module")
def stutz_short():
    return load_study(STUTZ).with_overrides(duration=0.1)


def test_the_half_car_bound_agrees_from_three_warm_starts(stutz_short):
    # seed 001's rigid half car, 0.1 s: MR-LQG, MR-VSC and the lowest command reach one optimum
    scenario = stutz_short.scenarios["paved_rigid"]
    loop = BOUND.loop(stutz_short, "bound", scenario.model)
    time, road, _ = stutz_short.inputs(scenario, loop)
    objective = stutz_short.designs["bound"].controller.problem.objective
    costs = []
    for warm in ("MR-LQG", "MR-VSC", None):
        commands = None if warm is None else np.vstack(
            [stutz_short.run(scenario, warm)[loop.vehicle.signal(site, "command")] for site in loop.sites])
        costs.append(solve_bound(loop, time, road, objective, commands,
                                 options=BoundOptions(shooting="single", command_hold=5, max_iterations=1000)
                                 ).objective)
    assert max(costs) <= 1.01 * min(costs)


def test_no_causal_mr_design_of_stutz2011_beats_its_bound(stutz_short):
    # the MR designs and passive (the active LQG and VSC can push: an MR bound does not bound them) on the
    # bound's objective (the LQG cost, Eq. 46): 0.1 s of the paved road,
    # and 0.8 s of the bump (it reaches the front wheel at 0.5 s)
    objective = stutz_short.designs["bound"].controller.problem.objective
    for name, study in (("paved_rigid", stutz_short), ("bump_rigid", stutz_short.with_overrides(duration=0.8))):
        scenario = study.scenarios[name]
        cache: dict = {}
        bound = objective_value(study.run(scenario, "bound", cache), objective)
        causal = [d for d in study.designs_on(name) if study.designs[d].actuation in ("mr", "passive") and d != "bound"]
        assert causal == ["passive", "MR-LQG", "MR-VSC"]
        for design in causal:
            assert objective_value(study.run(scenario, design, cache), objective) > bound, (name, design)


def test_a_design_runs_on_its_scenarios_only():
    study = load_study(STUTZ)
    assert "bound" in study.designs_on("paved_rigid") and "bound" in study.designs_on("bump_rigid")
    assert "bound" not in study.designs_on("paved_flexible")
    assert study.designs_on("paved_flexible") == ("passive", "LQG", "VSC", "MR-LQG", "MR-VSC")
    results = study.with_overrides(duration=0.02).evaluate(["paved_flexible"])
    assert [d.name for d in results.scenarios[0].designs] == list(study.designs_on("paved_flexible"))
    assert all(d.bound is None for d in results.scenarios[0].designs)   # no bound on this scenario


@pytest.mark.parametrize("old, new, words", [
    ('scenarios = ["paved_rigid", "bump_rigid"]', 'scenarios = ["paved"]', "designs.bound.scenarios"),
    ('scenarios = ["paved_rigid", "bump_rigid"]', "scenarios = []", "designs.bound.scenarios"),
    ('controller = "passive"\nactuation = "passive"', 'controller = "passive"\nactuation = "passive"\n'
                                                      'scenarios = ["paved_rigid"]', "designs.passive.scenarios"),
    ('shooting = "single"', 'shooting = "double"', "designs.bound.shooting"),
])
def test_bad_scenario_lists_give_one_line(tmp_path, capsys, old, new, words):
    assert_one_line(tmp_path, capsys, STUTZ, old, new, words, "0.01")


def test_a_published_figure_of_a_design_off_its_scenario_is_refused(tmp_path):
    text = STUTZ.read_text().replace('"../models/', f'"{ROOT}/models/')
    text = text.replace("[published.ratios.paved_rigid.LQG]", "[published.ratios.paved_flexible.bound]\n"
                        "driver_acceleration = [1.0, 1.0, 1.0]\n\n[published.ratios.paved_rigid.LQG]", 1)
    path = tmp_path / "study.toml"
    path.write_text(text)
    with pytest.raises(ParameterError, match="a design run on scenario paved_flexible"):
        load_study(path)


def test_periodic_needs_multiple_shooting():
    loop = ClosedLoop(SOSTHENE, actuators=("wheel",), controller=Passive(), force_map="active")
    time, road = iso_road(loop, 0.01)
    with pytest.raises(UserError, match="shooting = 'multiple'"):
        solve_bound(loop, time, road, RIDE, periodic=True, options=BoundOptions(shooting="single"))


def test_a_bound_asked_again_is_read_back(monkeypatch, tmp_path, solve_counter):
    # the design-file path (Study.run) keeps each solution in the cache folder under a digest of what it
    # follows from: the same bound again is not solved; another road (seed) is; a corrupt entry is solved again
    monkeypatch.setenv("MRCONTROL_CACHE_DIR", str(tmp_path))
    solved = solve_counter
    vm = RunOptions(compile=False)
    study = load_study(ROOT / "designs/savaresi2010.toml").with_overrides(duration=0.2)
    scenario = study.scenarios["iso_c_20"]
    first = study.run(scenario, "clairvoyant", options=vm)
    again = study.run(scenario, "clairvoyant", options=vm)
    assert len(solved) == 1
    assert np.array_equal(first["command"], again["command"])
    entries = sorted(tmp_path.glob("bound-*.npz"))
    assert len(entries) == 1
    study.run(dataclasses.replace(scenario, seed=scenario.seed + 1), "clairvoyant", options=vm)
    assert len(solved) == 2 and len(list(tmp_path.glob("bound-*.npz"))) == 2
    entries[0].write_bytes(b"truncated")
    assert np.array_equal(study.run(scenario, "clairvoyant", options=vm)["command"], first["command"])
    assert len(solved) == 3



def test_the_frequency_benchmark_leaves_a_single_shooting_bound_out():
    # the periodic optimum needs its start state as a variable (multiple shooting): the gain benchmark of
    # seed 001's file runs its causal designs and leaves the bound out (its runner gives no response)
    from mrcontrol.frequency import gain_benchmark

    study = load_study(STUTZ)
    study = dataclasses.replace(study, designs={name: study.designs[name] for name in ("passive", "bound")})
    assert study.designs["bound"].controller.options.shooting == "single"
    result = gain_benchmark(study, "paved_rigid", [8.0])
    assert [entry["name"] for entry in result["designs"]] == ["passive"]
