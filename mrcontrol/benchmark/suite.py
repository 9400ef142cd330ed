"""The suite file of the benchmark of controllers: vehicles, families, the protocol, every key checked.

A suite (``benchmarks/suite.toml``, schema in ``docs/benchmark.md``) names

- ``[protocol]``: the objective and constraints each family is tuned for (the expressions of ``mrcontrol tune``;
  ``TYRE`` in a constraint stands for each tyre signal of the vehicle, one constraint per tyre), the evaluations
  each family's tune may spend (the same for every family: ``evaluations``, ``quick_evaluations``), the road
  seeds it is tuned on (``train_seeds``) and those it is scored on (``test_seeds``), which never overlap;
- ``[vehicles.NAME]``: a design file whose car, dampers, sample rate and scoring are taken (its designs and
  scenarios are not), the tyre signals, the roads (``[vehicles.NAME.roads.ROAD]``, scenario tables of a design
  file: the random ones are tuned and scored, the others only scored), the design the ratios are taken to
  (``baseline``, a design of the file; default the file's baseline), the comfort signals where the file scores
  none or others (``comfort``; the first is what ``a_w`` reads), the RK4 sub-steps of every family's design
  (``substeps``; default each design's), whether its tunes' candidates run compiled (``tune_compiled``; default
  on CasADi's virtual machine), and per family keys of this vehicle
  (``[vehicles.NAME.families.FAMILY]``; ``skip = "why"`` where the family does not apply);
- ``[families.NAME]``: a design table (``controller``, ``actuation`` and its keys) and ``gains = { KEY = [LOW,
  HIGH] }``, the free gains its tune searches; ``quick = false`` leaves it out of ``--quick``.

:func:`read_suite` reads and checks it; :meth:`Suite.document` is the design document of one vehicle with every
family as a design (what the benchmark runs and writes, tuned, for ``simulate``).

Examples
--------
>>> suite = read_suite("benchmarks/suite.toml")
>>> set(suite.protocol.train_seeds) & set(suite.protocol.test_seeds)
set()
>>> sorted(name for name, vehicle in suite.vehicles.items() if vehicle.quick)
['savaresi_quarter', 'shen_quarter']
"""

from __future__ import annotations

import copy
import hashlib
import math
from dataclasses import dataclass, field
from pathlib import Path

from .. import params
from ..errors import UserError
from ..params import ParameterError, Section
from ..study import Study

__all__ = ["BASELINE", "POPULATION", "TYRE", "Family", "Gain", "Protocol", "Suite", "SuiteVehicle", "read_suite"]

#: what ``TYRE`` in a constraint of ``[protocol]`` stands for: each tyre signal of the vehicle
TYRE = "TYRE"
#: the name of the baseline design in a vehicle's document (the file's design it copies is the vehicle's ``baseline``)
BASELINE = "baseline"
#: candidates per free gain in the first generation of :func:`mrcontrol.tune.tune`'s search: a budget below it
#: would be overspent by families with more gains
POPULATION = 5
#: keys of a vehicle's design file the benchmark's document keeps (its car, dampers, how it runs, how it is scored)
_KEPT = ("model", "sample_rate", "substeps", "integrator", "compile", "dampers", "scoring")


@dataclass(frozen=True)
class Gain:
    """One free gain of a family: its key in the design table and its range (the key's SI unit)."""

    key: str
    low: float
    high: float


@dataclass(frozen=True)
class Family:
    """A controller family: its design table (without ``gains`` and ``quick``) and its free gains."""

    name: str
    table: dict
    gains: tuple[Gain, ...]
    quick: bool


@dataclass(frozen=True)
class SuiteVehicle:
    """A vehicle of the suite: the design file it comes from and what the benchmark adds to it."""

    name: str
    file: Path
    tyres: tuple[str, ...]
    roads: dict
    baseline: str
    families: dict
    quick: bool
    #: the comfort signals scored (the first is what ``a_w`` reads); empty: the file's
    comfort: tuple[str, ...] = ()
    #: RK4 sub-steps of every family's design on this vehicle (``None``: each design's default)
    substeps: int | None = None
    #: whether the tunes' candidates run compiled on this vehicle (default: on CasADi's virtual machine)
    tune_compiled: bool = False
    #: the design file's document, as read once (do not change it)
    source: dict = field(default_factory=dict, repr=False, compare=False)

    def skipped(self, family: str) -> str | None:
        """Why ``family`` does not apply to this vehicle, as the suite says it (``None``: it may)."""
        return self.families.get(family, {}).get("skip")


