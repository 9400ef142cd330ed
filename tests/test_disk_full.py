"""Out of disk (issue 28, item 4): a sweep, a report or an export that meets a full file system stops in one
line naming the path (exit 2, no traceback), leaves nothing half-written, and the cache of compiled loops
stays whole.

Each test mounts a small tmpfs of its own (root only: ``mount -t tmpfs -o size=...``), fills it to a few
pages from full, runs the command into it, and unmounts it at the end; where no tmpfs can be mounted (not
root, no permission, no ``mount``) the tests are skipped with the reason. The runs are short, on CasADi's
virtual machine (``--no-compile``), in this process where the code path is the command line's own
(:func:`mrcontrol.cli.main`), in a subprocess where the test is about the process (a pool of workers, the
cache's one-line messages).
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from mrcontrol.cli import main
from mrcontrol.compiled import compiler_command

ROOT = Path(__file__).resolve().parents[1]
BENCH = str(ROOT / "designs/benchmark_quarter_skyhook.toml")
PAGE = 4096
FULL = os.strerror(28)   # ENOSPC: "No space left on device"
SWEEP = ["sweep", BENCH, "--param", "scenarios.iso_c_20.speed=10:20:3", "--duration", "0.3", "--no-compile",
         "--quiet", "--workers", "1"]
REPORT = ["report", BENCH, "--duration", "0.3", "--no-compile", "--quiet", "--workers", "1"]


@pytest.fixture
def small_disk(tmp_path):
    """``mount(size)``: a new tmpfs of ``size`` (``"256k"``) under ``tmp_path``, unmounted at the test's end."""
    mounted: list[Path] = []

    def mount(size: str) -> Path:
        folder = tmp_path / f"disk{len(mounted)}"
        folder.mkdir()
        if shutil.which("mount") is None:
            pytest.skip("no mount command to make a small file system")
        done = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(folder)],
                              capture_output=True, text=True)
        if done.returncode != 0:
            pytest.skip(f"cannot mount a tmpfs here ({done.stderr.strip() or 'mount failed'}; it needs root)")
        mounted.append(folder)
        return folder

    yield mount
    for folder in reversed(mounted):
        if subprocess.run(["umount", str(folder)], capture_output=True).returncode != 0:
            subprocess.run(["umount", "-l", str(folder)], capture_output=True)


def fill(folder: Path, free: int) -> Path:
    """Fill ``folder``'s file system with one file, then free ``free`` bytes of it (whole pages on a tmpfs)."""
    path = folder / "fill"
    handle = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC)
    try:
        for chunk in (64 * PAGE, PAGE):
            try:
                while True:
                    os.write(handle, b"\0" * chunk)
            except OSError:
                pass
    finally:
        os.close(handle)
    os.truncate(path, max(0, path.stat().st_size - free))
    return path


def emptied(folder: Path) -> None:
    """Remove everything in ``folder`` (the mount point stays)."""
    for path in folder.iterdir():
        shutil.rmtree(path) if path.is_dir() else path.unlink()


def files(folder: Path) -> list[str]:
    """Everything in ``folder`` but the filling, hidden names (temporary files) included, sorted."""
    return sorted(str(path.relative_to(folder)) for path in folder.rglob("*") if path.name != "fill")


def one_line(capsys) -> str:
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


