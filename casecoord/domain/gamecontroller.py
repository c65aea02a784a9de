"""The RoboCup SPL GameController's packets: ``RoboCupGameControlData`` (header ``RGme``, struct version 18,
118 bytes, UDP port 3838) and the robots' ``RoboCupGameControlReturnData`` (``RGrt``, version 4, 32 bytes, UDP
port 3939 at the sender's address). Little-endian, no padding, laid out as the C structs of
``RoboCupGameControlData.h`` in RoboCup-SPL/GameController3 (the fields, in order, are in the comment above
each struct below).

Sans-IO: :func:`decode` takes bytes and returns a :class:`GameControlData` or raises :class:`PacketError` with
the reason (wrong size, header, version, an unknown state); it never raises anything else, whatever the bytes.
"""

from __future__ import annotations

import json
import math
import struct
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError

DATA_PORT = 3838
RETURN_PORT = 3939
HEADER = b"RGme"
VERSION = 18
RETURN_HEADER = b"RGrt"
RETURN_VERSION = 4
MAX_NUM_PLAYERS = 20
KICKING_TEAM_NONE = 255

STATES = ("INITIAL", "READY", "SET", "PLAYING", "FINISHED", "STANDBY")
SET_PLAYS = ("NONE", "GOAL_KICK", "PUSHING_FREE_KICK", "CORNER_KICK", "KICK_IN", "PENALTY_KICK")
GAME_PHASES = ("NORMAL", "PENALTYSHOOT", "OVERTIME", "TIMEOUT")
COMPETITION_PHASES = ("ROUNDROBIN", "PLAYOFF")
PENALTIES = {0: "NONE", 1: "ILLEGAL_BALL_CONTACT", 2: "PLAYER_PUSHING", 3: "ILLEGAL_MOTION_IN_SET",
             4: "INACTIVE_PLAYER", 5: "ILLEGAL_POSITION", 6: "LEAVING_THE_FIELD", 7: "REQUEST_FOR_PICKUP",
             8: "LOCAL_GAME_STUCK", 9: "ILLEGAL_POSITION_IN_SET", 10: "PLAYER_STANCE",
             11: "ILLEGAL_MOTION_IN_STANDBY", 14: "SUBSTITUTE", 15: "MANUAL"}
PENALTY_CODES = {name: code for code, name in PENALTIES.items()}

# header[4], version, packetNumber, playersPerTeam, competitionPhase, competitionType, gamePhase, state, setPlay,
# firstHalf, kickingTeam (uint8 each), secsRemaining, secondaryTime (int16)
_HEAD = struct.Struct("<4s10B2h")
# teamNumber, fieldPlayerColour, goalkeeperColour, goalkeeper, score, penaltyShot (uint8), singleShots,
# messageBudget (uint16), then players[20] of (penalty, secsTillUnpenalised) (uint8 each)
_TEAM = struct.Struct(f"<6B2H{2 * MAX_NUM_PLAYERS}B")
DATA_SIZE = _HEAD.size + 2 * _TEAM.size  # 118
# header[4], version, playerNum, teamNum, fallen (uint8), pose[3], ballAge, ball[2] (float32)
_RETURN = struct.Struct("<4s4B6f")
RETURN_SIZE = _RETURN.size  # 32


class PacketError(ValueError):
    """A packet that is not one we take; the message is the reason (it is counted by it)."""


@dataclass(frozen=True, slots=True)
class RobotInfo:
    penalty: int = 0
    secs_till_unpenalised: int = 0

    @property
    def penalized(self) -> bool:
        return self.penalty != 0

    @property
    def penalty_name(self) -> str:
        return PENALTIES.get(self.penalty, f"UNKNOWN_{self.penalty}")


@dataclass(frozen=True, slots=True)
class TeamInfo:
    team_number: int
    field_player_colour: int = 0
    goalkeeper_colour: int = 0
    goalkeeper: int = 1
    score: int = 0
    penalty_shot: int = 0
    single_shots: int = 0
    message_budget: int = 0
    players: tuple[RobotInfo, ...] = field(default_factory=lambda: (RobotInfo(),) * MAX_NUM_PLAYERS)

    def player(self, number: int) -> RobotInfo:
        """Player ``number`` (1 to 20); an unknown number is a player without penalty."""
        return self.players[number - 1] if 1 <= number <= len(self.players) else RobotInfo()


