"""YAML reading that remembers where every value came from (line and column), for precise error reports.

The data is built straight from the parser's events (libyaml's when PyYAML has it), never as a node graph,
and every value is counted as it is built: an alias counts as many values as it stands for, so that an alias
bomb ("billion laughs") or a huge file is refused at the value that crosses the limit, without expanding it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import yaml
from yaml.events import (
    AliasEvent,
    MappingEndEvent,
    MappingStartEvent,
    ScalarEvent,
    SequenceEndEvent,
    SequenceStartEvent,
    StreamEndEvent,
)
from yaml.nodes import MappingNode, ScalarNode, SequenceNode

Path_ = tuple[str | int, ...]

_Loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
_MAP = "tag:yaml.org,2002:map"
_SEQ = "tag:yaml.org,2002:seq"
_MERGE = "tag:yaml.org,2002:merge"

MAX_VALUES = 200_000  # the default of [library] max_values (casecoord.config.field.LibraryLimits)
_SCALAR_CACHE = 4096
MAX_DEPTH = 32  # a case is 7 levels deep (solution.tm1[0].dribble.to[0] in a list of cases)


@dataclass(frozen=True, slots=True)
class Mark:
    line: int  # 1-based
    column: int  # 1-based


@dataclass(frozen=True, slots=True)
class YamlProblem:
    mark: Mark
    path: Path_
    message: str


class YamlSyntaxError(Exception):
    def __init__(self, mark: Mark, message: str) -> None:
        super().__init__(message)
        self.mark = mark
        self.message = message


class YamlLimitError(YamlSyntaxError):
    """More values than the limit, aliases counted as what they stand for; ``alias`` names the one that crossed it."""

    def __init__(self, mark: Mark, limit: int, alias: str | None = None, alias_values: int = 0) -> None:
        if alias:
            what = f"the alias *{alias} stands for {alias_values:,} values and brings the file to more than {limit:,}"
        else:
            what = f"the file holds more than {limit:,} values"
        super().__init__(mark, f"too many values: {what}")
        self.limit = limit
        self.alias = alias
        self.alias_values = alias_values


def _mark(node_mark: Any) -> Mark:
    if node_mark is None:
        return Mark(1, 1)
    return Mark(node_mark.line + 1, node_mark.column + 1)


def _where(mark: Mark) -> str:
    return f"line {mark.line}, column {mark.column}"


class _Builder:
    """Python data and a mark for every path, from the loader's events."""

    def __init__(self, loader: Any, max_values: int) -> None:
        self.loader = loader
        self.marks: dict[Path_, Mark] = {}
        self.problems: list[YamlProblem] = []
        self.max_values = max_values
        self.values = 0
        self.anchors: dict[str, tuple[Any, int]] = {}  # anchor -> (value, values it holds)
        self.scalars: dict[tuple[Any, ...], Any] = {}  # (tag, text, implicit) -> value; scalars are immutable

    def _spend(self, count: int, mark: Mark, alias: str | None = None) -> None:
        self.values += count
        if self.values > self.max_values:
            raise YamlLimitError(mark, self.max_values, alias, count)

    def _resolve(self, kind: type, value: Any, event: Any) -> str:
        tag = event.tag
        if tag is None or tag == "!":
            tag = self.loader.resolve(kind, value, event.implicit)
        return tag

    def value(self, path: Path_ | None, depth: int) -> Any:
        """The next value; its marks are kept under ``path`` (None: a value that is dropped)."""
        event = self.loader.get_event()
        mark = _mark(event.start_mark)
        if path is not None:
            self.marks.setdefault(path, mark)
        if isinstance(event, AliasEvent):
            if event.anchor not in self.anchors:
                raise YamlSyntaxError(mark, f"undefined alias *{event.anchor} (or an alias inside its own anchor)")
            data, count = self.anchors[event.anchor]
            self._spend(count, mark, event.anchor)
            return data
        self._spend(1, mark)
        first = self.values
        if isinstance(event, ScalarEvent):
            data = self._scalar(event, mark)
        elif isinstance(event, SequenceStartEvent | MappingStartEvent):
            if depth >= MAX_DEPTH:
                raise YamlSyntaxError(mark, f"nested more than {MAX_DEPTH} levels deep: not a case file")
            is_map = isinstance(event, MappingStartEvent)
            tag = self._resolve(MappingNode if is_map else SequenceNode, None, event)
            if tag != (_MAP if is_map else _SEQ):
                raise YamlSyntaxError(mark, f"the tag {tag} is not allowed in a case file")
            data = self._mapping(path, depth) if is_map else self._sequence(path, depth)
        else:
            raise YamlSyntaxError(mark, f"unexpected {type(event).__name__}")
        if event.anchor is not None:
            self.anchors[event.anchor] = (data, self.values - first + 1)
        return data

    def _scalar(self, event: ScalarEvent, mark: Mark) -> Any:
        key = (event.tag, event.value, event.implicit)
        if key in self.scalars:  # case files repeat their scalars (0, tm1, get_ball...): resolve each once
            return self.scalars[key]
        if len(self.scalars) >= _SCALAR_CACHE:
            self.scalars.clear()
        self.scalars[key] = value = self._construct(event, mark)
        return value

    def _construct(self, event: ScalarEvent, mark: Mark) -> Any:
        tag = self._resolve(ScalarNode, event.value, event)
        node = ScalarNode(tag, event.value, event.start_mark, event.end_mark, event.style)
        constructors = self.loader.yaml_constructors
        construct = constructors.get(tag, constructors[None])
        try:
            return construct(self.loader, node)
        except yaml.constructor.ConstructorError as exc:
            raise YamlSyntaxError(mark, exc.problem or str(exc)) from None
        except (ValueError, OverflowError) as exc:  # e.g. a timestamp like 2024-13-45
            raise YamlSyntaxError(mark, f"cannot read {event.value!r} ({tag}): {exc}") from None

    def _sequence(self, path: Path_ | None, depth: int) -> list[Any]:
        out: list[Any] = []
        while not self.loader.check_event(SequenceEndEvent):
            out.append(self.value(None if path is None else (*path, len(out)), depth + 1))
        self.loader.get_event()
        return out

    def _is_merge(self, event: Any) -> bool:
        return isinstance(event, ScalarEvent) and self._resolve(ScalarNode, event.value, event) == _MERGE

    def _mapping(self, path: Path_ | None, depth: int) -> dict[Any, Any]:
        out: dict[Any, Any] = {}
        merged: list[tuple[Mark, Any]] = []
        where = () if path is None else path
        while not self.loader.check_event(MappingEndEvent):
            key_event = self.loader.peek_event()
            key_mark = _mark(key_event.start_mark)
            if self._is_merge(key_event):
                self.loader.get_event()
                self._spend(1, key_mark)
                merged.append((key_mark, self.value(None, depth + 1)))
                continue
            key = self.value(None, depth + 1)
            if isinstance(key, list | dict):
                if path is not None:
                    self.problems.append(YamlProblem(key_mark, where, "a key must be a scalar"))
                self.value(None, depth + 1)
                continue
            key_path = (*where, key)
            if key in out:
                if path is not None:
                    first = self.marks[key_path]
                    self.problems.append(
                        YamlProblem(key_mark, key_path, f"duplicate key {key!r} (first at {_where(first)})")
                    )
                self.value(None, depth + 1)
                continue
            if path is not None:
                self.marks[key_path] = key_mark
            out[key] = self.value(None if path is None else key_path, depth + 1)
        self.loader.get_event()
        for mark, source in merged:  # '<<: *base' or '<<: [*a, *b]': keys given here win, then the first source
            sources = source if isinstance(source, list) else [source]
            if not all(isinstance(s, dict) for s in sources):
                if path is not None:
                    self.problems.append(YamlProblem(mark, where, "'<<' merges a mapping or a list of mappings"))
                continue
            for s in sources:
                for key, value in s.items():
                    if key not in out:
                        out[key] = value
                        if path is not None:
                            self.marks.setdefault((*path, key), mark)
        return out


