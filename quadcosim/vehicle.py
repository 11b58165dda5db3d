"""Physical parameters of the quadrotor: the one typed place every part reads them from."""

from __future__ import annotations

from dataclasses import dataclass, fields, replace

from quadcosim.errors import InputError
from quadcosim.limits import Limit

# Thrust-to-weight ratio that sets the default rotor limit: 4 * f_max = 2 * m * g.
DEFAULT_THRUST_TO_WEIGHT = 2.0
VEHICLE_LIMITS: dict[str, Limit] = {
    "mass_kg": Limit(0.05, 50.0, "kg"),
    "gravity_m_s2": Limit(0.0, 100.0, "m/s^2", low_open=True),
    "ixx_kg_m2": Limit(1e-6, 100.0, "kg m^2"),
    "iyy_kg_m2": Limit(1e-6, 100.0, "kg m^2"),
    "izz_kg_m2": Limit(1e-6, 100.0, "kg m^2"),
    "arm_length_m": Limit(0.01, 10.0, "m"),
    "torque_coeff_m": Limit(1e-4, 1.0, "m"),
    "max_rotor_thrust_n": Limit(0.01, 1e4, "N"),
    "motor_time_constant_s": Limit(0.0, 10.0, "s"),
}
"""The valid range of every VehicleParams field (docs/scenarios.md, "Limits")."""


@dataclass(frozen=True)
class VehicleParams:
    """Rigid-body and rotor parameters (defaults from the paper; docs/fmu.md, "Default parameters").

    Frames: world x, y horizontal, z up; body x forward, y left, z up (FLU).
    Rotor layout ("+"): rotor 1 on +x (front), 2 on +y (left), 3 on -x (back),
    4 on -y (right); rotors 1 and 3 spin clockwise seen from above, 2 and 4
    counter-clockwise (see fmu/c/Quadrotor/readme.md).

    These defaults are the one definition. The FMU, which must stand alone, copies them into
    model.c's setStartValues and modelDescription.xml's start values; tests/fmu/test_fmu_standard.py
    checks that both equal VehicleParams().
    """

    mass_kg: float = 1.400
    gravity_m_s2: float = 9.810
    ixx_kg_m2: float = 0.023
    iyy_kg_m2: float = 0.023
    izz_kg_m2: float = 0.046
    arm_length_m: float = 0.225
    torque_coeff_m: float = 0.016
    """Rotor reaction torque per unit thrust (yaw), N·m per N."""
    max_rotor_thrust_n: float = 1.400 * 9.810 * DEFAULT_THRUST_TO_WEIGHT / 4.0
    motor_time_constant_s: float = 0.0
    """First-order motor lag; 0 means the commanded (clamped) thrust is applied at once."""

    def __post_init__(self) -> None:
        for name, limit in VEHICLE_LIMITS.items():
            value = getattr(self, name)
            if (rule := limit.violation(value)) is not None:
                raise InputError(f"VehicleParams.{name} {rule}, got {value!r}")

    @property
    def hover_thrust_n(self) -> float:
        """Total thrust U1 that balances gravity, N."""
        return self.mass_kg * self.gravity_m_s2

    def fmu_parameters(self) -> dict[str, float]:
        """The FMU's parameter names (docs/fmu.md, "Default parameters") mapped to these values."""
        return {
            "m": self.mass_kg,
            "g": self.gravity_m_s2,
            "Ixx": self.ixx_kg_m2,
            "Iyy": self.iyy_kg_m2,
            "Izz": self.izz_kg_m2,
            "l": self.arm_length_m,
            "k_m": self.torque_coeff_m,
            "f_max": self.max_rotor_thrust_n,
            "tau_motor": self.motor_time_constant_s,
        }

    def scaled(self, mass_scale: float = 1.0, inertia_scale: float = 1.0) -> VehicleParams:
        """A copy with mass and all three inertias scaled (model-mismatch studies)."""
        return replace(
            self,
            mass_kg=self.mass_kg * mass_scale,
            ixx_kg_m2=self.ixx_kg_m2 * inertia_scale,
            iyy_kg_m2=self.iyy_kg_m2 * inertia_scale,
            izz_kg_m2=self.izz_kg_m2 * inertia_scale,
        )

    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in fields(cls))
