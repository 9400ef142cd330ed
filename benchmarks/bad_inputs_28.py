"""The bad inputs and rough handling of issue 28, a class per item, for ``benchmarks/bad_inputs.py``.

A long job meets what a real user's disk and a CI runner do to it: a cache folder full of the user's files
(``cache``), a parent killed by SIGKILL (``workers``), a folder that refuses files (``outputs``), a run of
hours (``estimates``), a full disk (``disk``), a run resumed (``resume``), two runs onto one output
(``locks``), a lost Dask worker (``dask``) and the rest of item 8 (``leftovers``). A plain case is classed
by :func:`bad_inputs.classify`; a case that acts on its run (kills it, fills its disk, starts a second one)
says its own outcome: ``ok`` where the run did what it should, else what went wrong (``left running``,
``different``, ``deleted``, ``half-written``, ``corrupted``), or ``skipped`` with the reason.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import signal
import stat
import subprocess
import sys
import textwrap
import threading
import time
from collections.abc import Callable
from pathlib import Path

QUARTER = "designs/benchmark_quarter_skyhook.toml"
VM = ["--duration", "0.3", "--no-compile"]
#: a sweep of 40 road seeds, each point a fraction of a second on the VM
SEEDS = ["sweep", QUARTER, "--param", "scenarios.iso_c_20.seed=1:40:40", *VM, "--quiet"]
PAGE = 4096

#: a case that acts on its run: ``(context) -> (outcome, the last line said)``
Action = Callable[["Context"], tuple[str, str]]


class Context:
    """What a case needs: the catalogue's folder, the environment of its runs, :func:`bad_inputs.classify`."""

    def __init__(self, folder: Path, env: dict, classify: Callable, limit: Callable):
        self.folder, self.env, self.classify, self.limit = folder, env, classify, limit

    def run(self, argv: list[str], env: dict | None = None, timeout: float = 180,
            **options) -> subprocess.CompletedProcess | None:
        """``python -m mrcontrol ARGV`` in the folder, its output captured; None where it ran out of time."""
        try:
            return subprocess.run([sys.executable, "-m", "mrcontrol", *map(str, argv)], cwd=self.folder,
                                  env={**self.env, **(env or {})}, capture_output=True, text=True, timeout=timeout,
                                  stdin=subprocess.DEVNULL, **options)
        except subprocess.TimeoutExpired:
            return None

    def start(self, argv: list[str], env: dict | None = None, **options) -> subprocess.Popen:
        """``python -m mrcontrol ARGV`` started in the folder, not waited for."""
        return subprocess.Popen([sys.executable, "-m", "mrcontrol", *map(str, argv)], cwd=self.folder,
                                env={**self.env, **(env or {})}, stdin=subprocess.DEVNULL, text=True, **options)

    def classed(self, argv: list[str], expected: str, env: dict | None = None) -> tuple[str, str]:
        """A plain case: run and class it."""
        result = self.run(argv, env)
        return self.classify(result, expected), last_line(result)


def last_line(result) -> str:
    """The last line a finished run said on standard error (cut at 160 characters)."""
    text = "(timed out)" if result is None else result.stderr if isinstance(result.stderr, str) else ""
    return (text.strip().splitlines() or [""])[-1][:160]


def _children(parent: int) -> list[int]:
    """The live processes whose parent is ``parent`` (Linux: /proc)."""
    found = []
    for entry in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = entry.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == parent and fields[0] != "Z":
            found.append(int(entry.parent.name))
    return found


