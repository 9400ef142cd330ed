"""Identify a damper model's parameters from measured records of stroke, command and force.

The fit minimises the *simulation* error: the model, driven by the measured displacement,
velocity and command from its initial state, must reproduce the measured force over the
whole record (output-error identification). The records are read from CSV files whose
columns and units ``--columns`` names (:func:`parse_columns`, :func:`read_record`),
decimated to about :data:`FIT_RATE` (:meth:`Record.decimated`), and split: the last
``holdout`` fraction of each record is never fitted, only simulated (the model runs on
from the fitted part) and scored.

The problem is solved by IPOPT through CasADi (single shooting): the model's equations
(:meth:`mrcontrol.dampers.Damper.equations`, written once) are integrated by RK4 with
``substeps`` steps per sample, inputs interpolated between samples (cubic Hermite for the
displacement with the velocity as its slope, the command held), one CasADi
``mapaccum`` over the record. The forward sensitivities of the states to the parameters
are carried through the same steps, so that each IPOPT iteration gets the residuals and
their Jacobian in one pass; IPOPT's Hessian is the Gauss-Newton one, ``J^T J``. The
parameters are scaled by their starting values and bounded by physics (:data:`BOUNDS`);
the standard errors come from the same Jacobian at the optimum.

Instead of the held-out tail, ``split`` fits the samples of the stroke's half-cycles below a
frequency or an amplitude and scores the others (:mod:`~.split`). :func:`validate` and
:func:`score_record` score a damper on records it was not fitted on (:mod:`~.validate`), and
``bootstrap`` resamples blocks of the fitted samples for parameter intervals (:mod:`~.bootstrap`);
:func:`fit_residual` adds a small learned residual to a fitted model, the grey box (:mod:`~.residual`).

Which parameters are fitted (:data:`FITTED`): the Bouc-Wen ``A`` and ``n`` are held at the
start's values, because ``(alpha, A, gamma, beta)`` and ``(s alpha, A / s, s^(n-1) gamma,
s^(n-1) beta)`` give the same force for any ``s > 0`` (the hysteretic variable's scale is
not identifiable); ``x0`` is held at 0 where the model also has ``f0`` (only
``f0 - k1 x0`` is seen), and ``force_scale`` at 1 (it scales with every force
coefficient).

Examples
--------
>>> parse_columns("time=t,displacement=D:cm,command=Y,force=F", velocity="V:cm/s")["velocity"]
Column(quantity='velocity', name='V', unit='cm/s', factor=0.01)
"""

from __future__ import annotations

from .bootstrap import BLOCKS, LEVEL, Bootstrap, block_bootstrap, block_weights
from .fit import (BOUNDS, DAMPER_FOLDER, FIT_RATE, FITTED, FORCE_COEFFICIENTS, RELATIVE_UPPER, STARTS,
                  SUBSTEP_TOLERANCE, Identification, default_start, identify)
from .model import (MAX_SUBSTEPS, PREYIELD_VELOCITY, STEP_RATE, Errors, FitEvaluation, evaluate, holdout_masks,
                    holdout_start, parameter_unit, parameter_values, score, simulate, substeps_for, trajectory)
from .output import GreyBox, command_levels, damper_file_text, draw_loops, held_out_text, write_damper_file
from .records import (MIN_FITTED_SAMPLES, MIN_ROWS, QUANTITIES, REQUIRED, Column, Record, decimation_factor,
                      parse_columns, read_record)
from .residual import ResidualFit, default_inputs, fit_residual
from .split import GATE, KINDS, HalfCycles, Split, half_cycles, parse_split, reversals, split_masks
from .validate import INITIAL, OFFSET_BOX, Score, score_record, validate

__all__ = [
    "BLOCKS", "BOUNDS", "DAMPER_FOLDER", "FIT_RATE", "FITTED", "FORCE_COEFFICIENTS", "GATE", "INITIAL", "KINDS",
    "LEVEL", "MAX_SUBSTEPS", "MIN_FITTED_SAMPLES", "MIN_ROWS", "OFFSET_BOX", "PREYIELD_VELOCITY", "QUANTITIES",
    "RELATIVE_UPPER", "REQUIRED", "STARTS", "STEP_RATE", "SUBSTEP_TOLERANCE", "Bootstrap", "Column", "Errors",
    "FitEvaluation", "GreyBox", "HalfCycles", "Identification", "Record", "ResidualFit", "Score", "Split",
    "block_bootstrap", "block_weights", "command_levels", "damper_file_text", "decimation_factor", "default_inputs",
    "default_start", "draw_loops", "evaluate", "fit_residual", "half_cycles", "held_out_text", "holdout_masks",
    "holdout_start", "identify", "parameter_unit", "parameter_values", "parse_columns", "parse_split", "read_record",
    "reversals", "score", "score_record", "simulate", "split_masks", "substeps_for", "trajectory", "validate",
    "write_damper_file",
]
