"""Team and coordination messages between endpoints over the bus (the daemons' counterpart of the in-process
engine's routing).

Send side: an :class:`~casecoord.messaging.Outgoing` goes to ``coord/<me>/<dst>`` (``all`` for a broadcast) or,
for team states, to ``team/<me>``. With a channel model (fault injection), every message is sent per receiver
and each copy is held until the sender's clock reaches its arrival time; lost copies are never put. Traffic is
counted like the in-process engine's: one transmission per receiver, the retriever robot <-> coordinator link
(the same robot) not counted.

Receive side: a payload is decoded and checked against its key (the sender named in the message must be the
key's sender, the receiver this endpoint or ``all``); rejections are counted per reason, never raised.
"""

from __future__ import annotations

import heapq
from collections import Counter
from collections.abc import Iterable

from casecoord.bus import Bus, Keys
from casecoord.channel import Channel, ChannelConfig
from casecoord.messaging import Outgoing
from casecoord.protocol import Message, Rejected, TeamState, decode, encode


class Transport:
    def __init__(self, bus: Bus, keys: Keys, me: str, endpoints: Iterable[str], channel: ChannelConfig,
                 seed: int, local: str | None = None) -> None:
        self.bus, self.keys, self.me = bus, keys, me
        self.peers = [e for e in endpoints if e != me]
        self.local = local  # the endpoint on the same robot (lossless, not counted)
        self.config = channel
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
        self.dropped = 0
        self.received: Counter[str] = Counter()
        self.rejected: Counter[str] = Counter()

    def subscriptions(self) -> list[str]:
        """The key expressions this endpoint reads."""
        k = self.keys
        return [k.coord("*", self.me), k.coord("*", "all"), k.team_state("*")]

    def send(self, t: float, out: Iterable[Outgoing]) -> None:
        for o in out:
            msg = o.msg
            data = encode(msg)
            kind = type(msg).__name__
            dsts = [o.dst] if o.dst is not None else self.peers
            for dst in dsts:
                if dst != self.local:
                    self.sent[kind] += 1
                    self.bytes += len(data)
            if self.channel is None:
                key = self.keys.team_state(self.me) if isinstance(msg, TeamState) else \
                    self.keys.coord(self.me, o.dst or "all")
                self.bus.put(key, data)
                continue
            for dst in dsts:
                key = self.keys.coord(self.me, dst)
                if dst == self.local:
                    self.bus.put(key, data)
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
            self.bus.put(key, data)

    def receive(self, samples: Iterable[tuple[str, bytes]]) -> list[Message]:
        """The valid messages among raw samples, in order; the others counted in :attr:`rejected`."""
        out = []
        for key, data in samples:
            msg = decode(data)
            if isinstance(msg, Rejected):
                self.rejected[msg.reason.split(":")[0]] += 1
                continue
            parts = key.split("/")
            if len(parts) >= 4 and parts[-2] == "team":
                sender, receiver = parts[-1], "all"
                if not isinstance(msg, TeamState):
                    self.rejected["not a team state on a team key"] += 1
                    continue
            elif len(parts) >= 5 and parts[-3] == "coord":
                sender, receiver = parts[-2], parts[-1]
            else:
                self.rejected["unknown key"] += 1
                continue
            if msg.sender != sender:
                self.rejected["sender differs from its key"] += 1
                continue
            if sender == self.me or receiver not in (self.me, "all"):
                continue  # our own broadcast, or not for us
            if sender not in self.peers:
                self.rejected["unknown sender"] += 1
                continue
            self.received[type(msg).__name__] += 1
            out.append(msg)
        return out

    def report(self) -> dict:
        return {"sent": sum(self.sent.values()), "bytes": self.bytes, "by_type": dict(self.sent),
                "dropped": self.dropped, "received": sum(self.received.values()), "rejected": dict(self.rejected)}
