"""Reading a design file's document into the parts of a study, every key checked.

:func:`parse` takes the document (the design file's TOML, as read once) and dotted overrides
and gives the fields of a :class:`~mrcontrol.study.Study`; the vehicle and damper files it names
are read once per process and kept (:func:`vehicle_from`, :func:`damper_from`), so that a
study's variants (a sweep's grid points, a tune's candidates) read no file again.

Overrides are dotted keys: ``designs.skyhook.c_sky``, ``scenarios.iso_c.speed``,
``model.corners.front.suspension_stiffness`` (every vehicle file of the study),
``dampers.corners.command_max`` (a key of the damper file named at ``dampers.corners``).
"""

from __future__ import annotations

import copy
import functools
import os
from pathlib import Path
from typing import Any

from .. import params
from ..closedloop import INTEGRATORS, STARTS
from ..controllers import FORCE_MAPS
from ..dampers import Damper, load_damper
from ..params import ParameterError, Section
from ..roads import engine_force_from_section, road_from_section
from ..vehicles import Vehicle, read_parameters
from .kinds import KINDS
from .schema import ACTUATIONS, ALL_CORNERS, Design, Scenario
from .sensors import read_instruments
from .uncertainty import read_uncertainty

__all__ = ["damper_from", "instruments_of", "model_document", "parse", "vehicle_from"]


@functools.lru_cache(maxsize=64)
def model_document(path: str) -> dict:
    """The raw tables of vehicle file ``path``, read once per process (do not change them)."""
    return params.read_toml(path)


@functools.lru_cache(maxsize=256)
def vehicle_from(path: Path, overrides: tuple = (), scale: tuple = ()) -> Vehicle:
    """The vehicle of file ``path`` with values set by ``overrides`` and multiplied by ``scale``.

    Both are tuples of ``(dotted key, value)``, e.g. ``(("body.mass", 1.1),)``.
    """
    data = copy.deepcopy(model_document(str(path)))
    for dotted, value in overrides:
        params.set_key(data, dotted, value, path)
    for dotted, value in scale:
        params.set_key(data, dotted, value, path, multiply=True)
    return Vehicle(read_parameters(Section(data, path)))


@functools.lru_cache(maxsize=128)
def _damper(path: Path, stamp: tuple[int, int], overrides: tuple) -> Damper:
    return load_damper(path, overrides)


def damper_from(path: Path, overrides: tuple = ()) -> Damper:
    """The damper model of file ``path`` with ``(key, value)`` ``overrides``, read once per content
    of the file (its modification time and size)."""
    try:
        status = os.stat(path)
        stamp = (status.st_mtime_ns, status.st_size)
    except OSError:
        return load_damper(path, overrides)   # says what is wrong with the path
    return _damper(Path(path), stamp, tuple(overrides))


def _path(section: Section, key: str, folder: Path) -> Path:
    path = folder / section.string(key)
    if not path.is_file():
        raise section.error(key, "the path of an existing file (relative to the design file)", str(path))
    return path


def _frozen(value: Any) -> Any:
    """A ``{value, unit}`` table as sorted pairs (vehicles are cached by their overrides)."""
    return tuple(sorted(value.items())) if isinstance(value, dict) else value


def _split(document: dict, path: Path, overrides: dict) -> tuple[dict, tuple, dict[str, tuple]]:
    """``(document with the design file's overrides set, model overrides, damper overrides by site)``."""
    data = copy.deepcopy(document)
    model_pairs: list[tuple[str, object]] = []
    damper_pairs: dict[str, list[tuple[str, object]]] = {}
    for dotted, value in overrides.items():
        if dotted.startswith("model."):
            model_pairs.append((dotted[len("model."):], _frozen(value)))
        elif dotted.startswith("dampers.") and dotted.count(".") >= 2:
            _, site, key = dotted.split(".", 2)
            damper_pairs.setdefault(site, []).append((key, _frozen(value)))
        else:
            params.set_key(data, dotted, value, path)
    return data, tuple(model_pairs), {site: tuple(pairs) for site, pairs in damper_pairs.items()}


