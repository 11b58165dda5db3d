"""The fuzzy lookup table: agreement with scikit-fuzzy, clipping, input checks, the disk cache."""

import dataclasses
import math

import numpy as np
import pytest

from quadcosim.cache import CACHE_ENV_VAR, is_intact, write_checksum
from quadcosim.controller import fuzzy_table, mamdani
from quadcosim.controller.fuzzy import (
    OUTPUT_LABELS,
    FuzzyConfig,
    FuzzyGains,
    evaluate_reference,
    set_feet,
)
from quadcosim.controller.fuzzy_table import FuzzyTable, cache_path, grid_nodes

SMALL = FuzzyConfig(universe_points=61, table_cells_per_interval=2)
"""A coarse grid that builds in a fraction of a second, for the cache tests."""


@pytest.fixture(scope="module")
def cache_folder(tmp_path_factory):
    return tmp_path_factory.mktemp("fuzzy_cache")


@pytest.fixture(scope="module")
def table(cache_folder):
    return FuzzyTable.load_or_build(FuzzyConfig(), cache_dir=cache_folder)


@pytest.fixture(scope="module")
def small_table():
    return FuzzyTable.build(SMALL)


@pytest.fixture(scope="module")
def small_cache_bytes(small_table, tmp_path_factory):
    """A valid cache file of SMALL, as bytes."""
    path = cache_path(SMALL, tmp_path_factory.mktemp("small_cache"))
    small_table.save(path)
    return path.read_bytes()


def _point_sets() -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """The inputs (e_n, edot_n) the tests below hold the table and mamdani.evaluate to, by name."""
    random = np.random.default_rng(2024).uniform(-1.0, 1.0, (2, 500))
    rng = np.random.default_rng(7)
    near = np.clip(rng.choice(np.arange(-3, 4) / 3.0, 150) + rng.uniform(-0.03, 0.03, 150), -1, 1)
    anywhere = rng.uniform(-1.0, 1.0, 150)
    rng = np.random.default_rng(11)
    peaks = np.clip(rng.choice(np.arange(-3, 4) / 3.0, 100) + rng.normal(0, 1e-3, 100), -1, 1)
    beyond_e = np.concatenate([rng.uniform(-1.2, 1.2, 200), peaks, [0.0, 1.0, -1.0]])
    beyond_edot = np.concatenate([rng.uniform(-1.2, 1.2, 200), rng.permutation(peaks), [0, 1, 1]])
    return {
        "random": (random[0], random[1]),
        "next to peaks": (np.concatenate([near, anywhere]), np.concatenate([anywhere, near])),
        "beyond and next to peaks": (beyond_e, beyond_edot),
    }


@pytest.fixture(scope="module")
def reference(system, reference_at_sets) -> dict[str, tuple[np.ndarray, np.ndarray, FuzzyGains]]:
    """name -> (e_n, edot_n, scikit-fuzzy's values there) for each of _point_sets, in one
    compute (reference_at_sets)."""
    sets = _point_sets()
    gains = reference_at_sets(system, sets)
    return {name: (e_n, edot_n, gains[name]) for name, (e_n, edot_n) in sets.items()}


def _assert_within_one_percent_of_span(table, e_n, edot_n, want):
    got = table.lookup_many(e_n, edot_n)
    for label in OUTPUT_LABELS:
        low, high = table.config.output_range(label)
        error = np.abs(getattr(got, label) - getattr(want, label)).max()
        assert error <= 0.01 * (high - low), f"{label}: {error:.4g}"


def test_table_matches_skfuzzy_at_500_random_points(table, reference):
    _assert_within_one_percent_of_span(table, *reference["random"])


def test_table_matches_skfuzzy_next_to_set_peaks_where_the_surface_bends_most(table, reference):
    """Half the points within 0.03 of a set peak (e_n, then edot_n), the other input anywhere."""
    _assert_within_one_percent_of_span(table, *reference["next to peaks"])


SMALL_SHIFTED = FuzzyConfig(
    universe_points=37,
    table_cells_per_interval=4,
    delta_kp_range=(-2.0, 1.0),
    alpha_range=(0.1, 0.95),
    table_grading=0.2,
)
"""Another small grid, lopsided output ranges: set peaks and feet off the universe's samples."""


