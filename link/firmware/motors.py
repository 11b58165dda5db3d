"""The firmware's motors on the plant: Betaflight's Quad-X motors on the FMU's "+" rotors, and
the ESC/motor model from a normalised output to rotor thrust.

Mounting. The FMU's rotors sit on its body axes ("+": rotor 1 front, 2 left, 3 back, 4 right;
1 and 3 clockwise seen from above). A Quad-X flight controller flies that frame when it is
mounted turned 45 degrees clockwise (seen from above) against the body: the FC's forward axis
points between rotors 1 and 4. In the FC's frame rotor 1 is front-left, 4 front-right, 3
rear-right, 2 rear-left, and Betaflight's default Quad-X (props in: motor 1 rear-right CW,
2 front-right CCW, 3 rear-left CCW, 4 front-left CW) matches every spin direction.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

FC_MOUNT_YAW_RAD = -math.pi / 4.0
"""The FC's frame against the body's, about body z (FLU): its x axis is the body's turned
-45 degrees (between rotor 1, front, and rotor 4, right)."""
ROTOR_OF_MOTOR = (3, 4, 2, 1)
"""FMU rotor (1-based) driven by Betaflight's motor 1..4: rear-right, front-right,
rear-left, front-left in the FC's frame."""


def rotor_order(motor_values: np.ndarray) -> np.ndarray:
    """Values per Betaflight motor 1..4 (4,) rearranged per FMU rotor 1..4 (4,)."""
    rotors = np.empty(4)
    for motor, rotor in enumerate(ROTOR_OF_MOTOR):
        rotors[rotor - 1] = motor_values[motor]
    return rotors


@dataclass(frozen=True)
class EscModel:
    """An ESC and motor: normalised output u in [0, 1] to rotor thrust [N].

    Thrust curve f(u) = f_max (q u^2 + (1 - q) u) (q = quadratic_fraction: thrust ~ rpm^2, rpm
    ~ u, with a linear share for the ESC's own curve); the rotor's thrust follows it with a
    first-order lag of time_constant_s (exact over each step). Below spin_output the motor
    stands: zero thrust. The firmware's idle (its motor_idle) is an output it sends, above
    spin_output, so an armed firmware spins the motors.
    """

    max_thrust_n: float
    time_constant_s: float = 0.03
    quadratic_fraction: float = 0.7
    spin_output: float = 0.01

    def __post_init__(self) -> None:
        if not self.max_thrust_n > 0.0:
            raise ValueError(f"EscModel.max_thrust_n must be > 0, got {self.max_thrust_n!r}")
        if not self.time_constant_s >= 0.0:
            raise ValueError(f"EscModel.time_constant_s must be >= 0, got {self.time_constant_s!r}")
        if not 0.0 <= self.quadratic_fraction <= 1.0:
            raise ValueError(
                f"EscModel.quadratic_fraction must be in [0, 1], got {self.quadratic_fraction!r}"
            )

    def static_thrust_n(self, outputs: np.ndarray) -> np.ndarray:
        """Steady thrust [N] for normalised outputs (any shape), clipped to [0, 1]."""
        u = np.clip(np.asarray(outputs, float), 0.0, 1.0)
        q = self.quadratic_fraction
        thrust = self.max_thrust_n * (q * u * u + (1.0 - q) * u)
        return np.where(u < self.spin_output, 0.0, thrust)

    def output_for_thrust(self, thrust_n: float) -> float:
        """The output u in [0, 1] whose steady thrust is thrust_n [N] (clipped): the curve's
        inverse, for a companion computer's throttle."""
        fraction = min(max(thrust_n / self.max_thrust_n, 0.0), 1.0)
        q = self.quadratic_fraction
        if q == 0.0:
            return fraction
        return (-(1.0 - q) + math.sqrt((1.0 - q) ** 2 + 4.0 * q * fraction)) / (2.0 * q)

    def slope_n(self, output: float) -> float:
        """df/du [N] of the thrust curve at output u."""
        return self.max_thrust_n * (
            2.0 * self.quadratic_fraction * output + 1.0 - self.quadratic_fraction
        )

    def lag_factor(self, step_s: float) -> float:
        """exp(-h / tau): how much of the old thrust remains after a step of step_s [s]."""
        return 0.0 if self.time_constant_s == 0.0 else math.exp(-step_s / self.time_constant_s)


class Motors:
    """The four rotors' thrust state under an EscModel, stepped at step_s [s]."""

    def __init__(self, esc: EscModel, step_s: float) -> None:
        self.esc = esc
        self.keep = esc.lag_factor(step_s)
        self.thrust_n = np.zeros(4)

    def reset(self, motor_outputs: np.ndarray) -> None:
        """Rotors at the steady thrust of Betaflight's motor outputs 1..4."""
        self.thrust_n = rotor_order(self.esc.static_thrust_n(motor_outputs))

    def step(self, motor_outputs: np.ndarray) -> np.ndarray:
        """FMU rotor thrusts f1..f4 [N] after one step under Betaflight's outputs 1..4."""
        target = rotor_order(self.esc.static_thrust_n(motor_outputs))
        self.thrust_n = target + (self.thrust_n - target) * self.keep
        return self.thrust_n.copy()
