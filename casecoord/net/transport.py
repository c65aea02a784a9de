"""Team and coordination messages between endpoints over the bus (the daemons' counterpart of the in-process
engine's routing).

Send side: an :class:`~casecoord.protocol.messenger.Outgoing` goes to ``coord/<me>/<dst>`` (``all`` for a broadcast) or,
for team states, to ``team/<me>``. With a channel model (fault injection), every message is sent per receiver
and each copy is held until the sender's clock reaches its arrival time; lost copies are never put. Traffic is
counted like the in-process engine's: one transmission per receiver, the retriever robot <-> coordinator link
(the same robot) not counted.

Receive side: a payload is decoded and checked against its key (the sender named in the message must be the
key's sender, the receiver this endpoint or ``all``); rejections are counted per reason, never raised.

With a team key (:mod:`casecoord.protocol.auth`) every payload is signed on send, over its key expression, and on
receive
its tag and freshness are checked first: forgeries, another team's messages and replays are dropped and counted.
A duplicate of a message the reliable protocol acks is passed on (the messenger re-acks and drops it: the first
ack may have been lost); any other duplicate is a replay.
"""

from __future__ import annotations

import heapq
import time
from collections import Counter
from collections.abc import Callable, Iterable

from casecoord.config.network import ChannelConfig
from casecoord.net.bus import Bus, Keys
from casecoord.protocol.auth import OVERHEAD, Signer, Verifier, epoch_at
from casecoord.protocol.channel import Channel
from casecoord.protocol.messages import UNACKED, Message, Rejected, TeamState, decode, encode
from casecoord.protocol.messenger import Outgoing


