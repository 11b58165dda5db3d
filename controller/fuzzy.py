"""Mamdani fuzzy inference (scikit-fuzzy) for PID gain increments and the MPC fusion weight alpha.

Paper §2.2; docs/controllers.md, "Fuzzy module". Inputs are the *normalised* tracking error and
its rate,

    e_n    = clip(e / error_scale_m, -1, 1)                e [m]
    edot_n = clip(edot / error_rate_scale_m_s, -1, 1)      edot [m/s]

each with seven triangular sets NB NM NS ZO PS PM PB evenly spaced over [-1, 1] (peaks at k/3; the
edge sets are half triangles). The outputs dKp, dKi, dKd (K = K0 + dK, K0 = Kp 4.500, Ki 0.800,
Kd 2.100 held by the PID) and alpha (u = alpha*u_mpc + (1 - alpha)*u_pid) have seven triangular sets
each, evenly spaced over the configured range. 49 rules, one per (e, edot) pair, each setting all
four outputs; AND = min, aggregation = max, centroid defuzzification.

Intended use by the controller: per axis with the signed error e_i = ref_i - pos_i and its rate
for the gain increments; once with the error norm e = |e_pos| >= 0 and d|e|/dt for alpha.

Design decisions:
- error_scale_m = 0.30: |e| >= 0.24 m (e_n >= 0.8) counts as large. That is the error of a
  badly tracking PID on the figure-8 (paper: max 0.487 m) and of the pulse wind (0.13-0.31 m);
  a well tracking flight (max ~0.1 m) stays in ZO/PS, so gains are adapted, not saturated.
- error_rate_scale_m_s = 1.0: an error of 0.30 m decaying at the position loop's natural
  frequency sqrt(Kp0) = 2.1 rad/s changes at ~0.64 m/s, so 1.0 m/s saturates only on fast
  transients; it is also the reference's peak x speed.
- Every table is point symmetric, T(e, edot) = T(-e, -edot), so it depends on |e| and on
  whether |e| grows (sign(e)*edot > 0) or shrinks; the same alpha table then serves the norm
  call (e >= 0) and a signed call alike.
- Output ranges: dKp [-1.5, 1.5], dKi [-0.4, 0.4], dKd [-0.7, 0.7], alpha [0.30, 0.80]. A centroid
  never reaches the outer peak of an edge set: the reachable range is the universe shrunk by
  span/18 at each end, dKp [-1.33, 1.33], dKi [-0.36, 0.36], dKd [-0.62, 0.62] (all gains stay
  positive) and alpha [0.328, 0.772]. With alpha on [0.30, 0.80] the paper's two regimes are
  the bottom and top of the reachable range: alpha ~0.33-0.38 when small and steady, ~0.72-0.77
  when large, and alpha can never leave the paper's 0.3-0.8 band.
- Every set of every output must appear in its rule table (checked): an unused set has no
  effect in Mamdani inference, and scikit-fuzzy 0.5.0 fails on one when evaluating arrays.

scikit-fuzzy 0.5.0 notes: ControlSystemSimulation takes numpy arrays (rules vectorised, the
defuzzification loops per point): ~1.5 ms per point against ~40-55 ms for one scalar compute().
Building the ControlSystem takes ~1 s (its addrule is quadratic in the rule count). With
numpy >= 2.4 its compute() raises a DeprecationWarning (np.maximum with a positional `out`),
silenced around that one call. The real-time path uses fuzzy_table.FuzzyTable instead.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

if TYPE_CHECKING:  # skfuzzy is imported lazily: ~1 s and matplotlib, not needed with a cached table
    from skfuzzy.control import ControlSystem
    from skfuzzy.control.fuzzyvariable import FuzzyVariable

SET_NAMES = ("NB", "NM", "NS", "ZO", "PS", "PM", "PB")
"""Fuzzy set names, lowest to highest, for every input and output (alpha: NB = lowest weight)."""
INPUT_LABELS = ("e", "edot")
OUTPUT_LABELS = ("delta_kp", "delta_ki", "delta_kd", "alpha")
NORMALISED_LIMIT = 1.0
"""Normalised inputs live in [-NORMALISED_LIMIT, NORMALISED_LIMIT]."""

RuleTable = tuple[tuple[str, ...], ...]

# Rule tables: row = e set, column = edot set, both in SET_NAMES order (NB ... PB).
# For e > 0, the left columns mean |e| shrinking, the right ones |e| growing.
#                    edot:  NB    NM    NS    ZO    PS    PM    PB
DELTA_KP_RULES: RuleTable = (
    ("PB", "PB", "PB", "PB", "PM", "PM", "PS"),  # e NB
    ("PB", "PB", "PM", "PM", "PS", "PS", "ZO"),  # e NM
    ("PM", "PM", "PS", "PS", "ZO", "NM", "NB"),  # e NS
    ("NM", "NS", "ZO", "ZO", "ZO", "NS", "NM"),  # e ZO
    ("NB", "NM", "ZO", "PS", "PS", "PM", "PM"),  # e PS
    ("ZO", "PS", "PS", "PM", "PM", "PB", "PB"),  # e PM
    ("PS", "PM", "PM", "PB", "PB", "PB", "PB"),  # e PB
)
"""dKp: up at large |e| (fast response), down when a small |e| shrinks fast (overshoot ahead)."""
DELTA_KI_RULES: RuleTable = (
    ("NB", "NB", "NM", "NM", "NM", "NB", "NB"),  # e NB
    ("NB", "NM", "NS", "ZO", "NS", "NS", "NM"),  # e NM
    ("NM", "NS", "PS", "PB", "PM", "ZO", "NS"),  # e NS
    ("ZO", "PS", "PM", "PM", "PM", "PS", "ZO"),  # e ZO
    ("NS", "ZO", "PM", "PB", "PS", "NS", "NM"),  # e PS
    ("NM", "NS", "NS", "ZO", "NS", "NM", "NB"),  # e PM
    ("NB", "NB", "NM", "NM", "NM", "NB", "NB"),  # e PB
)
"""dKi: down at large |e| (no windup), up at a small steady offset (e.g. bias wind)."""
DELTA_KD_RULES: RuleTable = (
    ("NB", "NB", "NB", "NM", "NS", "ZO", "PS"),  # e NB
    ("NB", "NM", "NM", "NS", "ZO", "PS", "PM"),  # e NM
    ("NM", "NS", "NS", "ZO", "PS", "PM", "PB"),  # e NS
    ("PB", "PM", "PS", "ZO", "PS", "PM", "PB"),  # e ZO
    ("PB", "PM", "PS", "ZO", "NS", "NS", "NM"),  # e PS
    ("PM", "PS", "ZO", "NS", "NM", "NM", "NB"),  # e PM
    ("PS", "ZO", "NS", "NM", "NB", "NB", "NB"),  # e PB
)
"""dKd: down at large |e|, up when the error closes fast or crosses zero fast (damp overshoot)."""
ALPHA_RULES: RuleTable = (
    ("PB", "PB", "PB", "PB", "PB", "PM", "PM"),  # e NB
    ("PB", "PB", "PM", "PM", "PM", "PM", "PM"),  # e NM
    ("PM", "PS", "NS", "NM", "NM", "NM", "NS"),  # e NS
    ("ZO", "NS", "NM", "NB", "NM", "NS", "ZO"),  # e ZO
    ("NS", "NM", "NM", "NM", "NS", "PS", "PM"),  # e PS
    ("PM", "PM", "PM", "PM", "PM", "PB", "PB"),  # e PM
    ("PM", "PM", "PB", "PB", "PB", "PB", "PB"),  # e PB
)
"""alpha: high (MPC) at large |e| or a fast growing |e|, low (PID) when small and steady."""


class FuzzyGains(NamedTuple):
    """One inference result: PID gain increments and the MPC fusion weight (floats or arrays)."""

    delta_kp: float | np.ndarray
    delta_ki: float | np.ndarray
    delta_kd: float | np.ndarray
    alpha: float | np.ndarray


@dataclass(frozen=True)
class FuzzyConfig:
    """Everything the fuzzy system and its lookup table are built from."""

    error_scale_m: float = 0.30
    """Error [m] that maps to e_n = 1."""
    error_rate_scale_m_s: float = 1.0
    """Error rate [m/s] that maps to edot_n = 1."""
    delta_kp_range: tuple[float, float] = (-1.5, 1.5)
    """dKp universe [(m/s^2)/m]."""
    delta_ki_range: tuple[float, float] = (-0.4, 0.4)
    """dKi universe [(m/s^2)/(m s)]."""
    delta_kd_range: tuple[float, float] = (-0.7, 0.7)
    """dKd universe [(m/s^2)/(m/s)]."""
    alpha_range: tuple[float, float] = (0.30, 0.80)
    """alpha universe [-]."""
    universe_points: int = 301
    """Samples per fuzzy universe; (n - 1) divisible by 6 so every set breakpoint is a sample."""
    table_cells_per_interval: int = 12
    """Lookup table: grid cells per input axis between neighbouring set peaks (even)."""
    table_grading: float = 0.05
    """Lookup table: node clustering toward set peaks, as a fraction of the peak spacing;
    smaller clusters more, large values give a uniform grid (see fuzzy_table.grid_nodes)."""
    delta_kp_rules: RuleTable = DELTA_KP_RULES
    delta_ki_rules: RuleTable = DELTA_KI_RULES
    delta_kd_rules: RuleTable = DELTA_KD_RULES
    alpha_rules: RuleTable = ALPHA_RULES

    def __post_init__(self) -> None:
        for label in OUTPUT_LABELS:  # lists are accepted; stored as tuples (hashable, frozen)
            object.__setattr__(self, f"{label}_range", tuple(getattr(self, f"{label}_range")))
            object.__setattr__(
                self, f"{label}_rules", tuple(tuple(row) for row in getattr(self, f"{label}_rules"))
            )
        for name in ("error_scale_m", "error_rate_scale_m_s"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise ValueError(f"FuzzyConfig.{name} must be a finite number > 0, got {value!r}")
        for label in OUTPUT_LABELS:
            bounds = getattr(self, f"{label}_range")
            if not (
                len(bounds) == 2 and all(math.isfinite(b) for b in bounds) and bounds[0] < bounds[1]
            ):
                raise ValueError(
                    f"FuzzyConfig.{label}_range must be finite (low, high) with "
                    f"low < high, got {bounds!r}"
                )
            _check_rule_table(label, self.rules(label))
        n = self.universe_points
        if not isinstance(n, int) or n < 13 or (n - 1) % 6:
            raise ValueError(
                f"FuzzyConfig.universe_points must be an int >= 13 with (n - 1) "
                f"divisible by 6, got {n!r}"
            )
        m = self.table_cells_per_interval
        if not isinstance(m, int) or m < 2 or m % 2:
            raise ValueError(
                f"FuzzyConfig.table_cells_per_interval must be an even int >= 2, got {m!r}"
            )
        grading = self.table_grading
        if not (isinstance(grading, int | float) and math.isfinite(grading) and grading > 0):
            raise ValueError(
                f"FuzzyConfig.table_grading must be a finite number > 0, got {grading!r}"
            )

    def output_range(self, label: str) -> tuple[float, float]:
        """(low, high) universe of output `label` (one of OUTPUT_LABELS)."""
        low, high = getattr(self, f"{_output_key(label)}_range")
        return float(low), float(high)

    def rules(self, label: str) -> RuleTable:
        """7x7 rule table of output `label`: rows e, columns edot, in SET_NAMES order."""
        return getattr(self, f"{_output_key(label)}_rules")

    def normalise(self, error_m: float, error_rate_m_s: float) -> tuple[float, float]:
        """(e_n, edot_n) from a physical error [m] and rate [m/s], clipped to [-1, 1]."""
        if error_m != error_m:
            raise ValueError(f"fuzzy input error_m is NaN, got {error_m!r}")
        if error_rate_m_s != error_rate_m_s:
            raise ValueError(f"fuzzy input error_rate_m_s is NaN, got {error_rate_m_s!r}")
        lim = NORMALISED_LIMIT
        e_n = min(lim, max(-lim, error_m / self.error_scale_m))
        edot_n = min(lim, max(-lim, error_rate_m_s / self.error_rate_scale_m_s))
        return e_n, edot_n


def _output_key(label: str) -> str:
    if label not in OUTPUT_LABELS:
        raise ValueError(f"unknown fuzzy output {label!r}, expected one of {OUTPUT_LABELS}")
    return label


def _check_rule_table(label: str, table: RuleTable) -> None:
    n = len(SET_NAMES)
    if len(table) != n or any(len(row) != n for row in table):
        raise ValueError(f"FuzzyConfig.{label}_rules must be {n}x{n} (rows e, columns edot)")
    for i, row in enumerate(table):
        for j, name in enumerate(row):
            if name not in SET_NAMES:
                raise ValueError(
                    f"FuzzyConfig.{label}_rules[{i}][{j}] = {name!r} is not one of {SET_NAMES}"
                )
    unused = [name for name in SET_NAMES if not any(name in row for row in table)]
    if unused:
        raise ValueError(f"FuzzyConfig.{label}_rules uses no rule for set(s) {unused}")


def _require_not_nan(name: str, value: np.ndarray) -> None:
    if np.isnan(value).any():
        raise ValueError(f"fuzzy input {name} contains NaN")


def set_feet(low: float, high: float) -> list[tuple[float, float, float]]:
    """(a, b, c) of the seven evenly spaced triangular sets on [low, high], in SET_NAMES order:
    feet a, c and peak b; the edge sets are half triangles (a = b = low, b = c = high)."""
    width = (high - low) / (len(SET_NAMES) - 1)
    feet = []
    for k in range(len(SET_NAMES)):
        peak = low + k * width
        feet.append((max(low, peak - width), peak, min(high, peak + width)))
    return feet


def _triangular_sets(variable: FuzzyVariable, low: float, high: float) -> None:
    """The seven sets of `set_feet` on the variable's universe, sampled by scikit-fuzzy."""
    from skfuzzy import trimf

    for name, feet in zip(SET_NAMES, set_feet(low, high), strict=True):
        variable[name] = trimf(variable.universe, list(feet))


