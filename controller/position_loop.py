"""Fuzzy-adaptive position PID: the desired world acceleration from the tracking error."""

from __future__ import annotations

import math

from quadcosim.contract import ReferencePreview, VehicleState
from quadcosim.controller.config import ControllerConfig, PositionPidGains
from quadcosim.controller.fuzzy_table import FuzzyTable
from quadcosim.controller.pid import Pid


def tracking_error(
    state: VehicleState, reference: ReferencePreview
) -> tuple[list[float], list[float]]:
    """e = p_ref - p [m] and e_dot = v_ref - v [m/s] (x, y, z) of a step, as floats."""
    ref_x, ref_y, ref_z = reference.position_m[0].tolist()
    ref_vx, ref_vy, ref_vz = reference.velocity_m_s[0].tolist()
    x, y, z = state.position_m.tolist()
    vx, vy, vz = state.velocity_m_s.tolist()
    return [ref_x - x, ref_y - y, ref_z - z], [ref_vx - vx, ref_vy - vy, ref_vz - vz]


def norm3(vector: list[float]) -> float:
    """|v| of three floats."""
    ex, ey, ez = vector
    return math.sqrt(ex * ex + ey * ey + ez * ez)


def tracking_error_m(state: VehicleState, reference: ReferencePreview) -> float:
    """|p_ref - p| [m] of a step (what the position loop's error_norm_m is)."""
    return norm3(tracking_error(state, reference)[0])


class PositionLoop:
    """a_des = a_ff + Kp e + Ki int(e) + Kd (v_ref - v), per world axis, K = K0 + dK(e, e_dot).

    e = p_ref - p [m], e_dot = v_ref - v [m/s]. The fuzzy table gives dK per axis from the
    normalised (e_i, e_dot_i). Without a table the gains stay at K0. With `fusion_weight` the
    same fuzzy call also gives the parallel controller's alpha at the error norm. Floats, not
    numpy: this runs every step on three axes, one fuzzy call and one PID call for all of them.
    """

    def __init__(
        self, config: ControllerConfig, fuzzy: FuzzyTable | None, fusion_weight: bool = False
    ) -> None:
        if fusion_weight and fuzzy is None:
            raise ValueError("PositionLoop: fusion_weight needs a fuzzy table")
        gains = config.position_pid
        self.k0 = (gains.kp_1_s2, gains.ki_1_s3, gains.kd_1_s)
        self.feedforward = gains.acceleration_feedforward
        self.fuzzy = fuzzy
        self.fusion_weight = fusion_weight
        self.pid = Pid(
            3, gains.integral_limit_m_s2, (math.inf, math.inf, gains.max_vertical_accel_m_s2)
        )
        self.reset()

    def reset(self) -> None:
        self.pid.reset()
        self.kp, self.ki, self.kd = ([k] * 3 for k in self.k0)
        self.last_error = [0.0, 0.0, 0.0]
        self.last_error_rate = [0.0, 0.0, 0.0]
        self.error_norm_m = 0.0
        """|e| [m] of the last step."""
        self.alpha = math.nan
        """The fusion weight of the last step (NaN without `fusion_weight`)."""

    def set_gains(self, gains: PositionPidGains) -> None:
        """K0 (Kp, Ki, Kd) and the integral and vertical limits of `gains` from now on (a
        real-time flight's change, controller/retune.py); the integrators are kept. Without a
        fuzzy table the gains in use follow at once (with one, at the next step)."""
        self.k0 = (gains.kp_1_s2, gains.ki_1_s3, gains.kd_1_s)
        if self.fuzzy is None:
            self.kp, self.ki, self.kd = ([k] * 3 for k in self.k0)
        self.pid.integral_limit = [gains.integral_limit_m_s2] * 3
        self.pid.output_limit = [math.inf, math.inf, gains.max_vertical_accel_m_s2]

    def acceleration(
        self, state: VehicleState, reference: ReferencePreview, dt_s: float
    ) -> list[float]:
        """Desired world acceleration [m/s^2] (x, y, z) for this step; records the errors, |e|,
        the gains and (with `fusion_weight`) alpha."""
        error, error_rate = tracking_error(state, reference)
        self.last_error, self.last_error_rate = error, error_rate
        self.error_norm_m = norm3(error)
        if self.fuzzy is not None:
            step = self.fuzzy.lookup_step(
                error, error_rate, self.error_norm_m if self.fusion_weight else None
            )
            k0p, k0i, k0d = self.k0
            (dp_x, dp_y, dp_z), (di_x, di_y, di_z), (dd_x, dd_y, dd_z) = step[:3]
            self.kp = [k0p + dp_x, k0p + dp_y, k0p + dp_z]
            self.ki = [k0i + di_x, k0i + di_y, k0i + di_z]
            self.kd = [k0d + dd_x, k0d + dd_y, k0d + dd_z]
            self.alpha = step.alpha
        accel = self.pid.update(error, error_rate, dt_s, self.kp, self.ki, self.kd)
        if self.feedforward:
            a_ref_x, a_ref_y, a_ref_z = reference.acceleration_m_s2[0].tolist()
            accel = [accel[0] + a_ref_x, accel[1] + a_ref_y, accel[2] + a_ref_z]
        return accel

    def mean_gains(self) -> tuple[float, float, float]:
        """(Kp, Ki, Kd) averaged over the three axes, for diagnostics."""
        kp, ki, kd = self.kp, self.ki, self.kd
        return (
            (kp[0] + kp[1] + kp[2]) / 3.0,
            (ki[0] + ki[1] + ki[2]) / 3.0,
            (kd[0] + kd[1] + kd[2]) / 3.0,
        )
