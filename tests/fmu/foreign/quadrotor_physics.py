"""The Quadrotor FMU's equations (fmu/c/Quadrotor/readme.md) in plain Python, for the foreign-plant
FMUs the tests build with PythonFMU and PythonFMU3: rigid body with a unit-quaternion attitude,
first-order motor lag and a fixed-step RK4, as model.c, but with its own variable names.

Frames: world x, y horizontal, z up; body FLU; "+" rotor layout (1 +x, 2 +y, 3 -x, 4 -y; 1 and 3
clockwise seen from above). State: position [m], world velocity [m/s], quaternion (w, x, y, z),
body rates [rad/s], the four applied rotor thrusts [N].
"""

from __future__ import annotations

import math

# Parameter name -> start value (the bench's VehicleParams defaults), in this plant's own names.
PARAMETERS = {
    "mass": 1.4,  # kg
    "gravity": 9.81,  # m/s2
    "J[1]": 0.023,  # kg.m2, about body x
    "J[2]": 0.023,
    "J[3]": 0.046,
    "arm": 0.225,  # m
    "k_yaw": 0.016,  # m, reaction torque per unit thrust
    "thrust_max": 1.4 * 9.81 * 2.0 / 4.0,  # N per rotor
    "tau_motor": 0.0,  # s; 0 = no lag
    "dt_rk4": 0.001,  # s
    **{f"r_start[{i}]": 0.0 for i in (1, 2, 3)},
    **{f"v_start[{i}]": 0.0 for i in (1, 2, 3)},
    **{f"euler_start[{i}]": 0.0 for i in (1, 2, 3)},
    **{f"w_start[{i}]": 0.0 for i in (1, 2, 3)},
}
INPUTS = (*(f"thrust[{i}]" for i in (1, 2, 3, 4)), "F_ext[1]", "F_ext[2]", "F_ext[3]")
OUTPUTS = (
    *(f"body.r[{i}]" for i in (1, 2, 3)),
    *(f"body.v[{i}]" for i in (1, 2, 3)),
    *(f"body.euler[{i}]" for i in (1, 2, 3)),
    *(f"body.w[{i}]" for i in (1, 2, 3)),
)


class QuadrotorPhysics:
    """Parameters, inputs, outputs by this plant's names; `initialize()`, then `step(h_comm)`."""

    def __init__(self) -> None:
        self.values: dict[str, float] = dict(PARAMETERS)
        for name in INPUTS:
            self.values[name] = 0.0
        self.s = [0.0] * 17
        self.initialize()

    def initialize(self) -> None:
        v = self.values
        phi, th, psi = (0.5 * v[f"euler_start[{i}]"] for i in (1, 2, 3))
        cr, sr, cp, sp, cy, sy = (
            math.cos(phi),
            math.sin(phi),
            math.cos(th),
            math.sin(th),
            math.cos(psi),
            math.sin(psi),
        )
        sign = -1.0 if cr * cp * cy + sr * sp * sy < 0.0 else 1.0
        q = [
            sign * (cr * cp * cy + sr * sp * sy),
            sign * (sr * cp * cy - cr * sp * sy),
            sign * (cr * sp * cy + sr * cp * sy),
            sign * (cr * cp * sy - sr * sp * cy),
        ]
        n = math.sqrt(sum(c * c for c in q))
        s = [v[f"r_start[{i}]"] for i in (1, 2, 3)] + [v[f"v_start[{i}]"] for i in (1, 2, 3)]
        s += [c / n for c in q] + [v[f"w_start[{i}]"] for i in (1, 2, 3)]
        # the motor states start at the thrust inputs set before initialisation, clamped
        s += [self._clamp(v[f"thrust[{i}]"]) for i in (1, 2, 3, 4)]
        self.s = s
        self._outputs()

    def _clamp(self, f: float) -> float:
        f_max = self.values["thrust_max"]
        return 0.0 if f < 0.0 else (f_max if f > f_max else f)

    def _derivatives(self, s: list[float], commands: list[float]) -> list[float]:
        v = self.values
        tau, m, arm, k = v["tau_motor"], v["mass"], v["arm"], v["k_yaw"]
        ixx, iyy, izz = v["J[1]"], v["J[2]"], v["J[3]"]
        f = s[13:17] if tau > 0.0 else commands
        u1 = f[0] + f[1] + f[2] + f[3]
        u2 = arm * (f[1] - f[3])
        u3 = arm * (f[2] - f[0])
        u4 = k * (f[0] - f[1] + f[2] - f[3])
        w, x, y, z = s[6:10]
        p, q, r = s[10:13]
        scale = 1.0 / (w * w + x * x + y * y + z * z)
        bz = (
            2.0 * (x * z + w * y) * scale,
            2.0 * (y * z - w * x) * scale,
            (w * w - x * x - y * y + z * z) * scale,
        )
        fe = (v["F_ext[1]"], v["F_ext[2]"], v["F_ext[3]"])
        acc = [(u1 * bz[i] + fe[i]) / m for i in range(3)]
        acc[2] -= v["gravity"]
        lag = [(commands[i] - s[13 + i]) / tau if tau > 0.0 else 0.0 for i in range(4)]
        return [
            s[3],
            s[4],
            s[5],
            *acc,
            0.5 * (-x * p - y * q - z * r),
            0.5 * (w * p + y * r - z * q),
            0.5 * (w * q + z * p - x * r),
            0.5 * (w * r + x * q - y * p),
            (u2 - (izz - iyy) * q * r) / ixx,
            (u3 - (ixx - izz) * p * r) / iyy,
            (u4 - (iyy - ixx) * p * q) / izz,
            *lag,
        ]

    def step(self, step_size: float) -> None:
        h = self.values["dt_rk4"]
        n = round(step_size / h)
        commands = [self._clamp(self.values[f"thrust[{i}]"]) for i in (1, 2, 3, 4)]
        s = self.s
        for _ in range(n):
            k1 = self._derivatives(s, commands)
            k2 = self._derivatives([a + 0.5 * h * b for a, b in zip(s, k1, strict=True)], commands)
            k3 = self._derivatives([a + 0.5 * h * b for a, b in zip(s, k2, strict=True)], commands)
            k4 = self._derivatives([a + h * b for a, b in zip(s, k3, strict=True)], commands)
            s = [
                a + h / 6.0 * (b + 2.0 * c + 2.0 * d + e)
                for a, b, c, d, e in zip(s, k1, k2, k3, k4, strict=True)
            ]
            norm = math.sqrt(s[6] ** 2 + s[7] ** 2 + s[8] ** 2 + s[9] ** 2)
            for i in range(6, 10):
                s[i] /= norm
        self.s = s
        self._outputs()

    def _outputs(self) -> None:
        s, v = self.s, self.values
        w, x, y, z = s[6:10]
        r11 = 1.0 - 2.0 * (y * y + z * z)
        r21 = 2.0 * (x * y + w * z)
        r31 = 2.0 * (x * z - w * y)
        r32 = 2.0 * (y * z + w * x)
        r33 = 1.0 - 2.0 * (x * x + y * y)
        euler = (math.atan2(r32, r33), math.atan2(-r31, math.hypot(r11, r21)), math.atan2(r21, r11))
        for i in range(3):
            v[f"body.r[{i + 1}]"] = s[i]
            v[f"body.v[{i + 1}]"] = s[3 + i]
            v[f"body.euler[{i + 1}]"] = euler[i]
            v[f"body.w[{i + 1}]"] = s[10 + i]
