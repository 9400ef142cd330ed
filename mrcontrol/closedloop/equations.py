"""The closed loop's continuous-time equations, with the vehicle's matrices as parameters.

With the command held, the vehicle (linear about its static equilibrium) and every
damper's internal states evolve as ``rates(state, command, disturbance, parameters)``,
and the loop records ``signals(state, command, disturbance, parameters)``: the plant's
outputs, each site's damper force, command and damper states, the passive dampers'
forces of the other corners and the disturbances, in the order of
:func:`recorded_signal_names`. The non-zero entries of the plant's matrices (the
acceleration rows of ``A``, and ``B``, ``C``, ``D``: :func:`parameter_pattern`) are an
input, so that one built loop serves every perturbed vehicle of the same structure
(:func:`parameter_values`). The functions take the :class:`~mrcontrol.closedloop.ClosedLoop`
whose equations they write.

Examples
--------
>>> import numpy as np
>>> from mrcontrol.closedloop import ClosedLoop
>>> from mrcontrol.vehicles import load_vehicle
>>> loop = ClosedLoop(load_vehicle("models/sosthene2018_quarter.toml"), compile=False)
>>> rates, signals = closed_loop_equations(loop)
>>> rates.size1_out(0) == loop.plant.nstates, signals.size1_out(0) == len(recorded_signal_names(loop))
(True, True)
>>> at_rest = rates(np.zeros(loop.plant.nstates), [], np.zeros(len(loop.disturbances)), parameter_values(loop))
>>> float(abs(np.asarray(at_rest)).max())
0.0
"""

from __future__ import annotations

import copy
import dataclasses
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from ..errors import UserError

if TYPE_CHECKING:  # pragma: no cover - types only: closedloop imports this module
    from .loop import ClosedLoop
    from ..vehicles import Vehicle

__all__ = ["closed_loop_equations", "damper_equations", "damper_field", "damper_field_names", "parameter_pattern",
           "parameter_values", "plant_matrices", "recorded_signal_names", "site_output_rows", "with_damper_fields"]


def _sparsity(mask: np.ndarray) -> ca.Sparsity:
    """The CasADi sparsity of the true entries of ``mask`` (non-zeros in column-major order)."""
    rows, columns = np.nonzero(mask)
    return ca.Sparsity.triplet(mask.shape[0], mask.shape[1], rows.tolist(), columns.tolist())


def _unsited_corners(loop: ClosedLoop) -> list[str]:
    """The corners without an MR damper or actuator: each records its passive damper's force."""
    return [corner for corner in loop.vehicle.corner_names if corner not in loop.sites]


def recorded_signal_names(loop: ClosedLoop) -> tuple[str, ...]:
    """The names of the signals of :func:`closed_loop_equations`, in their order.

    Parameters
    ----------
    loop : ClosedLoop
        The loop (its plant, sites, actuator models and disturbances are set).

    Returns
    -------
    tuple of str
        The plant's outputs; each site's ``damper_force``, ``command`` and damper states;
        each other corner's ``damper_force`` (its passive damper's, so that damper forces
        compare across every design of a study); the disturbances (road displacement and
        velocity at each wheel, external forces: the designs that assume the road known,
        seed 001's LQG, measure them).
    """
    vehicle = loop.vehicle
    outputs = list(loop.plant.output_labels)
    extra = []
    for site, model in loop.actuator_models.items():
        extra += [vehicle.signal(site, "damper_force"), vehicle.signal(site, "command")]
        if model is not None:
            extra += [vehicle.signal(site, f"damper_{name}") for name in model.state_names]
    extra += [vehicle.signal(corner, "damper_force") for corner in _unsited_corners(loop)]
    return tuple(outputs + extra + list(loop.disturbances))


def parameter_pattern(loop: ClosedLoop) -> list[np.ndarray]:
    """Where the parameters sit in the loop's plant.

    Parameters
    ----------
    loop : ClosedLoop
        The loop whose nominal plant sets the structure.

    Returns
    -------
    list of ndarray of bool
        The non-zeros of the acceleration rows of ``A`` and of ``B``, ``C``, ``D`` (the
        kinematic rows ``q' = v`` are structure, not parameters).
    """
    half = loop.plant.nstates // 2
    a, b, c, d = (np.asarray(m, float) for m in (loop.plant.A, loop.plant.B, loop.plant.C, loop.plant.D))
    return [a[half:] != 0, b[half:] != 0, c != 0, d != 0]


