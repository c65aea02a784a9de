"""The failover's invariants, checked from the outside on what the robots and coordinators did
(docs/failover.md). Sans-IO: :class:`Checker` takes events one at a time, from the in-process engine after every
frame (lab.verify.dst) or from the daemons' logs after a run, and keeps the violations it found.

Events, as tuples ``(kind, t, who, ...)``:

* ``("claim", t, host, term)``: the coordinator on robot ``host`` claimed ``term``;
* ``("term", t, robot, term)``: a robot adopted ``term`` (it heard it from a coordinator);
* ``("start", t, robot, term, exec_id)``: a robot obeyed an assignment of ``term``;
* ``("end", t, robot, term, exec_id, outcome)``: the robot's part of that execution ended;
* ``("restart", t, robot)``: the robot's process started afresh (what it played ended with it).

The invariants:

1. one coordinator per term: every term is claimed once, by one host;
2. a robot's terms only grow;
3. a robot obeys only the highest term it has heard: a start's term is the robot's current term;
4. a robot plays one execution at a time: no start while one is open, and an end ends the open one;
5. every execution ends on every robot of it (checked by :meth:`Checker.finish`, after a quiet tail).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from casecoord.net.eventlog import read_events


@dataclass
class Violation:
    t: float
    who: str
    rule: str
    detail: str

    def __str__(self) -> str:
        return f"t={self.t:.3f} {self.who}: {self.rule}: {self.detail}"


@dataclass
class Checker:
    violations: list[Violation] = field(default_factory=list)
    claims: dict[int, tuple[str, float]] = field(default_factory=dict)  # term -> (host, when)
    terms: dict[str, int] = field(default_factory=dict)  # robot -> its current term
    open: dict[str, tuple[int, int, float]] = field(default_factory=dict)  # robot -> (term, exec_id, since)
    executions: int = 0
    ended: int = 0
    max_violations: int = 100

    def _bad(self, t: float, who: str, rule: str, detail: str) -> None:
        if len(self.violations) < self.max_violations:
            self.violations.append(Violation(t, who, rule, detail))

    def feed(self, event: tuple[Any, ...]) -> None:
        kind, t, who = event[0], event[1], str(event[2])
        if kind == "claim":
            term = int(event[3])
            if term in self.claims and self.claims[term][0] != who:
                host, when = self.claims[term]
                self._bad(t, who, "one coordinator per term", f"term {term} was claimed by {host} at {when:.3f}")
            self.claims.setdefault(term, (who, t))
        elif kind == "term":
            term = int(event[3])
            if term <= self.terms.get(who, 0):
                self._bad(t, who, "terms only grow", f"adopted {term} after {self.terms.get(who, 0)}")
            self.terms[who] = max(term, self.terms.get(who, 0))
        elif kind == "start":
            term, exec_id = int(event[3]), int(event[4])
            self.executions += 1
            if term != self.terms.get(who, 0):
                self._bad(t, who, "obeys the highest term it heard",
                          f"started {term}/{exec_id} while its term was {self.terms.get(who, 0)}")
            if who in self.open:
                ot, oe, since = self.open[who]
                self._bad(t, who, "one execution at a time",
                          f"started {term}/{exec_id} while {ot}/{oe} (since {since:.3f}) was open")
            self.open[who] = (term, exec_id, t)
        elif kind == "end":
            term, exec_id = int(event[3]), int(event[4])
            cur = self.open.pop(who, None)
            if cur is None or cur[:2] != (term, exec_id):
                self._bad(t, who, "one execution at a time",
                          f"ended {term}/{exec_id}, but the open one was {cur[:2] if cur else None}")
            else:
                self.ended += 1
        elif kind == "restart":
            self.open.pop(who, None)
            self.terms.pop(who, None)  # a fresh process has heard no term yet

    def feed_all(self, events: Iterable[tuple[Any, ...]]) -> None:
        for e in events:
            self.feed(e)

    def finish(self, t: float, grace: float = 0.0) -> list[Violation]:
        """The run is over: every execution ended, but for those younger than ``grace`` s (a run stopped
        mid-game; 0 after a quiet tail long enough for every deadline)."""
        for who, (term, exec_id, since) in sorted(self.open.items()):
            if since <= t - grace:
                self._bad(t, who, "every execution ends", f"{term}/{exec_id} open since {since:.3f}")
        return self.violations


def check_logs(paths: Iterable[str | Path], grace: float = 60.0) -> Checker:
    """The invariants over the event logs of every daemon of a run (``robotd --events``, ``retrieverd
    --events``; casecoord.net.eventlog): all events in the team's clock, each file in its own order."""
    events = []
    for n, path in enumerate(sorted(Path(p) for p in paths)):
        events += [(float(e[1]), n, k, tuple(e)) for k, e in enumerate(read_events(path))]
    events.sort(key=lambda e: e[:3])
    c = Checker()
    c.feed_all(e[3] for e in events)
    c.finish(max((e[0] for e in events), default=0.0), grace)
    return c
