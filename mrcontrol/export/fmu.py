"""An exported law as an FMI 2.0 co-simulation FMU: ``NAME.fmu``; and the plant it drives: ``NAME_plant.fmu``.

The FMU holds ``modelDescription.xml`` (every input, output and parameter with its unit, the units
defined by their SI base units), ``sources/`` (``NAME.h``, ``NAME.c``, the FMI wrapper ``NAME_fmi2.c``)
and ``binaries/linux64/NAME.so``, built from those sources by the system's C compiler with the flags
of every export (``-std=c99 -Wall -Wextra -Werror -pedantic``).

Its timing is the evaluator's sample: ``fmi2DoStep(t, h)`` takes every sample ``t_k = t_0 + k T`` of
``[t, t + h)`` with the inputs set for ``t``, runs ``NAME_step`` and holds its outputs, so that after
the step the outputs are the commands computed at its start, the ones the plant must hold over it (a
master that steps the controller before the plant, Gauss-Seidel, reproduces the evaluator's loop). The
outputs before the first step are the evaluator's held commands at the start (each at its low end; the
desired forces 0). The law's time ``t``, where it reads it, is the sample's time. The parameters are the
controller's initial state (``initial_state_<i>``, settable before initialisation), and calculated
parameters say the sample time and each command's range.

The FMI types and prototypes are declared in the wrapper (FMI 2.0.1, ``fmi2TypesPlatform "default"``), so
that it builds with no header beside the exported law's; ``-DMRCONTROL_FMI2_HEADERS`` builds it against the
standard's own headers (``fmi2Functions.h``) instead, which the tests do with FMPy's copy.

The plant's FMU (``NAME_plant.fmu``, :func:`write_plant_fmu`, ``templates/plant_fmi2.c.in``) wraps the plant of
:mod:`mrcontrol.export.plant`: its inputs are the disturbances (continuous; linear over a step where the master
sets their first derivative, ``canInterpolateInputs``) and the commands (discrete, held), its outputs the loop's
signals computed from its state and inputs when read (each depends at once on the inputs that move it: the
``ModelStructure``), its Integer parameter ``substeps`` the RK4 sub-steps per sample time that ``fmi2DoStep``
takes.

Examples
--------
>>> si_exponents("m/s²"), si_exponents("N s/m"), si_exponents("V")
({'m': 1, 's': -2}, {'kg': 1, 's': -1}, {'kg': 1, 'm': 2, 's': -3, 'A': -1})
"""

from __future__ import annotations

import hashlib
import re
import uuid
import zipfile
from pathlib import Path
from xml.sax.saxutils import quoteattr

import casadi as ca
import numpy as np

from .. import __version__
from .build import Compiler
from .csource import c_number, c_template
from .law import ExportedLaw
from .plant import ExportedPlant, plant_sources

__all__ = ["FMI_BASE_UNITS", "fmu_guid", "fmu_variables", "model_description", "plant_guid", "plant_model_description",
           "plant_variables", "plant_wrapper_text", "si_exponents", "wrapper_text", "write_fmu", "write_plant_fmu"]

#: FMI 2.0's base units (BaseUnit's attributes), and the derived SI units written in them
FMI_BASE_UNITS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")
_DERIVED = {"N": {"kg": 1, "m": 1, "s": -2}, "V": {"kg": 1, "m": 2, "s": -3, "A": -1},
            "W": {"kg": 1, "m": 2, "s": -3}, "J": {"kg": 1, "m": 2, "s": -2}, "Pa": {"kg": 1, "m": -1, "s": -2},
            "Hz": {"s": -1}, "g": {"kg": 1}}
_SUPERSCRIPTS = {"¹": 1, "²": 2, "³": 3, "⁴": 4}


