"""The grey-box fit: a small network of the physical model's inputs and states fitted to what it misses.

After :func:`~.fit.identify` the physical model is fixed; driven by the measured displacement and
command, its states and force along each record do not depend on any force added to it (a damper's
force is its output, not an input of its states). So the residual ``F_measured - F_physical`` is a plain
regression on each sample's stroke, stroke velocity, (lagged) command and the model's bounded states
(:func:`default_inputs`),
fitted on the same samples the physical model was (the held-out tail or a split's scored part never
seen), and the grey box (:class:`~mrcontrol.dampers.ResidualNetwork`) is the physical model plus it,
scored like any damper.

The network has one hidden layer of ``tanh`` units. **CHOICE** (docs/dampers.md): inputs
standardised on the fitted samples, the target in units of the residual's spread there, weights drawn
from ``N(0, 1 / inputs)`` (seed 0), a ridge penalty ``1e-4 |w|^2`` (it keeps the output weights from
growing where two units cancel), solved by scipy's trust-region least squares with the exact Jacobian
(at most 300 evaluations); the hidden size is the user's (``--residual N``), chosen by validation error
(benchmarks/identify_baselines.py measures 4, 8 and 16 on Dyke's record).

Examples
--------
A linear damper fitted as a passive one of half its coefficient: the residual finds the other half.

>>> import numpy as np
>>> from mrcontrol.dampers import PassiveDamper
>>> from mrcontrol.identify import Record
>>> t = np.arange(2000) * 1e-3
>>> velocity = 0.05 * np.sin(2 * np.pi * 3 * t) + 0.03 * np.sin(2 * np.pi * 11 * t)
>>> record = Record("linear", t, np.cumsum(velocity) * 1e-3, velocity, np.zeros_like(t), 2000.0 * velocity)
>>> fit = fit_residual(PassiveDamper(coefficient=1000.0), [record], [np.ones(2000, bool)], hidden=2)
>>> bool(fit.rmse_after < 0.02 * fit.rmse_before)
True
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..dampers import CommandLag, Damper, ResidualNetwork
from ..dampers.residual import INPUTS, grey_box, physical_part
from ..errors import UserError
from .model import trajectory
from .records import Record

__all__ = ["MAX_EVALUATIONS", "REGULARISATION", "ResidualFit", "default_inputs", "fit_residual"]

#: the ridge penalty on the network's weights, in the standardised units (module docstring)
REGULARISATION = 1e-4
#: the least-squares solver's most evaluations of the residuals
MAX_EVALUATIONS = 300


@dataclass(frozen=True)
class ResidualFit:
    """The grey box fitted on a physical model (:func:`fit_residual`).

    Attributes
    ----------
    damper : Damper
        The grey box: the physical model plus the fitted residual (inside its lag, if it has one).
    inputs : tuple of str
        The network's inputs.
    hidden : int
        Its hidden units.
    rmse_before, rmse_after : float
        The force's rms error on the fitted samples, the physical model alone and the grey box (N).
    samples : int
        The fitted samples.
    evaluations : int
        The solver's evaluations.
    seconds : float
        Wall time of the residual's fit.
    """

    damper: Damper
    inputs: tuple[str, ...]
    hidden: int
    rmse_before: float
    rmse_after: float
    samples: int
    evaluations: int
    seconds: float

    @property
    def network(self) -> ResidualNetwork:
        """The residual network (inside the damper's lag, if it has one)."""
        network = physical_part(self.damper)
        assert isinstance(network, ResidualNetwork)
        return network

    def to_json(self) -> dict:
        """What ``mrcontrol identify --residual N --json`` says of the fit (its ``residual`` entry)."""
        return {"inputs": list(self.inputs), "hidden": self.hidden, "fit_rmse_physical": self.rmse_before,
                "fit_rmse": self.rmse_after, "samples": self.samples, "evaluations": self.evaluations,
                "seconds": self.seconds, "residual_bound": self.network.residual_bound()}


def default_inputs(damper: Damper) -> tuple[str, ...]:
    """Stroke, stroke velocity, the command the physical model sees and each of its states that has an invariant
    range (:meth:`~mrcontrol.dampers.Damper.state_limits`: the Bouc-Wen variable).

    A state without one is left out: the modified Bouc-Wen model's internal displacement ``y`` carries the initial
    ``y - x`` fitted to the record (0.1 m on Dyke's, a mode of minutes), so its value on the rig says nothing of
    its value in a car, which starts at rest; the hysteretic variable means the same in both.

    >>> from mrcontrol.dampers import load_damper
    >>> default_inputs(load_damper("spencer1997"))
    ('stroke', 'velocity', 'command', 'h')
    """
    inner = physical_part(damper)
    bounded = [name for name, (low, high) in zip(inner.state_names, inner.state_limits())
               if np.isfinite(low) and np.isfinite(high)]
    return (*INPUTS, *bounded)


def _features(damper: Damper, record: Record, states: np.ndarray, inputs: tuple[str, ...]) -> np.ndarray:
    """The network's inputs at every sample of ``record`` ``(samples, inputs)``."""
    inner = physical_part(damper)
    names = damper.state_names
    low, high = damper.command_range
    command = (states[names.index("psi")] if isinstance(damper, CommandLag)
               else np.clip(record.command, low, high))
    values = {"stroke": record.displacement, "velocity": record.velocity, "command": command}
    values.update({name: states[names.index(name)] for name in inner.state_names})
    return np.column_stack([values[name] for name in inputs])


def _network(weights: np.ndarray, count: int, hidden: int) -> tuple[np.ndarray, ...]:
    """``(W1, b1, w2, b2)`` of the flat weight vector."""
    first = hidden * count
    return (weights[:first].reshape(hidden, count), weights[first: first + hidden],
            weights[first + hidden: first + 2 * hidden], weights[-1])


def fit_residual(damper: Damper, records: list[Record], fitted: list[np.ndarray], hidden: int = 8,
                 inputs: tuple[str, ...] | None = None, offsets: tuple[float, ...] | None = None,
                 seed: int = 0, substeps: int | None = None) -> ResidualFit:
    """Fit a ``hidden``-unit residual network to ``damper``'s force error on the ``fitted`` samples.

    Parameters
    ----------
    damper : Damper
        The fitted physical model (numbers).
    records : list of Record
        The records, as the physical model was fitted on them.
    fitted : list of numpy.ndarray
        Per record, the samples to fit (booleans).
    hidden : int
        Hidden ``tanh`` units, at least 1.
    inputs : tuple of str, optional
        The network's inputs (default :func:`default_inputs`).
    offsets : tuple of float, optional
        Per record, the physical model's initial ``y - x`` (:attr:`~.fit.Identification.offsets`).
    seed : int
        Seed of the initial weights.
    substeps : int, optional
        RK4 sub-steps a sample of the physical model's trajectory (default :func:`~.model.substeps_for` the
        records; the fit's own, :attr:`~.fit.Identification.substeps`, where there is one).

    Returns
    -------
    ResidualFit
    """
    from scipy.optimize import least_squares

    if hidden < 1:
        raise UserError(f"residual network: expected at least 1 hidden unit, got {hidden}")
    inputs = tuple(inputs or default_inputs(damper))
    known = (*INPUTS, *physical_part(damper).state_names)
    if any(name not in known for name in inputs):
        raise UserError(f"residual network: expected inputs among {', '.join(known)}, got {list(inputs)!r}")
    started = time.perf_counter()
    offsets = offsets or (0.0,) * len(records)
    rows, targets = [], []
    for record, mask, offset in zip(records, fitted, offsets):
        states, force = trajectory(damper, record, substeps, offset)
        rows.append(_features(damper, record, states, inputs)[mask])
        targets.append((record.force - force)[mask])
    features, target = np.vstack(rows), np.concatenate(targets)
    if len(target) <= 2 * hidden * (len(inputs) + 2):
        raise UserError(f"residual network of {hidden} hidden units: {len(target)} fitted samples are too few for "
                        f"its {hidden * (len(inputs) + 2) + 1} weights")
    mean, scale = features.mean(axis=0), features.std(axis=0)
    scale = np.where(scale > 0, scale, 1.0)   # an input constant over the fitted samples: centred only
    spread = float(target.std()) or 1.0
    standard, goal = (features - mean) / scale, target / spread
    count = len(inputs)
    rng = np.random.default_rng(seed)
    start = np.concatenate([rng.normal(0.0, 1.0 / np.sqrt(count), hidden * count), np.zeros(hidden),
                            rng.normal(0.0, 0.1, hidden), [0.0]])
    ridge = np.sqrt(REGULARISATION)

    def residuals(weights):
        w1, b1, w2, b2 = _network(weights, count, hidden)
        return np.concatenate([np.tanh(standard @ w1.T + b1) @ w2 + b2 - goal, ridge * weights])

    def jacobian(weights):
        w1, b1, w2, _ = _network(weights, count, hidden)
        units = np.tanh(standard @ w1.T + b1)
        slope = (1.0 - units**2) * w2   # d output / d (unit's input)
        data = np.hstack([(slope[:, :, None] * standard[:, None, :]).reshape(len(goal), -1), slope, units,
                          np.ones((len(goal), 1))])
        return np.vstack([data, ridge * np.eye(len(weights))])

    solution = least_squares(residuals, start, jac=jacobian, method="trf", max_nfev=MAX_EVALUATIONS)
    w1, b1, w2, b2 = _network(solution.x, count, hidden)
    network: dict[str, Any] = {
        "inputs": inputs, "input_mean": tuple(map(float, mean)), "input_scale": tuple(map(float, scale)),
        "input_low": tuple(map(float, features.min(axis=0))), "input_high": tuple(map(float, features.max(axis=0))),
        "hidden_weights": tuple(map(float, w1.ravel())), "hidden_bias": tuple(map(float, b1)),
        "output_weights": tuple(map(float, w2)), "output_bias": float(b2), "output_scale": spread}
    grey = grey_box(damper, ResidualNetwork(inner=physical_part(damper), **network))
    after = residuals(solution.x)[: len(goal)] * spread
    return ResidualFit(grey, inputs, hidden, float(np.sqrt(np.mean(target**2))), float(np.sqrt(np.mean(after**2))),
                       len(target), int(solution.nfev), time.perf_counter() - started)
