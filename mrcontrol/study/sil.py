"""Software in the loop: a design's exported C run by the evaluator in place of its CasADi law.

``mrcontrol export`` writes a design's law as C (``NAME.h``, ``NAME.c``, a ``README.md`` naming the design,
its file and its digest: :mod:`mrcontrol.export`). A design run *in the loop* compiles that C, with a thin shim
that puts ``NAME_step`` behind CasADi's external-function interface (:func:`shim_text`), into a shared
library kept in the cache folder (:func:`mrcontrol.compiled.cached_library`), and runs it in the evaluator
where its CasADi law ran (:class:`SilController`): the same plant, road, sensors and scoring, the law as the
ECU runs it, in the precision it was exported in. A design runs its export where its table says so (its
``sil`` key, a folder relative to the design file) or ``mrcontrol simulate --sil DIR`` asks it
(:func:`with_exports`: every design of the file that ``DIR`` holds an export of).

What runs is checked first, each mistake one line (:func:`read_export`, :func:`sil_controller`): the folder
must be an export (its ``README.md`` and ``NAME.h``), of this design (its name) as it is now (the design's
digest, :func:`design_digest`: its table, the vehicle and damper files and the design file's bytes), and its
interface must be the law's (the measurements in order, the time where it reads it, the commands and desired
forces, the sample time and the state's size).

The loop calls the library at each sample through CasADi's ``external``: an MX law, run on CasADi's virtual
machine (no C code is generated for the loop around it, as for a law that calls Python). In double precision
the exported C computes what the CasADi law does: the indices agree within :data:`TOLERANCE`; in single
precision :func:`index_moves` says how far each moved from the CasADi law's (:func:`agreement` runs both).

Examples
--------
>>> study = load_study("designs/controllers_quarter.toml")   # doctest: +SKIP
>>> sil = with_exports(study, "sky")                          # doctest: +SKIP
>>> agreement(sil, None, RunOptions(duration=0.5))["skyhook"]["agrees"]   # doctest: +SKIP
True
"""

from __future__ import annotations

import hashlib
import math
import pickle
import re
from dataclasses import MISSING, dataclass, fields, replace
from pathlib import Path
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from ..compiled import cached_library
from ..controllers import BuildContext, ControlLaw, Controller
from ..errors import UserError
from .options import RunOptions

if TYPE_CHECKING:  # pragma: no cover - types only
    from ..results import Evaluation
    from .schema import Design
    from .study import Study

__all__ = ["PRECISIONS", "TOLERANCE", "Export", "SilController", "agreement", "casadi_reference", "design_digest",
           "exports_in", "index_moves", "read_export", "shim_text", "sil_controller", "sil_designs", "with_exports"]

#: relative: in double precision every index of a design run in the loop equals its CasADi law's within this
TOLERANCE = 1e-9
#: an export's precisions, and the C type of its ``NAME_real``
PRECISIONS = {"double": "double", "single": "float"}

_README = "README.md"
_TITLE = re.compile(r"^# (?P<identifier>[a-z_][a-z0-9_]*): the controller of design '(?P<design>.*)'\s*$")
_SOURCE = re.compile(r"from design `(?P<design>[^`]*)` of `(?P<file>[^`]*)`")
_DIGEST = re.compile(r"^- design digest: `(?P<digest>[0-9a-f]{64})`", re.M)
_PRECISION = re.compile(r"^- precision: (?P<precision>double|single)\b", re.M)
_PORT = re.compile(r"^ \*\s+(?P<index>\d+)\s+(?P<name>\S+) \[")
_BUILT = re.compile(r"^- built for the vehicle of scenario `(?P<scenario>[^`]*)`", re.M)


def design_digest(study: Study, design: str) -> str:
    """SHA-256 of what design ``design`` of ``study`` is built from: its table read (controller, actuation,
    sample time...), the vehicle and damper files named, the overrides, and the bytes of those files (an
    export's ``README.md`` gives it; its ``sil`` key, where the export is run from, is not part of it)."""
    spec = study.designs[design]
    files = [study.file, study.model, *study.dampers.values(), *([spec.design_model] if spec.design_model else [])]
    contents = []
    for path in files:
        try:
            contents.append(Path(path).read_bytes())
        except OSError:
            contents.append(b"")
    table = _identity(spec)
    try:
        identity = pickle.dumps((table, study.model_overrides, study.damper_overrides, study.overrides))
    except (pickle.PicklingError, TypeError, AttributeError):
        identity = repr((table, study.model_overrides, study.damper_overrides, study.overrides)).encode()
    digest = hashlib.sha256(identity)
    for content in contents:
        digest.update(hashlib.sha256(content).digest())
    return digest.hexdigest()