def si_exponents(unit: str) -> dict[str, int] | None:
    """The exponents of FMI's base units in ``unit`` (``"m/s²"``, ``"N s/m"``...), None where it is not
    a product of known units; ``{}`` for a dimensionless one."""
    exponents: dict[str, int] = {}
    parts = unit.split("/")
    if len(parts) > 2:
        return None
    for sign, part in zip((1, -1), parts):
        for token in re.split(r"[\s*·]+", part.strip()):
            if not token or token == "1":
                continue
            match = re.fullmatch(r"([A-Za-z]+)(?:\^?(-?\d+)|([¹²³⁴]))?", token)
            if match is None:
                return None
            base, power, superscript = match.groups()
            power = int(power) if power else _SUPERSCRIPTS.get(superscript, 1)
            if base in FMI_BASE_UNITS:
                units = {base: 1}
            elif base in _DERIVED:
                units = _DERIVED[base]
            else:
                return None
            for name, exponent in units.items():
                exponents[name] = exponents.get(name, 0) + sign * power * exponent
    return {name: exponents[name] for name in FMI_BASE_UNITS if exponents.get(name)}


def fmu_guid(law: ExportedLaw, precision: str = "double") -> str:
    """The FMU's GUID: a UUID from the digest of what the law computes and its precision (the same law in
    the same precision, the same GUID)."""
    digest = hashlib.sha256(f"{law.law_digest()} {precision}".encode()).hexdigest()
    return "{" + str(uuid.UUID(digest[:32])) + "}"


def fmu_variables(law: ExportedLaw) -> list[dict]:
    """The FMU's variables in value-reference order: ``name, causality, variability, initial, unit,
    start, description`` (inputs: the law's measurements; outputs; the initial state; the sample time and
    the commands' finite ranges)."""
    variables = []
    measured = [port for port in law.inputs if not (law.uses_time and port is law.inputs[-1])]
    for port in measured:
        variables.append(dict(name=port.name, causality="input", variability="continuous", initial=None,
                              unit=port.unit, start=0.0, description=port.description))
    for i, port in enumerate(law.outputs):
        variables.append(dict(name=port.name, causality="output", variability="discrete", initial="exact",
                              unit=port.unit, start=float(law.initial_outputs[i]), description=port.description))
    for i, value in enumerate(law.initial_state):
        variables.append(dict(name=f"initial_state_{i}", causality="parameter", variability="fixed", initial="exact",
                              unit="", start=float(value),
                              description=f"the controller's state {i} at the start (the law's own units)"))
    variables.append(dict(name="sample_time", causality="calculatedParameter", variability="fixed",
                          initial="calculated", unit="s", start=None,
                          description="the law's sample period: fmi2DoStep takes the samples of each step"))
    for i, port in enumerate(law.outputs[: law.n_commands]):
        for end, value in (("min", law.limits[0, i]), ("max", law.limits[1, i])):
            if np.isfinite(value):
                variables.append(dict(name=f"{port.name}_{end}", causality="calculatedParameter",
                                      variability="fixed", initial="calculated", unit=port.unit, start=None,
                                      description=f"the {'lowest' if end == 'min' else 'highest'} command the law "
                                                  f"gives (its saturation)"))
    return variables


def _unit_lines(variables: list[dict]) -> list[str]:
    """``UnitDefinitions`` of the units of ``variables``, each by its SI base units (:func:`si_exponents`)."""
    lines = []
    for unit in sorted({v["unit"] for v in variables if v["unit"]}):
        exponents = si_exponents(unit)
        base = "".join(f' {name}="{power}"' for name, power in (exponents or {}).items())
        lines.append(f"    <Unit name={quoteattr(unit)}>" + (f"<BaseUnit{base}/>" if exponents is not None else "")
                     + "</Unit>")
    return ["  <UnitDefinitions>", *lines, "  </UnitDefinitions>"] if lines else []


def _variable_lines(variables: list[dict]) -> list[str]:
    """``ModelVariables``' entries, the value reference of each its place in ``variables`` (a variable's
    ``type`` is ``Real`` unless it says ``Integer``)."""
    lines = []
    for reference, variable in enumerate(variables):
        attributes = (f'name={quoteattr(variable["name"])} valueReference="{reference}"'
                      f' description={quoteattr(variable["description"])} causality="{variable["causality"]}"'
                      f' variability="{variable["variability"]}"')
        if variable["initial"] is not None:
            attributes += f' initial="{variable["initial"]}"'
        kind = variable.get("type", "Real")
        value = variable["start"] if kind == "Real" or variable["start"] is None else int(variable["start"])
        typed = (f' unit={quoteattr(variable["unit"])}' if variable["unit"] else "") + \
            (f' start="{value!r}"' if value is not None else "")
        lines += [f"    <!-- {reference + 1} -->", f"    <ScalarVariable {attributes}>", f"      <{kind}{typed}/>",
                  "    </ScalarVariable>"]
    return lines


