"""The scikit-fuzzy Mamdani system: structure, alpha regimes, gain-increment signs, input checks."""

import dataclasses
import math

import numpy as np
import pytest

from quadcosim.controller import fuzzy
from quadcosim.controller.fuzzy import (
    INPUT_LABELS,
    OUTPUT_LABELS,
    SET_NAMES,
    FuzzyConfig,
    FuzzyGains,
    evaluate_reference,
    rule_count,
)


@pytest.fixture(scope="module")
def config():
    return FuzzyConfig()


def _large_error_points(rng, n, growing_only=False):
    """|e_n| >= 0.8, any edot_n (or only edot_n with |e| growing: sign(e) * edot_n >= 0)."""
    grid_e, grid_edot = np.meshgrid([-1.0, -0.9, -0.8, 0.8, 0.9, 1.0], np.linspace(-1, 1, 11))
    sign = rng.choice([-1.0, 1.0], n)
    e = np.concatenate([grid_e.ravel(), sign * rng.uniform(0.8, 1.0, n)])
    edot = np.concatenate([grid_edot.ravel(), rng.uniform(-1.0, 1.0, n)])
    if growing_only:
        edot = np.abs(edot) * np.sign(e)
    return e, edot


def _small_steady_points(rng, n):
    """|e_n| <= 0.05 and |edot_n| <= 0.05."""
    grid_e, grid_edot = np.meshgrid(np.linspace(-0.05, 0.05, 5), np.linspace(-0.05, 0.05, 5))
    e = np.concatenate([grid_e.ravel(), rng.uniform(-0.05, 0.05, n)])
    edot = np.concatenate([grid_edot.ravel(), rng.uniform(-0.05, 0.05, n)])
    return e, edot


def _point_sets() -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """The inputs (e_n, edot_n) the tests below hold the reference to, by name."""
    plus = np.random.default_rng(5).uniform(-1.0, 1.0, (2, 40))
    norm = np.linspace(0.0, 1.0, 21)
    return {
        "large error": _large_error_points(np.random.default_rng(1), 60),
        "small steady error": _small_steady_points(np.random.default_rng(2), 40),
        "error norm": (norm, np.zeros_like(norm)),
        "growing": (np.array([0.2, 0.5]), np.array([0.6, 0.6])),
        "shrinking": (np.array([0.2, 0.5]), np.array([-0.6, -0.6])),
        "large growing error": _large_error_points(np.random.default_rng(3), 40, growing_only=True),
        "small steady error again": _small_steady_points(np.random.default_rng(4), 20),
        "closing": (np.array([0.3, -0.3]), np.array([-1.0, 1.0])),
        "crossing": (np.array([0.0, 0.0]), np.array([-0.9, 0.9])),
        "plus": (plus[0], plus[1]),
        "minus": (-plus[0], -plus[1]),
        "anywhere": tuple(np.random.default_rng(6).uniform(-1.0, 1.0, (2, 150))),
    }


@pytest.fixture(scope="module")
def reference(system, reference_at_sets) -> dict[str, FuzzyGains]:
    """evaluate_reference at each of _point_sets, by name, in one call (reference_at_sets);
    evaluate_reference itself (shapes, scalars, clipping, NaN) is tested by calls of its own
    below."""
    return reference_at_sets(system, _point_sets())


def test_exactly_49_rules_one_per_input_pair_setting_all_outputs(system):
    assert rule_count(system) == 49
    pairs = set()
    for rule in system.rules:
        pairs.add(tuple(sorted(term.full_label for term in rule.antecedent_terms)))
        assert sorted(c.term.parent.label for c in rule.consequent) == sorted(OUTPUT_LABELS)
    expected = {tuple(sorted((f"e[{a}]", f"edot[{b}]"))) for a in SET_NAMES for b in SET_NAMES}
    assert pairs == expected


def test_every_variable_has_the_seven_named_sets(system):
    variables = list(system.antecedents) + list(system.consequents)
    assert sorted(v.label for v in variables) == sorted(INPUT_LABELS + OUTPUT_LABELS)
    for variable in variables:
        assert tuple(variable.terms) == SET_NAMES, variable.label


def test_alpha_is_070_to_080_at_large_error(reference):
    alpha = reference["large error"].alpha
    assert alpha.min() >= 0.70
    assert alpha.max() <= 0.80


def test_alpha_is_030_to_040_at_small_steady_error(reference):
    alpha = reference["small steady error"].alpha
    assert alpha.min() >= 0.30
    assert alpha.max() <= 0.40


def test_alpha_of_the_error_norm_rises_with_the_error_and_with_its_growth(reference):
    alpha = reference["error norm"].alpha  # norm 0 ... 1, rate 0
    assert np.all(np.diff(alpha) >= 0.0)
    assert alpha[-1] - alpha[0] > 0.4
    growing, shrinking = reference["growing"].alpha, reference["shrinking"].alpha
    assert np.all(growing > shrinking)


def test_gain_increments_at_large_error_raise_kp_lower_ki_and_kd(reference):
    gains = reference["large growing error"]
    assert gains.delta_kp.min() > 0.0
    assert gains.delta_ki.max() < 0.0
    assert gains.delta_kd.max() < 0.0


