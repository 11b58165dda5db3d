"""The deployment campaigns' statistics: an arm's name, paired effects over the shared samples."""

from __future__ import annotations

import numpy as np
import pytest

from quadcosim.scenarios.campaign.deployment_evidence import _paired, split_arm


def test_an_arm_is_its_file_name_after_the_scenario() -> None:
    assert split_arm("continuous-wind-daqp-np10") == ("continuous-wind", "daqp-np10")
    assert split_arm("figure8-osqp") == ("figure8", "osqp")
    with pytest.raises(ValueError, match="not a deployment-mpc scenario"):
        split_arm("figure8")


def test_pairs_are_matched_by_sample_not_by_position() -> None:
    a = {"samples": [2, 0, 1], "rmse_m_values": np.array([1.2, 1.0, 1.1])}
    b = {"samples": [0, 1, 2, 3], "rmse_m_values": np.array([0.5, 0.6, 0.7, 9.0])}
    record = _paired(a, b, "rmse_m")
    assert record["n"] == 3 and record["median_diff"] == pytest.approx(0.5)
    shuffled = {"samples": [0, 1, 2], "rmse_m_values": np.array([1.2, 1.0, 1.1])}
    assert _paired(shuffled, b, "rmse_m")["median_diff"] != pytest.approx(0.5)  # control