def _description(identifier: str, guid: str, provenance: str, sources: tuple[str, ...], interpolates: bool,
                 experiment: tuple[float, float], variables: list[dict], outputs: list[tuple[int, str]],
                 initial: list[tuple[int, str]]) -> str:
    """``modelDescription.xml`` of a co-simulation FMU of ``variables``, ``outputs`` and ``initial`` the
    ``ModelStructure``'s unknowns (1-based index, dependencies), ``experiment`` its stop time and step."""
    lines = ['<?xml version="1.0" encoding="UTF-8"?>',
             f'<fmiModelDescription fmiVersion="2.0" modelName={quoteattr(identifier)}',
             f'  guid="{guid}"',
             f"  description={quoteattr(provenance)}",
             f'  generationTool="mrcontrol {__version__} (CasADi {ca.__version__})"',
             '  variableNamingConvention="flat" numberOfEventIndicators="0">',
             f'  <CoSimulation modelIdentifier={quoteattr(identifier)} needsExecutionTool="false"'
             f' canHandleVariableCommunicationStepSize="true" canInterpolateInputs="{str(interpolates).lower()}"'
             ' maxOutputDerivativeOrder="0" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false"'
             ' canNotUseMemoryManagementFunctions="false" canGetAndSetFMUstate="false" canSerializeFMUstate="false"'
             ' providesDirectionalDerivative="false">',
             "    <SourceFiles>",
             *(f'      <File name="{source}"/>' for source in sources),
             "    </SourceFiles>",
             "  </CoSimulation>",
             *_unit_lines(variables),
             f'  <DefaultExperiment startTime="0.0" stopTime="{experiment[0]!r}" stepSize="{experiment[1]!r}"/>',
             "  <ModelVariables>", *_variable_lines(variables), "  </ModelVariables>", "  <ModelStructure>",
             "    <Outputs>", *(f'      <Unknown index="{i}" dependencies="{d}"/>' for i, d in outputs),
             "    </Outputs>"]
    if initial:
        lines += ["    <InitialUnknowns>", *(f'      <Unknown index="{i}" dependencies="{d}"/>' for i, d in initial),
                  "    </InitialUnknowns>"]
    lines += ["  </ModelStructure>", "</fmiModelDescription>", ""]
    return "\n".join(lines)


def model_description(law: ExportedLaw, provenance: str, duration: float, precision: str = "double") -> str:
    """``modelDescription.xml`` of the FMU (module docstring)."""
    variables = fmu_variables(law)
    # the outputs after a step are the commands computed at its start: no input reaches them at once
    outputs = [(i + 1, "") for i, v in enumerate(variables) if v["causality"] == "output"]
    calculated = [(i + 1, "") for i, v in enumerate(variables) if v["causality"] == "calculatedParameter"]
    return _description(law.identifier, fmu_guid(law, precision), provenance,
                        (f"{law.identifier}.c", f"{law.identifier}_fmi2.c"), False, (duration, law.sample_time),
                        variables, outputs, calculated)


def _constant_values(law: ExportedLaw, variables: list[dict]) -> list[tuple[int, str]]:
    """The value reference and C value of each calculated parameter: the sample time, each finite range end."""
    values = []
    for i, variable in enumerate(variables):
        if variable["causality"] != "calculatedParameter":
            continue
        if variable["name"] == "sample_time":
            values.append((i, f"{law.identifier.upper()}_SAMPLE_TIME"))
        else:
            port = next(j for j, p in enumerate(law.outputs) if variable["name"].startswith(p.name + "_"))
            end = 0 if variable["name"].endswith("_min") else 1
            values.append((i, c_number(law.limits[end, port])))
    return values


