"""Software in the loop (issue 22, items 3 and 6): a design's exported C run by the evaluator in place of its
CasADi law, and the design report's section of exported designs.

In double precision the exported C computes what the CasADi law does: every index of the design run in the loop
must equal its CasADi law's within 1e-9 relative (mrcontrol.study.sil.TOLERANCE); in single precision the moves
are reported. What runs is checked first: a folder that is not an export, an export of another design, of
another file or of a changed design (its digest) is one line, exit 2. The loops run on CasADi's virtual machine
over short runs; the tests skip, with the reason, where no C compiler is found (the exported C must be compiled).
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import replace
from pathlib import Path

import pytest

from mrcontrol.cli import main
from mrcontrol.compiled import cache_contents, compiler_command
from mrcontrol.errors import UserError
from mrcontrol.export import export_design, export_figures
from mrcontrol.params import ParameterError
from mrcontrol.report import build_report
from mrcontrol.study import RunOptions, load_study
from mrcontrol.study.sil import (TOLERANCE, agreement, design_digest, exports_in, read_export, sil_designs,
                                 with_exports)

ROOT = Path(__file__).resolve().parents[1]
QUARTER = ROOT / "designs/controllers_quarter.toml"
STUTZ = ROOT / "designs/stutz2011.toml"
BENCHMARK = ROOT / "designs/benchmark_quarter_skyhook.toml"
#: short runs on the virtual machine
SHORT = RunOptions(compile=False, duration=0.4)
#: the rigid scenario the export is built for, and a flexible one (the same law on another vehicle)
STUTZ_SCENARIOS = ["paved_rigid", "paved_flexible"]

pytestmark = pytest.mark.skipif(compiler_command() is None,
                                reason="no C compiler found ($CC, cc, gcc, clang): the exported C cannot run")


def export(study, design, out, **options):
    """export_design with a short run of the vectors (nothing compiled: the loop compiles the C it runs)."""
    return export_design(study, design, out, **{"duration": 0.1, **options})


@pytest.fixture(scope="module")
def exports(tmp_path_factory):
    """The skyhook of controllers_quarter in double and single precision, and MR-LQG of stutz2011 in double,
    one folder each (and a folder holding the two skyhook-free ones)."""
    root = tmp_path_factory.mktemp("exports")
    quarter, stutz = load_study(QUARTER), load_study(STUTZ)
    export(quarter, "skyhook", root / "skyhook")
    export(quarter, "skyhook", root / "single" / "skyhook", precision="single")
    export(quarter, "groundhook", root / "groundhook")
    export(stutz, "MR-LQG", root / "lqg" / "mr_lqg")
    return root


def one_error_line(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    return err[0]


# --- double precision: the indices of the CasADi law -----------------------------------------------------------


def test_the_skyhook_in_the_loop_gives_its_casadi_laws_indices(exports):
    study = with_exports(load_study(QUARTER), exports / "skyhook")
    assert sil_designs(study) == ("skyhook",)
    loop = study.closed_loop("skyhook", options=SHORT)
    # the C runs: the loop's law calls the library, on the virtual machine
    assert [f.class_name() for f in loop.law.function.find_functions()] == ["External"] and not loop.compile
    found = agreement(study.only(["skyhook"]), None, SHORT)["skyhook"]
    assert found["precision"] == "double" and found["tolerance"] == TOLERANCE == 1e-9
    assert found["agrees"] and found["largest_relative"] <= 1e-9
    moves = found["scenarios"]["iso_c_20"]["signals"]["body_acceleration"]["rms"]
    assert moves["casadi"] > 0 and abs(moves["sil"] - moves["casadi"]) <= 1e-9 * moves["casadi"]


def test_mr_lqg_in_the_loop_gives_its_casadi_laws_indices_on_a_rigid_and_a_flexible_car(exports):
    study = with_exports(load_study(STUTZ), exports / "lqg")   # a folder of exports: the one it holds
    assert sil_designs(study) == ("MR-LQG",)
    found = agreement(study.only(["MR-LQG"]), STUTZ_SCENARIOS, RunOptions(compile=False, duration=0.3))["MR-LQG"]
    assert set(found["scenarios"]) == set(STUTZ_SCENARIOS)
    assert found["agrees"] and found["largest_relative"] <= TOLERANCE
    assert "comfort" in found["scenarios"]["paved_rigid"] or found["scenarios"]["paved_rigid"]["signals"]


def test_single_precision_reports_how_far_each_index_moved(exports):
    study = with_exports(load_study(QUARTER), exports / "single")
    found = agreement(study.only(["skyhook"]), None, SHORT)["skyhook"]
    assert found["precision"] == "single" and found["tolerance"] is None and found["agrees"] is None
    signals = found["scenarios"]["iso_c_20"]["signals"]
    for indices in signals.values():
        for move in indices.values():
            assert set(move) == {"casadi", "sil", "moved", "relative"} and math.isfinite(move["relative"])
    assert found["largest_relative"] == max(m["relative"] for i in signals.values() for m in i.values())


def test_single_precision_of_a_continuous_law_moves(tmp_path):
    """The inverse damper model makes the command continuous: float's round-off reaches the indices."""
    study = load_study(QUARTER, {"designs.skyhook.force_map": "inverse"})
    export(study, "skyhook", tmp_path / "single", precision="single")
    found = agreement(with_exports(study, tmp_path / "single").only(["skyhook"]), None, SHORT)["skyhook"]
    assert 0 < found["largest_relative"] < 1e-3


