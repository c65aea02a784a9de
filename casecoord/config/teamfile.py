"""A team's configuration file (``config/team.toml``) as validated models: who plays, how they connect, what they
play, the GameController, the kick-off spots. :func:`casecoord.net.team.load_team` reads it with everything it
names (the field and retrieval configs, the case library, the team key)."""

from __future__ import annotations

import math
import re
from typing import Any, Literal

from pydantic import Field, model_validator

from casecoord.config.args import HOST_PORT, MAX_ROBOT_ID, ROBOT, TEAM
from casecoord.config.base import MAX_TEAM
from casecoord.config.field import FieldGeometry
from casecoord.config.loading import Strict
from casecoord.config.network import BusConfig, ChannelConfig

COORDINATOR = "c"  # the coordinator's message endpoint (it runs on the retriever robot)
ROBOT_ID = re.compile(ROBOT.pattern)
RESERVED = frozenset((COORDINATOR, "all", "team", "retriever", "field"))


class TeamSection(Strict):
    name: str = Field("blue", pattern=f"^{TEAM.pattern}$")  # the key-expression chunk casecoord/<name>/...
    robots: tuple[str, ...] = ("1", "2")
    retriever: str = "1"  # the robot that runs the coordinator
    # the robots that may run it, in order (docs/failover.md); empty: the retriever alone. The first is the one
    # that starts active; with more than one, a standby takes over when the active one fails
    coordinators: tuple[str, ...] = ()
    goalkeeper: str = ""  # the robot that keeps goal and plays no case (robotd.implicit); empty: none

    @property
    def candidates(self) -> tuple[str, ...]:
        return self.coordinators or (self.retriever,)

    @model_validator(mode="after")
    def _retriever_plays(self) -> TeamSection:
        if len(set(self.robots)) != len(self.robots) or not self.robots:
            raise ValueError(f"robots must be distinct and not empty, got {list(self.robots)}")
        if len(self.robots) > MAX_TEAM:
            raise ValueError(f"a team has 1 to {MAX_TEAM} robots (an SPL team), got {len(self.robots)}")
        for r in self.robots:
            if not ROBOT_ID.fullmatch(r) or r in RESERVED:
                raise ValueError(f"robot id {r!r}: 1 to {MAX_ROBOT_ID} ASCII letters or digits (the messages' limit),"
                                 f" and none of {', '.join(sorted(RESERVED))} (key-expression words)")
        if self.coordinators:
            if len(set(self.coordinators)) != len(self.coordinators):
                raise ValueError(f"coordinators must be distinct, got {list(self.coordinators)}")
            strangers = [c for c in self.coordinators if c not in self.robots]
            if strangers:
                raise ValueError(f"coordinators {strangers} are not robots of the team {list(self.robots)}")
        if self.retriever not in self.robots:
            raise ValueError(f"retriever {self.retriever!r} is not one of the robots {list(self.robots)}")
        if self.goalkeeper and self.goalkeeper not in self.robots:
            raise ValueError(f"goalkeeper {self.goalkeeper!r} is not one of the robots {list(self.robots)}")
        if self.coordinators and self.retriever != self.coordinators[0]:
            raise ValueError(f"retriever {self.retriever!r} must be the first of the coordinators "
                             f"{list(self.coordinators)} (or left out)")
        return self

    @model_validator(mode="before")
    @classmethod
    def _retriever_first(cls, data: Any) -> Any:
        """Without a retriever, the first of the coordinators is it."""
        if isinstance(data, dict) and "retriever" not in data and data.get("coordinators"):
            first = data["coordinators"][0] if isinstance(data["coordinators"], list | tuple) else None
            if isinstance(first, str):
                return {**data, "retriever": first}
        return data


class PlaySection(Strict):
    mode: Literal["cbr", "implicit"] = "cbr"  # implicit: the retriever never retrieves
    protocol: Literal["simple", "reliable"] = "reliable"
    deadlines: Literal["fixed", "progress"] | None = None  # default: the protocol's
    budget: Literal["off", "spl"] = "off"  # spl: the team within 1200 messages per 20-minute game
    seed: int = 1