def wrapper_text(law: ExportedLaw, precision: str = "double") -> str:
    """``NAME_fmi2.c``: the FMI 2.0 co-simulation functions around ``NAME_init`` and ``NAME_step``
    (``templates/fmi2_wrapper.c.in``, which declares the FMI types and prototypes itself)."""
    name, upper = law.identifier, law.identifier.upper()
    variables = fmu_variables(law)
    n_input = sum(v["causality"] == "input" for v in variables)
    n_out, n_state = law.n_out, law.n_state
    time_input = f"    in[{upper}_N_IN - 1] = ({name}_real)t;  /* the law reads the sample's time */\n" \
        if law.uses_time else ""
    set_state = (f"  for (k = 0; k < N_STATE; ++k) i->law.x[k] = ({name}_real)i->initial_state[k];" if n_state
                 else "  (void)k;")
    return c_template("fmi2_wrapper.c.in").substitute(
        name=name, upper=upper, n_input=n_input, last_input=n_input - 1, last_output=n_input + n_out - 1,
        n_out=n_out, n_state=n_state, first_parameter=n_input + n_out, n_variables=len(variables),
        guid=fmu_guid(law, precision),
        start_outputs=", ".join(c_number(v) for v in law.initial_outputs),
        start_state=", ".join(c_number(v) for v in law.initial_state) if n_state else "0.0",
        constant_cases="\n".join(f"    case {i}: return {value};" for i, value in _constant_values(law, variables)),
        set_state=set_state, time_input=time_input)


def write_fmu(folder: Path, build: Path, law: ExportedLaw, compiler: Compiler, provenance: str,
              duration: float, object_file: Path | None = None, precision: str = "double") -> Path:
    """Build ``NAME.so`` from ``NAME.c`` (or its object, ``object_file``) and ``NAME_fmi2.c`` in folder
    ``build`` and write ``folder/NAME.fmu`` (module docstring); returns its path."""
    name = law.identifier
    wrapper = build / f"{name}_fmi2.c"
    wrapper.write_text(wrapper_text(law, precision), encoding="utf-8")
    library = build / f"{name}.so"
    law_object = object_file if object_file is not None and object_file.exists() else folder / f"{name}.c"
    compiler.run(["-fPIC", "-shared", "-I", str(folder), str(wrapper), str(law_object), "-lm", "-o", str(library)],
                 f"the FMU's {wrapper.name}", build)
    path = folder / f"{name}.fmu"
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.writestr("modelDescription.xml", model_description(law, provenance, duration, precision))
        for source in (folder / f"{name}.h", folder / f"{name}.c", wrapper):
            archive.write(source, f"sources/{source.name}")
        archive.write(library, f"binaries/linux64/{name}.so")
    return path


# -- the plant's FMU (mrcontrol.export.plant) ---------------------------------------------------------------------


def plant_guid(plant: ExportedPlant) -> str:
    """The plant FMU's GUID: a UUID from the digest of what the plant computes (:meth:`ExportedPlant.digest`)."""
    return "{" + str(uuid.UUID(plant.digest()[:32])) + "}"


def plant_variables(plant: ExportedPlant) -> list[dict]:
    """The plant FMU's variables in value-reference order: the disturbances (continuous inputs, start 0), the
    commands (discrete inputs, start at each one's low end), the outputs (continuous, calculated), then the
    parameter ``substeps`` (Integer) and the calculated parameter ``sample_time``."""
    variables = []
    for i, port in enumerate(plant.inputs):
        command = i >= plant.n_disturbances
        variables.append(dict(name=port.name, causality="input", variability="discrete" if command else "continuous",
                              initial=None, unit=port.unit,
                              start=float(plant.command_start[i - plant.n_disturbances]) if command else 0.0,
                              description=port.description))
    for port in plant.outputs:
        variables.append(dict(name=port.name, causality="output", variability="continuous", initial="calculated",
                              unit=port.unit, start=None, description=port.description))
    variables.append(dict(name="substeps", type="Integer", causality="parameter", variability="fixed",
                          initial="exact", unit="", start=plant.substeps,
                          description="RK4 sub-steps per sample_time (a step of h takes substeps * h / sample_time, "
                                      "rounded up); settable before initialisation"))
    variables.append(dict(name="sample_time", causality="calculatedParameter", variability="fixed",
                          initial="calculated", unit="s", start=None,
                          description="the design's sample period, in which the sub-steps are counted"))
    return variables


