"""Pydantic's validation errors of a case, in a coach's words: what is wrong, what is allowed, how to write it.

:func:`explain` turns one error (its ``loc`` relative to the case) into ``(loc, message)``; the loc may move up
to the value the coach wrote (``dribble.to`` rather than ``dribble.to[1]``; a mapping key rather than
``[key]``). The model itself (field types, bounds, descriptions) is the source of what is allowed.
"""

from __future__ import annotations

import difflib
import re
import types
from typing import Annotated, Any, Union, get_args, get_origin

import annotated_types
from pydantic import BaseModel
from pydantic.fields import FieldInfo

from casecoord.cases.model import ACTION_EXAMPLES, ACTION_MODELS, Case, Dribble, Point, Pose, Problem, Scope, Tau

_UNITS = {"x": "mm", "y": "mm", "tau_x": "mm", "tau_y": "mm", "theta": "degrees", "seconds": "s"}
_ROLES = "tm1, tm2, tm3, tm4"

# the example to show for a value of the wrong shape: by (model, field, container steps below the field)
_EXAMPLES: dict[tuple[type[BaseModel], str, int], str] = {
    (Case, "id", 0): "id: mid-centre-give-and-go",
    (Case, "description", 0): "description: Pass forward and shoot.",
    (Case, "roles", 0): "roles: [tm1, tm2]",
    (Case, "tags", 0): "tags: [pass, shot]",
    (Case, "problem", 0): "problem: {ball: {x: 0, y: 300}, teammates: {tm1: {x: -200, y: 300, theta: 0}}}",
    (Case, "scope", 0): "scope: {ball: {tau_x: 500, tau_y: 400}}",
    (Case, "solution", 0): "solution: {tm1: [get_ball, {pass: {to: tm2}}], tm2: [{receive: {from: tm1}}]}",
    (Case, "solution", 1): "tm1: [get_ball, {pass: {to: tm2}}]",
    (Problem, "ball", 0): "ball: {x: 0, y: 300}",
    (Problem, "teammates", 0): "teammates: {tm1: {x: -200, y: 300, theta: 0}}",
    (Problem, "teammates", 1): "tm1: {x: -200, y: 300, theta: 0}",
    (Problem, "opponents", 0): "opponents: [{x: 1200, y: 300}]",
    (Problem, "opponents", 1): "{x: 1200, y: 300}",
    (Scope, "ball", 0): "ball: {tau_x: 500, tau_y: 400}",
    (Scope, "opponents", 0): "opponents: [{tau_x: 300, tau_y: 300}]",
    (Scope, "opponents", 1): "{tau_x: 300, tau_y: 300}",
    (Dribble, "to", 0): "dribble: {to: [1200, -400]}",
}

# lists of a bounded length: what the bound means to a coach
_LENGTHS: dict[tuple[type[BaseModel], str, int], str] = {
    (Case, "roles", 0): "a case has 1 to 4 roles (tm1..tm4)",
    (Problem, "opponents", 0): "a case has at most 4 opponents",
    (Scope, "opponents", 0): "a case has at most 4 opponent scopes, one per opponent",
    (Case, "solution", 1): "every role needs at least one action",
    (Dribble, "to", 0): "a point is [x, y]: two numbers",
}

# words a coach may write for a field of another name
_SYNONYMS = {"heading": "theta", "angle": "theta", "orientation": "theta", "direction": "theta", "target": "to",
             "receiver": "to", "passer": "from", "kind": "type", "time": "seconds", "duration": "seconds",
             "position": "x", "goal": "defending_goal", "opponent": "opponents", "teammate": "teammates",
             "actions": "solution", "name": "id", "tag": "tags"}

_CHOICES = {"type": "kick type", "target": "shot target", "until": "wait condition", "defending_goal": "goal"}