def build_control_system(config: FuzzyConfig) -> ControlSystem:
    """The scikit-fuzzy Mamdani system: antecedents 'e', 'edot'; consequents OUTPUT_LABELS."""
    from skfuzzy import control

    n = config.universe_points
    lim = NORMALISED_LIMIT
    inputs = [control.Antecedent(np.linspace(-lim, lim, n), label) for label in INPUT_LABELS]
    outputs = []
    for label in OUTPUT_LABELS:
        low, high = config.output_range(label)
        outputs.append(
            control.Consequent(np.linspace(low, high, n), label, defuzzify_method="centroid")
        )
    for variable in inputs:
        _triangular_sets(variable, -lim, lim)
    for variable, label in zip(outputs, OUTPUT_LABELS, strict=True):
        _triangular_sets(variable, *config.output_range(label))
    e, edot = inputs
    rules = []
    for i, e_set in enumerate(SET_NAMES):
        for j, edot_set in enumerate(SET_NAMES):
            then = [out[config.rules(out.label)[i][j]] for out in outputs]
            rules.append(
                control.Rule(e[e_set] & edot[edot_set], then, label=f"e={e_set} & edot={edot_set}")
            )
    return control.ControlSystem(rules)


def rule_count(system: ControlSystem) -> int:
    """Number of rules in a scikit-fuzzy control system."""
    return sum(1 for _ in system.rules)


