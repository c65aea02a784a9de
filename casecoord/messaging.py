"""Message endpoints for the two messaging modes (sans-IO).

* ``simple``: the paper's layer. Each message is sent once; a loss only shows as a timeout or an abort later.
* ``reliable``: sequence numbers, acks, retransmission with exponential backoff until a deadline, duplicate
  suppression. (The coordinator's periodic re-announcement of the execution, ``Status``, is sent by the
  coordinator itself in this mode.)

Team states, acks and status announcements are never acknowledged: they are periodic or self-healing.

The settings are :class:`MessagingConfig`, here; the endpoint, :class:`Messenger`, and what it sends,
:class:`Outgoing`, are in :mod:`casecoord.messenger` (no pydantic model there, so that it can be compiled:
casecoord.accel), and importable from here too.
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field


class MessagingConfig(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    mode: Literal["simple", "reliable"] = "simple"
    rto: float = Field(0.05, gt=0)  # first retransmission after this long without an ack
    backoff: float = Field(2.0, ge=1)
    max_rto: float = Field(0.4, gt=0)
    deadline: float = Field(4.0, gt=0)  # give up on a message after this long
    status_period: float = Field(0.25, gt=0)  # the coordinator's re-announcement (reliable mode)
    team_state_period: float = Field(0.2, gt=0)  # every robot's team-state broadcast


def __getattr__(name: str) -> Any:
    if name in ("Messenger", "Outgoing"):  # at first use: casecoord.messenger imports this module
        from casecoord import messenger

        return getattr(messenger, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