def test_a_sweep_on_a_full_disk_is_one_line_leaves_nothing_half_written_and_resumes(small_disk, tmp_path, capsys):
    reference = tmp_path / "reference"
    reference.mkdir()
    assert main([*SWEEP, "--out", str(reference / "s.csv"), "--plot", str(reference / "s.png")]) == 0
    expected = (reference / "s.csv").read_bytes()
    needed = sum(-(-path.stat().st_size // PAGE) for path in reference.iterdir()) + 3   # pages: outputs, journal, lock
    disk = small_disk("256k")
    met = set()
    # the disk full at every stage: the lock, the journal, the CSV, the figure (page by page at first)
    for pages in [*range(6), *range(6, needed + 1, 3)]:
        emptied(disk)
        fill(disk, pages * PAGE)
        capsys.readouterr()
        status = main([*SWEEP, "--out", str(disk / "s.csv"), "--plot", str(disk / "s.png")])
        if status == 0:
            assert files(disk) == ["s.csv", "s.png"], pages
            continue
        line = one_line(capsys)
        assert status == 2 and FULL in line and str(disk) in line, line
        met.add(line.split(": error: ", 1)[1].split(":", 1)[0].replace(str(disk), "DISK"))
        # nothing half-written: no temporary file, no CSV without its figure; the journal of the points finished
        assert files(disk) in ([], ["s.csv.journal"]), (pages, files(disk))
        if files(disk):
            (disk / "fill").unlink()   # space freed: --resume writes what an uninterrupted run writes
            assert main([*SWEEP, "--out", str(disk / "s.csv"), "--plot", str(disk / "s.png"), "--resume"]) == 0
            assert (disk / "s.csv").read_bytes() == expected and files(disk) == ["s.csv", "s.png"]
    # every output met the full disk at one of the levels (the figure last: its CSV was not left alone)
    assert {"--out DISK/s.csv", "DISK/s.csv.journal", "DISK/s.png"} <= met, met


def test_a_sweep_with_workers_whose_journal_meets_a_full_disk_stops_in_one_line(small_disk, tmp_path):
    disk = small_disk("256k")
    fill(disk, 2 * PAGE)   # the lock's note and the journal's first page: its records do not fit
    done = subprocess.run([sys.executable, "-m", "mrcontrol", "sweep", BENCH, "--param",
                           "scenarios.iso_c_20.seed=1:40:40", "--duration", "0.3", "--no-compile", "--quiet",
                           "--workers", "2", "--out", str(disk / "s.csv")], capture_output=True, text=True,
                          timeout=300)
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2 and len(lines) == 1 and "Traceback" not in done.stderr, done.stderr
    assert lines[0].startswith(f"mrcontrol sweep: error: {disk}/s.csv.journal: cannot be written ({FULL})")
    assert files(disk) in ([], ["s.csv.journal"])


def test_a_report_on_a_full_disk_leaves_the_previous_report_whole(small_disk, capsys):
    disk = small_disk("1m")
    assert main([*REPORT, "--out", str(disk / "rep")]) == 0
    before = {path.name: path.read_bytes() for path in (disk / "rep").iterdir()}
    size = sum(len(data) for data in before.values())
    for free in (0, PAGE, size // 3, size - 8 * PAGE):   # the new report's folder cut short at each stage
        (disk / "fill").unlink(missing_ok=True)
        fill(disk, free)
        capsys.readouterr()
        assert main([*REPORT, "--out", str(disk / "rep")]) == 2
        line = one_line(capsys)
        assert f"{disk}/rep" in line and FULL in line, line
        assert [p.name for p in disk.iterdir() if p.name != "fill"] == ["rep"]    # no temporary folder, no lock
        assert {path.name: path.read_bytes() for path in (disk / "rep").iterdir()} == before


def test_a_new_report_on_a_full_disk_leaves_nothing(small_disk, capsys):
    disk = small_disk("256k")
    for free in (0, 16 * PAGE, 40 * PAGE):
        emptied(disk)
        fill(disk, free)
        assert main([*REPORT, "--out", str(disk / "rep")]) == 2
        line = one_line(capsys)
        assert f"{disk}/rep" in line and FULL in line, line
        assert files(disk) == []


def test_an_export_on_a_full_disk_is_one_line_and_leaves_nothing(small_disk, capsys):
    disk = small_disk("256k")
    for free in (0, 4 * PAGE, 20 * PAGE):
        emptied(disk)
        fill(disk, free)
        capsys.readouterr()
        assert main(["export", BENCH, "--design", "skyhook", "--out", str(disk / "x")]) == 2
        line = one_line(capsys)
        assert line == f"mrcontrol export: error: {disk}/x: cannot be written ({FULL}); nothing was written", line
        assert files(disk) == []


def _digests(folder: Path) -> dict[str, str]:
    return {path.name: hashlib.sha256(path.read_bytes()).hexdigest() for path in folder.iterdir() if path.is_file()}


@pytest.mark.skipif(compiler_command() is None, reason="no C compiler: the loops are not compiled")
def test_a_compile_that_cannot_be_written_is_one_line_and_the_cache_stays_whole(small_disk, tmp_path):
    disk = small_disk("4m")
    env = {**os.environ, "MRCONTROL_CACHE_DIR": str(disk / "cache"), "MRCONTROL_COMPILE": "1"}

    def mrcontrol(*arguments):
        return subprocess.run([sys.executable, "-m", "mrcontrol", *map(str, arguments)], capture_output=True,
                              text=True, env=env, timeout=300)

    assert mrcontrol("simulate", BENCH, "--duration", "0.3").returncode == 0   # two loops compiled, kept
    kept = _digests(disk / "cache")
    assert sum(name.endswith(".so") for name in kept) == 2
    variant = tmp_path / "variant.toml"   # other loops (another sample rate): compiled anew, into a full disk
    variant.write_text(Path(BENCH).read_text().replace("sample_rate = 1000.0", "sample_rate = 500.0")
                       .replace('"../models/', f'"{ROOT}/models/'))
    for free in (0, 16 * PAGE):
        (disk / "fill").unlink(missing_ok=True)
        fill(disk, free)
        done = mrcontrol("simulate", variant, "--duration", "0.3")
        assert done.returncode == 0 and "Traceback" not in done.stderr, done.stderr   # the run goes on, on the VM
        said = [line for line in done.stderr.splitlines() if line.startswith("mrcontrol:")]
        assert said == [f"mrcontrol: cannot write the compiled closed_loop into the cache folder {disk}/cache "
                        f"({FULL}): running on the CasADi virtual machine"], done.stderr
        found = _digests(disk / "cache")
        assert {name: found[name] for name in kept} == kept                 # every entry there before, intact
        assert all(name.endswith(".lock") and (disk / "cache" / name).stat().st_size == 0
                   for name in set(found) - set(kept))                      # new: only the (empty) locks
        assert not [path for path in (disk / "cache").iterdir() if path.is_dir()]   # no build folder left
        info = mrcontrol("cache", "info", "--json")
        assert info.returncode == 0, info.stderr
        assert (json.loads(info.stdout)["entries"], json.loads(info.stdout)["not_the_cache"]) == (2, [])


def test_a_full_disk_met_where_no_writer_says_it_is_one_line_naming_the_file(tmp_path, capsys, monkeypatch):
    # the command line's net (mrcontrol.cli.main): an OSError of a full disk from any write, one line, exit 2
    import errno

    import mrcontrol.cli.road as road_command

    def full(profile, path):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))

    monkeypatch.setattr(road_command, "write_csv", full)
    out = tmp_path / "r.csv"
    assert main(["road", "iso8608", "--class", "C", "--duration", "1", "--out", str(out)]) == 2
    assert one_line(capsys) == f"mrcontrol road: error: {out}: cannot be written ({FULL})"
    monkeypatch.setattr(road_command, "write_csv", lambda profile, path: (_ for _ in ()).throw(OSError(5, "I/O")))
    with pytest.raises(OSError):                     # any other OSError is a bug's, and is left to raise
        main(["road", "iso8608", "--class", "C", "--duration", "1", "--out", str(out)])
