"""The parts of a study as the design file gives them: each design and each scenario, validated.

A design file (``designs/*.toml``) reads::

    model = "../models/sosthene2018_quarter.toml"   # relative to the design file
    sample_rate = 1000.0                            # Hz, every design's default
    # substeps = 20                                 # RK4 sub-steps per sample (default: from the
    #                                               # fastest element, ClosedLoop; a design may set its own)
    # integrator = "exponential"                    # the vehicle exactly, the dampers by ETDRK4 (default "rk4";
    #                                               # a design may set its own; docs/closedloop.md)
    # compile = false                               # run on CasADi's virtual machine (default: compiled
    #                                               # where a C compiler is found, mrcontrol.compiled)

    [dampers]                                       # site (corner or mount) -> damper file
    wheel = "../models/dampers/shen2005.toml"       # or: corners = "..." for every corner of
                                                    # each scenario's vehicle

    [designs.passive]                               # the vehicle's own passive dampers
    controller = "passive"
    actuation = "passive"

    [designs.skyhook]
    controller = "skyhook_on_off"                   # a kind of mrcontrol.study.kinds.KINDS
    actuation = "mr"                                # MR dampers replace the passive ones at [dampers]
    # actuation = "active": ideal force actuators beside the passive dampers
    # keep_passive = false: (active only) the actuators replace the passive dampers
    # force_map = "clipped" | "inverse" | "inverse_lag" | "active"; sample_rate; the controller's own keys
    # scenarios = ["iso_c"]: the scenarios this design runs on (default: every one; not the baseline)
    # redesign = true: designed again on each sampled car of [uncertainty] (default: on the nominal car)
    # sil = "exports/skyhook": run the C that mrcontrol export wrote there in place of the CasADi law
    # integrator = "exponential", substeps = 1: its own integrator; reference_substeps = 10: the RK4 sub-steps
    #   of its reference run, which an exported plant (RK4's) is checked against (docs/closedloop.md)

    [scenarios.iso_c]
    road = { kind = "iso8608", class = "C" }        # see mrcontrol.roads.road_from_section
    speed = 20.0                                    # m/s
    duration = 10.0                                 # s
    seed = 1
    noise = 0.0                                     # std of white measurement noise, signal units
    # model = "..."                                 # this scenario's own vehicle (rigid/flexible)
    # forces = { engine = { kind = "unbalance", ... } }   # external forces on point masses
    # perturb = { "body.mass" = 1.1 }               # the simulated vehicle's values times these
    #                                               # (the designs keep the nominal model)
    # start = "zero"                                # at rest with the dampers' preload unbalanced
    #                                               # (default "equilibrium", ClosedLoop)

    [uncertainty]                                   # optional: spreads of model and damper parameters
    "model.body.mass" = { uniform = [280.0, 480.0] }   # (mrcontrol.study.uncertainty; mrcontrol robust)
    [sensors.body_acceleration]                     # optional: a measured signal's sensor
    noise_density = 0.0012                          # (mrcontrol.study.sensors)
    [actuator.wheel]                                # optional: an MR damper's current driver
    dead_time = 0.002

    [scoring]
    signals = ["body_displacement", "suspension_deflection"]
    baseline = "passive"
    comfort = ["body_acceleration"]                 # optional: ISO 2631-1 a_w, VDV, MTVV, band
    weighting = "Wk"                                # of those accelerations (Wk or Wd)

    [published]                                     # optional: the paper's figures (mrcontrol.study.published)
    [report]                                        # optional: report options (mrcontrol.study.published)

A design may also name ``design_model``, the vehicle file it is designed on (seed 001 designs on
the rigid body and drives the flexible one). A design's ``controller`` names its *kind*
(:data:`mrcontrol.study.kinds.KINDS`), which reads the rest of its table and chooses how it runs
(:attr:`Design.runner`: a causal law simulated by the evaluator, or a clairvoyant bound solved on
each road and replayed).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..roads import EnginePulse, EngineUnbalance, Road
from .runners import CAUSAL, Runner

__all__ = ["ACTUATIONS", "ALL_CORNERS", "Design", "Scenario"]

ACTUATIONS = ("passive", "mr", "active")
#: the [dampers] key that puts one damper at every corner
ALL_CORNERS = "corners"


@dataclass(frozen=True)
class Design:
    """One design of a study: what its table configures, its actuation, and how it runs.

    Attributes
    ----------
    name : str
        Its name in the file.
    controller : Controller or Clairvoyant
        What its kind read from its table: a causal law (:class:`mrcontrol.controllers.Controller`) or a
        bound's problem and options (:class:`mrcontrol.study.runners.Clairvoyant`); ``controller.name``
        is the file's ``controller`` key.
    actuation : str
        ``passive``, ``mr`` or ``active`` (:data:`ACTUATIONS`).
    force_map : str
        How a desired force becomes a command (:data:`mrcontrol.controllers.FORCE_MAPS`).
    sample_time : float
        s.
    design_model : Path, optional
        The vehicle file it is designed on (default the scenario's).
    keep_passive : bool
        ``active`` only: False when the ideal actuators replace the passive dampers.
    substeps : int, optional
        RK4 sub-steps per sample (None: ClosedLoop's default from the fastest element); the
        design's own ``substeps`` key, else the file's.
    scenarios : tuple of str, optional
        The scenarios it runs on (its ``scenarios`` key; None: every scenario of the file).
    runner : Runner
        How it runs on a scenario (chosen by its kind, :data:`mrcontrol.study.kinds.KINDS`).
    redesign : bool
        Whether it is designed again on each sampled car of ``[uncertainty]`` (its ``redesign``
        key; default False: designed on the nominal car, run on every sampled one).
    sil : Path, optional
        The folder of its export (``mrcontrol export``) whose C runs in the loop in place of its CasADi
        law (its ``sil`` key, relative to the design file, or ``mrcontrol simulate --sil``;
        :mod:`mrcontrol.study.sil`); None: its CasADi law runs.
    integrator : str
        How its loop integrates a sample (:data:`mrcontrol.closedloop.INTEGRATORS`): ``rk4`` (the
        default) or ``exponential``; the design's own ``integrator`` key, else the file's.
    reference_substeps : int, optional
        Where it integrates otherwise than by RK4: the RK4 sub-steps per sample of its reference run, the
        one its exported plant (RK4's, :mod:`mrcontrol.export.plant`) is checked against (its own
        ``reference_substeps`` key; None: RK4's default and what its run's checks ask; unused on RK4, where
        the design's run is its reference).
    """

    name: str
    controller: Any
    actuation: str
    force_map: str
    sample_time: float
    design_model: Path | None = None
    keep_passive: bool = True
    substeps: int | None = None
    scenarios: tuple[str, ...] | None = None
    runner: Runner = CAUSAL
    redesign: bool = False
    sil: Path | None = None
    integrator: str = "rk4"
    reference_substeps: int | None = None

    def __post_init__(self):
        if not self.runner.accepts(self.controller):
            raise TypeError(f"design {self.name!r}: {type(self.controller).__name__} does not run on "
                            f"{type(self.runner).__name__}")

    @property
    def requires(self) -> tuple[str, ...]:
        """The other designs its run needs (a bound's warm start)."""
        return self.runner.requires(self)


@dataclass(frozen=True)
class Scenario:
    """One road (and external forces) over which every design runs."""

    name: str
    road: Road
    speed: float
    duration: float
    seed: int
    noise: float
    model: Path
    #: mass -> the external force on it
    forces: dict[str, EngineUnbalance | EnginePulse] = field(default_factory=dict)
    perturb: tuple[tuple[str, float], ...] = ()
    #: "equilibrium" (at rest in the static equilibrium with the dampers' preload) or "zero"
    start: str = "equilibrium"

    @property
    def random(self) -> bool:
        """Whether the seed changes its run: a random road or measurement noise. A bump or a
        deterministic road without noise is the same for every seed, and runs once."""
        return bool(getattr(self.road, "random", False)) or self.noise > 0
