"""Seed 004 (Ajayi et al.): the design file runs, scores comfort, and behaves as the physics says."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from mrcontrol.cli import main
from mrcontrol.study import load_study
from mrcontrol.indices import COMFORT_BANDS
from mrcontrol.params import ParameterError

ROOT = Path(__file__).resolve().parents[1]
AJAYI = ROOT / "designs/ajayi.toml"
DESIGNS = {"passive", "skyhook", "skyhook_20000", "semi_active", "on_off"}
COMFORT = ["seat_base_acceleration", "seat_acceleration", "lower_limb_acceleration", "upper_body_acceleration"]


def test_simulate_json_has_every_design_and_comfort_key(capsys):
    status = main(["simulate", str(AJAYI), "--duration", "1", "--json"])
    captured = capsys.readouterr()
    assert status == 0, captured.err
    data = json.loads(captured.out)
    assert [s["name"] for s in data["scenarios"]] == ["highway_80", "gravel_80", "suburban_80"]
    bands = {name for name, _, _ in COMFORT_BANDS}
    for scenario in data["scenarios"]:
        assert {d["name"] for d in scenario["designs"]} == DESIGNS | {"bound_mr"}
        # the variable damper's designs are scored against its clairvoyant bound: 0 passive, 1 the bound
        fractions = {d["name"]: d.get("achieved_fraction") for d in scenario["designs"]}
        assert fractions["passive"] == 0.0 and fractions["bound_mr"] == 1.0
        assert 0.0 < fractions["on_off"] < fractions["semi_active"] < 1.0
        assert fractions["skyhook"] is None   # an ideal actuator: the file bounds the damper only
        for design in scenario["designs"]:
            assert list(design["comfort"]) == COMFORT
            for figures in design["comfort"].values():
                assert {"a_w", "vdv", "mtvv", "crest_factor", "band", "weighting"} <= set(figures)
                assert figures["weighting"] == "Wk" and figures["a_w"] > 0 and figures["vdv"] > 0
                assert set(figures["band"].split(" / ")) <= bands


def _seat_a_w(c_sky: float, duration: float = 4.0, scenario: str = "highway_80") -> float:
    study = load_study(AJAYI, {"designs.skyhook.c_sky": c_sky}).with_overrides(duration=duration).only(["skyhook"])
    (result,) = study.evaluate([scenario]).scenarios
    return {d.name: d.comfort["seat_acceleration"].a_w for d in result.designs}


def test_ideal_skyhook_seat_comfort_improves_as_the_gain_rises():
    # seed 004, Figs. 11-13: the weighted acceleration falls as c_sh rises from 5 000 to 20 000 N s/m
    # on one road realisation (the same seed for every gain); and every gain beats the passive car
    values = [_seat_a_w(c) for c in (5000.0, 10000.0, 20000.0)]
    skyhook = [v["skyhook"] for v in values]
    assert skyhook[0] > skyhook[1] > skyhook[2]
    assert skyhook[0] < values[0]["passive"]
    assert {v["passive"] for v in values} == {values[0]["passive"]}  # the baseline does not see the gain


def test_every_design_scales_with_the_square_root_of_the_roughness():
    # roads of PSD C_r / n^w that share their phases (same seed, grid and speed) differ by the factor
    # sqrt(C_r); smooth -> gravel: sqrt(4.4e-6 / 4.8e-7) = 3.0277 (seed 004 Table 3). The passive car and
    # the ideal skyhook are linear, and the on/off and continuous laws on a viscous variable damper are
    # positively homogeneous (the sign rule and c = c_sh xdot_s / (xdot_s - xdot_u) do not change when
    # every state is scaled), so every response scales by that factor. This is why the paper's one
    # value (0.22 m/s^2 on all three roads) cannot come from its model.
    study = load_study(AJAYI).with_overrides(duration=1.0).only(sorted(DESIGNS))
    results = study.evaluate(["highway_80", "gravel_80"])
    ratio = math.sqrt(4.4e-6 / 4.8e-7)
    for design in DESIGNS:
        for signal in COMFORT:
            smooth = results.scenario("highway_80").design(design).comfort[signal].a_w
            gravel = results.scenario("gravel_80").design(design).comfort[signal].a_w
            assert gravel / smooth == pytest.approx(ratio, rel=1e-6), (design, signal)


def test_ideal_skyhook_replaces_the_passive_dampers():
    # seed 004, Eqs. (3)-(4) into (13) give Eq. (14): c_sh xdot_s stands where c_s (xdot_s - xdot_u) was
    import numpy as np

    study = load_study(AJAYI)
    vehicle = study.vehicle()
    for design, removed in (("passive", ()), ("skyhook", ("front", "rear")), ("skyhook_20000", ("front", "rear"))):
        loop = study.closed_loop(design)
        assert loop.removed_dampers == removed
        assert np.array_equal(loop.plant.A, vehicle.plant(removed_dampers=removed).A)
    assert not np.array_equal(study.closed_loop("passive").plant.A, study.closed_loop("skyhook").plant.A)
    assert [c.suspension_damping for c in vehicle.parameters.corners] == [1000.0, 1000.0]  # c_sf, c_sr, Table 1


def test_keep_passive_false_needs_an_ideal_actuator(tmp_path):
    text = AJAYI.read_text().replace('force_map = "inverse"', 'force_map = "inverse"\nkeep_passive = false')
    (tmp_path / "bad.toml").write_text(text.replace("../models/", f"{ROOT}/models/"))
    with pytest.raises(ParameterError, match="keep_passive"):
        load_study(tmp_path / "bad.toml")


def test_on_off_switches_between_the_damper_bounds_by_the_sign_rule():
    # seed 004 Eq. (5): c_max when xdot_s (xdot_s - xdot_u) >= 0, else the minimum; F = c (xdot_s - xdot_u)
    study = load_study(AJAYI).with_overrides(duration=0.5)
    response = study.run(study.scenarios["gravel_80"], "on_off")
    body, stroke = response["front_body_velocity"], response["front_suspension_velocity"]
    command, force = response["front_command"], response["front_damper_force"]
    on = body * stroke > 0
    assert 0.05 < on.mean() < 0.95  # both branches of the law are exercised
    assert np.array_equal(command, np.where(on, 20000.0, 0.0))
    assert np.allclose(force, command * stroke, rtol=1e-12, atol=1e-9)


def test_semi_active_follows_the_skyhook_force_where_it_can():
    # Eq. (3): c_sf = c_sh xdot_s / (xdot_s - xdot_u), within 0..c_max, applied where it dissipates (Eq. 5)
    study = load_study(AJAYI).with_overrides(duration=0.5)
    response = study.run(study.scenarios["gravel_80"], "semi_active")
    body, stroke = response["front_body_velocity"], response["front_suspension_velocity"]
    force = response["front_damper_force"]
    reachable = (body * stroke > 0) & (np.abs(5000.0 * body) <= 20000.0 * np.abs(stroke))
    assert reachable.mean() > 0.1
    assert np.allclose(force[reachable], 5000.0 * body[reachable], rtol=1e-9, atol=1e-9)
    assert np.allclose(force[body * stroke < 0], 0.0)