def plant_model_description(plant: ExportedPlant, provenance: str, duration: float) -> str:
    """``modelDescription.xml`` of the plant FMU: its outputs depend at once on the inputs that move them
    (:attr:`ExportedPlant.feedthrough`: a damper force on the command, an acceleration on the force and the
    road), and it interpolates the disturbances linearly where their derivatives are set."""
    variables = plant_variables(plant)
    first = len(plant.inputs)
    dependencies = [" ".join(str(j + 1) for j in inputs) for inputs in plant.feedthrough]
    outputs = [(first + i + 1, d) for i, d in enumerate(dependencies)]
    initial = outputs + [(len(variables), "")]
    name = plant.identifier
    return _description(name, plant_guid(plant), provenance, (f"{name}.c", f"{name}_outputs.c", f"{name}_fmi2.c"),
                        True, (duration, plant.sample_time), variables, outputs, initial)


def _fmi2_types() -> str:
    """The FMI 2.0.1 types the controller's wrapper declares (``templates/fmi2_wrapper.c.in``, from
    ``#ifdef MRCONTROL_FMI2_HEADERS`` to its ``#endif``): the plant's wrapper declares the same."""
    text = c_template("fmi2_wrapper.c.in").template
    match = re.search(r"^#ifdef MRCONTROL_FMI2_HEADERS\n.*?^#endif\n", text, re.S | re.M)
    if match is None:   # pragma: no cover - the template is the package's
        raise RuntimeError("templates/fmi2_wrapper.c.in declares no FMI 2.0 types")
    return match.group(0)


def plant_wrapper_text(plant: ExportedPlant) -> str:
    """``NAME_plant_fmi2.c``: the FMI 2.0 co-simulation functions around ``NAME_plant_advance`` and
    ``NAME_plant_outputs`` (``templates/plant_fmi2.c.in``)."""
    name = plant.identifier
    n_out = len(plant.outputs)
    return c_template("plant_fmi2.c.in").substitute(
        name=name, upper=name.upper(), fmi2_types=_fmi2_types(), n_disturbance=plant.n_disturbances,
        n_input=len(plant.inputs), n_out=n_out, last_input=len(plant.inputs) - 1,
        last_output=len(plant.inputs) + n_out - 1, substeps_reference=len(plant.inputs) + n_out,
        sample_time_reference=len(plant.inputs) + n_out + 1, guid=plant_guid(plant),
        start_inputs=", ".join(["0.0"] * plant.n_disturbances + [c_number(v) for v in plant.command_start]))


def write_plant_fmu(folder: Path, build: Path, plant: ExportedPlant, compiler: Compiler, provenance: list[str],
                    duration: float) -> Path:
    """Write the plant's C (:func:`~mrcontrol.export.plant.plant_sources`) and wrapper in folder ``build``,
    build ``NAME_plant.so`` from them and write ``folder/NAME_plant.fmu``; returns its path."""
    name = plant.identifier
    sources = {**plant_sources(plant, provenance), f"{name}_fmi2.c": plant_wrapper_text(plant)}
    for file, text in sources.items():
        (build / file).write_text(text, encoding="utf-8")
    library = build / f"{name}.so"
    compiler.run(["-fPIC", "-shared", "-I", str(build), *(str(build / f) for f in sources if f.endswith(".c")), "-lm",
                  "-o", str(library)], f"the plant FMU's {name}.c", build)
    path = folder / f"{name}.fmu"
    description = plant_model_description(plant, f"the vehicle with its dampers of {provenance[0]}", duration)
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.writestr("modelDescription.xml", description)
        for file in sources:
            archive.write(build / file, f"sources/{file}")
        archive.write(library, f"binaries/linux64/{name}.so")
    return path
