"""`mrcontrol robust`, ``[uncertainty]``, ``[sensors]`` and ``[actuator]`` (issue 23).

The reference values and their sources: the stationary rms of a linear system driven by white noise
from its Lyapunov equation (``A P + P A' + B S B' = 0``, ``var(y) = C P C'``; e.g. Newland, "An
Introduction to Random Vibrations, Spectral and Wavelet Analysis", 3rd ed., ch. 7), the ISO 8608
road of class C as a white-noise velocity road (its displacement PSD ``Gd(n0) (n / n0)^-2`` makes
the road velocity's one-sided PSD ``(2 pi)^2 Gd(n0) n0^2 v``, flat); the Ishigami function's Sobol
indices in closed form (Ishigami & Homma 1990; Saltelli et al. 2008, "Global Sensitivity Analysis:
The Primer", sec. 4.9: ``V = a^2/8 + b pi^4/5 + b^2 pi^8/18 + 1/2``, ``V1 = (1 + b pi^4/5)^2 / 2``,
``V2 = a^2/8``, ``V13 = 8 b^2 pi^8 / 225``).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg

from mrcontrol.cli import main
from mrcontrol.closedloop import ClosedLoop
from mrcontrol.closedloop.instruments import Driver, Sensor
from mrcontrol.dampers import load_damper
from mrcontrol.errors import UserError
from mrcontrol.params import ParameterError
from mrcontrol.robust import robust
from mrcontrol.roads import ISO8608Road
from mrcontrol.roads.stochastic import ISO8608_CLASSES, ISO8608_N0
from mrcontrol.study import RunOptions, load_study
from mrcontrol.study.running import road_inputs
from mrcontrol.study.uncertainty import Distribution, Uncertain, Uncertainty, sobol_design, sobol_indices
from mrcontrol.vehicles import load_vehicle

ROOT = Path(__file__).resolve().parents[1]
QUARTER = ROOT / "models/sosthene2018_quarter.toml"
SHEN = ROOT / "models/dampers/shen2005.toml"
VM = RunOptions(compile=False)


def design_file(tmp_path: Path, extra: str = "", designs: str | None = None, road: str = '{ kind = "iso8608", '
                'class = "C" }', duration: float = 1.0, name: str = "study.toml") -> Path:
    """A quarter-car design file (seed 002 car, Shen damper) with ``extra`` tables after it."""
    designs = designs if designs is not None else """
[designs.skyhook]
controller = "skyhook"
actuation = "mr"
c_sky = 2500.0
"""
    text = f"""model = "{QUARTER}"
sample_rate = 1000.0

[dampers]
wheel = "{SHEN}"

[designs.passive]
controller = "passive"
actuation = "passive"
{designs}
[scenarios.iso_c]
road = {road}
speed = 20.0
duration = {duration}
seed = 3

[scoring]
signals = ["body_acceleration", "suspension_deflection", "tyre_deflection"]
baseline = "passive"
comfort = ["body_acceleration"]
{extra}
"""
    path = tmp_path / name
    path.write_text(text)
    return path


# -- the distributions and the file's keys --------------------------------------------------------------------
def test_bad_distributions_keys_and_bounds_are_one_line_naming_file_and_key(tmp_path):
    cases = {
        '"model.body.mass" = { uniform = [480.0, 280.0] }': "uniform = [low, high] with low <= high",
        '"model.body.mass" = { gaussian = [380.0, 10.0] }': "expected one of uniform",
        '"model.body.mas" = { uniform = [280.0, 480.0] }': "expected a number of the vehicle file",
        '"model.corners.*.tyre_stifness" = { uniform = [1.0, 2.0] }': "no table of the vehicle file matches",
        '"dampers.front.alpha_b" = { uniform = [1.0, 2.0] }': "no site 'front' in [dampers]",
        '"dampers.wheel.alpha" = { uniform = [1.0, 2.0] }': "has no parameter 'alpha'",
        '"dampers.wheel.c0a" = { truncnormal = [1333.0, 100.0] }': "truncnormal with bounds",
        '"dampers.wheel.c0a" = { truncnormal = [1333.0, 100.0], bounds = [1500.0, 1000.0] }': "low < high",
        '"dampers.wheel.c0a" = { normal = [1333.0, 100.0], bounds = [1000.0, 1500.0] }': "bounds only with truncnormal",
        '"dampers.wheel.c0a" = { normal = [1333.0, -1.0] }': "standard deviation >= 0",
        '"dampers.wheel" = { from_standard_errors = true }': "gives no standard error",
        '"scenarios.iso_c.speed" = { uniform = [10.0, 20.0] }': "expected a parameter named model.KEY",
    }
    for line, expected in cases.items():
        path = design_file(tmp_path, f"[uncertainty]\n{line}\n")
        with pytest.raises(ParameterError) as caught:
            load_study(path)
        message = str(caught.value)
        assert "\n" not in message and message.startswith(f"{path}: key 'uncertainty.") and expected in message, message


def test_distributions_sample_their_laws(tmp_path):
    path = design_file(tmp_path, """[uncertainty]
