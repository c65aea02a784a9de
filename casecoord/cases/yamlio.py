"""YAML reading that remembers where every value came from (line and column), for precise error reports."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import yaml
from yaml.nodes import MappingNode, Node, ScalarNode, SequenceNode

Path_ = tuple[str | int, ...]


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


def _mark(node_mark: yaml.Mark | None) -> Mark:
    if node_mark is None:
        return Mark(1, 1)
    return Mark(node_mark.line + 1, node_mark.column + 1)


MAX_NODES = 200_000  # far beyond any case file; stops alias bombs ("billion laughs") from expanding


class _Builder:
    def __init__(self, loader: yaml.SafeLoader) -> None:
        self.loader = loader
        self.marks: dict[Path_, Mark] = {}
        self.problems: list[YamlProblem] = []
        self.budget = MAX_NODES

    def build(self, node: Node, path: Path_, mark: Mark) -> Any:
        self.budget -= 1
        if self.budget < 0:
            raise YamlSyntaxError(mark, f"more than {MAX_NODES} values (aliases expanding?): not a case file")
        self.marks.setdefault(path, mark)
        if isinstance(node, MappingNode):
            out: dict[Any, Any] = {}
            for key_node, value_node in node.value:
                key = self.loader.construct_object(key_node, deep=True)
                if isinstance(key, list | dict):
                    self.problems.append(YamlProblem(_mark(key_node.start_mark), path, "a key must be a scalar"))
                    continue
                key_path = (*path, key)
                key_mark = _mark(key_node.start_mark)
                if key in out:
                    first = self.marks[key_path]
                    self.problems.append(
                        YamlProblem(
                            key_mark,
                            key_path,
                            f"duplicate key {key!r} (first at line {first.line}, column {first.column})",
                        )
                    )
                    continue
                out[key] = self.build(value_node, key_path, key_mark)
            return out
        if isinstance(node, SequenceNode):
            return [
                self.build(item, (*path, i), _mark(item.start_mark)) for i, item in enumerate(node.value)
            ]
        assert isinstance(node, ScalarNode)
        return self.loader.construct_object(node, deep=True)


def load_yaml(text: str) -> tuple[Any, dict[Path_, Mark], list[YamlProblem]]:
    """Parse one YAML document: its data, a mark for every path into it, and structural problems found.

    Raises :class:`YamlSyntaxError` for text that is not YAML.
    """
    loader = yaml.SafeLoader(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None, {(): Mark(1, 1)}, []
        builder = _Builder(loader)
        data = builder.build(node, (), _mark(node.start_mark))
        return data, builder.marks, builder.problems
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        message = " ".join(p for p in (exc.context, exc.problem) if p)
        raise YamlSyntaxError(_mark(mark), message or "invalid YAML") from None
    except yaml.YAMLError as exc:
        raise YamlSyntaxError(Mark(1, 1), str(exc)) from None
    except RecursionError:
        raise YamlSyntaxError(Mark(1, 1), "nested too deeply (or a recursive alias): not a case file") from None
    finally:
        loader.dispose()


def locate(data: Any, marks: dict[Path_, Mark], loc: tuple[Any, ...]) -> tuple[Path_, Mark]:
    """Follow a validation error's location through the raw data: the deepest existing path and its mark."""
    path: Path_ = ()
    node = data
    for part in loc:
        in_dict = isinstance(node, dict) and part in node
        in_list = isinstance(node, list) and isinstance(part, int) and 0 <= part < len(node)
        if not (in_dict or in_list):
            break
        node = node[part]
        path = (*path, part)
    return path, marks.get(path, marks.get((), Mark(1, 1)))


def format_path(path: tuple[Any, ...]) -> str:
    """``('solution', 'tm1', 0, 'go_to', 'x')`` -> ``solution.tm1[0].go_to.x``."""
    out = ""
    for part in path:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out or "(case)"
