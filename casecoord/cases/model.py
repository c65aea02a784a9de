"""The case file format as pydantic models (SPEC §3).

A case file holds one case (a mapping) or several (a list). In a file an action is written as a one-key mapping
``{name: {params}}`` (``get_ball`` may also be a bare string); in memory it is a model with a ``kind`` tag.
Units: mm and degrees (counter-clockwise, 0 = towards the attacked goal).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Annotated, Any, Literal

from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    StringConstraints,
    TypeAdapter,
    field_validator,
    model_validator,
)
from pydantic_core import PydanticCustomError

Role = Annotated[str, StringConstraints(pattern=r"^tm[1-4]$")]
# at most 40 characters, so that a 4-robot assignment fits in one 128-byte team message (casecoord.protocol)
CaseId = Annotated[str, StringConstraints(pattern=r"^[A-Za-z0-9][A-Za-z0-9_.\-]*$", max_length=40)]
Finite = Annotated[float, Field(allow_inf_nan=False)]
Degrees = Annotated[float, Field(ge=-360.0, le=360.0, allow_inf_nan=False)]

MIRROR_SUFFIX = "~m"


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, populate_by_name=True)


class Point(_Model):
    x: Finite
    y: Finite


class Pose(_Model):
    x: Finite
    y: Finite
    theta: Degrees = 0.0


class Tau(_Model):
    tau_x: Annotated[float, Field(gt=0, allow_inf_nan=False)]
    tau_y: Annotated[float, Field(gt=0, allow_inf_nan=False)]


# --- actions ---------------------------------------------------------------------------------------------


class GoTo(_Model):
    """Walk to a point (translated by the ball offset at adaptation); ``theta`` omitted = face the ball."""

    kind: Literal["go_to"] = "go_to"
    x: Finite
    y: Finite
    theta: Degrees | None = None


class GetBall(_Model):
    """Walk to the ball and take hold of it."""

    kind: Literal["get_ball"] = "get_ball"


class Kick(_Model):
    """Kick the held ball: ``forward`` along the heading, ``left``/``right`` 90 degrees to a side."""

    kind: Literal["kick"] = "kick"
    type: Literal["forward", "left", "right"] = "forward"


class Pass(_Model):
    kind: Literal["pass"] = "pass"
    to: Role


class Receive(_Model):
    kind: Literal["receive"] = "receive"
    from_: Role = Field(alias="from")


class Shoot(_Model):
    """Shoot at the goal; ``left``/``right`` as the shooter sees the goal."""

    kind: Literal["shoot"] = "shoot"
    target: Literal["center", "left", "right"] = "center"


class Dribble(_Model):
    """Carry the held ball to a point (translated by the ball offset at adaptation)."""

    kind: Literal["dribble"] = "dribble"
    to: tuple[Finite, Finite]


class Wait(_Model):
    """Wait a number of seconds, or until the ball moves (the teammate kicked)."""

    kind: Literal["wait"] = "wait"
    seconds: Annotated[float, Field(gt=0, le=30, allow_inf_nan=False)] | None = None
    until: Literal["ball_moving"] | None = None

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


def _action_from_file(value: Any) -> Any:
    """``{name: {params}}`` or ``"get_ball"`` -> ``{"kind": name, **params}``."""
    if isinstance(value, BaseModel):
        return value
    if isinstance(value, str):
        if value in ACTION_MODELS:
            return {"kind": value}
        raise PydanticCustomError(
            "unknown_action",
            "unknown action '{name}'; expected one of: {names}",
            {"name": value, "names": ", ".join(ACTION_NAMES)},
        )
    if not isinstance(value, dict) or len(value) != 1:
        raise PydanticCustomError(
            "action_shape",
            "an action is a one-key mapping from the action name to its parameters, e.g. 'pass: {to: tm2}'",
        )
    ((name, params),) = value.items()
    if name not in ACTION_MODELS:
        raise PydanticCustomError(
            "unknown_action",
            "unknown action '{name}'; expected one of: {names}",
            {"name": name, "names": ", ".join(ACTION_NAMES)},
        )
    if params is None:
        params = {}
    if not isinstance(params, dict):
        raise PydanticCustomError(
            "action_params", "the parameters of '{name}' must be a mapping", {"name": name}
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
    ball: Point
    defending_goal: Literal["-x", "+x"] = Field(
        "-x", description="the goal the team defends; '+x' cases are turned 180 degrees at load"
    )
    teammates: dict[Role, Pose]
    opponents: list[Point] = Field(default_factory=list, max_length=4)


class Scope(_Model):
    ball: Tau
    opponents: list[Tau] = Field(default_factory=list, max_length=4)


class Case(_Model):
    id: CaseId
    description: Annotated[str, StringConstraints(min_length=1, strip_whitespace=True)]
    roles: list[Role] = Field(min_length=1, max_length=4)
    problem: Problem
    scope: Scope
    solution: dict[Role, list[Action]]
    tags: list[Annotated[str, StringConstraints(min_length=1)]] = Field(default_factory=list)
    mirror: bool = Field(True, description="also generate the y-mirrored twin (id suffix '~m') at load")

    @field_validator("solution")
    @classmethod
    def _non_empty(cls, value: dict[str, list[Any]]) -> dict[str, list[Any]]:
        for role, actions in value.items():
            if not actions:
                raise ValueError(f"role {role} has an empty action list")
        return value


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
