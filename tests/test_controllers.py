"""Controllers are not changed by their users (scikit-learn's clone rule, issue 15 item 4).

Construction stores the parameters, each under its own name; ``build`` returns the law with
what it designed on it and writes nothing on the controller, so one controller can serve many
closed loops and a study's digest does not depend on when it is taken.
"""

from __future__ import annotations

import copy
import pickle
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from mrcontrol.closedloop import ClosedLoop
from mrcontrol.controllers import REGISTRY, HybridOnOff, Playback, ReferenceLQR, SkyhookCommand
from mrcontrol.controllers.base import BuildContext
from mrcontrol.controllers.lqg import LQGResult
from mrcontrol.controllers.lqr import ReferenceModel
from mrcontrol.controllers.mpc import MPCResult
from mrcontrol.controllers.sliding_mode import SlidingModeDesign
from mrcontrol.controllers.vsc import VSCDesign
from mrcontrol.dampers import load_damper
from mrcontrol.study import RunOptions, load_study
from mrcontrol.vehicles import load_vehicle

ROOT = Path(__file__).resolve().parents[1]
#: the design files whose designs are built here (between them every kind but the ones below)
FILES = ("controllers_quarter", "darus2009", "engine_mount", "savaresi2010", "sosthene2018", "stutz2011")
#: kinds no design file uses, built on the quarter car
QUARTER = load_vehicle(ROOT / "models" / "sosthene2018_quarter.toml")
SHEN = load_damper(ROOT / "models" / "dampers" / "shen2005.toml")
EXTRA = {
    "reference_lqr": (ReferenceLQR(r3=1e4, sensors="centre"), {"actuators": ("wheel",), "force_map": "active"}),
    "skyhook_command": (SkyhookCommand(c_sky=2500.0, force_max=1500.0), {"dampers": {"wheel": SHEN}}),
    "hybrid_on_off": (HybridOnOff(alpha=0.3), {"dampers": {"wheel": SHEN}}),
    "playback": (Playback(np.array([[0.0, 1.0, 2.5]])), {"dampers": {"wheel": SHEN}}),
}
#: what each model-based kind's law carries as its design
DESIGNS = {"reference_lqr": ReferenceModel, "vsc": VSCDesign, "lqg": LQGResult, "mpc": MPCResult,
           "dsmc": SlidingModeDesign, "smc": SlidingModeDesign}


def _file_designs() -> list[tuple[str, object, str]]:
    """``(file, study, design)`` of every design built here."""
    found = []
    for file in FILES:
        study = load_study(ROOT / "designs" / f"{file}.toml")
        found += [(file, study, name) for name, design in study.designs.items()
                  if not design.runner.is_bound]   # solved on each road, never built (test_bound.py)
    return found


FILE_DESIGNS = _file_designs()


def _identity(controller):
    """What a user sees of a controller: its repr, its attributes, its pickle."""
    return repr(controller), {k: repr(v) for k, v in vars(controller).items()}, pickle.dumps(controller)


def _check_unchanged_by_build(controller, build):
    before = _identity(controller)
    first = build()
    assert _identity(controller) == before          # repr, vars and pickle as constructed
    second = build()
    assert first is not second and first == second  # the same law from the same controller
    assert _identity(controller) == before
    # construction stores the parameters only: a controller made from them is the same
    remade = type(controller)(**controller.get_params())
    assert _identity(remade)[:2] == before[:2]
    return first


@pytest.mark.parametrize("study, name", [pytest.param(study, name, id=f"{file}-{name}")
                                         for file, study, name in FILE_DESIGNS])
def test_build_leaves_the_controller_of_every_design_as_constructed(study, name):
    controller = study.designs[name].controller
    law = _check_unchanged_by_build(controller, lambda: study.closed_loop(name).law)
    expected = DESIGNS.get(controller.name)
    assert isinstance(law.design, expected) if expected else law.design is None


@pytest.mark.parametrize("kind", sorted(EXTRA))
def test_build_leaves_the_other_kinds_as_constructed(kind):
    controller, loop = EXTRA[kind]
    law = _check_unchanged_by_build(controller, lambda: ClosedLoop(QUARTER, controller=controller, **loop).law)
    assert isinstance(law.design, DESIGNS[kind]) if kind in DESIGNS else law.design is None


def test_every_kind_is_checked():
    covered = {study.designs[name].controller.name for _, study, name in FILE_DESIGNS} | set(EXTRA)
    assert set(REGISTRY) <= covered and "clairvoyant" not in REGISTRY   # a bound is no controller (study.kinds)


def test_repr_shows_the_parameters_that_differ_from_the_defaults():
    assert repr(ReferenceLQR(r3=1e4, sensors="centre")) == "ReferenceLQR(r3=10000.0, sensors='centre')"
    assert repr(SkyhookCommand(2500.0, 1500.0)) == "SkyhookCommand(c_sky=2500.0, force_max=1500.0)"
    assert repr(HybridOnOff()) == "HybridOnOff()"


def test_laws_differ_where_the_parameters_do():
    # the equality the tests above rely on can fail: another weight gives another law
    build = lambda controller: ClosedLoop(QUARTER, controller=controller, actuators=("wheel",),  # noqa: E731
                                          force_map="active").law
    assert build(ReferenceLQR(r3=1e4, sensors="centre")) != build(ReferenceLQR(r3=2e4, sensors="centre"))
    assert build(ReferenceLQR(r3=1e4, sensors="centre")) == build(ReferenceLQR(r3=1e4, sensors="centre"))


