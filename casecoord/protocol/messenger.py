"""A message endpoint for the two messaging modes (casecoord.config, whose :class:`MessagingConfig` it takes):
numbering, and in reliable mode acks, duplicate suppression and retransmission. Sans-IO."""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from typing import Any

from casecoord.config.network import MessagingConfig
from casecoord.protocol.messages import UNACKED, Ack, Message


@dataclass(slots=True)
class Outgoing:
    dst: str | None  # None: every teammate
    msg: Message


@dataclass(slots=True)
class _Pending:
    msg: Message
    dst: str
    due: float
    rto: float
    deadline: float


class Messenger:
    """One endpoint (a robot or the coordinator): numbers what it sends, and in reliable mode acks what it
    gets, drops duplicates and retransmits until acked. Every message it builds carries :attr:`term` (the
    coordinator's own; a robot's, the highest it has heard); an ack, the term of what it acknowledges."""

    def __init__(self, me: str, peers: list[str], config: MessagingConfig) -> None:
        self.me = me
        self.peers = [p for p in peers if p != me]
        self.config = config
        self.reliable = config.mode == "reliable"
        self.seq = 0
        self.term = 0
        self.pending: dict[tuple[str, int], _Pending] = {}
        self._seen: dict[str, tuple[set[int], deque[int]]] = {}
        self.counts = {"sent": 0, "retransmitted": 0, "expired": 0, "duplicates": 0, "acks": 0}

    def send(self, now: float, kind: type, dst: str | None = None, **fields: Any) -> list[Outgoing]:
        """Build a ``kind`` message from this endpoint and send it to ``dst`` (None: all peers) at ``now``."""
        self.seq += 1
        msg = kind(self.me, self.seq, **fields, term=self.term)
        self.counts["sent"] += 1
        if self.reliable and not isinstance(msg, UNACKED):
            c = self.config
            for d in ([dst] if dst is not None else self.peers):
                self.pending[(d, msg.seq)] = _Pending(msg, d, now + c.rto, c.rto, now + c.deadline)
        return [Outgoing(dst, msg)]

    def receive(self, t: float, msg: Message) -> tuple[Message | None, list[Outgoing]]:
        """A received message: what to hand to the state machine (None for acks and duplicates), and any ack."""
        if isinstance(msg, Ack):
            if msg.of == self.me:
                self.pending.pop((msg.sender, msg.acked), None)
            return None, []
        if not self.reliable or isinstance(msg, UNACKED):
            return msg, []
        self.seq += 1
        self.counts["acks"] += 1
        ack = [Outgoing(msg.sender, Ack(self.me, self.seq, msg.sender, msg.seq, msg.term))]
        seen, order = self._seen.setdefault(msg.sender, (set(), deque()))
        if msg.seq in seen:
            self.counts["duplicates"] += 1
            return None, ack  # ack again: the first ack may have been lost
        seen.add(msg.seq)
        order.append(msg.seq)
        if len(order) > 512:
            seen.discard(order.popleft())
        return msg, ack

    def tick(self, t: float) -> list[Outgoing]:
        """Retransmissions due at ``t``; messages past their deadline are given up."""
        if not self.pending:
            return []
        out = []
        c = self.config
        for key, p in list(self.pending.items()):
            if t >= p.deadline:
                del self.pending[key]
                self.counts["expired"] += 1
            elif t >= p.due:
                p.rto = min(p.rto * c.backoff, c.max_rto)
                p.due = t + p.rto
                self.counts["retransmitted"] += 1
                out.append(Outgoing(p.dst, p.msg))
        return out

    def forget(self, peer: str) -> None:
        """A peer that is gone (its daemon restarts with its sequence from 1): nothing more to it, nothing of it
        remembered as seen."""
        self._seen.pop(peer, None)
        for key in [k for k in self.pending if k[0] == peer]:
            del self.pending[key]

    def cancel(self, exec_id: int | None = None) -> None:
        """Stop retransmitting (messages of one execution, or all)."""
        if exec_id is None:
            self.pending.clear()
            return
        for key in [k for k, p in self.pending.items() if getattr(p.msg, "exec_id", None) == exec_id]:
            del self.pending[key]
