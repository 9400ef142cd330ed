"""Typed results of Study.evaluate (issue 15, item 3): to_json is the JSON of simulate --json, exactly."""

from __future__ import annotations

import json
from dataclasses import fields
from pathlib import Path

import numpy as np
import pytest

from mrcontrol.study import RunOptions, load_study
from mrcontrol.indices import (COMFORT_INDEX_NAMES, COMFORT_NUMBER_NAMES, INDEX_NAMES, comfort, high_command_fraction,
                               index_ratios, peak, settling_time, signal_indices)
from mrcontrol.results import ComfortFigures, Evaluation, Indices

ROOT = Path(__file__).resolve().parents[1]


def dict_evaluation(study, scenarios, responses) -> dict:
    """The evaluation as Study.evaluate built it before it was typed (nested dicts, commit 7d9d9ed),
    from the same runs: the reference to_json must reproduce key for key, value for value."""
    results = []
    for name in scenarios:
        scored, comforts, warnings = {}, {}, []
        for design in study.designs:
            response = responses[(name, design)]
            warnings += [f"design '{design}', scenario '{name}': {note}" for note in response.notes]
            dt = response.time[1] - response.time[0]
            signals = {s: response[s] for s in study.signals}
            derivatives = {s: response.derivative(s) for s in study.signals if response.derivative(s) is not None}
            scored[design] = signal_indices(signals, dt, derivatives)
            if study.comfort:
                comforts[design] = {s: comfort(response[s], dt, study.weighting) for s in study.comfort}
        entries = []
        for design, indices in scored.items():
            response = responses[(name, design)]
            dt = response.time[1] - response.time[0]
            entry = {"name": design, "indices": indices, "relative": index_ratios(indices, scored[study.baseline])}
            if study.comfort:
                entry["comfort"] = comforts[design]
            entry["settling_time"] = {s: settling_time(response[s], dt) for s in study.signals}
            vehicle = study.vehicle(study.scenarios[name].model)
            if study.designs[design].actuation == "mr":
                entry["dampers"] = {site: {"peak_force": peak(response[vehicle.signal(site, "damper_force")]),
                                           "high_command_fraction": high_command_fraction(
                                               response[vehicle.signal(site, "command")], model.command_range[1])}
                                    for site, model in study.dampers_on(vehicle).items()}
            entries.append(entry)
        results.append({"name": name, "designs": entries, **({"warnings": warnings} if warnings else {})})
    return {"file": str(study.file), "baseline": study.baseline, "scenarios": results}


@pytest.mark.parametrize("file, scenarios", [("benchmark_quarter_skyhook", ["iso_c_20"]),
                                             ("ajayi", ["highway_80", "gravel_80"])])
def test_to_json_is_the_dict_evaluation_key_for_key(file, scenarios):
    study = load_study(ROOT / "designs" / f"{file}.toml").with_overrides(duration=0.5)
    study = study.only([name for name, design in study.designs.items() if not design.runner.is_bound])  # as then
    responses = {}
    evaluation = study.evaluate(scenarios, responses=responses, options=RunOptions(compile=False))
    assert isinstance(evaluation, Evaluation)
    expected = dict_evaluation(study, scenarios, responses)
    # the same text: the same keys in the same order, the same values to the bit
    assert json.dumps(evaluation.to_json()) == json.dumps(expected)
    assert Evaluation.from_json(json.loads(json.dumps(expected))) == evaluation


def test_typed_access_and_the_tidy_frame():
    pandas = pytest.importorskip("pandas")
    study = load_study(ROOT / "designs" / "ajayi.toml").with_overrides(duration=0.5).only(
        ["skyhook", "skyhook_20000", "semi_active", "on_off"])   # not its bound, on the virtual machine
    evaluation = study.evaluate(["highway_80"], options=RunOptions(compile=False))
    scenario = evaluation.scenario("highway_80")
    skyhook, passive = scenario.design("skyhook"), scenario.design(study.baseline)
    signal = skyhook.signals["body_acceleration"]
    assert signal.ratios.rms == signal.indices.rms / passive.signals["body_acceleration"].indices.rms
    assert passive.signals["body_acceleration"].ratios == Indices(1.0, 1.0, 1.0)
    assert skyhook.comfort["seat_acceleration"].weighting == "Wk" and skyhook.bound is None
    with pytest.raises(KeyError, match="no design 'nope'"):
        scenario.design("nope")
    frame = evaluation.to_pandas()
    assert isinstance(frame, pandas.DataFrame)
    assert list(frame.columns) == ["scenario", "design", "signal", "index", "value", "ratio"]
    per_design = len(study.signals) * (len(INDEX_NAMES) + 1) + len(study.comfort) * len(COMFORT_NUMBER_NAMES)
    per_design_mr = per_design + 2 * len(study.dampers_on(study.vehicle()))
    mr = sum(1 for d in study.designs.values() if d.actuation == "mr")
    assert len(frame) == per_design * (len(study.designs) - mr) + per_design_mr * mr
    assert frame.value.map(lambda v: isinstance(v, float)).all()        # the band and weighting are left out
    row = frame[(frame.design == "skyhook") & (frame.signal == "seat_acceleration") & (frame["index"] == "vdv")]
    assert row.value.item() == skyhook.comfort["seat_acceleration"].vdv and np.isnan(row.ratio.item())


def test_the_index_names_are_those_of_indices():
    # the typed figures follow the one list of names in mrcontrol.indices
    assert tuple(f.name for f in fields(Indices)) == INDEX_NAMES
    assert set(COMFORT_INDEX_NAMES) <= {f.name for f in fields(ComfortFigures)}
    assert COMFORT_NUMBER_NAMES == tuple(n for n in COMFORT_INDEX_NAMES if n != "band")


def test_a_bound_and_warnings_round_trip():
    data = {"file": "f.toml", "baseline": "passive", "scenarios": [{"name": "road", "designs": [
        {"name": "passive", "indices": {"x": {"rms": 1.0, "max": 2.0, "d_rms": 3.0}},
         "relative": {"x": {"rms": 1.0, "max": 1.0, "d_rms": 1.0}}, "settling_time": {"x": 0.5},
         "bound": "clairvoyant", "objective": 2.0, "achieved_fraction": None}],
        "warnings": ["design 'passive', scenario 'road': ran again"]}]}
    evaluation = Evaluation.from_json(data)
    assert evaluation.to_json() == data and list(evaluation.warnings()) == data["scenarios"][0]["warnings"]
    design = evaluation.scenarios[0].designs[0]
    assert design.bound.bound == "clairvoyant" and design.achieved_fraction is None
    assert json.dumps(evaluation.to_json()) == json.dumps(data)