def _alive(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def _digests(folder: Path) -> dict[str, str]:
    return {str(path.relative_to(folder)): hashlib.sha256(path.read_bytes()).hexdigest()
            for path in sorted(folder.rglob("*")) if path.is_file()}


# -- 0. the cache deletes only what it made ---------------------------------------------------------------
def _user_folder(folder: Path) -> Path:
    mine = folder / "my_cache"
    if not mine.exists():
        (mine / "my_project").mkdir(parents=True)
        (mine / "my_project" / "thesis.tex").write_text("\\documentclass{article}\n")
        (mine / "settings.json").write_text('{"theme": "dark"}\n')
        (mine / "notes.txt").write_text("remember the milk\n")
    return mine


def cache_clear_keeps_user_files(context: Context) -> tuple[str, str]:
    mine = _user_folder(context.folder)
    before = _digests(mine)
    result = context.run(["cache", "clear"], {"MRCONTROL_CACHE_DIR": str(mine)})
    if _digests(mine) != before:
        return "deleted", last_line(result)
    if result is None or result.returncode != 0 or "did not write" not in result.stdout:
        return context.classify(result, "ok"), last_line(result)
    return "ok", result.stdout.strip()[:160]


def cache_info_names_user_files(context: Context) -> tuple[str, str]:
    result = context.run(["cache", "info"], {"MRCONTROL_CACHE_DIR": str(_user_folder(context.folder))})
    if result is not None and result.returncode == 0 and "did not write" in result.stdout:
        return "warning", result.stdout.strip().splitlines()[-1][:160]
    return context.classify(result, "did not write"), last_line(result)


# -- 1. workers die with their parent ---------------------------------------------------------------------
def killed_parent(argv: list[str]) -> Action:
    def case(context: Context) -> tuple[str, str]:
        if not Path("/proc/self/stat").exists():
            return "skipped", "no /proc to list processes"
        process = context.start(argv, stderr=subprocess.DEVNULL, stdout=subprocess.DEVNULL)
        deadline, workers = time.monotonic() + 60, []
        while time.monotonic() < deadline and len(workers) < 2 and process.poll() is None:
            time.sleep(0.2)
            workers = _children(process.pid)
        if len(workers) < 2:
            process.kill()
            return "other", "no workers started"
        process.send_signal(signal.SIGKILL)
        process.wait(timeout=10)
        deadline = time.monotonic() + 5
        while time.monotonic() < deadline and any(_alive(pid) for pid in workers):
            time.sleep(0.1)
        left = [pid for pid in workers if _alive(pid)]
        for pid in left:
            os.kill(pid, signal.SIGKILL)
        return ("left running", f"{len(left)} workers alive 5 s after their parent") if left else \
            ("ok", f"{len(workers)} workers gone within 5 s of the parent's SIGKILL")
    return case


# -- 2. outputs: a read-only file system (the other cases are plain) --------------------------------------
def _mount(folder: Path, options: str) -> str | None:
    """Mount a tmpfs with ``options`` on ``folder``; the reason where it cannot be."""
    folder.mkdir(parents=True, exist_ok=True)
    if shutil.which("mount") is None:
        return "no mount command"
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(folder)], capture_output=True,
                          text=True)
    return None if done.returncode == 0 else f"cannot mount a tmpfs ({done.stderr.strip() or 'not root'})"


def _unmount(folder: Path) -> None:
    if subprocess.run(["umount", str(folder)], capture_output=True).returncode != 0:
        subprocess.run(["umount", "-l", str(folder)], capture_output=True)


def read_only(argv: list[str]) -> Action:
    def case(context: Context) -> tuple[str, str]:
        disk = context.folder / "read_only"
        reason = _mount(disk, "ro,size=64k")
        if reason:
            return "skipped", reason
        try:
            return context.classed([str(a).replace("RO", str(disk)) for a in argv], "error")
        finally:
            _unmount(disk)
    return case


# -- 3. say how long -------------------------------------------------------------------------------------
def says_how_long(argv: list[str]) -> Action:
    def case(context: Context) -> tuple[str, str]:
        process = context.start(argv, stderr=subprocess.PIPE, stdout=subprocess.DEVNULL)
        lines: list[str] = []
        reader = threading.Thread(target=lambda: lines.extend(process.stderr), daemon=True)
        reader.start()
        deadline = time.monotonic() + 90
        while time.monotonic() < deadline and process.poll() is None and not any("to run, about" in line
                                                                                 for line in lines):
            time.sleep(0.2)
        process.send_signal(signal.SIGTERM)
        process.wait(timeout=60)
        reader.join(timeout=10)
        said = next((line.strip() for line in lines if "to run, about" in line), "")
        return ("warning", said[:160]) if said else ("silent", "no estimate within 90 s")
    return case


# -- 4. out of disk --------------------------------------------------------------------------------------
def _fill(folder: Path, free: int) -> None:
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


