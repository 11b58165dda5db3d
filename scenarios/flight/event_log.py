"""The events of one flight, as result.json lists them: a FlightObserver that keeps them."""

from __future__ import annotations

from typing import Any

from quadcosim.contract import ActuatorOutput, VehicleState

MAX_EVENTS = 200
"""Events kept per flight; past it they are counted (a flight may resend thousands of times)."""


class EventLog:
    """Keeps every event of a flight (the first MAX_EVENTS of them, then counts the rest)."""

    def __init__(self, limit: int = MAX_EVENTS) -> None:
        self.limit = limit
        self._events: list[dict[str, Any]] = []
        self.dropped = 0

    def step(self, step: int, t_s: float, state: VehicleState, output: ActuatorOutput) -> None:
        """Steps are not events."""

    def event(self, kind: str, step: int, t_s: float, message: str) -> None:
        if len(self._events) < self.limit:
            self._events.append({"kind": kind, "step": step, "t_s": t_s, "message": message})
        else:
            self.dropped += 1

    def entries(self) -> tuple[dict[str, Any], ...]:
        """The events kept, then one "events-dropped" entry when some were not."""
        if not self.dropped:
            return tuple(self._events)
        last = self._events[-1]
        note = f"{self.dropped} more events not kept (the first {self.limit} are)"
        return (*self._events, {**last, "kind": "events-dropped", "message": note})