def _dampers(top: Section, folder: Path, damper_overrides: dict, model: Path, model_overrides: tuple):
    """``(site -> damper file, site -> damper model)`` of ``[dampers]``, each site checked on the model."""
    table = top.section("dampers", None)
    dampers = {}
    if table is not None:
        for site in table.keys():
            dampers[site] = _path(table, site, folder)
        table.done()
    for site, pairs in damper_overrides.items():
        if site not in dampers:
            raise ParameterError(f"{top.file}: override 'dampers.{site}.{pairs[0][0]}': no site "
                                 f"'{site}' in [dampers] ({', '.join(dampers) or 'none'})")
    models = {site: damper_from(file, damper_overrides.get(site, ())) for site, file in dampers.items()}
    sites = vehicle_from(model, model_overrides).actuator_sites()
    for site in dampers:
        if site not in sites and site != ALL_CORNERS:
            raise ParameterError(f"{top.file}: key 'dampers.{site}': expected a corner or actuated mount of "
                                 f"{model} ({', '.join(sites)})")
    return dampers, models


def _design(name: str, table: Section, folder: Path, defaults: dict, has_dampers: bool,
            model_overrides: tuple) -> Design:
    """One ``[designs.NAME]`` table, read by its kind."""
    kind = KINDS[table.string("controller", choices=tuple(KINDS))]
    actuation = table.string("actuation", "mr" if has_dampers else "passive", choices=ACTUATIONS)
    if actuation == "mr" and not has_dampers:
        raise table.error("actuation", "'passive' or 'active': the file has no [dampers]", actuation)
    force_map = table.string("force_map", "active" if actuation == "active" else "clipped", choices=FORCE_MAPS)
    rate = table.positive("sample_rate", "Hz", defaults["sample_rate"])
    design_model = _path(table, "design_model", folder) if "design_model" in table else None
    if design_model is not None:
        vehicle_from(design_model, model_overrides)
    keep_passive = table.boolean("keep_passive", True)
    if not keep_passive and actuation != "active":
        raise table.error("keep_passive", "true unless actuation = 'active' (MR dampers always replace "
                                          "the passive ones)", keep_passive)
    substeps = table.integer("substeps") if "substeps" in table else defaults["substeps"]
    integrator = table.string("integrator", defaults["integrator"], choices=INTEGRATORS)
    reference_substeps = table.integer("reference_substeps") if "reference_substeps" in table else None
    runs_on = table.strings("scenarios") if "scenarios" in table else None
    redesign = table.boolean("redesign", False)
    sil = folder / table.string("sil") if "sil" in table else None   # checked when it runs (study.sil)
    if sil is not None and not kind.runner.is_law:
        raise table.error("sil", "no key of a bound or a preview law (it has no export to run)", str(sil))
    design = Design(name, kind.read(table), actuation, force_map, 1.0 / rate, design_model, keep_passive, substeps,
                    runs_on, kind.runner, redesign, sil, integrator=integrator, reference_substeps=reference_substeps)
    table.done()
    return design


def _scenario(name: str, table: Section, folder: Path, model: Path, model_overrides: tuple) -> Scenario:
    """One ``[scenarios.NAME]`` table."""
    scenario_model = _path(table, "model", folder) if "model" in table else model
    vehicle_from(scenario_model, model_overrides)
    perturb: tuple[tuple[str, float], ...] = ()
    if "perturb" in table:
        perturb_table = table.section("perturb")
        perturb = tuple((key, perturb_table.positive(key, "")) for key in perturb_table.keys())
        perturb_table.done()
        vehicle_from(scenario_model, model_overrides, perturb)
    forces = {}
    if "forces" in table:
        forces_table = table.section("forces")
        forces = {mass: engine_force_from_section(forces_table.section(mass)) for mass in forces_table.keys()}
        forces_table.done()
    scenario = Scenario(
        name=name,
        road=road_from_section(table.section("road")),
        speed=table.positive("speed", "m/s"),
        duration=table.positive("duration", "s"),
        seed=table.integer("seed", 0, minimum=0),
        noise=table.nonnegative("noise", "", 0.0),
        model=scenario_model,
        forces=forces,
        perturb=perturb,
        start=table.string("start", "equilibrium", choices=STARTS),
    )
    table.done()
    return scenario


def _measurable(vehicle: Vehicle, damper_models: dict) -> set[str]:
    """The signals a law of the study may measure (what a ``[sensors]`` key may name): the plant's
    outputs and inputs, each site's damper force, command, desired force and damper states."""
    plant = vehicle.plant()
    names = set(plant.output_labels) | set(plant.input_labels)
    states = {name for model in damper_models.values() for name in model.state_names}
    for site in vehicle.actuator_sites():
        names |= {vehicle.signal(site, kind) for kind in ("damper_force", "command", "desired_force")}
        names |= {vehicle.signal(site, f"damper_{state}") for state in states}
    return names


