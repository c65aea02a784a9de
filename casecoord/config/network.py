"""The network's settings: the seeded model of the team's wireless network, per link (independent and bursty
Gilbert-Elliott loss, latency with jitter, duplication and reordering; the model itself is
:class:`casecoord.protocol.channel.Channel`), and the two messaging modes (the endpoint is
:class:`casecoord.protocol.messenger.Messenger`).

Messaging modes:

* ``simple``: the paper's layer. Each message is sent once; a loss only shows as a timeout or an abort later.
* ``reliable``: sequence numbers, acks, retransmission with exponential backoff until a deadline, duplicate
  suppression. (The coordinator's periodic re-announcement of the execution, ``Status``, is sent by the
  coordinator itself in this mode.)

Team states, acks and status announcements are never acknowledged: they are periodic or self-healing.
"""

from __future__ import annotations

import os
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator

from casecoord.config.args import endpoint_problem
from casecoord.config.coordination import CoordinationConfig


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



class MessagingConfig(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    mode: Literal["simple", "reliable"] = "simple"
    rto: float = Field(0.05, gt=0)  # first retransmission after this long without an ack
    backoff: float = Field(2.0, ge=1)
    max_rto: float = Field(0.4, gt=0)
    deadline: float = Field(4.0, gt=0)  # give up on a message after this long
    status_period: float = Field(0.25, gt=0)  # the coordinator's re-announcement (reliable mode)
    team_state_period: float = Field(0.2, gt=0)  # every robot's team-state broadcast


class BusConfigError(ValueError):
    """A bus that cannot work as configured (an identity or a certificate missing); one line. Exit 2."""


ZENOH_RUNTIMES = ("app", "acc", "tx", "rx", "net")


class BusConfig(BaseModel):
    """How a daemon joins the Zenoh network."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    mode: Literal["peer", "client", "router"] = "client"
    connect: tuple[str, ...] = ()  # e.g. tcp/192.168.1.10:7447 (the router)
    listen: tuple[str, ...] = ()
    multicast_scouting: bool = False  # on, it would mix this team with anything else on the LAN
    lease_ms: int = Field(2000, ge=500, le=60_000)  # a hung node is noticed after about 3/4 of this
    # ms a link this session listens for may hold unacknowledged data before the kernel ends it
    # (TCP_USER_TIMEOUT, casecoord.net.tcp): a router's write to a client that went off the network would otherwise
    # hold its forwarding to everyone for about 15 minutes; None: the lease; 0: the kernel's own retries
    unacked_ms: int | None = Field(None, ge=0, le=600_000)
    # bytes of send buffer on each TCP or TLS link this session listens for (SO_SNDBUF; the kernel caps it at
    # net.core.wmem_max): room for a lease of a client's samples, so that a client off the network has its
    # link ended (above) before a write to it has to wait; 0: the kernel's autotuning
    send_buffer: int = Field(1 << 20, ge=0, le=1 << 26)
    namespace: str | None = None  # isolates sessions sharing a router (tests)
    inbox: int = Field(1024, ge=8)  # bounded inboxes: the oldest sample goes when a reader falls behind
    express: bool = True  # send each sample at once instead of batching it (latency over throughput)
    # Zenoh's LowLatency transport on the links whose other end allows it too (no QoS priorities, which the
    # daemons do not use): a put is written out without the batching pipeline. Peers that learn of each other
    # through gossip dial one way only (the greater Zenoh id): with this transport, two peers that dialled each
    # other at once could keep a link that carried nothing
    transport: Literal["lowlatency", "universal"] = "lowlatency"
    # worker threads of each of Zenoh's runtimes in this process (``ZENOH_RUNTIME``, unless it is set); 0: Zenoh's
    # own default (more threads than a small robot CPU or a lockstep game on a few cores gains from)
    threads: int = Field(1, ge=0, le=64)
    # mutual TLS (``casecoord security init DIR``): DIR holds ca.pem and <identity>.pem/.key for every daemon;
    # relative to the team config's directory
    tls: str | None = None
    # s to wait for the network at the start (a client: its router, retried with backoff; a peer: its first
    # link), then give up (a daemon exits 3 and its service manager starts it again)
    connect_timeout: float = Field(10.0, gt=0, le=3600, allow_inf_nan=False)

    @field_validator("connect", "listen")
    @classmethod
    def _endpoints(cls, value: tuple[str, ...], info: Any) -> tuple[str, ...]:
        for e in value:
            problem = endpoint_problem(e, listen=info.field_name == "listen")
            if problem:
                raise ValueError(f"endpoint {e!r}: {problem}")
        return value

    def tls_files(self, identity: str | None) -> dict[str, str]:
        """The certificate files of ``identity`` under :attr:`tls`, checked (:class:`BusConfigError`)."""
        if identity is None:
            raise BusConfigError("a TLS bus needs an identity (the name of its certificate, e.g. robot-1 or lab)")
        d = self.tls.rstrip("/")
        files = {"ca": f"{d}/ca.pem", "cert": f"{d}/{identity}.pem", "key": f"{d}/{identity}.key"}
        for f in files.values():
            if not os.path.isfile(f):
                raise BusConfigError(f"bus.tls: no {f} (casecoord security init {d} writes the certificates of "
                                     f"every daemon, the router and the lab)")
        return files

    def unacked_bound(self) -> int:
        """The ``TCP_USER_TIMEOUT`` of the links this session listens for, in ms (0: none)."""
        return self.lease_ms if self.unacked_ms is None else self.unacked_ms

    def runtime(self) -> str | None:
        """The ``ZENOH_RUNTIME`` value for :attr:`threads` (None: Zenoh's default)."""
        if not self.threads:
            return None
        return "(" + ",".join(f"{r}:(worker_threads:{self.threads})" for r in ZENOH_RUNTIMES) + ")"


class BudgetConfig(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    messages: int = Field(1200, gt=0)  # per game, for the whole team
    minutes: float = Field(20.0, gt=0)  # the game's length those are for
    margin: float = Field(0.85, gt=0, le=1)  # plan for this share of the budget: losses, retransmissions, extra time
    burst: float = Field(25.0, gt=0)  # tokens a bucket holds (and starts with)
    min_interval: float = Field(0.5, gt=0)  # s between two team states of a robot, at least
    max_interval: float = Field(10.0, gt=0)  # s between two team states of a robot, at most
    move: float = Field(400.0, gt=0)  # mm: a significant change of position ...
    turn: float = Field(0.8, gt=0)  # rad: ... of heading ...
    ball: float = Field(700.0, gt=0)  # mm: ... of where the ball is seen
    # a case costs the team about 12 messages: the coordinator's (assignment, go, done, statuses, acks) are paid
    # as they go, the robots' (ready, done, acks) are charged to the coordinator when it starts the case, so that
    # it starts only as many cases as the team can pay for
    case_cost: float = Field(12.0, gt=0)  # tokens a coordinator needs before it starts a case
    case_reserve: float = Field(5.0, ge=0)  # tokens it is charged then, for the robots' messages
    coordinator_share: float = Field(0.4, gt=0, lt=1)  # of the team's budget; the robots share the rest evenly
    status_period: float = Field(5.0, gt=0)  # s between the coordinator's status re-announcements


SPL = BudgetConfig()


def budget_settings(messaging: MessagingConfig, coord: CoordinationConfig, config: BudgetConfig = SPL
                    ) -> tuple[MessagingConfig, CoordinationConfig]:
    """The protocol's settings under a budget: fewer status re-announcements, and teammates' team states taken as
    true for longer than the longest interval between two of them."""
    return (messaging.model_copy(update={"status_period": max(messaging.status_period, config.status_period)}),
            coord.model_copy(update={"teammate_timeout": max(coord.teammate_timeout, config.max_interval + 2.0)}))


def protocol_settings(protocol: str, deadlines: str | None = None) -> tuple[MessagingConfig, CoordinationConfig]:
    """What ``--protocol`` means: ``simple`` is the paper's layer (each message once, fixed deadlines);
    ``reliable`` is ours (acks, retransmission, re-announcement, and progress-aware deadlines).
    ``deadlines`` overrides the protocol's choice of deadlines."""
    chosen = deadlines or ("progress" if protocol == "reliable" else "fixed")
    return MessagingConfig(mode=protocol), CoordinationConfig(deadlines=chosen)
