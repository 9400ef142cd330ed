"""Compiling an exported law: the host check against the vectors, and the Cortex-M4F build.

:func:`check_law` compiles ``NAME.c`` and ``NAME_test.c`` with the system's C compiler
(:func:`mrcontrol.compiled.compiler_command`) under :data:`WARNINGS` (``-std=c99 -Wall -Wextra -Werror
-pedantic``: every warning is an error) and runs the test on ``NAME_vectors.csv``: in double precision the
outputs must equal the evaluator's within :data:`TOLERANCE` relative at every sample; in single precision
the largest difference is reported. The test also times the step on the host.

:func:`cortex_m4f_sizes` compiles the single-precision ``NAME.c`` with ``arm-none-eabi-gcc`` for a
Cortex-M4F (:data:`CORTEX_M4F`) and reads its text, data and bss bytes (``arm-none-eabi-size``); where
the cross compiler is not found it says so in one line and gives no figures.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

from ..compiled import compiler_command
from ..errors import UserError

__all__ = ["ARM_COMPILER", "CORTEX_M4F", "OPTIMIZATION", "TOLERANCE", "WARNINGS", "Compiler", "arm_compiler",
           "check_law", "cortex_m4f_sizes", "host_compiler", "host_sizes"]

#: every exported file compiles with these: C99, every warning an error
WARNINGS = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic")
#: the host build's optimisation (the time per step is measured with it)
OPTIMIZATION = "-O2"
#: the largest relative difference from the evaluator's outputs a double-precision export may have
TOLERANCE = 1e-12
#: the cross compiler looked for, and its flags for a Cortex-M4F with its single-precision FPU
ARM_COMPILER = "arm-none-eabi-gcc"
CORTEX_M4F = ("-mcpu=cortex-m4", "-mthumb", "-mfloat-abi=hard", "-mfpu=fpv4-sp-d16", "-O2")
#: s: the longest a compiled test may run (its timing loop runs 0.2 s)
_TEST_TIMEOUT = 600


@dataclass(frozen=True)
class Compiler:
    """A C compiler as a command and the flags every build takes."""

    command: tuple[str, ...]
    flags: tuple[str, ...]

    def run(self, arguments: list[str], what: str, cwd: Path) -> None:
        """Compile; a failure is one line naming ``what`` and the compiler's first error."""
        try:
            subprocess.run([*self.command, *self.flags, *arguments], cwd=cwd, check=True, capture_output=True,
                           text=True)
        except subprocess.CalledProcessError as error:
            lines = [line for line in (error.stderr or "").splitlines() if "error" in line] or \
                (error.stderr or "").splitlines() or [str(error)]
            raise UserError(f"compiling {what} with {' '.join(self.command)} failed: {lines[0].strip()}") from None
        except OSError as error:
            raise UserError(f"cannot run the C compiler {' '.join(self.command)}: {error}") from None


def host_compiler(what: str, optimization: str = OPTIMIZATION) -> Compiler:
    """The system's C compiler with :data:`WARNINGS` and ``optimization``; none found is one line
    naming ``what`` needed it and where it was looked for."""
    command = compiler_command()
    if command is None:
        chosen = os.environ.get("CC")
        where = f"$CC = {chosen!r} is not on PATH" if chosen else "no $CC, and none of cc, gcc, clang on PATH"
        raise UserError(f"{what} needs a C compiler: {where} ({os.environ.get('PATH', '')})")
    return Compiler(tuple(command), (*WARNINGS, optimization))


def arm_compiler() -> Compiler | None:
    """``arm-none-eabi-gcc`` for a Cortex-M4F (:data:`CORTEX_M4F`), or None where it is not on PATH."""
    found = shutil.which(ARM_COMPILER)
    return None if found is None else Compiler((found,), (*WARNINGS, *CORTEX_M4F))


