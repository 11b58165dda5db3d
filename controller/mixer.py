"""Mixer: body thrust/torques U1..U4 to rotor thrusts f1..f4, the inverse of the plant's mixing.

Rotor layout ("+", body FLU): rotor 1 on +x, 2 on +y, 3 on -x, 4 on -y, all at arm length l;
rotors 1 and 3 spin clockwise seen from above (reaction torque +k_m f about body z), 2 and 4
counter-clockwise (-k_m f). Hence
    U1 = f1 + f2 + f3 + f4,   U2 = l (f2 - f4),   U3 = l (f3 - f1),   U4 = k_m (f1 - f2 + f3 - f4).

When every rotor thrust of the exact inverse lies in [0, f_max], it is returned unchanged.
Otherwise saturation keeps, in this order of priority, the total thrust, then roll and pitch, then
yaw: U1 is clipped to [0, 4 f_max]; U2 and U3 are each clipped to what the margin
min(U1/4, f_max - U1/4) allows with no yaw; U4 is clipped to the range the four rotors still leave.
"""

from __future__ import annotations

import numpy as np

from quadcosim.vehicle import VehicleParams


class Mixer:
    """Maps U1..U4 [N, N·m, N·m, N·m] to rotor thrusts f1..f4 [N] for one vehicle."""

    def __init__(self, params: VehicleParams) -> None:
        self.arm_length_m = params.arm_length_m
        self.torque_coeff_m = params.torque_coeff_m
        self.max_rotor_thrust_n = params.max_rotor_thrust_n
        self.last_saturated = False
        """Whether the last rotor_thrusts call saturated (its work: timing.work.KernelWork's
        mixer_saturations)."""

    def rotor_thrusts(self, thrust_torque: np.ndarray) -> np.ndarray:
        """Rotor thrusts (4,) [N] in [0, f_max] for the requested U (4,), saturated by priority."""
        f_max = self.max_rotor_thrust_n
        exact = self._exact(thrust_torque)
        if min(exact) >= 0.0 and max(exact) <= f_max:
            self.last_saturated = False
            return np.array(exact)
        self.last_saturated = True
        total = min(max(float(thrust_torque[0]), 0.0), 4.0 * f_max)
        quarter = total / 4.0
        margin = min(quarter, f_max - quarter)
        roll = _clip(float(thrust_torque[1]) / self.arm_length_m, 2.0 * margin)
        pitch = _clip(float(thrust_torque[2]) / self.arm_length_m, 2.0 * margin)
        # yaw term c = U4 / k_m: rotors 1, 3 carry +c/4, rotors 2, 4 carry -c/4
        room_13_up = f_max - quarter - abs(pitch) / 2.0
        room_13_down = quarter - abs(pitch) / 2.0
        room_24_up = f_max - quarter - abs(roll) / 2.0
        room_24_down = quarter - abs(roll) / 2.0
        c_high = 4.0 * min(room_13_up, room_24_down)
        c_low = -4.0 * min(room_13_down, room_24_up)
        yaw = min(max(float(thrust_torque[3]) / self.torque_coeff_m, c_low), c_high)
        f1 = quarter + yaw / 4.0 - pitch / 2.0
        f3 = quarter + yaw / 4.0 + pitch / 2.0
        f2 = quarter - yaw / 4.0 + roll / 2.0
        f4 = quarter - yaw / 4.0 - roll / 2.0
        return np.array([f1, f2, f3, f4])

    def _exact(self, thrust_torque: np.ndarray) -> tuple[float, float, float, float]:
        quarter = float(thrust_torque[0]) / 4.0
        roll = float(thrust_torque[1]) / self.arm_length_m
        pitch = float(thrust_torque[2]) / self.arm_length_m
        yaw = float(thrust_torque[3]) / self.torque_coeff_m
        return (
            quarter + yaw / 4.0 - pitch / 2.0,
            quarter - yaw / 4.0 + roll / 2.0,
            quarter + yaw / 4.0 + pitch / 2.0,
            quarter - yaw / 4.0 - roll / 2.0,
        )

    def thrust_torque(self, rotor_thrusts_n: np.ndarray) -> np.ndarray:
        """The forward mixing U1..U4 (4,) for rotor thrusts f1..f4 (4,) [N] (as the plant does)."""
        f1, f2, f3, f4 = (float(v) for v in rotor_thrusts_n)
        return np.array(
            [
                f1 + f2 + f3 + f4,
                self.arm_length_m * (f2 - f4),
                self.arm_length_m * (f3 - f1),
                self.torque_coeff_m * (f1 - f2 + f3 - f4),
            ]
        )


def _clip(value: float, bound: float) -> float:
    return min(max(value, -bound), bound)
