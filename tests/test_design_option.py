"""``--design NAME`` of simulate, report and gain (issue 24, item 3): only the designs named run, with the
baseline; a bound only where it is named. The designs that run give what the whole file gives them (each
design's run depends on its own table, the road and the baseline alone)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from mrcontrol.cli import main
from mrcontrol.study import load_study, pick_designs

ROOT = Path(__file__).resolve().parents[1]
CONTROLLERS = ROOT / "designs/controllers_quarter.toml"
SAVARESI = ROOT / "designs/savaresi2010.toml"
SOSTHENE = ROOT / "designs/sosthene2018.toml"


def run(capsys, *arguments):
    status = main([*map(str, arguments)])
    captured = capsys.readouterr()
    return status, captured.out, captured.err


def designs_of(result: dict) -> dict[str, dict]:
    return {entry["name"]: entry for entry in result["scenarios"][0]["designs"]}


def test_simulate_runs_the_named_designs_and_the_baseline_with_the_whole_files_figures(capsys):
    common = ["simulate", SAVARESI, "--duration", "0.5", "--no-compile", "--json"]
    status, whole, _ = run(capsys, *common, "--design", "passive_soft", "--design", "skyhook", "--design", "add")
    assert status == 0
    # a second run with one design fewer: the figures of the designs both ran are the same, bit for bit
    status, fewer, _ = run(capsys, *common, "--design", "skyhook")
    assert status == 0
    whole_designs, fewer_designs = designs_of(json.loads(whole)), designs_of(json.loads(fewer))
    baseline = load_study(SAVARESI).baseline
    assert set(whole_designs) == {baseline, "passive_soft", "skyhook", "add"}
    assert set(fewer_designs) == {baseline, "skyhook"}   # the clairvoyant bound is not run: not named
    for name in fewer_designs:
        assert fewer_designs[name] == whole_designs[name]


def test_a_bound_runs_where_it_is_named_with_the_design_it_starts_from():
    study = load_study(SAVARESI)
    bound = study.bounds()[0]
    kept = pick_designs(study, [bound])
    assert bound in kept.designs and study.baseline in kept.designs
    assert set(study.designs[bound].requires) <= set(kept.designs)
    assert pick_designs(study, None) is study


def test_an_unknown_design_is_one_line_naming_the_designs(capsys):
    status, _, err = run(capsys, "simulate", CONTROLLERS, "--design", "skyhok", "--duration", "0.2")
    assert status == 2 and "Traceback" not in err and err.count("\n") == 1
    assert "no design 'skyhok'" in err and "skyhook" in err
    status, _, err = run(capsys, "gain", SAVARESI, "--design", "nope")
    assert status == 2 and "no design 'nope'" in err and err.count("\n") == 1


def test_a_report_of_some_designs_lists_the_published_figures_of_the_others_as_not_run(capsys, tmp_path):
    out = tmp_path / "report"
    status, _, err = run(capsys, "report", SOSTHENE, "--design", "passive", "--out", out, "--no-compile",
                         "--quiet")
    assert status == 0, err
    data = json.loads((out / "results.json").read_text())
    assert {entry["name"] for entry in data["scenarios"]["scenarios"][0]["designs"]} == {"passive"}
    reasons = {entry["reason"] for entry in data["published_not_compared"]}
    assert reasons == {"design fuzzy not run"} and len(data["published"]) == 2   # the passive car's two figures
    assert "--design passive" in (out / "report.md").read_text()


@pytest.mark.parametrize("command", ["simulate", "report", "gain"])
def test_every_command_that_runs_designs_takes_the_option(command, capsys):
    with pytest.raises(SystemExit):
        main([command, "--help"])
    assert "--design NAME" in capsys.readouterr().out
