"""Running a closed loop over a run, chunk by chunk: the mapped loop, its buffers and the sub-step reruns.

A run goes in chunks of :data:`CHUNK` samples, each one call of the loop's step
(:func:`mrcontrol.step.closed_loop_step`) mapped over the chunk with ``mapaccum``
(compiled once, or loaded from the cache of :mod:`mrcontrol.compiled`), the state
carried from chunk to chunk. Each chunk's inputs and signals are blocks of arrays of the
whole run that CasADi's function buffer reads and writes in place. Where the sub-step is
the default and a chunk calls for more (:func:`mrcontrol.closedloop.substeps.needed_substeps`),
that chunk is run again from the same state with the sub-step that holds it.
:class:`ChunkRunner` does this for one :class:`~mrcontrol.closedloop.ClosedLoop`.

Examples
--------
>>> import numpy as np
>>> from mrcontrol.closedloop import ClosedLoop
>>> from mrcontrol.vehicles import load_vehicle
>>> loop = ClosedLoop(load_vehicle("models/sosthene2018_quarter.toml"), compile=False)
>>> time, table, noise = loop.input_table(loop.time_grid(0.01), {"road": 1e-3})
>>> response = ChunkRunner(loop).run(table, time, noise, loop.parameters())
>>> len(response.time), response.substeps == loop.substeps
(10, True)
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from .. import compiled
from ..response import Response
from .exponential import exponential_data
from .step import closed_loop_step, exponential_step
from .substeps import SUBSTEP_TRIES, needed_substeps

if TYPE_CHECKING:  # pragma: no cover - types only: closedloop imports this module
    from .loop import ClosedLoop

__all__ = ["BLOCK", "CHUNK", "DATA_KEPT", "ChunkRunner"]

#: samples per call of the built loop (longer runs chain calls, carrying the state)
CHUNK = 2000
#: the exponential integrator's data (its matrices for one plant and sub-step) kept per loop
DATA_KEPT = 8
#: samples of the exponential step written out one after the other, the block a chunk maps over
BLOCK = 20


def _padded(values: np.ndarray, count: int) -> np.ndarray:
    """``values`` (samples along the last axis) with the last sample repeated ``count`` times."""
    values = np.asarray(values, float)
    if count <= 0:
        return values
    last = values[..., -1:] if values.shape[-1] else np.zeros(values.shape[:-1] + (1,))
    return np.concatenate([values, np.repeat(last, count, axis=-1)], axis=-1)


def _block(step: ca.Function, samples: int) -> ca.Function:
    """``samples`` samples of ``step`` one after the other: ``(state, disturbance_now, disturbance_next, time,
    noise, parameters, data) -> (last_state, states, signals)``, the parameters and data handed to each by
    reference."""
    arguments = [ca.MX.sym(step.name_in(i), step.size1_in(i), 1 if i in (0, 5, 6) else samples) for i in range(7)]
    state, states, signals = arguments[0], [], []
    for k in range(samples):
        state, recorded = step(state, *[argument[:, k] for argument in arguments[1:5]], arguments[5], arguments[6])
        states.append(state)
        signals.append(recorded)
    return ca.Function(f"closed_loop_block{samples}", arguments,
                       [state, ca.horzcat(*states), ca.horzcat(*signals)],
                       [step.name_in(i) for i in range(7)], ["last_state", "states", "signals"])


def _chained(step: ca.Function, steps: int) -> ca.Function:
    """``steps`` samples of ``step`` (the exponential one, :func:`~mrcontrol.closedloop.step.exponential_step`),
    as ``mapaccum`` chains them, but with the parameters and the data (some 2000 numbers on the flexible half
    car) repeated once a block of :data:`BLOCK` samples, not once a sample: ``mapaccum`` over blocks of a
    written-out chain."""
    arguments = [ca.MX.sym(step.name_in(i), step.size1_in(i), 1 if i in (0, 5, 6) else steps) for i in range(7)]
    width = min(BLOCK, steps)
    blocks, rest = divmod(steps, width)
    mapped = _block(step, width).mapaccum("closed_loop_blocks", blocks)
    done = blocks * width
    last, states, signals = mapped(arguments[0], *[argument[:, :done] for argument in arguments[1:5]],
                                   ca.repmat(arguments[5], 1, blocks), ca.repmat(arguments[6], 1, blocks))
    states, signals = [states], [signals]
    if rest:   # a run's last, shorter chunk on the virtual machine
        _, more_states, more_signals = _block(step, rest)(last[:, -1], *[argument[:, done:] for argument in
                                                                          arguments[1:5]], *arguments[5:])
        states.append(more_states)
        signals.append(more_signals)
    return ca.Function("closed_loop", arguments, [ca.horzcat(*states), ca.horzcat(*signals)],
                       [step.name_in(i) for i in range(7)], ["states", "signals"])


def _mapped(step: ca.Function, steps: int, exponential: bool) -> ca.Function:
    """``step`` over ``steps`` samples (:meth:`ChunkRunner.function`): chained in blocks (the exponential
    step, :func:`_chained`) or mapped with ``mapaccum``, the parameters handed over once."""
    if exponential:
        return _chained(step, steps)
    mapped = step.mapaccum("closed_loop_samples", steps)
    arguments = [ca.MX.sym(step.name_in(i), step.size1_in(i), 1 if i in (0, 5) else steps) for i in range(6)]
    # the parameters are the same at every sample: repeated inside, not handed over per sample
    return ca.Function("closed_loop", arguments, mapped(*arguments[:5], ca.repmat(arguments[5], 1, steps)),
                       [step.name_in(i) for i in range(6)], ["states", "signals"])


#: this module's source: how a step is mapped over a chunk (:func:`_mapped`) is part of every library's key
_SOURCE_DIGEST = hashlib.sha256(Path(__file__).read_bytes()).hexdigest()


def _library_key(step: ca.Function, steps: int, exponential: bool) -> str:
    """What determines the compiled loop of ``step`` over ``steps`` samples (:func:`mrcontrol.compiled.compiled_keyed`):
    the step's serialisation (its whole arithmetic), the samples, the way it is mapped, this module's source."""
    return json.dumps({"step": hashlib.sha256(step.serialize().encode()).hexdigest(), "steps": steps,
                       "exponential": exponential, "block": BLOCK, "module": _SOURCE_DIGEST})


class ChunkRunner:
    """The built loops of one closed loop, their function buffers, and its runs chunk by chunk.

    Parameters
    ----------
    loop : ClosedLoop
        The loop run; its ``compile``, ``substeps`` and ``fixed_substeps`` are read at
        each call.
    """

    def __init__(self, loop: ClosedLoop):
        self.loop = loop
        self._steps: dict[int, ca.Function] = {}
        self._built: dict[tuple[int, int], ca.Function] = {}
        self._buffers: dict[tuple[int, int], tuple] = {}
        self._data: dict[tuple[bytes, int], np.ndarray] = {}

    def function(self, steps: int, substeps: int) -> ca.Function:
        """The loop over ``steps`` samples with ``substeps`` RK4 sub-steps each, built once per length.

        ``(state, disturbance_now, disturbance_next, time, noise, parameters) -> (states,
        signals)`` with one column per sample, but the start state and the parameters, one
        column for the whole chunk. A compiled loop is built for :data:`CHUNK` samples
        only (and compiled once, or loaded from the cache); :meth:`run` runs a shorter
        final chunk through it and keeps the samples it asked for.
        """
        if self.loop.compile:
            steps = CHUNK
        if (substeps, steps) not in self._built:
            exponential = self.loop.integrator == "exponential"
            if substeps not in self._steps:
                self._steps[substeps] = (exponential_step if exponential else closed_loop_step)(self.loop, substeps)
            step = self._steps[substeps]
            if self.loop.compile:   # found in the cache by the step it maps: the mapped loop built only to compile
                self._built[(substeps, steps)] = compiled.compiled_keyed(
                    "closed_loop", _library_key(step, steps, exponential), lambda: _mapped(step, steps, exponential))
            else:
                self._built[(substeps, steps)] = _mapped(step, steps, exponential)
        return self._built[(substeps, steps)]

    def data(self, values: np.ndarray, substeps: int) -> np.ndarray:
        """The exponential integrator's data for the plant of parameters ``values`` at ``substeps``
        (:func:`~mrcontrol.closedloop.exponential.exponential_data`), computed once per run's plant
        (the last :data:`DATA_KEPT` kept)."""
        key = (np.ascontiguousarray(values, float).tobytes(), substeps)
        if key not in self._data:
            if len(self._data) >= DATA_KEPT:
                self._data.pop(next(iter(self._data)))
            self._data[key] = np.ascontiguousarray(exponential_data(self.loop, values, substeps), dtype=float)
        return self._data[key]

    def _buffer(self, steps: int, substeps: int):
        """The function buffer of :meth:`function` (made once: making one costs a millisecond)."""
        key = (substeps, self.function(steps, substeps).size2_in(3))
        if key not in self._buffers:
            self._buffers[key] = self.function(steps, substeps).buffer()
        return self._buffers[key]

    def _chunk(self, state, inputs, values, recorded, start: int, length: int, substeps: int) -> np.ndarray:
        """Run the samples ``start .. start + length`` from ``state`` with ``substeps``: their signals
        are written into ``recorded`` in place; returns the state after each sample."""
        buffer, evaluate = self._buffer(length, substeps)
        states = np.empty((len(state), length), order="F")
        buffer.set_arg(0, state.data)
        for index, part in enumerate(inputs, start=1):
            block = part[:, start: start + length]
            buffer.set_arg(index, block.ravel(order="F").data if block.size else block.data)
        buffer.set_arg(5, values.data)
        if self.loop.integrator == "exponential":
            data = self.data(values, substeps)
            buffer.set_arg(6, data.data)
        buffer.set_res(0, states.ravel(order="F").data)  # views of F-ordered arrays: written in place
        buffer.set_res(1, recorded[:, start: start + length].ravel(order="F").data)
        evaluate()
        return states

    def run(self, table: np.ndarray, time: np.ndarray, noise: np.ndarray, parameters: np.ndarray) -> Response:
        """Run chunk by chunk (:data:`CHUNK` samples), rerunning a chunk that calls for more sub-steps.

        Where the sub-step is the default and a chunk calls for more sub-steps
        (:func:`~mrcontrol.closedloop.substeps.needed_substeps`), that chunk is run again, from the same
        state, with the sub-step that keeps ``rate * h`` within
        :data:`~mrcontrol.closedloop.substeps.STABLE_RATE_STEP`. The chunks' inputs and signals are
        arrays of the whole run, column-major: each chunk's columns are one block of memory
        that CasADi's function buffer reads or writes in place (no conversion through DM,
        which would cost more than the simulation itself).

        Parameters
        ----------
        table, time, noise : ndarray
            The run's disturbances, sample times and measurement noise
            (:meth:`~mrcontrol.closedloop.ClosedLoop.input_table`).
        parameters : ndarray
            The loop's parameters (:meth:`~mrcontrol.closedloop.ClosedLoop.parameters`).

        Returns
        -------
        Response
            The signals at every sample but the last
            (:meth:`~mrcontrol.closedloop.ClosedLoop.response_of`), with notes of the reruns.
        """
        loop = self.loop
        steps = len(time) - 1
        # a compiled loop has one length: the last chunk's padding is computed and dropped
        lengths = [CHUNK if loop.compile else min(CHUNK, steps - start) for start in range(0, steps, CHUNK)]
        pad = sum(lengths) - steps
        inputs = [np.asfortranarray(_padded(part, pad)) for part in
                  (table[:, :steps], table[:, 1: steps + 1], time[:steps].reshape(1, -1), noise[:, :steps])]
        values = np.ascontiguousarray(np.ravel(parameters), dtype=float)
        recorded = np.empty((len(loop.signal_names), sum(lengths)), order="F")
        state, start, used, reruns, said = np.array(loop.initial_state(), float), 0, loop.substeps, [], []
        for length in lengths:
            real = min(length, steps - start)
            substeps = loop.substeps  # the sub-steps of the chunk's last run
            for attempt in range(SUBSTEP_TRIES):
                states = self._chunk(state, inputs, values, recorded, start, length, substeps)
                needed, diverged, why = needed_substeps(loop, recorded[:, start: start + real], substeps)
                if needed <= substeps:
                    break
                if loop.fixed_substeps or attempt == SUBSTEP_TRIES - 1:  # run as asked, or given up: say so
                    if not diverged:
                        said.append(f"from t = {time[start]:.4g} s {why} with {substeps} RK4 sub-step(s) "
                                    + ("set for this design" if loop.fixed_substeps else
                                       f"after {SUBSTEP_TRIES} runs") + f"; {needed} would hold it")
                    break
                reruns.append((time[start], substeps, needed, why))
                substeps = needed
            state = np.array(states[:, real - 1])  # mapaccum gives the state after every sample
            used = max(used, substeps)
            start += length
        notes = said[:1] + ([f"{len(said)} stretches of {CHUNK} samples did so"] if len(said) > 1 else [])
        if reruns:
            first = reruns[0]
            notes.append(f"{len({t for t, *_ in reruns})} of {len(lengths)} stretches of {CHUNK} samples were run "
                         f"again with more RK4 sub-steps (up to {used}); the first, from t = {first[0]:.4g} s, "
                         f"because at {first[1]} {first[3]}")
        return loop.response_of(time, recorded[:, :steps], used, tuple(notes))
