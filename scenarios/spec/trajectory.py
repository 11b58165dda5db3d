"""Reference trajectories: analytic position and derivatives, and the controller's preview.

Contract: every trajectory has ``sample(t_s) -> TrajectorySample``. World frame, x and y
horizontal, z up (docs/scenarios.md). ``t_s`` is a float (arrays of shape (3,) come back) or an
array of
N times (arrays of shape (N, 3) come back); yaw fields are floats or shape (N,). All derivatives
are analytic (no differencing).

Implementations:

* ``Lissajous`` — per axis ``p_i(t) = c_i + A_i·sin(ω_i·t + φ_i)``, hence
  ``v_i = A_i ω_i cos(·)``, ``a_i = −A_i ω_i² sin(·)``, ``j_i = −A_i ω_i³ cos(·)``.
  The paper's figure-8 (eqs. 4–6) is the default: x = 2 sin(0.5 t), y = 2 sin(t),
  z = 1.0 + 0.3 sin(0.5 t). ``Lissajous.circle(...)`` gives a horizontal circle.
* ``Hover`` — a fixed point; all derivatives zero.

Yaw is a constant field (``yaw_rad``, 0 by default): yaw rate 0.

``preview(trajectory, t0_s, steps, dt_s)`` builds the ``ReferencePreview`` the controllers take:
rows at t0 + i·dt for i = 0..steps−1, from one vectorised ``sample`` call. When t0 lies on the
control grid (within ``GRID_SNAP_TOLERANCE`` steps of k·dt) the row times are computed as
(k + i)·dt — the very floats the simulation clock t = k·dt produces, so row i of the preview at
step k equals row 0 at step k + i bit for bit. Time is never accumulated.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, fields
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike

from quadcosim.contract import ReferencePreview

GRID_SNAP_TOLERANCE = 1e-6
"""How close (in control steps) t0/dt must be to an integer k for preview rows to be (k+i)·dt."""

FIGURE8_CENTER_M = (0.0, 0.0, 1.0)
FIGURE8_AMPLITUDE_M = (2.0, 2.0, 0.3)
FIGURE8_ANGULAR_RATE_RAD_S = (0.5, 1.0, 0.5)
FIGURE8_PHASE_RAD = (0.0, 0.0, 0.0)
HOVER_POSITION_M = (0.0, 0.0, 1.0)
CIRCLE_RADIUS_M = 2.0
CIRCLE_ANGULAR_RATE_RAD_S = 0.5


@dataclass(frozen=True, slots=True)
class TrajectorySample:
    """Reference at one time (arrays (3,), floats) or N times (arrays (N, 3), (N,)).

    World frame, z up. Units: m, m/s, m/s², m/s³, rad, rad/s.
    """

    time_s: np.ndarray | float
    position_m: np.ndarray
    velocity_m_s: np.ndarray
    acceleration_m_s2: np.ndarray
    jerk_m_s3: np.ndarray
    yaw_rad: np.ndarray | float
    yaw_rate_rad_s: np.ndarray | float


class Trajectory(Protocol):
    """What every reference trajectory provides."""

    def sample(self, t_s: float | ArrayLike) -> TrajectorySample:
        """Reference at time(s) t_s [s]."""


def _vector3(name: str, value: Sequence[float]) -> np.ndarray:
    array = np.asarray(value, dtype=float)
    if array.shape != (3,) or not np.all(np.isfinite(array)):
        raise ValueError(f"{name} must be 3 finite numbers, got {value!r}")
    return array


def _finite(name: str, value: float) -> float:
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return float(value)


def _times(t_s: float | ArrayLike) -> tuple[np.ndarray, bool]:
    """Times as a 1-D float array and whether the input was a scalar."""
    t = np.asarray(t_s, dtype=float)
    if t.ndim > 1:
        raise ValueError(f"t_s must be a scalar or a 1-D array, got shape {t.shape}")
    return np.atleast_1d(t), t.ndim == 0


def _constant_yaw(yaw_rad: float, t: np.ndarray, scalar: bool) -> tuple:
    if scalar:
        return float(t[0]), yaw_rad, 0.0
    return t, np.full(t.shape, yaw_rad), np.zeros(t.shape)


@dataclass(frozen=True, slots=True)
class Lissajous:
    """Per-axis sinusoid p_i(t) = center_i + amplitude_i·sin(ω_i·t + phase_i); constant yaw.

    Defaults are the paper's figure-8 (eqs. 4–6). Units: m, m, rad/s, rad, rad.
    """

    center_m: tuple[float, float, float] = FIGURE8_CENTER_M
    amplitude_m: tuple[float, float, float] = FIGURE8_AMPLITUDE_M
    angular_rate_rad_s: tuple[float, float, float] = FIGURE8_ANGULAR_RATE_RAD_S
    phase_rad: tuple[float, float, float] = FIGURE8_PHASE_RAD
    yaw_rad: float = 0.0
    _coefficients: tuple = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        center = _vector3("center_m", self.center_m)
        amplitude = _vector3("amplitude_m", self.amplitude_m)
        rate = _vector3("angular_rate_rad_s", self.angular_rate_rad_s)
        phase = _vector3("phase_rad", self.phase_rad)
        if np.any(amplitude < 0.0):
            raise ValueError(f"amplitude_m must be >= 0, got {self.amplitude_m!r}")
        _finite("yaw_rad", self.yaw_rad)
        for name, array in (
            ("center_m", center),
            ("amplitude_m", amplitude),
            ("angular_rate_rad_s", rate),
            ("phase_rad", phase),
        ):
            object.__setattr__(self, name, tuple(float(v) for v in array))
        object.__setattr__(self, "yaw_rad", float(self.yaw_rad))
        # A·ω^n for n = 0..3, precomputed so sample() is a handful of array operations.
        scaled = tuple(amplitude * rate**n for n in range(4))
        object.__setattr__(self, "_coefficients", (center, rate, phase, scaled))

    @classmethod
    def circle(
        cls,
        radius_m: float = CIRCLE_RADIUS_M,
        angular_rate_rad_s: float = CIRCLE_ANGULAR_RATE_RAD_S,
        center_m: Sequence[float] = FIGURE8_CENTER_M,
        yaw_rad: float = 0.0,
    ) -> Lissajous:
        """Horizontal circle x = cx + r·cos(ω t), y = cy + r·sin(ω t), z = cz.

        Starts at (cx + r, cy, cz); ω > 0 is counter-clockwise seen from above.
        """
        if not radius_m > 0.0:
            raise ValueError(f"radius_m must be > 0, got {radius_m!r}")
        rate = _finite("angular_rate_rad_s", angular_rate_rad_s)
        if rate == 0.0:
            raise ValueError(f"angular_rate_rad_s must be non-zero, got {angular_rate_rad_s!r}")
        sign = math.copysign(1.0, rate)
        # r·cos(ωt) = r·sin(ωt + π/2); for ω < 0 use |ω| and flip y: sin(−|ω|t) = sin(|ω|t + π).
        return cls(
            center_m=tuple(center_m),
            amplitude_m=(radius_m, radius_m, 0.0),
            angular_rate_rad_s=(abs(rate), abs(rate), 0.0),
            phase_rad=(math.pi / 2.0, 0.0 if sign > 0 else math.pi, 0.0),
            yaw_rad=yaw_rad,
        )

    def sample(self, t_s: float | ArrayLike) -> TrajectorySample:
        """Position and its first three derivatives at t_s [s] (float or (N,) array)."""
        t, scalar = _times(t_s)
        center, rate, phase, (a0, a1, a2, a3) = self._coefficients
        angle = t[:, None] * rate + phase
        sin, cos = np.sin(angle), np.cos(angle)
        rows = (center + a0 * sin, a1 * cos, -a2 * sin, -a3 * cos)
        if scalar:
            rows = tuple(r[0] for r in rows)
        time, yaw, yaw_rate = _constant_yaw(self.yaw_rad, t, scalar)
        return TrajectorySample(time, *rows, yaw, yaw_rate)


@dataclass(frozen=True, slots=True)
class Hover:
    """Hold a fixed world position [m] with constant yaw [rad]."""

    position_m: tuple[float, float, float] = HOVER_POSITION_M
    yaw_rad: float = 0.0

    def __post_init__(self) -> None:
        position = _vector3("position_m", self.position_m)
        _finite("yaw_rad", self.yaw_rad)
        object.__setattr__(self, "position_m", tuple(float(v) for v in position))
        object.__setattr__(self, "yaw_rad", float(self.yaw_rad))

    def sample(self, t_s: float | ArrayLike) -> TrajectorySample:
        """The fixed point and zero derivatives at t_s [s] (float or (N,) array)."""
        t, scalar = _times(t_s)
        shape = (3,) if scalar else (len(t), 3)
        position = np.broadcast_to(np.asarray(self.position_m), shape).copy()
        zeros = [np.zeros(shape) for _ in range(3)]
        time, yaw, yaw_rate = _constant_yaw(self.yaw_rad, t, scalar)
        return TrajectorySample(time, position, *zeros, yaw, yaw_rate)


def preview_times(t0_s: float, steps: int, dt_s: float) -> np.ndarray:
    """Row times t0 + i·dt, i = 0..steps−1, as (k + i)·dt when t0 is on the dt grid."""
    if not (isinstance(steps, int | np.integer) and steps >= 1):
        raise ValueError(f"steps must be an integer >= 1, got {steps!r}")
    if not (math.isfinite(dt_s) and dt_s > 0.0):
        raise ValueError(f"dt_s must be > 0, got {dt_s!r}")
    if not math.isfinite(t0_s):
        raise ValueError(f"t0_s must be finite, got {t0_s!r}")
    offsets = np.arange(int(steps), dtype=float)
    k = round(t0_s / dt_s)
    if abs(t0_s / dt_s - k) <= GRID_SNAP_TOLERANCE:
        return (k + offsets) * dt_s
    return t0_s + offsets * dt_s


def preview(trajectory: Trajectory, t0_s: float, steps: int, dt_s: float) -> ReferencePreview:
    """The reference for the next `steps` control steps from t0_s [s], period dt_s [s].

    Row 0 is the current step. One vectorised ``sample`` call, no per-row loop.
    """
    sample = trajectory.sample(preview_times(t0_s, steps, dt_s))
    return ReferencePreview(*(getattr(sample, f.name) for f in fields(ReferencePreview)))
