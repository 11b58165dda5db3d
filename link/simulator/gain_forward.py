"""A ground station's PARAM_SET of a gain, forwarded to the controller in a real-time flight.

The ground-station stream asks (UdpSimulatorTransport.set_gain); this sends PARAM_SET on the
control link (signed when the session is) and, when the controller's PARAM_VALUE comes back,
records a `gain` link event with the step, time and the old and new value (result.json's
events) and tells whoever asked; an answer with the value unchanged (the controller refused,
its STATUSTEXT, a `controller-says` event, says why) is passed on, not recorded as a change. A
PARAM_VALUE nobody asked for is recorded too.
"""

from __future__ import annotations

import logging
from collections.abc import Callable

import numpy as np

from quadcosim.link.simulator.sim_link import SimulatorLink
from quadcosim.link.wire import codec
from quadcosim.link.wire.gain_messages import GainUpdate, gain_set_message

GainAnswer = Callable[[str, float], None]
"""Called with (name, value in effect) when the controller answers."""


class GainForward:
    """Forwards gain changes over `link` and records the controller's answers."""

    def __init__(self, link: SimulatorLink) -> None:
        self.link = link
        self.pending: dict[str, tuple[float, float, GainAnswer]] = {}
        """Gain name -> (its value before, the value asked for (float32), who asked)."""
        link.on_gain = self.on_answer

    def request(self, name: str, old: float, new: float, on_value: GainAnswer) -> None:
        self.pending[name] = (old, float(np.float32(new)), on_value)
        self.link.send(gain_set_message(name, new, codec.CONTROLLER))

    def on_answer(self, update: GainUpdate) -> None:
        """The controller's PARAM_VALUE: the value asked for is a `gain` event; another one
        (the old value: refused, its STATUSTEXT says why) is not."""
        old, asked, on_value = self.pending.pop(update.name, (None, None, None))
        if asked is None or update.value == asked:
            before = "?" if old is None else f"{old:g}"
            self.link.event("gain", f"{update.name} {before} -> {update.value:g}", logging.INFO)
        if on_value is not None:
            on_value(update.name, update.value)
