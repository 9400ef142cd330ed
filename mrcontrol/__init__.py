"""mrcontrol: design and score controllers of MR semi-active suspensions and engine mounts.

The public API is re-exported here explicitly (:data:`__all__`; each name is imported
from its module when first used, so that ``import mrcontrol`` and the command line start
fast); see the README for a tour.

Examples
--------
>>> import mrcontrol
>>> mrcontrol.load_study.__module__
'mrcontrol.study.study'
"""

import importlib

__version__ = "0.1.0"

#: public name -> (module, name in that module)
_PUBLIC = {
    "CONTROLLERS": ("controllers", "REGISTRY"),
    "KINDS": ("study.kinds", "KINDS"),
    "BoundOptions": ("bound", "BoundOptions"),
    "BoundProblem": ("bound", "BoundProblem"),
    "BoundSolution": ("bound", "BoundSolution"),
    "PreviewSolution": ("bound", "PreviewSolution"),
    "Candidates": ("study.candidates", "Candidates"),
    "BuildContext": ("controllers", "BuildContext"),
    "ClosedLoop": ("closedloop", "ClosedLoop"),
    "ControlLaw": ("controllers", "ControlLaw"),
    "Controller": ("controllers", "Controller"),
    "Damper": ("dampers", "Damper"),
    "DesignResult": ("results", "DesignResult"),
    "Evaluation": ("results", "Evaluation"),
    "FlexibleBody": ("vehicles", "FlexibleBody"),
    "Front": ("pareto", "Front"),
    "Identification": ("identify", "Identification"),
    "Leaderboard": ("benchmark", "Leaderboard"),
    "Mode": ("vehicles", "Mode"),
    "ParameterError": ("params", "ParameterError"),
    "Response": ("closedloop", "Response"),
    "RoadProfile": ("roads", "RoadProfile"),
    "ScenarioResult": ("results", "ScenarioResult"),
    "SignalResult": ("results", "SignalResult"),
    "RunOptions": ("study", "RunOptions"),
    "Study": ("study", "Study"),
    "SweepResult": ("sweep", "SweepResult"),
    "Table": ("tables", "Table"),
    "UserError": ("errors", "UserError"),
    "Vehicle": ("vehicles", "Vehicle"),
    "VehicleParameters": ("vehicles", "VehicleParameters"),
    "comfort": ("indices", "comfort"),
    "comfort_warnings": ("indices", "comfort_warnings"),
    "match_columns": ("roads.profile", "match_columns"),
    "memory_budget": ("limits", "memory_budget"),
    "road_warnings": ("roads.checks", "road_warnings"),
    "sampling_bound": ("vehicles.modes", "sampling_bound"),
    "gain_benchmark": ("frequency", "gain_benchmark"),
    "index_ratios": ("indices", "index_ratios"),
    "inverse_model": ("dampers", "inverse_model"),
    "load_damper": ("dampers", "load_damper"),
    "load_study": ("study", "load_study"),
    "load_vehicle": ("vehicles", "load_vehicle"),
    "modes": ("vehicles", "modes"),
    "parse_columns": ("identify", "parse_columns"),
    "non_dominated": ("pareto", "non_dominated"),
    "parse_constraint": ("study.objectives", "parse_constraint"),
    "parse_objective": ("study.objectives", "parse_objective"),
    "parse_parameter": ("study.grid", "parse_parameter"),
    "read_csv": ("roads", "read_csv"),
    "read_suite": ("benchmark", "read_suite"),
    "read_record": ("identify", "read_record"),
    "road_from_section": ("roads", "road_from_section"),
    "run_benchmark": ("benchmark", "run_benchmark"),
    "signal_indices": ("indices", "signal_indices"),
    "solve_bound": ("bound", "solve_bound"),
    "designs": ("library", "designs"),
    "models": ("library", "models"),
    "solve_preview": ("bound", "solve_preview"),
    "steady_cycle": ("dampers", "steady_cycle"),
    "TuneResult": ("tune", "TuneResult"),
    "write_csv": ("roads", "write_csv"),
}

__all__ = sorted(_PUBLIC)


def __getattr__(name: str):
    if name not in _PUBLIC:
        raise AttributeError(f"module 'mrcontrol' has no attribute {name!r}")
    module, attribute = _PUBLIC[name]
    value = getattr(importlib.import_module(f".{module}", __name__), attribute)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(_PUBLIC))