@dataclass(frozen=True, slots=True)
class GameControlData:
    teams: tuple[TeamInfo, TeamInfo]
    packet_number: int = 0
    players_per_team: int = 5
    competition_phase: int = 0
    competition_type: int = 0
    game_phase: int = 0
    state: int = 0
    set_play: int = 0
    first_half: int = 1
    kicking_team: int = KICKING_TEAM_NONE
    secs_remaining: int = 600
    secondary_time: int = 0

    @property
    def state_name(self) -> str:
        return STATES[self.state]

    @property
    def set_play_name(self) -> str:
        return SET_PLAYS[self.set_play]

    @property
    def game_phase_name(self) -> str:
        return GAME_PHASES[self.game_phase]

    def team(self, number: int) -> TeamInfo | None:
        """The team with that team number, if it plays in this game."""
        return next((t for t in self.teams if t.team_number == number), None)

    def opponent(self, number: int) -> TeamInfo | None:
        """The other team of a game that team ``number`` plays."""
        if self.team(number) is None:
            return None
        return next((t for t in self.teams if t.team_number != number), self.teams[1])

    def encode(self) -> bytes:
        head = _HEAD.pack(HEADER, VERSION, self.packet_number & 0xFF, self.players_per_team,
                          self.competition_phase, self.competition_type, self.game_phase, self.state, self.set_play,
                          self.first_half, self.kicking_team, self.secs_remaining, self.secondary_time)
        return head + b"".join(_team_bytes(t) for t in self.teams)


def _team_bytes(t: TeamInfo) -> bytes:
    players = list(t.players)[:MAX_NUM_PLAYERS] + [RobotInfo()] * (MAX_NUM_PLAYERS - len(t.players))
    flat = [v for p in players for v in (p.penalty, p.secs_till_unpenalised)]
    return _TEAM.pack(t.team_number, t.field_player_colour, t.goalkeeper_colour, t.goalkeeper, t.score,
                      t.penalty_shot, t.single_shots, t.message_budget, *flat)


def _check_frame(data: bytes, header: bytes, version: int, size: int) -> None:
    """The header, the version and the size of a packet, in that order: :class:`PacketError` names the first
    that is wrong."""
    if len(data) >= 4 and data[:4] != header:
        raise PacketError("header")
    if len(data) < 5:
        raise PacketError("size")
    if data[4] != version:
        raise PacketError("version")
    if len(data) != size:
        raise PacketError("size")


def decode(data: bytes) -> GameControlData:
    """A GameController packet; :class:`PacketError` with the reason when it is not one of version 18."""
    _check_frame(data, HEADER, VERSION, DATA_SIZE)
    (_, _, number, per_team, comp_phase, comp_type, game_phase, state, set_play, first_half, kicking,
     secs, secondary) = _HEAD.unpack_from(data, 0)
    if state >= len(STATES):
        raise PacketError("state")
    if set_play >= len(SET_PLAYS):
        raise PacketError("set play")
    if game_phase >= len(GAME_PHASES):
        raise PacketError("game phase")
    teams = []
    for k in range(2):
        v = _TEAM.unpack_from(data, _HEAD.size + k * _TEAM.size)
        players = tuple(RobotInfo(v[8 + 2 * i], v[9 + 2 * i]) for i in range(MAX_NUM_PLAYERS))
        teams.append(TeamInfo(*v[:8], players=players))
    return GameControlData((teams[0], teams[1]), number, per_team, comp_phase, comp_type, game_phase, state,
                           set_play, first_half, kicking, secs, secondary)


@dataclass(frozen=True, slots=True)
class ReturnData:
    """A robot's answer: who it is, whether it is fallen, its pose (mm, mm, rad; the field's centre, +x towards
    the goal it attacks) and the ball (seconds since seen, -1 never; relative to the robot, mm)."""

    player_num: int
    team_num: int
    fallen: bool = False
    pose: tuple[float, float, float] = (0.0, 0.0, 0.0)
    ball_age: float = -1.0
    ball: tuple[float, float] = (0.0, 0.0)

    def encode(self) -> bytes:
        return _RETURN.pack(RETURN_HEADER, RETURN_VERSION, self.player_num, self.team_num, int(self.fallen),
                            *self.pose, self.ball_age, *self.ball)