"model.body.mass" = { uniform = [280.0, 480.0] }
"model.corners.*.tyre_stiffness" = { lognormal = [275358.0, 27535.8] }
"dampers.wheel.alpha_b" = { truncnormal = [1723.0, 300.0], bounds = [1500.0, 2000.0] }
""")
    study = load_study(path)
    assert study.uncertainty.keys == ("model.body.mass", "model.corners.*.tyre_stiffness", "dampers.wheel.alpha_b")
    assert study.uncertainty.parameters[1].targets == ("model.corners.wheel.tyre_stiffness",)
    from mrcontrol.study.uncertainty import unit_samples

    cars = study.uncertainty.values(unit_samples(4096, 3, "sobol", seed=2))
    mass = np.array([car["model.body.mass"] for car in cars])
    tyre = np.array([car["model.corners.*.tyre_stiffness"] for car in cars])
    alpha = np.array([car["dampers.wheel.alpha_b"] for car in cars])
    assert mass.min() >= 280.0 and mass.max() <= 480.0 and abs(mass.mean() - 380.0) < 0.5
    assert abs(tyre.mean() / 275358.0 - 1) < 2e-3 and abs(tyre.std() / 27535.8 - 1) < 2e-2   # mean and std as given
    assert alpha.min() >= 1500.0 and alpha.max() <= 2000.0
    # a sampled car sets every key it stands for, on the simulated vehicle and damper only
    car = study.with_sample(cars[0])
    assert car.simulated_vehicle().parameters.body.mass == pytest.approx(cars[0]["model.body.mass"])
    assert car.vehicle().parameters.body.mass == 280.0
    assert car.simulated_dampers(car.vehicle())["wheel"].alpha_b == pytest.approx(cars[0]["dampers.wheel.alpha_b"])


def test_an_identified_damper_is_sampled_from_its_standard_errors(tmp_path):
    path = design_file(tmp_path, '[uncertainty]\n"dampers.wheel" = { from_standard_errors = true }\n')
    text = path.read_text().replace(str(SHEN), str(ROOT / "models/dampers/dyke_identified.toml"))
    path.write_text(text)
    study = load_study(path)
    found = {p.key: p.distribution for p in study.uncertainty.parameters}
    # models/dampers/dyke_identified.toml's [meta] notes: c0a = 1754.926 N s/m, standard error 24.9
    assert found["dampers.wheel.c0a"].first == pytest.approx(1754.925964624377)
    assert found["dampers.wheel.c0a"].second == 24.9
    assert found["dampers.wheel.time_constant"].second == 6.92e-05
    assert "dampers.wheel.x0" not in found   # held, not fitted: no standard error
    values = study.uncertainty.values(np.full((1, len(found)), 0.02))[0]
    assert all(value >= 0 for value in values.values())   # truncated at 0


# -- robust: the same as simulate without spread, paired ratios, serial and parallel ----------------------------
def test_zero_spread_gives_simulates_indices_exactly(tmp_path):
    path = design_file(tmp_path, """[uncertainty]
"model.body.mass" = { normal = [280.0, 0.0] }
"dampers.wheel.alpha_b" = { uniform = [1723.0, 1723.0] }
""", duration=0.5)
    study = load_study(path)
    evaluation = study.evaluate(options=VM).scenarios[0]
    result = robust(study, 2, options=VM)
    for car in result.figures:
        for design in evaluation.designs:
            figures = car["iso_c"][design.name]["indices"]
            for signal in design.signals.values():
                assert figures[signal.name]["rms"] == signal.indices.rms
                assert figures[signal.name]["max_ratio"] == signal.ratios.max
            assert figures["body_acceleration"]["a_w"] == design.comfort["body_acceleration"].a_w


def test_robust_json_serial_and_parallel_agree_to_the_bit(tmp_path, capsys):
    path = design_file(tmp_path, """[uncertainty]