class _Where:
    """What the model says about a location: the model and field last passed, and the type there."""

    def __init__(self, loc: tuple[Any, ...]) -> None:
        self.owner: type[BaseModel] | None = None
        self.field: str | None = None
        self.info: FieldInfo | None = None
        self.below = 0  # container steps (list items, mapping values) since the field
        self.action: str | None = None  # the action whose parameter this is
        self.known = True
        self.loc = loc
        self.type: Any = None
        tp: Any = Case
        for part in loc:
            tp = _plain(tp)
            if isinstance(tp, type) and issubclass(tp, BaseModel):
                name = _field_named(tp, part)
                if name is None:
                    self.known = False
                    return
                self.owner, self.field, self.info, self.below = tp, name, tp.model_fields[name], 0
                tp = self.info.annotation
            elif get_origin(tp) is dict:
                tp = get_args(tp)[0] if part == "[key]" else get_args(tp)[1]
                self.below += 1
            elif get_origin(tp) in (list, tuple):
                args = get_args(tp)
                tp = args[part] if get_origin(tp) is tuple and isinstance(part, int) and part < len(args) else args[0]
                self.below += 1
            elif _is_union(tp) and part in ACTION_MODELS:
                tp, self.action = ACTION_MODELS[part], part
            else:
                self.known = False
                return
        self.type = tp

    @property
    def key(self) -> tuple[Any, str | None, int]:
        return (self.owner, self.field, self.below)

    @property
    def model(self) -> type[BaseModel] | None:
        """The model of the mapping at this location, if it is one."""
        tp = _plain(self.type)
        return tp if isinstance(tp, type) and issubclass(tp, BaseModel) else None


def _plain(tp: Any) -> Any:
    """``Annotated[X, ...]`` -> X; ``X | None`` -> X."""
    while True:
        if get_origin(tp) is Annotated:
            tp = get_args(tp)[0]
        elif _is_union(tp) and type(None) in get_args(tp) and len(get_args(tp)) == 2:
            tp = next(a for a in get_args(tp) if a is not type(None))
        else:
            return tp


def _is_union(tp: Any) -> bool:
    return get_origin(tp) in (Union, types.UnionType)


def _field_named(model: type[BaseModel], key: Any) -> str | None:
    for name, info in model.model_fields.items():
        if key in (name, info.alias):
            return name
    return None


def _keys(model: type[BaseModel]) -> list[str]:
    """The keys a coach may write in a mapping of ``model``."""
    return [info.alias or name for name, info in model.model_fields.items() if name != "kind"]


def _bounds(where: _Where) -> dict[str, float]:
    """The numeric bounds (gt, ge, lt, le) of the field at a location."""
    found: dict[str, float] = {}

    def visit(item: Any) -> None:
        for kind in ("gt", "ge", "lt", "le"):
            if isinstance(item, getattr(annotated_types, kind.capitalize())):
                found[kind] = getattr(item, kind)
        if isinstance(item, FieldInfo):
            for m in item.metadata:
                visit(m)
            visit(item.annotation)
        elif get_origin(item) is Annotated:
            for m in get_args(item)[1:]:
                visit(m)
            visit(get_args(item)[0])
        elif _is_union(item):
            for a in get_args(item):
                visit(a)

    if where.info is not None:
        visit(where.info)
    return found


def shown(value: Any) -> str:
    """The value a coach wrote, briefly."""
    if value is None:
        return "nothing (an empty value)"
    if isinstance(value, bool):
        return f"{str(value).lower()} (a yes/no value)"
    if isinstance(value, int | float):
        return f"the number {value:g}"
    if isinstance(value, str):
        text = value if len(value) <= 40 else value[:39] + "…"
        return f"the text {text!r}"
    if isinstance(value, dict):
        return "a mapping {...}"
    if isinstance(value, list):
        return "a list [...]"
    return type(value).__name__


def _said(value: Any) -> str:
    """A text as written (quoted), anything else as :func:`shown` says it."""
    return repr(value if len(value) <= 40 else value[:39] + "…") if isinstance(value, str) else shown(value)


def _key(name: Any) -> str:
    text = repr(name)
    return text if len(text) <= 42 else text[:41] + "…"


def _num(v: float) -> str:
    return f"{v:g}"


def _range(bounds: dict[str, float]) -> str:
    if "ge" in bounds and "le" in bounds:
        return f"from {_num(bounds['ge'])} to {_num(bounds['le'])}"
    words = {"gt": "more than", "ge": "at least", "lt": "less than", "le": "at most"}
    return " and ".join(f"{words[k]} {_num(bounds[k])}" for k in words if k in bounds)


def _unit(where: _Where) -> str:
    unit = _UNITS.get(where.field or "")
    return f" {unit}" if unit else ""


