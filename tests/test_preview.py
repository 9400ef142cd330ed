"""Preview control (``controller = "preview"``, mrcontrol/bound/preview.py; issue 24 item 5) against independent
references: with an unlimited actuator, a quadratic cost, the Riccati terminal cost and a previewed road of zeros
the law is the LQR of the same weights (python-control's ``dlqr`` on the step's linearisation); a preview of the
whole record is the clairvoyant bound; more preview never does worse on the objective it minimises; the preview
sensor's noise; the design file's keys."""

from __future__ import annotations

from pathlib import Path

import casadi as ca
import control
import numpy as np
import pytest

from mrcontrol.bound import BoundOptions, objective_rows, solve_bound
from mrcontrol.bound.common import step_function, trajectory
from mrcontrol.bound.preview import preview_steps, previewed_road, solve_preview
from mrcontrol.closedloop import ClosedLoop
from mrcontrol.controllers import Passive
from mrcontrol.dampers import load_damper
from mrcontrol.errors import UserError
from mrcontrol.roads import ISO8608Road
from mrcontrol.study import road_inputs
from mrcontrol.vehicles import load_vehicle

ROOT = Path(__file__).resolve().parents[1]
SOSTHENE = load_vehicle(ROOT / "models/sosthene2018_quarter.toml")
SHEN = load_damper(ROOT / "models/dampers/shen2005.toml")
RIDE = {"body_acceleration": 1.0, "suspension_deflection": 1e4, "tyre_deflection": 1e5, "force": 1e-6}
DDP = BoundOptions(shooting="ddp")


def active_loop():
    return ClosedLoop(SOSTHENE, actuators=("wheel",), controller=Passive(), force_map="active")


def mr_loop():
    return ClosedLoop(SOSTHENE, dampers={"wheel": SHEN}, controller=Passive())


def iso_road(loop, duration, seed=4):
    time = loop.time_grid(duration)
    return time, road_inputs(loop.vehicle, ISO8608Road("C"), time, 20.0, seed)


def lqr_gain(loop, objective):
    """python-control's ``dlqr`` on the evaluator's step linearised at rest (it is linear: an ideal actuator on a
    linear car), the weights those of the sampled cost ``sum_k r_k' r_k``, ``r = sqrt(w) (C x + D u)``."""
    rates, signals = loop.equations()
    n, m, q = rates.size1_in(0), rates.size1_in(1), rates.size1_in(2)
    p = loop.parameters()
    x, u, rest = ca.SX.sym("x", n), ca.SX.sym("u", m), np.zeros(q)
    rows = objective_rows(loop.signal_names, set(loop.sites), objective)
    recorded = signals(x, u, rest, p)
    residual = ca.vertcat(*[np.sqrt(w) * recorded[row] for row, w in rows])
    jac = ca.Function("linearised", [x, u], [ca.jacobian(loop.advance(x, u, rest, rest, p), x),
                                      ca.jacobian(loop.advance(x, u, rest, rest, p), u),
                                      ca.jacobian(residual, x), ca.jacobian(residual, u)])
    a, b, c, d = (np.asarray(j) for j in jac(np.zeros(n), np.zeros(m)))
    gain, _, _ = control.dlqr(a, b, c.T @ c, d.T @ d, c.T @ d)
    return np.asarray(gain)


def test_preview_with_riccati_terminal_cost_and_no_road_ahead_is_the_lqr():
    """An unlimited ideal actuator (the car and its step are linear), a quadratic cost, the Riccati terminal cost and a
    preview that reads zeros: every command equals the LQR's ``-K x_k`` on the true state (a bump the preview does
    not see moves it), within 1e-8 of the largest command."""
    loop = active_loop()
    time = loop.time_grid(0.15)
    bump = {"road": np.where(time > 0.01, 0.02, 0.0)}
    run = solve_preview(loop, time, bump, RIDE, 0.02, previewed={}, limits=(-np.inf, np.inf), options=DDP,
                        terminal=True)
    _, table, _ = loop.input_table(time, bump, None, 0)
    start = loop.initial_state()[:loop.equations()[0].size1_in(0)]
    states = trajectory(step_function(loop), start, run.commands, table, loop.parameters())
    gain = lqr_gain(loop, RIDE)
    expected = -(gain @ states[:, :-1])
    scale = np.abs(expected).max()
    assert scale > 10.0   # the bump moves the car: a test of the gain, not of zeros
    assert np.abs(run.commands - expected).max() <= 1e-8 * scale


