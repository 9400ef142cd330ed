"""Linear model predictive control with force limits; its QP solved in the loop by ADMM.

At every sample the law solves, on the nominal vehicle (:func:`~mrcontrol.controllers.nominal.nominal_model`,
discretised with the forces held over ``prediction_step``),

``min sum_{k<N} (x_k' Q x_k + 2 x_k' S u_k + u_k' R u_k) + x_N' P x_N``
subject to ``x_{k+1} = A x_k + B u_k`` and ``|u_k| <= force_max``,

and applies ``u_0``. The states ``x`` are deviations from the static equilibrium on the
road under each wheel now (``wheel_displacement - tyre_deflection``), held over the
horizon. ``Q, R, S`` weigh the body accelerations (heave, and pitch and roll), the
suspension and tyre deflections and the forces, ``z' W z + r u'u`` with the outputs'
dependence on ``u`` in the cross term (:func:`~mrcontrol.controllers.nominal.quadratic_cost`),
times ``prediction_step`` (a rectangle rule). ``P`` is the discrete Riccati solution of
that cost, so without active limits the law is the discrete LQR, whatever the horizon.

**The solver.** The condensed QP ``min 1/2 U'HU + U'(G x)``, ``-u_max <= U <= u_max`` is
scaled so that ``H`` has a unit diagonal and solved by the ADMM iteration of OSQP
(Stellato et al. 2020, Algorithm 1 with the identity constraint matrix, relaxation
``alpha = 1.6``), with the fixed step ``rho = sqrt(lambda_min lambda_max)`` of the scaled
``H`` (Ghadimi et al. 2015) and ``(H + (sigma + rho) I)^-1`` computed once. The
iterations are unrolled into the CasADi law (no solver call in the loop: it compiles
with the rest); their number is twice what the rate ``(sqrt(kappa) - 1) / (sqrt(kappa) + 1)``
(``kappa`` the condition number of the scaled ``H``) needs to reach ``tolerance`` relative
to the limit, a margin for the iterations an active limit costs. The answer is checked
against OSQP through qpsolvers on the QPs of closed-loop runs (``tests/test_mpc.py``).

The law assumes the nominal model's states are measured (as the LQR laws of seed 001
do): the body states from the sensors above the corners (or at the CG), each wheel's
displacement and velocity, and each tyre's deflection. With MR dampers the force goes
through the design's force map (clipped or inverse): the semi-active "clipped MPC".

**Semi-active** (``passivity = True``, docs/controllers.md): the bounds of each move are
the damper's passive band (:mod:`mrcontrol.dampers.band`) instead of ``±force_max``: at
the measured state for the first move, from the static envelope at the stroke velocities
the previous solution predicted for the later ones (a real-time iteration, the law's
state); the force is then inverted to a command (``force_map = "inverse"``). With
``horizon = 1`` on one corner this is the clipped LQR (Giorgetti et al. 2006). The
unrolled solver takes the bounds as inputs (``solver = "admm"``); ``solver = "osqp"``
calls OSQP through qpsolvers from the step instead (:class:`OSQPCallback`).

The QP's construction and its unrolled solver are :mod:`~mrcontrol.controllers.mpc_qp`'s, the
band's bounds :mod:`~mrcontrol.controllers.mpc_band`'s and the OSQP callback
:mod:`~mrcontrol.controllers.mpc_osqp`'s; this module holds the controller and its law.

**Its C code.** With ``solver = "admm"`` the law also carries its outlined form
(:attr:`~mrcontrol.controllers.ControlLaw.codegen`, what ``mrcontrol export`` writes): the same
operations in the same order, the same outputs to the bit, but the ADMM iterations after the
second one function called in turn (``MPCDesign.solver(outlined=True)``), the band's envelope at
each node of the horizon and the inverse damper model's intervals calls of one function each;
CasADi then writes each once (the semi-active law of ``designs/controllers_quarter.toml``: 40 kB
of Cortex-M4F code instead of 361 kB). The law the loop runs is the unrolled one, unchanged.

Examples
--------
>>> from mrcontrol.closedloop import ClosedLoop
>>> from mrcontrol.vehicles import load_vehicle
>>> mpc = MPC(force_max=800.0)
>>> loop = ClosedLoop(load_vehicle("models/sosthene2018_quarter.toml"), actuators=("wheel",),
...                   controller=mpc, force_map="active")
>>> loop.law.measurements
('body_displacement', 'body_velocity', 'wheel_displacement', 'wheel_velocity', 'tyre_deflection')
>>> design = loop.law.design.design
>>> design.iterations, round(design.condition, 2)
(26, 3.74)
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import casadi as ca
import numpy as np

from ..errors import UserError
from .base import INVERSE_MAPS, BuildContext, ControlLaw, Controller
from .mpc_band import band_bounds
from .mpc_osqp import OSQPCallback
from .mpc_qp import (MAX_ITERATIONS, RELAXATION, SIGMA, MPCDesign, condensed_qp, design_mpc, prediction,
                     stroke_deflections)
from .nominal import BODY_SENSORS, NOMINAL_MODES, commands_for_body_forces, design_nominal, measured_states

__all__ = ["MAX_ITERATIONS", "MPC", "RELAXATION", "SIGMA", "SOLVERS", "MPCDesign", "MPCResult", "OSQPCallback",
           "condensed_qp", "design_mpc", "prediction", "stroke_deflections"]

#: How the law solves its QP: OSQP's ADMM iterations unrolled into the CasADi step, or
#: OSQP itself called through qpsolvers from the step (a CasADi callback, warm-started).
SOLVERS = ("admm", "osqp")


@dataclass(frozen=True)
class MPCResult:
    """What :meth:`MPC.build` designed (the law's :attr:`~.base.ControlLaw.design`).

    Attributes
    ----------
    design : MPCDesign
        The condensed QP and its solver.
    qp_data : casadi.Function or None
        ``(state, measurements, t) -> (deviation, lower, upper, warm)``: each sample's QP, to check a
        run's QPs offline (tests, benchmarks); ``None`` for the unbounded unrolled law.
    callback : OSQPCallback or None
        With ``solver = "osqp"``: the callback the law calls (it counts the calls and
        iterations, and must live as long as the law).
    """

    design: MPCDesign
    qp_data: ca.Function | None = None
    callback: OSQPCallback | None = None


class MPC(Controller):
    """Linear MPC of comfort and deflections with a force limit per corner (module docstring).

    Parameters
    ----------
    force_max : float
        The largest force of every actuator, N.
    horizon : int
        Prediction steps ``N``.
    prediction_step : float
        Their length, s (the law itself runs every sample of the loop).
    acceleration_weight, rotation_weight : float
        Weights of the heave acceleration and of the pitch and roll accelerations.
    deflection_weight, tyre_weight : float
        Weights of every suspension and every tyre deflection.
    force_weight : float
        Weight of every force (> 0).
    tolerance : float
        The QP's accuracy relative to ``force_max``, which sets the ADMM iterations.
    nominal, sensors : str
        As :class:`~mrcontrol.controllers.lqr.ReferenceLQR`: the passive dampers of the
        prediction model and where the body states are measured.
    passivity : bool
        Bound each move by the MR damper's passive band (module docstring); needs an MR
        damper at every driven corner and ``force_map = "inverse"``. ``force_max`` stays
        an outer limit.
    solver : str
        ``"admm"`` (unrolled into the step) or ``"osqp"`` (qpsolvers, from the step; such a
        loop is not compiled), :data:`SOLVERS`.
    """

    name = "mpc"
    units = {"force_max": "N", "prediction_step": "s"}
    #: the weights of the cost, each >= 0 (SI: the cost is in the outputs' own units)
    WEIGHTS = ("acceleration_weight", "rotation_weight", "deflection_weight", "tyre_weight")

    def __init__(self, force_max: float, horizon: int = 20, prediction_step: float = 0.005,
                 acceleration_weight: float = 1.0, rotation_weight: float = 1.0, deflection_weight: float = 0.0,
                 tyre_weight: float = 0.0, force_weight: float = 1e-6, tolerance: float = 1e-6,
                 nominal: str = "as_built", sensors: str = "corners", passivity: bool = False,
                 solver: str = "admm"):
        values: dict[str, float] = {
            "force_max": force_max, "prediction_step": prediction_step, "force_weight": force_weight,
            "acceleration_weight": acceleration_weight, "rotation_weight": rotation_weight,
            "deflection_weight": deflection_weight, "tyre_weight": tyre_weight}
        for key, value in values.items():
            if not (np.isfinite(value) and (value >= 0 if key in self.WEIGHTS else value > 0)):
                bound = ">= 0" if key in self.WEIGHTS else "> 0"
                raise UserError(f"mpc: {key} must be a number {bound}, got {value!r}")
        if not 0 < tolerance < 1:
            raise UserError(f"mpc: tolerance must be between 0 and 1 (relative to force_max), got {tolerance!r}")
        if isinstance(horizon, bool) or not isinstance(horizon, int) or horizon < 1:
            raise UserError(f"mpc: horizon must be a whole number >= 1, got {horizon!r}")
        for key, choice, choices in (("nominal", nominal, NOMINAL_MODES), ("sensors", sensors, BODY_SENSORS),
                                     ("solver", solver, SOLVERS)):
            if choice not in choices:
                raise UserError(f"mpc: {key} must be one of {', '.join(choices)}, got {choice!r}")
        if not isinstance(passivity, bool):
            raise UserError(f"mpc: passivity must be true or false, got {passivity!r}")
        self.force_max, self.horizon, self.prediction_step = force_max, horizon, prediction_step
        self.acceleration_weight, self.rotation_weight = acceleration_weight, rotation_weight
        self.deflection_weight, self.tyre_weight, self.force_weight = deflection_weight, tyre_weight, force_weight
        self.tolerance, self.nominal, self.sensors = tolerance, nominal, sensors
        self.passivity, self.solver = passivity, solver

    @classmethod
    def from_section(cls, section):
        """Read a design table: numbers in their units, ``horizon`` a whole number."""
        arguments = {"force_max": section.positive("force_max", cls.units["force_max"])}
        if "horizon" in section:
            arguments["horizon"] = section.integer("horizon")
        if "tolerance" in section:
            arguments["tolerance"] = section.number("tolerance", "", minimum=0.0, maximum=1.0, strict=True,
                                                    expected="a number above 0 and below 1")
        for key in ("prediction_step", "force_weight") + cls.WEIGHTS:
            if key in section:
                read = section.nonnegative if key in cls.WEIGHTS else section.positive
                arguments[key] = read(key, cls.units.get(key, ""))
        for key, choices in (("nominal", NOMINAL_MODES), ("sensors", BODY_SENSORS), ("solver", SOLVERS)):
            if key in section:
                arguments[key] = section.string(key, choices=choices)
        if "passivity" in section:
            arguments["passivity"] = section.boolean("passivity")
            # the design's own keys (read by mrcontrol.designs): checked here to name the file
            if arguments["passivity"] and section.data.get("actuation", "mr") != "mr":
                raise section.error("actuation", "'mr' with passivity = true (the band is an MR damper's)",
                                    section.data.get("actuation"))
            if arguments["passivity"] and section.data.get("force_map") not in INVERSE_MAPS:
                raise section.error("force_map", "'inverse' or 'inverse_lag' with passivity = true (the force "
                                                 "within the damper's band is asked of the inverse model)",
                                    section.data.get("force_map", "clipped (the default)"))
        return cls(**arguments)

    def build(self, context: BuildContext) -> ControlLaw:
        nominal = design_nominal(context, self.nominal)
        vehicle = context.design_model()
        design = design_mpc(nominal, tuple(vehicle.signal(c, "road") for c in vehicle.corner_names),
                            horizon=self.horizon, prediction_step=self.prediction_step,
                            force_max=self.force_max, acceleration_weight=self.acceleration_weight,
                            rotation_weight=self.rotation_weight, deflection_weight=self.deflection_weight,
                            tyre_weight=self.tyre_weight, force_weight=self.force_weight, tolerance=self.tolerance)
        states = measured_states(context, nominal, design.states, self.sensors)
        roads = ca.vertcat(*[context.signal(corner, "wheel_displacement") - context.signal(corner, "tyre_deflection")
                             for corner in vehicle.corner_names])
        deviation = states - ca.mtimes(ca.DM(design.equilibrium), roads)
        if not self.passivity and self.solver == "admm":
            forces = design.solver()(deviation)[: design.forces]
            commands = commands_for_body_forces(context, nominal.corners, ca.vertsplit(forces))
            outlined_forces = design.solver(outlined=True)(deviation)[: design.forces]
            outlined, desired = _outlined_commands(context, nominal.corners, ca.vertsplit(outlined_forces))
            law = self._stateless(context, commands, design=MPCResult(design))
            return replace(law, codegen=self._outlined_law(context, ca.SX(0, 1), ca.SX(0, 1), outlined, desired))
        size = design.hessian.shape[0]
        state = ca.SX.sym("state", (design.horizon + 1) * design.forces * self.passivity + size)
        previous_velocities, previous_forces = ca.vertsplit(state, [0, state.numel() - size, state.numel()])
        if self.passivity:
            lower, upper = self._band(context, nominal.corners, previous_velocities, design, self.force_max)
        else:
            lower, upper = ca.DM.ones(size) * -self.force_max, ca.DM.ones(size) * self.force_max
        # the QP's answer, a symbol here: the unrolled solver's expression or OSQP's callback
        solution = ca.SX.sym("solution", size)
        next_state = [solution]
        if self.passivity:
            if design.stroke_velocity is None:  # design_mpc predicts them for every design
                raise UserError("mpc: passivity = true needs the design's predicted stroke velocities")
            velocity_free, velocity_forced = design.stroke_velocity
            next_state.insert(0, ca.mtimes(ca.DM(velocity_free), deviation)
                              + ca.mtimes(ca.DM(velocity_forced), solution))
        commands = commands_for_body_forces(context, nominal.corners, ca.vertsplit(solution[: design.forces]))
        # what each sample's QP is, for checking a run's QPs offline (tests, benchmarks)
        qp_data = ca.Function("mpc_qp_data", [state, context.measurement_vector(), ca.SX.sym("t")],
                              [deviation, lower, upper, previous_forces],
                              ["state", "measurements", "t"], ["deviation", "lower", "upper", "warm"])
        if self.solver == "admm":
            # the law as CasADi writes its C: the same, its repeated parts calls (ControlLaw.codegen)
            bounds = self._band(context, nominal.corners, previous_velocities, design, self.force_max, True)
            outlined, desired = _outlined_commands(context, nominal.corners, ca.vertsplit(solution[: design.forces]))
            answer = design.solver(bounded=True, outlined=True)(deviation, *bounds)
            outlined_law = ca.substitute([ca.vertcat(*next_state), ca.vertcat(*outlined), desired], [solution],
                                         [answer])
            admm = design.solver(bounded=True)(deviation, lower, upper)
            substituted = ca.substitute([ca.vertcat(*next_state), ca.vertcat(*commands)], [solution], [admm])
            for corner in list(context.desired):
                context.desired[corner] = ca.substitute(context.desired[corner], solution, admm)
            law = context.law(self.name, state, ca.SX.sym("t"), substituted[0], substituted[1],
                              np.zeros(state.numel()), MPCResult(design, qp_data))
            return replace(law, codegen=self._outlined_law(context, state, *outlined_law))
        return self._osqp_law(context, design, qp_data, state, deviation, lower, upper, previous_forces, solution,
                              ca.vertcat(*next_state), ca.vertcat(*commands))

    @staticmethod
    def _band(context: BuildContext, corners, previous_velocities, design: MPCDesign, force_max: float,
              outlined: bool = False):
        """The bounds of ``U`` (body forces, up) from each damper's passive band: at the
        measured state for the first move, from the static envelope at the previous
        solution's predicted stroke velocities for the later ones (:func:`.mpc_band.band_bounds`;
        ``outlined``: the envelope a call, for :attr:`~.base.ControlLaw.codegen`)."""
        return band_bounds(context, corners, previous_velocities, design, force_max, outlined)

    def _outlined_law(self, context: BuildContext, state, next_state, commands, desired) -> ca.Function:
        """:attr:`~.base.ControlLaw.codegen`: ``(state, measurements, t) -> (next_state, command,
        desired_force)`` of the outlined expressions."""
        return ca.Function(f"{self.name}_outlined", [state, context.measurement_vector(), ca.SX.sym("t")],
                           [next_state, ca.vertcat(*commands) if isinstance(commands, list) else commands, desired],
                           ["state", "measurements", "t"], ["next_state", "command", "desired_force"])

    def _osqp_law(self, context, design, qp_data, state, deviation, lower, upper, warm, solution, next_state,
                  commands):
        """The law with OSQP's callback between two SX parts, as an MX function (the callback,
        which must outlive the functions that call it, kept on the law's design)."""
        callback = OSQPCallback(design, self.tolerance)
        time = ca.SX.sym("t")
        measured = context.measurement_vector()
        sites = tuple(site for site in context.actuators if site in context.desired)
        desired = ca.vertcat(*[context.desired[site] for site in sites])
        before = ca.Function("mpc_qp_data", [state, measured, time], [deviation, lower, upper, warm])
        after = ca.Function("mpc_after_qp", [state, measured, time, solution], [next_state, commands, desired])
        symbols = [ca.MX.sym("state", state.numel()), ca.MX.sym("measurements", measured.numel()), ca.MX.sym("t")]
        answer = callback(*before(*symbols))
        next_law_state, command, asked = after(*symbols, answer)
        names = ["state", "measurements", "t"]
        function = ca.Function(self.name, symbols, [next_law_state, command], names, ["next_state", "command"])
        desired_function = ca.Function(f"{self.name}_desired_force", symbols, [asked], names, ["desired_force"])
        return ControlLaw(function, tuple(context.measured), tuple(context.actuators), context.sample_time,
                          np.zeros(state.numel()), desired_function, sites, MPCResult(design, qp_data, callback))


def _outlined_commands(context: BuildContext, corners, forces) -> tuple[list, ca.SX]:
    """The commands for the body forces ``forces`` with the inverse damper model outlined
    (:meth:`~.base.BuildContext.command_for_force`), and the desired forces they ask, in the order
    of the law's sites; the context's own record of the law's desired forces is kept as it was."""
    recorded = dict(context.desired)
    commands = commands_for_body_forces(context, corners, forces, outlined=True)
    desired = ca.vertcat(*[context.desired[site] for site in context.actuators if site in context.desired])
    context.desired.clear()
    context.desired.update(recorded)
    return commands, desired
