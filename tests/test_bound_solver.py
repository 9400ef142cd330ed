"""The box-constrained iLQR bound (``shooting = "ddp"``, mrcontrol/bound/ddp.py; issue 24) against independent
references: the exact finite-horizon LQ optimum of an unlimited actuator (one sparse KKT solve), IPOPT's
exact-Hessian optimum on the Shen damper, single shooting where a limit is active; the box QP; held commands
and windows; the bound's cache key (not the warm start, the road); bad option combinations refused."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
import scipy.optimize
import scipy.sparse
import scipy.sparse.linalg

from mrcontrol.bound import BoundOptions, objective_rows, objective_value, solve_bound
from mrcontrol.bound.cache import solution_key
from mrcontrol.bound.ddp import box_qp
from mrcontrol.bound.single import sweep, sweep_functions
from mrcontrol.closedloop import ClosedLoop
from mrcontrol.controllers import Passive, Playback
from mrcontrol.dampers import load_damper
from mrcontrol.errors import UserError
from mrcontrol.roads import ISO8608Road
from mrcontrol.study import RunOptions, load_study, road_inputs
from mrcontrol.vehicles import load_vehicle

ROOT = Path(__file__).resolve().parents[1]
SOSTHENE = load_vehicle(ROOT / "models/sosthene2018_quarter.toml")
SHEN = load_damper(ROOT / "models/dampers/shen2005.toml")
RIDE = {"body_acceleration": 1.0, "suspension_deflection": 1e4, "tyre_deflection": 1e5, "force": 1e-6}
DDP = BoundOptions(shooting="ddp")


def iso_road(loop, duration, seed=4):
    time = loop.time_grid(duration)
    return time, road_inputs(loop.vehicle, ISO8608Road("C"), time, 20.0, seed)


def active_loop(controller=None):
    return ClosedLoop(SOSTHENE, actuators=("wheel",), controller=controller or Passive(), force_map="active")


def exact_lq(loop, time, road, objective):
    """The finite-horizon LQ optimum on the known road by one sparse KKT solve (scipy; no CasADi solver).

    The evaluator's step with an unlimited ideal actuator is affine, x+ = Phi x + Gamma u + Psi0 d + Psi1 d+,
    and its signals s = C x + D u + E d: the objective is a least-squares problem in (x_1..x_N, u_0..u_N-1)
    under the step's equality constraints (the construction of tests/test_bound.py's LQ check).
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
    nx, nu = n * steps, m * steps
    eye = scipy.sparse.eye(steps, format="csr")
    shift = scipy.sparse.eye(steps, k=-1, format="csr")
    residual = scipy.sparse.hstack([scipy.sparse.kron(shift, scipy.sparse.csr_matrix(c)),
                                    scipy.sparse.kron(eye, scipy.sparse.csr_matrix(dd))]).tocsr()
    offset = (e @ table[:, :-1]).T.ravel()
    offset[: len(idx)] += c @ x0
    dynamics = scipy.sparse.hstack([scipy.sparse.eye(nx) - scipy.sparse.kron(shift, scipy.sparse.csr_matrix(phi)),
                                    -scipy.sparse.kron(eye, scipy.sparse.csr_matrix(gamma))]).tocsr()
    right = (psi0 @ table[:, :-1] + psi1 @ table[:, 1:]).T.ravel()
    right[:n] += phi @ x0
    hessian = 2 * residual.T @ residual / steps
    gradient = 2 * residual.T @ offset / steps
    kkt = scipy.sparse.bmat([[hessian, dynamics.T], [dynamics, None]], format="csc")
    z = scipy.sparse.linalg.spsolve(kkt, np.concatenate([-gradient, right]))[: nx + nu]
    return float(np.sum(np.square(residual @ z + offset)) / steps), z[nx:].reshape(steps, m).T