def test_a_preview_of_the_whole_record_is_the_clairvoyant_bound():
    """Preview of at least the record's length, no noise: the first solve is the bound's problem and every later one
    starts at its optimum; the run's objective equals the bound's (box-constrained iLQR, the same limits and warm
    start) within 1e-4 relative, on the Shen damper's clipped range."""
    loop = mr_loop()
    time, road = iso_road(loop, 0.08)
    bound = solve_bound(loop, time, road, RIDE, options=DDP)
    run = solve_preview(loop, time, road, RIDE, 0.1, options=DDP)
    assert abs(run.objective - bound.objective) <= 1e-4 * bound.objective
    low, high = loop.command_limits()
    assert np.all(run.commands >= low[:, None] - 1e-12) and np.all(run.commands <= high[:, None] + 1e-12)


def test_preview_buys_objective_and_noise_costs_it():
    """On 0.4 s of the Shen damper: 0.1 s of road ahead does better than one sample ahead and no better than the
    bound (clairvoyance over the whole record); a preview sensor's 5 mm of noise costs some of what preview bought.
    (Preview without a terminal cost is not monotonic in its length: docs/controllers.md measures the curve.)"""
    loop = mr_loop()
    time, road = iso_road(loop, 0.4, seed=2)
    bound = solve_bound(loop, time, road, RIDE, options=DDP)
    blind = solve_preview(loop, time, road, RIDE, 0.0, options=DDP)
    ahead = solve_preview(loop, time, road, RIDE, 0.1, options=DDP)
    noisy = solve_preview(loop, time, road, RIDE, 0.1, options=DDP,
                          previewed=previewed_road(loop, time, road, 0.005, 20.0, 1))
    assert bound.objective <= ahead.objective < blind.objective
    assert noisy.objective > ahead.objective


def test_previewed_road_delays_the_front_reading_to_the_rear():
    """On a half car the rear's reading is the front's delayed by wheelbase / speed (the evaluator's delay of the rear
    road); without noise it is the road itself."""
    vehicle = load_vehicle(ROOT / "models/stutz2011_rigid.toml")
    loop = ClosedLoop(vehicle, actuators=("front", "rear"), controller=Passive(), force_map="active")
    time = loop.time_grid(0.5)
    zero = {name: np.zeros(len(time)) for name in loop.disturbances}
    seen = previewed_road(loop, time, zero, 0.003, 20.0, 7)
    front, rear = seen["front_road"], seen["rear_road"]
    corners = {c.name: c for c in vehicle.parameters.corners}
    delay = int(round((corners["front"].x - corners["rear"].x) / 20.0 / loop.sample_time))
    assert 0.0025 < np.std(front) < 0.0035
    assert np.allclose(rear[delay + 1:], front[1:len(time) - delay], atol=1e-12)
    assert previewed_road(loop, time, zero, 0.0, 20.0, 7) == zero


def test_preview_refuses_another_solver():
    loop = active_loop()
    time = loop.time_grid(0.01)
    with pytest.raises(UserError, match="shooting = 'ddp'"):
        solve_preview(loop, time, {}, RIDE, 0.01, options=BoundOptions(shooting="single"))
    assert preview_steps(0.0004, 0.001) == 1