def parameter_values(loop: ClosedLoop, vehicle: Vehicle | None = None, dampers: dict | None = None) -> np.ndarray:
    """The matrices of ``vehicle`` as the loop's parameter input, then the damper parameters that
    are inputs of the loop (:attr:`~mrcontrol.closedloop.ClosedLoop.damper_parameters`).

    Parameters
    ----------
    loop : ClosedLoop
        The loop the parameters are for.
    vehicle : Vehicle, optional
        A perturbed vehicle (default: the loop's own). It must keep the nominal one's
        structure (the same connections): its non-zero entries must sit where the nominal
        ones do.
    dampers : dict, optional
        Site -> a damper of the same model with other values (a sampled car's; default the loop's
        own): the values of its parameters that are the loop's inputs.

    Returns
    -------
    ndarray
        The entries of :func:`parameter_pattern`, matrix by matrix, column-major; then each
        input damper parameter, site by site.
    """
    plant = loop.plant if vehicle is None else vehicle.plant(removed_dampers=loop.removed_dampers)
    half = plant.nstates // 2
    matrices = [np.asarray(m, float) for m in (plant.A[half:], plant.B[half:], plant.C, plant.D)]
    pattern = parameter_pattern(loop)
    if vehicle is not None:
        top = np.asarray(plant.A[:half]) - np.asarray(loop.plant.A[:half])
        if (matrices[0].shape != pattern[0].shape or np.any(top != 0)
                or any(np.any(m[~mask] != 0) for m, mask in zip(matrices, pattern))):
            raise UserError("a perturbed vehicle must have the nominal vehicle's structure")
    values = np.concatenate([m.T[mask.T] for m, mask in zip(matrices, pattern)])
    if not loop.damper_parameters:
        return values
    dampers = {**loop.dampers, **(dampers or {})}
    extra = [float(damper_field(dampers[site], name)) for site, names in loop.damper_parameters.items()
             for name in names]
    return np.concatenate([values, np.array(extra, float)])


def plant_matrices(loop: ClosedLoop, values: np.ndarray) -> tuple[np.ndarray, ...]:
    """The plant's ``A``, ``B``, ``C``, ``D`` (dense) that the parameter vector ``values``
    (:func:`parameter_values`) holds: the inverse of :func:`parameter_values` for the vehicle's part."""
    plant = loop.plant
    half = plant.nstates // 2
    pattern = parameter_pattern(loop)
    values = np.ravel(np.asarray(values, float))
    matrices, offset = [], 0
    for mask in pattern:
        matrix = np.zeros(mask.shape)
        count = int(mask.sum())
        matrix.T[mask.T] = values[offset: offset + count]   # column-major, as parameter_values takes them
        offset += count
        matrices.append(matrix)
    a = np.vstack([np.asarray(plant.A[:half], float), matrices[0]])
    b = np.vstack([np.zeros((half, plant.ninputs)), matrices[1]])
    return a, b, matrices[2], matrices[3]


def damper_field_names(model) -> tuple[str, ...]:
    """The parameters of damper ``model`` a parameter file sets (its fields with a unit), with those
    of the damper it wraps (a :class:`~mrcontrol.dampers.CommandLag`'s inner one) and the lag's
    ``time_constant``."""
    names = [f.name for f in dataclasses.fields(model) if "check" in f.metadata and f.metadata["check"] != "numbers"]
    inner = getattr(model, "inner", None)
    if inner is not None:
        names += [name for name in damper_field_names(inner) if name not in names]
        names.append("time_constant")
    return tuple(names)


def damper_field(model, name: str):
    """The value of parameter ``name`` of damper ``model`` (or of the damper it wraps)."""
    if name in {f.name for f in dataclasses.fields(model)}:
        return getattr(model, name)
    inner = getattr(model, "inner", None)
    if inner is None:
        raise UserError(f"damper model {model.name} has no parameter {name!r}")
    return damper_field(inner, name)


def with_damper_fields(model, values: dict):
    """Damper ``model`` with parameters set to ``values`` (numbers or CasADi symbols), the damper it
    wraps too; no check is run on them (a symbol is no number to check)."""
    own = {f.name for f in dataclasses.fields(model)}
    changed = copy.copy(model)
    for name, value in values.items():
        if name in own:
            object.__setattr__(changed, name, value)
    rest = {name: value for name, value in values.items() if name not in own}
    if rest:
        inner = getattr(model, "inner", None)
        if inner is None:
            raise UserError(f"damper model {model.name} has no parameter {sorted(rest)[0]!r}")
        object.__setattr__(changed, "inner", with_damper_fields(inner, rest))
    return changed