def half_car_bound(duration):
    """The design file's bound of seed 001's rigid half car on ``duration`` s of the paved road, as its runner
    sets it up: ``(study, scenario, loop, time, road, bound, warm, limits)``, the warm start MR-LQG's commands."""
    from mrcontrol.study.runners import BOUND

    study = load_study(ROOT / "designs/stutz2011.toml").with_overrides(duration=duration)
    scenario = study.scenarios["paved_rigid"]
    loop = BOUND.loop(study, "bound", scenario.model)
    time, road, _ = study.inputs(scenario, loop)
    warm = BOUND.warm_commands(study, scenario, "bound", loop, RunOptions(compile=False), None, None)
    return (study, scenario, loop, time, road, study.designs["bound"].controller, warm,
            BOUND.limits(study, "bound", loop))


def test_ddp_gives_the_exact_finite_horizon_lq():
    # an unlimited ideal actuator: the problem is LQ, so iLQR's first backward sweep is its Riccati solution
    loop = active_loop()
    time, road = iso_road(loop, 0.5)
    solution = solve_bound(loop, time, road, RIDE, options=DDP)
    cost, forces = exact_lq(loop, time, road, RIDE)
    assert solution.objective == pytest.approx(cost, rel=1e-8)        # measured 8.9e-13
    assert solution.objective >= cost * (1 - 1e-12)                  # nothing goes below the exact optimum
    assert np.abs(solution.commands - forces).max() < 1e-5 * np.abs(forces).max()   # measured 9.8e-7
    assert solution.status == "Solve_Succeeded" and solution.iterations <= 3


def test_ddp_reaches_ipopts_exact_hessian_optimum_on_the_shen_damper():
    # two independent solvers of one problem: IPOPT with CasADi's exact Hessian on states and commands
    # (multiple shooting), iLQR on the commands alone; 0.3 s, the hysteresis smoothed in both
    loop = ClosedLoop(SOSTHENE, dampers={"wheel": SHEN}, controller=Passive())
    time, road = iso_road(loop, 0.3)
    ipopt = solve_bound(loop, time, road, RIDE)
    ddp = solve_bound(loop, time, road, RIDE, options=DDP)
    assert ipopt.status == "Solve_Succeeded" and ddp.status == "Solve_Succeeded"
    assert ddp.objective == pytest.approx(ipopt.objective, rel=1e-6)              # measured 6.7e-9
    assert ddp.model_objective == pytest.approx(ipopt.model_objective, rel=1e-6)
    assert ddp.objective < objective_value(loop.simulate(time, road), RIDE)
    low, high = SHEN.command_range
    assert np.all((ddp.commands >= low) & (ddp.commands <= high))
    # what it returns is what the evaluator replays
    again = ClosedLoop(SOSTHENE, dampers={"wheel": SHEN}, controller=Playback(ddp.commands))
    assert objective_value(again.simulate(time, road), RIDE) == pytest.approx(ddp.objective, rel=1e-9)


def test_an_active_force_limit_is_respected_and_its_optimum_is_a_kkt_point():
    # +-300 N on the ideal actuator: the limit is active at the optimum on about half the record; iLQR's
    # commands stay within it, agree with L-BFGS-B's, and the adjoint gradient (single shooting's sweep,
    # an independent derivative) vanishes on the free commands and pushes outward on the clamped ones
    loop = active_loop()
    time, road = iso_road(loop, 0.3)
    limit = 300.0
    ddp = solve_bound(loop, time, road, RIDE, limits=(-limit, limit), options=DDP)
    single = solve_bound(loop, time, road, RIDE, limits=(-limit, limit),
                         options=BoundOptions(shooting="single", max_iterations=3000))
    assert np.abs(ddp.commands).max() <= limit
    at_limit = np.abs(ddp.commands[0]) == limit
    assert 0.1 < at_limit.mean() < 0.9                                  # active, and not everywhere
    assert ddp.objective == pytest.approx(single.objective, rel=1e-8)   # measured 4e-12
    assert ddp.objective <= single.objective * (1 + 1e-10)
    _, table, _ = loop.input_table(time, road, None, 0)
    rows = objective_rows(loop.signal_names, set(loop.sites), RIDE)
    steps = len(time) - 1
    start = loop.initial_state()[: loop.equations()[0].size1_in(0)]
    _, gradient = sweep(sweep_functions(loop, rows, 0.0, None, compile=False), start, ddp.commands, table,
                        loop.parameters(), np.array([w for _, w in rows]) / steps)
    scale = np.abs(gradient).max()
    free = ~at_limit
    assert np.abs(gradient[0, free]).max() < 1e-5 * scale
    # at +limit the cost must not fall by going up (gradient <= 0), at -limit not by going down
    assert np.all(gradient[0, ddp.commands[0] == limit] <= 1e-5 * scale)
    assert np.all(gradient[0, ddp.commands[0] == -limit] >= -1e-5 * scale)


