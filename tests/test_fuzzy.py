"""Seed 002's Mamdani controller: the inference, its CasADi lookup surface, the design file."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from mrcontrol.cli import main
from mrcontrol.controllers import REGISTRY
from mrcontrol.controllers.fuzzy import LABELS, RULES_002, TABLE_3_PRINTED, Fuzzy, FuzzyInference
from mrcontrol.errors import UserError

ROOT = Path(__file__).resolve().parents[1]
DESIGN = ROOT / "designs/sosthene2018.toml"
# the universes of designs/sosthene2018.toml
INFERENCE = FuzzyInference(deflection_range=0.035, velocity_range=0.30, force_range=600.0)
SUBDIVISIONS = 5


def consequent_centroid(label: str, force_range: float) -> float:
    """Centroid of one output triangle (analytic): its peak inside, ``(a + b + c) / 3`` at the shoulders."""
    peaks = np.linspace(-force_range, force_range, 7)
    k = LABELS.index(label)
    a, b, c = peaks[max(k - 1, 0)], peaks[k], peaks[min(k + 1, 6)]
    return (a + b + c) / 3


def test_rule_table_reads_table_3_with_the_velocity_ascending():
    # Table 3, row ZE, printed under velocity PL PM PS ZE NS NM NL: PL PL PM ZE NM NL NL
    assert TABLE_3_PRINTED[3] == ("PL", "PL", "PM", "ZE", "NM", "NL", "NL")
    assert RULES_002[3] == ("NL", "NL", "NM", "ZE", "PM", "PL", "PL")
    assert RULES_002[0][LABELS.index("PL")] == "PM"   # deflection NL, velocity PL -> PM
    assert RULES_002[6][LABELS.index("NL")] == "NM"   # deflection PL, velocity NL -> NM


@pytest.mark.parametrize("i", range(7))
def test_a_single_fully_firing_rule_gives_its_consequent_centroid(i):
    # at the peaks of the input functions exactly one rule fires, with strength 1: the
    # min-max-centroid output is the centroid of that rule's consequent (analytic)
    x = np.linspace(-INFERENCE.deflection_range, INFERENCE.deflection_range, 7)[i]
    for j, v in enumerate(np.linspace(-INFERENCE.velocity_range, INFERENCE.velocity_range, 7)):
        expected = consequent_centroid(RULES_002[i][j], INFERENCE.force_range)
        assert INFERENCE.infer(x, v) == pytest.approx(expected, abs=1e-9)


def test_two_rules_half_and_half():
    # x = 0 (ZE fully), v halfway between ZE and PS: ZE->ZE and PS->PM fire at 0.5 each; the
    # aggregate is ZE and PM clipped at 0.5, symmetric trapezoids of equal area: centroid (0 + 400)/2
    assert INFERENCE.infer(0.0, 0.05) == pytest.approx(200.0, abs=1e-6)


def test_the_force_opposes_the_velocity():
    # orientation: dissipative (the force, a tension, has the velocity's sign) wherever the
    # velocity is at least PM or NM, and along the zero-deflection line
    x = np.linspace(-0.035, 0.035, 15)
    for v in (0.2, 0.25, 0.3, 0.4):
        assert all(INFERENCE.infer(xi, v) > 0 for xi in x)
        assert all(INFERENCE.infer(xi, -v) < 0 for xi in x)
    for v in np.linspace(0.01, 0.3, 8):
        assert INFERENCE.infer(0.0, v) > 0 > INFERENCE.infer(0.0, -v)


def test_inputs_beyond_the_universe_count_as_the_end_label():
    assert INFERENCE.infer(0.1, 2.0) == INFERENCE.infer(0.035, 0.30)
    assert INFERENCE.infer(-0.1, 0.0) == INFERENCE.infer(-0.035, 0.0)


def test_surface_equals_direct_inference_at_the_grid_points():
    surface = INFERENCE.interpolant(SUBDIVISIONS)
    xs, vs = INFERENCE.nodes(SUBDIVISIONS)
    rng = np.random.default_rng(2)
    for x, v in zip(rng.choice(xs, 60), rng.choice(vs, 60)):
        assert float(surface([x, v])) == pytest.approx(INFERENCE.infer(x, v), abs=1e-9)


def test_surface_between_grid_points_within_the_lipschitz_bound():
    """Bilinear interpolation error on a cell: ``|f(p) - I f(p)| <= (L_x h_x + L_v h_v) / 2``.

    I f(p) is a convex combination of the corner values with weights (1-s)(1-t), s(1-t), ...;
    so ``|f(p) - I f(p)| <= sum_c w_c |f(p) - f(c)| <= 2 s (1-s) L_x h_x + 2 t (1-t) L_v h_v``,
    at most half of each, for f Lipschitz with constants L_x, L_v on the cell. The
    Mamdani surface is Lipschitz (memberships are piecewise linear, min, max and the
    centroid of a positive-area set are Lipschitz); L_x and L_v are taken as the
    largest slopes of the direct inference between neighbours of an 8 x 8 sub-grid of
    the cell (the corners included).
    """
    surface = INFERENCE.interpolant(SUBDIVISIONS)
    xs, vs = INFERENCE.nodes(SUBDIVISIONS)
    hx, hv = xs[1] - xs[0], vs[1] - vs[0]
    rng = np.random.default_rng(7)
    worst = 0.0
    for i, j in zip(rng.integers(0, len(xs) - 1, 14), rng.integers(0, len(vs) - 1, 14)):
        sx = np.linspace(xs[i], xs[i + 1], 9)
        sv = np.linspace(vs[j], vs[j + 1], 9)
        direct = np.array([[INFERENCE.infer(x, v) for v in sv] for x in sx])
        looked_up = np.array([[float(surface([x, v])) for v in sv] for x in sx])
        lx = np.abs(np.diff(direct, axis=0)).max() / (sx[1] - sx[0])
        lv = np.abs(np.diff(direct, axis=1)).max() / (sv[1] - sv[0])
        bound = (lx * hx + lv * hv) / 2
        error = np.abs(looked_up - direct).max()
        assert error <= bound + 1e-9, (i, j, error, bound)
        worst = max(worst, error)
    assert worst > 0  # the sampled cells are not all flat: the bound was exercised


def test_bspline_surface_also_matches_at_the_nodes():
    surface = INFERENCE.interpolant(SUBDIVISIONS, method="bspline")
    xs, vs = INFERENCE.nodes(SUBDIVISIONS)
    for x, v in ((xs[3], vs[17]), (xs[20], vs[8]), (xs[15], vs[15])):
        assert float(surface([x, v])) == pytest.approx(INFERENCE.infer(x, v), abs=1e-6)


def test_bad_parameters_are_user_errors():
    with pytest.raises(UserError, match="force_range"):
        FuzzyInference(0.03, 0.3, -1.0)
    with pytest.raises(UserError, match="subdivisions"):
        Fuzzy(0.03, 0.3, 600.0, subdivisions=2.5)
    with pytest.raises(UserError, match="interpolation"):
        Fuzzy(0.03, 0.3, 600.0, interpolation="cubic")
    assert REGISTRY["fuzzy"] is Fuzzy


def test_design_file_runs(capsys):
    status = main(["simulate", str(DESIGN), "--duration", "1", "--json"])
    captured = capsys.readouterr()
    assert status == 0, captured.err
    (scenario,) = json.loads(captured.out)["scenarios"]
    designs = {d["name"]: d for d in scenario["designs"]}
    assert set(designs) == {"passive", "fuzzy", "bound_mr"}
    for signal in ("body_displacement", "suspension_deflection", "body_acceleration", "tyre_deflection"):
        assert np.isfinite(designs["fuzzy"]["indices"][signal]["rms"])
    # the Shen damper's clairvoyant bound on the bump (issue 24): the fuzzy law gets its share of it, below 1
    assert 0.0 < designs["fuzzy"]["achieved_fraction"] < 1.0
    # the bump (0.5 .. 1.5 s at 5 m/s) is under way in the first second: the body moves
    assert designs["passive"]["indices"]["body_displacement"]["max"] > 0.02


def test_clipped_current_switches_between_the_damper_limits():
    from mrcontrol.study import load_study

    study = load_study(DESIGN).with_overrides(duration=1.5)
    response = study.run(study.scenarios["bump"], "fuzzy")
    current = response["command"]
    assert set(np.unique(current)) <= {0.0, 2.5}
    assert 0.05 < np.mean(current == 2.5) < 0.95
