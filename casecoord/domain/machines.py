"""What every state machine shares (the robot's, the coordinator's and the game's): their states, each one
``StrEnum`` defined here once and used everywhere (the wire format included), a rule of their (state, event)
tables, the record of a transition, the error for a transition or an event a table does not have, and bounded
memories for long-running daemons.

Each machine lists its behaviour in one table, (state, event) -> :class:`Rule`: the handler that runs the event
in that state, and the states it may lead to. The edges of the docs' figures (lab.watch.diagrams) and the check
of every change of state are derived from the same table (:func:`edges`).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any


class RobotState(StrEnum):
    """Every robot's state machine (the paper's Figure 2b, robotd.core): what its team states say it does."""

    WAIT_INFO = "WAIT_INFO"  # no case: the implicit behaviours
    ADAPT = "ADAPT"  # walks to its initial position
    WAIT_AT_POS = "WAIT_AT_POS"  # there: waits for the go
    EXECUTE = "EXECUTE"  # its own actions
    WAIT_END = "WAIT_END"  # done: waits for the end of the execution


class Approach(StrEnum):
    """How a robot of a case gets ready: the sub-states of ADAPT and WAIT_AT_POS (robotd.core.APPROACH)."""

    WALK = "WALK"  # walks to its initial position (ADAPT), or holds it (WAIT_AT_POS)
    WALK_GO = "WALK_GO"  # ... and the go came first: it executes once there
    SECURE = "SECURE"  # takes the ball first, an opponent closing in on it (the case's ball-taker)
    SECURE_GO = "SECURE_GO"  # ... and the go came first


class CoordinatorState(StrEnum):
    """The retriever's coordinator (the paper's Figure 2a, retrieverd.core), and the failover's STANDBY."""

    STANDBY = "STANDBY"  # a candidate that does not lead
    INIT = "INIT"  # localises (and settles after an execution)
    SEARCH = "SEARCH"  # the ball is not seen
    RETRIEVE = "RETRIEVE"  # looks up the library
    SEND_INFO = "SEND_INFO"  # sends the case retrieved to its robots
    WAIT_SYNC = "WAIT_SYNC"  # until every robot of the case is ready
    EXECUTE = "EXECUTE"  # until every robot has finished


class GamePhase(StrEnum):
    """A robot's game states around Figure 2b (robotd.gamestate): the GameController's, and PENALIZED."""

    INITIAL = "INITIAL"
    STANDBY = "STANDBY"
    READY = "READY"
    SET = "SET"
    PLAYING = "PLAYING"  # Figure 2b runs
    FINISHED = "FINISHED"
    PENALIZED = "PENALIZED"


@dataclass(frozen=True)
class Rule:
    """What an event does in a state: the handler (a method's name; None: nothing) and the states it may lead to,
    each with the label of its edge in the docs' figure."""

    handler: str | None
    to: Mapping[str, str] = field(default_factory=dict)


def edges(rules: Mapping[tuple[Any, Any], Rule], states: Iterable[str]) -> dict[tuple[str, str], str]:
    """The changes of state a table allows, (from, to) -> label, in the order of ``states`` (from, then to): each
    edge labelled by the first rule that leads along it."""
    found: dict[tuple[str, str], str] = {}
    for (state, _), rule in rules.items():
        for to, label in rule.to.items():
            if to != state:
                found.setdefault((state, to), label)
    order = {s: i for i, s in enumerate(states)}
    return dict(sorted(found.items(), key=lambda kv: (order[kv[0][0]], order[kv[0][1]])))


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
