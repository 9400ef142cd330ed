"""Compiled loops by default, the on-disk cache, the fallback, and the commands that choose the path."""

import concurrent.futures
import json
import multiprocessing
import subprocess
import sys

import casadi as ca
import numpy as np
import pytest

from mrcontrol import compiled
from mrcontrol.cli import main
from mrcontrol.study import RunOptions, load_study
from mrcontrol.errors import UserError

BENCHMARK = "designs/benchmark_quarter_skyhook.toml"
needs_compiler = pytest.mark.skipif(compiled.compiler_command() is None, reason="no C compiler")


@pytest.fixture
def cache(tmp_path, monkeypatch):
    """A cache folder of the test's own, and a clean slate of one-line notices."""
    monkeypatch.setenv(compiled.CACHE_ENV, str(tmp_path / "cache"))
    monkeypatch.delenv(compiled.COMPILE_ENV, raising=False)
    monkeypatch.setattr(compiled, "_SAID", set())
    return tmp_path / "cache"


def _doubling(name="doubling"):
    x = ca.SX.sym("x", 3)
    return ca.Function(name, [x], [2 * x + 1])


@needs_compiler
def test_compiled_equals_the_virtual_machine_and_is_built_once(cache, monkeypatch):
    builds = []
    original = compiled._build
    monkeypatch.setattr(compiled, "_build", lambda *args: builds.append(args[-1]) or original(*args))
    study = load_study(BENCHMARK).with_overrides(duration=2.5)
    scenario = study.scenarios["iso_c_20"]
    by_vm = study.run(scenario, "skyhook", options=RunOptions(compile=False))
    first = study.run(scenario, "skyhook")              # compiles (the default where a compiler is)
    again = load_study(BENCHMARK).with_overrides(duration=2.5).run(scenario, "skyhook")  # loads
    assert len(builds) == 1 and len(list(cache.glob("*.so"))) == 1
    for name in by_vm.signals:                          # the same arithmetic: within 1e-6 (issue 11)
        scale = np.max(np.abs(by_vm[name])) or 1.0
        assert np.max(np.abs(first[name] - by_vm[name])) <= 1e-6 * scale
        np.testing.assert_array_equal(first[name], again[name])


@needs_compiler
def test_a_corrupt_entry_is_rebuilt_and_said(cache, capsys):
    x = np.array([1.0, 2.0, 3.0])
    assert np.allclose(compiled.compiled(_doubling())(x).full().ravel(), 2 * x + 1)
    library = next(cache.glob("*.so"))
    library.write_bytes(library.read_bytes()[:100])     # truncated, as by a crash mid-copy
    capsys.readouterr()
    assert np.allclose(compiled.compiled(_doubling())(x).full().ravel(), 2 * x + 1)
    assert "corrupt or incomplete: rebuilding it" in capsys.readouterr().err
    assert library.stat().st_size > 100


@needs_compiler
def test_a_keyed_entry_is_built_once_and_rebuilt_when_corrupt(cache, capsys):
    built = []

    def build():
        built.append(1)
        return _doubling("keyed")

    x = np.array([1.0, 2.0, 3.0])
    for _ in range(2):
        assert np.allclose(compiled.compiled_keyed("keyed", "first", build)(x).full().ravel(), 2 * x + 1)
    assert len(built) == 1                                 # found by its key: not built again
    compiled.compiled_keyed("keyed", "second", build)      # another key, another entry
    assert len(built) == 2 and len(list(cache.glob("keyed-*.so"))) == 2
    for library in cache.glob("keyed-*.so"):
        library.write_bytes(library.read_bytes()[:100])     # truncated, as by a crash mid-copy
    capsys.readouterr()
    assert np.allclose(compiled.compiled_keyed("keyed", "first", build)(x).full().ravel(), 2 * x + 1)
    assert len(built) == 3 and "corrupt or incomplete: rebuilding it" in capsys.readouterr().err
    with pytest.raises(ValueError, match="'keyed', not 'other'"):
        compiled.compiled_keyed("other", "third", build)


@needs_compiler
def test_a_compiled_loop_is_found_by_the_step_it_maps(cache, monkeypatch):
    """The compiled loop's cache entry is keyed by the step it maps (compiled_keyed): the same design's loop built
    again finds its library without mapping the step over the chunk or generating the C; another design (another
    step) is another entry; the runs are the same to the bit."""
    from mrcontrol.closedloop import chunks

    mapped = []
    original = chunks._mapped
    monkeypatch.setattr(chunks, "_mapped", lambda *args: mapped.append(args[1]) or original(*args))
    study = load_study(BENCHMARK).with_overrides(duration=0.5)
    scenario = study.scenarios["iso_c_20"]
    first = study.run(scenario, "skyhook")
    again = load_study(BENCHMARK).with_overrides(duration=0.5).run(scenario, "skyhook")
    assert mapped == [chunks.CHUNK]
    for name in first.signals:
        np.testing.assert_array_equal(first[name], again[name])
    study.run(scenario, "passive")
    assert len(mapped) == 2 and len(list(cache.glob("closed_loop-*.so"))) == 2


def _fill(folder: str) -> list[float]:
    return compiled.compiled(_doubling("shared"))(np.ones(3)).full().ravel().tolist()


