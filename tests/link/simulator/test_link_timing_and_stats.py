"""LinkTiming rejects bad values; the statistics helpers of the link report."""

import math

import numpy as np
import pytest

from quadcosim.link.simulator.link_stats import json_ready, summary_ms
from quadcosim.link.simulator.timing import LinkTiming
from quadcosim.units import NS_PER_MS


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("answer_timeout_s", 0.0),
        ("spin_s", -1.0),
        ("deadline_fraction", 1.5),
        ("max_resends", -1),
        ("lead_rows", 0),
        ("link_timeout_s", math.nan),
    ],
)
def test_link_timing_rejects_bad_values(field, value):
    with pytest.raises(ValueError, match=field):
        LinkTiming(**{field: value})


def test_summary_ms_and_json_ready():
    summary = summary_ms([k * NS_PER_MS for k in (1, 2, 3, 4)])
    assert summary["count"] == 4 and summary["max"] == 4.0 and summary["p50"] == 2.5
    assert summary["p50"] <= summary["p95"] <= summary["p99"] <= summary["max"]
    empty = summary_ms([])
    assert empty["count"] == 0 and math.isnan(empty["p99"])
    assert json_ready({"a": [math.nan, np.float64(1.5)], "b": np.int64(3)}) == {
        "a": [None, 1.5],
        "b": 3,
    }
