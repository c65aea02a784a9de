"""A seeded model of the team's wireless network, per link: independent and bursty (Gilbert-Elliott) loss,
latency with jitter, duplication and reordering. Sans-IO: it says when (and how often) a frame arrives.

Its settings are :class:`ChannelConfig`, here; the model itself, :class:`Channel`, is in :mod:`casecoord.links`
(a module without a pydantic model, so that it can be compiled: casecoord.accel) and is importable from here too."""

from __future__ import annotations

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


def __getattr__(name: str) -> Any:
    if name == "Channel":  # at first use: casecoord.links imports this module
        from casecoord.links import Channel

        return Channel
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
