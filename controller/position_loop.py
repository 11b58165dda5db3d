"""The position PID with fuzzy-adaptive gains: desired world acceleration from the tracking error."""

from __future__ import annotations

import math

import numpy as np

from quadcosim.controller.config import ControllerConfig
from quadcosim.controller.contract import ReferencePreview, VehicleState
from quadcosim.controller.fuzzy import FuzzyConfig
from quadcosim.controller.fuzzy_table import FuzzyTable
from quadcosim.controller.pid import Pid


class PositionLoop:
    """a_des = a_ff + Kp e + Ki int(e) + Kd (v_ref - v), per world axis, K = K0 + dK(e, e_dot).

    e = p_ref - p [m]. The fuzzy table gives dK per axis from (e_i, e_dot_i); `fusion_weight`
    gives alpha from the error norm and its rate. Without a table the gains stay at K0.
    """

    def __init__(self, config: ControllerConfig, fuzzy: FuzzyTable | None) -> None:
        gains = config.position_pid
        self.k0 = (gains.kp_1_s2, gains.ki_1_s3, gains.kd_1_s)
        self.feedforward = gains.acceleration_feedforward
        self.fuzzy = fuzzy
        self.fuzzy_config: FuzzyConfig | None = fuzzy.config if fuzzy is not None else None
        limits = np.array([np.inf, np.inf, gains.max_vertical_accel_m_s2])
        self.pid = Pid(3, gains.integral_limit_m_s2, limits)
        self.gains = np.tile(np.array(self.k0)[:, None], (1, 3))   # rows kp, ki, kd; columns x, y, z

    def reset(self) -> None:
        self.pid.reset()
        self.gains = np.tile(np.array(self.k0)[:, None], (1, 3))

    def errors(self, state: VehicleState, reference: ReferencePreview) -> tuple[np.ndarray, np.ndarray]:
        """Position error and its rate (3,) at the current step [m], [m/s]."""
        return (reference.position_m[0] - state.position_m,
                reference.velocity_m_s[0] - state.velocity_m_s)

    def acceleration(self, state: VehicleState, reference: ReferencePreview, dt_s: float) -> np.ndarray:
        """Desired world acceleration (3,) [m/s^2] for this step."""
        error, error_rate = self.errors(state, reference)
        if self.fuzzy is not None:
            self._adapt_gains(error, error_rate)
        kp, ki, kd = self.gains
        accel = self.pid.update(error, error_rate, dt_s, kp, ki, kd)
        if self.feedforward:
            accel = accel + reference.acceleration_m_s2[0]
        return accel

    def _adapt_gains(self, error: np.ndarray, error_rate: np.ndarray) -> None:
        assert self.fuzzy is not None and self.fuzzy_config is not None
        k0p, k0i, k0d = self.k0
        for axis in range(3):
            e_n, edot_n = self.fuzzy_config.normalise(float(error[axis]), float(error_rate[axis]))
            d = self.fuzzy.lookup(e_n, edot_n)
            self.gains[0, axis] = k0p + d.delta_kp
            self.gains[1, axis] = k0i + d.delta_ki
            self.gains[2, axis] = k0d + d.delta_kd

    def fusion_weight(self, state: VehicleState, reference: ReferencePreview) -> float:
        """alpha in [0, 1] from the error norm |e| and d|e|/dt (fuzzy table required)."""
        if self.fuzzy is None or self.fuzzy_config is None:
            raise ValueError("fusion_weight needs the fuzzy table")
        error, error_rate = self.errors(state, reference)
        norm = math.sqrt(float(error @ error))
        norm_rate = float(error @ error_rate) / norm if norm > 0.0 else 0.0
        e_n, edot_n = self.fuzzy_config.normalise(norm, norm_rate)
        return float(self.fuzzy.lookup(e_n, edot_n).alpha)

    def mean_gains(self) -> tuple[float, float, float]:
        """(Kp, Ki, Kd) averaged over the three axes, for diagnostics."""
        kp, ki, kd = self.gains.mean(axis=1)
        return float(kp), float(ki), float(kd)