def _identity(spec: Design) -> tuple:
    """``(field, value)`` of each field of ``spec`` that is not its default, but ``sil`` (where it runs from, not
    what it is): a field added to :class:`~mrcontrol.study.schema.Design` with a default leaves the digests of
    the designs that do not set it as they were. ``design_model`` by its file's name: its bytes are hashed
    apart, and the digest must not change with the folder the design file is read from."""
    found = []
    for item in fields(spec):
        value = getattr(spec, item.name)
        if item.name == "sil" or (item.default is not MISSING and type(value) is type(item.default)
                                  and value == item.default):
            continue
        if item.name == "design_model" and value is not None:
            value = Path(value).name
        found.append((item.name, value))
    return tuple(found)


@dataclass(frozen=True)
class Export:
    """What an export folder says of itself (:func:`read_export`).

    Attributes
    ----------
    folder : Path
    identifier : str
        ``NAME`` of ``NAME.h`` and ``NAME.c`` (the design's name made a C identifier).
    design, file : str
        The design it was exported from and its design file (as the export names them).
    digest : str
        The design's digest when it was exported (:func:`design_digest`).
    precision : str
        ``double`` or ``single``: ``NAME_real``.
    sample_time : float
        s.
    inputs, outputs : tuple of str
        The names of ``in[]`` (the law's measurements, then ``t`` where it reads it) and ``out[]`` (the
        commands, then the desired forces), in order.
    n_state : int
    scenario : str
        The scenario whose vehicle the law was built for.
    """

    folder: Path
    identifier: str
    design: str
    file: str
    digest: str
    precision: str
    sample_time: float
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    n_state: int
    scenario: str = ""

    @property
    def uses_time(self) -> bool:
        return bool(self.inputs) and self.inputs[-1] == "t"

    def source_digest(self) -> str:
        """SHA-256 of ``NAME.h`` and ``NAME.c``: what the library is compiled from."""
        digest = hashlib.sha256()
        for suffix in (".h", ".c"):
            digest.update((self.folder / f"{self.identifier}{suffix}").read_bytes())
        return digest.hexdigest()


def _not_an_export(folder: Path, why: str) -> UserError:
    return UserError(f"{folder}: not an export of mrcontrol export ({why}); export a design with "
                     f"mrcontrol export DESIGN.toml --design NAME --out {folder}")


def _define(header: str, upper: str, name: str, folder: Path) -> str:
    match = re.search(rf"^#define {upper}_{name} (\S+)", header, re.M)
    if match is None:
        raise _not_an_export(folder, f"no {upper}_{name} in its header")
    return match.group(1)


def _ports(header: str, title: str, count: int) -> tuple[str, ...]:
    """The names of the port table under ``title`` (``in[]`` or ``out[]``) of the header's comment."""
    lines = header.splitlines()
    start = next((i for i, line in enumerate(lines) if line.startswith(f" * {title} (")), None)
    if start is None:
        return ()
    names = []
    for line in lines[start + 1:]:
        match = _PORT.match(line)
        if match is None:
            break
        names.append(match.group("name"))
    return tuple(names[:count])


