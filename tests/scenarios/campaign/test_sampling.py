"""Drawing samples: stable batches, stratified LHS, Saltelli's design with the seed, grid cells."""

import math
import subprocess
import sys

import numpy as np
import pytest

from quadcosim.errors import InputError
from quadcosim.scenarios.campaign.sampling import (
    SEED_RANGE,
    draw_samples,
    grid_cells,
    salib_problem,
    sample_count,
)
from quadcosim.scenarios.campaign.spec import campaign_from_toml


def spec_of(factors: str, samples: int = 8, sampling: str = "random"):
    return campaign_from_toml(
        f"""
[campaign]
scenarios = ["figure8"]
controllers = ["pid"]
samples = {samples}
sampling = "{sampling}"
[factors]
{factors}
""",
        "test.toml",
    )


MIXED = """
"plant.mass_scale" = { uniform = [0.8, 1.2] }
"plant.inertia_scale" = { normal = [1.0, 0.05] }
"plant.arm_length_m" = { loguniform = [0.2, 0.25] }
"link.delay_steps" = { integers = [0, 3] }
"""


def test_random_sample_i_depends_only_on_the_factors_and_i() -> None:
    spec = spec_of(MIXED, samples=20)
    first = draw_samples(spec)
    assert [s.index for s in first] == [s.seed for s in first] == list(range(20))
    assert draw_samples(spec, 0, 10) == first[:10]
    assert draw_samples(spec, 5, 15) == first[5:15]
    more = draw_samples(spec.with_samples(50))
    assert more[:20] == first
    assert draw_samples(spec, 20, 50) == more[20:]
    # another factor, or another range of this one, leaves the other factors' draws alone
    extra = spec_of(MIXED + '"link.loss" = { uniform = [0.0, 0.1] }', samples=20)
    for a, b in zip(draw_samples(extra), first, strict=True):
        assert {k: a.values[k] for k in b.values} == b.values


def test_random_draws_follow_their_distributions() -> None:
    spec = spec_of(MIXED, samples=4000)
    samples = draw_samples(spec)
    values = {key: np.array([s.values[key] for s in samples]) for key in samples[0].values}
    mass = values["plant.mass_scale"]
    assert 0.8 <= mass.min() and mass.max() < 1.2 and abs(mass.mean() - 1.0) < 0.01
    inertia = values["plant.inertia_scale"]
    assert abs(inertia.mean() - 1.0) < 0.005 and abs(inertia.std() - 0.05) < 0.005
    arm = values["plant.arm_length_m"]
    assert 0.2 <= arm.min() and arm.max() < 0.25
    assert abs(np.log(arm).mean() - np.log([0.2, 0.25]).mean()) < 0.002
    assert set(values["link.delay_steps"].tolist()) == {0.0, 1.0, 2.0, 3.0}


MISS_PROBABILITY = 1e-9
"""The chance a test on random draws may fail by bad luck alone."""


def integer_counts(samples, key: str, low: int, high: int) -> np.ndarray:
    """How many samples drew each integer low..high of `key`."""
    drawn = np.array([s.values[key] for s in samples], dtype=int)
    return np.bincount(drawn - low, minlength=high - low + 1)


def test_random_integers_cover_their_range_once_the_count_makes_a_miss_unlikely() -> None:
    """k equally likely integers, n independent draws: some integer is missed with probability
    at most k (1 - 1/k)^n, so n is the least count that makes that MISS_PROBABILITY."""
    low, high = 0, 2
    k = high - low + 1
    n = math.ceil(math.log(MISS_PROBABILITY / k) / math.log(1.0 - 1.0 / k))
    spec = spec_of(f'"link.delay_steps" = {{ integers = [{low}, {high}] }}', samples=n)
    counts = integer_counts(draw_samples(spec), "link.delay_steps", low, high)
    assert counts.sum() == n and np.all(counts > 0), (n, counts)


@pytest.mark.parametrize("n", range(3, 31))
def test_lhs_integers_fall_within_two_of_an_even_share(n: int) -> None:
    """LHS cuts [0, 1) into n strata, one sample each; integer j of k takes the strata in
    [j/k, (j+1)/k), n/k of them: all those inside it and at most one at either edge."""
    low, high = 0, 2
    spec = spec_of(f'"link.delay_steps" = {{ integers = [{low}, {high}] }}', n, sampling="lhs")
    counts = integer_counts(draw_samples(spec), "link.delay_steps", low, high)
    share = n / (high - low + 1)
    assert np.all(np.abs(counts - share) < 2.0), (n, counts)
    if n % (high - low + 1) == 0:  # the strata's edges are the integers' edges
        assert np.all(counts == share), (n, counts)