# --- mrcontrol simulate --sil, and the design key --------------------------------------------------------------


def test_simulate_sil_json_gives_the_runs_of_the_c_and_how_far_they_moved(exports, capsys):
    assert main(["simulate", str(QUARTER), "--sil", str(exports / "skyhook"), "--duration", "0.3", "--no-compile",
                 "--json", "--quiet", "--scenario", "iso_c_20"]) == 0
    output = json.loads(capsys.readouterr().out)
    assert set(output["sil"]) == {"skyhook"}
    found = output["sil"]["skyhook"]
    assert found["agrees"] and found["export"] == str(exports / "skyhook")
    skyhook = next(d for d in output["scenarios"][0]["designs"] if d["name"] == "skyhook")
    assert skyhook["indices"]["body_acceleration"]["rms"] == \
        found["scenarios"]["iso_c_20"]["signals"]["body_acceleration"]["rms"]["sil"]


def test_simulate_without_sil_says_nothing_of_it(capsys):
    assert main(["simulate", str(BENCHMARK), "--duration", "0.2", "--no-compile", "--json", "--quiet"]) == 0
    assert "sil" not in json.loads(capsys.readouterr().out)


def write_with_key(folder: Path, sil: str = "exports/skyhook") -> Path:
    """benchmark_quarter_skyhook.toml in ``folder`` (its files by absolute path) with ``sil`` on its skyhook."""
    text = BENCHMARK.read_text().replace('"../models', f'"{ROOT}/models')
    text = text.replace("[designs.skyhook]\n", f'[designs.skyhook]\nsil = "{sil}"\n')
    path = folder / "with_key.toml"
    path.write_text(text)
    return path


def test_the_design_key_runs_the_export_relative_to_the_design_file(tmp_path, capsys):
    path = write_with_key(tmp_path)
    study = load_study(path)
    assert study.designs["skyhook"].sil == tmp_path / "exports/skyhook"
    result = export(study, "skyhook", tmp_path / "exports/skyhook")   # its CasADi law exports, sil key or not
    assert result["design_digest"] == design_digest(study, "skyhook")
    assert main(["simulate", str(path), "--duration", "0.3", "--no-compile", "--json", "--quiet"]) == 0
    found = json.loads(capsys.readouterr().out)["sil"]["skyhook"]
    assert found["agrees"] and found["largest_relative"] <= TOLERANCE


def test_the_digest_does_not_depend_on_the_folder_the_file_is_read_from(monkeypatch):
    monkeypatch.chdir(ROOT)
    relative = design_digest(load_study("designs/stutz2011.toml"), "MR-LQG")   # design_model = "../models/..."
    monkeypatch.chdir("/")
    assert design_digest(load_study(STUTZ), "MR-LQG") == relative


# --- what is refused: one line, exit 2 -------------------------------------------------------------------------


def test_a_folder_that_is_not_an_export_is_one_line(tmp_path, capsys):
    (tmp_path / "notes").mkdir()
    (tmp_path / "notes" / "README.md").write_text("# notes\n")
    for folder, said in ((tmp_path / "empty", "no such folder"), (tmp_path, "not an export"),
                         (tmp_path / "notes", "not an export")):
        assert main(["simulate", str(QUARTER), "--sil", str(folder), "--duration", "0.2", "--quiet"]) == 2
        assert said in one_error_line(capsys)
    with pytest.raises(UserError, match="not an export"):
        read_export(tmp_path / "notes")


def test_an_export_of_another_design_is_one_line(exports, tmp_path, capsys):
    # a design this file does not have
    assert main(["simulate", str(QUARTER), "--sil", str(exports / "lqg"), "--duration", "0.2", "--quiet"]) == 2
    assert "which" in (line := one_error_line(capsys)) and "has no design of" in line
    # the design key of skyhook naming groundhook's export
    path = write_with_key(tmp_path, str(exports / "groundhook"))
    assert main(["simulate", str(path), "--duration", "0.2", "--quiet", "--no-compile"]) == 2
    assert "not of design 'skyhook'" in one_error_line(capsys)
    # a design of the same name in another file
    assert main(["simulate", str(BENCHMARK), "--sil", str(exports / "skyhook"), "--duration", "0.2", "--quiet",
                 "--no-compile"]) == 2
    assert "of another file" in one_error_line(capsys)


