"""Dryden turbulence: RMS and correlation of long seeded runs, dt independence, determinism."""

import math

import numpy as np
import pytest

from quadcosim.scenarios.spec import dryden
from quadcosim.scenarios.spec.dryden import (
    DrydenForce,
    DrydenSpec,
    low_altitude_scale_lengths_m,
    shaping_filter,
)

M_PER_FT = 0.3048
SHORT_SPEC = DrydenSpec(std_n=0.5, airspeed_m_s=2.0, scale_length_m=(1.0, 1.0, 1.0))  # T = 0.5 s
RUN_S = 4000.0
RMS_TOLERANCE = 0.03
CORRELATION_TOLERANCE = 0.04


def longitudinal_correlation(lag_over_t: float) -> float:
    """MIL-F-8785C longitudinal autocorrelation R_u(τ)/σ² = exp(−τ/T)."""
    return math.exp(-lag_over_t)


def transverse_correlation(lag_over_t: float) -> float:
    """MIL-F-8785C lateral/vertical autocorrelation R(τ)/σ² = (1 − τ/(2T))·exp(−τ/T)."""
    return (1.0 - lag_over_t / 2.0) * math.exp(-lag_over_t)


def normalised_autocorrelation(signal: np.ndarray, lag: int) -> np.ndarray:
    return np.mean(signal[:-lag] * signal[lag:], axis=0) / np.mean(signal**2, axis=0)


@pytest.fixture(scope="module", params=[0.01, 0.05])
def long_run(request: pytest.FixtureRequest) -> tuple[float, np.ndarray]:
    dt = request.param
    return dt, DrydenForce(SHORT_SPEC, dt, seed=11).sequence(round(RUN_S / dt))


def test_output_rms_is_the_requested_std_for_each_dt(long_run: tuple) -> None:
    _, forces = long_run
    rms = np.sqrt(np.mean(forces**2, axis=0))
    np.testing.assert_allclose(rms, 0.5, rtol=RMS_TOLERANCE)
    np.testing.assert_allclose(np.mean(forces, axis=0), 0.0, atol=0.03)


@pytest.mark.parametrize("lag_over_t", [0.5, 1.0, 2.0])
def test_autocorrelation_matches_the_dryden_forms_for_each_dt(
    long_run: tuple, lag_over_t: float
) -> None:
    dt, forces = long_run
    time_constant_s = SHORT_SPEC.time_constant_s[0]
    lag = round(lag_over_t * time_constant_s / dt)
    measured = normalised_autocorrelation(forces, lag)
    expected = [longitudinal_correlation(lag_over_t)] + [transverse_correlation(lag_over_t)] * 2
    np.testing.assert_allclose(measured, expected, rtol=0, atol=CORRELATION_TOLERANCE)


def test_default_spec_statistics_with_its_long_correlation_times() -> None:
    spec = DrydenSpec()
    dt = 0.05
    forces = DrydenForce(spec, dt, seed=3).sequence(200_000)  # 10,000 s
    np.testing.assert_allclose(np.sqrt(np.mean(forces**2, axis=0)), 0.5, rtol=0.05)
    for axis, form in enumerate(
        (longitudinal_correlation, transverse_correlation, transverse_correlation)
    ):
        lag = round(spec.time_constant_s[axis] / dt)
        measured = normalised_autocorrelation(forces[:, axis], lag)
        assert measured == pytest.approx(form(1.0), abs=0.06)


def test_per_axis_std_and_a_silent_axis() -> None:
    forces = DrydenForce(
        DrydenSpec(std_n=(0.2, 0.0, 1.0), scale_length_m=(1.0, 1.0, 1.0)), 0.01, seed=5
    ).sequence(200_000)
    np.testing.assert_allclose(
        np.sqrt(np.mean(forces**2, axis=0)), [0.2, 0.0, 1.0], rtol=RMS_TOLERANCE, atol=0.0
    )
    assert not np.any(forces[:, 1])


def test_same_seed_same_sequence_other_seed_other_sequence() -> None:
    first = DrydenForce(DrydenSpec(), 0.01, seed=42).sequence(3000)
    again = DrydenForce(DrydenSpec(), 0.01, seed=42).sequence(3000)
    other = DrydenForce(DrydenSpec(), 0.01, seed=43).sequence(3000)
    tuple_seed = DrydenForce(DrydenSpec(), 0.01, seed=(42, 1)).sequence(3000)
    np.testing.assert_array_equal(first, again)
    assert not np.allclose(first, other)
    assert not np.allclose(first, tuple_seed)