def test_the_study_digest_is_the_same_before_and_after_evaluating():
    # mpc's build wrote its design (and lqg's, vsc's, ...) on the controller, which changed the
    # pickle the digest is taken of: it had to be taken before any build (issue 15)
    study = load_study(ROOT / "designs" / "controllers_quarter.toml").with_overrides(duration=0.05)
    study = replace(study, designs={name: study.designs[name] for name in ("passive", "mpc_active", "mpc_passive")},
                    scenarios={"iso_c_20": study.scenarios["iso_c_20"]})
    pristine = copy.deepcopy(study.designs)
    before = study.digest()
    study.evaluate(options=RunOptions(compile=False))
    assert study.digest() == before
    assert before != str(id(study.designs))        # a real digest, not the fallback of an unpicklable study
    assert pickle.dumps(study.designs) == pickle.dumps(pristine)


def test_no_controller_method_but_the_constructor_assigns_to_self():
    # the rule above, read from the source, so that a new controller is held to it before it is built here
    import ast
    import importlib
    import inspect

    from mrcontrol.controllers import Controller

    found = []
    for path in sorted((ROOT / "mrcontrol" / "controllers").glob("*.py")):
        module = importlib.import_module(f"mrcontrol.controllers.{path.stem}")
        for cls in (node for node in ast.walk(ast.parse(path.read_text())) if isinstance(node, ast.ClassDef)):
            kind = getattr(module, cls.name, None)
            if not (inspect.isclass(kind) and issubclass(kind, Controller)):
                continue
            for method in (n for n in cls.body if isinstance(n, ast.FunctionDef) and n.name != "__init__"):
                for node in ast.walk(method):
                    if isinstance(node, (ast.Assign, ast.AugAssign, ast.AnnAssign)):
                        targets = node.targets if isinstance(node, ast.Assign) else [node.target]
                        found += [f"{path.name}: {cls.name}.{method.name} sets self.{part.attr}"
                                  for target in targets for part in ast.walk(target)
                                  if isinstance(part, ast.Attribute) and isinstance(part.value, ast.Name)
                                  and part.value.id == "self"]
    assert found == []


def test_the_report_finds_its_loops_again_whenever_it_takes_the_digest(monkeypatch):
    # run_realisation keys the process's loop cache by the digest it takes itself when none is given:
    # the second realisation finds the first one's loops (when mpc's build wrote on the controller, the
    # second digest differed and every loop was built again: four, not two)
    import mrcontrol.study.running
    from mrcontrol.execution import clear_loops
    from mrcontrol.report import run_realisation

    built = []

    class Counted(ClosedLoop):
        def __init__(self, *args, **kwargs):
            built.append(kwargs.get("controller"))
            super().__init__(*args, **kwargs)

    monkeypatch.setattr(mrcontrol.study.running, "ClosedLoop", Counted)
    study = load_study(ROOT / "designs" / "controllers_quarter.toml").with_overrides(duration=0.05)
    study = replace(study, designs={name: study.designs[name] for name in ("passive", "mpc_active")},
                    scenarios={"iso_c_20": study.scenarios["iso_c_20"]})
    clear_loops()
    first, _ = run_realisation(study, "iso_c_20", 0, options=RunOptions(compile=False))
    second, _ = run_realisation(study, "iso_c_20", 1, options=RunOptions(compile=False))
    clear_loops()
    assert len(built) == 2 and first != second          # one loop per design, two roads


def test_damper_state_is_the_damper_states_and_an_empty_column_for_an_ideal_actuator():
    # BuildContext.damper_state: "a 0 x 1 column for none"; an ideal actuator (no damper model)
    # has none (it raised AttributeError on the None before, found by mypy)
    states = tuple(QUARTER.signal("wheel", f"damper_{name}") for name in SHEN.state_names)
    mr = BuildContext(None, {"wheel": SHEN}, "inverse", 1e-3, states, corner_signal=QUARTER.signal, vehicle=QUARTER)
    assert [str(symbol) for symbol in mr.damper_state("wheel").nz] == ["damper_y", "damper_h"]
    ideal = BuildContext(None, {"wheel": None}, "active", 1e-3, (), corner_signal=QUARTER.signal, vehicle=QUARTER)
    assert ideal.damper_state("wheel").shape == (0, 1) and ideal.measured == []


def test_force_map_inverse_lag_asks_the_inverse_model_for_one_controller_sample(monkeypatch):
    # the documented sample_time of Damper.inverse_model, wired from a design file: force_map = "inverse_lag"
    from mrcontrol.dampers.base import Damper

    asked = []
    original = Damper.inverse_model

    def spy(self, sample_time=None, outlined=False):
        if not outlined:   # the law the loop runs (outlined=True: the same law, written for mrcontrol export)
            asked.append((self.name, sample_time))
        return original(self, sample_time, outlined)

    monkeypatch.setattr(Damper, "inverse_model", spy)
    path = Path(__file__).resolve().parents[1] / "designs/identified_quarter.toml"  # Dyke's damper, a 7.7-ms lag
    commands = {}
    for force_map in ("inverse", "inverse_lag"):
        study = load_study(path, {"designs.skyhook.force_map": force_map}).with_overrides(duration=0.3)
        commands[force_map] = study.run(study.scenarios["iso_c_20"], "skyhook",
                                        options=RunOptions(compile=False))["command"]
    assert [sample_time for _, sample_time in asked] == [None, 1e-3] and asked[0][0] == asked[1][0]
    assert not np.allclose(commands["inverse"], commands["inverse_lag"])
