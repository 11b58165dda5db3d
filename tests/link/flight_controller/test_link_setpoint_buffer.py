"""The controller's setpoint buffer: period learning, previews, gaps, staleness, bounds."""

import numpy as np
import pytest

from quadcosim.link.flight_controller.setpoint_buffer import SetpointBuffer
from quadcosim.link.wire.setpoints import Setpoint
from quadcosim.units import MS_PER_S


def _row(time_ms, value=None):
    value = time_ms / MS_PER_S if value is None else value
    return Setpoint(
        time_ms / MS_PER_S,
        np.array([value, 2 * value, 1.0]),
        np.full(3, value),
        np.zeros(3),
        0.1 * value,
        0.0,
    )


def _fill(buffer, times_ms):
    for t in times_ms:
        buffer.insert(_row(t))


def test_preview_is_the_rows_from_the_current_step():
    buffer = SetpointBuffer(rows_needed=5)
    _fill(buffer, range(0, 100, 10))
    assert buffer.period_ms == 10
    preview = buffer.preview(20_000)
    np.testing.assert_allclose(preview.time_s, [0.02, 0.03, 0.04, 0.05, 0.06])
    np.testing.assert_allclose(preview.position_m[:, 0], [0.02, 0.03, 0.04, 0.05, 0.06])
    np.testing.assert_allclose(preview.yaw_rad, 0.1 * preview.time_s)
    assert buffer.counters.rows_filled == 0


def test_missing_rows_repeat_the_nearest_earlier_row():
    buffer = SetpointBuffer(rows_needed=4)
    _fill(buffer, [0, 10, 30, 40])
    preview = buffer.preview(0)
    np.testing.assert_allclose(preview.position_m[:, 0], [0.0, 0.01, 0.01, 0.03])
    np.testing.assert_allclose(preview.time_s, [0.0, 0.01, 0.02, 0.03])  # times stay on grid
    assert buffer.counters.rows_filled == 1


def test_a_complete_preview_is_never_filled_and_waits_for_the_row():
    buffer = SetpointBuffer(rows_needed=4)
    _fill(buffer, [0, 10, 30, 40])
    assert buffer.preview(0, complete=True) is None  # row 20 is missing
    assert buffer.counters.previews_incomplete == 1 and buffer.counters.rows_filled == 0
    buffer.insert(_row(20))  # the resent window brings it
    preview = buffer.preview(0, complete=True)
    np.testing.assert_allclose(preview.position_m[:, 0], [0.0, 0.01, 0.02, 0.03])
    assert buffer.preview(50_000, complete=True) is None  # row 0 missing: no fallback either
    assert buffer.counters.previews_incomplete == 2 and buffer.counters.rows_filled == 0


def test_missing_current_row_falls_back_to_the_newest_older_row():
    buffer = SetpointBuffer(rows_needed=2)
    _fill(buffer, [0, 10, 30])
    buffer.preview(10_000)
    preview = buffer.preview(20_000)  # row 20 never came; row 10 was pruned but kept
    np.testing.assert_allclose(preview.position_m[:, 0], [0.01, 0.03])


def test_not_ready_without_a_row_at_or_before_the_step_or_a_period():
    buffer = SetpointBuffer(rows_needed=3)
    assert buffer.preview(0) is None
    buffer.insert(_row(0))
    assert buffer.preview(0) is None  # one row: the spacing is unknown yet
    buffer.insert(_row(10))
    assert buffer.preview(0) is not None
    fresh = SetpointBuffer(rows_needed=3)
    _fill(fresh, [50, 60])
    assert fresh.preview(40_000) is None
    assert fresh.counters.previews_unavailable == 1


def test_resent_rows_replace_and_stale_rows_are_dropped():
    buffer = SetpointBuffer(rows_needed=2)
    _fill(buffer, [0, 10, 20])
    buffer.insert(_row(10, value=7.0))
    assert buffer.counters.rows_replaced == 1
    assert buffer.preview(10_000).position_m[0, 0] == 7.0
    buffer.insert(_row(0))
    assert buffer.counters.rows_stale == 1 and len(buffer) == 2


def test_buffer_is_bounded_under_a_flood_of_rows():
    buffer = SetpointBuffer(rows_needed=2, capacity_rows=50)
    _fill(buffer, range(0, 10_000, 10))
    assert len(buffer) == 50 and buffer.counters.rows_evicted == 950


def test_period_is_learned_from_the_smallest_gap_despite_loss_and_reordering():
    buffer = SetpointBuffer(rows_needed=2)
    _fill(buffer, [0, 8, 4, 12, 20])
    assert buffer.period_ms == 4


def test_bad_sizes_raise():
    with pytest.raises(ValueError, match="rows_needed"):
        SetpointBuffer(0)
    with pytest.raises(ValueError, match="capacity_rows"):
        SetpointBuffer(21, capacity_rows=5)