def decode_return(data: bytes) -> ReturnData:
    """A robot's return packet; :class:`PacketError` with the reason when it is not one of version 4."""
    _check_frame(data, RETURN_HEADER, RETURN_VERSION, RETURN_SIZE)
    _, _, player, team, fallen, x, y, theta, age, bx, by = _RETURN.unpack(data)
    if not all(math.isfinite(v) for v in (x, y, theta, age, bx, by)):
        raise PacketError("not finite")
    return ReturnData(player, team, fallen == 1, (x, y, theta), age, (bx, by))


# --- the team's view of the game ------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class GameState:
    """What the team takes from the newest packet for it: the game's state and set play, the clock, who kicks,
    the score, our message budget and our players' penalties (by robot id: the player numbers are the ids)."""

    state: str
    set_play: str
    game_phase: str
    first_half: bool
    secs_remaining: int
    secondary_time: int
    kicking: str  # "own", "opponent" or "none"
    score: tuple[int, int]  # (ours, theirs)
    message_budget: int
    penalties: dict[str, tuple[str, int]]  # robot id -> (penalty, secs till unpenalised), penalised ones only
    packet_number: int
    source: str  # host:port of the GameController that sent it

    def penalized(self, robot: str) -> bool:
        return robot in self.penalties

    def secs_left(self, half_seconds: float = 600.0) -> float:
        """Seconds of the game left: this half's, and a whole second half while in the first."""
        return max(0, self.secs_remaining) + (half_seconds if self.first_half else 0.0)

    def to_dict(self) -> dict:
        return {"state": self.state, "set_play": self.set_play, "game_phase": self.game_phase,
                "first_half": self.first_half, "secs_remaining": self.secs_remaining,
                "secondary_time": self.secondary_time, "kicking": self.kicking, "score": list(self.score),
                "message_budget": self.message_budget,
                "penalties": {r: [p, s] for r, (p, s) in self.penalties.items()},
                "packet_number": self.packet_number, "source": self.source}


def game_state(packet: GameControlData, team_number: int, robots: tuple[str, ...], source: str) -> GameState:
    """The team's view of a packet that names team ``team_number`` (:meth:`GameControlData.team` is not None)."""
    ours, theirs = packet.team(team_number), packet.opponent(team_number)
    assert ours is not None and theirs is not None
    kicking = ("none" if packet.kicking_team == KICKING_TEAM_NONE else
               "own" if packet.kicking_team == team_number else "opponent")
    penalties = {}
    for rid in robots:
        if rid.isdigit() and 1 <= int(rid) <= MAX_NUM_PLAYERS:
            info = ours.player(int(rid))
            if info.penalized:
                penalties[rid] = (info.penalty_name, info.secs_till_unpenalised)
    return GameState(packet.state_name, packet.set_play_name, packet.game_phase_name, bool(packet.first_half),
                     packet.secs_remaining, packet.secondary_time, kicking, (ours.score, theirs.score),
                     ours.message_budget, penalties, packet.packet_number, source)


@dataclass
class Listener:
    """Sans-IO: the packets a socket received, in; the team's :class:`GameState`, out. Packets for other teams
    and bad ones are counted by reason (``header``, ``version``, ``size``, ``state``, ``set play``, ``game
    phase``, ``not our team``) and ignored; nothing raises."""

    team_number: int
    robots: tuple[str, ...]
    packets: int = 0  # accepted
    rejected: Counter[str] = field(default_factory=Counter)
    state: GameState | None = None
    last_t: float | None = None  # when the newest accepted packet came

    def receive(self, t: float, data: bytes, source: str) -> GameState | None:
        """A datagram from ``source`` (host:port); the new state when it is a packet for our team."""
        try:
            packet = decode(data)
        except PacketError as exc:
            self._reject(str(exc))
            return None
        if packet.team(self.team_number) is None:
            self._reject("not our team")
            return None
        self.packets += 1
        self.last_t = t
        self.state = game_state(packet, self.team_number, self.robots, source)
        return self.state

    def _reject(self, why: str) -> None:
        self.rejected[why] += 1


# --- the game's state on the team's keys (``casecoord/<team>/game/<robot>``, JSON) ---------------------------


State = Literal[STATES]  # type: ignore[valid-type]
SetPlay = Literal[SET_PLAYS]  # type: ignore[valid-type]
GamePhase = Literal[GAME_PHASES]  # type: ignore[valid-type]