def full_disk(argv: list[str], free: int, allowed: tuple[str, ...] = ()) -> Action:
    """``argv`` (``DISK`` for the small file system) with ``free`` bytes left: an error in one line naming the
    disk, and nothing in it but ``allowed`` (a journal of the points finished)."""
    def case(context: Context) -> tuple[str, str]:
        disk = context.folder / "disk"
        reason = _mount(disk, "size=256k")
        if reason:
            return "skipped", reason
        try:
            _fill(disk, free)
            result = context.run([str(a).replace("DISK", str(disk)) for a in argv])
            outcome = context.classify(result, "error")
            left = sorted(path.name for path in disk.iterdir() if path.name != "fill")
            if outcome == "error" and (str(disk) not in last_line(result) or not set(left) <= set(allowed)):
                return "half-written", f"left {left}: {last_line(result)}"
            return outcome, last_line(result)
        finally:
            _unmount(disk)
    return case


def full_cache(context: Context) -> tuple[str, str]:
    disk = context.folder / "cache_disk"
    reason = _mount(disk, "size=4m")
    if reason:
        return "skipped", reason
    try:
        env = {"MRCONTROL_CACHE_DIR": str(disk / "cache"), "MRCONTROL_COMPILE": "1"}
        first = context.run(["simulate", QUARTER, "--duration", "0.3"], env)
        kept = {name: digest for name, digest in _digests(disk / "cache").items() if name.endswith(".so")}
        if first is None or first.returncode != 0 or not kept:
            return "skipped", "no compiled loop to keep (no C compiler?)"
        variant = context.folder / "designs" / "rate500.toml"
        variant.write_text((context.folder / QUARTER).read_text().replace("sample_rate = 1000.0",
                                                                          "sample_rate = 500.0"))
        _fill(disk, 16 * PAGE)
        result = context.run(["simulate", variant, "--duration", "0.3"], env)
        found = _digests(disk / "cache")
        if any(found.get(name) != digest for name, digest in kept.items()):
            return "corrupted", "an entry there before changed"
        info = context.run(["cache", "info", "--json"], env)
        if info is None or info.returncode != 0 or json.loads(info.stdout)["not_the_cache"]:
            return "corrupted", last_line(info)
        said = [line for line in result.stderr.splitlines() if "cannot write the compiled" in line] if result else []
        if result is not None and result.returncode == 0 and len(said) == 1 and "Traceback" not in result.stderr:
            return "warning", said[0][:160]
        return context.classify(result, "cannot write the compiled"), last_line(result)
    finally:
        _unmount(disk)


# -- 5. resume -------------------------------------------------------------------------------------------
def _records(path: Path) -> int:
    """The whole records of the journal at ``path``, read only (0 where there is none yet)."""
    from mrcontrol.errors import UserError
    from mrcontrol.journal import _read

    try:
        lines = path.read_bytes().split(b"\n", 2)
        return len(_read(path, lines[1].decode())[0]) if len(lines) == 3 else 0
    except (OSError, UserError):
        return 0


def killed_and_resumed(context: Context) -> tuple[str, str]:
    whole, resumed = context.folder / "whole.csv", context.folder / "resumed.csv"
    first = context.run([*SEEDS, "--workers", "1", "--out", whole])
    if first is None or first.returncode != 0:
        return "other", last_line(first)
    process = context.start([*SEEDS, "--workers", "2", "--out", resumed], stderr=subprocess.DEVNULL)
    journal, deadline = Path(f"{resumed}.journal"), time.monotonic() + 60
    while time.monotonic() < deadline and process.poll() is None and _records(journal) < 10:
        time.sleep(0.1)
    process.send_signal(signal.SIGKILL)
    process.wait(timeout=10)
    time.sleep(1.0)   # its workers go with it (item 1), and their hold on the lock
    result = context.run([*SEEDS, "--workers", "2", "--out", resumed, "--resume"])
    if result is None or result.returncode != 0:
        return context.classify(result, "ok"), last_line(result)
    same = resumed.read_bytes() == whole.read_bytes()
    return ("ok" if same else "different"), f"resumed after a SIGKILL: {'identical' if same else 'differs'}"


def another_journal(context: Context) -> tuple[str, str]:
    out = context.folder / "other.csv"
    Path(f"{out}.journal").write_bytes(b"mrcontrol journal 1\nnot-this-run\n")
    return context.classed([*SEEDS, "--workers", "1", "--out", out, "--resume"], "error")


