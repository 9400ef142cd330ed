"""Fixtures shared by the test files."""

from __future__ import annotations

import pytest


@pytest.fixture
def solve_counter(monkeypatch) -> list:
    """A list that grows by one at each clairvoyant bound solved (:func:`mrcontrol.bound.solve_bound`)."""
    from mrcontrol import bound

    solved: list = []
    original = bound.solve_bound

    def counting(*args, **kwargs):
        solved.append(1)
        return original(*args, **kwargs)

    monkeypatch.setattr(bound, "solve_bound", counting)
    return solved