@pytest.mark.parametrize("commands", [1, 2, 3])
def test_the_box_qp_is_the_optimum_of_the_convex_qp(commands):
    # box_qp (enumerating the active sets) against scipy's bounded least squares on the same QP
    rng = np.random.default_rng(commands)
    h_sym, g_sym = ca.SX.sym("h", commands, commands), ca.SX.sym("g", commands)
    low_sym, high_sym, c_sym = ca.SX.sym("low", commands), ca.SX.sym("high", commands), ca.SX.sym("c", commands, 3)
    step, gain, value = box_qp(h_sym, g_sym, low_sym, high_sym, c_sym)
    qp = ca.Function("qp", [h_sym, g_sym, low_sym, high_sym, c_sym], [step, gain, value])
    for _ in range(20):
        root = rng.normal(size=(commands, commands))
        h = root @ root.T + 0.1 * np.eye(commands)
        g = rng.normal(size=commands) * 3
        low, high = -rng.uniform(0.1, 1.0, commands), rng.uniform(0.1, 1.0, commands)
        c = rng.normal(size=(commands, 3))
        d, k, q = (np.asarray(a) for a in qp(h, g, low, high, c))
        d = d.ravel()
        assert np.all(d >= low - 1e-12) and np.all(d <= high + 1e-12)
        # the same QP as a bounded least-squares problem, ||R d + R^-T g||^2 with h = R'R (scipy's BVLS)
        root_h = np.linalg.cholesky(h).T
        e = scipy.optimize.lsq_linear(root_h, -np.linalg.solve(root_h.T, g), bounds=(low, high), method="bvls",
                                      tol=1e-14).x
        assert d == pytest.approx(e, abs=1e-9)
        assert q.item() == pytest.approx(g @ d + 0.5 * d @ h @ d, rel=1e-12)
        free = (d > low + 1e-9) & (d < high - 1e-9)
        assert np.all(k[~free] == 0.0)
        if free.any():
            expected = -np.linalg.solve(h[np.ix_(free, free)], c[free])
            assert k[free] == pytest.approx(expected, rel=1e-9, abs=1e-12)
    # an infinite side is no limit: the unconstrained optimum
    h, g = np.eye(commands) * 2.0, np.full(commands, 4.0)
    d = np.asarray(qp(h, g, np.full(commands, -1e30), np.full(commands, 1e30), np.zeros((commands, 3)))[0]).ravel()
    assert d == pytest.approx(np.full(commands, -2.0))


