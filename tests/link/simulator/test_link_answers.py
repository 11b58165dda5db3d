"""AnswerBook: latency samples, duplicate / unexpected / stale answers, peer and losses."""

import numpy as np

from quadcosim.link.simulator.answers import MAX_TRACKED, AnswerBook
from quadcosim.link.simulator.link_stats import LinkStats
from quadcosim.link.wire import codec


def _answer(time_us):
    return codec.ActuatorControls(time_us, np.full(4, 0.5), lockstep=True)


def test_an_answer_to_a_sent_state_is_kept_with_its_latency():
    stats = LinkStats()
    book = AnswerBook(stats)
    book.sent(10_000, sent_ns=1_000)
    book.sent(10_000, sent_ns=5_000)  # a resend: the first send counts
    assert book.awaiting and book.newest_sent_ns == 1_000 and not book.answered(10_000)
    book.on_answer(_answer(10_000), arrival_ns=4_000)
    assert book.answered(10_000) and book.answer(10_000).time_us == 10_000
    assert book.newest.time_us == 10_000 and book.newest_arrival_ns == 4_000
    assert stats.latency_ns == [3_000] and stats.answered_steps == 1
    assert not book.awaiting and book.lost == 0


def test_copies_and_echoes_of_unsent_times_are_counted_not_kept():
    stats = LinkStats()
    book = AnswerBook(stats)
    book.sent(10_000, 0)
    book.on_answer(_answer(10_000), 1)
    book.on_answer(_answer(10_000), 2)  # the same answer again
    book.on_answer(_answer(5_000), 3)  # older than the newest, never sent
    book.on_answer(_answer(90_000), 4)  # a time never sent
    assert (stats.duplicate_answers, stats.unexpected_answers) == (2, 1)
    assert not book.answered(90_000) and stats.latency_ns == [1]


def test_a_late_answer_is_kept_but_stale():
    stats = LinkStats()
    book = AnswerBook(stats)
    book.sent(10_000, 0)
    book.sent(20_000, 0)
    book.on_answer(_answer(20_000), 5)
    book.on_answer(_answer(10_000), 6)
    assert book.answered(10_000) and book.newest.time_us == 20_000
    assert stats.stale_answers == 1


def test_peer_answered_until_a_new_peer():
    book = AnswerBook(LinkStats())
    assert not book.peer_answered
    book.sent(0, 0)
    book.on_answer(_answer(0), 1)
    assert book.peer_answered
    book.new_peer()
    assert not book.peer_answered


def test_unanswered_states_are_lost_even_beyond_the_tracking_bound():
    book = AnswerBook(LinkStats())
    for k in range(MAX_TRACKED + 2):
        book.sent(k, k)
    assert book.lost == MAX_TRACKED + 2
