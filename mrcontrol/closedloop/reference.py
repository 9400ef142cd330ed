"""The slow path that checks the closed-loop evaluator: scipy's ``solve_ivp`` between samples."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..response import Response

if TYPE_CHECKING:  # pragma: no cover - types only: closedloop imports this module
    from .loop import ClosedLoop

__all__ = ["simulate_reference"]


def simulate_reference(loop: ClosedLoop, time: np.ndarray, disturbances: dict[str, np.ndarray] | None = None,
                       noise: np.ndarray | float | None = None, seed: int = 0,
                       method: str = "LSODA", rtol: float = 1e-9, atol: float = 1e-12) -> Response:
    """The same closed loop with scipy's variable-step ``solve_ivp`` between samples.

    The slow path that checks :meth:`ClosedLoop.simulate`: the same equations and the same
    sampled controller, the vehicle and dampers integrated to ``rtol`` over each
    sample with the command held and the disturbance interpolated linearly.
    """
    import scipy.integrate

    from ..errors import UserError

    if loop.sensors or loop.drivers:
        raise UserError("the reference solve has the ideal loop only: build the loop without sensors and drivers")
    time, table, noise = loop.input_table(time, disturbances, noise, seed)
    rates, signals = loop.equations()
    parameters = loop.parameters()
    law = loop.law
    n_state = rates.size1_in(0)
    start = loop.initial_state()
    state = start[:n_state]
    law_state = start[n_state: n_state + len(law.initial_state)]
    held = start[n_state + len(law.initial_state):][: rates.size1_in(1)]
    low, high = loop.command_limits()
    index = [loop.signal_names.index(name) for name in law.measurements]
    recorded = []
    for k in range(len(time) - 1):
        before = np.asarray(signals(state, held, table[:, k], parameters)).ravel()
        measured = before[index] + noise[:, k]
        previous_law_state = law_state
        law_state, command = law.function(law_state, measured, time[k])
        law_state = np.asarray(law_state).ravel()
        command = np.clip(np.asarray(command).ravel(), low, high)
        now = [np.asarray(signals(state, command, table[:, k], parameters)).ravel()]
        if law.desired is not None:
            now.append(np.asarray(law.desired(previous_law_state, measured, time[k])).ravel())
        values = np.concatenate(now)
        now += [np.asarray(bound(values[rows])).ravel() for _, _, bound, rows in loop.rate_checks]
        recorded.append(np.concatenate(now))
        slope = (table[:, k + 1] - table[:, k]) / loop.sample_time

        def right_hand_side(t, y, k=k, slope=slope, command=command):
            disturbance = table[:, k] + slope * (t - time[k])
            return np.asarray(rates(y, command, disturbance, parameters)).ravel()

        solution = scipy.integrate.solve_ivp(right_hand_side, (time[k], time[k + 1]), state,
                                             method=method, rtol=rtol, atol=atol)
        state = solution.y[:, -1]
        held = command
    return loop.response_of(time, np.array(recorded).T)