"model.body.mass" = { uniform = [280.0, 480.0] }
"dampers.wheel.alpha_b" = { normal = [1723.0, 170.0] }
[sensors.body_velocity]
noise_density = 0.002
bias = { random_walk = 0.001 }
""", duration=0.3)
    outputs = []
    for executor in ("serial", "local"):
        status = main(["robust", str(path), "--samples", "3", "--method", "lhs", "--seed", "5", "--json",
                       "--no-compile", "--executor", executor, "--workers", "2", "--quiet"])
        assert status == 0
        data = json.loads(capsys.readouterr().out)
        data.pop("seconds")
        outputs.append(data)
    assert outputs[0] == outputs[1]
    samples = outputs[0]["samples"]
    assert len(samples) == 3 and set(samples[0]["parameters"]) == {"model.body.mass", "dampers.wheel.alpha_b"}
    assert [d["name"] for d in samples[0]["designs"]] == ["passive", "skyhook"]
    passive = samples[0]["designs"][0]["indices"]
    assert passive["body_acceleration"]["rms_ratio"] == 1.0 and passive["body_acceleration"]["a_w_ratio"] == 1.0
    skyhook = outputs[0]["summary"]["scenarios"][0]["designs"][1]["indices"]["body_acceleration"]["a_w_ratio"]
    assert set(skyhook) == {"mean", "std", "p5", "p95", "worst", "p_beats_baseline"}
    values = [s["designs"][1]["indices"]["body_acceleration"]["a_w_ratio"] for s in samples]
    assert skyhook["worst"] == max(values) and skyhook["mean"] == pytest.approx(np.mean(values))


def test_redesign_designs_on_each_sampled_car(tmp_path):
    designs = """
[designs.lqr_nominal]
controller = "skyhook"
actuation = "mr"
c_sky = 2500.0

