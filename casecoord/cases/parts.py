"""A case as far as it is valid, part by part, so that every check can run on the parts that parsed.

Pydantic reports every type error of a case at once, but a case with one bad field is no :class:`Case`, and
the checks of roles, positions, joint actions and executability read a case. So each part that a check reads
(the roles, the ball, each teammate's pose, each opponent, each action...) is validated on its own with the
model's own type for it, and a check runs when the parts it reads are valid. A part that is missing or
invalid is None; its error is the one pydantic reports for the whole case.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from typing import Annotated, Any

from pydantic import BaseModel, TypeAdapter, ValidationError

from casecoord.cases.model import Action, Case, Point, Pose, Problem, Role, Scope, Tau

_ROLE = TypeAdapter(Role)
_ACTION: TypeAdapter[Any] = TypeAdapter(Action)
_POSE, _POINT, _TAU = TypeAdapter(Pose), TypeAdapter(Point), TypeAdapter(Tau)


@cache
def _field(model: type[BaseModel], name: str) -> TypeAdapter[Any]:
    info = model.model_fields[name]
    return TypeAdapter(Annotated[info.annotation, info])


def _valid(adapter: TypeAdapter[Any], value: Any) -> Any:
    try:
        return adapter.validate_python(value)
    except ValidationError:
        return None


def _part(model: type[BaseModel], raw: dict[Any, Any], name: str) -> Any:
    """The field ``name`` of ``raw`` validated as ``model`` does it; its default when absent; None if invalid."""
    info = model.model_fields[name]
    key = info.alias or name
    if key not in raw:
        return None if info.is_required() else info.get_default(call_default_factory=True)
    return _valid(_field(model, name), raw[key])


def _items(adapter: TypeAdapter[Any], raw: Any) -> tuple[Any, ...] | None:
    """Each item of a list validated on its own (None for an invalid one); None when ``raw`` is no list."""
    if not isinstance(raw, list):
        return None
    return tuple(_valid(adapter, item) for item in raw)


def _by_role(raw: Any, value: Any) -> dict[str, Any] | None:
    """A role-keyed mapping: valid role keys only, each value through ``value``; None when ``raw`` is no mapping."""
    if not isinstance(raw, dict):
        return None
    return {k: value(v) for k, v in raw.items() if _valid(_ROLE, k) is not None}


@dataclass(frozen=True, slots=True)
class CaseParts:
    """What a check may read of a case: None for a part (or an item) that is missing or invalid.

    ``complete`` names the containers whose every item is valid (and which are valid as a whole, e.g. at most
    4 opponents): a check that needs all of a container runs only when it is complete.
    """

    id: str | None
    roles: tuple[str, ...] | None  # the file's roles, or (roles_given False) the keys of a valid solution
    roles_given: bool
    ball: Point | None
    defending_goal: str | None
    teammates: dict[str, Pose | None] | None
    opponents: tuple[Point | None, ...] | None
    scope_opponents: tuple[Tau | None, ...] | None
    solution: dict[str, tuple[Any, ...]] | None  # the actions, None for an invalid one
    mirror: bool | None
    complete: frozenset[str]

    @classmethod
    def of(cls, case: Case) -> CaseParts:
        """The parts of a valid case: all of them."""
        p = case.problem
        return cls(
            case.id, tuple(case.roles), True, p.ball, p.defending_goal, dict(p.teammates), tuple(p.opponents),
            tuple(case.scope.opponents), {r: tuple(a) for r, a in case.solution.items()}, case.mirror,
            frozenset({"teammates", "opponents", "scope_opponents", "solution"}),
        )

    @classmethod
    def parse(cls, raw: Any) -> CaseParts | None:
        """The valid parts of a case in file form (None when it is not even a mapping)."""
        if not isinstance(raw, dict):
            return None
        complete: set[str] = set()
        problem = raw.get("problem") if isinstance(raw.get("problem"), dict) else {}
        scope = raw.get("scope") if isinstance(raw.get("scope"), dict) else {}

        teammates = _by_role(problem.get("teammates"), lambda v: _valid(_POSE, v))
        if _part(Problem, problem, "teammates") is not None:
            complete.add("teammates")

        opponents: tuple[Any, ...] | None = _part(Problem, problem, "opponents")
        if opponents is not None:
            complete.add("opponents")
            opponents = tuple(opponents)
        else:
            opponents = _items(_POINT, problem.get("opponents"))
        scope_opponents: tuple[Any, ...] | None = _part(Scope, scope, "opponents")
        if scope_opponents is not None:
            complete.add("scope_opponents")
            scope_opponents = tuple(scope_opponents)
        else:
            scope_opponents = _items(_TAU, scope.get("opponents"))

        solution = _by_role(raw.get("solution"), lambda v: _items(_ACTION, v))
        if solution is not None and _part(Case, raw, "solution") is not None:
            complete.add("solution")
        actions = {r: a for r, a in (solution or {}).items() if a is not None}

        roles = _part(Case, raw, "roles")
        roles_given = roles is not None
        if roles is None:
            # the roles are not valid: take the solution's, when they are tm1..tmN
            keys = sorted(actions)
            if keys and keys == [f"tm{i}" for i in range(1, len(keys) + 1)]:
                roles = keys
        return cls(
            id=_part(Case, raw, "id"),
            roles=None if roles is None else tuple(roles),
            roles_given=roles_given,
            ball=_part(Problem, problem, "ball") if "ball" in problem else None,
            defending_goal=_part(Problem, problem, "defending_goal"),
            teammates=teammates,
            opponents=opponents,
            scope_opponents=scope_opponents,
            solution=actions if solution is not None else None,
            mirror=_part(Case, raw, "mirror"),
            complete=frozenset(complete),
        )

    def stand_in(self) -> Case | None:
        """A valid case of these parts, for the checks that read a whole case (placeholders for the parts they
        do not read: id, description, scope), or None when a part that they read is not valid."""
        roles, teammates, solution = self.roles, self.teammates, self.solution
        if roles is None or self.ball is None or self.defending_goal is None:
            return None
        if teammates is None or solution is None or "solution" not in self.complete:
            return None
        if set(teammates) != set(roles) or set(solution) != set(roles) or None in teammates.values():
            return None
        if any(None in actions for actions in solution.values()):
            return None
        opponents = list(self.opponents or ()) if "opponents" in self.complete else []
        return Case.model_construct(
            id="stand-in",
            description="stand-in",
            roles=list(roles),
            problem=Problem.model_construct(
                ball=self.ball, defending_goal=self.defending_goal, teammates=dict(teammates), opponents=opponents
            ),
            scope=Scope.model_construct(ball=Tau(tau_x=1.0, tau_y=1.0), opponents=[]),
            solution={r: list(a) for r, a in solution.items()},
            tags=[],
            mirror=False,
        )
