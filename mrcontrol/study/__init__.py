"""Studies: design files read into a model of what to run, and the running and scoring of their designs.

The package, one job per module, in the order data flows through it:

- :mod:`~mrcontrol.study.schema`: the design file's schema, its :class:`Design` and :class:`Scenario`;
- :mod:`~mrcontrol.study.load`: the document read into a study's parts, every key checked;
- :mod:`~mrcontrol.study.published`: the ``[published]`` and ``[report]`` tables;
- :mod:`~mrcontrol.study.kinds`: the registry of design kinds, each with its runner;
- :mod:`~mrcontrol.study.runners`: how a design runs (a causal law, or a clairvoyant bound solved and replayed);
- :mod:`~mrcontrol.study.running`: closed loops, a scenario's inputs, a run's oddities;
- :mod:`~mrcontrol.study.scoring`: :meth:`Study.evaluate`, the indices, ratios and achieved fractions;
- :mod:`~mrcontrol.study.study`: :class:`Study`, :func:`load_study` and a study's variants;
- :mod:`~mrcontrol.study.options`: :class:`RunOptions`, how a study is run, given beside it;
- :mod:`~mrcontrol.study.grid`, :mod:`~mrcontrol.study.objectives`, :mod:`~mrcontrol.study.candidates`:
  what the applications share (swept parameters, objective expressions, batches of candidates);
- :mod:`~mrcontrol.study.uncertainty`, :mod:`~mrcontrol.study.sensors`, :mod:`~mrcontrol.study.robustness`:
  ``[uncertainty]`` (distributions, sampled cars, Sobol indices), ``[sensors]`` and ``[actuator]``, and the runs
  on sampled cars that ``mrcontrol robust`` and a design report's robustness section share.

Examples
--------
>>> study = load_study("designs/benchmark_quarter_skyhook.toml")
>>> results = study.evaluate(options=RunOptions(duration=0.2, compile=False))
>>> [design.name for design in results.scenarios[0].designs]
['passive', 'skyhook']
"""

from .options import RunOptions
from .running import LoopStore, road_inputs
from .schema import ACTUATIONS, ALL_CORNERS, Design, Scenario
from .study import Study, load_study, pick_designs, pick_scenarios

__all__ = ["ACTUATIONS", "ALL_CORNERS", "Design", "LoopStore", "RunOptions", "Scenario", "Study", "load_study",
           "pick_designs", "pick_scenarios", "road_inputs"]