def read_export(folder: str | Path) -> Export:
    """The export in ``folder`` (its ``README.md`` and ``NAME.h``; ``NAME.c`` beside them).

    Raises
    ------
    UserError
        Where ``folder`` is not a folder holding an export: one line naming it and what is missing.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise UserError(f"{folder}: no such folder (expected the folder of an export of mrcontrol export)")
    readme = folder / _README
    try:
        text = readme.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError):
        raise _not_an_export(folder, f"no {_README}") from None
    title = _TITLE.match(text.splitlines()[0] if text else "")
    source, digest, precision = _SOURCE.search(text), _DIGEST.search(text), _PRECISION.search(text)
    if title is None or source is None:
        raise _not_an_export(folder, f"its {_README} is not an export's")
    if digest is None or precision is None:
        raise _not_an_export(folder, f"its {_README} gives no design digest or precision")
    identifier = title.group("identifier")
    for suffix in (".h", ".c"):
        if not (folder / f"{identifier}{suffix}").is_file():
            raise _not_an_export(folder, f"no {identifier}{suffix}")
    header = (folder / f"{identifier}.h").read_text(encoding="utf-8")
    upper = identifier.upper()
    n_in, n_out, n_state = (int(_define(header, upper, name, folder)) for name in ("N_IN", "N_OUT", "N_STATE"))
    inputs, outputs = _ports(header, "in[]", n_in), _ports(header, "out[]", n_out)
    if len(inputs) != n_in or len(outputs) != n_out:
        raise _not_an_export(folder, f"{identifier}.h does not list its {n_in} inputs and {n_out} outputs")
    single = _define(header, upper, "SINGLE_PRECISION", folder) == "1"
    if single != (precision.group("precision") == "single"):
        raise _not_an_export(folder, f"{identifier}.h and {_README} give different precisions")
    return Export(folder, identifier, source.group("design"), source.group("file"), digest.group("digest"),
                  precision.group("precision"), float(_define(header, upper, "SAMPLE_TIME", folder)), inputs,
                  outputs, n_state, built.group("scenario") if (built := _BUILT.search(text)) else "")


def exports_in(folder: str | Path) -> dict[str, Export]:
    """Design name -> its export: the export ``folder`` is, else every folder in it that is one.

    Raises
    ------
    UserError
        Where ``folder`` is not an export and holds none, or holds two of one design.
    """
    folder = Path(folder)
    if (folder / _README).is_file() or not folder.is_dir():
        export = read_export(folder)
        return {export.design: export}
    found: dict[str, Export] = {}
    for sub in sorted(p for p in folder.iterdir() if p.is_dir() and (p / _README).is_file()):
        export = read_export(sub)
        if export.design in found:
            raise UserError(f"{folder}: two exports of design '{export.design}' ({found[export.design].folder.name} "
                            f"and {sub.name}); keep one")
        found[export.design] = export
    if not found:
        raise _not_an_export(folder, f"no {_README}, and no folder in it is an export")
    return found


def with_exports(study: Study, folder: str | Path) -> Study:
    """``study`` with every design that ``folder`` holds an export of (:func:`exports_in`) run from it (its
    ``sil`` set); an export of a design the file does not have is one line."""
    exports = exports_in(folder)
    unknown = [name for name in exports if name not in study.designs]
    if unknown:
        export = exports[unknown[0]]
        raise UserError(f"{export.folder}: an export of design '{export.design}' of {export.file}, which "
                        f"{study.file} has no design of; designs: {', '.join(study.designs)}")
    for name, export in exports.items():
        study = study.with_design(replace(study.designs[name], sil=export.folder))
    return study


def sil_designs(study: Study) -> tuple[str, ...]:
    """The designs of ``study`` that run their export (their ``sil`` set), in the file's order."""
    return tuple(name for name, design in study.designs.items() if design.sil is not None)


def casadi_reference(study: Study) -> Study:
    """``study`` with its designs that run their export (:func:`sil_designs`) alone, and the baseline, each
    running its CasADi law instead: what :func:`agreement` compares them with."""
    designs = sil_designs(study)
    reference = study.only(designs)
    for name in designs:
        reference = reference.with_design(replace(reference.designs[name], sil=None))
    return reference


# -- the library ------------------------------------------------------------------------------------------------
def _sparsity(name: str, size: int) -> str:
    """A dense ``size`` x 1 column in CasADi's compressed-column form."""
    rows = ", ".join(str(i) for i in range(size))
    return f"static const long long int {name}[{4 + size}] = {{{size}, 1, 0, {size}{', ' + rows if rows else ''}}};"