@dataclass(frozen=True)
class Protocol:
    """How every family is tuned and scored (``[protocol]``)."""

    objective: str
    constraints: tuple[str, ...]
    evaluations: int
    quick_evaluations: int
    train_seeds: tuple[int, ...]
    test_seeds: tuple[int, ...]
    seed: int
    edge: float

    def constraints_for(self, tyres: tuple[str, ...]) -> list[str]:
        """The constraints of a vehicle: one per tyre signal where a constraint names ``TYRE``."""
        found: list[str] = []
        for text in self.constraints:
            found += [text.replace(TYRE, tyre) for tyre in tyres] if TYRE in text else [text]
        return found


@dataclass(frozen=True)
class Suite:
    """A suite file read and checked (:func:`read_suite`)."""

    file: Path
    name: str
    protocol: Protocol
    vehicles: dict[str, SuiteVehicle]
    families: dict[str, Family]

    def document(self, vehicle: str, families: list[str] | None = None) -> dict:
        """The design document of ``vehicle`` with ``families`` (default every one) as designs beside the
        baseline, each family's free gains at the middle of their ranges where neither table sets them, its
        random roads at the first training seed. Relative paths are the vehicle file's (load it with that path)."""
        entry = self.vehicles[vehicle]
        source = entry.source
        document = {key: copy.deepcopy(source[key]) for key in _KEPT if key in source}
        document["meta"] = {"name": f"{self.name}: {vehicle}",
                            "notes": [f"the benchmark of controllers (mrcontrol benchmark) on {entry.file.name}: "
                                      f"'{BASELINE}' is its design '{entry.baseline}'"]}
        scoring = document.setdefault("scoring", {})
        scoring["baseline"] = BASELINE
        scoring["signals"] = list(scoring.get("signals", [])) + [t for t in entry.tyres
                                                                  if t not in scoring.get("signals", [])]
        if entry.comfort:
            scoring["comfort"] = list(entry.comfort)
        if entry.substeps is not None:
            document["substeps"] = entry.substeps
        designs = {BASELINE: copy.deepcopy(source["designs"][entry.baseline])}
        for name in self.families if families is None else families:
            designs[name] = self.design_table(vehicle, name)
        document["designs"] = designs
        document["scenarios"] = {road: {**copy.deepcopy(table), "seed": self.protocol.train_seeds[0]}
                                 for road, table in entry.roads.items()}
        return document

    def fingerprint(self) -> str:
        """A digest of everything a benchmark of this suite reads: the suite file's bytes (every family's table)
        and the fingerprint of each vehicle's study with its baseline alone (:meth:`mrcontrol.study.Study.fingerprint`:
        its car, dampers, roads and their files); what a run's journal is checked against."""
        digest = hashlib.sha256(self.file.read_bytes())
        for name, vehicle in self.vehicles.items():
            digest.update(name.encode() + b"\0")
            digest.update(Study.from_document(self.document(name, []), vehicle.file).fingerprint().encode())
        return digest.hexdigest()

    def design_table(self, vehicle: str, family: str) -> dict:
        """The design table of ``family`` on ``vehicle``: the family's keys, the vehicle's on top, each free gain
        that neither sets at the middle of its range."""
        found = {**copy.deepcopy(self.families[family].table),
                 **{k: v for k, v in self.vehicles[vehicle].families.get(family, {}).items() if k != "skip"}}
        for gain in self.families[family].gains:
            found.setdefault(gain.key, 0.5 * (gain.low + gain.high))
        return found


def _seeds(section: Section, key: str) -> tuple[int, ...]:
    values = section.numbers(key, "")
    if not values or not all(value == int(value) for value in values):
        raise section.error(key, "a list of whole road seeds", list(values))
    seeds = tuple(int(value) for value in values)
    if seeds != tuple(range(seeds[0], seeds[0] + len(seeds))):
        raise section.error(key, "consecutive seeds in ascending order (a realisation is seed, seed + 1, ...)",
                            list(seeds))
    return seeds


