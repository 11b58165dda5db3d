"""The controller's DEBUG_FLOAT_ARRAY as the simulator keeps them, and whether it sends them.

A controller may send no internals at all (someone else's flight controller). Until one has
arrived or one has been found missing, that is unknown: the simulator then waits a little for
the internals behind each answer. The first answer found without them makes the peer SILENT
(no more waiting, diagnostics unknown); any DEBUG_FLOAT_ARRAY makes it SENDS (a missing one is
then counted). A new peer starts UNKNOWN again.
"""

from __future__ import annotations

import enum
from collections import OrderedDict

from quadcosim.link.wire import codec

MAX_INTERNALS_KEPT = 64


class InternalsSupply(enum.Enum):
    """Whether the current controller sends DEBUG_FLOAT_ARRAY behind its answers."""

    UNKNOWN = "unknown"
    """Nothing seen yet from this peer, and nothing found missing."""
    SENDS = "sends"
    """At least one arrived: a missing one is a loss, counted."""
    SILENT = "silent"
    """An answer came without one before any arrived: not waited for any more."""


class PeerInternals:
    """The latest DEBUG_FLOAT_ARRAY by time_usec (bounded), and the peer's InternalsSupply."""

    def __init__(self, max_kept: int = MAX_INTERNALS_KEPT) -> None:
        if max_kept <= 0:
            raise ValueError(f"max_kept must be > 0, got {max_kept}")
        self.max_kept = max_kept
        self._by_time_us: OrderedDict[int, codec.ControllerInternals] = OrderedDict()
        self._supply = InternalsSupply.UNKNOWN

    @property
    def supply(self) -> InternalsSupply:
        return self._supply

    @property
    def worth_waiting(self) -> bool:
        """True unless the peer is known to send none."""
        return self._supply is not InternalsSupply.SILENT

    def get(self, time_us: int) -> codec.ControllerInternals | None:
        return self._by_time_us.get(time_us)

    def __contains__(self, time_us: int) -> bool:
        return time_us in self._by_time_us

    def keep(self, item: codec.ControllerInternals) -> None:
        """One DEBUG_FLOAT_ARRAY arrived: keep it; the peer SENDS."""
        self._supply = InternalsSupply.SENDS
        self._by_time_us[item.time_us] = item
        while len(self._by_time_us) > self.max_kept:
            self._by_time_us.popitem(last=False)

    def missed(self) -> bool:
        """An answer is applied without its internals: UNKNOWN becomes SILENT.

        Returns True when it just did (the caller logs it once).
        """
        if self._supply is InternalsSupply.UNKNOWN:
            self._supply = InternalsSupply.SILENT
            return True
        return False

    def new_peer(self) -> None:
        """Another controller answers now: whether it sends internals is unknown again."""
        self._supply = InternalsSupply.UNKNOWN