@pytest.mark.parametrize("config", [SMALL, SMALL_SHIFTED], ids=["small", "shifted"])
def test_numpy_build_equals_skfuzzy_at_every_grid_node_bit_for_bit(config):
    """mamdani.evaluate does scikit-fuzzy's operations in scikit-fuzzy's order, so the two agree
    exactly (tolerance 0), not merely to rounding."""
    nodes = grid_nodes(config)
    e, edot = np.meshgrid(nodes, nodes, indexing="ij")
    want = np.stack(evaluate_reference(config, e, edot))
    np.testing.assert_array_equal(FuzzyTable.build(config).values, want)


def test_numpy_evaluation_equals_skfuzzy_at_random_points_and_next_to_peaks(reference):
    """Inputs beyond [-1, 1] (clipped), within 1e-3 of a set peak, and at 0 and +-1."""
    e_n, edot_n, want = reference["beyond and next to peaks"]
    got = mamdani.evaluate(FuzzyConfig(), e_n, edot_n)
    for label in OUTPUT_LABELS:
        np.testing.assert_array_equal(getattr(got, label), getattr(want, label), err_msg=label)


def test_sampled_sets_equal_skfuzzy_trimf():
    from skfuzzy import trimf

    for low, high in [(-1.0, 1.0), (0.3, 0.8), (-0.4, 0.4)]:
        universe, sets = mamdani.sampled_sets(low, high, 301)
        for sampled, feet in zip(sets, set_feet(low, high), strict=True):
            np.testing.assert_array_equal(sampled.membership, trimf(universe, list(feet)))


def test_numpy_evaluation_keeps_the_shape_and_rejects_nan():
    values = mamdani.evaluate(SMALL, np.zeros((2, 3)), np.linspace(-1.0, 1.0, 3))
    assert all(np.shape(value) == (2, 3) for value in values)
    with pytest.raises(ValueError, match=r"\bedot_n\b"):
        mamdani.evaluate(SMALL, [0.0, 0.1], [0.0, math.nan])


def test_lookup_step_equals_the_per_axis_and_norm_lookups(table):
    rng = np.random.default_rng(12)
    for _ in range(200):
        error, rate = rng.normal(0.0, 0.3, 3).tolist(), rng.normal(0.0, 0.8, 3).tolist()
        norm = math.sqrt(sum(v * v for v in error))
        step = table.lookup_step(error, rate, norm)
        for axis in range(3):
            gains = table.lookup_error(error[axis], rate[axis])
            assert step.delta_kp[axis] == gains.delta_kp
            assert step.delta_ki[axis] == gains.delta_ki
            assert step.delta_kd[axis] == gains.delta_kd
        norm_rate = sum(e * r for e, r in zip(error, rate, strict=True)) / norm
        assert step.alpha == table.lookup_error(norm, norm_rate).alpha
    assert table.lookup_step([0.0] * 3, [0.2, 0.0, 0.0], 0.0).alpha == table.lookup(0, 0).alpha
    assert math.isnan(table.lookup_step([0.1] * 3, [0.0] * 3).alpha)  # alpha not asked for
    with pytest.raises(ValueError, match=r"\be_n\b"):
        table.lookup_step([0.0, math.nan, 0.0], [0.0] * 3)


