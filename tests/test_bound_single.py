"""The clairvoyant bound by single shooting (``shooting = "single"``), the dampers' invariant state
ranges, and a design run on some scenarios only (``scenarios``): issue 12's rigid half car."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from mrcontrol.bound import (CHUNK, _advance, _sweep, _sweep_functions, _trajectory, bound_loop, objective_rows,
                             objective_value, solve_bound, state_limits)
from mrcontrol.closedloop import ClosedLoop
from mrcontrol.controllers import Passive
from mrcontrol.dampers import load_damper
from mrcontrol.designs import load_study, road_inputs
from mrcontrol.errors import UserError
from mrcontrol.params import ParameterError
from mrcontrol.roads import ISO8608Road
from mrcontrol.vehicles import load_vehicle

ROOT = Path(__file__).resolve().parents[1]
SOSTHENE = load_vehicle(ROOT / "models/sosthene2018_quarter.toml")
SHEN = load_damper(ROOT / "models/dampers/shen2005.toml")
LAI_LIAO = load_damper(ROOT / "models/dampers/lai_liao2002.toml")
STUTZ = ROOT / "designs/stutz2011.toml"
RIDE = {"body_acceleration": 1.0, "suspension_deflection": 1e4, "tyre_deflection": 1e5, "force": 1e-6}


def iso_road(loop, duration, seed=4):
    time = loop.time_grid(duration)
    return time, road_inputs(loop.vehicle, ISO8608Road("C"), time, 20.0, seed)


def test_the_adjoint_gradient_is_the_finite_difference_one():
    # 0.7 s at 1 kHz: two chunks, the second padded; central differences on the true cost, at commands
    # inside the range (where the cost is smooth in them), in both chunks and across their boundary
    loop = ClosedLoop(SOSTHENE, dampers={"wheel": SHEN}, controller=Passive())
    time, road = iso_road(loop, 0.7)
    _, table, _ = loop._inputs(time, road, None, 0)
    steps = len(time) - 1
    assert CHUNK < steps < 2 * CHUNK
    rows = objective_rows(loop.signal_names, set(loop.sites), RIDE)
    weights = np.array([w for _, w in rows]) / steps
    functions = _sweep_functions(loop, rows, 0.0, None, compile=False)
    commands = 1.25 + np.sin(np.arange(steps) / 7.0)[None, :]
    start = loop.initial_state()[: _advance(loop).size1_in(0)]
    cost, gradient = _sweep(functions, start, commands, table, loop.parameters(), weights)
    # the cost is the evaluator's: the recorded signals of the same run
    states = _trajectory(_advance(loop), start, commands, table, loop.parameters())
    _, signals = loop.equations()
    recorded = np.asarray(signals.map(steps)(states[:, :-1], commands, table[:, :-1],
                                             np.tile(loop.parameters()[:, None], steps)))
    assert cost == pytest.approx(sum(w * np.sum(recorded[r] ** 2) for r, w in rows) / steps, rel=1e-12)
    for k in (3, CHUNK - 1, CHUNK, steps - 2):
        step = 1e-6
        up, down = commands.copy(), commands.copy()
        up[0, k] += step
        down[0, k] -= step
        numeric = (_sweep(functions, start, up, table, loop.parameters(), weights)[0]
                   - _sweep(functions, start, down, table, loop.parameters(), weights)[0]) / (2 * step)
        assert gradient[0, k] == pytest.approx(numeric, rel=1e-4, abs=1e-9 * abs(cost)), k


def test_single_shooting_reaches_multiple_shootings_optimum_on_the_shen_damper():
    # two independent solvers of one problem: IPOPT with CasADi's exact Hessian on states and commands,
    # and L-BFGS-B on the commands alone (0.3 s, the hysteresis smoothed in both)
    loop = ClosedLoop(SOSTHENE, dampers={"wheel": SHEN}, controller=Passive())
    time, road = iso_road(loop, 0.3)
    multiple = solve_bound(loop, time, road, RIDE)
    single = solve_bound(loop, time, road, RIDE, shooting="single", max_iterations=2000)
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
    solution = solve_bound(loop, time, road, RIDE, shooting="single")
    assert np.all(solution.commands == 1.0)
    assert solution.objective == pytest.approx(objective_value(loop.simulate(time, road), RIDE), rel=1e-9)


def test_bouc_wen_states_stay_in_their_invariant_range():
    # Lai & Liao's damper driven hard from rest (3 m/s strokes, the paved road's, at 2 V and 0 V): the
    # hysteretic variable h approaches (A / (beta + gamma))^(1/n) and never passes it; psi stays in 0-2 V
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
    assert len(low) == _advance(loop).size1_in(0)
    assert np.all(np.isinf(low[:loop.plant.nstates]))
    assert np.all(np.isfinite(low[loop.plant.nstates:]) == [np.isfinite(a) for a, _ in SHEN.state_limits()])


@pytest.fixture(scope="module")
def stutz_short():
    return load_study(STUTZ).with_overrides(duration=0.1)


def test_the_half_car_bound_agrees_from_three_warm_starts(stutz_short):
    # seed 001's rigid half car, 0.1 s: MR-LQG, MR-VSC and the lowest command reach one optimum
    scenario = stutz_short.scenarios["paved_rigid"]
    loop = bound_loop(stutz_short, "bound", scenario.model)
    time, road, _ = stutz_short.inputs(scenario, loop)
    objective = stutz_short.designs["bound"].controller.objective
    costs = []
    for warm in ("MR-LQG", "MR-VSC", None):
        commands = None if warm is None else np.vstack(
            [stutz_short.run(scenario, warm)[loop.vehicle.signal(site, "command")] for site in loop.sites])
        costs.append(solve_bound(loop, time, road, objective, commands, shooting="single", command_hold=5,
                                 max_iterations=1000).objective)
    assert max(costs) <= 1.01 * min(costs)


def test_no_causal_mr_design_of_stutz2011_beats_its_bound(stutz_short):
    # the MR designs and passive (the active LQG and VSC can push: an MR bound does not bound them) on the
    # bound's objective (the LQG cost, Eq. 46): 0.1 s of the paved road,
    # and 0.8 s of the bump (it reaches the front wheel at 0.5 s)
    objective = stutz_short.designs["bound"].controller.objective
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
    from mrcontrol.cli import main

    text = STUTZ.read_text().replace('"../models/', f'"{ROOT}/models/')
    assert old in text
    path = tmp_path / "study.toml"
    path.write_text(text.replace(old, new, 1))
    assert main(["simulate", str(path), "--duration", "0.01"]) == 2
    error = capsys.readouterr().err
    assert words in error and len(error.strip().splitlines()) == 1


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
        solve_bound(loop, time, road, RIDE, periodic=True, shooting="single")


def test_a_bound_asked_again_is_read_back(monkeypatch, tmp_path):
    # the design-file path (Study.run) keeps each solution in the cache folder under a digest of what it
    # follows from: the same bound again is not solved; another road (seed) is; a corrupt entry is solved again
    from mrcontrol import bound

    monkeypatch.setenv("MRCONTROL_CACHE_DIR", str(tmp_path))
    solved = []
    original = bound.solve_bound

    def counting(*args, **kwargs):
        solved.append(1)
        return original(*args, **kwargs)

    monkeypatch.setattr(bound, "solve_bound", counting)
    study = load_study(ROOT / "designs/savaresi2010.toml").with_overrides(duration=0.2, compile=False)
    scenario = study.scenarios["iso_c_20"]
    first = study.run(scenario, "clairvoyant")
    again = study.run(scenario, "clairvoyant")
    assert len(solved) == 1
    assert np.array_equal(first["command"], again["command"])
    entries = sorted(tmp_path.glob("bound-*.npz"))
    assert len(entries) == 1
    study.run(dataclasses.replace(scenario, seed=scenario.seed + 1), "clairvoyant")
    assert len(solved) == 2 and len(list(tmp_path.glob("bound-*.npz"))) == 2
    entries[0].write_bytes(b"truncated")
    assert np.array_equal(study.run(scenario, "clairvoyant")["command"], first["command"])
    assert len(solved) == 3