[designs.lqr_again]
controller = "skyhook"
actuation = "mr"
c_sky = 2500.0
redesign = true
"""
    path = design_file(tmp_path, '[uncertainty]\n"dampers.wheel.alpha_b" = { uniform = [1000.0, 1000.0] }\n',
                       designs=designs, duration=0.3)
    study = load_study(path)
    car = study.with_sample({"dampers.wheel.alpha_b": 1000.0})
    store: dict = {}
    nominal = car.closed_loop("lqr_nominal", cache=store, options=VM)
    again = car.closed_loop("lqr_again", cache=store, options=VM)
    assert nominal.dampers["wheel"].alpha_b == 1723.0 and nominal.damper_parameters == {"wheel": ("alpha_b",)}
    assert again.dampers["wheel"].alpha_b == 1000.0   # designed (and built) on the sampled car
    # the skyhook does not use the damper model in its law: both run the same sampled car
    a, b = (car.run(car.scenarios["iso_c"], name, store, {}, VM) for name in ("lqr_nominal", "lqr_again"))
    assert np.array_equal(a["body_acceleration"], b["body_acceleration"])


# -- the checks of issue 23 -------------------------------------------------------------------------------------
def _lyapunov_rms(mass: float, speed: float = 20.0, road_class: str = "C") -> float:
    """The stationary rms body acceleration of the passive seed 002 quarter car of body mass ``mass`` on a
    white-noise velocity road (module docstring): the plant in coordinates relative to the road's static
    response, driven by the road velocity alone."""
    from mrcontrol.vehicles.vehicle import Vehicle
    from mrcontrol.study.load import vehicle_from

    vehicle: Vehicle = vehicle_from(QUARTER, (("body.mass", mass),))
    plant = vehicle.plant()
    a, b, c, d = (np.asarray(m, float) for m in (plant.A, plant.B, plant.C, plant.D))
    inputs, outputs = list(plant.input_labels), list(plant.output_labels)
    b_road, b_velocity = b[:, inputs.index("road")], b[:, inputs.index("road_velocity")]
    row = outputs.index("body_acceleration")
    static = -np.linalg.solve(a, b_road)               # the state's static response to a unit road offset
    assert abs(c[row] @ static + d[row, inputs.index("road")]) < 1e-9   # no acceleration at a static offset
    assert d[row, inputs.index("road_velocity")] == 0.0                 # no tyre damping: no feed-through
    one_sided = (2 * math.pi) ** 2 * ISO8608_CLASSES[road_class] * ISO8608_N0 ** 2 * speed   # (m/s)^2 / Hz
    drive = (b_velocity - static).reshape(-1, 1)
    covariance = scipy.linalg.solve_continuous_lyapunov(a, -drive @ drive.T * one_sided / 2)   # two-sided S = G/2
    return float(math.sqrt(c[row] @ covariance @ c[row]))


def test_passive_quarter_car_rms_agrees_with_the_lyapunov_closed_form_on_every_sampled_car(tmp_path):
    settle, duration = 3.0, 33.0
    path = design_file(tmp_path, '[uncertainty]\n"model.body.mass" = { uniform = [280.0, 480.0] }\n', designs="",
                       road='{ kind = "iso8608", class = "C", band = [0.005, 20.0] }', duration=duration)
    study = load_study(path)
    result = robust(study, 16, "sobol", seed=4, options=VM)
    measured, errors, expected = [], [], []
    for car, figures in zip(result.cars, result.figures):
        sampled = study.with_sample(car)
        response = sampled.run(sampled.scenarios["iso_c"], "passive", {}, {}, VM)
        acceleration = response["body_acceleration"]
        # the run's own index is the robust figure of that car
        assert figures["iso_c"]["passive"]["indices"]["body_acceleration"]["rms"] == pytest.approx(
            math.sqrt(np.mean(acceleration ** 2)), rel=1e-12)
        steady = acceleration[response.time >= settle] ** 2          # the start's transient left out
        blocks = steady[: len(steady) // 30 * 30].reshape(30, -1).mean(axis=1)   # 1 s batch means
        mean_square = float(steady.mean())
        measured.append(math.sqrt(mean_square))
        errors.append(float(blocks.std(ddof=1) / math.sqrt(len(blocks))) / (2 * math.sqrt(mean_square)))
        expected.append(_lyapunov_rms(car["model.body.mass"]))
    measured, errors, expected = map(np.array, (measured, errors, expected))
    # each car: within 3 of its run's standard errors (1 s batch means, about 3 %; the band 0.1-400 Hz
    # holds all but 1e-4 of the closed form's variance, checked below). Measured: 0.3-0.6 % low on every
    # car, the road realisation they share (docs/robustness.md)
    assert np.all(np.abs(measured - expected) <= 3 * errors), (measured, expected, errors)
    # the Monte Carlo mean against the closed form averaged over the distribution (Gauss-Legendre, 8 nodes):
    # within the runs' error (one road for every car: the errors do not average out) and the sampling
    # error of the 16 masses drawn, which is the formula's own mean over them against its quadrature
    nodes, weights = np.polynomial.legendre.leggauss(8)
    average = sum(w * _lyapunov_rms(380.0 + 100.0 * x) for x, w in zip(nodes, weights)) / 2
    tolerance = 3 * float(np.mean(errors)) + abs(float(expected.mean()) - average)
    assert abs(measured.mean() - average) <= tolerance, (measured.mean(), average, tolerance)
    assert abs(expected.mean() / average - 1) < 2e-3   # 16 scrambled Sobol' points: the mean within 0.2 %


def test_the_closed_form_band_holds_the_variance():
    # the road's band at 20 m/s, 0.1 .. 400 Hz: the transfer's |H|^2 integrated outside it is below 1e-4 of all
    vehicle = load_vehicle(QUARTER)
    plant = vehicle.plant()
    a, b, c = (np.asarray(m, float) for m in (plant.A, plant.B, plant.C))
    inputs, outputs = list(plant.input_labels), list(plant.output_labels)
    row = outputs.index("body_acceleration")

    def gain(f):
        s = 2j * math.pi * f
        response = c[row] @ np.linalg.solve(s * np.eye(len(a)) - a, b[:, inputs.index("road")] / s
                                            + b[:, inputs.index("road_velocity")])
        return abs(response) ** 2

    inside = scipy.integrate.quad(gain, 0.1, 400.0, limit=400)[0]
    outside = scipy.integrate.quad(gain, 1e-6, 0.1)[0] + scipy.integrate.quad(gain, 400.0, 1e5, limit=400)[0]
    assert outside / (inside + outside) < 1e-4


def test_sobol_indices_of_the_ishigami_function_within_two_hundredths():
    a, b = 7.0, 0.1
    uncertainty = Uncertainty(tuple(Uncertain(f"x{i}", (f"x{i}",), Distribution("uniform", -math.pi, math.pi))
                                    for i in (1, 2, 3)))
    cars = uncertainty.values(sobol_design(2 ** 13, 3, "sobol", seed=7))
    x = np.array([[car[f"x{i}"] for i in (1, 2, 3)] for car in cars])
    values = np.sin(x[:, 0]) + a * np.sin(x[:, 1]) ** 2 + b * x[:, 2] ** 4 * np.sin(x[:, 0])
    first, total = sobol_indices(values, 3)
    variance = a ** 2 / 8 + b * math.pi ** 4 / 5 + b ** 2 * math.pi ** 8 / 18 + 0.5
    v1, v2, v13 = 0.5 * (1 + b * math.pi ** 4 / 5) ** 2, a ** 2 / 8, 8 * b ** 2 * math.pi ** 8 / 225
    assert np.allclose(first, [v1 / variance, v2 / variance, 0.0], atol=0.02), first
    assert np.allclose(total, [(v1 + v13) / variance, v2 / variance, v13 / variance], atol=0.02), total


def test_robust_sobol_names_the_parameter_that_matters_most(tmp_path):
    path = design_file(tmp_path, """[uncertainty]
