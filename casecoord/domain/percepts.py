"""The contract between a robot's brain and its body: what it perceives, and what it commands.

The simulator fills :class:`Perception` and executes :class:`Command`; on a real robot its own perception and
motion layers would do the same on the same messages. Everything a robot knows comes through here, so it acts
on its beliefs (a noisy pose, a noisy ball), never on the truth.

In process they are immutable named tuples (cheap to build every frame for every robot); on the wire they
are msgpack with a version byte, validated on decoding (:func:`decode_perception`, :func:`decode_command`
raise :class:`ContractError` with the reason).
Units: mm, radians, seconds; positions are global field coordinates (we defend -x), except a kick's aim point,
which is in the robot's own frame: the body kicks where the robot believes the target is.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal, NamedTuple

import msgpack
from pydantic import BaseModel, ConfigDict, Field, ValidationError

VERSION = 1
ACTIONS = ("none", "grab", "kick", "release")
KICKS = ("forward", "left", "right", "pass", "shot", "dribble")


class Perception(NamedTuple):
    robot: str
    t: float  # sim (or wall) time of the frame
    frame: int
    x: float  # the robot's believed pose
    y: float
    theta: float
    ball: tuple[float, float] | None  # last ball estimate, global, from the believed pose; None: never seen
    ball_seen: bool  # seen in this frame
    ball_age: float  # seconds since last seen (0 when seen now, inf when never)
    holding: bool  # the ball is held by this robot (a chin/chest sensor)
    teammates: tuple[tuple[str, float, float], ...] = ()  # (id, x, y) seen this frame
    opponents: tuple[tuple[float, float], ...] = ()  # (x, y) seen this frame
    # dead reckoning from the robot's own steps, in a frame of its own (no localisation jumps or drift; it
    # wanders slowly); None when the body has none
    odometry: tuple[float, float, float] | None = None


class Command(NamedTuple):
    robot: str
    frame: int  # the perception frame this answers (lockstep)
    forward: float = 0.0  # walk, robot frame: mm/s, mm/s, rad/s
    left: float = 0.0
    turn: float = 0.0
    action: str = "none"  # none | grab | kick | release
    kick: str | None = None  # with action kick: forward | left | right | pass | shot | dribble
    target: tuple[float, float] | None = None  # pass and shot aim point, in the robot's own frame (mm ahead, left)


class ContractError(ValueError):
    """A perception or command message that cannot be used; the message says why."""


BOUND = 1e6  # mm, mm/s, s, rad: anything larger on the wire is not a field's quantity (and would overflow the
# messages built from it); time stamps may be wall-clock seconds, which MAX_TIME allows
MAX_TIME = 1e11
MAX_FRAME = 2**62
Finite = Annotated[float, Field(allow_inf_nan=False, ge=-BOUND, le=BOUND)]
Time = Annotated[float, Field(allow_inf_nan=False, ge=0, le=MAX_TIME)]
Id = Annotated[str, Field(min_length=1, max_length=32)]


class _PerceptionWire(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=False)
    robot: Id
    t: Time
    frame: Annotated[int, Field(ge=0, le=MAX_FRAME)]
    x: Finite
    y: Finite
    theta: Finite
    ball: tuple[Finite, Finite] | None
    ball_seen: bool
    ball_age: Annotated[float, Field(ge=0)]
    holding: bool
    teammates: list[tuple[Id, Finite, Finite]] = Field(default_factory=list, max_length=8)
    opponents: list[tuple[Finite, Finite]] = Field(default_factory=list, max_length=8)
    odometry: tuple[Finite, Finite, Finite] | None = None


class _CommandWire(BaseModel):
    model_config = ConfigDict(extra="forbid")
    robot: Id
    frame: Annotated[int, Field(ge=0, le=MAX_FRAME)]
    forward: Finite = 0.0
    left: Finite = 0.0
    turn: Finite = 0.0
    action: Literal["none", "grab", "kick", "release"] = "none"
    kick: Literal["forward", "left", "right", "pass", "shot", "dribble"] | None = None
    target: tuple[Finite, Finite] | None = None


_PFIELDS = tuple(_PerceptionWire.model_fields)
_CFIELDS = tuple(_CommandWire.model_fields)


def _pack(kind: int, values: list) -> bytes:
    return msgpack.packb([VERSION, kind, *values], use_bin_type=True)


def _unpack(data: bytes, kind: int, name: str) -> list:
    if len(data) > 4096:
        raise ContractError(f"{name}: {len(data)} bytes is too large")
    try:
        items = msgpack.unpackb(data, raw=False, strict_map_key=True)
    except Exception as exc:
        raise ContractError(f"{name}: not msgpack ({type(exc).__name__})") from None
    if not isinstance(items, list) or len(items) < 2:
        raise ContractError(f"{name}: expected a [version, kind, ...] array")
    if items[0] != VERSION:
        raise ContractError(f"{name}: unsupported version {items[0]!r} (this side speaks {VERSION})")
    if items[1] != kind:
        raise ContractError(f"{name}: wrong message kind {items[1]!r}")
    return items[2:]


def _validate(model: type[BaseModel], fields: tuple[str, ...], values: list, name: str, newer: int = 0) -> BaseModel:
    """``newer``: how many trailing fields were added later (a sender that predates them may leave them out)."""
    if not len(fields) - newer <= len(values) <= len(fields):
        want = f"{len(fields) - newer} to {len(fields)}" if newer else str(len(fields))
        raise ContractError(f"{name}: expected {want} fields, got {len(values)}")
    try:
        return model.model_validate(dict(zip(fields, values, strict=False)))
    except ValidationError as exc:
        first = exc.errors()[0]
        where = ".".join(str(p) for p in first["loc"])
        raise ContractError(f"{name}: {where}: {first['msg']}") from None


def encode_perception(p: Perception) -> bytes:
    age = p.ball_age if math.isfinite(p.ball_age) else 1e9
    return _pack(0, [p.robot, p.t, p.frame, p.x, p.y, p.theta, list(p.ball) if p.ball else None, p.ball_seen,
                     age, p.holding, [list(m) for m in p.teammates], [list(o) for o in p.opponents],
                     list(p.odometry) if p.odometry else None])


def _finite(v: object) -> bool:
    return (type(v) is float or type(v) is int) and -BOUND <= v <= BOUND


def _pair(v: object) -> bool:
    return type(v) is list and len(v) == 2 and _finite(v[0]) and _finite(v[1])


def _ident(v: object) -> bool:
    return type(v) is str and 1 <= len(v) <= 32


def _fast_perception(v: list) -> Perception | None:
    """The well-formed case without the model (every frame, every robot); None: let the model judge."""
    if len(v) not in (12, 13):
        return None
    robot, t, frame, x, y, th, ball, seen, age, holding, mates, opps = v[:12]
    odo = v[12] if len(v) == 13 else None
    if not (_ident(robot) and (type(t) is float or type(t) is int) and 0 <= t <= MAX_TIME and type(frame) is int
            and 0 <= frame <= MAX_FRAME and _finite(x) and _finite(y)
            and _finite(th) and (ball is None or _pair(ball)) and type(seen) is bool
            and (type(age) is float or type(age) is int) and age >= 0
            and type(holding) is bool and type(mates) is list and len(mates) <= 8 and type(opps) is list
            and len(opps) <= 8):
        return None
    if odo is not None and not (type(odo) is list and len(odo) == 3 and all(_finite(c) for c in odo)):
        return None
    for m in mates:
        if not (type(m) is list and len(m) == 3 and _ident(m[0]) and _finite(m[1]) and _finite(m[2])):
            return None
    if not all(_pair(o) for o in opps):
        return None
    return Perception(robot, float(t), frame, float(x), float(y), float(th),
                      (float(ball[0]), float(ball[1])) if ball is not None else None, seen,
                      math.inf if age >= 1e9 else float(age), holding,
                      tuple((m[0], float(m[1]), float(m[2])) for m in mates),
                      tuple((float(o[0]), float(o[1])) for o in opps),
                      (float(odo[0]), float(odo[1]), float(odo[2])) if odo is not None else None)


def decode_perception(data: bytes) -> Perception:
    values = _unpack(data, 0, "perception")
    fast = _fast_perception(values)
    if fast is not None:
        return fast
    m = _validate(_PerceptionWire, _PFIELDS, values, "perception", newer=1)
    age = math.inf if m.ball_age >= 1e9 else m.ball_age
    return Perception(m.robot, m.t, m.frame, m.x, m.y, m.theta, m.ball, m.ball_seen, age, m.holding,
                      tuple(tuple(t) for t in m.teammates), tuple(tuple(o) for o in m.opponents), m.odometry)


def encode_command(c: Command) -> bytes:
    return _pack(1, [c.robot, c.frame, c.forward, c.left, c.turn, c.action, c.kick,
                     list(c.target) if c.target else None])


_ACTIONS = frozenset(("none", "grab", "kick", "release"))
_KICKS = frozenset(("forward", "left", "right", "pass", "shot", "dribble"))


def decode_command(data: bytes) -> Command:
    v = _unpack(data, 1, "command")
    if len(v) == 8:  # the well-formed case without the model (every frame, every robot)
        robot, frame, f, left, turn, action, kick, target = v
        if (_ident(robot) and type(frame) is int and 0 <= frame <= MAX_FRAME and _finite(f) and _finite(left)
                and _finite(turn)
                and type(action) is str and action in _ACTIONS
                and (kick is None or (type(kick) is str and kick in _KICKS)) and (target is None or _pair(target))
                and (action != "kick" or kick is not None) and (kick not in ("pass", "shot") or target is not None)):
            return Command(robot, frame, float(f), float(left), float(turn), action, kick,
                           (float(target[0]), float(target[1])) if target is not None else None)
    m = _validate(_CommandWire, _CFIELDS, v, "command")
    if m.action == "kick" and m.kick is None:
        raise ContractError("command: a kick action needs a kick type")
    if m.kick in ("pass", "shot") and m.target is None:
        raise ContractError(f"command: a {m.kick} kick needs a target")
    return Command(m.robot, m.frame, m.forward, m.left, m.turn, m.action, m.kick, m.target)
