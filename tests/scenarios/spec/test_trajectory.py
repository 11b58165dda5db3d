"""Reference trajectories: paper values, derivatives against finite differences, preview."""

import math

import numpy as np
import pytest

from quadcosim.scenarios.spec.trajectory import Hover, Lissajous, TrajectorySample, preview

FD_STEP_S = 1e-5
FD_TOLERANCE = 1e-6
TIMES_S = np.linspace(0.0, 20.0, 37)

TRAJECTORIES = {
    "figure8": Lissajous(),
    "circle": Lissajous.circle(radius_m=1.5, angular_rate_rad_s=0.8, center_m=(1.0, -2.0, 3.0)),
    "circle_cw": Lissajous.circle(angular_rate_rad_s=-0.7),
    "phased": Lissajous((0.5, 0.0, 2.0), (1.0, 0.4, 0.2), (1.3, 2.1, 0.7), (0.3, -1.0, 2.5), 0.4),
    "hover": Hover((1.0, 2.0, 3.0), yaw_rad=-0.5),
}


def test_figure8_is_the_papers_reference() -> None:
    sample = Lissajous().sample(TIMES_S)
    expected = np.column_stack(
        [2.0 * np.sin(0.5 * TIMES_S), 2.0 * np.sin(TIMES_S), 1.0 + 0.3 * np.sin(0.5 * TIMES_S)]
    )
    np.testing.assert_allclose(sample.position_m, expected, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(sample.yaw_rad, np.zeros(len(TIMES_S)))
    np.testing.assert_array_equal(sample.yaw_rate_rad_s, np.zeros(len(TIMES_S)))


@pytest.mark.parametrize("name", sorted(TRAJECTORIES))
@pytest.mark.parametrize(
    ("value", "derivative"),
    [
        ("position_m", "velocity_m_s"),
        ("velocity_m_s", "acceleration_m_s2"),
        ("acceleration_m_s2", "jerk_m_s3"),
        ("yaw_rad", "yaw_rate_rad_s"),
    ],
)
def test_derivatives_match_central_differences(name: str, value: str, derivative: str) -> None:
    trajectory = TRAJECTORIES[name]
    ahead = getattr(trajectory.sample(TIMES_S + FD_STEP_S), value)
    behind = getattr(trajectory.sample(TIMES_S - FD_STEP_S), value)
    numeric = (ahead - behind) / (2.0 * FD_STEP_S)
    np.testing.assert_allclose(
        getattr(trajectory.sample(TIMES_S), derivative), numeric, rtol=0, atol=FD_TOLERANCE
    )


@pytest.mark.parametrize("name", sorted(TRAJECTORIES))
def test_scalar_time_gives_vectors_and_array_time_gives_rows(name: str) -> None:
    trajectory = TRAJECTORIES[name]
    one = trajectory.sample(1.25)
    many = trajectory.sample(np.array([0.0, 1.25, 3.0]))
    for field in ("position_m", "velocity_m_s", "acceleration_m_s2", "jerk_m_s3"):
        assert getattr(one, field).shape == (3,)
        assert getattr(many, field).shape == (3, 3)
        np.testing.assert_array_equal(getattr(many, field)[1], getattr(one, field))
    assert isinstance(one.yaw_rad, float) and isinstance(one.yaw_rate_rad_s, float)
    assert many.yaw_rad.shape == (3,) and one.time_s == 1.25


def test_circle_keeps_radius_centre_and_direction() -> None:
    center = np.array([1.0, -2.0, 3.0])
    for rate, turn in ((0.8, 1.0), (-0.8, -1.0)):
        sample = Lissajous.circle(1.5, rate, tuple(center)).sample(TIMES_S)
        offset = sample.position_m - center
        np.testing.assert_allclose(np.linalg.norm(offset[:, :2], axis=1), 1.5, atol=1e-12)
        np.testing.assert_allclose(offset[:, 2], 0.0, atol=1e-12)
        np.testing.assert_allclose(offset[0], [1.5, 0.0, 0.0], atol=1e-12)
        spin = offset[:, 0] * sample.velocity_m_s[:, 1] - offset[:, 1] * sample.velocity_m_s[:, 0]
        np.testing.assert_allclose(spin, turn * 1.5**2 * 0.8, atol=1e-12)


def test_hover_is_still() -> None:
    sample = Hover((1.0, 2.0, 3.0)).sample(TIMES_S)
    np.testing.assert_array_equal(sample.position_m, np.tile([1.0, 2.0, 3.0], (len(TIMES_S), 1)))
    for field in ("velocity_m_s", "acceleration_m_s2", "jerk_m_s3"):
        assert not np.any(getattr(sample, field))


def test_preview_rows_are_samples_on_the_grid() -> None:
    dt, k, steps = 0.01, 837, 20
    rows = preview(Lissajous(), k * dt, steps, dt)
    assert len(rows) == steps
    np.testing.assert_array_equal(rows.time_s, [(k + i) * dt for i in range(steps)])
    direct = Lissajous().sample(rows.time_s)
    for field in ("position_m", "velocity_m_s", "acceleration_m_s2", "yaw_rad", "yaw_rate_rad_s"):
        np.testing.assert_array_equal(getattr(rows, field), getattr(direct, field))


def test_preview_row_i_equals_row_zero_i_steps_later_bit_for_bit() -> None:
    dt, steps = 0.01, 20
    trajectory = Lissajous()
    for k in (0, 7, 799, 1234):
        now = preview(trajectory, k * dt, steps, dt)
        for i in (1, 5, steps - 1):
            later = preview(trajectory, (k + i) * dt, steps, dt)
            assert now.time_s[i] == later.time_s[0]
            np.testing.assert_array_equal(now.position_m[i], later.position_m[0])


def test_preview_off_grid_start_is_not_snapped() -> None:
    rows = preview(Hover(), 0.123, 3, 0.01)
    np.testing.assert_allclose(rows.time_s, [0.123, 0.133, 0.143], rtol=0, atol=1e-15)


@pytest.mark.parametrize(
    ("steps", "dt"), [(0, 0.01), (2.5, 0.01), (5, 0.0), (5, -0.01), (5, math.nan)]
)
def test_preview_rejects_bad_arguments(steps: int, dt: float) -> None:
    with pytest.raises(ValueError, match="steps|dt_s"):
        preview(Lissajous(), 0.0, steps, dt)


@pytest.mark.parametrize(
    ("kwargs", "key"),
    [
        ({"amplitude_m": (2.0, -1.0, 0.3)}, "amplitude_m"),
        ({"center_m": (0.0, 1.0)}, "center_m"),
        ({"phase_rad": (0.0, math.inf, 0.0)}, "phase_rad"),
        ({"yaw_rad": math.nan}, "yaw_rad"),
    ],
)
def test_lissajous_rejects_bad_parameters(kwargs: dict, key: str) -> None:
    with pytest.raises(ValueError, match=key):
        Lissajous(**kwargs)


def test_circle_and_hover_reject_bad_parameters() -> None:
    with pytest.raises(ValueError, match="radius_m"):
        Lissajous.circle(radius_m=0.0)
    with pytest.raises(ValueError, match="angular_rate_rad_s"):
        Lissajous.circle(angular_rate_rad_s=0.0)
    with pytest.raises(ValueError, match="position_m"):
        Hover((0.0, math.nan, 1.0))
    with pytest.raises(ValueError, match="t_s"):
        Hover().sample(np.zeros((2, 2)))


def test_sample_type_is_the_documented_one() -> None:
    assert isinstance(Lissajous().sample(0.0), TrajectorySample)
