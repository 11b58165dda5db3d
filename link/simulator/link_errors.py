"""The ways a UDP flight fails on the simulator side: the link was lost, or never came up."""

from __future__ import annotations

from quadcosim.errors import FlightFailed, SetupError


class LinkLostError(FlightFailed):
    """The controller stopped answering; the message names the step and its time."""


class ControllerConnectError(SetupError):
    """The controller never announced itself (no HEARTBEAT in time, or its process exited)."""
