"""Compiled CasADi functions, kept in an on-disk cache: a second run compiles nothing.

:func:`compiled` generates the C code of a CasADi function, compiles it with the
system's C compiler into a shared library and loads it back (``casadi.external``).
The library is kept in the cache folder under a digest of the generated code, the
CasADi version and the compiler command with its flags, so the same loop built again,
in this process or another, in this run or the next, loads in milliseconds.
:func:`compiled_keyed` names the entry by a key the caller gives instead (a closed loop's: the step
it maps, :mod:`mrcontrol.closedloop.chunks`), so that finding it needs neither the function built nor
its code generated (0.3 s a loop of the flexible half car, in each worker of each run).

The cache folder is ``$MRCONTROL_CACHE_DIR`` where that is set, else the user's cache
folder (``platformdirs.user_cache_dir("mrcontrol")``: ``~/.cache/mrcontrol`` on
Linux). Filling it is safe from several processes at once: each entry is compiled
under a lock, to a temporary name, then renamed into place with a sidecar holding its
SHA-256; an entry whose library does not match its sidecar (truncated, corrupt) is
rebuilt, and that is said on standard error. ``mrcontrol cache info|clear`` shows and
empties the folder: the cache deletes only what it wrote and can recognise as its own (its names, a
library with its sidecar, a sidecar, an empty lock, a bound's solution file), never a file or folder it
did not create, which it names instead (:func:`cache_contents`).

Whether loops are compiled by default (:func:`default_compile`): ``$MRCONTROL_COMPILE``
(``1`` or ``0``) where that is set, else whenever a C compiler is found (``$CC``, else
``cc``, ``gcc`` or ``clang`` on the path); without one, the CasADi virtual machine
runs the same arithmetic, and one line on standard error says so.

The flags (:data:`FLAGS`) were chosen by measurement: compile time against run time
(the table in docs/closedloop.md).

Examples
--------
>>> import casadi
>>> x = casadi.SX.sym("x", 2)
>>> doubled = casadi.Function("doubled", [x], [2 * x])
>>> fast = compiled(doubled) if default_compile() else doubled
>>> [float(v) for v in fast([1.0, 2.0]).full().ravel()]
[2.0, 4.0]
"""

from __future__ import annotations

import contextlib
import errno
import hashlib
import json
import os
import re
import shlex
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path

import casadi as ca

from .errors import UserError
from .execution import say_doing

__all__ = ["CACHE_ENV", "COMPILERS", "COMPILE_ENV", "FLAGS", "cache_contents", "cache_entries", "cache_folder",
           "cache_info", "cached_library", "clear_cache", "compiled", "compiled_keyed", "compiler_command",
           "default_compile", "say"]

#: Environment variable naming the cache folder.
CACHE_ENV = "MRCONTROL_CACHE_DIR"
#: Environment variable setting the default of ``compile`` ("1": compile, "0": virtual machine).
COMPILE_ENV = "MRCONTROL_COMPILE"
#: Compiler flags (docs/closedloop.md: compile time against run time).
FLAGS = ("-O2",)
#: The compilers looked for on the path, in order, where ``$CC`` is not set.
COMPILERS = ("cc", "gcc", "clang")

_SAID: set[str] = set()


def say(message: str) -> None:
    """Print ``message`` on standard error, once per process."""
    if message not in _SAID:
        _SAID.add(message)
        print(f"mrcontrol: {message}", file=sys.stderr, flush=True)


def cache_folder() -> Path:
    """The cache folder: ``$MRCONTROL_CACHE_DIR``, else the user's cache folder for mrcontrol."""
    chosen = os.environ.get(CACHE_ENV)
    if chosen:
        return Path(chosen).expanduser()
    import platformdirs

    return Path(platformdirs.user_cache_dir("mrcontrol", appauthor=False))


def compiler_command() -> list[str] | None:
    """The C compiler as a command (``$CC``, else the first of :data:`COMPILERS` found), or None."""
    chosen = os.environ.get("CC")
    if chosen:
        words = shlex.split(chosen)
        return words if words and shutil.which(words[0]) else None
    for name in COMPILERS:
        found = shutil.which(name)
        if found:
            return [found]
    return None


def default_compile() -> bool:
    """Whether loops are compiled when nothing asks otherwise (see the module's notes)."""
    chosen = os.environ.get(COMPILE_ENV, "").strip()
    if chosen in ("0", "1"):
        return chosen == "1"
    if compiler_command() is None:
        say("no C compiler found ($CC, cc, gcc, clang): closed loops run on the CasADi virtual machine "
            "(slower; install a C compiler or set CC to compile them)")
        return False
    return True