def preview_file(tmp_path, extra=""):
    """A quarter car design file with a passive baseline, the MR bound and a preview design of 50 ms."""
    path = tmp_path / "preview.toml"
    path.write_text(f'''model = "{ROOT / 'models/sosthene2018_quarter.toml'}"
sample_rate = 1000.0

[dampers]
wheel = "{ROOT / 'models/dampers/shen2005.toml'}"

[designs.passive]
controller = "passive"
actuation = "passive"

[designs.bound_mr]
controller = "clairvoyant"
actuation = "mr"
objective = {{ body_acceleration = 1.0, suspension_deflection = 1e4, tyre_deflection = 1e5, force = 1e-6 }}
shooting = "single"

[designs.preview]
controller = "preview"
actuation = "mr"
objective = {{ body_acceleration = 1.0, suspension_deflection = 1e4, tyre_deflection = 1e5, force = 1e-6 }}
preview = 0.05
{extra}

[scenarios.iso_c_20]
road = {{ kind = "iso8608", class = "C", resolution = 64 }}
speed = 20.0
duration = 0.3
seed = 1

[scoring]
signals = ["body_acceleration", "suspension_deflection", "tyre_deflection"]
baseline = "passive"
''')
    return path


def test_a_preview_design_runs_in_a_study_and_gets_its_achieved_fraction(tmp_path):
    """``controller = "preview"`` in a design file: run by its runner, replayed through the evaluator (its response's
    objective is the receding horizon's own), measured against the MR bound; not a law that exports."""
    from mrcontrol.bound import objective_value as value_of
    from mrcontrol.export.law import exported_law
    from mrcontrol.study import load_study

    study = load_study(preview_file(tmp_path, "preview_noise = 0.001"))
    responses: dict = {}
    result = study.evaluate(responses=responses).scenarios[0]
    entry = {design.name: design for design in result.designs}["preview"]
    assert entry.bound is not None and entry.bound.bound == "bound_mr"
    assert entry.bound.achieved_fraction is not None and entry.bound.achieved_fraction < 1.0
    scenario = study.scenarios["iso_c_20"]
    from mrcontrol.study.runners import BOUND

    loop = BOUND.loop(study, "preview")
    time, road, _ = study.inputs(scenario, loop)
    direct = solve_preview(loop, time, road, RIDE, 0.05, options=DDP,
                           previewed=previewed_road(loop, time, road, 0.001, 20.0, 1))
    assert abs(value_of(responses[("iso_c_20", "preview")], RIDE) - direct.objective) <= 1e-9 * direct.objective
    with pytest.raises(UserError, match="is a preview law, not a causal law"):
        exported_law(study, "preview")


@pytest.mark.parametrize(("extra", "message"), [
    ('shooting = "single"', "no such key in a preview design"),
    ('terminal = "lqr"', "terminal"),
    ("preview_noise = -0.1", "preview_noise"),
])
def test_a_bad_preview_table_is_refused_naming_its_key(tmp_path, extra, message):
    from mrcontrol.study import load_study

    with pytest.raises(UserError, match=message):
        load_study(preview_file(tmp_path, extra))


def test_a_bound_on_a_longer_record_says_how_long_before_it_solves(tmp_path, monkeypatch, capsys):
    """Issue 24 item 3: the file's own record solved (its solution kept), the same bound over twice the record says
    that it is twice the file's and how long the file's took; without a kept solution, the ratio alone; nothing on
    the file's own record."""
    from mrcontrol.study import load_study

    monkeypatch.setenv("MRCONTROL_CACHE_DIR", str(tmp_path / "cache"))
    study = load_study(preview_file(tmp_path)).only(["passive", "bound_mr"])
    scenario = study.scenarios["iso_c_20"]
    study.run(scenario, "bound_mr")
    assert "times the file's" not in capsys.readouterr().err
    longer = study.with_overrides(duration=0.6)
    longer.run(longer.scenarios["iso_c_20"], "bound_mr")
    said = capsys.readouterr().err
    assert "the clairvoyant bound over 0.6 s, 2 times the file's 0.3 s: the file's own took" in said
    assert "--design NAME" in said
    other = load_study(preview_file(tmp_path, "")).with_overrides(duration=0.9)
    monkeypatch.setenv("MRCONTROL_CACHE_DIR", str(tmp_path / "empty"))
    from mrcontrol.study.runners import BOUND

    loop = BOUND.loop(other, "bound_mr")
    note = BOUND.longer_record(other, other.scenarios["iso_c_20"], "bound_mr", loop,
                               BOUND.limits(other, "bound_mr", loop), False)
    assert note is not None and "expect about 3 times the solve of the file's own record" in note