def test_lazy_calls_precomputation_and_block_size_give_the_same_values(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    dt, steps = 0.01, 20_000
    bulk = DrydenForce(DrydenSpec(), dt, seed=9, precompute_steps=steps).sequence(steps)
    lazy = DrydenForce(DrydenSpec(), dt, seed=9)
    by_call = np.array([lazy.force_n(k * dt, np.zeros(3)) for k in range(steps)])
    monkeypatch.setattr(dryden, "BLOCK_STEPS", 777)
    small_blocks = DrydenForce(DrydenSpec(), dt, seed=9).sequence(steps)
    np.testing.assert_array_equal(by_call, bulk)
    np.testing.assert_allclose(small_blocks, bulk, rtol=0, atol=1e-12)


def test_force_is_held_over_each_step() -> None:
    model = DrydenForce(DrydenSpec(), 0.01, seed=1)
    samples = model.sequence(10)
    for k in range(9):
        for fraction in (0.0, 0.3, 0.999):
            t = (k + fraction) * 0.01
            np.testing.assert_array_equal(model.force_n(t, np.zeros(3)), samples[k])
    with pytest.raises(ValueError, match="t_s"):
        model.force_n(-0.01, np.zeros(3))


def test_filters_are_the_mil_f_8785c_transfer_functions() -> None:
    from scipy.signal import ss2tf  # here, as lfilter below: scipy.signal costs collection ~0.07 s

    t = 0.7
    num, den = ss2tf(*shaping_filter(1, t), np.zeros((1, 1)))
    np.testing.assert_allclose(num[0][-1] / den[-1], 1.0)  # DC gain 1, pole at −1/T
    np.testing.assert_allclose(den / den[0], [1.0, 1.0 / t])
    num, den = ss2tf(*shaping_filter(2, t), np.zeros((1, 1)))
    # (1 + √3 T s)/(1 + T s)² = (√3/T · s + 1/T²)/(s² + 2/T · s + 1/T²)
    np.testing.assert_allclose(den / den[0], [1.0, 2.0 / t, 1.0 / t**2])
    np.testing.assert_allclose(num[0][-2:] / den[0], [math.sqrt(3.0) / t, 1.0 / t**2])


def test_low_altitude_scale_lengths() -> None:
    along, across, vertical = low_altitude_scale_lengths_m(1.0)
    h_ft = 1.0 / M_PER_FT
    assert vertical == 1.0 and along == across
    assert along == pytest.approx(7.844, abs=1e-3)
    assert along == pytest.approx(h_ft / (0.177 + 0.000823 * h_ft) ** 1.2 * M_PER_FT)
    # At the model's 1000 ft ceiling the horizontal scale equals the altitude.
    top = low_altitude_scale_lengths_m(999.999 * M_PER_FT)
    assert top[0] == pytest.approx(1000.0 * M_PER_FT, rel=1e-5)
    for bad in (0.0, -1.0, 400.0, math.nan):
        with pytest.raises(ValueError, match="altitude_m"):
            low_altitude_scale_lengths_m(bad)


@pytest.mark.parametrize(
    ("kwargs", "key"),
    [
        ({"std_n": -0.5}, "std_n"),
        ({"std_n": (0.5, -0.1, 0.5)}, "std_n"),
        ({"std_n": (1, 2)}, "std_n"),
        ({"airspeed_m_s": 0.0}, "airspeed_m_s"),
        ({"scale_length_m": (1.0, 0.0, 1.0)}, "scale_length_m"),
        ({"scale_length_m": (1.0, math.inf, 1.0)}, "scale_length_m"),
    ],
)
def test_spec_rejects_bad_parameters(kwargs: dict, key: str) -> None:
    with pytest.raises(ValueError, match=key):
        DrydenSpec(**kwargs)


def test_force_rejects_bad_step() -> None:
    for dt in (0.0, -0.01, math.inf):
        with pytest.raises(ValueError, match="dt_s"):
            DrydenForce(DrydenSpec(), dt, seed=0)


@pytest.mark.parametrize("pole", [0.0, -0.3, 0.9, 0.999])
def test_the_recursion_is_scipy_lfilter_to_the_bit(pole) -> None:
    from scipy.signal import lfilter

    from quadcosim.scenarios.spec.dryden import first_order_recursion

    rng = np.random.default_rng(7)
    drive, initial = rng.standard_normal(3000), float(rng.standard_normal())
    expected = lfilter([1.0], [1.0, -pole], drive, zi=[pole * initial])[0]
    np.testing.assert_array_equal(first_order_recursion(drive, pole, initial), expected)