def _digest(code: str, command: list[str]) -> str:
    identity = json.dumps({"casadi": ca.__version__, "compiler": command, "flags": FLAGS,
                           "python": sys.implementation.cache_tag})
    return hashlib.sha256((identity + "\n" + code).encode()).hexdigest()[:32]


def _file_digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@contextlib.contextmanager
def _locked(path: Path):
    """An exclusive lock on ``path`` (POSIX ``flock``; elsewhere no lock: the rename keeps entries whole)."""
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX
        yield
        return
    with open(path, "a") as stream:
        fcntl.flock(stream, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(stream, fcntl.LOCK_UN)


def _valid(library: Path, sidecar: Path) -> bool:
    try:
        return json.loads(sidecar.read_text())["sha256"] == _file_digest(library)
    except (OSError, ValueError, KeyError, TypeError):
        return False


def _build(code: str, command: list[str], library: Path, sidecar: Path, name: str) -> None:
    """Compile ``code`` into ``library`` and write its sidecar, both under temporary names first: only whole
    files take their names (a full disk leaves neither, and no library without its sidecar)."""
    folder = library.parent
    with tempfile.TemporaryDirectory(dir=folder, prefix=".build-") as build:
        source = Path(build) / f"{name}.c"
        source.write_text(code)
        target = Path(build) / f"{name}.so"
        subprocess.run([*command, *FLAGS, "-shared", "-fPIC", "-o", str(target), str(source), "-lm"],
                       check=True, capture_output=True, text=True)
        digest = _file_digest(target)
        handle, temporary = tempfile.mkstemp(dir=folder, prefix=".sidecar-", suffix=".part")
        try:
            with os.fdopen(handle, "w") as stream:
                json.dump({"sha256": digest, "casadi": ca.__version__, "compiler": command, "flags": FLAGS,
                           "function": name}, stream)
            os.replace(target, library)
            os.replace(temporary, sidecar)
        except BaseException:
            with contextlib.suppress(OSError):
                os.unlink(temporary)
            raise


def _no_space(folder: Path, stderr: str = "") -> bool:
    """Whether a build in ``folder`` failed for a full disk: said by the compiler (``stderr``), or no block free."""
    if os.strerror(errno.ENOSPC) in stderr:
        return True
    try:
        status = os.statvfs(folder)
    except (OSError, AttributeError):   # pragma: no cover - not POSIX
        return False
    return status.f_blocks > 0 and status.f_bfree == 0


def _compiler_failure(name: str, folder: Path, error: subprocess.CalledProcessError) -> str:
    """What went wrong in a compile of ``name`` into ``folder``, in a few words (the first line the compiler says
    is an error, or the last), a full disk named as such."""
    text = error.stderr or ""
    if _no_space(folder, text):
        return f"cannot write the compiled {name} into the cache folder {folder} ({os.strerror(errno.ENOSPC)})"
    lines = text.strip().splitlines()
    detail = next((line.strip() for line in lines if "error" in line), lines[-1].strip() if lines else str(error))
    return f"compiling {name} failed ({detail})"


def _entry(folder: Path, name: str, code: str, command: list[str]) -> Path:
    """The library of ``code`` in the cache folder: ``NAME-DIGEST.so`` (its sidecar ``NAME-DIGEST.json``)."""
    return folder / f"{name}-{_digest(code, command)}.so"


def _cached(folder: Path, name: str, code: str, command: list[str], library: Path | None = None) -> Path:
    """The library of ``code`` from the cache (``library``, default :func:`_entry`'s), compiled first (under a
    lock) where it is not there or is not whole; raises what the compiler or the folder raise."""
    library = _entry(folder, name, code, command) if library is None else library
    sidecar = library.with_suffix(".json")
    folder.mkdir(parents=True, exist_ok=True)
    if not _valid(library, sidecar):
        say_doing(f"compiling {name}, {len(code) / 1e6:.2g} MB of C")   # the progress bar says it meanwhile
        try:
            with _locked(library.with_suffix(".lock")):
                if not _valid(library, sidecar):  # another process may have built it meanwhile
                    if library.exists() or sidecar.exists():
                        say(f"cache entry {library.name} is corrupt or incomplete: rebuilding it")
                    _build(code, command, library, sidecar, name)
        finally:
            say_doing("")
    return library


def cached_library(name: str, code: str) -> Path:
    """The shared library of C source ``code`` (one file, its functions exported: a software-in-the-loop
    shim around an exported law, :mod:`mrcontrol.study.sil`), kept in the cache as :func:`compiled`'s are
    (``NAME-DIGEST.so`` with its sidecar: ``mrcontrol cache`` shows and clears it).

    Raises
    ------
    UserError
        Where no C compiler is found, the cache folder cannot be written or the compiler fails: one line.
    """
    command = compiler_command()
    if command is None:
        raise UserError(f"compiling {name} needs a C compiler: no $CC, and none of {', '.join(COMPILERS)} on PATH")
    folder = cache_folder()
    try:
        return _cached(folder, name, code, command)
    except subprocess.CalledProcessError as error:
        raise UserError(f"{_compiler_failure(name, folder, error)} with {' '.join(command)}") from None
    except OSError as error:
        raise UserError(f"cannot use the cache folder {folder} ({error.strerror or error})") from None


def compiled(function: ca.Function, library: Path | None = None) -> ca.Function:
    """``function`` compiled to C and loaded from the cache (compiled first where it is not there).

    Falls back to ``function`` itself (the virtual machine), with one line on standard
    error, where no compiler is found, the cache folder cannot be written or the
    compiler fails. ``library``: the cache entry to keep it in (:func:`compiled_keyed`'s), default
    the one its generated code names.
    """
    command = compiler_command()
    if command is None:
        say("no C compiler found: running on the CasADi virtual machine")
        return function
    name = function.name()
    generator = ca.CodeGenerator(f"{name}.c", {"with_header": False})
    generator.add(function)
    code = generator.dump()
    folder = cache_folder()
    library = _entry(folder, name, code, command) if library is None else library
    try:
        _cached(folder, name, code, command, library)
        return ca.external(name, str(library))
    except subprocess.CalledProcessError as error:
        say(f"{_compiler_failure(name, folder, error)}: running on the CasADi virtual machine")
    except OSError as error:
        what = f"write the compiled {name} into" if error.errno in (errno.ENOSPC, errno.EDQUOT) else "use"
        say(f"cannot {what} the cache folder {folder} ({error.strerror or error}): running on the CasADi virtual "
            f"machine")
    except RuntimeError as error:  # casadi.external could not load the library
        say(f"cannot load {library} ({str(error).strip().splitlines()[-1]}): running on the CasADi virtual machine")
    return function


def compiled_keyed(name: str, key: str, build: Callable[[], ca.Function]) -> ca.Function:
    """:func:`compiled` of the function ``build()`` gives, its cache entry named by ``key`` (a text that
    determines the function's code: a digest of what it is built from) instead of by its generated code, so that
    finding it in the cache costs neither building the function nor generating its C; ``build`` is called only
    where the entry is not there (or cannot be loaded). The caller answers for ``key``: two functions of one key
    must be one function. ``name`` is the function's.

    Examples
    --------
    >>> import casadi
    >>> x = casadi.SX.sym("x")
    >>> built = []
    >>> def build():
    ...     built.append(1)
    ...     return casadi.Function("tripled", [x], [3 * x])
    >>> first = compiled_keyed("tripled", "3 x, once", build)
    >>> again = compiled_keyed("tripled", "3 x, once", build)   # found by its key: not built again
    >>> float(again(2.0)), len(built) <= (2 if compiler_command() is None else 1)   # none if the cache had it
    (6.0, True)
    """
    command = compiler_command()
    if command is None:
        return compiled(build())   # which says so
    folder = cache_folder()
    digest = _digest("keyed by\n" + key, command)
    library = folder / f"{name}-{digest}.so"
    if _valid(library, library.with_suffix(".json")):
        with contextlib.suppress(RuntimeError):   # not loadable: built and compiled again below
            return ca.external(name, str(library))
    function = build()
    if function.name() != name:
        raise ValueError(f"compiled_keyed: the function built is {function.name()!r}, not {name!r}")
    return compiled(function, library)


#: the names the cache writes: a compiled library, its sidecar and its lock (``NAME-DIGEST``), a bound's
#: solution or a preview law's run (``bound-DIGEST.npz``, ``preview-DIGEST.npz``, :mod:`mrcontrol.bound.cache`),
#: and the temporary names of each
_ENTRY = re.compile(r"^(?P<stem>[A-Za-z_][A-Za-z0-9_]*-[0-9a-f]{32})\.(?P<kind>so|json|lock)$")
_BOUND = re.compile(r"^(?P<kind>bound|preview)-[0-9a-f]{32}\.npz$")
_PART = re.compile(r"^\.(sidecar|bound)-[A-Za-z0-9_]+\.part$")
_BUILD = re.compile(r"^\.build-[A-Za-z0-9_]+$")
#: the keys of a bound's solution file and of a preview run's (mrcontrol.bound.cache)
_BOUND_KEYS = {"bound": {"commands", "objective", "status", "iterations", "seconds", "model_objective"},
               "preview": {"commands", "objective", "seconds", "per_sample", "worst_sample", "iterations"}}


def _sidecar_of(path: Path) -> dict | None:
    """The sidecar's content where ``path`` is one the cache wrote (a sha256 and the function named as its
    file), else None."""
    try:
        found = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(found, dict) or not isinstance(found.get("sha256"), str):
        return None
    return found if path.name.startswith(f"{found.get('function')}-") else None


def _is_bound_solution(path: Path, kind: str) -> bool:
    try:
        import numpy as np

        with np.load(path) as stored:
            return set(stored.files) == _BOUND_KEYS[kind]
    except (OSError, ValueError):
        return False


def _owned(path: Path) -> bool:
    """Whether the cache wrote ``path``: its name is one the cache gives, and its content is (a library
    with its sidecar beside it, a sidecar, an empty lock, a bound's solution, a temporary name of a build)."""
    name = path.name
    match = _ENTRY.match(name)
    if match and path.is_file():
        sidecar = path.with_name(f"{match['stem']}.json")
        if match["kind"] == "so":
            return _sidecar_of(sidecar) is not None
        if match["kind"] == "json":
            return _sidecar_of(path) is not None
        return path.stat().st_size == 0   # a lock is an empty file
    kept = _BOUND.match(name)
    if kept and path.is_file():
        return _is_bound_solution(path, kept["kind"])
    if _PART.match(name) and path.is_file():
        return True
    if _BUILD.match(name) and path.is_dir():   # a build's temporary folder: its C source and library only
        return all(item.is_file() and item.suffix in (".c", ".so") for item in path.iterdir())
    return False


def _folder_checked() -> Path:
    """The cache folder, refused in one line where it names something that is not a folder."""
    folder = cache_folder()
    if folder.exists() and not folder.is_dir():
        raise UserError(f"{CACHE_ENV}={folder}: not a folder (the cache folder of compiled loops and bounds' "
                        f"solutions); unset it or name a folder")
    return folder


def cache_contents() -> tuple[list[Path], list[Path]]:
    """``(what the cache wrote, what else is in its folder)``, each sorted; the cache's entries are its
    compiled libraries (with their sidecars and locks), the bounds' solutions and temporary build names."""
    folder = _folder_checked()
    if not folder.is_dir():
        return [], []
    owned: list[Path] = []
    foreign: list[Path] = []
    for path in sorted(folder.iterdir()):
        (owned if _owned(path) else foreign).append(path)
    return owned, foreign


def cache_entries() -> list[Path]:
    """The compiled libraries in the cache folder, and the clairvoyant bounds' solutions
    (``bound-*.npz``, :mod:`mrcontrol.bound.cache`): the entries the cache wrote."""
    owned, _ = cache_contents()
    return [path for path in owned if path.suffix in (".so", ".npz")]


def cache_info() -> dict:
    """The cache folder, its entries, their size in bytes, and the files in it the cache did not write."""
    owned, foreign = cache_contents()
    entries = [path for path in owned if path.suffix in (".so", ".npz")]
    return {"folder": str(cache_folder()), "entries": len(entries),
            "bytes": sum(path.stat().st_size for path in entries),
            "not_the_cache": [path.name for path in foreign]}


def clear_cache() -> tuple[int, list[str]]:
    """Delete what the cache wrote in its folder and nothing else; returns how many entries (compiled loops,
    bounds' solutions) it held, and the names of the files it left because it did not write them."""
    owned, foreign = cache_contents()
    count = sum(1 for path in owned if path.suffix in (".so", ".npz"))
    for path in owned:
        if path.is_dir():
            shutil.rmtree(path, ignore_errors=True)
        else:
            path.unlink(missing_ok=True)
    return count, [path.name for path in foreign]
