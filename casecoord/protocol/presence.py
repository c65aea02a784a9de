"""Who is up, from liveliness changes, telling a daemon that died from a network that failed (sans-IO).

A liveliness token vanishes ~2 ms after its process dies, and that is worth acting on at once (a robot that
plays a case is gone: abort). But when the Zenoh router restarts, *every* token seen through it vanishes
together and comes back ~1.5 s later: those losses are the router's, not the robots'. So a loss is held for
``hold`` seconds; if in that time (or before it is confirmed) this node has no link at all, it is an outage, and
the loss stands only if the token is still missing ``grace`` seconds after the link is back (or when the outage
lasts longer than ``max_outage``: then this node is cut off, and the others are gone for it).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field


@dataclass
class _Loss:
    since: float
    outage: bool = False  # the link went down while this loss was pending


@dataclass
class Presence:
    hold: float = 0.1
    grace: float = 3.0
    max_outage: float = 5.0
    alive: set[str] = field(default_factory=set)
    _pending: dict[str, _Loss] = field(default_factory=dict)
    _down_since: float | None = None
    _up_since: float = -1e9

    def change(self, ident: str, up: bool, now: float) -> list[tuple[str, bool]]:
        """A token appeared (``up``) or vanished; the confirmed changes (a flap while pending is none)."""
        if up:
            if self._pending.pop(ident, None) is not None:
                return []  # it came back before its loss was confirmed: it was never gone
            if ident not in self.alive:
                self.alive.add(ident)
                return [(ident, True)]
            return []
        if ident in self.alive and ident not in self._pending:
            self._pending[ident] = _Loss(now, outage=self._down_since is not None)
        return []

    def feed(self, changes: Iterable[tuple[str, bool]], now: float, connected: bool) -> list[tuple[str, bool]]:
        """Token changes ``(ident, up)`` seen now, then a :meth:`tick`: every change confirmed by now."""
        out = [c for ident, up in changes for c in self.change(ident, up, now)]
        return out + self.tick(now, connected)

    def tick(self, now: float, connected: bool) -> list[tuple[str, bool]]:
        """The losses confirmed by ``now``; ``connected``: whether this node has any link at the moment."""
        if not connected:
            if self._down_since is None:
                self._down_since = now
            for loss in self._pending.values():
                loss.outage = True
            if now - self._down_since < self.max_outage:
                return []
        elif self._down_since is not None:
            self._down_since, self._up_since = None, now
        out = []
        for ident, loss in list(self._pending.items()):
            cut_off = self._down_since is not None  # (only reached after max_outage)
            wait = self.grace if loss.outage and not cut_off else self.hold
            start = max(loss.since, self._up_since) if loss.outage and not cut_off else loss.since
            if now - start >= wait:
                del self._pending[ident]
                self.alive.discard(ident)
                out.append((ident, False))
        return out

    @property
    def pending(self) -> set[str]:
        return set(self._pending)