def test_the_smoke_campaign_flies_every_delay_of_its_range() -> None:
    """smoke.toml draws "link.delay_steps" from 0..2 with as many samples as integers: every
    delay once (random draws had flown 0 on all three)."""
    from quadcosim.scenarios.campaign.spec import load_campaign

    smoke = load_campaign("smoke")
    (factor,) = [f for f in smoke.distribution_factors if f.key == "link.delay_steps"]
    low, high = map(int, factor.params)
    counts = integer_counts(draw_samples(smoke), factor.key, low, high)
    assert smoke.samples % (high - low + 1) == 0
    assert counts.tolist() == [smoke.samples // (high - low + 1)] * (high - low + 1)


def test_random_draws_are_the_same_in_another_process() -> None:
    code = (
        "from quadcosim.scenarios.campaign.spec import load_campaign\n"
        "from quadcosim.scenarios.campaign.sampling import draw_samples\n"
        "print(repr([sorted(s.values.items()) for s in draw_samples(load_campaign('smoke'))]))"
    )
    from quadcosim.scenarios.campaign.spec import load_campaign

    here = repr([sorted(s.values.items()) for s in draw_samples(load_campaign("smoke"))])
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=True
    )
    assert done.stdout.strip() == here


def test_lhs_puts_one_sample_in_every_stratum_of_every_factor() -> None:
    n = 16
    spec = spec_of(MIXED, samples=n, sampling="lhs")
    samples = draw_samples(spec)
    assert draw_samples(spec) == samples and [s.seed for s in samples] == list(range(n))
    mass = np.array([s.values["plant.mass_scale"] for s in samples])
    assert sorted(np.floor((mass - 0.8) / 0.4 * n).astype(int).tolist()) == list(range(n))
    arm = np.log([s.values["plant.arm_length_m"] for s in samples])
    strata = np.floor((arm - np.log(0.2)) / (np.log(0.25) - np.log(0.2)) * n).astype(int)
    assert sorted(strata.tolist()) == list(range(n))
    assert draw_samples(spec, 3, 7) == samples[3:7]
    with pytest.raises(InputError, match="outside the lhs design"):
        draw_samples(spec, 0, n + 1)


def test_sobol_follows_saltellis_design_with_the_seed_as_last_dimension() -> None:
    n = 8
    spec = spec_of(MIXED, samples=n, sampling="sobol")
    problem = salib_problem(spec)
    keys = ["plant.mass_scale", "plant.inertia_scale", "plant.arm_length_m", "link.delay_steps"]
    assert problem == {
        "num_vars": 5,
        "names": [*keys, "seed"],
        "bounds": [[0.8, 1.2], [1.0, 0.05], [0.2, 0.25], [0.0, 4.0], [0.0, 1.0]],
        "dists": ["unif", "norm", "logunif", "unif", "unif"],
    }
    d = problem["num_vars"]
    assert sample_count(spec) == n * (d + 2) == spec.samples_per_cell
    samples = draw_samples(spec)
    assert len(samples) == n * (d + 2) and draw_samples(spec) == samples
    for s in samples:
        assert 0 <= s.seed < SEED_RANGE and isinstance(s.seed, int)
        assert s.values["link.delay_steps"] in (0.0, 1.0, 2.0, 3.0)
    columns = [*keys, "seed"]

    def row(s):
        return [s.values[k] for k in keys] + [s.seed]

    for base in range(n):  # block: A, AB_0 .. AB_{d-1}, B
        block = [row(s) for s in samples[base * (d + 2) : (base + 1) * (d + 2)]]
        a, b = block[0], block[-1]
        for j in range(d):
            expected = [b[c] if c == j else a[c] for c in range(len(columns))]
            assert block[1 + j] == expected
    assert salib_problem(spec_of(MIXED)) is None


def test_sobol_indices_from_the_design_find_the_factor_that_matters() -> None:
    from SALib.analyze import sobol

    spec = spec_of(MIXED, samples=256, sampling="sobol")
    samples = draw_samples(spec)
    y = np.array([s.values["plant.mass_scale"] ** 2 for s in samples])
    indices = sobol.analyze(salib_problem(spec), y, calc_second_order=False, seed=1)
    names = salib_problem(spec)["names"]
    total = dict(zip(names, indices["ST"], strict=True))
    assert total["plant.mass_scale"] > 0.9
    assert all(abs(total[k]) < 0.05 for k in names if k != "plant.mass_scale")


def test_sobol_without_factors_varies_the_seed_alone() -> None:
    spec = spec_of("", samples=4, sampling="sobol")
    samples = draw_samples(spec)
    assert len(samples) == 4 * 3 and all(s.values == {} for s in samples)
    assert len({s.seed for s in samples}) > 4


def test_grid_cells_cross_the_levels_first_factor_slowest() -> None:
    spec = spec_of(
        '"link.delay_steps" = { values = [0, 2] }\n'
        '"plant.mass_scale" = { values = [1.0, 1.1, 1.2] }',
        samples=3,
        sampling="grid",
    )
    assert grid_cells(spec) == [
        {"link.delay_steps": d, "plant.mass_scale": m} for d in (0.0, 2.0) for m in (1.0, 1.1, 1.2)
    ]
    assert draw_samples(spec) == draw_samples(spec_of("", samples=3, sampling="grid"))
    assert [(s.index, s.seed, s.values) for s in draw_samples(spec)] == [
        (i, i, {}) for i in range(3)
    ]
    assert grid_cells(spec_of(MIXED)) == [{}]
