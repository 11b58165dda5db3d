"""What an impaired link does to each datagram: delay, jitter, loss, duplication, reordering.

decide(impairment, seed, direction, index) is a pure function of the seed, the direction and the
datagram's arrival index in that direction, so the same seed gives the same decisions per packet
index whatever the timing. Standard library only: the command line builds Impairment from its
flags before anything heavy loads.
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass

from quadcosim.errors import InputError
from quadcosim.units import MS_PER_S

UPSTREAM = 0
"""Client (simulator) to target (controller)."""
DOWNSTREAM = 1
"""Target back to the client."""


@dataclass(frozen=True, slots=True)
class Impairment:
    """What happens to datagrams in one direction.

    delay_ms: fixed one-way delay; jitter_ms: uniform spread +/- around it (clipped at 0);
    loss, duplicate: probabilities of dropping / sending twice; reorder: probability that a
    datagram is held back reorder_ms more so that later ones overtake it.
    """

    delay_ms: float = 0.0
    jitter_ms: float = 0.0
    loss: float = 0.0
    duplicate: float = 0.0
    reorder: float = 0.0
    reorder_ms: float = 10.0

    def __post_init__(self) -> None:
        for name in ("delay_ms", "jitter_ms", "reorder_ms"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise InputError(f"Impairment.{name} must be finite and >= 0, got {value!r}")
        for name in ("loss", "duplicate", "reorder"):
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise InputError(
                    f"Impairment.{name} must be a probability in [0, 1], got {value!r}"
                )


@dataclass(frozen=True, slots=True)
class PacketDecision:
    """The fate of one datagram: dropped, or sent `copies` times after delay_s."""

    drop: bool
    copies: int
    delay_s: float
    held: bool


def decide(impairment: Impairment, seed: int, direction: int, index: int) -> PacketDecision:
    """The decision for datagram `index` (0-based arrival order) in `direction`."""
    rng = random.Random(f"quadcosim-relay:{seed}:{direction}:{index}")
    u_loss, u_duplicate, u_reorder, u_jitter = (rng.random() for _ in range(4))
    held = u_reorder < impairment.reorder
    delay_ms = impairment.delay_ms + impairment.jitter_ms * (2.0 * u_jitter - 1.0)
    delay_ms = max(delay_ms, 0.0) + (impairment.reorder_ms if held else 0.0)
    if u_loss < impairment.loss:
        return PacketDecision(drop=True, copies=0, delay_s=0.0, held=False)
    copies = 2 if u_duplicate < impairment.duplicate else 1
    return PacketDecision(drop=False, copies=copies, delay_s=delay_ms / MS_PER_S, held=held)