class SimSection(Strict):
    lockstep: bool = True  # a frame advances once every participant answered the previous one
    speed: float = Field(1.0, gt=0, le=1000)  # real-time mode: sim seconds per wall second
    minutes: float | None = Field(None, gt=0)  # stop (and report) after this much sim time; None: run on
    answer_timeout: float = Field(2.0, gt=0)  # s (wall) a lockstep frame waits for a silent participant
    start_timeout: float = Field(30.0, gt=0)  # s (wall) to wait for every configured participant at the start
    # lockstep: when a coordinator's token vanishes, the frames wait this long (wall) so that the standbys hear of
    # it before the team's clock, tens of times faster than the wall's, runs on (docs/failover.md)
    leave_pause: float = Field(0.5, ge=0, le=5.0)
    # lockstep: fieldsim asks the kernel for no CPU wake-up latency while it plays (PM QoS, /dev/cpu_dma_latency;
    # needs root): a lockstep frame is mostly threads waking each other, and idle CPUs wake slowly
    low_latency: bool = True
    # lockstep: the lab and ``casecoord up`` pin the daemons they start on one host to CPUs
    # (lab.launch.processes.cpu_plan): each keeps its caches, instead of all of them taking turns on every CPU (in
    # real time it would add latency)
    pin: bool = True
    # lockstep: the robots and retrieverd that the lab and ``casecoord up`` start run as SCHED_BATCH
    # (lab.launch.processes.batched): woken by a perception, they wait for their CPU instead of preempting fieldsim
    # while it puts the frame's other perceptions; answers still wake fieldsim at once
    batch: bool = True


class PathsSection(Strict):
    field: str = "field.toml"
    retrieval: str = "retrieval.toml"
    cases: tuple[str, ...] = ("../cases",)


class AuthSection(Strict):
    """Message authentication (casecoord.protocol.auth). The key itself is never in this file: it comes from
    ``$CASECOORD_TEAM_KEY`` or from ``key_file`` (e.g. /etc/casecoord/team.key, mode 0600)."""

    required: bool = False  # refuse to start without a key (on a real field: true)
    key_file: str | None = None


class GameControllerSection(Strict):
    """The SPL GameController (docs/gamecontroller.md): every robotd listens for its packets and publishes the
    game's state on the team's keys; the player numbers are the robot ids."""

    enabled: bool = False
    listen: str = "0.0.0.0:3838"  # host:port; on a real field 0.0.0.0:3838 (the GameController broadcasts)
    team_number: int = Field(1, ge=1, le=254)
    return_port: int = Field(3939, ge=0, le=65535)  # return packets to the sender's address; 0: none
    return_period: float = Field(0.5, gt=0, le=10.0)  # s between a robot's return packets (about 2 Hz)
    stale_after: float = Field(2.0, gt=0)  # s without a packet of its own before a robot takes a teammate's

    @model_validator(mode="after")
    def _listen(self) -> GameControllerSection:
        if not HOST_PORT.admits(self.listen):
            raise ValueError(f"listen {self.listen!r} is not {HOST_PORT.what}")
        return self


Pose = tuple[float, float, float]  # x, y (mm), theta (degrees): where a robot stands; we attack +x


class KickoffSection(Strict):
    """Where each robot walks in READY, for our kick-off (``own``) and the other team's (``opponent``); robots
    not named get a default spot in our half (:func:`default_kickoff`)."""

    own: dict[str, Pose] = Field(default_factory=dict)
    opponent: dict[str, Pose] = Field(default_factory=dict)


class TeamFile(Strict):
    team: TeamSection = TeamSection()
    bus: BusConfig = BusConfig()
    play: PlaySection = PlaySection()
    sim: SimSection = SimSection()
    paths: PathsSection = PathsSection()
    channel: ChannelConfig = ChannelConfig(latency=0.0, jitter=0.0)  # fault injection on send; default: none
    auth: AuthSection = AuthSection()
    gamecontroller: GameControllerSection = GameControllerSection()
    kickoff: KickoffSection = KickoffSection()

    @model_validator(mode="after")
    def _kickoff_robots(self) -> TeamFile:
        for side in ("own", "opponent"):
            strangers = sorted(set(getattr(self.kickoff, side)) - set(self.team.robots))
            if strangers:
                raise ValueError(f"kickoff.{side}: {strangers} are not robots of the team {list(self.team.robots)}")
        return self


# default kick-off spots by a robot's place in [team] robots, on the 5400 x 3600 field (scaled to others)
_OWN = ((-300, 0, 0), (-1200, 800, 0), (-1200, -800, 0), (-2000, 0, 0), (-1800, 1300, 0), (-1800, -1300, 0),
        (-2500, 0, 0))
_OPPONENT = ((-700, 0, 0), (-1300, 900, 0), (-1300, -900, 0), (-2000, 0, 0), (-1900, 1300, 0), (-1900, -1300, 0),
             (-2500, 0, 0))


def default_kickoff(index: int, own: bool, length: float = 5400.0, width: float = 3600.0) -> Pose:
    x, y, th = (_OWN if own else _OPPONENT)[index % len(_OWN)]
    return (x * length / 5400.0, y * width / 3600.0, float(th))


def kickoff_poses(index: int, field: FieldGeometry, own: Pose | None = None, opponent: Pose | None = None
                  ) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """A robot's kick-off poses (ours, the other team's) in mm and radians: those given, else the defaults for
    its place ``index`` in the team."""
    own = own or default_kickoff(index, True, field.length, field.width)
    opponent = opponent or default_kickoff(index, False, field.length, field.width)
    return (own[0], own[1], math.radians(own[2])), (opponent[0], opponent[1], math.radians(opponent[2]))