def _did_you_mean(word: Any, choices: list[str]) -> str:
    synonym = _SYNONYMS.get(str(word).lower())
    close = [synonym] if synonym in choices else difflib.get_close_matches(str(word), choices, n=1, cutoff=0.6)
    return f"did you mean {close[0]!r}? " if close else ""


def _example(where: _Where) -> str:
    if where.action is not None and where.below == 0 and where.owner is ACTION_MODELS[where.action]:
        return ACTION_EXAMPLES[where.action]
    return _EXAMPLES.get(where.key, "")


def _with_example(text: str, where: _Where) -> str:
    example = _example(where)
    role = where.loc[-1] if where.below == 1 and where.loc else None
    if isinstance(role, str) and example.startswith("tm1:"):  # the role's own entry
        example = role + example[3:]
    return f"{text}, e.g. {example}" if example else text


def _as_point(value: Any) -> str | None:
    """``{x: 1, y: 2}`` -> ``[1, 2]``, to show a coach how to write it."""
    if isinstance(value, dict) and set(value) == {"x", "y"}:
        return f"[{value['x']}, {value['y']}]"
    return None


def _as_mapping(value: Any, model: type[BaseModel]) -> str | None:
    """``[0, 300]`` for a point -> ``{x: 0, y: 300}``."""
    keys = [k for k in _keys(model) if model.model_fields[k].is_required()] if model in (Point, Pose, Tau) else []
    if isinstance(value, list) and keys and len(value) in (len(keys), len(_keys(model))):
        names = _keys(model)[: len(value)]
        return "{" + ", ".join(f"{k}: {v}" for k, v in zip(names, value, strict=True)) + "}"
    return None


