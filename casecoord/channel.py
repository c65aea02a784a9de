"""A seeded model of the team's wireless network, per link: independent and bursty (Gilbert-Elliott) loss,
latency with jitter, duplication and reordering. Sans-IO: it says when (and how often) a frame arrives."""

from __future__ import annotations

import random
from dataclasses import dataclass, field
from typing import Any

from pydantic import BaseModel, ConfigDict, Field


class ChannelConfig(BaseModel):
    """Per-link behaviour. ``burst_*`` is a Gilbert-Elliott chain stepped once per frame sent on the link."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    loss: float = Field(0.0, ge=0, le=1)  # independent loss probability
    burst_enter: float = Field(0.0, ge=0, le=1)  # P(good -> bad) per frame
    burst_leave: float = Field(1.0, gt=0, le=1)  # P(bad -> good) per frame
    burst_loss: float = Field(1.0, ge=0, le=1)  # loss probability in the bad state
    latency: float = Field(0.004, ge=0)  # seconds
    jitter: float = Field(0.002, ge=0)  # standard deviation of the latency, seconds
    duplicate: float = Field(0.0, ge=0, le=1)
    reorder: float = Field(0.0, ge=0, le=1)  # probability that a frame is held back ...
    reorder_delay: float = Field(0.03, ge=0)  # ... by this much more

    @classmethod
    def with_loss(cls, p: float, burst_length: float = 0.0, **fields: float) -> ChannelConfig:
        """Mean loss ``p``: independent (``burst_length`` 0), or in bursts, a Gilbert-Elliott chain whose bad state
        loses every frame and lasts ``burst_length`` frames on average, so ``P(good->bad) = p * leave / (1 - p)``
        with ``leave = 1 / burst_length``."""
        if not burst_length or p == 0:
            return cls(loss=p, **fields)
        leave = 1.0 / burst_length
        return cls(burst_enter=min(1.0, p * leave / (1.0 - p)), burst_leave=leave, burst_loss=1.0, **fields)

    @property
    def lossless(self) -> bool:
        return self.loss == 0 and self.burst_enter == 0 and self.duplicate == 0

    def describe(self) -> dict[str, Any]:
        return self.model_dump()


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