def check_law(sources: Path, build: Path, identifier: str, precision: str, compiler: Compiler,
              seconds: float = 0.2) -> dict:
    """Compile ``NAME.c`` and ``NAME_test.c`` of folder ``sources`` in folder ``build`` and replay
    ``NAME_vectors.csv`` (module docstring).

    Returns
    -------
    dict
        ``samples``, ``max_absolute``, ``max_relative`` (and ``sample``, ``output`` where it is),
        ``ns_per_step`` (the host's time per step), ``host_size`` (:func:`host_sizes` of ``NAME.o``),
        ``compiler``, ``flags``, ``tolerance`` (``None`` in single precision) and ``passed``.
    """
    obj = build / f"{identifier}.o"
    if not obj.exists():
        compiler.run(["-fPIC", "-c", str(sources / f"{identifier}.c"), "-o", str(obj)], f"{identifier}.c", build)
    test = build / f"{identifier}_test"
    compiler.run(["-I", str(sources), str(sources / f"{identifier}_test.c"), str(obj), "-lm", "-o", str(test)],
                 f"{identifier}_test.c", build)
    try:
        result = subprocess.run([str(test), str(sources / f"{identifier}_vectors.csv"), "-1", str(seconds)],
                                capture_output=True, text=True, timeout=_TEST_TIMEOUT, cwd=build)
    except (OSError, subprocess.TimeoutExpired) as error:
        raise UserError(f"running {identifier}_test failed: {error}") from None
    if result.returncode not in (0, 1):
        raise UserError(f"{identifier}_test failed (exit {result.returncode}): {result.stderr.strip()}")
    figures = json.loads(result.stdout.replace("inf", "Infinity"))  # C's printf of HUGE_VAL (a NaN output)
    figures.pop("sink", None)
    figures["host_size"] = host_sizes(obj)
    tolerance = TOLERANCE if precision == "double" else None
    figures.update(compiler=" ".join(compiler.command), flags=" ".join(compiler.flags), precision=precision,
                   tolerance=tolerance,
                   passed=bool(tolerance is None or figures["max_relative"] <= tolerance))
    return figures


def host_sizes(obj: Path) -> dict:
    """The text, data and bss bytes of the host's object ``obj`` (``size``, GNU binutils' or the system's), or
    ``{"skipped": reason}`` where no ``size`` is found or it cannot read the object."""
    size = shutil.which("size")
    if size is None:
        return {"skipped": "size not found on PATH: no host code size"}
    try:
        output = subprocess.run([size, str(obj)], capture_output=True, text=True, check=True).stdout.splitlines()
        text, data, bss = (int(value) for value in output[1].split()[:3])
    except (OSError, subprocess.CalledProcessError, IndexError, ValueError):
        return {"skipped": f"{size} could not read {obj.name}: no host code size"}
    return {"text": text, "data": data, "bss": bss}


def cortex_m4f_sizes(source: Path, build: Path, identifier: str) -> dict:
    """The text, data and bss bytes of the single-precision ``source`` (``NAME.c``) compiled for a
    Cortex-M4F, or ``{"skipped": reason}`` where ``arm-none-eabi-gcc`` (or its ``size``) is not found."""
    compiler = arm_compiler()
    if compiler is None:
        return {"skipped": f"{ARM_COMPILER} not found on PATH: no Cortex-M4F build "
                           "(apt-get install gcc-arm-none-eabi libnewlib-arm-none-eabi)"}
    size = shutil.which("arm-none-eabi-size") or str(Path(compiler.command[0]).with_name("arm-none-eabi-size"))
    if not Path(size).exists():
        return {"skipped": "arm-none-eabi-size not found beside arm-none-eabi-gcc: no Cortex-M4F sizes"}
    build.mkdir(parents=True, exist_ok=True)
    obj = build / f"{identifier}_m4f.o"
    compiler.run(["-I", str(source.parent), "-c", str(source), "-o", str(obj)], f"{source.name} for a Cortex-M4F",
                 build)
    output = subprocess.run([size, str(obj)], capture_output=True, text=True, check=True).stdout.splitlines()
    text, data, bss = (int(value) for value in output[1].split()[:3])
    figures = {"compiler": compiler.command[0], "flags": " ".join(compiler.flags), "text": text, "data": data,
               "bss": bss}
    nm = Path(size).with_name("arm-none-eabi-nm")
    if nm.exists():   # what it calls from the C library: float forms only (no __aeabi_d* double helpers)
        listed = subprocess.run([str(nm), "-u", str(obj)], capture_output=True, text=True).stdout.split()
        figures["calls"] = sorted({word for word in listed if word != "U"})
    return figures