def evaluate_reference(
    config_or_system: FuzzyConfig | ControlSystem,
    e_n: float | np.ndarray,
    edot_n: float | np.ndarray,
) -> FuzzyGains:
    """Exact (slow, ~1 ms per point) scikit-fuzzy evaluation at normalised inputs.

    e_n, edot_n: scalars or broadcastable arrays, clipped to [-1, 1]; NaN raises ValueError.
    Returns floats for scalar inputs, else arrays of the broadcast shape.
    """
    from skfuzzy.control import ControlSystemSimulation

    system = config_or_system
    if isinstance(config_or_system, FuzzyConfig):
        system = build_control_system(config_or_system)
    _require_not_nan("e_n", np.asarray(e_n, float))
    _require_not_nan("edot_n", np.asarray(edot_n, float))
    e_arr, edot_arr = np.broadcast_arrays(np.asarray(e_n, float), np.asarray(edot_n, float))
    lim = NORMALISED_LIMIT
    simulation = ControlSystemSimulation(system)  # array inputs: evaluated all at once
    simulation.input["e"] = np.clip(e_arr, -lim, lim).ravel()
    simulation.input["edot"] = np.clip(edot_arr, -lim, lim).ravel()
    with warnings.catch_warnings():
        # skfuzzy 0.5.0 calls np.maximum(a, b, out) positionally, deprecated in numpy 2.4.
        warnings.filterwarnings(
            "ignore",
            message="Passing more than 2 positional arguments",
            category=DeprecationWarning,
        )
        simulation.compute()
    values = [np.asarray(simulation.output[label]).reshape(e_arr.shape) for label in OUTPUT_LABELS]
    if e_arr.ndim == 0:
        return FuzzyGains(*(float(v) for v in values))
    return FuzzyGains(*values)