def _protocol(section: Section) -> Protocol:
    objective = section.string("objective", "a_w")
    constraints = section.strings("constraints", ())
    evaluations = section.integer("evaluations", minimum=2)
    quick = section.integer("quick_evaluations", minimum=2)
    train, test = _seeds(section, "train_seeds"), _seeds(section, "test_seeds")
    shared = sorted(set(train) & set(test))
    if shared:
        raise section.error("test_seeds", "seeds apart from train_seeds (a family is never scored on the roads "
                            f"it was tuned on); both have {', '.join(map(str, shared))}", list(test))
    seed = section.integer("seed", 0, minimum=0)
    edge = section.number("edge", "", 0.01)
    if not 0 <= edge < 0.5:
        raise section.error("edge", "a fraction of a gain's range from 0 to 0.5", edge)
    section.done()
    return Protocol(objective, constraints, evaluations, quick, train, test, seed, edge)


def _family(name: str, section: Section) -> Family:
    gains = []
    table = section.section("gains", None)
    for key in table.keys() if table is not None else []:
        values = table.numbers(key, "")
        if not (len(values) == 2 and all(math.isfinite(v) for v in values) and values[0] < values[1]):
            raise table.error(key, "[LOW, HIGH], two finite numbers in the key's SI unit, LOW below HIGH",
                              list(values))
        gains.append(Gain(key, values[0], values[1]))
    section.boolean("quick", True)
    section.string("controller")   # every family names its controller; its other keys are the design's, checked there
    design = {key: copy.deepcopy(value) for key, value in section.data.items() if key not in ("gains", "quick")}
    return Family(name, design, tuple(gains), section.boolean("quick", True))


def _vehicle(name: str, section: Section, folder: Path, families: dict[str, Family]) -> SuiteVehicle:
    file = folder / section.string("file")
    if not file.is_file():
        raise section.error("file", "the path of an existing design file (relative to the suite)", str(file))
    source = params.read_toml(file)
    designs = source.get("designs", {})
    baseline = section.string("baseline", source.get("scoring", {}).get("baseline", ""))
    if baseline not in designs:
        raise section.error("baseline", f"a design of {file} ({', '.join(designs)})", baseline)
    tyres = section.strings("tyres")
    if not tyres:
        raise section.error("tyres", "at least one tyre signal of the vehicle")
    roads = {road: copy.deepcopy(table.data) for road, table in section.sections("roads").items()}
    overrides = {}
    for family, table in section.sections("families", required=False).items():
        if family not in families:
            raise section.error(f"families.{family}", f"a family of [families] ({', '.join(families)})", family)
        if "skip" in table:
            table.string("skip")
        overrides[family] = copy.deepcopy(table.data)
    quick = section.boolean("quick", False)
    comfort = section.strings("comfort", ())
    substeps = section.integer("substeps", minimum=1) if "substeps" in section else None
    tune_compiled = section.boolean("tune_compiled", False)
    section.done()
    return SuiteVehicle(name, file, tyres, roads, baseline, overrides, quick, comfort, substeps, tune_compiled,
                        source)


def read_suite(path: str | Path) -> Suite:
    """Read and check the suite file ``path`` (:class:`Suite`).

    Raises
    ------
    mrcontrol.errors.UserError
        A missing file, an unknown or invalid key (named with the file), overlapping seeds.
    """
    path = Path(path)
    if not path.is_file():
        raise UserError(f"{path}: no such suite file")
    top = Section(params.read_toml(path), path)
    meta = top.meta()
    protocol = _protocol(top.section("protocol"))
    families = {name: _family(name, section) for name, section in top.sections("families").items()}
    if not families:
        raise ParameterError(f"{path}: key 'families': expected at least one family")
    vehicles = {name: _vehicle(name, section, path.parent, families)
                for name, section in top.sections("vehicles").items()}
    top.done()
    widest = max(families.values(), key=lambda family: len(family.gains))
    for key in ("evaluations", "quick_evaluations"):   # every family's tune spends the same budget
        if getattr(protocol, key) < POPULATION * len(widest.gains):
            raise ParameterError(f"{path}: key 'protocol.{key}': expected at least "
                                 f"{POPULATION * len(widest.gains)} ({POPULATION} per free gain of family "
                                 f"'{widest.name}': the smallest population of tune's search), got "
                                 f"{getattr(protocol, key)}")
    for vehicle in vehicles.values():
        for family in families:
            if vehicle.skipped(family) is None:
                for key in vehicle.families.get(family, {}):
                    if any(g.key == key for g in families[family].gains):
                        raise ParameterError(f"{path}: key 'vehicles.{vehicle.name}.families.{family}.{key}': "
                                             f"a free gain of family '{family}' is tuned, not set")
    return Suite(path, meta.name or path.stem, protocol, vehicles, families)

