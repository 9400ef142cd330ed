"""The grey-box damper (mrcontrol.dampers.ResidualNetwork) and its fit (mrcontrol.identify.residual, `identify
--residual`).

References: the network's force written out in numpy from its definition (docs/dampers.md); records simulated
with a known physical model plus a known residual, so that the fit's floor is the noise added (1 % of the
force's spread, as tests/test_identify.py's records).
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
import json
from pathlib import Path

import numpy as np
import pytest

from mrcontrol import identify
from mrcontrol.cli import main
from mrcontrol.dampers import CommandLag, ResidualNetwork, load_damper
from mrcontrol.errors import UserError
from mrcontrol.params import ParameterError
from mrcontrol.study import RunOptions, load_study

ROOT = Path(__file__).resolve().parents[1]
RATE = 2000.0


def network_force(network: ResidualNetwork, features: np.ndarray) -> np.ndarray:
    """The residual from its definition: inputs held in range, standardised, one tanh layer, scaled."""
    held = np.clip(features, network.input_low, network.input_high)
    standard = (held - np.array(network.input_mean)) / np.array(network.input_scale)
    weights = np.reshape(network.hidden_weights, (len(network.hidden_bias), len(network.inputs)))
    units = np.tanh(standard @ weights.T + np.array(network.hidden_bias))
    return network.output_scale * (units @ np.array(network.output_weights) + network.output_bias)


def random_network(inner, inputs, hidden, seed, low, high) -> ResidualNetwork:
    generator = np.random.default_rng(seed)
    count = len(inputs)
    return ResidualNetwork(inner=inner, inputs=inputs, input_mean=tuple(generator.normal(0, 0.1, count) * 0),
                           input_scale=tuple((np.array(high) - np.array(low)) / 4), input_low=tuple(low),
                           input_high=tuple(high), hidden_weights=tuple(generator.normal(0, 1, hidden * count)),
                           hidden_bias=tuple(generator.normal(0, 0.3, hidden)),
                           output_weights=tuple(generator.normal(0, 1, hidden)), output_bias=0.1, output_scale=80.0)


def test_the_grey_box_force_is_the_physical_one_plus_the_network_written_out():
    """Spencer et al.'s damper behind its lag, a 5-unit network of all five inputs: at random states, strokes,
    velocities and commands (some beyond the fitted range) the force is the physical model's plus the network's."""
    spencer = load_damper("spencer1997")
    inputs = ("stroke", "velocity", "command", "y", "h")
    low, high = (-0.01, -0.2, 0.0, -0.01, -0.01), (0.01, 0.2, 2.25, 0.01, 0.01)
    network = random_network(spencer.inner, inputs, 5, 1, low, high)
    grey = dataclasses.replace(spencer, inner=network)
    generator = np.random.default_rng(2)
    function, physical = grey.function(), spencer.function()
    for _ in range(20):
        state = generator.uniform(-0.02, 0.02, 3)
        state[2] = generator.uniform(0, 2.25)               # psi, the lagged command the network reads
        stroke, velocity, command = generator.uniform(-0.02, 0.02), generator.uniform(-0.4, 0.4), 1.0
        rate, force = function(state, stroke, velocity, command)
        physical_rate, physical_force = physical(state, stroke, velocity, command)
        features = np.array([[stroke, velocity, state[2], state[0], state[1]]])
        assert float(force) - float(physical_force) == pytest.approx(network_force(network, features)[0], abs=1e-9)
        np.testing.assert_array_equal(np.asarray(rate), np.asarray(physical_rate))   # no dynamics of its own
    assert abs(float(function(np.zeros(3), 0.0, 5.0, 0.0)[1] - physical(np.zeros(3), 0.0, 5.0, 0.0)[1])) \
        <= network.residual_bound()


def synthetic_record(damper, seed: int, duration: float = 4.0) -> tuple[identify.Record, np.ndarray]:
    """Band-limited white-noise stroke (40 sines 0.5-15 Hz, 1.5 mm rms), the command stepping 0/1/2 every 0.25 s,
    the force of ``damper`` with 1 % noise; returns the record and the noise."""
    generator = np.random.default_rng(seed)
    time = np.arange(int(duration * RATE)) / RATE
    frequencies = np.linspace(0.5, 15.0, 40)
    phases = generator.uniform(0, 2 * np.pi, len(frequencies))
    amplitude = 0.0015 / np.sqrt(len(frequencies) / 2)
    angles = 2 * np.pi * np.outer(time, frequencies) + phases
    displacement = amplitude * np.sin(angles).sum(axis=1)
    velocity = (amplitude * 2 * np.pi * frequencies * np.cos(angles)).sum(axis=1)
    command = generator.choice([0.0, 1.0, 2.0], int(duration / 0.25) + 1)[(time / 0.25).astype(int)]
    clean = identify.Record("rig.csv", time, displacement, velocity, command, np.zeros_like(time))
    force = identify.simulate(damper, clean)
    noise = 0.01 * np.std(force) * generator.standard_normal(len(force))
    return dataclasses.replace(clean, force=force + noise), noise


def test_a_residual_fitted_on_a_known_model_reaches_the_noise_floor():
    """Records of the Bingham damper plus a 3-unit residual of stroke, velocity and command; the residual fitted
    to the plain Bingham model's error brings the held-out rms error to the noise's (from 10 times it)."""
    bingham = load_damper("spencer1997_bingham")
    truth = random_network(bingham, ("stroke", "velocity", "command"), 3, 4, (-0.004, -0.06, 0.0),
                           (0.004, 0.06, 2.0))
    record, noise = synthetic_record(truth, 5)
    fitted, scored = identify.holdout_masks([record], 0.3)
    fit = identify.fit_residual(bingham, [record], fitted, hidden=6)
    assert isinstance(fit.damper, ResidualNetwork) and fit.inputs == ("stroke", "velocity", "command")
    before = identify.simulate(bingham, record)[scored[0]] - record.force[scored[0]]
    after = identify.simulate(fit.damper, record)[scored[0]] - record.force[scored[0]]
    floor = float(np.sqrt(np.mean(noise[scored[0]] ** 2)))
    assert np.sqrt(np.mean(before**2)) > 10 * floor
    assert np.sqrt(np.mean(after**2)) < 1.2 * floor
    assert fit.rmse_after < 0.2 * fit.rmse_before


def test_fit_residual_refuses_an_input_the_model_has_not():
    bingham = load_damper("spencer1997_bingham")
    record, _ = synthetic_record(bingham, 9, duration=0.5)
    with pytest.raises(UserError, match=r"expected inputs among stroke, velocity, command, got \['speed'\]"):
        identify.fit_residual(bingham, [record], [np.ones(len(record), bool)], 2, inputs=("speed",))


@pytest.fixture(scope="module")
def grey_file(tmp_path_factory):
    """`mrcontrol identify --model bingham --residual 4` on a record of the Bingham damper plus a residual."""
    bingham = load_damper("spencer1997_bingham")
    truth = random_network(bingham, ("stroke", "velocity", "command"), 3, 7, (-0.004, -0.06, 0.0),
                           (0.004, 0.06, 2.0))
    record, _ = synthetic_record(truth, 8)
    folder = tmp_path_factory.mktemp("grey")
    lines = ["t,D,Y,F"] + [f"{t:.6f},{x * 100:.10g},{u:g},{f:.6f}" for t, x, u, f in
                            zip(record.time, record.displacement, record.command, record.force)]
    (folder / "rig.csv").write_text("\n".join(lines) + "\n")
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        assert main(["identify", str(folder / "rig.csv"), "--model", "bingham", "--columns", COLUMNS, "--residual",
                     "4", "--out", str(folder / "grey.toml"), "--validate", str(folder / "rig.csv"), "--json"]) == 0
    return folder, json.loads(printed.getvalue())


COLUMNS = "time=t,displacement=D:cm,command=Y,force=F"


def test_identify_residual_writes_a_grey_box_file_that_the_toolbox_reads(grey_file, capsys):
    folder, result = grey_file
    csv, out, columns = folder / "rig.csv", folder / "grey.toml", COLUMNS
    residual = result["residual"]
    assert residual["hidden"] == 4 and residual["inputs"] == ["stroke", "velocity", "command"]
    assert residual["holdout"]["rmse"] < 0.5 * result["holdout"]["rmse"]       # the grey box beats its physics
    assert residual["fit_rmse"] < residual["fit_rmse_physical"]
    grey = load_damper(out)
    assert isinstance(grey, ResidualNetwork) and grey.inner.name == "bingham"
    assert grey.inner.fcb == pytest.approx(result["parameters"]["fcb"], rel=1e-12)
    # the file's damper predicts what identify scored: the grey box validated on its whole record, at the fit's rate
    record = identify.read_record(csv, identify.parse_columns(columns), "V")
    record = record.decimated(identify.decimation_factor(record, identify.FIT_RATE))
    predicted = identify.simulate(grey, record)
    rmse = float(np.sqrt(np.mean((predicted - record.force) ** 2)))
    assert residual["validation"][0]["rmse"] == pytest.approx(rmse, rel=1e-6)
    assert "model = \"grey_box\"" in out.read_text() and "[physical]" in out.read_text()
    assert main(["damper", str(out), "--amplitude", "0.005", "--frequency", "2", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["results"][0]["force_max"] > 0


def test_a_grey_box_file_with_a_bad_network_is_refused_naming_the_key(grey_file, tmp_path):
    text = (grey_file[0] / "grey.toml").read_text()
    bad = tmp_path / "bad.toml"
    start = text.index("hidden_bias = [")
    bad.write_text(text[:start] + "hidden_bias = [0.0]\n" + text[text.index("\n", start) + 1:])
    message = r"bad.toml: key 'network.hidden_weights': expected 3 numbers \(3 inputs, 1 hidden units\), got 12"
    with pytest.raises(ParameterError, match=message):
        load_damper(bad)
    bad.write_text(text.replace('inputs = ["stroke"', 'inputs = ["speed"'))
    with pytest.raises(ParameterError, match=r"key 'network.inputs': expected a list of inputs among stroke"):
        load_damper(bad)


def test_a_negative_residual_is_refused_in_one_line_before_the_fit(grey_file, capsys):
    csv = grey_file[0] / "rig.csv"
    assert main(["identify", str(csv), "--model", "bingham", "--columns", COLUMNS, "--residual", "-2"]) == 2
    error = capsys.readouterr().err.strip()
    assert error.endswith("--residual: expected a number of hidden units (0: none), got -2")
    assert "Traceback" not in error and len(error.splitlines()) == 1


def test_the_shipped_grey_box_runs_compiled_in_the_closed_loop_and_its_inverse():
    """models/dampers/dyke_grey_box.toml (identify --residual 16 on Dyke's record) in place of the identified
    damper of designs/identified_quarter.toml: compiled and on the virtual machine alike, and other than the
    physical model alone; the inverse model gives a command in range whose force is the nearest reachable."""
    grey = load_damper("dyke_grey_box")
    assert isinstance(grey, CommandLag) and isinstance(grey.inner, ResidualNetwork)
    runs = {}
    for name, damper in (("grey", "../models/dampers/dyke_grey_box.toml"),
                         ("physical", "../models/dampers/dyke_identified.toml")):
        study = load_study(ROOT / "designs/identified_quarter.toml", overrides={"dampers.wheel": damper}).only(
            ["skyhook"])   # the grey box in the loop: its bound is the physical model's business
        for compile_ in (True, False):
            result = study.with_overrides(duration=0.5).evaluate(None, options=RunOptions(compile=compile_))
            runs[name, compile_] = result.to_json()["scenarios"][0]["designs"][1]["indices"]["body_acceleration"]
    assert runs["grey", True]["rms"] == pytest.approx(runs["grey", False]["rms"], rel=1e-9)
    assert abs(runs["grey", True]["rms"] / runs["physical", True]["rms"] - 1) > 1e-4
    # the inverse: at random operating points and forces (within, above and below the reachable band), a command in
    # range whose force, once the lag has reached it, is the nearest reachable on a 401-point grid, but for how far
    # the force there departs from a monotone map of the command (the residual's wiggles, which the generic inverse's
    # 16 intervals do not resolve; exact for a monotone map: tests/test_dampers.py): docs/dampers.md
    inverse, function = grey.inverse_model(), grey.function()
    low, high = grey.command_range
    generator = np.random.default_rng(3)

    def force(state, stroke, velocity, psi):
        return float(function(np.append(state[:2], psi), stroke, velocity, psi)[1])

    worst, excursions = 0.0, []   # measured: worst 1.35 N; excursions up to 460 N (docs/dampers.md)
    for _ in range(100):
        state = np.array([generator.uniform(-0.02, 0.02), generator.uniform(-0.01, 0.01), generator.uniform(low, high)])
        stroke, velocity = generator.uniform(-0.02, 0.02), generator.uniform(-0.3, 0.3)
        reachable = np.array([force(state, stroke, velocity, psi) for psi in np.linspace(low, high, 401)])
        rising = reachable[-1] >= reachable[0]
        excursion = float(np.max(np.maximum.accumulate(reachable) - reachable) if rising
                          else np.max(reachable - np.minimum.accumulate(reachable)))
        excursions.append(excursion)
        for desired in (generator.uniform(min(reachable), max(reachable)), max(reachable) + 300, min(reachable) - 300):
            command = float(inverse(state, stroke, velocity, desired))
            assert low <= command <= high
            nearest = min(abs(value - desired) for value in reachable)
            missed = abs(force(state, stroke, velocity, command) - desired) - nearest
            assert missed <= excursion + 1e-6 * (1 + abs(desired)), (missed, excursion)
            worst = max(worst, missed)
    assert max(excursions) > 1.0   # the check above is not the monotone one: the grey box's force does wiggle