"model.body.mass" = { uniform = [280.0, 480.0] }
"dampers.wheel.k0" = { uniform = [10.0, 11.0] }
""", duration=0.5)
    result = robust(load_study(path), 8, sobol=True, options=VM)
    assert len(result.cars) == 8 * 4
    assert result.most_influential("iso_c", "skyhook") == "model.body.mass"
    table = result.to_json()["summary"]["scenarios"][0]["designs"][1]
    assert table["most_influential"] == "model.body.mass" and set(table["sensitivity"]) == set(result.keys)


# -- sensors and drivers ------------------------------------------------------------------------------------------
def _loop(**instruments) -> tuple[ClosedLoop, np.ndarray, dict]:
    from mrcontrol.controllers import REGISTRY

    vehicle = load_vehicle(QUARTER)
    loop = ClosedLoop(vehicle, dampers={"wheel": load_damper(SHEN)}, controller=REGISTRY["skyhook"](c_sky=2500.0),
                      compile=False, **instruments)
    time = loop.time_grid(1.0)
    return loop, time, road_inputs(vehicle, ISO8608Road("C"), time, 20.0, 2)


@pytest.mark.parametrize("latency", [1, 4])
def test_a_sensor_with_only_a_latency_gives_the_measurement_delayed_by_that_many_samples(latency):
    loop, time, road = _loop(sensors={"body_velocity": Sensor(latency=latency)})
    response = loop.simulate(time, road)
    measured, signal = response["body_velocity_measured"], response["body_velocity"]
    assert np.array_equal(measured[latency:], signal[:-latency])
    assert np.array_equal(measured[:latency], np.zeros(latency))   # the car at rest before the run


def test_a_loop_without_instruments_runs_as_before():
    ideal, time, road = _loop()
    empty, _, _ = _loop(sensors={}, drivers={})
    a, b = ideal.simulate(time, road, noise=0.01, seed=4), empty.simulate(time, road, noise=0.01, seed=4)
    assert ideal.signal_names == empty.signal_names and len(ideal.initial_state()) == len(empty.initial_state())
    assert all(np.array_equal(a[name], b[name]) for name in ideal.signal_names)


def test_a_driver_quantises_delays_and_limits_the_slew_of_the_command():
    loop, time, road = _loop(drivers={"wheel": Driver(delay=2)})
    response = loop.simulate(time, road)
    assert np.array_equal(response["command"][2:], response["command_request"][:-2])
    loop, time, road = _loop(drivers={"wheel": Driver(slew_rate=200.0, bits=4)})
    response = loop.simulate(time, road)
    assert np.max(np.abs(np.diff(response["command"]))) <= 200.0 * 1e-3 + 1e-12
    assert np.max(np.abs(np.diff(response["command_request"]))) > 1.0   # the law asks for more
    only, time, road = _loop(drivers={"wheel": Driver(bits=4)})
    commands = only.simulate(time, road)["command"]
    step = 2.5 / 15
    assert np.allclose(commands / step, np.round(commands / step), atol=1e-9)


def test_sensor_noise_bias_filter_and_range_follow_their_figures():
    loop, time, road = _loop(sensors={"body_velocity": Sensor(noise_density=0.01)})
    response = loop.simulate(time, road, seed=9)
    error = response["body_velocity_measured"] - response["body_velocity"]
    assert np.std(error) == pytest.approx(0.01 * math.sqrt(500.0), rel=0.1)   # density * sqrt(fs / 2)
    again = loop.simulate(time, road, seed=9)
    assert np.array_equal(again["body_velocity_measured"], response["body_velocity_measured"])   # seeded
    loop, time, road = _loop(sensors={"body_velocity": Sensor(bias=0.05, range=(-0.02, 0.02))})
    response = loop.simulate(time, road)
    assert response["body_velocity_measured"].max() <= 0.02 and response["body_velocity_measured"].min() >= -0.02
    expected = np.clip(response["body_velocity"] + 0.05, -0.02, 0.02)
    assert np.allclose(response["body_velocity_measured"], expected, rtol=0, atol=1e-15)


def test_sensors_and_actuator_tables_load_and_run(tmp_path):
    path = design_file(tmp_path, """[sensors.body_velocity]