def test_held_commands_and_windows():
    # a command held over 4 samples: one value per block, the same optimum as single shooting's held one;
    # in windows: a feasible sequence, so at least the whole record's optimum, and single shooting's in the
    # same windows (each window started where the kept commands left the true model)
    loop = active_loop()
    time, road = iso_road(loop, 0.3)
    limits = (-50.0, 50.0)
    held = solve_bound(loop, time, road, RIDE, limits=limits, options=BoundOptions(shooting="ddp", command_hold=4))
    blocks = held.commands[0, : 4 * (held.commands.shape[1] // 4)].reshape(-1, 4)
    assert np.all(blocks == blocks[:, :1])
    single = solve_bound(loop, time, road, RIDE, limits=limits,
                         options=BoundOptions(shooting="single", command_hold=4, max_iterations=3000))
    assert held.objective == pytest.approx(single.objective, rel=1e-8)
    free = solve_bound(loop, time, road, RIDE, limits=limits, options=DDP)
    assert free.objective < held.objective < 1.01 * free.objective
    windows = {"window": 0.1, "overlap": 0.02}
    windowed = solve_bound(loop, time, road, RIDE, limits=limits, options=BoundOptions(shooting="ddp", **windows))
    assert windowed.objective >= free.objective * (1 - 1e-12)
    by_single = solve_bound(loop, time, road, RIDE, limits=limits,
                            options=BoundOptions(shooting="single", max_iterations=3000, **windows))
    # (each window's L-BFGS-B stops at its own tolerance: measured 4.7e-6 above iLQR's windows)
    assert windowed.objective == pytest.approx(by_single.objective, rel=1e-4)
    assert windowed.objective <= by_single.objective * (1 + 1e-8)
    replayed = objective_value(active_loop(Playback(held.commands)).simulate(time, road), RIDE)
    assert replayed == pytest.approx(held.objective, rel=1e-9)


def test_a_collapsed_command_range_gives_the_passive_damper():
    damper = dataclasses.replace(SHEN, command_range=(1.0, 1.0))
    loop = ClosedLoop(SOSTHENE, dampers={"wheel": damper}, controller=Passive())
    time, road = iso_road(loop, 0.2)
    solution = solve_bound(loop, time, road, RIDE, options=DDP)
    assert np.all(solution.commands == 1.0)
    assert solution.objective == pytest.approx(objective_value(loop.simulate(time, road), RIDE), rel=1e-9)


def test_the_cache_key_is_the_optimums_not_the_warm_starts():
    # what defines the optimum is in the key (the road's realisation, the limits, the objective, the
    # solver's options and tolerance); where the solver starts is not
    loop = active_loop()
    time, road = iso_road(loop, 0.05)
    steps = len(time) - 1
    limits = (np.array([-50.0]), np.array([50.0]))
    parameters = loop.parameters()

    def key(road=road, warm=None, limits=limits, objective=RIDE, options=DDP):
        return solution_key(loop, time, road, objective, warm, parameters, limits, options, False)

    base = key()
    for warm in (np.zeros((1, steps)), np.full((1, steps), 20.0), np.sin(np.arange(steps))[None, :]):
        assert key(warm=warm) == base
    _, other_road = iso_road(loop, 0.05, seed=5)
    assert key(road=other_road) != base
    assert key(limits=(np.array([-60.0]), np.array([60.0]))) != base
    assert key(objective={**RIDE, "force": 2e-6}) != base
    assert key(options=BoundOptions(shooting="single")) != base
    assert key(options=BoundOptions(shooting="ddp", max_iterations=10)) != base
    assert key(options=BoundOptions(shooting="ddp", tolerance=1e-5)) != base
    single = key(options=BoundOptions(shooting="single"))
    assert key(options=BoundOptions(shooting="single", solver_integrator="exponential")) != single


def test_a_study_reads_its_bound_back_whatever_the_warm_start(monkeypatch, tmp_path, solve_counter):
    # the design-file path: the same bound asked with another warm-start design is read back, not solved, and
    # its warm-start design is not run (a warm start is needed only by a solve)
    from mrcontrol.study.runners import BoundRunner

    monkeypatch.setenv("MRCONTROL_CACHE_DIR", str(tmp_path))
    warm_runs = []
    original = BoundRunner.warm_commands
    monkeypatch.setattr(BoundRunner, "warm_commands", lambda self, *args: warm_runs.append(args[2]) or
                        original(self, *args))
    vm = RunOptions(compile=False)
    study = load_study(ROOT / "designs/savaresi2010.toml").with_overrides(duration=0.1)
    study = study.with_values({"designs.clairvoyant.shooting": "ddp"})
    scenario = study.scenarios["iso_c_20"]
    first = study.run(scenario, "clairvoyant", options=vm)
    assert len(solve_counter) == 1 and warm_runs == ["clairvoyant"]
    other = study.with_values({"designs.clairvoyant.warm_start": "passive_soft"})
    assert other.designs["clairvoyant"].controller.warm_start == "passive_soft"
    again = other.run(scenario, "clairvoyant", options=vm)
    assert len(solve_counter) == 1 and len(warm_runs) == 1
    assert np.array_equal(first["command"], again["command"])
    other.run(dataclasses.replace(scenario, seed=scenario.seed + 1), "clairvoyant", options=vm)
    assert len(solve_counter) == 2 and len(warm_runs) == 2
    with pytest.raises(UserError, match="designs.clairvoyant.warm_start"):   # a bad warm start, found at once
        study.with_values({"designs.clairvoyant.warm_start": "clairvoyant"}).run(scenario, "clairvoyant", options=vm)


@pytest.mark.parametrize("keys, words", [
    ({"shooting": "ddp", "hessian": "gauss-newton"}, "hessian 'gauss-newton' is multiple shooting's"),
    ({"shooting": "ddp", "hessian": "limited-memory"}, "shooting = 'ddp' takes none"),
    ({"shooting": "newton"}, "shooting must be one of multiple, single, ddp"),
    ({"tolerance": 1e-6}, "tolerance is single shooting's and iLQR's"),
    ({"shooting": "single", "tolerance": 1.5}, r"tolerance must be a fraction of the objective in \(0, 1\)"),
    ({"solver_integrator": "exponential"}, "solver_integrator 'exponential' is single shooting's and iLQR's"),
    ({"shooting": "single", "solver_integrator": "euler"}, "solver_integrator must be one of rk4, exponential"),
])
def test_bad_ddp_options_are_refused(keys, words):
    with pytest.raises(UserError, match=words):
        BoundOptions(**keys)


def test_ddp_refuses_the_periodic_optimum():
    loop = active_loop()
    time, road = iso_road(loop, 0.01)
    with pytest.raises(UserError, match="shooting = 'multiple'"):
        solve_bound(loop, time, road, RIDE, periodic=True, options=DDP)


def test_a_design_file_selects_ddp():
    study = load_study(ROOT / "designs/stutz2011.toml").with_values({"designs.bound.shooting": "ddp"})
    assert study.designs["bound"].controller.options.shooting == "ddp"
    assert study.designs["bound"].controller.options.command_hold == 5


def test_the_half_cars_two_held_commands_agree_with_single_shooting():
    # seed 001's rigid half car (20 states, two Lai & Liao dampers: the 2-command box QP), the design file's
    # bound (command_hold 5, Eq. 46) on 0.02 s of the paved road, from MR-LQG's commands: iLQR and L-BFGS-B
    study, scenario, loop, time, road, bound, warm, limits = half_car_bound(0.02)
    ddp = solve_bound(loop, time, road, bound.problem.objective, warm, limits=limits,
                      options=dataclasses.replace(bound.options, shooting="ddp"))
    single = solve_bound(loop, time, road, bound.problem.objective, warm, limits=limits,
                         options=dataclasses.replace(bound.options, max_iterations=2000))
    assert ddp.status == "Solve_Succeeded"
    assert ddp.objective == pytest.approx(single.objective, rel=1e-6)
    assert ddp.objective <= single.objective * (1 + 1e-7)
    assert np.all((ddp.commands >= limits[0][:, None]) & (ddp.commands <= limits[1][:, None]))
    assert ddp.objective < objective_value(study.run(scenario, "MR-LQG", options=RunOptions(compile=False)),
                                           bound.problem.objective)


@pytest.mark.parametrize("shooting", ["single", "ddp"])
def test_a_looser_tolerance_stops_sooner_and_above_the_tighter_optimum(shooting):
    """The design key ``tolerance``: on 0.3 s of the Shen damper, 1e-3 of the objective stops in fewer iterations
    than the default, at an objective no lower than the default's and within 1 % of it (each solver's stopping
    rule: an iteration gaining less than that fraction)."""
    loop = ClosedLoop(SOSTHENE, dampers={"wheel": SHEN}, controller=Passive())
    time, road = iso_road(loop, 0.3)
    tight = solve_bound(loop, time, road, RIDE, options=BoundOptions(shooting=shooting))
    loose = solve_bound(loop, time, road, RIDE, options=BoundOptions(shooting=shooting, tolerance=1e-3))
    assert loose.iterations < tight.iterations
    assert tight.objective <= loose.objective * (1 + 1e-9)
    assert loose.objective == pytest.approx(tight.objective, rel=1e-2)
    study = load_study(ROOT / "designs/stutz2011.toml").with_values({"designs.bound.tolerance": 1e-6})
    assert study.designs["bound"].controller.options.tolerance == 1e-6


def test_single_shooting_on_the_exponential_step_finds_the_rk4_bound_on_the_stiff_half_car():
    """``solver_integrator = "exponential"``: seed 001's rigid half car (the stiff Lai & Liao dampers, RK4 at 10
    sub-steps), the design file's bound on 0.1 s of the paved road from MR-LQG's commands, solved by L-BFGS-B on
    the exponential step at one sub-step, scored on the evaluator's RK4: within 1e-5 of single shooting on the
    evaluator's own step (measured 1.3e-9 below it; on the 10-s record 1.7e-6 above, docs/controllers.md), a
    command sequence of its own (another model), and its solver-model objective not the true one. On CasADi's
    virtual machine."""
    study, scenario, loop, time, road, bound, warm, limits = half_car_bound(0.1)
    options = dataclasses.replace(bound.options, solver_integrator="rk4", solver_substeps=None, tolerance=1e-9,
                                  max_iterations=2000)
    rk4 = solve_bound(loop, time, road, bound.problem.objective, warm, limits=limits, options=options)
    exponential = solve_bound(loop, time, road, bound.problem.objective, warm, limits=limits,
                              options=dataclasses.replace(options, solver_integrator="exponential", solver_substeps=1))
    assert loop.substeps == 10
    assert exponential.objective == pytest.approx(rk4.objective, rel=1e-5)
    assert not np.array_equal(exponential.commands, rk4.commands)
    assert exponential.model_objective != exponential.objective
    assert np.all((exponential.commands >= limits[0][:, None]) & (exponential.commands <= limits[1][:, None]))


def test_a_bound_on_an_exponential_loop_solves_and_scores_on_its_step():
    # A loop on the exponential integrator (the Shen quarter car: one sub-step a sample, where RK4 takes five): the
    # bound's step is the loop's own (not RK4 at the exponential's sub-step, as it was), so its objective is the
    # evaluator's replay of its commands on the same loop, to rounding.
    loop = ClosedLoop(SOSTHENE, dampers={"wheel": SHEN}, controller=Passive(), integrator="exponential")
    assert loop.substeps == 1
    time, road = iso_road(loop, 0.3)
    found = solve_bound(loop, time, road, RIDE, options=BoundOptions(shooting="single"))
    again = ClosedLoop(SOSTHENE, dampers={"wheel": SHEN}, controller=Playback(found.commands),
                       integrator="exponential", substeps=1)
    assert found.objective == pytest.approx(objective_value(again.simulate(time, road), RIDE), rel=1e-9)