# -- 6. two at once --------------------------------------------------------------------------------------
def two_at_once(argv: list[str], lock: str) -> Action:
    def case(context: Context) -> tuple[str, str]:
        process = context.start(argv, stderr=subprocess.DEVNULL, stdout=subprocess.DEVNULL)
        held, deadline = context.folder / lock, time.monotonic() + 60
        while time.monotonic() < deadline and process.poll() is None and not held.exists():
            time.sleep(0.1)
        try:
            return context.classed(argv, "error")
        finally:
            process.send_signal(signal.SIGTERM)
            process.wait(timeout=60)
    return case


# -- 7. a lost Dask worker -------------------------------------------------------------------------------
LOST_WORKER = textwrap.dedent("""
    import os, signal
    import distributed
    from mrcontrol.study import RunOptions, load_study
    from mrcontrol.sweep import sweep
    study = load_study("designs/benchmark_quarter_skyhook.toml")
    grid = {"scenarios.iso_c_20.seed": list(range(1, 25))}
    serial = sweep(study, grid, options=RunOptions(compile=False, duration=0.5))
    killed = []
    options = {"n_workers": 3, "threads_per_worker": 1, "processes": True, "dashboard_address": None}
    with distributed.LocalCluster(**options) as cluster, distributed.Client(cluster) as client:
        pids = client.run(os.getpid)
        victim = sorted(pids)[0]
        def progress(done, total):
            if done == 6 and not killed:
                os.kill(pids[victim], signal.SIGKILL)
                killed.append(victim)
        rows = sweep(study, grid, options=RunOptions(compile=False, duration=0.5, executor=client.get_executor(),
                                                     progress=progress))
    print("same" if killed and rows == serial else "different")
""")


def lost_dask_worker(context: Context) -> tuple[str, str]:
    try:
        import distributed  # noqa: F401
    except ImportError:
        return "skipped", "no distributed (pip install 'mrcontrol[dask]')"
    try:
        result = subprocess.run([sys.executable, "-c", LOST_WORKER], cwd=context.folder, env=context.env,
                                capture_output=True, text=True, timeout=300)
    except subprocess.TimeoutExpired:
        return "runaway", "(timed out)"
    said = result.stdout.strip().splitlines()[-1:] or [""]
    if said == ["same"]:
        return "ok", "one of three workers killed mid-sweep: the rows are the serial sweep's"
    return ("different" if said == ["different"] else "traceback" if "Traceback" in result.stderr else "other",
            last_line(result))


# -- 8. leftovers ----------------------------------------------------------------------------------------
def umask_honoured(context: Context) -> tuple[str, str]:
    out = context.folder / "shared.csv"
    result = context.run(["road", "iso8608", "--class", "C", "--duration", "1", "--out", out],
                         preexec_fn=lambda: (context.limit(), os.umask(0o022)))
    if result is None or result.returncode != 0:
        return context.classify(result, "ok"), last_line(result)
    mode = stat.S_IMODE(out.stat().st_mode)
    return ("ok" if mode == 0o644 else f"mode {mode:o}"), f"{out.name}: mode {mode:o} under umask 022"


def terminated_report(context: Context) -> tuple[str, str]:
    process = context.start(["report", QUARTER, "--out", "terminated", "--realisations", "100000", "--workers", "2",
                             *VM, "--yes"], stderr=subprocess.PIPE, stdout=subprocess.DEVNULL)
    time.sleep(12.0)
    process.send_signal(signal.SIGTERM)
    _, err = process.communicate(timeout=60)
    tail = (err.strip().splitlines() or [""])[-1]
    if "Traceback" in err:
        return "traceback", next((line for line in err.splitlines() if "Error" in line), tail)[:160]
    good = process.returncode == 143 and tail == "mrcontrol report: interrupted (terminated)"
    return ("ok" if good else "other"), tail[:160]