def shim_text(export: Export, n_commands: int) -> str:
    """C putting ``NAME_step`` behind CasADi's external-function interface, appended to ``NAME.c``:

    ``NAME_sil(state, measurements, t) -> (next_state, command, desired_force)`` in double (each value
    converted to ``NAME_real`` and back: a single-precision export computes in float, as on its ECU), the
    state the evaluator's (the law keeps nothing between calls), the measurements and ``t`` ``in[]`` in the
    export's order, the outputs ``out[]`` split into the ``n_commands`` commands and the desired forces; and
    ``NAME_sil_initial() -> state``, the state ``NAME_init`` sets.
    """
    name, upper = export.identifier, export.identifier.upper()
    n_meas = len(export.inputs) - (1 if export.uses_time else 0)
    n_out, n_state = len(export.outputs), export.n_state
    f = f"{name}_sil"
    time = f"  in[{n_meas}] = ({name}_real)(arg[2] ? arg[2][0] : 0.0);" if export.uses_time else "  /* no time */"
    copy_in = f"  for (i = 0; i < {n_state}; ++i) s.x[i] = ({name}_real)(arg[0] ? arg[0][i] : 0.0);" \
        if n_state else "  (void)s;"
    copy_out = f"  if (res[0]) for (i = 0; i < {n_state}; ++i) res[0][i] = (double)s.x[i];" if n_state else ""
    initial = f"  if (res[0]) for (i = 0; i < {n_state}; ++i) res[0][i] = (double)s.x[i];" if n_state else \
        "  (void)res;"
    return "\n".join([
        f"/* ---- software in the loop (mrcontrol.study.sil): {name}_step behind CasADi's external interface ---- */",
        _sparsity("sil_state", n_state), _sparsity("sil_measured", n_meas), _sparsity("sil_time", 1),
        _sparsity("sil_commands", n_commands), _sparsity("sil_desired", n_out - n_commands), "",
        f"int {f}_casadi_int_size(void) {{ return (int) sizeof(long long int); }}",
        f"int {f}_casadi_real_size(void) {{ return (int) sizeof(double); }}",
        f"long long int {f}_n_in(void) {{ return 3; }}",
        f"long long int {f}_n_out(void) {{ return 3; }}",
        f"const long long int* {f}_sparsity_in(long long int i) {{",
        "  return i == 0 ? sil_state : i == 1 ? sil_measured : i == 2 ? sil_time : 0;", "}",
        f"const long long int* {f}_sparsity_out(long long int i) {{",
        "  return i == 0 ? sil_state : i == 1 ? sil_commands : i == 2 ? sil_desired : 0;", "}",
        f"int {f}_work(long long int *sz_arg, long long int *sz_res, long long int *sz_iw, long long int *sz_w) {{",
        "  if (sz_arg) *sz_arg = 3; if (sz_res) *sz_res = 3; if (sz_iw) *sz_iw = 0; if (sz_w) *sz_w = 0;",
        "  return 0;", "}",
        f"int {f}(const double** arg, double** res, long long int* iw, double* w, int mem) {{",
        f"  {name}_state s;",
        f"  {name}_real in[{max(len(export.inputs), 1)}], out[{max(n_out, 1)}];",
        "  int i;",
        "  (void)iw; (void)w; (void)mem;",
        f"  {name}_init(&s);",
        copy_in,
        f"  for (i = 0; i < {n_meas}; ++i) in[i] = ({name}_real)(arg[1] ? arg[1][i] : 0.0);",
        time,
        f"  {name}_step(&s, in, out);",
        copy_out,
        f"  if (res[1]) for (i = 0; i < {n_commands}; ++i) res[1][i] = (double)out[i];",
        f"  if (res[2]) for (i = {n_commands}; i < {n_out}; ++i) res[2][i - {n_commands}] = (double)out[i];",
        "  return 0;", "}", "",
        f"int {f}_initial_casadi_int_size(void) {{ return (int) sizeof(long long int); }}",
        f"int {f}_initial_casadi_real_size(void) {{ return (int) sizeof(double); }}",
        f"long long int {f}_initial_n_in(void) {{ return 0; }}",
        f"long long int {f}_initial_n_out(void) {{ return 1; }}",
        f"const long long int* {f}_initial_sparsity_in(long long int i) {{ (void)i; return 0; }}",
        f"const long long int* {f}_initial_sparsity_out(long long int i) {{ return i == 0 ? sil_state : 0; }}",
        f"int {f}_initial_work(long long int *sz_arg, long long int *sz_res, long long int *sz_iw, "
        "long long int *sz_w) {",
        "  if (sz_arg) *sz_arg = 1; if (sz_res) *sz_res = 1; if (sz_iw) *sz_iw = 0; if (sz_w) *sz_w = 0;",
        "  return 0;", "}",
        f"int {f}_initial(const double** arg, double** res, long long int* iw, double* w, int mem) {{",
        f"  {name}_state s;",
        "  int i = 0;",
        "  (void)arg; (void)iw; (void)w; (void)mem; (void)i;",
        f"  {name}_init(&s);",
        initial, "  (void)s;",
        "  return 0;", "}", "",
        f"/* {upper}_N_IN = {len(export.inputs)}, {upper}_N_OUT = {n_out}, {upper}_N_STATE = {n_state} */", ""])


