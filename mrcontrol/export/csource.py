"""The C of an exported law: CasADi's generated code, cut down to the law and wrapped in ``NAME_init``/``NAME_step``.

:func:`generated_code` asks CasADi's code generator (:class:`casadi.CodeGenerator`, ``casadi_real`` double
or float) for the exported function and keeps only what computes it: the function itself (``casadi_f0``,
with the functions it calls), CasADi's helpers and constant tables it uses, all made ``static``; CasADi's
entry points around it (``NAME_law_n_in``, ``_sparsity_in``, ``_work``, ``_checkout``... and its reference
counters) are left out. What is kept is checked: no mutable global (only ``static const`` data), no header
beside ``<math.h>``, no heap. Its unused arguments are marked ``(void)``, so that it compiles with
``-std=c99 -Wall -Wextra -Werror -pedantic``. In single precision each call of ``<math.h>`` takes its
``float`` form (``sinf``, ``fmaxf``...) and each constant its ``f`` suffix, so that a single-precision FPU
(a Cortex-M4F) computes in ``float`` throughout.

The work CasADi's function needs (pointer arrays, integer and real work vectors: an MX function's) are
arrays on the stack of ``NAME_step``; the controller's state is the caller's ``NAME_state``. So the
code has no static mutable data, allocates nothing and is re-entrant: one ``NAME_state`` per controller
instance.

:func:`header_text`, :func:`source_text` and :func:`test_text` write ``NAME.h``, ``NAME.c`` and
``NAME_test.c`` (the replay of the vectors, which prints the largest difference and the time per step).
The larger fixed C texts (the test harness, the FMU's wrapper) are templates of the package's ``templates/``
folder (:func:`c_template`).

Examples
--------
>>> import casadi as ca
>>> x, u = ca.SX.sym("x", 1), ca.SX.sym("u", 2)
>>> law = ca.Function("demo_law", [x, u], [x + u[0], ca.fmax(u[1] * x, 0)], ["state", "in"], ["next_state", "out"])
>>> code = generated_code(law, "single")
>>> code.entry, "fmaxf(" in code.code, "demo_law_n_in" in code.code
('casadi_f0', True, False)
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass
from importlib.resources import files
from string import Template

import casadi as ca

from .law import ExportedLaw

__all__ = ["C_TYPES", "MATH_FUNCTIONS", "PRECISIONS", "GeneratedCode", "c_number", "c_template",
           "generated_code", "header_text", "source_text", "test_text"]

#: the precisions a law exports in, and the C type of each
PRECISIONS = ("double", "single")
C_TYPES = {"double": "double", "single": "float"}

#: the <math.h> functions CasADi's code may call, whose float forms (name + "f") C99 declares
MATH_FUNCTIONS = ("acos", "acosh", "asin", "asinh", "atan", "atan2", "atanh", "cbrt", "ceil", "copysign", "cos",
                  "cosh", "erf", "erfc", "exp", "exp2", "expm1", "fabs", "fdim", "floor", "fma", "fmax", "fmin",
                  "fmod", "hypot", "log", "log10", "log1p", "log2", "pow", "remainder", "round", "sin", "sinh",
                  "sqrt", "tan", "tanh", "trunc")

_COMMENT = re.compile(r"/\*.*?\*/|//[^\n]*", re.S)
_FLOATING = re.compile(r"(?<![\w.])(\d+\.\d*(?:[eE][+-]?\d+)?|\.\d+(?:[eE][+-]?\d+)?|\d+[eE][+-]?\d+)(?![\w.])")
_MATH = re.compile(r"\b(" + "|".join(MATH_FUNCTIONS) + r")\s*\(")
_FORBIDDEN = re.compile(r"\b(malloc|calloc|realloc|free|printf|fprintf|abort|exit)\s*\(")


@dataclass(frozen=True)
class GeneratedCode:
    """CasADi's code of a function, cut down (module docstring): ``code`` defines the static function
    ``entry(arg, res, iw, w, mem)``; ``sizes`` are its work arrays' (``sz_arg, sz_res, sz_iw, sz_w``)."""

    code: str
    entry: str
    sizes: tuple[int, int, int, int]