def triangle_coefficients(values: np.ndarray, anti: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per cell and output (a, b, c) of value = a + b*fe + c*fd on the cell's two triangles.

    fe, fd in [0, 1] locate the point in the cell. Main-diagonal split: first triangle fe >= fd.
    Anti-diagonal split: first triangle fe + fd <= 1. Shapes (4, cells, cells, 3) each. The
    whole grid at once, the reference FuzzyTable._cell is held to (the same operations).
    """
    v00, v10 = values[:, :-1, :-1], values[:, 1:, :-1]
    v01, v11 = values[:, :-1, 1:], values[:, 1:, 1:]
    main_first = np.stack([v00, v10 - v00, v11 - v10], axis=-1)
    main_second = np.stack([v00, v11 - v01, v01 - v00], axis=-1)
    anti_first = np.stack([v00, v10 - v00, v01 - v00], axis=-1)
    anti_second = np.stack([v10 + v01 - v11, v11 - v01, v11 - v10], axis=-1)
    flag = anti[None, :, :, None]
    return np.where(flag, anti_first, main_first), np.where(flag, anti_second, main_second)


def test_every_cell_made_on_look_up_equals_the_vectorised_coefficients_bit_for_bit(table):
    """A cell's interpolation coefficients, made on its first look-up, are those of the whole
    grid computed at once (numpy), for both diagonal splits; a changed node value changes them."""
    fresh = FuzzyTable(table.config, table.values)
    first, second = triangle_coefficients(fresh.values, fresh._anti)
    cells = fresh._n_cells
    for i in range(cells):
        for j in range(cells):
            anti, got_first, got_second = fresh._cell(i, j)
            assert anti == bool(fresh._anti[i, j])
            assert got_first == tuple(first[:, i, j, :].ravel().tolist())
            assert got_second == tuple(second[:, i, j, :].ravel().tolist())
    assert fresh._anti.any() and not fresh._anti.all()  # both splits were compared
    changed = table.values.copy()
    changed[2, 5, 7] += 1e-9
    assert FuzzyTable(table.config, changed)._cell(5, 7)[1] != fresh._cell(5, 7)[1]


def test_scalar_lookup_equals_vectorised_lookup_and_returns_floats(table):
    e_n, edot_n = np.random.default_rng(8).uniform(-1.2, 1.2, (2, 300))
    many = np.array(table.lookup_many(e_n, edot_n))
    scalar = np.array([table.lookup(float(a), float(b)) for a, b in zip(e_n, edot_n, strict=True)])
    np.testing.assert_allclose(scalar.T, many, rtol=0.0, atol=1e-12)
    assert all(type(value) is float for value in table.lookup(0.3, -0.7))


def test_table_is_exact_at_its_nodes(table):
    e, edot = np.meshgrid(table.nodes, table.nodes, indexing="ij")
    np.testing.assert_allclose(np.array(table.lookup_many(e, edot)), table.values, atol=1e-12)
    for i, j in [(0, 0), (5, 40), (36, 36), (72, 1), (17, 55)]:
        got = table.lookup(float(table.nodes[i]), float(table.nodes[j]))
        np.testing.assert_allclose(got, table.values[:, i, j], atol=1e-12)


def test_grid_nodes_contain_the_set_peaks_and_cluster_toward_them():
    nodes = grid_nodes(FuzzyConfig())
    assert len(nodes) == 6 * FuzzyConfig().table_cells_per_interval + 1
    assert np.all(np.diff(nodes) > 0.0)
    for peak in np.arange(-3, 4) / 3.0:
        assert np.min(np.abs(nodes - peak)) < 1e-12
    widths = np.diff(nodes)
    assert widths[0] < 0.5 * widths.mean() < widths[len(widths) // 12]


def test_out_of_range_inputs_are_clipped(table):
    assert table.lookup(5.0, -7.0) == table.lookup(1.0, -1.0)
    assert table.lookup(-math.inf, math.inf) == table.lookup(-1.0, 1.0)
    outside = np.array(table.lookup_many([5.0, -3.0], [0.2, -9.0]))
    np.testing.assert_array_equal(outside, np.array(table.lookup_many([1.0, -1.0], [0.2, -1.0])))


@pytest.mark.parametrize(
    ("e_n", "edot_n", "name"), [(math.nan, 0.0, "e_n"), (0.0, math.nan, "edot_n")]
)
def test_nan_input_raises_naming_it(table, e_n, edot_n, name):
    with pytest.raises(ValueError, match=rf"\b{name}\b"):
        table.lookup(e_n, edot_n)
    with pytest.raises(ValueError, match=rf"\b{name}\b"):
        table.lookup_many(np.array([0.0, e_n]), np.array([0.0, edot_n]))


def _no_build(*args, **kwargs):
    raise AssertionError("the table was built")


def test_second_load_reads_the_cache_file_without_rebuilding(table, cache_folder, monkeypatch):
    path = cache_path(FuzzyConfig(), cache_folder)
    assert table.source == "built"
    assert path.is_file()
    written_ns = path.stat().st_mtime_ns
    monkeypatch.setattr(fuzzy_table, "evaluate", _no_build)
    again = FuzzyTable.load_or_build(FuzzyConfig(), cache_dir=cache_folder)
    assert again.source == "cache"
    assert path.stat().st_mtime_ns == written_ns
    np.testing.assert_array_equal(again.values, table.values)
    assert again.lookup(0.37, -0.61) == table.lookup(0.37, -0.61)


def _with_rule(table, i, j, name):
    rows = [list(row) for row in table]
    rows[i][j] = name
    return tuple(tuple(row) for row in rows)


def test_any_change_to_the_config_gives_another_cache_file(tmp_path):
    base = cache_path(FuzzyConfig(), tmp_path)
    assert cache_path(FuzzyConfig(), tmp_path) == base
    changed = [
        dataclasses.replace(
            FuzzyConfig(), delta_kp_rules=_with_rule(FuzzyConfig().delta_kp_rules, 3, 3, "PS")
        ),
        dataclasses.replace(
            FuzzyConfig(), alpha_rules=_with_rule(FuzzyConfig().alpha_rules, 0, 0, "PM")
        ),
        dataclasses.replace(FuzzyConfig(), table_grading=0.1),
        dataclasses.replace(FuzzyConfig(), error_scale_m=0.25),
    ]
    names = {cache_path(config, tmp_path).name for config in changed}
    assert len(names) == len(changed)
    assert base.name not in names


def test_a_changed_rule_is_built_not_read_from_the_old_file(tmp_path, small_cache_bytes):
    _cache_entry(cache_path(SMALL, tmp_path), small_cache_bytes)
    assert FuzzyTable.load_or_build(SMALL, cache_dir=tmp_path).source == "cache"
    kp_rules = _with_rule(SMALL.delta_kp_rules, 3, 3, "PB")
    table = FuzzyTable.load_or_build(
        dataclasses.replace(SMALL, delta_kp_rules=kp_rules), cache_dir=tmp_path
    )
    assert table.source == "built"
    assert table.lookup(0.0, 0.0).delta_kp > 0.5
    assert len(list(tmp_path.glob("fuzzy_table_*.npz"))) == 2


@pytest.mark.parametrize("damage", ["empty", "garbage", "truncated", "other_config"])
def test_a_corrupt_cache_file_is_rebuilt(tmp_path, small_table, small_cache_bytes, damage):
    path = cache_path(SMALL, tmp_path)
    if damage == "other_config":  # a valid file, but its stored key is another config's
        other = dataclasses.replace(SMALL, error_scale_m=0.5)
        FuzzyTable(other, small_table.values).save(path)
    else:
        path.write_bytes(
            {
                "empty": b"",
                "garbage": b"this is not an npz file",
                "truncated": small_cache_bytes[: len(small_cache_bytes) // 2],
            }[damage]
        )
    table = FuzzyTable.load_or_build(SMALL, cache_dir=tmp_path)
    assert table.source == "built"
    np.testing.assert_array_equal(table.values, small_table.values)
    reread = FuzzyTable.load_or_build(SMALL, cache_dir=tmp_path)
    assert reread.source == "cache"
    np.testing.assert_array_equal(reread.values, small_table.values)


def test_cache_folder_follows_the_environment_variable(tmp_path, monkeypatch, small_cache_bytes):
    monkeypatch.setenv(CACHE_ENV_VAR, str(tmp_path))
    assert cache_path(SMALL).parent == tmp_path
    _cache_entry(tmp_path / cache_path(SMALL).name, small_cache_bytes)
    assert FuzzyTable.load_or_build(SMALL).source == "cache"


def test_an_entry_changed_after_its_checksum_is_rebuilt(tmp_path, small_cache_bytes):
    """A loadable file whose bytes are not those cached (e.g. one value flipped on disk)."""
    path = cache_path(SMALL, tmp_path)
    _cache_entry(path, small_cache_bytes)
    good = FuzzyTable.load(path, SMALL).values
    values = good.copy()
    values[0, 0, 0] += 1.0
    FuzzyTable(SMALL, values).save(path)  # valid npz, right key, wrong content
    table = FuzzyTable.load_or_build(SMALL, cache_dir=tmp_path)
    assert table.source == "built"
    np.testing.assert_array_equal(table.values, good)
    assert is_intact(path)


def _cache_entry(path, data: bytes) -> None:
    """A cache entry as load_or_build leaves one: the bytes and their checksum."""
    path.write_bytes(data)
    write_checksum(path)


@pytest.mark.parametrize("values", [np.zeros((4, 5, 5)), np.full((4, 13, 13), math.nan)])
def test_table_rejects_values_of_the_wrong_shape_or_not_finite(values):
    with pytest.raises(ValueError, match="FuzzyTable values"):
        FuzzyTable(SMALL, values)
