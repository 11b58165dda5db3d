"""What the simulator side measures about the link: latencies, jitter, TIMESYNC, misses, events.

Definitions (docs/link.md):
- state->actuator latency of step k: monotonic time on the simulator from sending ODOMETRY(k)
  (its first send) to receiving the HIL_ACTUATOR_CONTROLS that echoes t_k;
- tick jitter (real time): actual send time of ODOMETRY(k) minus its scheduled tick;
- TIMESYNC RTT and clock offset (peer clock minus ours) from each answered request;
- deadline miss (real time): the answer to step k had not arrived by its deadline;
- lost: ODOMETRY that never got its answer during the flight.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from quadcosim.units import NS_PER_MS

LOG = logging.getLogger("quadcosim.link")
PERCENTILES = (50, 95, 99)


@dataclass(frozen=True, slots=True)
class LinkEvent:
    """Something the log should show: failsafe, link restored, peer changes, resends."""

    kind: str
    step: int
    t_s: float
    message: str
    wall_ns: int

    def as_dict(self) -> dict:
        return {"kind": self.kind, "step": self.step, "t_s": self.t_s, "message": self.message}


def json_ready(value: object) -> object:
    """value with NaN/inf floats as None and numpy scalars as Python ones (strict JSON)."""
    if isinstance(value, dict):
        return {key: json_ready(item) for key, item in value.items()}
    if isinstance(value, list | tuple):
        return [json_ready(item) for item in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def summary_ms(values_ns: list[int] | list[float] | np.ndarray) -> dict[str, float | int]:
    """count, mean, p50, p95, p99, max of durations given in ns, reported in ms (NaN if none)."""
    values = np.asarray(values_ns, dtype=float) / NS_PER_MS
    if values.size == 0:
        empty: dict[str, float | int] = {"count": 0, "mean": math.nan, "max": math.nan}
        empty.update({f"p{p}": math.nan for p in PERCENTILES})
        return empty
    out: dict[str, float | int] = {"count": int(values.size), "mean": float(values.mean())}
    for p, value in zip(PERCENTILES, np.percentile(values, PERCENTILES), strict=True):
        out[f"p{p}"] = float(value)
    out["max"] = float(values.max())
    return out


@dataclass
class LinkStats:
    """Per-flight measurements of one UDP transport (simulator side)."""

    latency_ns: list[int] = field(default_factory=list)
    tick_jitter_ns: list[int] = field(default_factory=list)
    timesync_rtt_ns: list[int] = field(default_factory=list)
    timesync_offset_ns: list[float] = field(default_factory=list)
    applied_from_us: list[int] = field(default_factory=list)
    """Real time, per step: the time [µs] of the state the applied command was computed from
    (realtime.FAILSAFE_APPLIED for the failsafe), so the flight's link can be replayed
    in-process (scenarios/flight/link_model.py, RecordedLink). Not in report(): one value a step."""
    answered_us: list[int] = field(default_factory=list)
    """The time [µs] of every state the controller answered, in arrival order (a state it
    skipped for a newer one has none)."""
    steps: int = 0
    answered_steps: int = 0
    deadline_misses: int = 0
    resends: int = 0
    stale_answers: int = 0
    """Answers older than the newest applied one (reordered or late)."""
    duplicate_answers: int = 0
    """A second copy of an answer already received."""
    unexpected_answers: int = 0
    """Answers echoing a time never sent (or not yet sent)."""
    internals_missing: int = 0
    """Steps whose DEBUG_FLOAT_ARRAY did not arrive in time (diagnostics derived instead)."""
    failsafe_steps: int = 0
    disarmed_steps: int = 0
    """Steps flown with motors off because the controller's answer had the armed bit cleared."""
    statustexts: int = 0
    """STATUSTEXT lines the controller sent."""
    events: list[LinkEvent] = field(default_factory=list)
    listeners: list[Callable[[str, int, float, str], None]] = field(default_factory=list)
    """Called with (kind, step, t_s, message) for every event as it happens (FlightObserver.event
    of the flight's observers, e.g. the ground-station stream)."""

    def event(
        self, kind: str, step: int, t_s: float, message: str, level: int = logging.WARNING
    ) -> None:
        """Record and log one event."""
        self.events.append(LinkEvent(kind, step, t_s, message, time.monotonic_ns()))
        LOG.log(level, "link %s at step %d (t = %.3f s): %s", kind, step, t_s, message)
        for listener in self.listeners:
            listener(kind, step, t_s, message)

    def report(self) -> dict:
        """The measurements as plain JSON-ready values (durations in ms)."""
        return {
            "steps": self.steps,
            "answered_steps": self.answered_steps,
            "state_to_actuator_latency_ms": summary_ms(self.latency_ns),
            "tick_jitter_ms": summary_ms(self.tick_jitter_ns),
            "timesync_rtt_ms": summary_ms(self.timesync_rtt_ns),
            "clock_offset_ms": summary_ms(self.timesync_offset_ns),
            "deadline_misses": self.deadline_misses,
            "resends": self.resends,
            "stale_answers": self.stale_answers,
            "duplicate_answers": self.duplicate_answers,
            "unexpected_answers": self.unexpected_answers,
            "internals_missing": self.internals_missing,
            "failsafe_steps": self.failsafe_steps,
            "disarmed_steps": self.disarmed_steps,
            "statustexts": self.statustexts,
            "events": [e.as_dict() for e in self.events],
        }