def _items(text: str) -> list[tuple[str, str]]:
    """The top-level items of C source ``text``: ``("pp", line)`` for a preprocessor line, ``("comment",
    text)`` for a comment between items, ``("item", text)`` for a declaration or definition (to its ``;``
    or closing brace), comments and strings inside an item skipped over as such."""
    items: list[tuple[str, str]] = []
    i, n, depth, start = 0, len(text), 0, None
    while i < n:
        char = text[i]
        at_line_start = not text[text.rfind("\n", 0, i) + 1: i].strip()
        if start is None and depth == 0 and char == "#" and at_line_start:
            end = i
            while True:
                end = text.find("\n", end)
                end = n if end < 0 else end
                if end > 0 and text[end - 1] == "\\" and end < n:
                    end += 1
                    continue
                break
            items.append(("pp", text[i:end]))
            i = end + 1
            continue
        if text.startswith("/*", i):
            end = text.find("*/", i + 2)
            end = n if end < 0 else end + 2
            if start is None:
                items.append(("comment", text[i:end]))
            i = end
            continue
        if text.startswith("//", i):
            end = text.find("\n", i)
            end = n if end < 0 else end
            if start is None:
                items.append(("comment", text[i:end]))
            i = end
            continue
        if char in "\"'":
            j = i + 1
            while j < n and text[j] != char:
                j += 2 if text[j] == "\\" else 1
            i = j + 1
            continue
        if start is None:
            if char.isspace():
                i += 1
                continue
            start = i
        if char == "{":
            depth += 1
        elif char == "}":
            depth -= 1
            if depth == 0:
                j = i + 1
                while j < n and text[j] in " \t":
                    j += 1
                end = j + 1 if j < n and text[j] == ";" else i + 1
                items.append(("item", text[start:end]))
                start, i = None, end
                continue
        elif char == ";" and depth == 0:
            items.append(("item", text[start: i + 1]))
            start = None
        i += 1
    return items


def _name(item: str) -> tuple[str, bool]:
    """The name an item declares and whether it is a function definition."""
    head = item.split("{", 1)[0]
    if "(" in head and "=" not in head.split("(", 1)[0]:
        match = re.search(r"(\w+)\s*\(", head)
        return (match.group(1) if match else "", "{" in item)
    match = re.search(r"(\w+)\s*(?:\[[^\]]*\])*\s*(?:=|;)", head)
    return (match.group(1) if match else "", False)


def _parameters(item: str) -> list[str]:
    """The parameter names of a function definition."""
    head = item.split("{", 1)[0]
    inside = head[head.index("(") + 1: head.rindex(")")]
    names = []
    for parameter in inside.split(","):
        parameter = parameter.strip()
        if not parameter or parameter == "void":
            continue
        match = re.search(r"(\w+)\s*(?:\[[^\]]*\])*$", parameter)
        if match:
            names.append(match.group(1))
    return names


def _float_forms(code: str) -> str:
    """``code`` with each <math.h> call in its float form and each floating constant suffixed ``f``
    (comments left as they are)."""
    parts = []
    last = 0
    for match in _COMMENT.finditer(code):
        parts.append(_float_part(code[last: match.start()]))
        parts.append(match.group(0))
        last = match.end()
    parts.append(_float_part(code[last:]))
    return "".join(parts)


def _float_part(code: str) -> str:
    lines = []
    for line in code.split("\n"):
        if line.lstrip().startswith("#"):   # preprocessor conditions (__STDC_VERSION__) stay
            lines.append(line)
            continue
        line = _MATH.sub(lambda m: f"{m.group(1)}f(", line)
        lines.append(_FLOATING.sub(lambda m: m.group(1) + "f", line))
    return "\n".join(lines)


