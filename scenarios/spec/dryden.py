"""Dryden turbulence as a seeded, exactly discretised Gaussian disturbance force.

Model: MIL-F-8785C Dryden forms (the specification MATLAB's Dryden blocks default to), with
T = L/V (scale length over airspeed):

    longitudinal  H_u(s) = σ_u·sqrt(2 L_u/(π V)) · 1 / (1 + T_u s)
    lateral       H_v(s) = σ_v·sqrt(L_v/(π V))   · (1 + √3 T_v s) / (1 + T_v s)²
    vertical      H_w(s) = σ_w·sqrt(L_w/(π V))   · (1 + √3 T_w s) / (1 + T_w s)²

mapped to the world axes x ← u (longitudinal), y ← v (lateral), z ← w (vertical). Their
autocorrelations are R_u(τ) = σ² e^{−|τ|/T_u} and R_{v,w}(τ) = σ² (1 − |τ|/(2T)) e^{−|τ|/T}.

Intensity: the paper's continuous disturbance is "Gaussian white noise, mean 0, std 0.5 N" shaped
by the Dryden model, so Dryden sets the spectrum (the correlation) and the paper sets the size:
each axis' filter gain is normalised so that the *output force* has RMS σ = ``std_n`` (0.5 N per
axis by default). The specification's own intensity ratios (σ_u/σ_w) are not used.

Scale lengths: MIL-F-8785C low-altitude model (h < 1000 ft): L_w = h,
L_u = L_v = h / (0.177 + 0.000823 h)^1.2 with h in feet. At the paper's h = 1 m these give
L_w = 1.0 m and L_u = L_v ≈ 7.8 m — small but physical (gusts near the ground are about as large
as the height), so they are used as they are; h must be > 0 (L → 0 as h → 0). Default airspeed
V = 2.0 m/s: the figure-8's ground speed is 0.5–2.2 m/s. Correlation times T = L/V: ≈ 3.9 s on
x and y, 0.5 s on z.

Discretisation: each filter is realised in Jordan form (upper-triangular A, noise into the last
state) and discretised exactly for the step dt by Van Loan's method: Φ = e^{A dt},
Q_d = ∫₀^dt e^{Aτ} B Bᵀ e^{Aᵀτ} dτ, driven by unit-variance discrete white noise
w_k = chol(Q_d)·ε_k.
The first state is drawn from the stationary covariance P (A P + P Aᵀ + B Bᵀ = 0), so the samples
f_k = F(k·dt) are exactly the continuous stationary process at the grid times, with the model's
RMS and correlation for any dt, from t = 0 on. The simulation holds f_k over step k.

Determinism: the force sequence is a pure function of (spec, dt, seed): a numpy Generator seeded
with ``seed`` (an int or a tuple of ints) draws the initial state, then the noise step by step.
It is generated lazily in blocks (or up front with ``precompute_steps``); the block sizes do not
change the values.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

M_PER_FT = 0.3048
LOW_ALTITUDE_LIMIT_FT = 1000.0
DEFAULT_STD_N = 0.5
DEFAULT_AIRSPEED_M_S = 2.0
DEFAULT_ALTITUDE_M = 1.0
BLOCK_STEPS = 8192
"""Smallest number of steps generated at a time when the sequence is extended lazily."""
STEP_INDEX_TOLERANCE = 1e-6
"""Fraction of a step by which t/dt may fall short of an integer and still count as that step."""


def low_altitude_scale_lengths_m(altitude_m: float) -> tuple[float, float, float]:
    """MIL-F-8785C low-altitude scale lengths (L_u, L_v, L_w) [m] at altitude_m [m] (< 1000 ft)."""
    h_ft = altitude_m / M_PER_FT
    if not (math.isfinite(altitude_m) and 0.0 < h_ft < LOW_ALTITUDE_LIMIT_FT):
        raise ValueError(f"altitude_m must be > 0 and below 1000 ft (304.8 m), got {altitude_m!r}")
    horizontal_m = h_ft / (0.177 + 0.000823 * h_ft) ** 1.2 * M_PER_FT
    return (horizontal_m, horizontal_m, float(altitude_m))


def _per_axis(name: str, value: float | Sequence[float]) -> tuple[float, float, float]:
    array = (
        np.broadcast_to(np.asarray(value, dtype=float), (3,))
        if np.ndim(value) == 0
        else np.asarray(value, dtype=float)
    )
    if array.shape != (3,) or not np.all(np.isfinite(array)):
        raise ValueError(f"{name} must be a finite number or 3 of them, got {value!r}")
    return tuple(float(v) for v in array)


@dataclass(frozen=True, slots=True)
class DrydenSpec:
    """Dryden turbulence parameters: output RMS per axis [N], airspeed [m/s], scale lengths [m].

    Axes x, y, z use the longitudinal, lateral and vertical forms. Defaults: 0.5 N per axis,
    V = 2.0 m/s, MIL-F-8785C low-altitude scale lengths at h = 1.0 m.
    """

    std_n: float | tuple[float, float, float] = DEFAULT_STD_N
    airspeed_m_s: float = DEFAULT_AIRSPEED_M_S
    scale_length_m: tuple[float, float, float] = low_altitude_scale_lengths_m(DEFAULT_ALTITUDE_M)

    def __post_init__(self) -> None:
        std = _per_axis("std_n", self.std_n)
        if min(std) < 0.0:
            raise ValueError(f"std_n must be >= 0, got {self.std_n!r}")
        if not (math.isfinite(self.airspeed_m_s) and self.airspeed_m_s > 0.0):
            raise ValueError(f"airspeed_m_s must be > 0, got {self.airspeed_m_s!r}")
        lengths = _per_axis("scale_length_m", self.scale_length_m)
        if min(lengths) <= 0.0:
            raise ValueError(f"scale_length_m must be > 0, got {self.scale_length_m!r}")
        object.__setattr__(self, "std_n", std)
        object.__setattr__(self, "airspeed_m_s", float(self.airspeed_m_s))
        object.__setattr__(self, "scale_length_m", lengths)

    @classmethod
    def at_altitude(
        cls,
        altitude_m: float = DEFAULT_ALTITUDE_M,
        std_n: float | Sequence[float] = DEFAULT_STD_N,
        airspeed_m_s: float = DEFAULT_AIRSPEED_M_S,
    ) -> DrydenSpec:
        """Spec with the MIL-F-8785C low-altitude scale lengths at altitude_m [m]."""
        return cls(std_n, airspeed_m_s, low_altitude_scale_lengths_m(altitude_m))

    @property
    def time_constant_s(self) -> tuple[float, float, float]:
        """T = L/V per axis, s (the correlation time of the longitudinal form)."""
        return tuple(length / self.airspeed_m_s for length in self.scale_length_m)


def shaping_filter(order: int, time_constant_s: float) -> tuple[np.ndarray, ...]:
    """Unit-gain Dryden filter (A, B, C) in Jordan form: order 1 (longitudinal) or 2.

    Order 1: 1/(1 + T s). Order 2: (1 + √3 T s)/(1 + T s)² = √3/(1+Ts) + (1−√3)/(1+Ts)², realised
    as x2' = p x2 + u, x1' = p x1 + x2 with p = −1/T, y = (1−√3)/T²·x1 + √3/T·x2.
    """
    pole = -1.0 / time_constant_s
    if order == 1:
        return np.array([[pole]]), np.array([[1.0]]), np.array([[1.0 / time_constant_s]])
    if order == 2:
        a = np.array([[pole, 1.0], [0.0, pole]])
        root3 = math.sqrt(3.0)
        c = np.array([[(1.0 - root3) / time_constant_s**2, root3 / time_constant_s]])
        return a, np.array([[0.0], [1.0]]), c
    raise ValueError(f"order must be 1 or 2, got {order!r}")


def van_loan(a: np.ndarray, b: np.ndarray, dt_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact discretisation of x' = A x + B w (w unit white noise) over dt_s: (Φ, Q_d)."""
    n = a.shape[0]
    block = np.zeros((2 * n, 2 * n))
    block[:n, :n] = -a
    block[:n, n:] = b @ b.T
    block[n:, n:] = a.T
    from scipy.linalg import expm  # scipy loads only when a Dryden wind is flown

    exponential = expm(block * dt_s)
    phi = exponential[n:, n:].T
    q_d = phi @ exponential[:n, n:]
    return phi, 0.5 * (q_d + q_d.T)