def test_an_export_of_a_changed_design_is_one_line(exports, tmp_path, capsys):
    changed = QUARTER.read_text().replace('"../models', f'"{ROOT}/models').replace(
        "[designs.skyhook]\ncontroller = \"skyhook\"\nactuation = \"mr\"\nc_sky = 2500.0",
        "[designs.skyhook]\ncontroller = \"skyhook\"\nactuation = \"mr\"\nc_sky = 2000.0")
    assert "c_sky = 2000.0" in changed
    path = tmp_path / "controllers_quarter.toml"
    path.write_text(changed)
    assert main(["simulate", str(path), "--sil", str(exports / "skyhook"), "--duration", "0.2", "--quiet",
                 "--no-compile"]) == 2
    line = one_error_line(capsys)
    assert re.search(r"as it was \(digest [0-9a-f]{12}\.\.\.\), not as .* gives it now", line) and "export it again" \
        in line
    # an override is a changed design too
    with pytest.raises(UserError, match="gives it now"):
        with_exports(load_study(QUARTER, {"designs.skyhook.c_sky": 2400.0}), exports / "skyhook").closed_loop(
            "skyhook", options=SHORT)


def test_a_sil_key_on_a_bound_is_refused(tmp_path):
    text = QUARTER.read_text().replace('"../models', f'"{ROOT}/models').replace(
        "[designs.bound_mr]\n", '[designs.bound_mr]\nsil = "x"\n')
    path = tmp_path / "bound.toml"
    path.write_text(text)
    with pytest.raises(ParameterError, match="designs.bound_mr.sil"):
        load_study(path)


def test_the_library_is_the_caches(exports):
    study = with_exports(load_study(QUARTER), exports / "skyhook")
    study.closed_loop("skyhook", options=SHORT)
    owned, foreign = cache_contents()
    assert any(p.name.startswith("skyhook_sil-") and p.suffix == ".so" for p in owned)
    assert not any(p.name.startswith("skyhook_sil") for p in foreign)
    assert not any(p.suffix == ".so" for p in (exports / "skyhook").iterdir())   # nothing written in the export


def test_exports_in_reads_a_folder_of_exports(exports):
    assert sorted(exports_in(exports)) == ["groundhook", "skyhook"]
    assert list(exports_in(exports / "lqg")) == ["MR-LQG"]
    found = read_export(exports / "lqg" / "mr_lqg")
    assert (found.identifier, found.precision, found.sample_time, found.scenario) == \
        ("mr_lqg", "double", 0.0002, "paved_rigid")


# --- the design report's section of exported designs -----------------------------------------------------------


def test_the_report_section_of_exported_designs(tmp_path):
    study = load_study(BENCHMARK)
    report = build_report(study, options=RunOptions(compile=False, duration=0.5), exports=["skyhook"],
                          exporter=export_figures)
    found = report.exports["skyhook"]
    assert found["ns_per_step"] > 0 and found["host_size"]["text"] > 0 and found["check"]["passed"]
    assert found["sil"]["double"]["agrees"] and found["sil"]["double"]["largest_relative"] <= TOLERANCE
    assert found["sil"]["single"]["largest_relative"] >= 0 and "agrees" not in found["sil"]["single"]
    assert "text" in found["cortex_m4f"] or "skipped" in found["cortex_m4f"]
    assert report.to_json()["exports"] == report.exports
    texts = [getattr(block, "text", "") for block in report.blocks()]
    assert "Exported designs" in texts
    assert "exports" not in replace(report, exports={}).to_json()


def test_the_report_exports_only_when_asked(tmp_path):
    study = load_study(BENCHMARK)
    with pytest.raises(UserError, match="exporter"):
        build_report(study, options=SHORT, exports=["skyhook"])
    with pytest.raises(UserError, match="no causal design 'nothing'"):
        build_report(study, options=SHORT, exports=["nothing"], exporter=export_figures)
    text = BENCHMARK.read_text().replace('"../models', f'"{ROOT}/models') + '\n[report]\nexport = ["nothing"]\n'
    (tmp_path / "bad.toml").write_text(text)
    with pytest.raises(ParameterError, match="report.export"):
        load_study(tmp_path / "bad.toml")
    (tmp_path / "good.toml").write_text(text.replace('"nothing"', '"skyhook"'))
    assert load_study(tmp_path / "good.toml").report.export == ("skyhook",)


def test_report_export_command(tmp_path, capsys):
    out = tmp_path / "report"
    assert main(["report", str(BENCHMARK), "--out", str(out), "--duration", "0.5", "--no-compile", "--workers", "1",
                 "--quiet", "--export"]) == 0
    results = json.loads((out / "results.json").read_text())
    assert set(results["exports"]) == {"skyhook"} and "--export" in results["command"]
    assert "## Exported designs" in (out / "report.md").read_text()
