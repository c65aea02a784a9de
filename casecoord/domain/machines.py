"""What every state machine shares (the robot's, the coordinator's and the game's): the record of a transition,
the error for a transition its table does not have, and bounded memories for long-running daemons."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any


class ProtocolError(RuntimeError):
    """A state machine asked for a change of state that its table of transitions does not have: a bug."""


def check_transition(table: dict[tuple[str, str], str], machine: str, old: str, new: str) -> None:
    if (old, new) not in table:
        raise ProtocolError(f"{old} -> {new} is not a transition of the {machine}'s state machine")


@dataclass(frozen=True, slots=True)
class Transition:
    """A state machine transition (robots and the coordinator record them for logs and tests)."""

    t: float
    robot: str
    old: str
    new: str
    why: str


class Recent:
    """A set of the newest ``keep`` items added (the oldest forgotten first): the executions a robot ended, whose
    late messages it ignores, stay bounded over a long game."""

    def __init__(self, keep: int) -> None:
        self.keep = keep
        self._items: dict[Any, None] = {}

    def add(self, item: Any) -> None:
        self._items.pop(item, None)
        self._items[item] = None
        if len(self._items) > self.keep:
            del self._items[next(iter(self._items))]

    def clear(self) -> None:
        self._items.clear()

    def __contains__(self, item: object) -> bool:
        return item in self._items

    def __len__(self) -> int:
        return len(self._items)


def keep_newest(items: list, keep: int | None) -> None:
    """Drop the oldest of ``items`` beyond the newest ``keep`` (None: keep all); a long-running daemon's lists of
    records and transitions stay bounded."""
    if keep is not None and len(items) > keep:
        del items[:len(items) - keep]
