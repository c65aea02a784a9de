"""The case file format as pydantic models (docs/case-format.md).

A case file holds one case (a mapping) or several (a list). In a file an action is written as a one-key mapping
``{name: {params}}`` (``get_ball`` may also be a bare string); in memory it is a model with a ``kind`` tag.
Units: mm and degrees (counter-clockwise, 0 = towards the attacked goal).
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Annotated, Any, Literal

from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    StringConstraints,
    TypeAdapter,
    model_validator,
)
from pydantic_core import PydanticCustomError

from casecoord.domain.gamecontroller import SET_PLAYS

Role = Annotated[str, StringConstraints(pattern=r"^tm[1-4]$")]
# at most 40 characters, so that a 4-robot assignment fits in one 128-byte team message (casecoord.protocol.messages)
CaseId = Annotated[str, StringConstraints(pattern=r"^[A-Za-z0-9][A-Za-z0-9_.\-]*$", max_length=40)]
# numbers are strict: YAML's yes/no/on/off (booleans) and quoted numbers are refused, not read as 1.0 or 0.0
Finite = Annotated[float, Field(allow_inf_nan=False, strict=True)]
Degrees = Annotated[float, Field(ge=-360.0, le=360.0, allow_inf_nan=False, strict=True)]

MIRROR_SUFFIX = "~m"


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, populate_by_name=True)


_X = "the position along the field in mm (+x towards the goal we attack)"
_Y = "the position across the field in mm (+y to the left when attacking)"


class Point(_Model):
    x: Finite = Field(description=_X)
    y: Finite = Field(description=_Y)


class Pose(_Model):
    x: Finite = Field(description=_X)
    y: Finite = Field(description=_Y)
    theta: Degrees = Field(0.0, description="the heading in degrees, counter-clockwise, 0 towards the attacked goal")


class Tau(_Model):
    tau_x: Annotated[float, Field(gt=0, allow_inf_nan=False, strict=True)] = Field(
        description="the half-axis of the scope ellipse along x, in mm"
    )
    tau_y: Annotated[float, Field(gt=0, allow_inf_nan=False, strict=True)] = Field(
        description="the half-axis of the scope ellipse along y, in mm"
    )


# --- actions ---------------------------------------------------------------------------------------------


class GoTo(_Model):
    """Walk to a point (translated by the ball offset at adaptation); ``theta`` omitted = face the ball."""

    kind: Literal["go_to"] = "go_to"
    x: Finite = Field(description=_X)
    y: Finite = Field(description=_Y)
    theta: Degrees | None = Field(None, description="the heading in degrees at the point; omitted: face the ball")


class GetBall(_Model):
    """Walk to the ball and take hold of it."""

    kind: Literal["get_ball"] = "get_ball"


class Kick(_Model):
    """Kick the held ball: ``forward`` along the heading, ``left``/``right`` 90 degrees to a side."""

    kind: Literal["kick"] = "kick"
    type: Literal["forward", "left", "right"] = Field("forward", description="the kick type")


class Pass(_Model):
    kind: Literal["pass"] = "pass"
    to: Role = Field(description="the role that receives the pass")


class Receive(_Model):
    kind: Literal["receive"] = "receive"
    from_: Role = Field(alias="from", description="the role that passes")


class Shoot(_Model):
    """Shoot at the goal; ``left``/``right`` as the shooter sees the goal."""

    kind: Literal["shoot"] = "shoot"
    target: Literal["center", "left", "right"] = Field("center", description="the shot target")


class Dribble(_Model):
    """Carry the held ball to a point (translated by the ball offset at adaptation)."""

    kind: Literal["dribble"] = "dribble"
    to: tuple[Finite, Finite] = Field(description="the point [x, y] in mm")


class Wait(_Model):
    """Wait a number of seconds, or until the ball moves (the teammate kicked)."""

    kind: Literal["wait"] = "wait"
    seconds: Annotated[float, Field(gt=0, le=30, allow_inf_nan=False, strict=True)] | None = Field(
        None, description="how long to wait, in seconds"
    )
    until: Literal["ball_moving"] | None = Field(None, description="the wait condition")

    @model_validator(mode="after")
    def _one_condition(self) -> Wait:
        if (self.seconds is None) == (self.until is None):
            raise ValueError("give exactly one of 'seconds' or 'until'")
        return self


ACTION_MODELS: dict[str, type[_Model]] = {
    m.model_fields["kind"].default: m for m in (GoTo, GetBall, Kick, Pass, Receive, Shoot, Dribble, Wait)
}
ACTION_NAMES = tuple(ACTION_MODELS)
BALL_ACTIONS = frozenset({"kick", "pass", "shoot", "dribble"})


def _has_all_defaults(model: type[_Model]) -> bool:
    try:
        model()
    except ValueError:
        return False
    return True


# actions that may be written as a bare word: get_ball, kick (forward), shoot (center)
BARE_ACTIONS = frozenset(name for name, model in ACTION_MODELS.items() if _has_all_defaults(model))


ACTION_EXAMPLES = {
    "go_to": "go_to: {x: 1200, y: -400, theta: 90}",
    "get_ball": "get_ball",
    "kick": "kick: {type: forward}",
    "pass": "pass: {to: tm2}",
    "receive": "receive: {from: tm1}",
    "shoot": "shoot: {target: center}",
    "dribble": "dribble: {to: [1200, -400]}",
    "wait": "wait: {seconds: 1} or wait: {until: ball_moving}",
}


def _unknown_action(name: Any) -> PydanticCustomError:
    close = difflib.get_close_matches(str(name), ACTION_NAMES, n=1, cutoff=0.6)
    hint = f"did you mean {close[0]}? " if close else ""
    return PydanticCustomError(
        "unknown_action",
        "unknown action {name}; {hint}the actions are: {names}",
        {"name": _quoted(name), "hint": hint, "names": ", ".join(ACTION_NAMES)},
    )


def _quoted(value: Any, limit: int = 40) -> str:
    text = repr(value) if isinstance(value, str) else str(value)
    return text if len(text) <= limit else text[: limit - 1] + "…"


def _action_from_file(value: Any) -> Any:
    """``{name: {params}}`` or ``"get_ball"`` -> ``{"kind": name, **params}``."""
    if isinstance(value, BaseModel):
        return value
    if isinstance(value, str):
        if value in BARE_ACTIONS:
            return {"kind": value}
        if value in ACTION_MODELS:
            raise PydanticCustomError(
                "action_params", "{name} needs parameters: write {example}",
                {"name": value, "example": ACTION_EXAMPLES[value]},
            )
        raise _unknown_action(value)
    if not isinstance(value, dict) or len(value) != 1:
        several = isinstance(value, dict) and len(value) > 1
        raise PydanticCustomError(
            "action_shape",
            "an action is a one-key mapping from the action name to its parameters, e.g. 'pass: {to: tm2}'"
            + ("; this one has {count} keys: write each action as its own list item ('- ...')" if several else ""),
            {"count": len(value) if several else 0},
        )
    ((name, params),) = value.items()
    if name not in ACTION_MODELS:
        raise _unknown_action(name)
    if params is None:
        params = {}
    if not isinstance(params, dict):
        raise PydanticCustomError(
            "action_params", "the parameters of {name} are a mapping: write {example}",
            {"name": name, "example": ACTION_EXAMPLES[name]},
        )
    if "kind" in params:
        raise PydanticCustomError("action_params", "unknown parameter 'kind'")
    return {**params, "kind": name}


Action = Annotated[
    GoTo | GetBall | Kick | Pass | Receive | Shoot | Dribble | Wait,
    Field(discriminator="kind"),
    BeforeValidator(_action_from_file),
]


def action_to_file(action: _Model) -> dict[str, Any] | str:
    """The file form of an action (inverse of the loader's conversion)."""
    data = action.model_dump(mode="json", by_alias=True, exclude_none=True)
    kind = data.pop("kind")
    return {kind: data} if data else kind


def describe_action(action: _Model) -> str:
    """A short human form, e.g. ``pass to tm2`` or ``go_to (1200, -400) 90°``."""
    match action:
        case GoTo(x=x, y=y, theta=theta):
            heading = "facing the ball" if theta is None else f"{theta:g}°"
            return f"go_to ({x:g}, {y:g}) {heading}"
        case GetBall():
            return "get_ball"
        case Kick(type=t):
            return f"kick {t}"
        case Pass(to=to):
            return f"pass to {to}"
        case Receive(from_=src):
            return f"receive from {src}"
        case Shoot(target=t):
            return f"shoot {t}"
        case Dribble(to=(x, y)):
            return f"dribble to ({x:g}, {y:g})"
        case Wait(seconds=s, until=u):
            return f"wait {s:g} s" if s is not None else f"wait until {u}"
    raise TypeError(f"not an action: {action!r}")


# --- the case --------------------------------------------------------------------------------------------


class Problem(_Model):
    ball: Point = Field(description="where the ball is")
    defending_goal: Literal["-x", "+x"] = Field(
        "-x", description="the goal the team defends; '+x' cases are turned 180 degrees at load"
    )
    teammates: dict[Role, Pose] = Field(
        description="each role's initial position and heading"
    )
    opponents: list[Point] = Field(
        default_factory=list, max_length=4, description="the opponents' positions"
    )


class Scope(_Model):
    ball: Tau = Field(description="the ellipse around the case's ball inside which the case applies")
    opponents: list[Tau] = Field(
        default_factory=list, max_length=4, description="one {tau_x, tau_y} per opponent, in the same order"
    )


ActionList = Annotated[list[Action], Field(min_length=1)]


# the GameController's set plays (casecoord.domain.gamecontroller.SET_PLAYS, NONE aside), as a case names them; a str to
# type checkers and mypyc, which cannot read a Literal built at run time
if TYPE_CHECKING:
    SetPlay = str
else:
    SetPlay = Literal[tuple(name.lower() for name in SET_PLAYS[1:])]


class Case(_Model):
    id: CaseId = Field(description="a unique name: letters, digits, '_', '.', '-'; at most 40 characters")
    description: Annotated[str, StringConstraints(min_length=1, strip_whitespace=True)] = Field(
        description="a sentence saying what the play does"
    )
    roles: list[Role] = Field(min_length=1, max_length=4, description="the roles, tm1..tmN in this order, N = 1..4")
    problem: Problem = Field(description="the situation (the ball, the teammates and the opponents)")
    scope: Scope = Field(description="the ellipses around the case's ball and opponents inside which it applies")
    solution: dict[Role, ActionList] = Field(description="one action list per role")
    tags: list[Annotated[str, StringConstraints(min_length=1)]] = Field(
        default_factory=list, description="words to find the case by"
    )
    mirror: bool = Field(True, description="also generate the y-mirrored twin (id suffix '~m') at load")
    set_play: SetPlay | None = Field(
        None, description="a set play of our team that the case is for (retrieved only then, and then only such "
                          "cases); none: open play")


CaseFile = TypeAdapter(list[Case] | Case)


# --- geometric transforms used at load --------------------------------------------------------------------


def wrap_degrees(theta: float) -> float:
    """Wrap to (-180, 180]."""
    t = math.fmod(theta, 360.0)
    if t > 180.0:
        t -= 360.0
    elif t <= -180.0:
        t += 360.0
    return t + 0.0


_SIDE_SWAP = {"left": "right", "right": "left", "center": "center", "forward": "forward"}


def _transform(case: Case, sx: float, sy: float, turn: Callable[[float], float], swap_sides: bool) -> dict:
    """The case's data with every point scaled by (sx, sy) and every heading passed through ``turn``."""

    def tp(p: dict[str, Any]) -> dict[str, Any]:
        out = {**p, "x": sx * p["x"] + 0.0, "y": sy * p["y"] + 0.0}
        if out.get("theta") is not None:
            out["theta"] = wrap_degrees(turn(out["theta"]))
        return out

    data = case.model_dump(by_alias=True)
    data["solution"] = {r: [action_to_file(a) for a in acts] for r, acts in case.solution.items()}
    prob = data["problem"]
    prob["ball"] = tp(prob["ball"])
    prob["teammates"] = {r: tp(p) for r, p in prob["teammates"].items()}
    prob["opponents"] = [tp(p) for p in prob["opponents"]]
    for actions in data["solution"].values():
        for item in actions:
            if isinstance(item, str):
                continue
            ((kind, a),) = item.items()
            if kind == "go_to":
                a.update(tp(a))
            elif kind == "dribble":
                a["to"] = (sx * a["to"][0] + 0.0, sy * a["to"][1] + 0.0)
            elif swap_sides and kind == "kick":
                a["type"] = _SIDE_SWAP[a["type"]]
            elif swap_sides and kind == "shoot":
                a["target"] = _SIDE_SWAP[a["target"]]
    return data


def normalised(case: Case) -> Case:
    """The case with the team defending -x (a '+x' case turned by 180 degrees; sides as seen by a robot keep)."""
    if case.problem.defending_goal == "-x":
        return case
    data = _transform(case, -1.0, -1.0, lambda th: th + 180.0, swap_sides=False)
    data["problem"]["defending_goal"] = "-x"
    return Case.model_validate(data)


def mirrored(case: Case) -> Case:
    """The y-mirrored twin: y -> -y, theta -> -theta, left <-> right; id gets (or loses) the ``~m`` suffix."""
    base = case.id.removesuffix(MIRROR_SUFFIX)
    data = _transform(case, 1.0, -1.0, lambda th: -th, swap_sides=True)
    data["mirror"] = False
    data["id"] = base
    twin_id = base if case.id.endswith(MIRROR_SUFFIX) else base + MIRROR_SUFFIX
    return Case.model_validate(data).model_copy(update={"id": twin_id})