def _site_forces(models: list, state: ca.SX, offset: int, strokes: ca.SX, velocities: ca.SX, command: ca.SX,
                 damper_sizes: list[int], static_forces: list) -> tuple[list[ca.SX], list[ca.SX], list]:
    """Each site's damper state derivatives, its force on the vehicle (about the static
    equilibrium: ``static_forces``) and its damper states, from the loop's state and the held command."""
    damper_rates: list[ca.SX] = []
    tensions: list[ca.SX] = []
    damper_states: list = []
    for i, model in enumerate(models):
        if model is None:  # an ideal actuator: the command is the force on the body
            tensions.append(-command[i])
            damper_states.append([])
            continue
        own = state[offset: offset + damper_sizes[i]]
        offset += damper_sizes[i]
        rate, force = model.equations(own, strokes[i], velocities[i], command[i])
        damper_rates.append(rate)
        tensions.append(force - static_forces[i])
        damper_states.append(ca.vertsplit(own))
    return damper_rates, tensions, damper_states


def site_output_rows(loop: ClosedLoop) -> tuple[list[int], list[int]]:
    """The rows of the plant's outputs that are each site's stroke, and each site's stroke velocity."""
    outputs = list(loop.plant.output_labels)
    return ([outputs.index(stroke) for _, stroke, _ in loop.sites.values()],
            [outputs.index(velocity) for _, _, velocity in loop.sites.values()])


def _parameter_pieces(loop: ClosedLoop) -> tuple[ca.SX, list[ca.SX]]:
    """The parameter symbol of the equations and its pieces: the entries of the acceleration rows of
    ``A``, of ``B``, ``C``, ``D`` (:func:`parameter_pattern`), then the damper parameters (if any)."""
    counts = [int(mask.sum()) for mask in parameter_pattern(loop)]
    damper_count = sum(len(names) for names in loop.damper_parameters.values())
    parameters = ca.SX.sym("parameters", sum(counts) + damper_count)
    pieces = ca.vertsplit(parameters, list(np.cumsum([0] + counts)) + ([sum(counts) + damper_count]
                                                                        if damper_count else []))
    return parameters, pieces


def _plant_models(loop: ClosedLoop, pieces: list[ca.SX]) -> tuple[list, list]:
    """The plant's damper models (those with parameters as inputs take the symbols of ``pieces[4]``) and
    the force each carries at rest, which the vehicle's static equilibrium holds."""
    models = list(loop.actuator_models.values())
    # the vehicle's static equilibrium carries each damper's force at rest (the gas
    # accumulator's preload of the Bouc-Wen models): the plant sees the force about it
    static_forces: list = [0.0 if m is None or loop.start == "zero" else float(m.static_force()) for m in models]
    plant_models: list = list(models)
    if len(pieces) > 4:   # the plant's dampers with some parameters as inputs (a sampled car's, mrcontrol.study)
        values = ca.vertsplit(pieces[4])
        for i, site in enumerate(loop.actuator_models):
            fed = loop.damper_parameters.get(site, ())
            if not fed:
                continue
            plant_models[i] = with_damper_fields(loop.dampers[site], dict(zip(fed, values[:len(fed)])))
            values = values[len(fed):]
            if loop.start != "zero":
                low = plant_models[i].command_range[0]
                static_forces[i] = plant_models[i].equations(ca.DM(plant_models[i].initial_state()), 0.0, 0.0,
                                                             low)[1]
    return plant_models, static_forces


