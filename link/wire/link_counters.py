"""What one side of the link sent, accepted and dropped (and why), in packets."""

from __future__ import annotations

from dataclasses import asdict, dataclass


@dataclass
class LinkCounters:
    """What an endpoint sent, accepted and dropped (and why), in packets."""

    packets_sent: int = 0
    packets_accepted: int = 0
    malformed: int = 0
    """Junk bytes (one count per run), bad length or flags, undecodable payload."""
    bad_crc: int = 0
    truncated: int = 0
    """Datagrams that ended inside a packet."""
    oversized: int = 0
    unknown_message: int = 0
    mavlink1: int = 0
    foreign_system: int = 0
    wrong_target: int = 0
    unexpected_type: int = 0
    unsigned_rejected: int = 0
    bad_signature: int = 0
    """Signed with another key, or a replayed/old signing timestamp."""
    other_session: int = 0
    """Validly signed, but for another session: another link id or an older timestamp."""
    invalid_content: int = 0

    @property
    def dropped(self) -> int:
        return sum(self.as_dict().values()) - self.packets_sent - self.packets_accepted

    def as_dict(self) -> dict[str, int]:
        return asdict(self)
