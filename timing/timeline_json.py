"""A flight's Timeline (executive.Timeline) as JSON and back: how the controller process hands
what its modelled core did to the simulator (in its exit summary)."""

from __future__ import annotations

from dataclasses import asdict, replace
from typing import Any

from quadcosim.timing.executive import Timeline


def timeline_document(timeline: Timeline) -> dict[str, Any]:
    """The timeline's fields as lists (JSON-ready; a compiled flight's TableRows as tuples)."""
    return asdict(replace(timeline, segments=tuple(timeline.segments), jobs=tuple(timeline.jobs)))


def timeline_from_document(document: dict[str, Any]) -> Timeline:
    """The Timeline timeline_document made; ValueError or KeyError for anything else."""
    rows = {
        key: tuple(tuple(row) for row in document[key]) for key in ("segments", "jobs", "skips")
    }
    return Timeline(
        tasks=tuple(document["tasks"]),
        solves_ns=tuple(int(t) for t in document["solves_ns"]),
        control_period_ns=int(document["control_period_ns"]),
        **rows,
    )
