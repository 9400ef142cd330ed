"""Damper models, inverse models, parameter files and the ``mrcontrol damper`` command.

Reference values cite their source. The modified Bouc-Wen references are integrated
here with scipy from the equations of docs/papers.md (seed 001 Eqs. 51-55, docs/papers.md#seed-001;
seed 002 Eqs. 4-7, docs/papers.md#seed-002), written in numpy independently of the CasADi models.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import casadi
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from mrcontrol.cli import damper as damper_command
from mrcontrol.dampers import (CommandLag, MRFluidValve, PassiveDamper, load_damper, steady_cycle,
                               steps_per_period)
from mrcontrol.errors import UserError
from mrcontrol.params import ParameterError

FOLDER = Path(__file__).resolve().parents[1] / "models" / "dampers"
FILES = sorted(FOLDER.glob("*.toml"))
#: the files whose force is monotone between the command's grid points, where the generic inverse is exact; the
#: grey box's residual can dip between them (tests/test_grey_box.py checks its inverse on its own terms)
MONOTONE = [path for path in FILES if path.stem != "dyke_grey_box"]

# Seed 001 Table 2 (Lai & Liao 2002), SI, with the 0.2 force scale of seed 001.
LAI_LIAO = dict(c1a=14649.0, c1b=34622.0, c0a=784.0, c0b=1803.0, k1=840.0, k0=3610.0, alpha_a=12441.0,
                alpha_b=38430.0, gamma=136320.0, beta=2059020.0, A=58.0, n=2.0, f0=20.6, x0=0.0,
                tau=1 / 190, scale=0.2)
# Seed 002 Table 1 (Shen et al. 2005) in SI, with the c0 erratum of docs/papers.md#seed-002 (1333 N s/m).
SHEN = dict(c1a=8168.0, c1b=2725.0, c0a=1333.0, c0b=0.0, k1=134.0, k0=10.72, alpha_a=0.0, alpha_b=1723.0,
            gamma=7e4, beta=7e4, A=300.0, n=2.0, f0=0.0, x0=0.1149, tau=None, scale=1.0)


def reference_modified_bouc_wen(p, amplitude, frequency, command, periods):
    """Force samples of the last period, from a tight scipy integration of the equations of docs/papers.md."""
    omega = 2 * np.pi * frequency

    def evaluate(t, s):
        x, xdot = amplitude * np.sin(omega * t), amplitude * omega * np.cos(omega * t)
        field = s[2] if p["tau"] else command
        c0, c1 = p["c0a"] + p["c0b"] * field, p["c1a"] + p["c1b"] * field
        alpha = p["alpha_a"] + p["alpha_b"] * field
        ydot = (alpha * s[1] + c0 * xdot + p["k0"] * (x - s[0])) / (c0 + c1)
        r = xdot - ydot
        hdot = (-p["gamma"] * abs(r) * s[1] * abs(s[1]) ** (p["n"] - 1) - p["beta"] * r * abs(s[1]) ** p["n"]
                + p["A"] * r)
        rates = [ydot, hdot] + ([(command - s[2]) / p["tau"]] if p["tau"] else [])
        return np.array(rates), p["scale"] * (c1 * ydot + p["k1"] * (x - p["x0"]) + p["f0"])

    solution = solve_ivp(lambda t, s: evaluate(t, s)[0], (0, periods / frequency), np.zeros(3 if p["tau"] else 2),
                         method="DOP853", rtol=1e-9, atol=1e-12, dense_output=True)
    return lambda times: np.array([evaluate(t, solution.sol(t))[1] for t in times])


@pytest.mark.parametrize("file, p, frequency, command", [
    ("lai_liao2002.toml", LAI_LIAO, 2.0, 0.0),    # seed 001 Fig. 5: 10 mm at 2 Hz
    ("lai_liao2002.toml", LAI_LIAO, 2.0, 2.0),
    ("shen2005.toml", SHEN, 5.0, 1.0),            # seed 002 Figs. 6-8: 10 mm at 5 Hz
    ("shen2005.toml", SHEN, 5.0, 2.5),
])
def test_modified_bouc_wen_loops_match_tight_scipy_integration(file, p, frequency, command):
    damper = load_damper(FOLDER / file)
    periods = 3
    cycle = steady_cycle(damper, 0.01, frequency, command, min_periods=periods, max_periods=periods)
    reference = reference_modified_bouc_wen(p, 0.01, frequency, command, periods)(
        (periods - 1) / frequency + cycle.time)
    # RK4 at the sub-step of fastest_rate agrees to ~1e-5 of the peak; allow 1e-4.
    assert np.max(np.abs(cycle.force - reference)) <= 1e-4 * np.max(np.abs(reference))


def test_rk4_step_converges_when_halved():
    damper = load_damper(FOLDER / "lai_liao2002.toml")
    steps = steps_per_period(damper, 0.01, 2.0)
    coarse = steady_cycle(damper, 0.01, 2.0, 2.0, min_periods=2, max_periods=2, steps=steps)
    fine = steady_cycle(damper, 0.01, 2.0, 2.0, min_periods=2, max_periods=2, steps=2 * steps)
    assert np.max(np.abs(coarse.force - fine.force[::2])) <= 1e-5 * np.max(np.abs(fine.force))


def test_shen_damper_gives_about_600_newton_at_2_5_ampere():
    # Seed 002 Sec. 3: "maximum damping force of 600 N" at 2.5 A (10 mm, 5 Hz loops of Figs. 6-8).
    # Measured: force range -583 .. +552 N (the -15.4 N accumulator force shifts it), peak |F| = 583 N.
    # The figure is read off a plot and the paper's stroke during its road test is not stated: 10 %.
    cycle = steady_cycle(load_damper(FOLDER / "shen2005.toml"), 0.01, 5.0, 2.5)
    assert max(cycle.force_max, -cycle.force_min) == pytest.approx(600.0, rel=0.10)


def test_static_forces():
    # Shen: k1 (0 - x0) = -134 N/m * 0.1149 m (seed 002 Table 1); Lai & Liao: 0.2 * f0 = 0.2 * 20.6 N.
    assert load_damper(FOLDER / "shen2005.toml").static_force() == pytest.approx(-134.0 * 0.1149)
    assert load_damper(FOLDER / "lai_liao2002.toml").static_force() == pytest.approx(0.2 * 20.6)


def _commands(damper, count=3):
    low, high = damper.command_range
    return np.linspace(low, high, count)


@pytest.mark.parametrize("file", FILES, ids=lambda path: path.stem)
def test_energy_per_cycle_is_nonnegative_and_peak_grows_with_command(file):
    damper = load_damper(file)
    cycles = [steady_cycle(damper, 0.01, 2.0, command) for command in _commands(damper)]
    assert all(cycle.energy_per_cycle >= 0 for cycle in cycles)
    peaks = [cycle.force_max - cycle.force_min for cycle in cycles]
    energies = [cycle.energy_per_cycle for cycle in cycles]
    assert np.all(np.diff(peaks) > 0) and np.all(np.diff(energies) > 0)


def test_passive_damper_loop_is_the_ellipse():
    # Energy per cycle of F = c v under x = X sin(w t): pi c w X^2.
    cycle = steady_cycle(PassiveDamper(coefficient=1560.0), 0.02, 1.5, 0.0)
    assert cycle.energy_per_cycle == pytest.approx(math.pi * 1560.0 * 2 * math.pi * 1.5 * 0.02 ** 2, rel=1e-9)
    assert cycle.force_max == pytest.approx(1560.0 * 2 * math.pi * 1.5 * 0.02, rel=1e-4)


@pytest.mark.parametrize("file", FILES, ids=lambda path: path.stem)
def test_command_is_saturated_and_models_build_on_mx(file):
    damper = load_damper(file)
    low, high = damper.command_range
    function = damper.function()
    state = damper.initial_state() + 1e-3
    assert float(function(state, 0.004, 0.2, high + 5)[1]) == pytest.approx(float(function(state, 0.004, 0.2, high)[1]))
    assert float(function(state, 0.004, 0.2, low - 5)[1]) == pytest.approx(float(function(state, 0.004, 0.2, low)[1]))
    symbols = [casadi.MX.sym("state", len(damper.state_names)), casadi.MX.sym("x"), casadi.MX.sym("v"),
               casadi.MX.sym("u")]
    rate, force = damper.equations(*symbols)
    on_mx = casadi.Function("on_mx", symbols, [casadi.vec(rate), force])
    assert float(on_mx(state, 0.004, 0.2, high)[1]) == pytest.approx(float(function(state, 0.004, 0.2, high)[1]))


def _random_operating_points(damper, rng, count=60):
    low, high = damper.command_range
    for _ in range(count):
        state = damper.initial_state() + rng.normal(size=len(damper.state_names)) * 0.003
        if isinstance(damper, CommandLag):
            state[-1] = rng.uniform(low, high)
        yield state, rng.uniform(-0.02, 0.02), rng.uniform(-0.3, 0.3)


@pytest.mark.parametrize("file", MONOTONE, ids=lambda path: path.stem)
def test_inverse_model_round_trips(file):
    damper = load_damper(file)
    inverse, function = damper.inverse_model(), damper.function()
    low, high = damper.command_range
    grid = np.linspace(low, high, 401)
    rng = np.random.default_rng(3)
    def force(state, stroke, velocity, command):
        # the force once the command has taken effect (for the lagged model: psi = command)
        at = np.array(state, dtype=float)
        if isinstance(damper, CommandLag):
            at[-1] = command
        return float(function(at, stroke, velocity, command)[1])

    for state, stroke, velocity in _random_operating_points(damper, rng):
        reachable = [force(state, stroke, velocity, command) for command in grid]
        for desired in (rng.uniform(min(reachable), max(reachable)), max(reachable) + 300.0, min(reachable) - 300.0):
            command = float(inverse(state, stroke, velocity, desired))
            assert low <= command <= high
            nearest = min(reachable, key=lambda value: abs(value - desired))
            assert abs(force(state, stroke, velocity, command) - desired) <= abs(nearest - desired) + 1e-6 * (
                1 + abs(desired))


def test_inverse_model_of_the_lagged_damper_reaches_psi_in_one_sample():
    damper = load_damper(FOLDER / "lai_liao2002.toml")
    sample_time = 1e-2
    state = np.array([0.0, 0.002, 0.5])
    steady, one_sample = damper.inverse_model(), damper.inverse_model(sample_time)
    wanted_psi = float(steady(state, 0.0, 0.05, 60.0))
    command = float(one_sample(state, 0.0, 0.05, 60.0))
    # tau psidot + psi = V with V held for one sample (seed 001 Eq. 55)
    psi_after = command + (state[2] - command) * math.exp(-sample_time * 190.0)
    assert 0.0 < wanted_psi < 2.0 and 0.0 <= command <= 2.0
    assert psi_after == pytest.approx(wanted_psi, abs=1e-9)


def test_inverse_model_embeds_in_an_mx_graph():
    damper = load_damper(FOLDER / "shen2005.toml")
    inverse = damper.inverse_model()
    symbols = [casadi.MX.sym("state", 2), casadi.MX.sym("x"), casadi.MX.sym("v"), casadi.MX.sym("f")]
    graph = casadi.Function("graph", symbols,
                            [damper.equations(symbols[0], symbols[1], symbols[2], inverse(*symbols))[1]])
    assert float(graph([0.0, 0.01], 0.0, 0.1, 120.0)) == pytest.approx(120.0)   # reachable: 99..147 N


def test_fastest_rate():
    # The Lai & Liao Bouc-Wen variable is fast, of order 1e4 1/s at 1 m/s (docs/dampers.md, "Choosing an RK4 sub-step":
    # 2.2e4 1/s at 0.1 m and 1 m/s);
    # the driver lag alone is 190 1/s (seed 001 Table 2).
    assert 1e3 < load_damper(FOLDER / "lai_liao2002.toml").fastest_rate() < 1e5
    assert load_damper(FOLDER / "lai_liao2002.toml").fastest_rate(0.01, 1e-6) >= 190.0 - 1e-6
    assert PassiveDamper(coefficient=1.0).fastest_rate() == 0.0


def test_mount_yield_force_spans_the_reported_range():
    # Seed 000 Fig. 8: mount forces within about +-2500 N; chosen geometry (models/dampers/mr_mount_mrf122eg.toml).
    valve = load_damper(FOLDER / "mr_mount_mrf122eg.toml")
    assert isinstance(valve, MRFluidValve)
    forces = [float(valve.yield_force(current)) for current in (0.0, 0.5, 1.0, 2.0, 3.0)]
    assert forces[0] == 0.0 and 200.0 < forces[1] < 1000.0 and 2000.0 < forces[-1] < 3000.0
    assert np.all(np.diff(forces) > 0)
    assert float(valve.field_strength(3.0)) == pytest.approx(160 * 3.0 / (2 * 0.001))   # H = N I / (2 h)


# -- parameter files -----------------------------------------------------------------------------------------
SHEN_TEXT = (FOLDER / "shen2005.toml").read_text()


@pytest.mark.parametrize("edit, key", [
    (lambda text: text.replace("A = 300.0", "A = 300.0\nB = 1.0"), "'B'"),                      # unknown key
    (lambda text: text.replace("A = 300.0 ", "# A removed "), "'A'"),                          # missing key
    (lambda text: text.replace("A = 300.0", 'A = "300"'), "'A'"),                              # wrong type
    (lambda text: text.replace("A = 300.0", "A = -300.0"), "'A'"),                             # non-positive
    (lambda text: text.replace("command_max = 2.5", "command_max = 0.0"), "'command_max'"),
    (lambda text: text.replace("n = 2.0", "n = 0.5"), "'n'"),
    (lambda text: text.replace('"modified_bouc_wen_current"', '"spring"'), "'model'"),
    (lambda text: text.replace('unit = "N s/mm" }', 'unit = "furlong" }'), "'c1a'"),
])
def test_loading_errors_name_file_and_key(tmp_path, edit, key):
    path = tmp_path / "bad.toml"
    path.write_text(edit(SHEN_TEXT))
    with pytest.raises(ParameterError) as raised:
        load_damper(path)
    assert str(path) in str(raised.value) and key in str(raised.value)


def test_loading_rejects_a_non_monotone_yield_table(tmp_path):
    path = tmp_path / "mount.toml"
    text = (FOLDER / "mr_mount_mrf122eg.toml").read_text()
    path.write_text(text.replace("25e3, 28e3, 30e3]", "25e3, 20e3, 30e3]"))
    with pytest.raises(ParameterError, match="yield_stress_points"):
        load_damper(path)


def test_loading_a_missing_file():
    with pytest.raises(ParameterError, match="no such file"):
        load_damper(FOLDER / "no_such_damper.toml")


# -- the command line ----------------------------------------------------------------------------------------
def run_command(argv):
    parser = argparse.ArgumentParser()
    damper_command.add_parser(parser.add_subparsers())
    args = parser.parse_args(["damper", *argv])
    return args.run(args)


def test_cli_json_keys_and_order(capsys):
    status = run_command([str(FOLDER / "shen2005.toml"), "--amplitude", "0.01", "--frequency", "5",
                          "--command", "2.5", "--command", "0", "--command", "1", "--json"])
    results = json.loads(capsys.readouterr().out)
    assert status == 0 and list(results) == ["results"]
    assert [row["command"] for row in results["results"]] == [2.5, 0.0, 1.0]
    for row in results["results"]:
        assert list(row)[:4] == ["command", "force_max", "force_min", "energy_per_cycle"]
    assert results["results"][0]["force_max"] > results["results"][2]["force_max"] > results["results"][1]["force_max"]


def test_cli_table_and_plot(tmp_path, capsys):
    plot = tmp_path / "loops.png"
    run_command([str(FOLDER / "lai_liao2002.toml"), "--amplitude", "0.01", "--frequency", "2",
                 "--command", "0", "--command", "2", "--plot", str(plot)])
    out = capsys.readouterr().out
    assert "voltage [V]" in out and "energy/cycle" in out
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("argv, message", [
    (["--amplitude", "0", "--frequency", "5"], "--amplitude"),
    (["--amplitude", "0.01", "--frequency", "-5"], "--frequency"),
    (["--amplitude", "0.01", "--frequency", "5", "--command", "3"], "0..2.5 A"),
])
def test_cli_bad_input_is_a_user_error(argv, message):
    with pytest.raises(UserError, match=message):
        run_command([str(FOLDER / "shen2005.toml"), *argv])


def test_cli_missing_file_is_a_user_error(tmp_path):
    with pytest.raises(UserError, match="no such file"):
        run_command([str(tmp_path / "none.toml"), "--amplitude", "0.01", "--frequency", "5"])
