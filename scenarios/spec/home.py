"""A scenario's [home]: where its world frame's origin is on Earth (HomePoint)."""

from __future__ import annotations

from dataclasses import dataclass

from quadcosim.scenarios.spec.scenario_fields import HOME


@dataclass(frozen=True)
class HomePoint:
    """[home]: the world frame's origin on Earth (WGS-84 latitude, longitude [deg], height above
    the ellipsoid [m]); defaults and ranges from scenario_fields.HOME."""

    latitude_deg: float = HOME["latitude_deg"].default
    longitude_deg: float = HOME["longitude_deg"].default
    altitude_m: float = HOME["altitude_m"].default

    def problem(self) -> tuple[str, str, float] | None:
        """(key, rule, value) of the first value out of its range; None: all in range."""
        for key in ("latitude_deg", "longitude_deg", "altitude_m"):
            if (rule := HOME[key].problem(getattr(self, key))) is not None:
                return key, rule, getattr(self, key)
        return None
