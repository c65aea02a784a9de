"""A team's configuration for the daemons (``config/team.toml``, its models in :mod:`casecoord.config.teamfile`),
loaded with everything it names.

Paths in the file are relative to the file's own directory. :func:`load_team` validates the file, the field and
retrieval configs it names and the case library, and raises :class:`TeamError` with every problem found, so a
daemon can refuse to start with the full report.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

from pydantic import ValidationError

from casecoord.cases.errors import LibraryError
from casecoord.cases.library import Library, load_library
from casecoord.config.base import ConfigError
from casecoord.config.coordination import CoordinationConfig
from casecoord.config.field import FieldConfig, load_field_config
from casecoord.config.loading import read_toml
from casecoord.config.network import SPL, MessagingConfig, budget_settings, protocol_settings
from casecoord.config.retrieval import RetrievalConfig, load_retrieval_config
from casecoord.config.teamfile import GameControllerSection, TeamFile, kickoff_poses
from casecoord.protocol.auth import KEY_ENV, AuthKeyError, load_key
from casecoord.protocol.setup import TeamSetup


class TeamError(Exception):
    """A team configuration that cannot be used; the message lists every problem with its file."""


@dataclass(frozen=True)
class Team:
    path: Path
    file: TeamFile
    field: FieldConfig
    library: Library
    messaging: MessagingConfig
    coord: CoordinationConfig
    key: bytes | None = None  # the team key (None: messages are not signed)

    @property
    def name(self) -> str:
        return self.file.team.name

    def with_gamecontroller(self, listen: str | None) -> Team:
        """This team with the GameController on, listening on ``listen`` (``casecoord up --gamecontroller``);
        unchanged for None."""
        if listen is None:
            return self
        return self._gamecontroller(self.file.gamecontroller.model_copy(update={"enabled": True, "listen": listen}))

    def with_gamecontroller_of(self, other: Team) -> Team:
        """This team with ``other``'s ``[gamecontroller]`` (a reload keeps the link that runs)."""
        return self._gamecontroller(other.file.gamecontroller)

    def _gamecontroller(self, section: GameControllerSection) -> Team:
        return dataclasses.replace(self, file=self.file.model_copy(update={"gamecontroller": section}))

    def kickoff(self, robot: str) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
        """The robot's kick-off poses (own, the other team's) in mm and radians: ``[kickoff]``'s, or defaults."""
        k = self.file.kickoff
        return kickoff_poses(self.file.team.robots.index(robot), self.field.field, k.own.get(robot),
                             k.opponent.get(robot))

    def setup(self, library: Library | None = None) -> TeamSetup:
        """What its robots' brains and coordinators are built from (``library``: another one, a trial's)."""
        tf = self.file
        return TeamSetup(library or self.library, self.field, self.coord, tf.team.robots, tf.team.candidates,
                         {r: self.kickoff(r) for r in tf.team.robots}, SPL if tf.play.budget == "spl" else None,
                         tf.gamecontroller.enabled, tf.team.goalkeeper or None)


def _resolve(base: Path, p: str) -> Path:
    q = Path(p)
    return q if q.is_absolute() else base / q


def load_team(path: str | Path) -> Team:
    path = Path(path)
    try:
        raw = read_toml(path)
    except ConfigError as exc:
        raise TeamError(str(exc)) from None
    try:
        tf = TeamFile.model_validate(raw)
    except ValidationError as exc:
        raise TeamError("\n".join(f"{path}: {'.'.join(str(p) for p in e['loc'])}: "
                                  f"{e['msg'].removeprefix('Value error, ')}" for e in exc.errors())) from None
    base = path.parent
    problems: list[str] = []
    field_cfg, retrieval = FieldConfig(), RetrievalConfig()
    for what, loader in (("field", load_field_config), ("retrieval", load_retrieval_config)):
        p = _resolve(base, getattr(tf.paths, what))
        if not p.exists():
            problems.append(f"{path}: paths.{what}: {p} does not exist")
            continue
        try:
            if what == "field":
                field_cfg = loader(p)
            else:
                retrieval = loader(p)
        except ConfigError as exc:
            problems.append(str(exc))
    cases = [_resolve(base, c) for c in tf.paths.cases]
    for c in cases:
        if not c.exists():
            problems.append(f"{path}: paths.cases: {c} does not exist")
    library = None
    if not problems:
        try:
            library = load_library(cases, field_cfg, retrieval)
        except LibraryError as exc:
            problems.append(exc.report())
    key = None
    try:
        key = load_key(_resolve(base, tf.auth.key_file) if tf.auth.key_file else None)
    except AuthKeyError as exc:
        problems.append(f"{path}: auth: {exc}")
    if key is None and tf.auth.required and not problems:
        problems.append(f"{path}: auth.required: no team key (set ${KEY_ENV} or auth.key_file)")
    if tf.bus.mode == "client" and not tf.bus.connect and not tf.bus.multicast_scouting:
        problems.append(f"{path}: bus.connect: a client needs the router's endpoint, e.g. "
                        f"connect = [\"tcp/192.168.1.10:7447\"]")
    if tf.bus.tls:
        tls = _resolve(base, tf.bus.tls)
        if not (tls / "ca.pem").exists():
            problems.append(f"{path}: bus.tls: {tls} has no ca.pem (make it with: casecoord security init {tls})")
        tf = tf.model_copy(update={"bus": tf.bus.model_copy(update={"tls": str(tls)})})
    if problems:
        raise TeamError("\n".join(problems))
    messaging, coord = protocol_settings(tf.play.protocol, tf.play.deadlines)
    if tf.play.budget == "spl":
        messaging, coord = budget_settings(messaging, coord, SPL)
    return Team(path, tf, field_cfg, library, messaging, coord, key)
