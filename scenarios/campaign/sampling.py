"""Drawing a campaign's samples: sample i's seed and its draw of every distribution factor.

- random: sample i's draw of factor F comes from a generator seeded with (F's key, i) alone, so
  drawing samples 50..99 later gives the same first 50, and adding a factor changes no other
  factor's draws; sample i flies seed i.
- lhs: one scrambled Latin hypercube over all distribution factors (scipy.stats.qmc, seeded by
  the factor keys); sample i flies seed i.
- sobol: SALib's Saltelli design without second-order terms: N = samples base points, N (D + 2)
  samples for D dimensions, the distribution factors in file order and then the wind seed as
  the last dimension, named "seed" (uniform on [0, 1) mapped to an integer in [0, 2**31)), so the
  Sobol indices say whether the seed or a factor drives the spread.
- grid: no distribution factors; sample i flies seed i in every grid cell.

Every sample's values are drawn before `relative` is applied; grid levels are not in them
(grid_cells gives those). Common random numbers: every controller and every grid cell flies the
same sample i with the same seed and values.
"""

from __future__ import annotations

import hashlib
import itertools
import math
from dataclasses import dataclass

import numpy as np

from quadcosim.errors import InputError
from quadcosim.scenarios.campaign.spec import CampaignSpec, Factor

__all__ = ["Sample", "draw_samples", "grid_cells", "salib_problem", "sample_count"]

RANDOM_TAG = 0x53414D50  # "SAMP": keeps these draws apart from the wind's and the link's
SEED_DIMENSION = "seed"
SEED_RANGE = 2**31
"""A Sobol seed dimension u in [0, 1) flies the scenario seed floor(u * SEED_RANGE)."""
SALIB_DISTS = {"uniform": "unif", "normal": "norm", "loguniform": "logunif", "integers": "unif"}


@dataclass(frozen=True)
class Sample:
    """Sample `index` (0-based): the scenario seed it flies and each distribution factor's
    draw (before `relative` is applied), by factor key."""

    index: int
    seed: int
    values: dict[str, float]


def sample_count(spec: CampaignSpec) -> int:
    """Samples of one scenario x controller x grid cell: spec.samples, or N (D + 2) for sobol."""
    return spec.samples_per_cell


def grid_cells(spec: CampaignSpec) -> list[dict[str, float]]:
    """Every combination of the grid factors' levels (before `relative`), the first factor
    varying slowest; [{}] without grid factors."""
    factors = spec.grid_factors
    return [
        {f.key: level for f, level in zip(factors, levels, strict=True)}
        for levels in itertools.product(*(f.params for f in factors))
    ]


def draw_samples(spec: CampaignSpec, start: int = 0, stop: int | None = None) -> list[Sample]:
    """Samples start .. stop - 1 (stop default: sample_count(spec))."""
    total = sample_count(spec)
    stop = total if stop is None else stop
    if spec.sampling == "random":
        if not 0 <= start <= stop:
            raise InputError(f"samples {start}..{stop} are not a range of sample indices")
    elif not 0 <= start <= stop <= total:
        raise InputError(
            f"{spec.source}: samples {start}..{stop} are outside the {spec.sampling} design of "
            f"{total} samples (only random sampling can draw further samples)"
        )
    factors = spec.distribution_factors
    if spec.sampling in ("random", "grid"):
        return [
            Sample(i, i, {f.key: _random_draw(f, i) for f in factors}) for i in range(start, stop)
        ]
    if spec.sampling == "lhs":
        unit = _lhs_unit(spec)
        return [
            Sample(i, i, {f.key: _from_unit(f, unit[i, j]) for j, f in enumerate(factors)})
            for i in range(start, stop)
        ]
    design = _sobol_design(spec)
    samples = []
    for i in range(start, stop):
        row = design[i]
        values = {f.key: _salib_value(f, row[j]) for j, f in enumerate(factors)}
        seed = min(int(math.floor(row[-1] * SEED_RANGE)), SEED_RANGE - 1)
        samples.append(Sample(i, seed, values))
    return samples


def salib_problem(spec: CampaignSpec) -> dict | None:
    """The SALib problem the sobol samples were drawn from ({"num_vars", "names", "bounds",
    "dists"}: the distribution factors in file order, then "seed"); None for other sampling.

    integers [low, high] are drawn as unif [low, high + 1) and floored."""
    if spec.sampling != "sobol":
        return None
    factors = spec.distribution_factors
    bounds = [
        [f.params[0], f.params[1] + 1.0] if f.kind == "integers" else list(f.params)
        for f in factors
    ]
    return {
        "num_vars": len(factors) + 1,
        "names": [f.key for f in factors] + [SEED_DIMENSION],
        "bounds": bounds + [[0.0, 1.0]],
        "dists": [SALIB_DISTS[f.kind] for f in factors] + ["unif"],
    }


def _key_number(*parts: str) -> int:
    """A stable 64-bit number of some text (hash() changes from process to process)."""
    return int.from_bytes(hashlib.sha256("\0".join(parts).encode()).digest()[:8], "little")


def _design_seed(spec: CampaignSpec) -> int:
    keys = [f.key for f in spec.distribution_factors]
    return _key_number(spec.sampling, *keys)


def _random_draw(factor: Factor, index: int) -> float:
    rng = np.random.default_rng([RANDOM_TAG, _key_number(factor.key), index])
    if factor.kind == "normal":
        mean, std = factor.params
        return float(mean + std * rng.standard_normal())
    return _from_unit(factor, float(rng.random()))


def _from_unit(factor: Factor, u: float) -> float:
    """The factor's value at quantile u in [0, 1)."""
    low, high = factor.params
    if factor.kind == "uniform":
        return float(low + u * (high - low))
    if factor.kind == "loguniform":
        return float(math.exp(math.log(low) + u * (math.log(high) - math.log(low))))
    if factor.kind == "integers":
        return float(min(low + math.floor(u * (high - low + 1.0)), high))
    from scipy.special import ndtri  # normal: the inverse of its CDF

    return float(low + high * ndtri(u))


def _lhs_unit(spec: CampaignSpec) -> np.ndarray:
    dimensions = len(spec.distribution_factors)
    if dimensions == 0:
        return np.zeros((spec.samples, 0))
    from scipy.stats import qmc

    sampler = qmc.LatinHypercube(d=dimensions, scramble=True, rng=_design_seed(spec))
    return sampler.random(spec.samples)


def _sobol_design(spec: CampaignSpec) -> np.ndarray:
    from SALib.sample import sobol

    seed = _design_seed(spec) % 2**32
    return sobol.sample(
        salib_problem(spec), spec.samples, calc_second_order=False, scramble=True, seed=seed
    )


def _salib_value(factor: Factor, value: float) -> float:
    if factor.kind == "integers":
        return float(min(math.floor(value), factor.params[1]))
    return float(value)
