"""Team and coordination messages, and their msgpack wire form (docs/protocol.md; the SPL 128-byte limit).

Every message is a frozen dataclass in process; on the wire it is a msgpack array
``[version, type, sender, seq, term, ...]`` with positions in whole millimetres and angles in milliradians.
``term`` is the coordinator's term (docs/failover.md): a coordinator's messages carry its own, a robot's the
highest it has heard (0: none yet). A robot obeys only the highest term it has heard.
:func:`decode` never raises: malformed or foreign payloads come back as :class:`Rejected` with a reason.

The messages:

* ``TeamState``: a robot's believed pose, its ball estimate and age, its state machine state.
* ``Assign``: the coordinator's case assignment: execution id, case id (base id and mirror flag), library
  digest (first 8 bytes), the robot for each role, the ball position used for adaptation.
* ``Ready`` (at the initial position), ``Go`` (the coordinator releases the first barrier), ``Done`` (a robot
  finished its actions; from the coordinator with ``all_done``: everybody did), ``Abort`` (reason, origin).
* ``Ack``: acknowledges a message (reliable messaging).
* ``Status``: the coordinator's periodic re-announcement of the current execution (reliable messaging), so a
  robot that missed a message catches up.
* ``Lead``: the active coordinator's heartbeat: it leads its term from the robot ``host``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import msgpack

from casecoord.config.args import MAX_ROBOT_ID
from casecoord.domain.machines import CoordinatorState, GamePhase, RobotState
from casecoord.domain.percepts import MAX_TIME

VERSION = 2  # 2: the term in every message, and Lead
MAX_TERM = 2**32 - 1
MAX_BYTES = 128
MAX_TIME_MS = round(MAX_TIME * 1000)  # a team state's time: the perceptions' (wall-clock seconds are allowed)

# robot state machine states (robotd) and coordinator states (retrieverd), as sent in team states: a state's
# code is its place here (the coordinator's from 10, the game's from GAME_STATE_CODE)
ROBOT_STATES = tuple(RobotState)
_C = CoordinatorState
COORDINATOR_STATES = (_C.INIT, _C.SEARCH, _C.RETRIEVE, _C.SEND_INFO, _C.WAIT_SYNC, _C.EXECUTE, _C.STANDBY)
# a robot that does not play (the GameController's state is not PLAYING, or it is penalised) says its game state
# (robotd.gamestate) in its team states instead of Figure 2b's; STANDBY here is the GameController's
_G = GamePhase
GAME_STATES = (_G.INITIAL, _G.READY, _G.SET, _G.FINISHED, _G.STANDBY, _G.PENALIZED)
# penalized: the GameController penalised a robot of the case; game_stopped: the game left PLAYING (a goal, a
# half's end, a timeout)
ABORT_REASONS = ("timeout", "network", "lost_case", "refused", "penalized", "game_stopped")
# a Status of an aborted execution names the reason (one of ABORT_REASONS); "aborted" is a reason not said
PHASES = ("assigned", "executing", "ended", "aborted", *ABORT_REASONS)
ENDED_PHASES = frozenset(PHASES[2:])


@dataclass(frozen=True, slots=True)
class TeamState:
    sender: str
    seq: int
    t: float
    x: float
    y: float
    theta: float
    ball: tuple[float, float] | None
    ball_age: float
    state: str
    exec_id: int = 0
    term: int = 0


@dataclass(frozen=True, slots=True)
class Assign:
    sender: str
    seq: int
    exec_id: int
    case: str  # base id; the mirrored twin when ``mirror``
    mirror: bool
    digest: bytes  # first 8 bytes of the library digest
    robots: tuple[str, ...]  # robot for tm1, tm2, ...
    ball: tuple[float, float]
    term: int = 0

    @property
    def case_id(self) -> str:
        return self.case + "~m" if self.mirror else self.case


@dataclass(frozen=True, slots=True)
class Ready:
    sender: str
    seq: int
    exec_id: int
    term: int = 0


@dataclass(frozen=True, slots=True)
class Go:
    sender: str
    seq: int
    exec_id: int
    term: int = 0


@dataclass(frozen=True, slots=True)
class Done:
    sender: str
    seq: int
    exec_id: int
    all_done: bool = False
    term: int = 0


@dataclass(frozen=True, slots=True)
class Abort:
    sender: str
    seq: int
    exec_id: int
    reason: str
    origin: str
    term: int = 0


@dataclass(frozen=True, slots=True)
class Ack:
    sender: str
    seq: int
    of: str  # whose message
    acked: int  # its seq
    term: int = 0


@dataclass(frozen=True, slots=True)
class Status:
    sender: str
    seq: int
    exec_id: int
    phase: str
    case: str
    mirror: bool
    digest: bytes
    robots: tuple[str, ...]
    ball: tuple[float, float]
    term: int = 0

    def assignment(self) -> Assign:
        return Assign(self.sender, self.seq, self.exec_id, self.case, self.mirror, self.digest, self.robots,
                      self.ball, self.term)


@dataclass(frozen=True, slots=True)
class Lead:
    sender: str
    seq: int
    host: str  # the robot the coordinator runs on
    term: int = 0


Message = TeamState | Assign | Ready | Go | Done | Abort | Ack | Status | Lead
# the messages never acknowledged (periodic or self-healing): the reliable protocol neither acks nor re-sends them,
# so a duplicate of one is only ever a replay
UNACKED = (TeamState, Ack, Status, Lead)


@dataclass(frozen=True, slots=True)
class Rejected:
    """A payload that was not accepted, and why."""

    reason: str

    @property
    def kind(self) -> str:
        """The reason's class, for counting (the reason itself has the details: sizes, values, fields)."""
        r = self.reason
        for prefix, kind in _REASON_KINDS:
            if r.startswith(prefix):
                return kind
        if " bytes, over the " in r:
            return "oversized"
        name, _, rest = r.partition(": ")
        if name in _NAMES.values():
            return f"{name}: wrong field count" if rest.startswith("expected ") else f"{name}: bad field"
        return r[:40]


