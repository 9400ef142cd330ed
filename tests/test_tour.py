"""The README's tour works verbatim on a fresh clone (issue 16).

:func:`tour` reads the commands of the README's "A short tour" block. The fast test
checks that every file a step reads is in a fresh clone (``git ls-files``) or written by
an earlier step (``--out``, ``--plot``, ``--signals-out``, ``>``). The run of every
command, verbatim, from a fresh copy of the clone, takes minutes (``report`` twice,
``bench``): it runs when ``MRCONTROL_TOUR=1`` (docs/ci.md).
"""

from __future__ import annotations

import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: the options whose value is a file a step writes
OUTPUTS = ("--out", "--plot", "--signals-out", ">")
#: what a file argument looks like
FILE = re.compile(r"^[\w./-]+\.(toml|csv|json|png)$")


def tour() -> list[list[str]]:
    """The commands of the README's tour, each as its words (continuation lines joined, comments dropped)."""
    text = (ROOT / "README.md").read_text()
    block = re.search(r"## A short tour\s+```sh\n(.*?)```", text, re.S)
    assert block, "README.md: no '## A short tour' block of sh"
    commands = []
    for line in block.group(1).replace("\\\n", " ").splitlines():
        words = shlex.split(line, comments=True)
        if words:
            commands.append(words)
    return commands


def files_of(words: list[str]) -> tuple[list[str], list[str]]:
    """``(read, written)``: the file arguments of a command."""
    read, written = [], []
    for before, word in zip([""] + words, words):
        if before in OUTPUTS:
            written.append(word)
        elif FILE.match(word):
            read.append(word)
    return read, written


def clone_files() -> set[str]:
    try:
        listed = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout: no fresh clone to compare with")
    files = set(listed.splitlines())
    # a folder of the clone that is a link into the package (designs/, models/, data/: mrcontrol.library) has the
    # files of its target under its own name
    for link in [path for path in files if (ROOT / path).is_symlink() and (ROOT / path).is_dir()]:
        target = (ROOT / link).resolve().relative_to(ROOT).as_posix() + "/"
        files.update(link + "/" + path[len(target):] for path in list(files) if path.startswith(target))
    return files


def test_every_step_reads_what_the_clone_or_an_earlier_step_has():
    present = clone_files()
    commands = tour()
    assert len(commands) >= 20 and all(words[0] == "mrcontrol" for words in commands)
    for words in commands:
        read, written = files_of(words)
        missing = [path for path in read if path not in present]
        assert not missing, f"README tour: {' '.join(words)!r} reads {missing}, which nothing before it makes"
        present.update(written)


def test_the_tour_reader_finds_inputs_and_outputs():
    assert files_of(shlex.split("mrcontrol comfort seat.csv --weighting Wk --json")) == (["seat.csv"], [])
    assert files_of(shlex.split("mrcontrol simulate a.toml --json > now.json")) == (["a.toml"], ["now.json"])
    assert files_of(["mrcontrol", "simulate", "d.toml", "--signals-out", "seat.csv"]) == (["d.toml"], ["seat.csv"])


@pytest.mark.skipif(os.environ.get("MRCONTROL_TOUR") != "1", reason="minutes: set MRCONTROL_TOUR=1 (docs/ci.md)")
def test_the_tour_runs_verbatim_from_a_fresh_clone(tmp_path):
    for name in clone_files():
        target = tmp_path / name
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(ROOT / name, target)
    env = {**os.environ, "PYTHONPATH": str(tmp_path)}
    for words in tour():
        redirect = words.index(">") if ">" in words else None
        argv = words[:redirect] if redirect is not None else words
        done = subprocess.run([sys.executable, "-m", "mrcontrol", *argv[1:]], cwd=tmp_path, env=env,
                              capture_output=True, text=True, timeout=900)
        assert done.returncode == 0, f"{' '.join(words)}: exit {done.returncode}\n{done.stderr[-2000:]}"
        assert "Traceback" not in done.stderr
        if redirect is not None:
            (tmp_path / words[redirect + 1]).write_text(done.stdout)
