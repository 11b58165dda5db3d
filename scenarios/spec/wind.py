"""Disturbance forces on the vehicle: the wind-model contract and the deterministic models.

Contract: ``force_n(t_s: float, position_m: ndarray(3)) -> ndarray(3)``, the external force in
newtons, world frame (x, y horizontal, z up), acting on the vehicle at time t_s [s]. The
simulation calls it once per control step at t = k·Ts and holds the value (zero-order hold) over
the step, into the FMU inputs Fx, Fy, Fz. Every call returns a fresh array the caller may keep.

* ``PulseForce`` — ``amplitude_n`` on exactly [start_s, start_s + duration_s), zero elsewhere. Both
  edges are shifted down by ``TIME_TOLERANCE_S`` so that grid times t = k·Ts that land a rounding
  error off an edge count as on it: with Ts = 0.01, start 8.0 and duration 0.5 the pulse is on at
  k = 800..849 (50 steps) and off at k = 850.
* ``ConstantForce`` — ``bias_n`` at every time.
* ``ForceSum`` — the sum of several models (no models: zero force).
* ``DrydenForce`` (in ``dryden.py``) — seeded Dryden turbulence.

Positions are accepted for the contract's sake; these models do not depend on them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

TIME_TOLERANCE_S = 1e-9
"""Edge tolerance of PulseForce: far below a control step, far above float rounding of k·Ts."""


class WindModel(Protocol):
    """Anything that gives the external force on the vehicle."""

    def force_n(self, t_s: float, position_m: np.ndarray) -> np.ndarray:
        """External force [N], world frame, shape (3,), at time t_s [s] and position [m]."""


def force_vector(name: str, value: Sequence[float]) -> np.ndarray:
    """`value` as a finite (3,) float array, or ValueError naming `name`."""
    array = np.asarray(value, dtype=float)
    if array.shape != (3,) or not np.all(np.isfinite(array)):
        raise ValueError(f"{name} must be 3 finite numbers, got {value!r}")
    return array


@dataclass(frozen=True, slots=True)
class ConstantForce:
    """A constant force [N], world frame (a mean wind's drag, a bias)."""

    bias_n: tuple[float, float, float] = (0.0, 0.0, 0.0)
    _array: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        array = force_vector("bias_n", self.bias_n)
        object.__setattr__(self, "bias_n", tuple(float(v) for v in array))
        object.__setattr__(self, "_array", array)

    def force_n(self, t_s: float, position_m: np.ndarray) -> np.ndarray:
        """The constant force [N], shape (3,)."""
        return self._array.copy()


@dataclass(frozen=True, slots=True)
class PulseForce:
    """A rectangular pulse: `amplitude_n` [N] (world frame) on [start_s, start_s + duration_s).

    Defaults are the paper's pulse: [3.0, 2.0, 1.5] N from 8.0 s for 0.5 s.
    """

    amplitude_n: tuple[float, float, float] = (3.0, 2.0, 1.5)
    start_s: float = 8.0
    duration_s: float = 0.5
    _array: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        array = force_vector("amplitude_n", self.amplitude_n)
        if not (math.isfinite(self.start_s) and self.start_s >= 0.0):
            raise ValueError(f"start_s must be >= 0, got {self.start_s!r}")
        if not (math.isfinite(self.duration_s) and self.duration_s > 0.0):
            raise ValueError(f"duration_s must be > 0, got {self.duration_s!r}")
        object.__setattr__(self, "amplitude_n", tuple(float(v) for v in array))
        object.__setattr__(self, "start_s", float(self.start_s))
        object.__setattr__(self, "duration_s", float(self.duration_s))
        object.__setattr__(self, "_array", array)

    @property
    def end_s(self) -> float:
        """First time the pulse is off again, s."""
        return self.start_s + self.duration_s

    def is_active(self, t_s: float) -> bool:
        """Whether the pulse acts at t_s [s] (edges shifted down by TIME_TOLERANCE_S)."""
        return self.start_s - TIME_TOLERANCE_S <= t_s < self.end_s - TIME_TOLERANCE_S

    def force_n(self, t_s: float, position_m: np.ndarray) -> np.ndarray:
        """`amplitude_n` while active, else zeros [N], shape (3,)."""
        return self._array.copy() if self.is_active(t_s) else np.zeros(3)


@dataclass(frozen=True, slots=True)
class ForceSum:
    """The sum of several wind models' forces; with no models, zero force."""

    models: tuple[WindModel, ...] = ()

    def force_n(self, t_s: float, position_m: np.ndarray) -> np.ndarray:
        """Sum of the models' forces [N], world frame, shape (3,)."""
        total = np.zeros(3)
        for model in self.models:
            total += model.force_n(t_s, position_m)
        return total