def _library(export: Export, n_commands: int) -> Path:
    """The shared library of the export with its shim (one source: ``NAME.h`` in place of its include, then
    ``NAME.c``, then :func:`shim_text`), from the cache (compiled where it is not there)."""
    name = export.identifier
    header = (export.folder / f"{name}.h").read_text(encoding="utf-8")
    source = (export.folder / f"{name}.c").read_text(encoding="utf-8")
    include = f'#include "{name}.h"'
    if include not in source:
        raise _not_an_export(export.folder, f"{name}.c does not include {name}.h")
    code = source.replace(include, header, 1) + "\n" + shim_text(export, n_commands)
    return cached_library(f"{name}_sil", code)


class SilController(Controller):
    """A design's controller run from its export: the law of ``controller`` (its measurements, actuators,
    sample time and desired forces, built in the loop's context as always) with its function replaced by the
    exported C (module docstring).

    Parameters
    ----------
    controller : Controller
        The design's own controller.
    export : Export
        The export to run, checked against the design by :func:`sil_controller`.
    reference : ControlLaw, optional
        The design's law on the vehicle the export was built for, where the loop's is another: the law built
        in the loop must be it (else the export does not stand for the design on this vehicle).
    """

    name = "sil"

    def __init__(self, controller: Controller, export: Export, reference: ControlLaw | None = None):
        self.controller = controller
        self.export = export
        self.reference = reference

    def build(self, context: BuildContext) -> ControlLaw:
        law = self.controller.build(context)
        export = self.export
        where = f"{export.folder}: the export of design '{export.design}'"
        if self.reference is not None and law != self.reference:
            raise UserError(f"{where} is its law on the vehicle of scenario '{export.scenario}'; on "
                            f"{context.vehicle.parameters.file or 'this vehicle'} the design's law is another: "
                            "the export cannot stand for it there")
        expected = tuple(law.measurements) + (("t",) if export.uses_time else ())
        outputs = len(law.actuators) + len(law.desired_sites)
        if export.inputs != expected:
            raise UserError(f"{where} reads {', '.join(export.inputs) or 'nothing'}; the design's law "
                            f"{', '.join(law.measurements) or 'nothing'}: export it again")
        if len(export.outputs) != outputs or export.n_state != len(law.initial_state) \
                or not math.isclose(export.sample_time, law.sample_time, rel_tol=1e-12):
            raise UserError(f"{where} has {len(export.outputs)} outputs, {export.n_state} states and a sample time "
                            f"of {export.sample_time:g} s; the design's law {outputs}, {len(law.initial_state)} "
                            f"and {law.sample_time:g} s: export it again")
        library = str(_library(export, len(law.actuators)))
        step = ca.external(f"{export.identifier}_sil", library)
        initial = np.asarray(ca.external(f"{export.identifier}_sil_initial", library).call([])[0], float).ravel() \
            if export.n_state else np.zeros(0)
        state, measured = ca.MX.sym("state", export.n_state), ca.MX.sym("measurements", len(law.measurements))
        time = ca.MX.sym("t")
        names = ["state", "measurements", "t"]
        next_state, command, desired = step(state, measured, time)
        function = ca.Function(f"{export.identifier}_sil_law", [state, measured, time], [next_state, command], names,
                               ["next_state", "command"])
        desired_force = (ca.Function(f"{export.identifier}_sil_desired_force", [state, measured, time], [desired],
                                     names, ["desired_force"]) if law.desired_sites else None)
        return ControlLaw(function, law.measurements, law.actuators, law.sample_time, initial, desired_force,
                          law.desired_sites, law.design)