class Transport:
    def __init__(self, bus: Bus, keys: Keys, me: str, endpoints: Iterable[str], channel: ChannelConfig,
                 seed: int, local: str | None = None, key: bytes | None = None, reliable: bool = True,
                 clock: Callable[[], float] = time.time, retransmit: float = 5.0,
                 on_reject: Callable[[str, str], None] | None = None, shared: str | None = None) -> None:
        self.bus, self.keys, self.me = bus, keys, me
        # the endpoint several processes speak as (the coordinator candidates): their messages are told apart
        # by term, so one of them hears the others, and sequence windows are kept per term
        self.shared = shared
        self.peers = [e for e in endpoints if e != me]
        self.local = local  # the endpoint on the same robot (lossless, not counted)
        self.config = channel
        self.key, self.reliable, self.clock = key, reliable, clock
        self.on_reject = on_reject  # (reason, key expression): the daemon logs it, once per burst
        self.verifier = Verifier(key, retransmit=retransmit) if key is not None else None
        self.signer: Signer | None = None
        self.reset(seed)

    def reset(self, seed: int) -> None:
        """A fresh start (a new trial): the channel's streams seeded anew, nothing held, counters at zero."""
        c = self.config
        faulty = not c.lossless or c.latency > 0 or c.jitter > 0 or c.reorder > 0
        self.channel = Channel(c, seed) if faulty else None
        self._held: list[tuple[float, int, str, bytes]] = []
        self._order = 0
        self.sent: Counter[str] = Counter()  # transmissions by message type
        self.bytes = 0
        self.packets = 0  # on the air: a broadcast once, to the endpoint on the same robot not at all (SPL)
        self.dropped = 0
        self.received: Counter[str] = Counter()
        self.rejected: Counter[str] = Counter()
        self.duplicates = 0  # signed copies seen before, passed on for a re-ack (retransmissions, or early replays)
        if self.key is not None:  # a new epoch: our sequence numbers start again, and nobody mistakes them
            self.signer = Signer(self.key, epoch_at(self.clock(), self.signer.epoch if self.signer else -1))

    def _reject(self, reason: str, key: str, detail: str | None = None) -> None:
        self.rejected[reason] += 1
        if self.on_reject is not None:
            self.on_reject(reason, key if detail is None else f"{key} ({detail[:80]})")

    def _put(self, key: str, data: bytes) -> None:
        self.bus.put(key, self.signer.sign(key, data) if self.signer is not None else data)

    def subscriptions(self) -> list[str]:
        """The key expressions this endpoint reads."""
        k = self.keys
        return [k.coord("*", self.me), k.coord("*", "all"), k.team_state("*")]

    def publications(self) -> list[str]:
        """The key expressions this endpoint writes."""
        k = self.keys
        return [k.team_state(self.me), k.coord(self.me, "all"), *(k.coord(self.me, p) for p in self.peers)]

    def send(self, t: float, out: Iterable[Outgoing]) -> None:
        for o in out:
            msg = o.msg
            data = encode(msg)
            kind = type(msg).__name__
            dsts = [o.dst] if o.dst is not None else self.peers
            if o.dst is None or o.dst != self.local:
                self.packets += 1
            for dst in dsts:
                if dst != self.local:
                    self.sent[kind] += 1
                    self.bytes += len(data) + (OVERHEAD if self.key is not None else 0)
            if self.channel is None:
                key = self.keys.team_state(self.me) if isinstance(msg, TeamState) else \
                    self.keys.coord(self.me, o.dst or "all")
                self._put(key, data)
                continue
            for dst in dsts:
                key = self.keys.coord(self.me, dst)
                if dst == self.local:
                    self._put(key, data)
                    continue
                arrivals = self.channel.transmit(t, self.me, dst)
                if not arrivals:
                    self.dropped += 1
                for at in arrivals:
                    self._order += 1
                    heapq.heappush(self._held, (at, self._order, key, data))
        self.flush(t)

    def flush(self, t: float) -> None:
        """Put the held copies whose arrival time has come (call every frame)."""
        held = self._held
        while held and held[0][0] <= t:
            _, _, key, data = heapq.heappop(held)
            self._put(key, data)

    def receive(self, samples: Iterable[tuple[str, bytes]], now: float = 0.0) -> list[Message]:
        """The valid messages among raw samples, in order; the others counted in :attr:`rejected`. ``now``: this
        endpoint's clock (its perceptions' time), for telling retransmissions from replays."""
        out = []
        verifier = self.verifier
        for key, data in samples:
            epoch = 0
            if verifier is not None:
                opened = verifier.open(key, data)
                if isinstance(opened, str):
                    self._reject(opened, key)
                    continue
                data, epoch = opened
            msg = decode(data)
            if isinstance(msg, Rejected):
                self._reject(msg.kind, key, msg.reason)
                continue
            parts = key.split("/")
            if len(parts) >= 4 and parts[-2] == "team":
                sender, receiver = parts[-1], "all"
                if not isinstance(msg, TeamState):
                    self._reject("not a team state on a team key", key)
                    continue
            elif len(parts) >= 5 and parts[-3] == "coord":
                sender, receiver = parts[-2], parts[-1]
            else:
                self._reject("unknown key", key)
                continue
            if msg.sender != sender:
                self._reject("sender differs from its key", key)
                continue
            if (sender == self.me and sender != self.shared) or receiver not in (self.me, "all"):
                continue  # our own broadcast, or not for us
            if sender not in self.peers and sender != self.shared:
                self._reject("unknown sender", key)
                continue
            if verifier is not None:
                fresh = verifier.fresh(sender if sender != self.shared else f"{sender}#{msg.term}", epoch, msg.seq,
                                       now)
                if fresh == "duplicate" and (not self.reliable or isinstance(msg, UNACKED)):
                    fresh = "replay: a duplicate"
                if fresh.startswith("replay"):
                    self._reject(fresh, key)
                    continue
                if fresh == "duplicate":
                    self.duplicates += 1  # the messenger re-acks it and drops it
            self.received[type(msg).__name__] += 1
            out.append(msg)
        return out

    def report(self) -> dict:
        return {"sent": sum(self.sent.values()), "bytes": self.bytes, "packets": self.packets,
                "signed": self.key is not None,
                "by_type": dict(self.sent), "dropped": self.dropped, "received": sum(self.received.values()),
                "rejected": dict(self.rejected), "duplicates": self.duplicates,
                "highest_seq": {s: w.highest for s, w in self.verifier.senders.items()} if self.verifier else {}}


def decode_signed(key: bytes | None, key_expr: str, data: bytes) -> Message | Rejected:
    """A message as an observer reads it (the status line, tests, benchmarks): the tag checked when there is a
    team key, no freshness kept."""
    if key is not None:
        opened = Verifier(key).open(key_expr, data)
        if isinstance(opened, str):
            return Rejected(opened)
        data = opened[0]
    return decode(data)
