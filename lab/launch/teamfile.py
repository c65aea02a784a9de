"""The team configs the lab writes for the daemons it starts (:class:`LabTeam`, written with tomli-w), and the
daemons' command lines."""

from __future__ import annotations

import secrets
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import tomli_w

from casecoord.config.coordination import CoordinationConfig
from casecoord.config.field import FieldConfig
from casecoord.config.network import ChannelConfig, MessagingConfig
from casecoord.config.retrieval import RetrievalConfig

ROOT = Path(__file__).resolve().parents[2]


def _toml(tables: dict[str, Any]) -> str:
    """Tables as TOML (tomli-w), the unset values (None) left out: the config's defaults hold for them."""
    def drop(v: Any) -> Any:
        return {k: drop(x) for k, x in v.items() if x is not None} if isinstance(v, dict) else v
    return tomli_w.dumps(drop(tables))


@dataclass(frozen=True)
class LabTeam:
    """A team config the lab writes for the daemons it starts (:func:`write_team`): the settings of ``team.toml``
    a test, a benchmark or an experiment over Zenoh chooses, each with the value that suits the lab by default."""

    endpoint: str  # the router the daemons are clients of, or (``peer``) the peer they first meet
    # who plays
    robots: tuple[str, ...] = ("1", "2")
    coordinators: tuple[str, ...] = ()  # [team] coordinators: the failover's candidates
    goalkeeper: str | None = None
    name: str = "blue"
    # what they play
    mode: str = "cbr"
    messaging: MessagingConfig = field(default_factory=lambda: MessagingConfig(mode="reliable"))
    coord: CoordinationConfig = field(default_factory=CoordinationConfig)
    seed: int = 1
    budget: str = "off"
    cases: tuple[str, ...] = (str(ROOT / "cases"),)
    config: FieldConfig = field(default_factory=FieldConfig)
    # the lab library's retrieval config, so that both engines retrieve alike
    retrieval: RetrievalConfig = field(default_factory=RetrievalConfig)
    channel: ChannelConfig = field(default_factory=lambda: ChannelConfig(latency=0.0, jitter=0.0))
    gamecontroller: dict[str, Any] | None = None  # the [gamecontroller] table
    # how they connect
    peer: bool = False  # Zenoh peers that meet through ``endpoint`` and then talk directly (one hop less)
    tls: Path | None = None
    connect_timeout: float | None = None  # [bus] connect_timeout (None: the default)
    sign: bool = True  # a fresh random team key in team.key (mode 0600) beside the config: every message signed
    # the simulation's pace
    lockstep: bool = True
    speed: float = 1.0
    minutes: float | None = None
    low_latency: bool = True
    batch: bool = True

    def __post_init__(self) -> None:
        """A setting given as None (an experiment's "the default") is the default."""
        for name in ("messaging", "coord", "config", "retrieval", "channel"):
            if getattr(self, name) is None:
                object.__setattr__(self, name, type(self).__dataclass_fields__[name].default_factory())  # type: ignore[misc]

    def tables(self) -> dict[str, Any]:
        """The team config's tables (``team.toml``), its files named relative to it."""
        bus = ({"mode": "peer", "connect": [self.endpoint], "listen": ["tcp/127.0.0.1:0"], "lease_ms": 2000}
               if self.peer else {"mode": "client", "connect": [self.endpoint], "lease_ms": 2000,
                                  "tls": str(self.tls) if self.tls else None})
        return {
            "team": {"name": self.name, "robots": list(self.robots), "retriever": (self.coordinators or self.robots)[0],
                     "coordinators": list(self.coordinators) or None, "goalkeeper": self.goalkeeper or None},
            "bus": {**bus, "connect_timeout": self.connect_timeout},
            "play": {"mode": self.mode, "protocol": self.messaging.mode, "deadlines": self.coord.deadlines,
                     "seed": self.seed, "budget": self.budget},
            "sim": {"lockstep": self.lockstep, "speed": self.speed, "low_latency": self.low_latency,
                    "batch": self.batch, "minutes": self.minutes},
            "paths": {"field": "field.toml", "retrieval": "retrieval.toml", "cases": list(self.cases)},
            "channel": self.channel.model_dump(),
            "gamecontroller": self.gamecontroller,
            "auth": {"required": True, "key_file": "team.key"} if self.sign else None,
        }


def write_team(directory: Path, team: LabTeam) -> Path:
    """``team``'s config in ``directory``, with its field and retrieval configs beside it (and its key when it
    signs); the path of ``team.toml``."""
    directory.mkdir(parents=True, exist_ok=True)
    (directory / "field.toml").write_text(_toml(team.config.model_dump()))
    (directory / "retrieval.toml").write_text(_toml({"retrieval": team.retrieval.model_dump()}))
    if team.sign:
        key_file = directory / "team.key"
        key_file.touch(mode=0o600)
        key_file.write_text(secrets.token_hex(32) + "\n")
    path = directory / "team.toml"
    path.write_text(_toml(team.tables()))
    return path


def daemon_commands(config: Path, robots: tuple[str, ...], fieldsim: bool = True,
                    fieldsim_args: tuple[str, ...] = (), trials: bool = False, coordinators: tuple[str, ...] = (),
                    events: Path | None = None, gamecontroller: str | None = None) -> dict[str, list[str]]:
    """The command line of every daemon of a team, by name (``trials``: experiment 1, all with ``--trials``).
    With several ``coordinators`` (the failover's candidates), one retrieverd per candidate, ``retrieverd.<id>``.
    ``events``: a folder where robotd and retrieverd record their events (casecoord.net.eventlog). ``gamecontroller``:
    HOST:PORT, the robots listen there for the GameController's packets."""
    py = sys.executable
    extra = ["--trials"] if trials else []
    gc = ["--gamecontroller", gamecontroller] if gamecontroller else []
    out: dict[str, list[str]] = {}

    def record(name: str) -> list[str]:
        return ["--events", str(events / f"{name}.mcap")] if events is not None else []

    if fieldsim:
        out["fieldsim"] = [py, "-m", "fieldsim", "--config", str(config), *fieldsim_args, *extra]
    if len(coordinators) > 1:
        for c in coordinators:
            out[f"retrieverd.{c}"] = [py, "-m", "retrieverd", "--config", str(config), "--robot", c,
                                      *record(f"retrieverd.{c}"), *extra, *gc]
    else:
        out["retrieverd"] = [py, "-m", "retrieverd", "--config", str(config), *record("retrieverd"), *extra, *gc]
    for rid in robots:
        out[f"robotd.{rid}"] = [py, "-m", "robotd", "--config", str(config), "--robot", rid,
                                *record(f"robotd.{rid}"), *extra, *gc]
    return out


def process_name(daemon: str, coordinators: tuple[str, ...] = ()) -> str:
    """The process of a daemon named as on the bus (``robot/1`` -> ``robotd.1``, ``retriever/1`` -> ``retrieverd``,
    or ``retrieverd.1`` with several coordinator candidates)."""
    role, _, ident = daemon.partition("/")
    retriever = f"retrieverd.{ident}" if len(coordinators) > 1 else "retrieverd"
    return {"robot": f"robotd.{ident}", "retriever": retriever}.get(role, role)
