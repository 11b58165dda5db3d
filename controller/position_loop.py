"""Fuzzy-adaptive position PID: the desired world acceleration from the tracking error."""

from __future__ import annotations

import math

from quadcosim.contract import ReferencePreview, VehicleState
from quadcosim.controller.config import ControllerConfig
from quadcosim.controller.fuzzy_table import FuzzyTable
from quadcosim.controller.pid import Pid


class PositionLoop:
    """a_des = a_ff + Kp e + Ki int(e) + Kd (v_ref - v), per world axis, K = K0 + dK(e, e_dot).

    e = p_ref - p [m], e_dot = v_ref - v [m/s]. The fuzzy table gives dK per axis from the
    normalised (e_i, e_dot_i). Without a table the gains stay at K0. Floats, not numpy: this
    runs every step on three axes.
    """

    def __init__(self, config: ControllerConfig, fuzzy: FuzzyTable | None) -> None:
        gains = config.position_pid
        self.k0 = (gains.kp_1_s2, gains.ki_1_s3, gains.kd_1_s)
        self.feedforward = gains.acceleration_feedforward
        self.fuzzy = fuzzy
        self.pid = Pid(
            3, gains.integral_limit_m_s2, (math.inf, math.inf, gains.max_vertical_accel_m_s2)
        )
        self.reset()

    def reset(self) -> None:
        self.pid.reset()
        self.kp, self.ki, self.kd = ([k] * 3 for k in self.k0)
        self.last_error = [0.0, 0.0, 0.0]
        self.last_error_rate = [0.0, 0.0, 0.0]

    def acceleration(
        self, state: VehicleState, reference: ReferencePreview, dt_s: float
    ) -> list[float]:
        """Desired world acceleration [m/s^2] (x, y, z) for this step; records the errors."""
        ref_p, ref_v = reference.position_m[0].tolist(), reference.velocity_m_s[0].tolist()
        p, v = state.position_m.tolist(), state.velocity_m_s.tolist()
        error = [ref_p[0] - p[0], ref_p[1] - p[1], ref_p[2] - p[2]]
        error_rate = [ref_v[0] - v[0], ref_v[1] - v[1], ref_v[2] - v[2]]
        self.last_error, self.last_error_rate = error, error_rate
        if self.fuzzy is not None:
            self._adapt_gains(error, error_rate)
        accel = self.pid.update(error, error_rate, dt_s, self.kp, self.ki, self.kd)
        if self.feedforward:
            a_ref = reference.acceleration_m_s2[0].tolist()
            accel = [accel[0] + a_ref[0], accel[1] + a_ref[1], accel[2] + a_ref[2]]
        return accel

    def _adapt_gains(self, error: list[float], error_rate: list[float]) -> None:
        assert self.fuzzy is not None
        k0p, k0i, k0d = self.k0
        lookup = self.fuzzy.lookup_error
        for axis in range(3):
            d = lookup(error[axis], error_rate[axis])
            self.kp[axis] = k0p + d.delta_kp
            self.ki[axis] = k0i + d.delta_ki
            self.kd[axis] = k0d + d.delta_kd

    def mean_gains(self) -> tuple[float, float, float]:
        """(Kp, Ki, Kd) averaged over the three axes, for diagnostics."""
        return sum(self.kp) / 3.0, sum(self.ki) / 3.0, sum(self.kd) / 3.0