def generated_code(function: ca.Function, precision: str = "double") -> GeneratedCode:
    """CasADi's C for ``function`` in ``precision`` (:data:`PRECISIONS`), cut down and checked (module
    docstring).

    Raises
    ------
    RuntimeError
        Where CasADi's code needs what a law's C may not have (a mutable global, another header, the heap).
    """
    name = function.name()
    generator = ca.CodeGenerator(name, {"with_header": False, "with_export": False,
                                        "casadi_real": C_TYPES[precision], "casadi_int": "int"})
    generator.add(function)
    items = _items(generator.dump())
    definitions: dict[str, str] = {}
    order: list[str] = []
    wrapper = ""
    kept_pp: list[str] = []
    skipping = 0
    for kind, text in items:
        if kind == "pp":
            line = text.strip()
            if skipping:
                skipping += 1 if re.match(r"#\s*if", line) else 0
                skipping -= 1 if re.match(r"#\s*endif", line) else 0
                continue
            if re.match(r"#\s*ifdef\s+CASADI_CODEGEN_PREFIX", line):
                skipping = 1
                continue
            if re.match(r"#\s*(include|define\s+casadi_\w+\s+CASADI_PREFIX)", line):
                continue
            kept_pp.append(text)
            continue
        if kind != "item":
            continue
        declared, _ = _name(text)
        if declared == name:
            wrapper = text
        if declared.startswith("casadi_"):
            definitions[declared] = text
            order.append(declared)
    called = re.search(r"return\s+(casadi_f\d+)\s*\(", wrapper)
    if called is None:
        raise RuntimeError(f"CasADi's code for {name} has no entry point calling its function")
    entry = called.group(1)
    # the items the entry needs, and what they need in turn
    needed, pending = {entry}, [entry]
    while pending:
        for used in re.findall(r"\bcasadi_\w+", _COMMENT.sub("", definitions[pending.pop()])):
            if used in definitions and used not in needed:
                needed.add(used)
                pending.append(used)
    blocks = []
    for declared in order:
        if declared not in needed:
            continue
        text = definitions[declared]
        _, is_function = _name(text)
        if is_function:
            if not text.startswith("static"):
                text = "static " + text
            unused = " ".join(f"(void){parameter};" for parameter in _parameters(text))
            brace = text.index("{")
            text = text[: brace + 1] + (f"\n  {unused}" if unused else "") + text[brace + 1:]
        elif not re.match(r"static\s+const\b", text):
            raise RuntimeError(f"CasADi's code for {name} has mutable global data: {text.splitlines()[0]}")
        blocks.append(text)
    # casadi_real and casadi_int are the wrapper's (NAME_real, int): their fallback definitions go
    preamble = re.sub(r"#\s*ifndef\s+(casadi_real|casadi_int)\s*\n#\s*define\s+\1\b[^\n]*\n#\s*endif\s*(\n|$)", "",
                      "\n".join(kept_pp) + "\n").strip()
    code = preamble + ("\n\n" if preamble else "") + "\n\n".join(blocks) + "\n"
    if _FORBIDDEN.search(_COMMENT.sub("", code)):
        raise RuntimeError(f"CasADi's code for {name} calls the C library beyond <math.h>")
    if precision == "single":
        code = _float_forms(code)
    sizes = (int(function.sz_arg()), int(function.sz_res()), int(function.sz_iw()), int(function.sz_w()))
    return GeneratedCode(code, entry, sizes)


def c_number(value: float, precision: str = "double") -> str:
    """A C floating constant that reads back as ``value`` (suffixed ``f`` in single precision).

    >>> c_number(0.001), c_number(2.0), c_number(-3e-07, "single")
    ('0.001', '2.0', '-3e-07f')
    """
    text = repr(float(value))
    if text in ("inf", "-inf", "nan"):
        raise ValueError(f"{value} has no C constant")
    if "." not in text and "e" not in text:
        text += ".0"
    return text + ("f" if precision == "single" else "")


def _macro(name: str) -> str:
    return re.sub(r"[^A-Z0-9]+", "_", name.upper()).strip("_")


def _comment_lines(lines: Sequence[str], indent: str = " * ") -> str:
    return "\n".join((indent + line).rstrip() for line in lines)


def _ports_table(law: ExportedLaw) -> list[str]:
    lines = ["in[] (NAME_N_IN):"]
    lines += [f"  {i:2d}  {port.name} [{port.unit or '1'}]: {port.description}" for i, port in enumerate(law.inputs)]
    lines += ["out[] (NAME_N_OUT):"]
    lines += [f"  {i:2d}  {port.name} [{port.unit or '1'}]: {port.description}" for i, port in enumerate(law.outputs)]
    return [line.replace("NAME", law.identifier.upper()) for line in lines]


def header_text(law: ExportedLaw, precision: str, provenance: Sequence[str]) -> str:
    """``NAME.h``: the interface, its sizes and sample time, the inputs and outputs in order with units."""
    name, upper = law.identifier, law.identifier.upper()
    ctype = C_TYPES[precision]
    in_array = f"in[{upper}_N_IN]" if law.n_in else "*in"
    indices = [f"#define {upper}_IN_{_macro(port.name)} {i}" for i, port in enumerate(law.inputs)]
    indices += [f"#define {upper}_OUT_{_macro(port.name)} {i}" for i, port in enumerate(law.outputs)]
    state = f"{name}_real x[{upper}_N_STATE];  /* the controller's state */" if law.n_state else \
        "char unused;  /* the law keeps no state */"
    lines = [f"/* {name}.h: the controller of design '{law.design}', exported by mrcontrol (CasADi's code).",
             " *", *(" * " + line for line in provenance), " *",
             f" * Call {name}_init once, then {name}_step once every {upper}_SAMPLE_TIME seconds: it reads the",
             " * measurements of this sample and gives the commands to hold until the next one.",
             " * The state is the caller's: one " + f"{name}_state per controller; no heap, no globals.", " *",
             _comment_lines(_ports_table(law)), " */"]
    return "\n".join([
        *lines,
        f"#ifndef {upper}_H",
        f"#define {upper}_H",
        "",
        "#ifdef __cplusplus",
        'extern "C" {',
        "#endif",
        "",
        f"/* s: call {name}_step at this period */",
        f"#define {upper}_SAMPLE_TIME {c_number(law.sample_time)}",
        "/* sizes: inputs, outputs, the controller's state */",
        f"#define {upper}_N_IN {law.n_in}",
        f"#define {upper}_N_OUT {law.n_out}",
        f"#define {upper}_N_STATE {law.n_state}",
        f"/* 1 where {name}_real is float */",
        f"#define {upper}_SINGLE_PRECISION {1 if precision == 'single' else 0}",
        "/* the index of each input and output */",
        *indices,
        "",
        f"typedef {ctype} {name}_real;",
        "",
        f"typedef struct {name}_state {{",
        f"  {state}",
        f"}} {name}_state;",
        "",
        "/* the controller's state at the start (before the first sample) */",
        f"void {name}_init({name}_state *s);",
        "/* one sample: in[] measured now -> out[] to hold until the next sample; updates *s */",
        f"void {name}_step({name}_state *s, const {name}_real {in_array}, {name}_real out[{upper}_N_OUT]);",
        "",
        "#ifdef __cplusplus",
        "}",
        "#endif",
        "",
        f"#endif /* {upper}_H */",
        "",
    ])


