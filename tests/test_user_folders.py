"""A user's folder survives every command that writes a folder whole, byte for byte (issue 28, item 0's rule:
only what the toolbox wrote is replaced): ``mrcontrol export --out`` of a folder that is not an export is refused
in one line; an earlier export is replaced whole."""

from __future__ import annotations

from pathlib import Path

import pytest

from mrcontrol.cli import main
from mrcontrol.compiled import compiler_command

ROOT = Path(__file__).resolve().parents[1]
QUARTER = ROOT / "designs/controllers_quarter.toml"


def test_export_into_a_users_folder_is_refused_and_the_folder_survives(tmp_path, capsys):
    folder = tmp_path / "my_project"
    (folder / "thesis").mkdir(parents=True)
    (folder / "thesis" / "thesis.tex").write_text("\\chapter{MR dampers}\n")
    (folder / "notes.txt").write_bytes(b"keep me\n")
    status = main(["export", str(QUARTER), "--design", "skyhook", "--out", str(folder)])
    err = capsys.readouterr().err
    assert status == 2 and err.count("\n") == 1 and "is not an export" in err
    assert sorted(p.relative_to(folder).as_posix() for p in folder.rglob("*")) == ["notes.txt", "thesis",
                                                                                 "thesis/thesis.tex"]
    assert (folder / "notes.txt").read_bytes() == b"keep me\n"
    assert (folder / "thesis" / "thesis.tex").read_text() == "\\chapter{MR dampers}\n"


@pytest.mark.skipif(compiler_command() is None, reason="no C compiler found: mrcontrol export checks nothing else")
def test_an_earlier_export_is_replaced_whole(tmp_path, capsys):
    out = tmp_path / "sky"
    assert main(["export", str(QUARTER), "--design", "skyhook", "--out", str(out)]) == 0
    (out / "stale.txt").write_text("from before")
    assert main(["export", str(QUARTER), "--design", "skyhook", "--out", str(out)]) == 0
    capsys.readouterr()
    assert not (out / "stale.txt").exists() and (out / "skyhook.c").is_file()
