"""The kinds of design a design file may name, and how each runs: the one registry.

A design's ``controller`` key names its kind. Each kind reads the rest of its table and brings
its runner (:mod:`mrcontrol.study.runners`): every causal law of
:data:`mrcontrol.controllers.REGISTRY` runs on :data:`~mrcontrol.study.runners.CAUSAL`, the
clairvoyant bound on :data:`~mrcontrol.study.runners.BOUND`, the preview law on
:data:`~mrcontrol.study.runners.PREVIEW`. Nothing else in the package tells kinds apart by name: a new
kind is one entry here with its runner.

Examples
--------
>>> KINDS["skyhook"].runner.is_bound, KINDS["clairvoyant"].runner.is_bound
(False, True)
>>> "c_sky" in KINDS["skyhook"].keys
True
"""

from __future__ import annotations

import inspect
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from ..controllers import REGISTRY
from ..params import Section
from .runners import BOUND, CAUSAL, PREVIEW, Clairvoyant, Preview, Runner

__all__ = ["KINDS", "Kind"]


@dataclass(frozen=True)
class Kind:
    """One kind of design: what reads its table, how it runs, the keys it takes."""

    name: str
    read: Callable[[Section], Any]
    runner: Runner
    #: the keys of its table beside the common ones (its constructor's parameters)
    keys: tuple[str, ...]


def _kind(cls, runner: Runner) -> Kind:
    return Kind(cls.name, cls.from_section, runner, tuple(inspect.signature(cls).parameters))


#: a design file's ``controller`` -> its kind
KINDS: dict[str, Kind] = {name: _kind(cls, CAUSAL) for name, cls in REGISTRY.items()}
KINDS[Clairvoyant.name] = _kind(Clairvoyant, BOUND)
KINDS[Preview.name] = _kind(Preview, PREVIEW)
