"""Open-loop demo: hover, then a climb on constant extra thrust, beside the analytic climb."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from quadcosim.contract import VehicleState
from quadcosim.fmu.plant import Plant
from quadcosim.vehicle import VehicleParams

HOVER_S = 2.0
CLIMB_S = 2.0
CLIMB_THRUST_RATIO = 1.10  # 10 % above hover thrust
START_ALTITUDE_M = 1.0
REPORT_EVERY_S = 0.5


@dataclass(frozen=True)
class DemoRow:
    time_s: float
    phase: str
    z_m: float
    vz_m_s: float
    z_expected_m: float


def open_loop_demo(params: VehicleParams | None = None, step_s: float = 0.01) -> list[DemoRow]:
    """Hover then climb through the FMU: a row every REPORT_EVERY_S with the analytic altitude."""
    params = params or VehicleParams()
    hover_n = params.hover_thrust_n / 4.0
    climb_n = hover_n * CLIMB_THRUST_RATIO
    climb_accel = 4.0 * climb_n / params.mass_kg - params.gravity_m_s2
    steps_hover, steps_climb = round(HOVER_S / step_s), round(CLIMB_S / step_s)
    report_every = round(REPORT_EVERY_S / step_s)
    rows = []
    with Plant(params, step_s=step_s) as plant:
        state = plant.reset(VehicleState.hover_at(np.array([0.0, 0.0, START_ALTITUDE_M])))
        rows.append(
            DemoRow(0.0, "hover", state.position_m[2], state.velocity_m_s[2], START_ALTITUDE_M)
        )
        for k in range(1, steps_hover + steps_climb + 1):
            climbing = k > steps_hover
            state = plant.step(np.full(4, climb_n if climbing else hover_n))
            if k % report_every == 0:
                t_climb = max(0.0, (k - steps_hover) * step_s)
                expected = START_ALTITUDE_M + 0.5 * climb_accel * t_climb**2
                rows.append(
                    DemoRow(
                        k * step_s,
                        "climb" if climbing else "hover",
                        state.position_m[2],
                        state.velocity_m_s[2],
                        expected,
                    )
                )
    return rows


def format_rows(rows: list[DemoRow]) -> str:
    """A plain-text table of the demo rows."""
    lines = [
        f"{'t [s]':>6} {'phase':>6} {'z [m]':>12} {'vz [m/s]':>10} "
        f"{'z analytic [m]':>15} {'diff [m]':>10}"
    ]
    for row in rows:
        lines.append(
            f"{row.time_s:6.2f} {row.phase:>6} {row.z_m:12.6f} {row.vz_m_s:10.5f} "
            f"{row.z_expected_m:15.6f} {row.z_m - row.z_expected_m:10.2e}"
        )
    return "\n".join(lines)