def prepare(folder: Path) -> None:
    """The files the plain cases read, in the catalogue's folder."""
    (folder / "a_file.txt").write_text("not a folder\n")
    baseline = (folder / "benchmarks/baselines/controllers_quarter.json").read_text()
    first = '"rms": 1.65092205578902'
    assert first in baseline
    for name, value in (("string", '"0.5"'), ("negative", "-1.65"), ("nan", "NaN")):
        (folder / f"results_{name}.json").write_text(baseline.replace(first, f'"rms": {value}', 1))
    quarter = (folder / QUARTER).read_text()
    (folder / "models/heavy_quarter.toml").write_text((folder / "models/sosthene2018_quarter.toml").read_text()
                                                      .replace("mass = 280.0", "mass = 1e30", 1))
    designs = folder / "designs"
    (designs / "heavy.toml").write_text(quarter.replace("sosthene2018_quarter.toml", "heavy_quarter.toml"))
    (designs / "high_bump.toml").write_text(quarter.replace(
        'road = { kind = "iso8608", class = "C" }',
        'road = { kind = "bump", shape = "one_minus_cos", height = 0.5, width = 5.0, start = 0.1 }'))
    (designs / "noisy.toml").write_text(quarter.replace("seed = 1", "seed = 1\nnoise = 1e6"))


def cases(folder: Path) -> list[tuple[str, str, list[str] | Action, str]]:
    """``(class, what, argv or action, expected)``: expected is ``error``, a warning's pattern, or ``ok`` (an
    action's outcome)."""
    prepare(folder)
    return _items_0_to_3() + _items_4_to_8()


def _items_0_to_3() -> list[tuple[str, str, list[str] | Action, str]]:
    proc, bench = "/proc", ["--duration", "0.2"]
    return [
        # 0. the cache deletes only what it made
        ("cache", "cache clear beside a user's own files", cache_clear_keeps_user_files, "ok"),
        ("cache", "cache info beside a user's own files", cache_info_names_user_files, "did not write"),
        ("cache", "MRCONTROL_CACHE_DIR a file (info)",
         lambda c: c.classed(["cache", "info"], "error", {"MRCONTROL_CACHE_DIR": "/etc/passwd"}), "error"),
        ("cache", "MRCONTROL_CACHE_DIR a file (clear)",
         lambda c: c.classed(["cache", "clear"], "error", {"MRCONTROL_CACHE_DIR": "/etc/passwd"}), "error"),
        # 1. workers die with their parent
        ("workers", "sweep's parent SIGKILLed", killed_parent(
            ["sweep", QUARTER, "--param", "scenarios.iso_c_20.seed=1:400:400", "--workers", "2", "--no-compile",
             "--quiet", "--out", "killed.csv"]), "ok"),
        ("workers", "report's parent SIGKILLed", killed_parent(
            ["report", QUARTER, "--realisations", "3000", "--workers", "2", *VM, "--quiet", "--out", "killed"]),
         "ok"),
        # 2. every output checked before work starts
        ("outputs", "road --out /proc", ["road", "iso8608", "--class", "C", "--duration", "1", "--out",
                                         f"{proc}/r.csv"], "error"),
        ("outputs", "report --out /proc", ["report", QUARTER, *bench, "--out", f"{proc}/rep"], "error"),
        ("outputs", "sweep --out /proc", ["sweep", QUARTER, "--param", "scenarios.iso_c_20.speed=10:20:2", *bench,
                                          "--out", f"{proc}/s.csv"], "error"),
        ("outputs", "pareto --out /proc", ["pareto", QUARTER, "--axes", "body_acceleration.rms,tyre_deflection.rms",
                                           *bench, "--out", f"{proc}/f.csv"], "error"),
        ("outputs", "identify --out /proc", ["identify", "data/dyke_mr_damper_white_noise_0-50Hz.csv", "--model",
                                             "bingham", "--columns", "time=t,displacement=D:cm,command=Y,force=F",
                                             "--out", f"{proc}/d.toml"], "error"),
        ("outputs", "damper --plot /proc", ["damper", "models/dampers/lai_liao2002.toml", "--amplitude", "0.01",
                                            "--frequency", "2", "--plot", f"{proc}/l.png"], "error"),
        ("outputs", "simulate --signals-out /proc", ["simulate", QUARTER, *bench, "--signals-out", f"{proc}/x.csv"],
         "error"),
        ("outputs", "sweep --out through a file", ["sweep", QUARTER, "--param", "scenarios.iso_c_20.speed=10:20:2",
                                                   *bench, "--out", "a_file.txt/s.csv"], "error"),
        ("outputs", "road --out on a read-only file system", read_only(
            ["road", "iso8608", "--class", "C", "--duration", "1", "--out", "RO/r.csv"]), "error"),
        # 3. say how long; refuse an hour under CI
        ("estimates", "report of 100 000 realisations says how long", says_how_long(
            ["report", QUARTER, "--realisations", "100000", "--workers", "2", *VM, "--out", "long"]),
         "to run, about"),
        ("estimates", "sweep of hours under CI=true",
         lambda c: c.classed(["sweep", QUARTER, "--param", "scenarios.iso_c_20.seed=1:20000:20000", "--duration",
                              "60", "--no-compile", "--workers", "2", "--out", "hours.csv"], "error", {"CI": "true"}),
         "error"),
    ]


