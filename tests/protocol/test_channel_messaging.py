"""The channel model and the two messaging modes."""

import itertools
import statistics

import pytest

from casecoord.config.network import ChannelConfig, MessagingConfig
from casecoord.protocol.channel import Channel
from casecoord.protocol.messages import Ack, Ready, TeamState
from casecoord.protocol.messenger import Messenger


def arrivals(config, n=20000, seed=1):
    ch = Channel(config, seed)
    return [ch.transmit(i * 0.01, "a", "b") for i in range(n)], ch


def test_independent_loss_latency_and_jitter():
    out, ch = arrivals(ChannelConfig(loss=0.1, latency=0.02, jitter=0.005))
    lost = sum(not a for a in out) / len(out)
    assert lost == pytest.approx(0.1, abs=0.01)
    delays = [a[0] - i * 0.01 for i, a in enumerate(out) if a]
    assert statistics.mean(delays) == pytest.approx(0.02, abs=0.001)
    assert statistics.stdev(delays) == pytest.approx(0.005, rel=0.1)
    assert ch.stats() == {"sent": 20000, "lost": sum(not a for a in out)}


def test_bursty_loss_comes_in_runs():
    cfg = ChannelConfig(burst_enter=0.02, burst_leave=0.2, burst_loss=1.0)
    out, _ = arrivals(cfg)
    lost = [not a for a in out]
    share = sum(lost) / len(lost)
    assert share == pytest.approx(0.02 / (0.02 + 0.2), abs=0.02)  # the chain's stationary bad share
    runs, run = [], 0
    for x in lost:
        if x:
            run += 1
        elif run:
            runs.append(run)
            run = 0
    assert statistics.mean(runs) == pytest.approx(1 / 0.2, rel=0.2)  # mean burst length 1/leave


def test_duplication_and_reordering():
    out, _ = arrivals(ChannelConfig(duplicate=0.1, reorder=0.2, reorder_delay=0.05, jitter=0.0))
    assert sum(len(a) == 2 for a in out) / len(out) == pytest.approx(0.1, abs=0.01)
    late = sum(any(t - i * 0.01 > 0.04 for t in a) for i, a in enumerate(out)) / len(out)
    assert late == pytest.approx(0.2 * 1.1, abs=0.03)


def test_links_are_independent_and_seeded():
    a, _ = arrivals(ChannelConfig(loss=0.3), n=500, seed=3)
    b, _ = arrivals(ChannelConfig(loss=0.3), n=500, seed=3)
    c, _ = arrivals(ChannelConfig(loss=0.3), n=500, seed=4)
    assert a == b and a != c
    ch = Channel(ChannelConfig(loss=0.3), 3)
    ab = [bool(ch.transmit(0.0, "a", "b")) for _ in range(200)]
    ba = [bool(ch.transmit(0.0, "b", "a")) for _ in range(200)]
    assert ab != ba


def test_simple_mode_sends_once_and_never_acks():
    m = Messenger("1", ["1", "2", "c"], MessagingConfig(mode="simple"))
    out = m.send(0.0, Ready, "c", exec_id=4)
    assert [(o.dst, o.msg) for o in out] == [("c", Ready("1", 1, 4))]
    assert m.tick(10.0) == []
    msg, acks = m.receive(0.0, Ready("2", 7, 4))
    assert msg == Ready("2", 7, 4) and acks == []
    assert m.receive(0.0, Ready("2", 7, 4))[0] == Ready("2", 7, 4)  # duplicates go through


def test_reliable_mode_acks_retransmits_with_backoff_and_drops_duplicates():
    cfg = MessagingConfig(mode="reliable", rto=0.05, backoff=2.0, max_rto=0.4, deadline=1.0)
    a = Messenger("1", ["1", "c"], cfg)
    c = Messenger("c", ["1", "c"], cfg)
    [sent] = a.send(0.0, Ready, "c", exec_id=4)
    resend_times = [t / 1000 for t in range(0, 1200) if a.tick(t / 1000)]
    gaps = [b - a for a, b in itertools.pairwise(resend_times)]
    assert resend_times[0] == pytest.approx(0.05, abs=0.002)
    assert gaps == pytest.approx([0.1, 0.2, 0.4], abs=0.002)  # doubling; the next would pass the deadline
    assert not a.pending and a.counts["expired"] == 1  # given up at the deadline
    b = Messenger("1", ["1", "c"], cfg)
    [sent] = b.send(0.0, Ready, "c", exec_id=4)
    msg, [ack] = c.receive(0.01, sent.msg)
    assert msg == sent.msg and isinstance(ack.msg, Ack) and ack.dst == "1"
    again, [ack2] = c.receive(0.2, sent.msg)
    assert again is None and c.counts["duplicates"] == 1 and isinstance(ack2.msg, Ack)
    b.receive(0.02, ack.msg)
    assert not b.pending and b.tick(5.0) == []


def test_broadcasts_wait_for_every_peer_and_team_states_are_never_acked():
    cfg = MessagingConfig(mode="reliable")
    c = Messenger("c", ["1", "2", "3", "c"], cfg)
    c.send(0.0, Ready, None, exec_id=1)
    assert sorted(k[0] for k in c.pending) == ["1", "2", "3"]
    c.send(0.0, TeamState, None, t=0.0, x=0.0, y=0.0, theta=0.0, ball=None, ball_age=1.0, state="INIT")
    assert len(c.pending) == 3
    r = Messenger("1", ["1", "c"], cfg)
    assert r.receive(0.0, TeamState("c", 5, 0.0, 0, 0, 0, None, 0, "INIT", 0)) == (
        TeamState("c", 5, 0.0, 0, 0, 0, None, 0, "INIT", 0), [])
    c.cancel(1)
    assert not c.pending