noise_density = 0.0025
latency = 1
bandwidth = 400.0
quantisation = 1e-5
range = [-2.0, 2.0]
bias = { constant = 0.001, random_walk = 0.0017 }

[actuator.wheel]
dead_time = 0.002
slew_rate = 250.0
bits = 10
""", duration=0.3)
    study = load_study(path)
    assert study.instruments.sensors["body_velocity"].bandwidth == 400.0
    loop = study.closed_loop("skyhook", options=VM)
    assert loop.drivers["wheel"] == Driver(2, 250.0, 10) and "body_velocity_measured" in loop.signal_names
    ideal = study.without_instruments().closed_loop("skyhook", options=VM)
    assert not ideal.sensors and not ideal.drivers
    scores = study.evaluate(options=VM).scenarios[0].design("skyhook").signals["body_acceleration"].indices.rms
    perfect = study.without_instruments().evaluate(options=VM).scenarios[0].design("skyhook")
    assert scores != perfect.signals["body_acceleration"].indices.rms
    bad = design_file(tmp_path, "[sensors.body_velocty]\nlatency = 1\n", name="bad.toml")
    with pytest.raises(ParameterError, match="key 'sensors.body_velocty': no signal"):
        load_study(bad)
    bad = design_file(tmp_path, "[actuator.wheel]\nbits = 0\n", name="bad2.toml")
    with pytest.raises(ParameterError, match="key 'actuator.wheel.bits'"):
        load_study(bad)
    bad = design_file(tmp_path, "[sensors.body_velocity]\nlatency = 1.5\n", name="bad3.toml")
    with pytest.raises(ParameterError, match="sensors.body_velocity.latency"):
        load_study(bad)


def test_robust_refuses_what_it_cannot_do(tmp_path, capsys):
    plain = design_file(tmp_path, "", name="plain.toml")
    assert main(["robust", str(plain), "--samples", "2"]) == 2
    assert "has no [uncertainty]" in capsys.readouterr().err
    with pytest.raises(UserError, match="method"):
        robust(load_study(design_file(tmp_path, '[uncertainty]\n"model.body.mass" = { uniform = [280.0, 480.0] }\n')),
               2, "halton")


# -- the report's section and the robust tuning ------------------------------------------------------------------
def test_a_design_report_with_uncertainty_has_a_robustness_section(tmp_path):
    from mrcontrol.report import build_report, write_report

    path = design_file(tmp_path, '[uncertainty]\nsamples = 4\n"model.body.mass" = { uniform = [280.0, 480.0] }\n',
                       duration=0.5)
    report = build_report(load_study(path), realisations=1, options=VM)
    assert report.robustness is not None and len(report.robustness.cars) == 4
    out = write_report(report, tmp_path / "report")
    text = (out / "report.md").read_text()
    assert "## Robustness" in text and "robustness_iso_c.png" in text and (out / "robustness_iso_c.png").is_file()
    data = json.loads((out / "results.json").read_text())
    assert len(data["robustness"]["values"]["iso_c"]["skyhook"]) == 4
    plain = build_report(load_study(design_file(tmp_path, "", duration=0.3, name="plain.toml")), options=VM)
    assert plain.robustness is None and "Robustness" not in write_report(plain, tmp_path / "plain").joinpath(
        "report.md").read_text()


def test_a_report_with_sensitivity_names_each_designs_most_influential_parameter(tmp_path):
    """The report's cars are Saltelli's design, as ``robust --sobol`` draws them (seed 0): the same Sobol indices,
    computed by robust's own run, and the table names the parameter of the highest total index."""
    from mrcontrol.report import build_report, write_report

    extra = ('[uncertainty]\nsamples = 4\nsensitivity = true\n"model.body.mass" = { uniform = [280.0, 480.0] }\n'
             '"model.corners.*.tyre_stiffness" = { uniform = [247822.2, 302893.8] }\n')
    study = load_study(design_file(tmp_path, extra, duration=0.5))
    report = build_report(study, realisations=1, options=VM)
    found = report.robustness
    assert len(found.cars) == 4 * (2 + 2) and found.independent == 8 and len(found.values("iso_c", "skyhook")) == 8
    reference = robust(study, 4, "sobol", seed=0, sobol=True, options=VM)
    assert list(reference.cars) == list(found.cars)
    for key, entry in reference.sensitivity["iso_c"]["skyhook"].items():
        assert found.sensitivity["iso_c"]["skyhook"][key] == pytest.approx(entry, rel=1e-12, abs=1e-15)
    top = reference.most_influential("iso_c", "skyhook")
    assert top is not None and found.most_influential("iso_c", "skyhook") == top
    out = write_report(report, tmp_path / "report")
    text = (out / "report.md").read_text()
    assert "most influential (total Sobol index)" in text and f"`{top}`" in text
    data = json.loads((out / "results.json").read_text())["robustness"]
    assert data["most_influential"]["iso_c"]["skyhook"] == top and len(data["values"]["iso_c"]["skyhook"]) == 8