def test_gain_increments_at_small_steady_error_raise_ki_and_keep_kp_kd_near_baseline(reference):
    gains = reference["small steady error again"]
    assert gains.delta_ki.min() > 0.0
    assert np.abs(gains.delta_kp).max() < 0.05 * 3.0
    assert np.abs(gains.delta_kd).max() < 0.05 * 1.4


def test_fast_closing_small_error_lowers_kp_and_fast_zero_crossing_raises_kd(reference):
    closing = reference["closing"]  # e 0.3, -0.3; edot -1, 1
    assert np.all(closing.delta_kp < 0.0)
    crossing = reference["crossing"]  # e 0, 0; edot -0.9, 0.9
    assert np.all(crossing.delta_kd > 0.0)


def test_surfaces_are_point_symmetric_so_they_depend_on_abs_error(reference):
    plus, minus = reference["plus"], reference["minus"]  # at (e, edot) and (-e, -edot)
    for label in OUTPUT_LABELS:
        np.testing.assert_allclose(getattr(plus, label), getattr(minus, label), atol=1e-9)


def test_outputs_stay_in_the_reachable_part_of_their_universe(reference, config):
    gains = reference["anywhere"]
    for label in OUTPUT_LABELS:
        low, high = config.output_range(label)
        margin = (high - low) / 18  # an edge set's centroid sits a third of a set width inside
        values = getattr(gains, label)
        assert values.min() >= low + margin - 1e-9, label
        assert values.max() <= high - margin + 1e-9, label


def test_evaluate_reference_shapes_and_scalars(config, system, monkeypatch):
    built = []  # a config is accepted too, and built into the system the fixture built from it
    monkeypatch.setattr(fuzzy, "build_control_system", lambda c: built.append(c) or system)
    scalar = evaluate_reference(config, 0.4, -0.2)
    assert built == [config]
    assert all(type(value) is float for value in scalar)
    grid = evaluate_reference(system, np.zeros((2, 3)), np.linspace(-1.0, 1.0, 3))
    assert all(np.shape(value) == (2, 3) for value in grid)
    as_array = evaluate_reference(system, np.array([0.4]), np.array([-0.2]))
    assert scalar == pytest.approx([float(value[0]) for value in as_array], abs=1e-12)


def test_out_of_range_inputs_are_clipped(system):
    outside = evaluate_reference(system, [3.0, -2.0, math.inf], [-5.0, 0.5, 0.0])
    edge = evaluate_reference(system, [1.0, -1.0, 1.0], [-1.0, 0.5, 0.0])
    for label in OUTPUT_LABELS:
        np.testing.assert_allclose(getattr(outside, label), getattr(edge, label), atol=1e-12)


@pytest.mark.parametrize(
    ("e_n", "edot_n", "name"),
    [
        (math.nan, 0.0, "e_n"),
        (0.0, math.nan, "edot_n"),
        ([0.1, math.nan], [0.0, 0.0], "e_n"),
    ],
)
def test_nan_input_raises_naming_it(system, e_n, edot_n, name):
    with pytest.raises(ValueError, match=rf"\b{name}\b"):
        evaluate_reference(system, e_n, edot_n)


def test_normalise_scales_and_clips(config):
    assert config.normalise(0.15, -0.5) == pytest.approx((0.5, -0.5))
    assert config.normalise(-1.0, 3.0) == (-1.0, 1.0)
    with pytest.raises(ValueError, match="error_rate_m_s"):
        config.normalise(0.1, math.nan)


def _with_rule(table, i, j, name):
    rows = [list(row) for row in table]
    rows[i][j] = name
    return tuple(tuple(row) for row in rows)


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"error_scale_m": 0.0}, "error_scale_m"),
        ({"error_rate_scale_m_s": math.nan}, "error_rate_scale_m_s"),
        ({"delta_kp_range": (1.0, -1.0)}, "delta_kp_range"),
        ({"alpha_range": (0.3, math.inf)}, "alpha_range"),
        ({"delta_kd_range": (-0.7, 0.0, 0.7)}, "delta_kd_range"),
        ({"universe_points": 300}, "universe_points"),
        ({"table_cells_per_interval": 5}, "table_cells_per_interval"),
        ({"table_grading": 0.0}, "table_grading"),
        ({"delta_ki_rules": FuzzyConfig().delta_ki_rules[:6]}, r"delta_ki_rules must be 7x7"),
        (
            {"alpha_rules": _with_rule(FuzzyConfig().alpha_rules, 0, 1, "XX")},
            r"alpha_rules\[0\]\[1\] = 'XX'",
        ),
        (
            {"alpha_rules": _with_rule(FuzzyConfig().alpha_rules, 3, 3, "NM")},
            r"alpha_rules uses no rule for set\(s\) \['NB'\]",
        ),
    ],
)
def test_config_rejects_bad_values_naming_the_field(changes, message):
    with pytest.raises(ValueError, match=message):
        dataclasses.replace(FuzzyConfig(), **changes)


def test_config_stores_list_rule_tables_as_tuples_with_the_same_cache_identity():
    as_lists = FuzzyConfig(
        alpha_rules=[list(row) for row in FuzzyConfig().alpha_rules], alpha_range=[0.30, 0.80]
    )
    assert as_lists == FuzzyConfig()
    assert hash(as_lists) == hash(FuzzyConfig())


def test_config_rejects_unknown_options():
    with pytest.raises(TypeError, match="error_scale"):
        FuzzyConfig(error_scale=0.3)
