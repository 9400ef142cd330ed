"""Vehicles from their parameter files: quarter, half, full cars, seats, occupants, engines.

One description covers every vehicle of the papers. A body (rigid, or a flexible
beam) carries *corners* (suspension spring and passive damper to a wheel, tyre to
the road), named *points*, and *point masses* on spring-dampers (a seat, the
segments of an occupant, an engine on its mount). The degrees of freedom follow
from the geometry: a body has pitch when its corners differ in ``x`` and roll when
they differ in ``y``; so a single corner is the quarter car, front and rear the
half car in pitch, left and right the half car in roll, four corners the full car.
See ``docs/conventions.md`` for signs and signal names, ``docs/models.md`` for the
files.

Examples
--------
>>> from mrcontrol.vehicles import load_vehicle
>>> vehicle = load_vehicle("models/stutz2011_rigid.toml")
>>> vehicle.corner_names
('front', 'rear')
>>> plant = vehicle.plant(removed_dampers=("front", "rear"))
>>> plant.input_labels[:2]
['front_suspension_force', 'rear_suspension_force']
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import control
import numpy as np

from .. import params
from ..errors import UserError
from ..params import Meta, ParameterError, Section
from .assembly import ANGULAR_UNITS, Assembly, Point, combine
from .beam import FlexibleBody

__all__ = ["BEAM_ELEMENTS", "Beam", "Body", "BodyPoint", "Corner", "PointMass", "Vehicle", "VehicleParameters",
           "load_vehicle", "read_parameters"]


@dataclass(frozen=True)
class Body:
    """The sprung body: mass and, where it has those degrees of freedom, inertias."""

    mass: float
    pitch_inertia: float | None = None
    roll_inertia: float | None = None


@dataclass(frozen=True)
class Corner:
    """A wheel with its suspension (spring and passive damper) and tyre."""

    name: str
    x: float
    y: float
    wheel_mass: float
    suspension_stiffness: float
    suspension_damping: float
    tyre_stiffness: float
    tyre_damping: float


@dataclass(frozen=True)
class BodyPoint:
    """A named point on the body (seat base, engine mount)."""

    name: str
    x: float
    y: float


@dataclass(frozen=True)
class PointMass:
    """A mass moving vertically on a spring-damper to a body point or another mass."""

    name: str
    mass: float
    attached_to: str
    stiffness: float
    damping: float
    external_force: bool = False
    actuated: bool = False


@dataclass(frozen=True)
class Beam:
    """A flexible body: a uniform Euler-Bernoulli beam centred on the CG."""

    length: float
    bending_stiffness: float
    modal_damping_ratio: float
    wheelbase_elements: int
    overhang_elements: int
    #: free-free bending modes above this frequency (Hz) are dropped; None keeps them all
    max_bending_frequency: float | None = None


@dataclass(frozen=True)
class VehicleParameters:
    """Everything a vehicle file says, in SI units."""

    body: Body
    corners: tuple[Corner, ...]
    points: tuple[BodyPoint, ...] = ()
    masses: tuple[PointMass, ...] = ()
    beam: Beam | None = None
    meta: Meta = Meta()
    file: str = ""


#: most elements of a beam body a file may ask for, each span (seed 001 uses 10 in all)
BEAM_ELEMENTS = 100


def load_vehicle(path: str | Path) -> Vehicle:
    """Read and validate a vehicle file (a path, or the name of a built-in model: :mod:`mrcontrol.library`);
    see the module docstring."""
    from .. import library

    return Vehicle(read_parameters(params.load(library.resolved(path, library.models))))


def read_parameters(top: Section) -> VehicleParameters:
    """Validate the tables of a vehicle file (``[body]``, ``[corners.*]``, ...)."""
    meta = top.meta()
    corners = tuple(_read_corner(name, table) for name, table in top.sections("corners").items())
    points = tuple(
        BodyPoint(name, table.number("x", "m", 0.0), table.number("y", "m", 0.0))
        for name, table in _finished(top.sections("points", required=False))
    )
    masses = tuple(_read_mass(name, table) for name, table in top.sections("masses", required=False).items())
    beam = _read_beam(top.section("beam")) if "beam" in top else None
    has_pitch = beam is not None or len({corner.x for corner in corners}) > 1
    has_roll = len({corner.y for corner in corners}) > 1
    body_table = top.section("body")
    body = Body(
        mass=body_table.positive("mass", "kg"),
        pitch_inertia=body_table.positive("pitch_inertia", "kg m^2") if has_pitch and beam is None else None,
        roll_inertia=body_table.positive("roll_inertia", "kg m^2") if has_roll else None,
    )
    body_table.done()
    top.done()
    _check_geometry(top, corners, points, masses, beam, has_pitch, has_roll)
    return VehicleParameters(body, corners, points, masses, beam, meta, str(top.file))


def _finished(tables: dict[str, Section]):
    for name, table in tables.items():
        yield name, table
        table.done()


def _read_corner(name: str, table: Section) -> Corner:
    corner = Corner(
        name=name,
        x=table.number("x", "m", 0.0),
        y=table.number("y", "m", 0.0),
        wheel_mass=table.positive("wheel_mass", "kg"),
        suspension_stiffness=table.positive("suspension_stiffness", "N/m"),
        suspension_damping=table.nonnegative("suspension_damping", "N s/m"),
        tyre_stiffness=table.positive("tyre_stiffness", "N/m"),
        tyre_damping=table.nonnegative("tyre_damping", "N s/m"),
    )
    table.done()
    return corner


def _read_mass(name: str, table: Section) -> PointMass:
    mass = PointMass(
        name=name,
        mass=table.positive("mass", "kg"),
        attached_to=table.string("attached_to"),
        stiffness=table.positive("stiffness", "N/m"),
        damping=table.nonnegative("damping", "N s/m"),
        external_force=table.boolean("external_force", False),
        actuated=table.boolean("actuated", False),
    )
    table.done()
    return mass


def _read_beam(table: Section) -> Beam:
    beam = Beam(
        length=table.positive("length", "m"),
        bending_stiffness=table.positive("bending_stiffness", "N m^2"),
        modal_damping_ratio=table.number("modal_damping_ratio", "", minimum=0.0, maximum=1.0,
                                         expected="a damping ratio from 0 to 1"),
        # at most BEAM_ELEMENTS each: the state (4 per node) and the loop's code grow with their square
        wheelbase_elements=table.integer("wheelbase_elements", maximum=BEAM_ELEMENTS),
        overhang_elements=table.integer("overhang_elements", maximum=BEAM_ELEMENTS),
        max_bending_frequency=table.positive("max_bending_frequency", "Hz", None),
    )
    table.done()
    return beam


def _check_geometry(top, corners, points, masses, beam, has_pitch, has_roll) -> None:
    """Reject geometry the degrees of freedom cannot represent, naming the key."""
    for kind, items in (("corners", corners), ("points", points)):
        for item in items:
            if item.x != 0.0 and not has_pitch:
                raise ParameterError(f"{top.file}: key '{kind}.{item.name}.x': expected 0 m, "
                                     f"the body has no pitch (its corners share one x)")
            if item.y != 0.0 and not has_roll:
                raise ParameterError(f"{top.file}: key '{kind}.{item.name}.y': expected 0 m, "
                                     f"the body has no roll (its corners share one y)")
    if beam is not None:
        front, rear = max(c.x for c in corners), min(c.x for c in corners)
        if len(corners) != 2 or has_roll:
            raise ParameterError(f"{top.file}: key 'beam': expected a half car in pitch "
                                 "(two corners, front and rear, y = 0) under a beam body")
        if beam.length / 2 <= max(front, -rear):
            raise ParameterError(f"{top.file}: key 'beam.length': expected more than "
                                 f"{2 * max(front, -rear)} m, the beam must overhang both axles")
        for point in points:
            if abs(point.x) > beam.length / 2:
                raise ParameterError(f"{top.file}: key 'points.{point.name}.x': expected a point on the beam, "
                                     f"{-beam.length / 2} .. {beam.length / 2} m, got {point.x} m")
    names = [c.name for c in corners] + [p.name for p in points] + [m.name for m in masses]
    for name in names:
        if names.count(name) > 1 or name == "body":
            raise ParameterError(f"{top.file}: name '{name}' is used twice (corners, points and "
                                 "masses share one namespace; 'body' is reserved)")
    known = {"body"} | {p.name for p in points} | {m.name for m in masses}
    for mass in masses:
        if mass.attached_to not in known or mass.attached_to == mass.name:
            raise ParameterError(
                f"{top.file}: key 'masses.{mass.name}.attached_to': expected 'body', a point "
                f"({', '.join(p.name for p in points) or 'none'}) or another mass, got {mass.attached_to!r}"
            )
    _attachment_order(top.file, masses)


def _attachment_order(file, masses: tuple[PointMass, ...]) -> list[PointMass]:
    """The masses ordered so that each comes after what it is attached to."""
    ordered, remaining = [], list(masses)
    while remaining:
        ready = [m for m in remaining if m.attached_to not in {r.name for r in remaining}]
        if not ready:
            raise ParameterError(f"{file}: key 'masses.{remaining[0].name}.attached_to': "
                                 "the masses are attached to each other in a loop")
        for mass in ready:
            ordered.append(mass)
            remaining.remove(mass)
    return ordered


@dataclass(frozen=True)
class Vehicle:
    """A vehicle model; :meth:`plant` gives its linear part as a ``control.StateSpace``."""

    parameters: VehicleParameters

    @property
    def corner_names(self) -> tuple[str, ...]:
        """The corners, in file order (front to rear)."""
        return tuple(corner.name for corner in self.parameters.corners)

    def signal(self, corner: str, quantity: str) -> str:
        """The name of a corner's signal: ``front_suspension_deflection``, or
        ``suspension_deflection`` for a vehicle with a single corner."""
        single = len(self.parameters.corners) == 1 and corner == self.parameters.corners[0].name
        return quantity if single else f"{corner}_{quantity}"

    def actuator_sites(self) -> dict[str, tuple[str, str, str]]:
        """Where a damper or an actuator can act: site -> (force input, stroke output,
        stroke velocity output). The corners, then each actuated mount."""
        sites = {corner: (self.signal(corner, "suspension_force"), self.signal(corner, "suspension_deflection"),
                          self.signal(corner, "suspension_velocity")) for corner in self.corner_names}
        for mass in self.parameters.masses:
            if mass.actuated:
                sites[mass.name] = (f"{mass.name}_mount_force", f"{mass.name}_mount_deflection",
                                    f"{mass.name}_mount_velocity")
        return sites

    def flexible_body(self) -> FlexibleBody | None:
        """The beam body in modal coordinates, or ``None`` for a rigid body."""
        beam = self.parameters.beam
        return None if beam is None else self._beam_body(beam)

    def _beam_body(self, beam: Beam) -> FlexibleBody:
        corners = self.parameters.corners
        front, rear = max(c.x for c in corners), min(c.x for c in corners)
        half = beam.length / 2
        nodes = np.concatenate([
            np.linspace(-half, rear, beam.overhang_elements + 1)[:-1],
            np.linspace(rear, front, beam.wheelbase_elements + 1)[:-1],
            np.linspace(front, half, beam.overhang_elements + 1),
        ])
        return FlexibleBody.uniform(beam.length, self.parameters.body.mass, beam.bending_stiffness, nodes,
                                    beam.max_bending_frequency)

    def assembly(self, removed_dampers: tuple[str, ...] = ()) -> Assembly:
        """Assemble the vehicle; the passive dampers of ``removed_dampers`` are left out.

        Parameters
        ----------
        removed_dampers : tuple of str
            Corners whose passive damper an MR damper replaces.
        """
        unknown = set(removed_dampers) - set(self.corner_names)
        if unknown:
            raise UserError(f"no corner named {', '.join(map(repr, sorted(unknown)))} in "
                            f"{self.parameters.file or 'the vehicle'}; expected some of "
                            f"{', '.join(self.corner_names)}", parameter="removed_dampers")
        p = self.parameters
        block = Assembly()
        point_at, rotations = self._add_body(block)
        for dof, rotation in rotations.items():
            block.add_output(dof, rotation, unit=ANGULAR_UNITS["displacement"])
            block.add_output(f"{dof}_rate", rotation, "velocity", ANGULAR_UNITS["velocity"])
            block.add_output(f"{dof}_acceleration", rotation, "acceleration", ANGULAR_UNITS["acceleration"])

        centre = point_at(0.0, 0.0)
        _add_motion_outputs(block, "body", centre)

        for corner in p.corners:
            wheel = block.add_dof(self.signal(corner.name, "wheel"), corner.wheel_mass)
            top = point_at(corner.x, corner.y)
            damping = 0.0 if corner.name in removed_dampers else corner.suspension_damping
            block.add_link(top, wheel, corner.suspension_stiffness, damping)
            block.add_force(self.signal(corner.name, "suspension_force"), top, wheel)
            block.add_tyre(self.signal(corner.name, "road"), wheel, corner.tyre_stiffness, corner.tyre_damping)
            _add_motion_outputs(block, self.signal(corner.name, "wheel"), wheel)
            _add_motion_outputs(block, self.signal(corner.name, "body"), top)
            deflection = combine((1.0, top), (-1.0, wheel))
            block.add_output(self.signal(corner.name, "suspension_deflection"), deflection)
            block.add_output(self.signal(corner.name, "suspension_velocity"), deflection, "velocity")
            # the force of the passive damper in tension (0 where an MR damper replaces it)
            block.add_output(self.signal(corner.name, "passive_force"), combine((damping, deflection)),
                             "velocity", "N")
            block.add_tyre_output(self.signal(corner.name, "tyre_deflection"), wheel, self.signal(corner.name, "road"))

        anchors: dict[str, Point] = {"body": centre}
        for body_point_parameters in p.points:
            anchors[body_point_parameters.name] = point_at(body_point_parameters.x, body_point_parameters.y)
            _add_motion_outputs(block, body_point_parameters.name, anchors[body_point_parameters.name])
        for mass in _attachment_order(p.file, p.masses):
            if mass.name in block.dofs:  # a wheel's or the body's coordinate: front_wheel, pitch, bending_1
                raise ParameterError(f"{p.file or 'the vehicle'}: key 'masses.{mass.name}': expected a name that "
                                     f"is not a degree of freedom of the vehicle ({', '.join(block.dofs)})")
            own = block.add_dof(mass.name, mass.mass)
            anchor = anchors[mass.attached_to]
            anchors[mass.name] = own
            block.add_link(own, anchor, mass.stiffness, mass.damping)
            _add_motion_outputs(block, mass.name, own)
            if mass.actuated:
                block.add_force(f"{mass.name}_mount_force", own, anchor)
                mount = combine((1.0, own), (-1.0, anchor))
                block.add_output(f"{mass.name}_mount_deflection", mount)
                block.add_output(f"{mass.name}_mount_velocity", mount, "velocity")
            if mass.external_force:
                block.add_force(f"{mass.name}_force", own)
        return block

    def _add_body(self, block: Assembly):
        """Add the body's degrees of freedom; returns ``point_at(x, y)`` and its rotations.

        The rotations are the pitch (and roll) of the body at the CG: coordinates of a
        rigid body, the slope at the CG of a flexible one.
        """
        p = self.parameters
        if p.beam is not None:
            flexible = self._beam_body(p.beam)
            flexible.add_to(block, p.beam.modal_damping_ratio)
            return (lambda x, y: flexible.point(x)), {"pitch": flexible.point(0.0, derivative=1)}
        block.add_dof("body_heave", p.body.mass)
        rotations = {}
        for dof, inertia in (("pitch", p.body.pitch_inertia), ("roll", p.body.roll_inertia)):
            if inertia is not None:
                rotations[dof] = block.add_dof(dof, inertia)

        def point_at(x: float, y: float) -> Point:
            return combine((1.0, {"body_heave": 1.0}), (x, rotations.get("pitch", {})), (y, rotations.get("roll", {})))

        return point_at, rotations

    def plant(self, removed_dampers: tuple[str, ...] = ()) -> control.StateSpace:
        """The linear part as a ``control.StateSpace`` with named signals.

        Parameters
        ----------
        removed_dampers : tuple of str
            Corners whose passive damper is left out (the MR variant). The default keeps
            them all (the passive vehicle, and the active variant with its actuators).
        """
        with np.errstate(all="ignore"):  # a vanishing mass: said below, by file
            plant = self.assembly(tuple(removed_dampers)).state_space()
        for label in ("A", "B", "C", "D"):
            matrix = getattr(plant, label)
            if not np.all(np.isfinite(matrix)):
                raise ParameterError(f"{self.parameters.file or 'the vehicle'}: the plant's {label} matrix is not "
                                     f"finite (a mass or inertia too small, or a stiffness or damping too large, "
                                     f"for double precision); expected physical values in SI units")
        return plant

    def signal_units(self, command_units: Mapping[str, str] | None = None) -> dict[str, str]:
        """Signal name -> its SI unit, for every signal the vehicle names: the plant's outputs
        and inputs, and at each actuator site the damper or actuator force, the desired force
        and (with ``command_units``, site -> the damper's command unit) the command.

        Examples
        --------
        >>> from mrcontrol.vehicles import load_vehicle
        >>> units = load_vehicle("models/stutz2011_rigid.toml").signal_units({"front": "V"})
        >>> units["driver_acceleration"], units["pitch_rate"], units["front_tyre_deflection"], units["front_command"]
        ('m/s²', 'rad/s', 'm', 'V')
        """
        units = dict(self.assembly().units)
        for site in self.actuator_sites():
            units[self.signal(site, "damper_force")] = "N"
            units[self.signal(site, "desired_force")] = "N"
        for site, unit in (command_units or {}).items():
            units[self.signal(site, "command")] = unit
        return units


def _add_motion_outputs(block: Assembly, name: str, point: Point) -> None:
    block.add_output(f"{name}_displacement", point)
    block.add_output(f"{name}_velocity", point, "velocity")
    block.add_output(f"{name}_acceleration", point, "acceleration")
