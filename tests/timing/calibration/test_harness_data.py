"""The DAQP harness's data header: the dense QP and the linear cost's data, checked to fit."""

from __future__ import annotations

import numpy as np
import pytest

from quadcosim.timing.calibration.harness_data import daqp_points_header, qp_points_header

N, P, STEPS = 3, 2, 4


def _qp(rows: int = N) -> dict:
    return {
        "hessian": np.eye(N),
        "constraint": np.ones((rows, N)),
        "lower": np.zeros(rows),
        "upper": np.full(rows, np.inf),
    }


def test_the_header_holds_the_qp_and_the_linear_costs_data() -> None:
    g, c, parameters = np.ones((N, P)), np.zeros(N), np.ones((STEPS, P))
    text = daqp_points_header(_qp(), g, c, parameters)
    assert "#define DQ_VARIABLES 3\n#" in text and "#define DQ_CONSTRAINTS 3\n" in text
    assert f"#define QP_STEPS {STEPS}\n" in text and "dq_upper[3] = {\n    INFINITY" in text
    assert (
        qp_points_header(g, c, parameters).count("static const float")
        == text.count("static const float") - 4
    )  # the four arrays of the dense QP on top


def test_arrays_that_do_not_fit_together_are_refused() -> None:
    g, c, parameters = np.ones((N, P)), np.zeros(N), np.ones((STEPS, P))
    with pytest.raises(ValueError, match=r"daqp_points_header: H \(3, 3\), C \(2, 4\)"):
        daqp_points_header(_qp() | {"constraint": np.ones((2, 4))}, g, c, parameters)
    with pytest.raises(ValueError, match="qp_points_header"):
        daqp_points_header(_qp(), g, c, np.ones((STEPS, P + 1)))
