"""Which ODOMETRY went out when, and the HIL_ACTUATOR_CONTROLS that answered them (bounded).

An answer echoing a time that was sent and not yet answered is kept and gives a latency sample
(first send to arrival); it becomes the newest unless a later step's answer came first (then it
counts as stale). A second copy of an answer, or an echo older than the newest without a send
waiting, counts as a duplicate; an echo of a time never sent as unexpected.
"""

from __future__ import annotations

from collections import OrderedDict

from quadcosim.link.simulator.link_stats import LinkStats
from quadcosim.link.wire import codec
from quadcosim.link.wire.rejections import Rejections

MAX_TRACKED = 4096
"""ODOMETRY send times kept while waiting for their answers (older ones count as lost)."""
MAX_ANSWERS_KEPT = 64


class AnswerBook:
    """ODOMETRY send times and the answers to them, for one flight."""

    def __init__(self, stats: LinkStats, rejections: Rejections | None = None) -> None:
        self._stats = stats
        self.rejections = rejections if rejections is not None else Rejections()
        """Answers ignored are noted here (with their echo); an accepted one clears the window."""
        self._sent_ns: OrderedDict[int, int] = OrderedDict()
        self._answers: OrderedDict[int, codec.ActuatorControls] = OrderedDict()
        self._newest: codec.ActuatorControls | None = None
        self._newest_arrival_ns = 0
        self._peer_answered = False
        self._untracked_lost = 0

    # -- what was sent -----------------------------------------------------------------------
    def sent(self, time_us: int, sent_ns: int) -> None:
        """ODOMETRY(time_us) went out at sent_ns (monotonic); only its first send counts."""
        if time_us in self._sent_ns:
            return
        self._sent_ns[time_us] = sent_ns
        if len(self._sent_ns) > MAX_TRACKED:
            self._sent_ns.popitem(last=False)
            self._untracked_lost += 1

    @property
    def awaiting(self) -> bool:
        """Some ODOMETRY has not been answered yet."""
        return bool(self._sent_ns)

    @property
    def newest_sent_ns(self) -> int:
        """Send time of the latest ODOMETRY still waiting for its answer (awaiting only)."""
        return next(reversed(self._sent_ns.values()))

    @property
    def lost(self) -> int:
        """ODOMETRY messages that never got their answer."""
        return len(self._sent_ns) + self._untracked_lost

    # -- what came back ----------------------------------------------------------------------
    def on_answer(self, controls: codec.ActuatorControls, arrival_ns: int) -> None:
        """One HIL_ACTUATOR_CONTROLS arrived at arrival_ns (monotonic)."""
        t_us = controls.time_us
        sent_ns = self._sent_ns.pop(t_us, None)
        if sent_ns is None:
            newest = self._newest.time_us if self._newest is not None else -1
            if t_us in self._answers or t_us <= newest:
                self._stats.duplicate_answers += 1
                self.rejections.note(
                    "duplicate_answers",
                    "HIL_ACTUATOR_CONTROLS",
                    f"time_usec {t_us} was answered already (newest answer {newest})",
                )
            else:
                self._stats.unexpected_answers += 1
                expected = next(reversed(self._sent_ns)) if self._sent_ns else None
                self.rejections.note(
                    "unexpected_answers",
                    "HIL_ACTUATOR_CONTROLS",
                    f"time_usec {t_us} echoes no ODOMETRY sent (expected "
                    f"{'none' if expected is None else expected})",
                )
            return
        self.rejections.clear_window()
        self._stats.latency_ns.append(arrival_ns - sent_ns)
        self._stats.answered_steps += 1
        self._stats.answered_us.append(t_us)
        self._peer_answered = True
        self._answers[t_us] = controls
        while len(self._answers) > MAX_ANSWERS_KEPT:
            self._answers.popitem(last=False)
        if self._newest is None or t_us > self._newest.time_us:
            self._newest, self._newest_arrival_ns = controls, arrival_ns
        else:
            self._stats.stale_answers += 1

    def answered(self, time_us: int) -> bool:
        return time_us in self._answers

    def answer(self, time_us: int) -> codec.ActuatorControls:
        """The answer to ODOMETRY(time_us); KeyError when it has not come (see answered())."""
        return self._answers[time_us]

    @property
    def newest(self) -> codec.ActuatorControls | None:
        """The answer to the latest step answered so far."""
        return self._newest

    @property
    def newest_arrival_ns(self) -> int:
        """When the newest answer arrived (monotonic ns; 0 before any)."""
        return self._newest_arrival_ns

    # -- the peer ----------------------------------------------------------------------------
    @property
    def peer_answered(self) -> bool:
        """The current controller has answered at least once."""
        return self._peer_answered

    def new_peer(self) -> None:
        """Another controller answers from now on: it has not answered yet."""
        self._peer_answered = False