# what usually causes libyaml's complaints in a hand-written case file
_SYNTAX_HINTS = (
    ("tab character", " (indent with spaces, not tabs)"),
    ("cannot start any token", " (a tab? indent with spaces; or a value starting with @ or ` that needs quotes)"),
    ("mapping values are not allowed", " (a ': ' inside a value: put the value in quotes; or a key indented "
     "further than the keys beside it)"),
    ("could not find expected ':'", " (a key without its ':'? or a line indented differently from the keys "
     "beside it)"),
    ("did not find expected '-' indicator", " (a list item indented differently from the items before it?)"),
    ("did not find expected key", " (a line indented differently from the keys beside it?)"),
    ("quoted scalar found unexpected end of stream", " (a quote that is not closed)"),
    ("did not find expected ',' or ']'", " (a list in [ ] not closed, or items without ', ' between them)"),
    ("did not find expected ',' or '}'", " (a mapping in { } not closed, or items without ', ' between them)"),
)


def load_yaml(text: str, max_values: int = MAX_VALUES) -> tuple[Any, dict[Path_, Mark], list[YamlProblem]]:
    """Parse one YAML document: its data, a mark for every path into it, and structural problems found.

    Raises :class:`YamlSyntaxError` for text that is not YAML (or not plain data: tags, recursive aliases,
    nesting deeper than ``MAX_DEPTH``) and :class:`YamlLimitError` past ``max_values`` values.
    """
    loader = _Loader(text)
    try:
        loader.get_event()  # stream start
        if loader.check_event(StreamEndEvent):
            return None, {(): Mark(1, 1)}, []
        loader.get_event()  # document start
        builder = _Builder(loader, max_values)
        data = builder.value((), 0)
        loader.get_event()  # document end
        if not loader.check_event(StreamEndEvent):
            raise YamlSyntaxError(
                _mark(loader.peek_event().start_mark), "a second YAML document ('---'): a case file holds one"
            )
        return data, builder.marks, builder.problems
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        if exc.context_mark is not None and "end of stream" in (exc.problem or ""):
            mark = exc.context_mark  # a quote or bracket never closed: where it opens
        message = " ".join(p for p in (exc.context, exc.problem) if p)
        if "maximum nesting depth" in message:  # libyaml's own limit (1000)
            message = f"nested more than {MAX_DEPTH} levels deep: not a case file"
        message += next((hint for words, hint in _SYNTAX_HINTS if words in message), "")
        raise YamlSyntaxError(_mark(mark), message or "invalid YAML") from None
    except yaml.YAMLError as exc:
        raise YamlSyntaxError(Mark(1, 1), str(exc)) from None
    finally:
        loader.dispose()


def locate(data: Any, marks: dict[Path_, Mark], loc: tuple[Any, ...]) -> tuple[Path_, Mark]:
    """Follow a validation error's location through the raw data: the deepest existing path and its mark.

    Paths inside an alias or a merge have no mark of their own: they take the nearest marked one above.
    """
    path: Path_ = ()
    node = data
    for part in loc:
        in_dict = isinstance(node, dict) and part in node
        in_list = isinstance(node, list) and isinstance(part, int) and 0 <= part < len(node)
        if not (in_dict or in_list):
            break
        node = node[part]
        path = (*path, part)
    for n in range(len(path), -1, -1):
        if path[:n] in marks:
            return path, marks[path[:n]]
    return path, Mark(1, 1)


def format_path(path: tuple[Any, ...]) -> str:
    """``('solution', 'tm1', 0, 'go_to', 'x')`` -> ``solution.tm1[0].go_to.x``."""
    out = ""
    for part in path:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out or "(case)"