def instruments_of(study, path: Path):
    """The ``[sensors]`` and ``[actuator]`` of the TOML file ``path`` (nothing else in it), checked
    against ``study``'s model and ``[dampers]``."""
    top = Section(params.read_toml(path), path)
    top.meta()
    found = read_instruments(top, _measurable(study.vehicle(), study.damper_models), study.dampers)
    top.done()
    return found


def _scoring(top: Section, designs: dict[str, Design], scenarios: dict[str, Scenario]) -> dict:
    """``[scoring]``, and each design's ``scenarios`` checked against the file's."""
    path = top.file
    for name, design in designs.items():
        unknown = [s for s in design.scenarios or () if s not in scenarios]
        if unknown or design.scenarios == ():
            raise ParameterError(f"{path}: key 'designs.{name}.scenarios': expected a list of scenarios of this file "
                                 f"({', '.join(scenarios)}), got {list(design.scenarios or ())!r}")
        zero = getattr(design.controller, "fraction_baseline", None)
        if zero is not None and (zero not in designs or designs[zero].runner.is_bound
                                 or not set(design.scenarios or scenarios) <= set(designs[zero].scenarios
                                                                                 or scenarios)):
            causal = [n for n, d in designs.items() if not d.runner.is_bound]
            raise ParameterError(f"{path}: key 'designs.{name}.fraction_baseline': expected a causal design of this "
                                 f"file that runs on every scenario of the bound ({', '.join(causal)}), got {zero!r}")
    scoring = top.section("scoring")
    signals = scoring.strings("signals")
    baseline = scoring.string("baseline", choices=tuple(designs))
    if designs[baseline].scenarios is not None:
        raise ParameterError(f"{path}: key 'designs.{baseline}.scenarios': the baseline runs on every scenario "
                             f"(every ratio is to it); remove the key")
    comfort = scoring.strings("comfort", ())
    weighting = scoring.string("weighting", "Wk", choices=("Wk", "Wd"))
    scoring.done()
    return {"signals": signals, "baseline": baseline, "comfort": comfort, "weighting": weighting}


def parse(document: dict, path: Path, overrides: dict | None = None) -> tuple[dict, dict, dict]:
    """The fields of a study read from ``document`` (the design file at ``path``) with dotted
    ``overrides`` applied before validation; and its raw ``[published]`` and ``[report]`` tables,
    which are checked against the study once it stands (:mod:`mrcontrol.study.published`).

    Raises
    ------
    mrcontrol.params.ParameterError
        An unknown, missing or invalid key, naming the file and the key.
    """
    data, model_overrides, damper_overrides = _split(document, path, overrides or {})
    top = Section(data, path)
    folder = path.parent
    meta = top.meta()
    model = _path(top, "model", folder)
    vehicle_from(model, model_overrides)
    defaults = {"sample_rate": top.positive("sample_rate", "Hz", 1000.0),
                "substeps": top.integer("substeps") if "substeps" in top else None,
                "integrator": top.string("integrator", "rk4", choices=INTEGRATORS)}
    compile_loops = top.boolean("compile") if "compile" in top else None
    dampers, damper_models = _dampers(top, folder, damper_overrides, model, model_overrides)
    designs = {name: _design(name, table, folder, defaults, bool(dampers), model_overrides)
               for name, table in top.sections("designs").items()}
    scenarios = {name: _scenario(name, table, folder, model, model_overrides)
                 for name, table in top.sections("scenarios").items()}
    scoring = _scoring(top, designs, scenarios)
    instruments = read_instruments(top, _measurable(vehicle_from(model, model_overrides), damper_models), dampers)
    uncertainty = read_uncertainty(top.section("uncertainty", None), model_document(str(model)), dampers,
                                   damper_models)
    published = top.section("published", None)
    report = top.section("report", None)
    top.done()
    if not scoring["signals"]:
        raise ParameterError(f"{path}: key 'scoring.signals': expected at least one signal")
    fields = dict(file=path, meta=meta, model=model, dampers=dampers, designs=designs, scenarios=scenarios,
                  **scoring, model_overrides=model_overrides, damper_overrides=damper_overrides,
                  damper_models=damper_models, compile=compile_loops, uncertainty=uncertainty, instruments=instruments)
    return fields, published.data if published else {}, report.data if report else {}