def test_sensitivity_must_be_true_or_false(tmp_path):
    table = '[uncertainty]\nsensitivity = "yes"\n"model.body.mass" = { uniform = [280.0, 480.0] }\n'
    bad = design_file(tmp_path, table)
    with pytest.raises(ParameterError, match="sensitivity"):
        load_study(bad)


def test_robust_candidates_score_the_mean_or_a_quantile_over_the_cars(tmp_path):
    from mrcontrol.study.candidates import Candidates, sampled_cars
    from mrcontrol.study.objectives import parse_objective
    from mrcontrol.tune import tune

    path = design_file(tmp_path, '[uncertainty]\n"model.body.mass" = { uniform = [280.0, 480.0] }\n', duration=0.5)
    study = load_study(path)
    found = robust(study, 3, "sobol", seed=2, options=VM)
    per_car = [car["iso_c"]["skyhook"]["indices"]["body_acceleration"]["a_w"] for car in found.figures]
    goal = parse_objective("a_w")
    for quantile, expected in ((None, np.mean(per_car)), (1.0, max(per_car)), (0.5, np.median(per_car))):
        candidates = Candidates(study, ("iso_c",), 1, VM, cars=sampled_cars(study, 3, quantile, 2), quantile=quantile)
        runs = candidates.runs([(study, "skyhook")])[0]
        assert candidates.aggregate(goal, runs) == pytest.approx(expected, rel=1e-12)
    result = tune(study, "skyhook", ["c_sky=500:8000"], "a_w", evaluations=4, options=VM, robust=2, quantile=0.95)
    assert result.evaluations >= 2 and math.isfinite(result.objective)
    with pytest.raises(UserError, match="needs --robust"):
        tune(study, "skyhook", ["c_sky=500:8000"], "a_w", evaluations=4, options=VM, quantile=0.95)