_REASON_KINDS = (("not bytes", "not bytes"), ("not msgpack", "not msgpack"), ("not a [", "not a message array"),
                 ("unsupported version", "unsupported version"), ("unknown message type", "unknown message type"))


_TYPES: dict[type, int] = {TeamState: 1, Assign: 2, Ready: 3, Go: 4, Done: 5, Abort: 6, Ack: 7, Status: 8,
                          Lead: 9}
_NAMES = {v: k.__name__ for k, v in _TYPES.items()}


def _mm(v: float) -> int:
    return round(v)


GAME_STATE_CODE = 30  # the first game state's code (robot states from 0, coordinator states from 10)


def _state_code(state: str) -> int:
    """A state's code; STANDBY is the coordinator's (a robot's game state of that name decodes the same)."""
    if state in ROBOT_STATES:
        return ROBOT_STATES.index(state)
    if state in COORDINATOR_STATES:
        return 10 + COORDINATOR_STATES.index(state)
    return GAME_STATE_CODE + GAME_STATES.index(state)


def _state_name(code: int) -> str:
    if code >= GAME_STATE_CODE:
        return GAME_STATES[code - GAME_STATE_CODE]
    return ROBOT_STATES[code] if code < 10 else COORDINATOR_STATES[code - 10]


def _known_state(code: int) -> bool:
    return code < len(ROBOT_STATES) or 10 <= code < 10 + len(COORDINATOR_STATES) or \
        GAME_STATE_CODE <= code < GAME_STATE_CODE + len(GAME_STATES)


def _body(m: Message) -> list[Any]:
    match m:
        case TeamState():
            ball = [_mm(m.ball[0]), _mm(m.ball[1])] if m.ball else None
            age = min(65535, round(m.ball_age * 1000)) if m.ball_age < 66.0 else 65535
            return [round(m.t * 1000), _mm(m.x), _mm(m.y), round(m.theta * 1000), ball, age,
                    _state_code(m.state), m.exec_id]
        case Assign():
            return [m.exec_id, m.case, m.mirror, m.digest, list(m.robots), _mm(m.ball[0]), _mm(m.ball[1])]
        case Ready() | Go():
            return [m.exec_id]
        case Done():
            return [m.exec_id, m.all_done]
        case Abort():
            return [m.exec_id, ABORT_REASONS.index(m.reason), m.origin]
        case Ack():
            return [m.of, m.acked]
        case Status():
            return [m.exec_id, PHASES.index(m.phase), m.case, m.mirror, m.digest, list(m.robots), _mm(m.ball[0]),
                    _mm(m.ball[1])]
        case Lead():
            return [m.host]
    raise TypeError(f"not a message: {m!r}")


def encode(m: Message) -> bytes:
    """The wire form; raises ``ValueError`` for a message that would not fit in 128 bytes."""
    data = msgpack.packb([VERSION, _TYPES[type(m)], m.sender, m.seq, m.term, *_body(m)], use_bin_type=True)
    if len(data) > MAX_BYTES:
        raise ValueError(f"{type(m).__name__} encodes to {len(data)} bytes, over the {MAX_BYTES}-byte limit")
    return data




def _robot_id(v: Any) -> str:
    if not isinstance(v, str) or not 1 <= len(v) <= MAX_ROBOT_ID:
        raise ValueError(f"a robot id is a string of 1..{MAX_ROBOT_ID} characters")
    return v


def _int(v: Any, lo: int, hi: int, what: str) -> int:
    if not isinstance(v, int) or isinstance(v, bool) or not lo <= v <= hi:
        raise ValueError(f"{what} must be an integer in {lo}..{hi}")
    return v