@needs_compiler
def test_processes_fill_the_cache_at_once(cache):
    # forked workers: they inherit the cache folder and find this module's _fill by its name
    context = multiprocessing.get_context("fork")
    with concurrent.futures.ProcessPoolExecutor(max_workers=3, mp_context=context) as pool:
        results = list(pool.map(_fill, [str(cache)] * 6))
    assert results == [[3.0, 3.0, 3.0]] * 6
    assert len(list(cache.glob("shared-*.so"))) == 1
    assert not list(cache.glob(".build-*")) and not list(cache.glob("*.part"))


def test_without_a_compiler_the_vm_runs_and_one_line_says_so(cache, monkeypatch, capsys):
    monkeypatch.setenv("CC", "/nonexistent/cc")
    assert compiled.default_compile() is False
    study = load_study(BENCHMARK).with_overrides(duration=0.2)
    loop = study.closed_loop("skyhook")
    assert loop.compile is False
    loop.simulate(loop.time_grid(0.2))
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no C compiler found" in err[0] and "virtual machine" in err[0]
    assert compiled.compiled(_doubling()) .name() == "doubling"   # compiled() falls back too


def test_no_compile_and_the_design_key_choose_the_vm(cache, tmp_path, monkeypatch):
    monkeypatch.setenv(compiled.COMPILE_ENV, "1")
    assert load_study(BENCHMARK).closed_loop("skyhook").compile is True
    assert load_study(BENCHMARK).closed_loop("skyhook", options=RunOptions(compile=False)).compile is False
    text = open(BENCHMARK).read().replace('sample_rate = 1000.0', 'sample_rate = 1000.0\ncompile = false', 1)
    (tmp_path / "designs").mkdir()
    design = tmp_path / "designs" / "vm.toml"
    design.write_text(text.replace('"../models/', f'"{__import__("pathlib").Path("models").resolve()}/'))
    assert load_study(design).closed_loop("skyhook").compile is False
    bad = tmp_path / "designs" / "bad.toml"
    bad.write_text(design.read_text().replace("compile = false", 'compile = "no"'))
    with pytest.raises(UserError, match="compile.*true or false"):
        load_study(bad)


def _user_files(folder):
    """A user's own files in ``folder`` (issue 28: what ``cache clear`` once deleted), and their bytes."""
    files = {"my_project/thesis.tex": b"\\documentclass{article}", "settings.json": b'{"theme": "dark"}',
             "notes.txt": b"buy milk", "closed_loop-0123456789abcdef0123456789abcdef.so": b"not a library of ours",
             "closed_loop-0123456789abcdef0123456789abcdef.json": b'{"sha256": "0"}',
             "bound-0123456789abcdef0123456789abcdef.npz": b"not a solution", "x.lock": b""}
    for name, content in files.items():
        (folder / name).parent.mkdir(parents=True, exist_ok=True)
        (folder / name).write_bytes(content)
    return files


@needs_compiler
def test_cache_clear_deletes_only_its_own_entries(cache, capsys):
    # a compiled library with its sidecar and lock, and a bound's solution, written by the cache itself,
    # among a user's files, some with the cache's own names but not its content
    from mrcontrol.bound import BoundOptions, solve_cached
    from mrcontrol.closedloop import ClosedLoop
    from mrcontrol.controllers import Passive
    from mrcontrol.vehicles import load_vehicle

    compiled.compiled(_doubling())
    loop = ClosedLoop(load_vehicle("models/sosthene2018_quarter.toml"), actuators=("wheel",), controller=Passive(),
                      force_map="active", compile=False)
    time = loop.time_grid(0.01)
    solve_cached(loop, time, {"road": np.full(len(time), 1e-3)}, {"body_acceleration": 1.0}, None, loop.parameters(),
                 (np.array([-50.0]), np.array([50.0])), BoundOptions())
    ours = sorted(path.name for path in cache.iterdir())
    assert len(ours) == 4 and sum(name.startswith("bound-") for name in ours) == 1   # .so, .json, .lock, .npz
    files = _user_files(cache)
    assert main(["cache", "info", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["entries"] == 2 and sorted(info["not_the_cache"]) == sorted({name.split("/")[0] for name in files})
    assert main(["cache", "clear"]) == 0
    out = capsys.readouterr().out
    assert "removed 2 entries" in out and f"left {len(info['not_the_cache'])} files the cache did not write" in out
    assert not [name for name in ours if (cache / name).exists()]
    for name, content in files.items():            # every file of the user's, byte for byte
        assert (cache / name).read_bytes() == content, name


def test_a_cache_folder_that_is_a_file_is_refused(tmp_path, monkeypatch, capsys):
    impostor = tmp_path / "passwd"
    impostor.write_text("root:x:0:0")
    monkeypatch.setenv(compiled.CACHE_ENV, str(impostor))
    for action in ("info", "clear"):
        assert main(["cache", action]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and f"MRCONTROL_CACHE_DIR={impostor}: not a folder" in err[0]
    assert impostor.read_text() == "root:x:0:0"


def test_help_imports_nothing_heavy():
    """`mrcontrol --help` and each command's --help build their parsers without python-control,
    CasADi, scipy.signal or matplotlib (issue 11: --help under 0.5 s; the time is measured by
    benchmarks/startup.py, not here)."""
    code = ("import sys; from mrcontrol.cli import build_parser, COMMANDS; build_parser()\n"
            "heavy = [m for m in ('control', 'casadi', 'scipy.signal', 'matplotlib', 'scipy.integrate') "
            "if m in sys.modules]\nprint(heavy)")
    found = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert found.strip() == "[]"
