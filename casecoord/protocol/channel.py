"""The team's wireless network as a seeded model, per link (sender, receiver): when, and how often, a frame sent
on it arrives. Its settings are :class:`casecoord.config.network.ChannelConfig`. Sans-IO."""

from __future__ import annotations

import random
from dataclasses import dataclass, field

from casecoord.config.network import ChannelConfig


@dataclass(slots=True)
class _Link:
    rng: random.Random
    bad: bool = False
    sent: int = 0
    lost: int = 0


@dataclass
class Channel:
    """Frames sent on a link (sender, receiver) arrive zero, one or two times, each after some latency."""

    config: ChannelConfig
    seed: int = 0
    links: dict[tuple[str, str], _Link] = field(default_factory=dict)

    def _link(self, src: str, dst: str) -> _Link:
        link = self.links.get((src, dst))
        if link is None:
            link = self.links[(src, dst)] = _Link(random.Random(f"{self.seed}:link:{src}>{dst}"))
        return link

    def transmit(self, t: float, src: str, dst: str) -> list[float]:
        """Arrival times of one frame sent at ``t`` from ``src`` to ``dst`` (empty when lost)."""
        c = self.config
        link = self._link(src, dst)
        link.sent += 1
        rng = link.rng
        if c.burst_enter > 0:
            link.bad = (rng.random() >= c.burst_leave) if link.bad else (rng.random() < c.burst_enter)
        lost = (link.bad and rng.random() < c.burst_loss) or (c.loss > 0 and rng.random() < c.loss)
        if lost:
            link.lost += 1
            return []
        copies = 2 if c.duplicate > 0 and rng.random() < c.duplicate else 1
        out = []
        for _ in range(copies):
            delay = max(0.0, c.latency + (rng.gauss(0.0, c.jitter) if c.jitter else 0.0))
            if c.reorder > 0 and rng.random() < c.reorder:
                delay += c.reorder_delay
            out.append(t + delay)
        return out

    def stats(self) -> dict[str, int]:
        return {"sent": sum(lk.sent for lk in self.links.values()), "lost": sum(lk.lost for lk in self.links.values())}
