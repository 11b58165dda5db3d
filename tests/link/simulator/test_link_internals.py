"""PeerInternals: the InternalsSupply states and their transitions, and the bounded map."""

import numpy as np
import pytest

from quadcosim.contract import Command
from quadcosim.link.simulator.internals import InternalsSupply, PeerInternals
from quadcosim.link.wire import codec


def _internals(time_us):
    return codec.ControllerInternals(time_us, Command(np.zeros(4)), 0.1)


def test_a_new_peer_is_unknown_and_worth_waiting_for():
    internals = PeerInternals()
    assert internals.supply is InternalsSupply.UNKNOWN
    assert internals.worth_waiting
    assert internals.get(0) is None and 0 not in internals


def test_the_first_miss_of_an_unknown_peer_makes_it_silent_once():
    internals = PeerInternals()
    assert internals.missed()
    assert internals.supply is InternalsSupply.SILENT and not internals.worth_waiting
    assert not internals.missed()  # already silent: nothing to log again
    assert internals.supply is InternalsSupply.SILENT


def test_any_internals_make_the_peer_send_and_a_miss_keeps_it_sending():
    internals = PeerInternals()
    internals.missed()
    internals.keep(_internals(10_000))
    assert internals.supply is InternalsSupply.SENDS and internals.worth_waiting
    assert internals.get(10_000).controller_ms == 0.1 and 10_000 in internals
    assert not internals.missed()
    assert internals.supply is InternalsSupply.SENDS


def test_a_new_peer_starts_unknown_again():
    internals = PeerInternals()
    internals.keep(_internals(0))
    internals.new_peer()
    assert internals.supply is InternalsSupply.UNKNOWN


def test_only_the_newest_are_kept():
    internals = PeerInternals(max_kept=3)
    for k in range(5):
        internals.keep(_internals(k))
    assert [k in internals for k in range(5)] == [False, False, True, True, True]
    with pytest.raises(ValueError, match="max_kept"):
        PeerInternals(max_kept=0)