def source_text(law: ExportedLaw, precision: str, code: GeneratedCode, provenance: Sequence[str]) -> str:
    """``NAME.c``: CasADi's code of the law (:func:`generated_code`), ``NAME_init`` and ``NAME_step``."""
    name, upper = law.identifier, law.identifier.upper()
    sz_arg, sz_res, sz_iw, sz_w = code.sizes
    in_array = f"in[{upper}_N_IN]" if law.n_in else "*in"
    initial = ", ".join(c_number(value, precision) for value in law.initial_state)
    body = [f"void {name}_init({name}_state *s) {{"]
    if law.n_state:
        body += ["  int i;", f"  for (i = 0; i < {upper}_N_STATE; ++i) s->x[i] = {name}_initial_state[i];"]
    else:
        body += ["  s->unused = 0;"]
    body += ["}", "",
             f"void {name}_step({name}_state *s, const {name}_real {in_array}, {name}_real out[{upper}_N_OUT]) {{",
             f"  const {name}_real *arg[{max(sz_arg, 2)}];",
             f"  {name}_real *res[{max(sz_res, 2)}];"]
    if law.n_state:
        body += [f"  {name}_real next[{upper}_N_STATE];", "  int i;"]
    if sz_iw:
        body += [f"  int iw[{sz_iw}];"]
    if sz_w:
        body += [f"  {name}_real w[{sz_w}];"]
    body += [f"  arg[0] = {'s->x' if law.n_state else '0'};",
             f"  arg[1] = {'in' if law.n_in else '0'};",
             f"  res[0] = {'next' if law.n_state else '0'};",
             "  res[1] = out;"]
    if not law.n_state:
        body += ["  (void)s;"]
    if not law.n_in:
        body += ["  (void)in;"]
    body += [f"  (void){code.entry}(arg, res, {'iw' if sz_iw else '0'}, {'w' if sz_w else '0'}, 0);"]
    if law.n_state:
        body += [f"  for (i = 0; i < {upper}_N_STATE; ++i) s->x[i] = next[i];"]
    body += ["}", ""]
    return "\n".join([
        f"/* {name}.c: the controller of design '{law.design}', exported by mrcontrol.",
        " *", *(" * " + line for line in provenance), " *",
        f" * The law is CasADi's code of the function the evaluator runs ({law.function.name()}: the controller's",
        " * state update and commands, the force map, the saturation to each command's range; its repeated",
        " * parts, where it has some, functions called in turn), cut down to the computation; see README.md.",
        " * Portable C99: <math.h> only, no heap, no mutable globals, re-entrant (the state is the caller's,",
        " * the work arrays are on the stack). */",
        f'#include "{name}.h"',
        "",
        "#include <math.h>",
        "",
        f"#define casadi_real {name}_real",
        "#define casadi_int int",
        "",
        "/* ---- generated by CasADi " + ca.__version__ + " ---- */",
        code.code.rstrip(),
        "/* ---- end of CasADi's code ---- */",
        "",
        *([f"static const {name}_real {name}_initial_state[{upper}_N_STATE] = {{{initial}}};", ""]
          if law.n_state else []),
        *body,
    ])


def c_template(name: str) -> Template:
    """The C template ``name`` of the package's ``templates/`` folder, filled by :meth:`string.Template.substitute`
    (``${...}`` placeholders; a wheel carries them as package data)."""
    return Template((files("mrcontrol.export") / "templates" / name).read_text(encoding="utf-8"))


def test_text(law: ExportedLaw) -> str:
    """``NAME_test.c``: reads ``NAME_vectors.csv``, runs the law on its inputs from the initial state,
    prints the largest difference from its outputs and the time per step, as one JSON object
    (``templates/test_harness.c.in``)."""
    return c_template("test_harness.c.in").substitute(name=law.identifier, upper=law.identifier.upper())