def _bool(v: Any, what: str) -> bool:
    if not isinstance(v, bool):
        raise ValueError(f"{what} must be a boolean")
    return v


def _ball(x: Any, y: Any) -> tuple[float, float]:
    return (float(_int(x, -10000, 10000, "ball x")), float(_int(y, -10000, 10000, "ball y")))


def _case(v: Any) -> str:
    if not isinstance(v, str) or not 1 <= len(v) <= 40:
        raise ValueError("a case id is a string of 1..40 characters")
    return v


def _digest(v: Any) -> bytes:
    if not isinstance(v, bytes) or len(v) != 8:
        raise ValueError("the digest is 8 bytes")
    return v


def _robots(v: Any) -> tuple[str, ...]:
    if not isinstance(v, list) or not 1 <= len(v) <= 4:
        raise ValueError("the role assignment names 1..4 robots")
    return tuple(_robot_id(r) for r in v)


_ARITY = {1: 8, 2: 7, 3: 1, 4: 1, 5: 2, 6: 3, 7: 2, 8: 8, 9: 1}


def decode(data: bytes) -> Message | Rejected:
    """A message, or :class:`Rejected` with the reason; never raises."""
    if not isinstance(data, bytes | bytearray | memoryview):
        return Rejected("not bytes")
    if len(data) > MAX_BYTES:
        return Rejected(f"{len(data)} bytes, over the {MAX_BYTES}-byte limit")
    try:
        items = msgpack.unpackb(bytes(data), raw=False, strict_map_key=True, use_list=True)
    except Exception as exc:
        return Rejected(f"not msgpack ({type(exc).__name__})")
    if not isinstance(items, list) or len(items) < 5:
        return Rejected("not a [version, type, sender, seq, term, ...] array")
    version, kind, sender, seq, term, *body = items
    if version != VERSION:
        return Rejected(f"unsupported version {version!r} (this side speaks {VERSION})")
    if type(kind) is not int or kind not in _ARITY:  # a corrupted type may be any msgpack value, even a map
        return Rejected(f"unknown message type {kind!r}"[:80])
    name = _NAMES[kind]
    if len(body) != _ARITY[kind]:
        return Rejected(f"{name}: expected {_ARITY[kind]} fields, got {len(body)}")
    try:
        sender = _robot_id(sender)
        seq = _int(seq, 0, 2**32 - 1, "seq")
        term = _int(term, 0, MAX_TERM, "term")
        match kind:
            case 1:
                t, x, y, th, ball, age, state, exec_id = body
                if ball is not None:
                    if not isinstance(ball, list) or len(ball) != 2:
                        raise ValueError("ball must be [x, y] or nil")
                    ball = _ball(*ball)
                code = _int(state, 0, GAME_STATE_CODE + len(GAME_STATES) - 1, "state")
                if not _known_state(code):
                    raise ValueError("unknown state")
                return TeamState(sender, seq, _int(t, 0, MAX_TIME_MS, "time") / 1000,
                                 float(_int(x, -10000, 10000, "x")), float(_int(y, -10000, 10000, "y")),
                                 _int(th, -7000, 7000, "theta") / 1000, ball, _int(age, 0, 65535, "ball age") / 1000,
                                 _state_name(code),
                                 _int(exec_id, 0, 65535, "exec id"), term)
            case 2:
                exec_id, case, mirror, digest, robots, bx, by = body
                return Assign(sender, seq, _int(exec_id, 0, 65535, "exec id"), _case(case), _bool(mirror, "mirror"),
                              _digest(digest), _robots(robots), _ball(bx, by), term)
            case 3:
                return Ready(sender, seq, _int(body[0], 0, 65535, "exec id"), term)
            case 4:
                return Go(sender, seq, _int(body[0], 0, 65535, "exec id"), term)
            case 5:
                return Done(sender, seq, _int(body[0], 0, 65535, "exec id"), _bool(body[1], "all_done"), term)
            case 6:
                exec_id, reason, origin = body
                return Abort(sender, seq, _int(exec_id, 0, 65535, "exec id"),
                             ABORT_REASONS[_int(reason, 0, len(ABORT_REASONS) - 1, "reason")], _robot_id(origin), term)
            case 7:
                return Ack(sender, seq, _robot_id(body[0]), _int(body[1], 0, 2**32 - 1, "acked seq"), term)
            case 8:
                exec_id, phase, case, mirror, digest, robots, bx, by = body
                return Status(sender, seq, _int(exec_id, 0, 65535, "exec id"),
                              PHASES[_int(phase, 0, len(PHASES) - 1, "phase")], _case(case), _bool(mirror, "mirror"),
                              _digest(digest), _robots(robots), _ball(bx, by), term)
            case 9:
                return Lead(sender, seq, _robot_id(body[0]), term)
    except (ValueError, TypeError) as exc:
        return Rejected(f"{name}: {exc}")
    return Rejected("unreachable")  # pragma: no cover