def explain(err: Any) -> tuple[tuple[Any, ...], str]:
    """One pydantic error of a case as ``(loc, message)`` in the coach's words."""
    kind: str = err["type"]
    loc: tuple[Any, ...] = tuple(err["loc"])
    ctx: dict[str, Any] = err.get("ctx") or {}
    value = err.get("input")

    if loc and loc[-1] == "[key]":  # a mapping key (the roles of teammates and solution)
        loc = loc[:-1]
        key = loc[-1] if loc else value
        if kind == "string_type":
            return loc, f"{shown(key)} is not a role; roles are {_ROLES}"
        return loc, f"{_said(key)} is not a role; roles are {_ROLES}" + _close_role(key)

    where = _Where(loc)
    # a missing item of a fixed-length tuple, e.g. dribble: {to: [1200]}: about the tuple as written
    if kind == "missing" and loc and isinstance(loc[-1], int):
        return loc[:-1], f"{_LENGTHS.get(_Where(loc[:-1]).key, 'too few items')}, got {len(value)}"

    if kind == "missing":
        name = loc[-1] if loc else "?"
        if where.action is not None and where.owner is ACTION_MODELS[where.action]:
            what = f", {where.info.description}" if where.info is not None and where.info.description else ""
            return loc, f"{where.action} needs '{name}'{what}: write {ACTION_EXAMPLES[where.action]}"
        what = f": {where.info.description}" if where.info is not None and where.info.description else ""
        return loc, _with_example(f"required field is missing{what}", where)

    if kind == "extra_forbidden":
        name = loc[-1] if loc else "?"
        parent = _Where(loc[:-1]).model if loc else Case
        if where.action is not None and parent is ACTION_MODELS[where.action]:
            keys = _keys(parent)
            has = f"its parameters are: {', '.join(keys)}" if keys else "it has no parameters"
            return loc, f"{where.action} has no parameter {_key(name)}; {_did_you_mean(name, keys)}{has}"
        keys = _keys(parent) if parent is not None else []
        allowed = f"the fields here are: {', '.join(keys)}" if keys else ""
        return loc, f"unknown field {_key(name)}; {_did_you_mean(name, keys)}{allowed}".rstrip("; ")

    if kind == "string_type":
        quote = "; put it in quotes to make it text" if isinstance(value, int | float) else ""
        return loc, f"expected text, got {shown(value)}{quote}"
    if kind == "string_too_long":
        limit = ctx.get("max_length")
        if where.key == (Case, "id", 0):
            return loc, f"an id has at most {limit} characters, this one has {len(value)}"
        return loc, f"at most {limit} characters, this has {len(value)}"
    if kind == "string_too_short":
        return loc, "must not be empty"
    if kind == "string_pattern_mismatch":
        pattern = ctx.get("pattern", "")
        if pattern.startswith("^tm"):
            return loc, f"{_said(value)} is not a role; roles are {_ROLES}" + _close_role(value)
        if where.key == (Case, "id", 0):
            if isinstance(value, str) and "~" in value:
                return loc, f"{_said(value)} is not a valid case id: '~' is reserved for generated mirrored twins"
            return loc, (f"{_said(value)} is not a valid case id: use letters, digits, '_', '.', '-', starting "
                         "with a letter or digit ('~' is reserved for generated mirrored twins)")
        return loc, f"{shown(value)} does not have the expected form"

    if kind in ("list_type", "tuple_type", "dict_type", "model_type", "model_attributes_type"):
        return loc, _shape_message(kind, value, where)
    if kind in ("too_long", "too_short"):
        meaning = _LENGTHS.get(where.key)
        n = ctx.get("actual_length", len(value) if hasattr(value, "__len__") else "?")
        if meaning:
            if where.key == (Case, "solution", 1):
                return loc, f"{meaning}; this role has none"
            return loc, f"{meaning}, got {n}"
        bound = f"at most {ctx['max_length']}" if kind == "too_long" else f"at least {ctx.get('min_length')}"
        return loc, f"{bound} items, got {n}"

    if kind == "literal_error":
        choices = re.findall(r"'([^']*)'", ctx.get("expected", ""))
        what = _CHOICES.get(where.field or "", "value")
        return loc, (f"{_said(value)} is not a {what}; {_did_you_mean(value, choices)}"
                     f"write one of: {', '.join(choices)}")
    if kind in ("bool_type", "bool_parsing"):
        return loc, f"expected true or false, got {shown(value)}"
    if kind in ("float_type", "float_parsing", "int_type", "int_parsing"):
        unit = _unit(where)
        hint = ""
        if isinstance(value, str) and re.fullmatch(r"\s*-?\d+(\.\d*)?\s*[A-Za-z°]+\s*", value):
            hint = " (write the number without its unit)"
        elif isinstance(value, str) and re.fullmatch(r"\s*-?\d+(\.\d*)?\s*", value):
            hint = " (write it without quotes)"
        return loc, f"expected a number{' in' + unit if unit else ''}, got {shown(value)}{hint}"
    if kind == "finite_number":
        return loc, f"expected a finite number{' in' + _unit(where) if _unit(where) else ''}, got {value}"
    if kind in ("greater_than", "greater_than_equal", "less_than", "less_than_equal"):
        bounds = _bounds(where) or {k: v for k, v in ctx.items() if k in ("gt", "ge", "lt", "le")}
        return loc, f"must be {_range(bounds)}{_unit(where)}, got {_num(value)}"
    if kind == "value_error":
        return loc, str(ctx.get("error", err["msg"])).removeprefix("Value error, ")
    return loc, err["msg"]


def _close_role(value: Any) -> str:
    """'TM2', 'tm 2', 'Tm_2' -> did you mean tm2? (no guess for a number out of range, as tm7)."""
    plain = re.sub(r"[\s_\-]", "", str(value)).lower()
    return f" (did you mean {plain}?)" if plain in _ROLES.split(", ") and plain != value else ""


def _shape_message(kind: str, value: Any, where: _Where) -> str:
    """A value of the wrong shape (a list where a mapping belongs...)."""
    if where.key == (Dribble, "to", 0):
        point = _as_point(value)
        if point:
            return f"write the point as [x, y]: to: {point}"
        return f"write the point as [x, y], e.g. {ACTION_EXAMPLES['dribble']}; got {shown(value)}"
    if not where.known or (where.owner is None and kind in ("model_type", "model_attributes_type")):
        fields = ", ".join(k for k in _keys(Case) if Case.model_fields[k].is_required())
        return f"a case is a mapping with {fields}; got {shown(value)}"
    model = where.model
    if kind in ("model_type", "model_attributes_type") and model is not None:
        better = _as_mapping(value, model)
        if better:
            return f"write it as a mapping: {better}"
        return _with_example(f"expected a mapping, got {shown(value)}", where)
    expected = {"list_type": "a list", "tuple_type": "a list", "dict_type": "a mapping"}.get(kind, "a mapping")
    return _with_example(f"expected {expected}, got {shown(value)}", where)