class _Shared(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    state: State
    set_play: SetPlay
    game_phase: GamePhase
    first_half: bool
    secs_remaining: int = Field(ge=-32768, le=32767)
    secondary_time: int = Field(ge=-32768, le=32767)
    kicking: Literal["own", "opponent", "none"]
    score: tuple[int, int]
    message_budget: int = Field(ge=0, le=65535)
    penalties: dict[str, tuple[str, int]]
    packet_number: int = Field(ge=0, le=255)
    source: str = Field(max_length=300)


class _Published(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    robot: str = Field(min_length=1, max_length=6)
    game: _Shared
    packets: int = Field(ge=0)
    rejected: dict[str, int] = {}


def encode_shared(robot: str, state: GameState, packets: int, rejected: dict[str, int]) -> bytes:
    """What a robot publishes of the GameController's state it heard (JSON)."""
    return json.dumps({"robot": robot, "game": state.to_dict(), "packets": packets, "rejected": rejected},
                      separators=(",", ":")).encode()


def decode_shared(data: bytes) -> tuple[str, GameState, int]:
    """A teammate's published game state: (robot, state, packets it accepted); ``ValueError`` says which field
    is wrong."""
    try:
        m = _Published.model_validate_json(data)
    except ValidationError as exc:
        e = exc.errors()[0]
        raise ValueError(f"{'.'.join(str(p) for p in e['loc']) or 'message'}: {e['msg']}") from None
    g = m.game
    return m.robot, GameState(g.state, g.set_play, g.game_phase, g.first_half, g.secs_remaining, g.secondary_time,
                              g.kicking, g.score, g.message_budget, {r: (p, s) for r, (p, s) in g.penalties.items()},
                              g.packet_number, g.source), m.packets


def significant(state: GameState | None) -> tuple:
    """What the robots act on (not the clocks): a change of it is a new game state for the machines."""
    if state is None:
        return ()
    return (state.state, state.set_play, state.kicking, state.game_phase, state.first_half,
            tuple(sorted(state.penalties)))


@dataclass
class GameView:
    """Sans-IO: which game state a robot (or the coordinator) follows. Its own listener's while it hears the
    GameController (within ``stale_after`` seconds), else the teammate's heard most recently (a robot whose WLAN
    misses the broadcast follows its team). :meth:`offer` returns True when what it follows changed."""

    me: str
    stale_after: float = 2.0
    current: GameState | None = None
    heard_at: float | None = None  # when a state (its own or a teammate's) was last offered
    _latest: dict[str, tuple[float, GameState]] = field(default_factory=dict)

    def offer(self, now: float, sender: str, state: GameState) -> bool:
        self._latest[sender] = (now, state)
        self.heard_at = now
        own = self._latest.get(self.me)
        if own is not None and now - own[0] <= self.stale_after:
            chosen = own[1]
        else:
            chosen = max(self._latest.values(), key=lambda v: v[0])[1]
        changed = significant(chosen) != significant(self.current)
        self.current = chosen
        return changed


@dataclass
class SharedStates:
    """The game states the robots publish on ``game/<id>``: each checked (its signature with a team key, its
    fields, that the robot it names owns the key) and offered to ``view``. :meth:`heard` returns True when the
    state the view follows changed; a bad one is counted in ``rejected`` by reason and given to ``on_reject(why,
    key)``."""

    view: GameView
    auth: Any = None  # a casecoord.protocol.auth.ControlAuth with a team key
    on_reject: Callable[[str, str], None] | None = None
    states: int = 0
    rejected: Counter[str] = field(default_factory=Counter)

    def heard(self, key: str, data: bytes, now: float, wall: float) -> bool:
        if self.auth is not None:
            opened = self.auth.open(key, data, wall)
            if isinstance(opened, str):
                return self._refuse(opened, key)
            data = opened
        try:
            robot, state, _ = decode_shared(data)
        except ValueError as exc:
            return self._refuse(str(exc), key)
        if key.rsplit("/", 1)[-1] != robot:
            return self._refuse(f"robot {robot!r} published on another robot's key", key)
        self.states += 1
        return self.view.offer(now, robot, state)

    def _refuse(self, why: str, key: str) -> bool:
        reason = why.split(":")[0][:60]
        self.rejected[reason] += 1
        if self.on_reject is not None:
            self.on_reject(why[:160], key)
        return False