def sil_controller(study: Study, spec: Design, model: Path | None = None) -> SilController:
    """The controller that runs design ``spec``'s export (its ``sil`` folder) in place of its law on the
    vehicle file ``model``, once the export is checked to be of this design as it is now (module docstring);
    on another vehicle than the export's, the design's law there must be the exported one."""
    assert spec.sil is not None
    try:
        export = read_export(spec.sil)
    except UserError as error:
        raise UserError(f"{study.file}: design '{spec.name}' runs its export: {error}") from None
    if export.design != spec.name:
        raise UserError(f"{export.folder}: an export of design '{export.design}' of {export.file}, not of design "
                        f"'{spec.name}' of {study.file}")
    if not spec.runner.is_law:
        raise UserError(f"{study.file}: design '{spec.name}' is not a causal law (a bound or a preview law): it has "
                        f"no export to run")
    if spec.redesign and study.sample:   # running.redesigned: designed on the sampled car
        raise UserError(f"{study.file}: design '{spec.name}' is designed again on each sampled car (redesign = "
                        "true): its export, of the nominal car's law, cannot stand for it")
    digest = design_digest(study, spec.name)
    if export.digest != digest:
        given = "as it was" if Path(export.file).name == Path(study.file).name else "of another file"
        raise UserError(f"{export.folder}: an export of design '{export.design}' of {export.file} {given} "
                        f"(digest {export.digest[:12]}...), not as {study.file} gives it now (digest "
                        f"{digest[:12]}...): export it again (mrcontrol export {study.file} --design {spec.name} "
                        f"--out {export.folder})")
    reference = None
    built_for = study.scenarios.get(export.scenario)
    if model is not None and built_for is not None and Path(built_for.model) != Path(model):
        # the law on the export's vehicle, to compare the loop's with
        plain = study.with_design(replace(spec, sil=None))
        reference = plain.closed_loop(spec.name, built_for.model, None, built_for.start,
                                      RunOptions(compile=False)).law
    return SilController(spec.controller, export, reference)


# -- how far the indices moved ----------------------------------------------------------------------------------
def _moved(reference: float, value: float) -> dict:
    scale = max(abs(reference), abs(value))
    difference = value - reference
    relative = abs(difference) / scale if scale and math.isfinite(scale) else (0.0 if difference == 0 else math.inf)
    return {"casadi": reference, "sil": value, "moved": difference, "relative": relative}


def index_moves(reference: Evaluation, run: Evaluation, design: str) -> dict:
    """How far each index of ``design`` moved in ``run`` (its export in the loop) from ``reference`` (its
    CasADi law): scenario -> ``signals`` (signal -> index -> ``{casadi, sil, moved, relative}``) and
    ``comfort`` (signal -> figure -> the same); ``largest_relative`` over all of them."""
    found: dict = {}
    largest = 0.0
    for entry in run.scenarios:
        names = [d.name for d in entry.designs]
        if design not in names:
            continue
        ran, casadi = entry.design(design), reference.scenario(entry.name).design(design)
        signals = {name: {index: _moved(value, ran.signals[name].indices.to_json()[index])
                          for index, value in result.indices.to_json().items()}
                   for name, result in casadi.signals.items()}
        comfort = {name: {figure: _moved(value, ran.comfort[name].numbers()[figure])
                          for figure, value in figures.numbers().items()}
                   for name, figures in casadi.comfort.items()}
        for group in (signals, comfort):
            for moves in group.values():
                largest = max([largest] + [move["relative"] for move in moves.values()])
        found[entry.name] = {"signals": signals, **({"comfort": comfort} if comfort else {})}
    return {"scenarios": found, "largest_relative": largest}


def agreement(study: Study, scenarios: list[str] | None, options: RunOptions, run: Evaluation | None = None) -> dict:
    """Each design of ``study`` that runs its export (:func:`sil_designs`): its export, precision and how far
    each of its indices moved from its CasADi law's (:func:`index_moves`, the CasADi laws run on the same
    scenarios and options: :func:`casadi_reference`); in double precision whether all are within
    :data:`TOLERANCE` (``agrees``). ``run`` is the study's evaluation where it was made (else it is run)."""
    designs = sil_designs(study)
    if not designs:
        return {}
    if run is None:
        run = study.evaluate(scenarios, options=options)
    reference = casadi_reference(study).evaluate(scenarios, options=options)
    found = {}
    for name in designs:
        folder = study.designs[name].sil
        assert folder is not None
        export = read_export(folder)
        moves = index_moves(reference, run, name)
        double = export.precision == "double"
        found[name] = {"export": str(export.folder), "identifier": export.identifier, "precision": export.precision,
                       "tolerance": TOLERANCE if double else None,
                       "agrees": bool(moves["largest_relative"] <= TOLERANCE) if double else None, **moves}
    return found