def damper_equations(loop: ClosedLoop) -> ca.Function:
    """The dampers of the loop on their own, the vehicle's strokes and stroke velocities given.

    Parameters
    ----------
    loop : ClosedLoop
        The loop: its sites, actuator models, start and damper parameters.

    Returns
    -------
    casadi.Function
        ``dampers(damper_state, outputs, command, parameters) -> (damper_rates, forces)``: the
        derivative of every damper's internal state (the states after the vehicle's in
        :func:`closed_loop_equations`), given ``outputs`` (each site's stroke, then each site's
        stroke velocity: :func:`site_output_rows`), and the force each site puts on the plant's
        force input (minus its tension about the static equilibrium), as in
        :func:`closed_loop_equations`: ``rates = [A x + B u; damper_rates]`` where ``u`` holds
        ``forces`` at the force inputs.
    """
    parameters, pieces = _parameter_pieces(loop)
    models = list(loop.actuator_models.values())
    damper_sizes = [0 if m is None else len(m.state_names) for m in models]
    plant_models, static_forces = _plant_models(loop, pieces)
    sites = len(models)
    state = ca.SX.sym("damper_state", sum(damper_sizes))
    outputs = ca.SX.sym("outputs", 2 * sites)
    command = ca.SX.sym("command", sites)
    damper_rates, tensions, _ = _site_forces(plant_models, state, 0, outputs[:sites], outputs[sites:], command,
                                             damper_sizes, static_forces)
    forces = ca.vertcat(*[-tension for tension in tensions]) if tensions else ca.SX(0, 1)
    return ca.Function("dampers", [state, outputs, command, parameters],
                       [ca.vertcat(*damper_rates) if damper_rates else ca.SX(0, 1), forces],
                       ["damper_state", "outputs", "command", "parameters"], ["damper_rates", "forces"])


def closed_loop_equations(loop: ClosedLoop) -> tuple[ca.Function, ca.Function]:
    """The continuous-time closed loop with the command held, as two CasADi functions.

    Parameters
    ----------
    loop : ClosedLoop
        The loop: its plant, sites, actuator models, disturbances and start.

    Returns
    -------
    rates : casadi.Function
        ``rates(state, command, disturbance, parameters) -> d state / dt``, where ``state``
        is the vehicle's state followed by every damper's internal state.
    signals : casadi.Function
        ``signals(state, command, disturbance, parameters) -> recorded signals``, dense, in
        the order of :func:`recorded_signal_names`.
    """
    plant = loop.plant
    n, n_in = plant.nstates, plant.ninputs
    pattern = parameter_pattern(loop)
    parameters, pieces = _parameter_pieces(loop)
    acceleration_rows, b, c, d = (
        ca.SX(_sparsity(mask), piece) for mask, piece in zip(pattern, pieces[:4]))
    a = ca.vertcat(ca.DM(np.asarray(plant.A[: n // 2], float)), acceleration_rows)
    b = ca.vertcat(ca.SX(n // 2, n_in), b)
    outputs = list(plant.output_labels)
    stroke_rows, velocity_rows = site_output_rows(loop)
    models = list(loop.actuator_models.values())
    damper_sizes = [0 if m is None else len(m.state_names) for m in models]
    plant_models, static_forces = _plant_models(loop, pieces)
    disturbance_index = [list(plant.input_labels).index(name) for name in loop.disturbances]
    # a corner without an MR damper or actuator records its passive damper's force
    passive_forces = [outputs.index(loop.vehicle.signal(corner, "passive_force")) for corner in _unsited_corners(loop)]

    state = ca.SX.sym("state", n + sum(damper_sizes))
    command = ca.SX.sym("command", len(models))
    disturbance = ca.SX.sym("disturbance", len(disturbance_index))
    x = state[:n]
    strokes = ca.mtimes(c[stroke_rows, :], x)
    velocities = ca.mtimes(c[velocity_rows, :], x)
    damper_rates, tensions, damper_states = _site_forces(plant_models, state, n, strokes, velocities, command,
                                                         damper_sizes, static_forces)
    u = [None] * n_in
    for i, index in enumerate(loop.force_inputs):
        u[index] = -tensions[i]
    for i, index in enumerate(disturbance_index):
        u[index] = disturbance[i]
    u = ca.vertcat(*u)
    rates = ca.vertcat(ca.mtimes(a, x) + ca.mtimes(b, u), *damper_rates)
    extra = []
    for i in range(len(models)):
        extra += [tensions[i], command[i], *damper_states[i]]
    outputs = ca.mtimes(c, x) + ca.mtimes(d, u)
    extra += [outputs[row] for row in passive_forces]
    # dense: a structurally zero signal (a removed damper's force) still takes its row
    signals = ca.densify(ca.vertcat(outputs, *extra, disturbance))
    arguments = [state, command, disturbance, parameters]
    names = ["state", "command", "disturbance", "parameters"]
    return (ca.Function("rates", arguments, [rates], names, ["rates"]),
            ca.Function("signals", arguments, [signals], names, ["signals"]))