def _items_4_to_8() -> list[tuple[str, str, list[str] | Action, str]]:
    return [
        # 4. out of disk
        ("disk", "sweep onto a full disk", full_disk(
            ["sweep", QUARTER, "--param", "scenarios.iso_c_20.speed=10:20:3", *VM, "--workers", "1", "--quiet",
             "--out", "DISK/s.csv", "--plot", "DISK/s.png"], 12 * PAGE, ("s.csv.journal",)), "error"),
        ("disk", "sweep whose journal fills the disk", full_disk(
            [*SEEDS, "--workers", "2", "--out", "DISK/s.csv"], 2 * PAGE, ("s.csv.journal",)), "error"),
        ("disk", "report onto a full disk", full_disk(
            ["report", QUARTER, *VM, "--workers", "1", "--quiet", "--out", "DISK/rep"], 20 * PAGE), "error"),
        ("disk", "export onto a full disk", full_disk(
            ["export", QUARTER, "--design", "skyhook", "--out", "DISK/x"], 8 * PAGE), "error"),
        ("disk", "a compile into a full cache", full_cache, "cannot write the compiled"),
        # 5. resume
        ("resume", "sweep SIGKILLed halfway, then --resume", killed_and_resumed, "ok"),
        ("resume", "--resume with another run's journal", another_journal, "error"),
        ("resume", "--resume without a journal", ["sweep", QUARTER, "--param", "scenarios.iso_c_20.speed=10:20:2",
                                                  *VM, "--out", "fresh.csv", "--resume"], "to resume from"),
        # 6. two at once
        ("locks", "two sweeps onto one output", two_at_once(
            ["sweep", QUARTER, "--param", "scenarios.iso_c_20.seed=1:300:300", "--duration", "2", "--no-compile",
             "--workers", "1", "--quiet", "--out", "twice.csv"], "twice.csv.lock"), "error"),
        ("locks", "two reports into one folder", two_at_once(
            ["report", QUARTER, "--realisations", "200", "--workers", "1", *VM, "--quiet", "--out", "twice"],
            "twice.lock"), "error"),
        # 7. a lost Dask worker
        ("dask", "one of three Dask workers killed mid-sweep", lost_dask_worker, "ok"),
        # 8. the leftovers
        ("leftovers", "check: a string figure", ["check", "results_string.json", "--against",
                                                  "benchmarks/baselines/controllers_quarter.json"], "error"),
        ("leftovers", "check: a negative rms", ["check", "results_negative.json", "--against",
                                                 "benchmarks/baselines/controllers_quarter.json"], "error"),
        ("leftovers", "check: a NaN", ["check", "results_nan.json", "--against",
                                        "benchmarks/baselines/controllers_quarter.json"], "error"),
        ("leftovers", "damper --plot loops.txt", ["damper", "models/dampers/lai_liao2002.toml", "--amplitude", "0.01",
                                                  "--frequency", "2", "--plot", "loops.txt"], "error"),
        ("leftovers", "files follow the umask", umask_honoured, "ok"),
        ("leftovers", "a 1e30 kg body", ["simulate", "designs/heavy.toml", *VM], "warning: .*body.mass"),
        ("leftovers", "a 1e6 m bump (road)", ["road", "bump", "--height", "1e6", "--width", "1", "--duration", "1",
                                              "--out", "bump.csv"], "warning: .*height"),
        ("leftovers", "a 0.5 m bump (design)", ["simulate", "designs/high_bump.toml", *VM], "warning: .*road.height"),
        ("leftovers", "a noise of 1e6", ["simulate", "designs/noisy.toml", *VM], "warning: .*noise"),
        ("leftovers", "SIGTERM to a report of 100 000 realisations", terminated_report, "ok"),
    ]
