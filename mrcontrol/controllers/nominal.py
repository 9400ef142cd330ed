"""The nominal-model toolkit of the model-based designs (LQR, LQG, VSC, MPC).

Stutz & Rochinha (2011) design every controller on a *nominal* model: the rigid half
vehicle of their Fig. 1 and Eq. (1), the body with its suspensions and tyres and no
seat-driver ("these models were not considered in the synthesis"). This module gives

- :func:`nominal_model`: that model from any vehicle, as a ``control.StateSpace``
  whose states are **signals the closed loop can measure**, so that a state-feedback
  law reads its states by name (``body_displacement``, ``pitch``, ``body_velocity``,
  ``pitch_rate``, then each wheel's displacement and velocity);
- :func:`quadratic_cost`: ``Q, R, N`` of a cost on outputs that depend on the control
  (body accelerations): ``z' W z + r u' u`` with ``z = C x + D u`` gives the cross
  term ``N = C' W D`` of Eqs. (17) and (49); :func:`ride_cost_rows` the outputs a ride
  cost weighs;
- the helpers a law uses while it is built: :func:`design_nominal` (the nominal model
  of a build's design vehicle), :func:`measured_states` (its states from the
  measurements), :func:`commands_for_body_forces`.

Forces are the paper's control forces ``u``: on the body, positive up (the plant
input ``<corner>_suspension_force``); a damper is asked for the tension ``-u``
(docs/conventions.md).

Examples
--------
>>> from mrcontrol.vehicles import load_vehicle
>>> nominal = nominal_model(load_vehicle("models/stutz2011_rigid.toml"))
>>> nominal.plant.state_labels[:4]
['body_displacement', 'pitch', 'body_velocity', 'pitch_rate']
>>> nominal.forces
('front_suspension_force', 'rear_suspension_force')
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import casadi as ca
import control
import numpy as np

from ..errors import UserError
from .base import BuildContext

__all__ = ["BODY_ACCELERATIONS", "BODY_POSITIONS", "BODY_RATES", "BODY_SENSORS", "NOMINAL_MODES", "NominalModel",
           "check_weights", "commands_for_body_forces", "controlled_corners", "design_nominal", "measured_states",
           "measured_vector", "nominal_model", "quadratic_cost", "ride_cost_rows"]

#: Which nominal model a design for MR dampers uses: the vehicle as built (its passive
#: dampers removed where MR dampers sit, the MR force being the whole suspension force)
#: or the nominal vehicle with its passive dampers (the MR force replacing the control
#: force ``u`` of an active suspension).
NOMINAL_MODES = ("as_built", "passive")

#: The rigid-body states of a nominal model, as measured signals: positions then rates.
BODY_POSITIONS = ("body_displacement", "pitch", "roll")
BODY_RATES = ("body_velocity", "pitch_rate", "roll_rate")
#: The body accelerations of the ride-comfort terms (r1 heave, r2 the rotations).
BODY_ACCELERATIONS = ("body_acceleration", "pitch_acceleration", "roll_acceleration")
#: Where a law measures the body states: above each corner (the suspension top mounts,
#: ``<corner>_body_displacement`` and ``_velocity``, mapped to the body states by least
#: squares: exact on a rigid body, and collocated with the suspension forces on a
#: flexible one) or at the centre of gravity (``body_displacement``, ``pitch``, ...).
BODY_SENSORS = ("corners", "centre")


@dataclass(frozen=True)
class NominalModel:
    """A design model whose states are measurable signals.

    Attributes
    ----------
    plant : control.StateSpace
        States named by the signals they equal (body states, then wheel states);
        inputs and outputs those of the vehicle plant.
    body : tuple of str
        The body states ``x_b`` (e.g. ``body_displacement, pitch, body_velocity, pitch_rate``).
    wheels : tuple of str
        The wheel states ``x_w`` (each wheel's displacement, then each wheel's velocity).
    forces : tuple of str
        The control inputs (``<corner>_suspension_force`` of each actuated corner).
    corners : tuple of str
        The actuated corners, in the order of ``forces``.
    deflections, tyre_deflections : tuple of str
        The suspension and tyre deflection outputs of every corner.
    """

    plant: control.StateSpace
    body: tuple[str, ...]
    wheels: tuple[str, ...]
    forces: tuple[str, ...]
    corners: tuple[str, ...]
    deflections: tuple[str, ...] = ()
    tyre_deflections: tuple[str, ...] = ()

    def block(self, rows: tuple[str, ...], columns: tuple[str, ...]) -> np.ndarray:
        """The part of ``A`` from states ``columns`` to the rates of states ``rows``."""
        states = list(self.plant.state_labels)
        return self.plant.A[np.ix_([states.index(r) for r in rows], [states.index(c) for c in columns])]

    def input_block(self, rows: tuple[str, ...], inputs: tuple[str, ...]) -> np.ndarray:
        """The part of ``B`` from ``inputs`` to the rates of states ``rows``."""
        states, labels = list(self.plant.state_labels), list(self.plant.input_labels)
        return self.plant.B[np.ix_([states.index(r) for r in rows], [labels.index(i) for i in inputs])]

    def body_from_corners(self) -> tuple[tuple[str, ...], np.ndarray]:
        """The body-point signals above each corner and ``M`` with ``x_b = M y`` (least squares)."""
        points = tuple(d.replace("suspension_deflection", "body_displacement") for d in self.deflections)
        names = points + tuple(p.replace("_displacement", "_velocity") for p in points)
        c, _ = self.output_rows(names, ())
        states = list(self.plant.state_labels)
        columns = [states.index(b) for b in self.body]
        others = [i for i in range(len(states)) if i not in columns]
        if np.abs(c[:, others]).max() > 0 or np.linalg.matrix_rank(c[:, columns]) < len(columns):
            raise UserError("the body points above the corners do not give the body's states")
        return names, np.linalg.pinv(c[:, columns])

    def output_rows(self, outputs: tuple[str, ...], inputs: tuple[str, ...]) -> tuple[np.ndarray, np.ndarray]:
        """``C`` and ``D`` (restricted to ``inputs``) of ``outputs``."""
        labels = list(self.plant.output_labels)
        rows = [labels.index(name) for name in outputs]
        columns = [list(self.plant.input_labels).index(name) for name in inputs]
        return self.plant.C[rows, :], self.plant.D[np.ix_(rows, columns)]


def nominal_model(vehicle, corners: tuple[str, ...] | None = None,
                  removed_dampers: tuple[str, ...] = ()) -> NominalModel:
    """The nominal model of ``vehicle``: its rigid body and corners, without point masses.

    Parameters
    ----------
    vehicle : Vehicle
        A vehicle with a rigid body (seed 001 designs on the rigid body; a beam body has
        no finite set of rigid states to follow).
    corners : tuple of str, optional
        The actuated corners (default: all).
    removed_dampers : tuple of str
        Corners whose passive damper is left out (an MR damper replaces it).

    Raises
    ------
    UserError
        A flexible body, or an unknown corner.
    """
    from ..vehicles import Vehicle

    parameters = vehicle.parameters
    if parameters.beam is not None:
        raise UserError(f"{parameters.file}: the nominal model must have a rigid body; design on a rigid "
                        "model (design key 'design_model')")
    corners = tuple(vehicle.corner_names if corners is None else corners)
    unknown = [c for c in corners if c not in vehicle.corner_names]
    if unknown:
        raise UserError(f"{parameters.file}: the controller drives corner '{unknown[0]}', which the design "
                        f"model does not have ({', '.join(vehicle.corner_names)}); it drives corners only")
    bare = Vehicle(replace(parameters, masses=()))
    plant = bare.plant(removed_dampers=tuple(removed_dampers))
    outputs = list(plant.output_labels)
    body = tuple(n for n in BODY_POSITIONS if n in outputs) + tuple(n for n in BODY_RATES if n in outputs)
    wheels = (tuple(bare.signal(c, "wheel_displacement") for c in bare.corner_names)
              + tuple(bare.signal(c, "wheel_velocity") for c in bare.corner_names))
    names = body + wheels
    rows = [outputs.index(n) for n in names]
    transform = plant.C[rows, :]
    if transform.shape[0] != plant.nstates or abs(np.linalg.det(transform)) < 1e-12 or plant.D[rows].any():
        raise UserError(f"{parameters.file}: the body and wheel signals do not give the nominal model's state")
    inverse = np.linalg.inv(transform)
    measured = control.ss(transform @ plant.A @ inverse, transform @ plant.B, plant.C @ inverse, plant.D,
                          states=list(names), inputs=list(plant.input_labels),
                          outputs=list(plant.output_labels), name="nominal")
    forces = tuple(bare.signal(c, "suspension_force") for c in corners)
    deflections = tuple(bare.signal(c, "suspension_deflection") for c in bare.corner_names)
    tyres = tuple(bare.signal(c, "tyre_deflection") for c in bare.corner_names)
    return NominalModel(measured, body, wheels, forces, corners, deflections, tyres)


def quadratic_cost(c: np.ndarray, d: np.ndarray, weights, control_weight: float):
    """``Q, R, N`` of ``sum_i w_i z_i^2 + r u'u`` with ``z = C x + D u``.

    Parameters
    ----------
    c, d : ndarray
        Rows of the weighted outputs.
    weights : sequence of float
        One weight per row.
    control_weight : float
        ``r``, the weight of every control force.

    Returns
    -------
    Q, R, N : ndarray
        ``C' W C``, ``D' W D + r I``, ``C' W D``: the cost ``x'Qx + 2 x'N u + u'R u``.

    Examples
    --------
    >>> import numpy as np
    >>> q, r, n = quadratic_cost(np.array([[1.0, 0.0]]), np.array([[2.0]]), [3.0], 0.5)
    >>> q.tolist(), r.tolist(), n.tolist()
    ([[3.0, 0.0], [0.0, 0.0]], [[12.5]], [[6.0], [0.0]])
    """
    w = np.diag(np.asarray(weights, float))
    q, r = c.T @ w @ c, d.T @ w @ d + control_weight * np.eye(d.shape[1])
    return (q + q.T) / 2, (r + r.T) / 2, c.T @ w @ d


def ride_cost_rows(nominal: NominalModel, outputs, heave: float, rotation: float, deflection: float,
                   tyre: float | None = None) -> tuple[tuple[str, ...], list[float]]:
    """The outputs a ride cost weighs, and their weights.

    The body accelerations among ``outputs`` (heave weighted ``heave``, pitch and roll
    ``rotation``), every suspension deflection (``deflection``) and, unless ``tyre`` is
    ``None``, every tyre deflection (``tyre``).
    """
    accelerations = tuple(name for name in BODY_ACCELERATIONS if name in outputs)
    rows = accelerations + nominal.deflections
    weights = [heave if name == "body_acceleration" else rotation for name in accelerations]
    weights += [deflection] * len(nominal.deflections)
    if tyre is not None:
        rows += nominal.tyre_deflections
        weights += [tyre] * len(nominal.tyre_deflections)
    return rows, weights


def check_weights(**weights) -> None:
    for name, value in weights.items():
        if not (np.isfinite(value) and value >= 0):
            raise UserError(f"weight {name} must be a number >= 0, got {value}")


def controlled_corners(context: BuildContext) -> tuple[str, ...]:
    """The actuated sites of ``context``, checked to be corners of the design vehicle."""
    corners = tuple(context.actuators)
    vehicle = context.design_model()
    others = [c for c in corners if c not in vehicle.corner_names]
    if others:
        raise UserError(f"this controller drives suspension corners only; '{others[0]}' is not one")
    return corners


def design_nominal(context: BuildContext, nominal: str = "as_built") -> NominalModel:
    """The nominal model of the design vehicle with the passive dampers this design keeps.

    ``nominal = "as_built"`` removes the passive damper wherever the loop does (an MR damper,
    or an actuator that replaces it); ``"passive"`` keeps them all (the nominal vehicle of
    the paper's Eq. 1).
    """
    if nominal not in NOMINAL_MODES:
        raise UserError(f"nominal must be one of {', '.join(NOMINAL_MODES)}, got {nominal!r}")
    corners = controlled_corners(context)
    removed = context.removed_dampers if nominal == "as_built" else ()
    return nominal_model(context.design_model(), corners, removed)


def measured_vector(context: BuildContext, names) -> ca.SX:
    """The measured signals ``names`` as one column."""
    return ca.vertcat(*[context.measure(name) for name in names])


def measured_states(context: BuildContext, nominal: NominalModel, names, sensors: str = "corners") -> ca.SX:
    """The nominal model's states ``names`` from the closed loop's measurements.

    Body states come from the sensors of :data:`BODY_SENSORS`; every other state (a
    wheel's displacement or velocity, a road) is a signal of its own name.
    """
    if sensors not in BODY_SENSORS:
        raise UserError(f"sensors must be one of {', '.join(BODY_SENSORS)}, got {sensors!r}")
    if sensors == "centre":
        return measured_vector(context, names)
    points, matrix = nominal.body_from_corners()
    body = ca.mtimes(ca.DM(matrix), measured_vector(context, points))
    return ca.vertcat(*[body[nominal.body.index(n)] if n in nominal.body else context.measure(n) for n in names])


def commands_for_body_forces(context: BuildContext, corners, forces, outlined: bool = False) -> list:
    """The commands that deliver the body forces ``forces`` (positive up) at ``corners``
    (``outlined``: as :meth:`~.base.BuildContext.command_for_force`)."""
    return [context.command_for_force(corner, -forces[i], outlined) for i, corner in enumerate(corners)]