class DrydenForce:
    """Seeded Dryden turbulence force [N], world frame, on the dt_s grid (zero-order hold).

    ``force_n(t, position)`` returns sample k = floor(t/dt) (within STEP_INDEX_TOLERANCE); the
    sequence is generated lazily and deterministically, or up front for ``precompute_steps``.
    """

    def __init__(
        self, spec: DrydenSpec, dt_s: float, seed: int | Sequence[int], precompute_steps: int = 0
    ) -> None:
        if not (math.isfinite(dt_s) and dt_s > 0.0):
            raise ValueError(f"dt_s must be > 0, got {dt_s!r}")
        self.spec = spec
        self.dt_s = float(dt_s)
        self.seed = seed
        blocks = [
            shaping_filter(order, t)
            for order, t in zip((1, 2, 2), spec.time_constant_s, strict=True)
        ]
        from scipy.linalg import block_diag, cholesky, solve_continuous_lyapunov

        a = block_diag(*(blk[0] for blk in blocks))
        b = block_diag(*(blk[1] for blk in blocks))
        stationary = solve_continuous_lyapunov(a, -b @ b.T)
        gains = [
            std / math.sqrt((c @ p @ c.T).item())
            for std, c, p in zip(
                spec.std_n,
                (blk[2] for blk in blocks),
                _diagonal_blocks(stationary, blocks),
                strict=True,
            )
        ]
        self._output = block_diag(*(g * blk[2] for g, blk in zip(gains, blocks, strict=True)))
        phi, q_d = van_loan(a, b, self.dt_s)
        self._phi = np.triu(phi)  # exactly triangular: drop expm's round-off below the diagonal
        self._noise_factor = cholesky(q_d, lower=True)
        self._rng = np.random.default_rng(seed)
        self._state = cholesky(stationary, lower=True) @ self._rng.standard_normal(a.shape[0])
        self._forces = np.empty((0, 3))
        self._ensure(precompute_steps)

    def force_n(self, t_s: float, position_m: np.ndarray) -> np.ndarray:
        """Turbulence force [N], shape (3,), held over [k·dt, (k+1)·dt) for k = floor(t/dt)."""
        if not t_s >= 0.0:
            raise ValueError(f"t_s must be >= 0, got {t_s!r}")
        k = math.floor(t_s / self.dt_s + STEP_INDEX_TOLERANCE)
        if k >= len(self._forces):
            self._ensure(k + 1)
        return self._forces[k].copy()

    def sequence(self, steps: int) -> np.ndarray:
        """The first `steps` force samples, shape (steps, 3), N."""
        self._ensure(steps)
        return self._forces[:steps].copy()

    def _ensure(self, steps: int) -> None:
        while len(self._forces) < steps:
            block = self._generate(max(BLOCK_STEPS, len(self._forces)))
            self._forces = np.concatenate([self._forces, block])

    def _generate(self, steps: int) -> np.ndarray:
        """Next `steps` samples of x_k = Φ x_{k−1} + w_k, solved row by row of triangular Φ."""
        n = len(self._state)
        noise = self._rng.standard_normal((steps, n)) @ self._noise_factor.T
        states = np.empty((steps, n))
        for i in reversed(range(n)):
            drive = noise[:, i]
            coupling = self._phi[i, i + 1 :]
            if np.any(coupling):
                previous = np.vstack([self._state[None, i + 1 :], states[:-1, i + 1 :]])
                drive = drive + previous @ coupling
            pole = self._phi[i, i]
            states[:, i] = first_order_recursion(drive, float(pole), float(self._state[i]))
        self._state = states[-1].copy()
        return states @ self._output.T


def _diagonal_blocks(matrix: np.ndarray, blocks: list) -> list[np.ndarray]:
    """The diagonal sub-blocks of `matrix` matching the sizes of the filter blocks."""
    out, start = [], 0
    for blk in blocks:
        size = blk[0].shape[0]
        out.append(matrix[start : start + size, start : start + size])
        start += size
    return out


def first_order_recursion(drive: np.ndarray, pole: float, initial: float) -> np.ndarray:
    """y_k = drive_k + pole * y_{k-1}, y_{-1} = initial: the operations, in the order,
    of scipy.signal.lfilter([1], [1, -pole], drive, zi=[pole * initial]), without importing
    scipy.signal (0.7 s) for one filter."""
    out, previous = [], initial
    for value in drive.tolist():
        previous = value + pole * previous
        out.append(previous)
    return np.array(out)
