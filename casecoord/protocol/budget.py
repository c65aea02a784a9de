"""A message budget (docs/domain.md: an SPL team may send at most 1200 messages per 20-minute game, each at most 128
bytes; going over costs the game). Sans-IO.

A message here is a packet on the air: a broadcast counts once, and a message between the robot and the
coordinator it runs is not on the air at all. The team's budget is shared between its senders (the coordinator
``coordinator_share`` of it, the robots the rest evenly), each with a token bucket that refills at its share of
the game's rate. Under the
budget a robot sends its team state only on a significant change (it moved, turned, the ball it sees moved or
appeared or vanished, it became available for a case or stopped being so), at most every ``min_interval`` and
at least every ``max_interval`` seconds, and only while its bucket has tokens to spare; the coordination
messages (assignment, ready, go, done, abort, acks, retransmissions) always go, and a coordinator starts a case
only when its bucket can pay for one. So a teammate's last team state stays true until it says otherwise, and
may be as old as ``max_interval``: the ``teammate_timeout`` of the coordination config has to be longer.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field

from casecoord.config.network import BudgetConfig
from casecoord.domain.gamecontroller import GameState
from casecoord.domain.machines import RobotState
from casecoord.protocol.messages import TeamState
from casecoord.protocol.messenger import Outgoing


@dataclass
class Budget:
    """One sender's share of the team's budget: a token bucket, and the team-state policy."""

    config: BudgetConfig
    robots: int  # how many robots share the robots' part of the team's budget
    local: str | None = None  # the endpoint on the same robot: messages to it are not on the air
    coordinator: bool = False  # this is the coordinator's share
    tokens: float = field(init=False)
    spent: int = 0
    withheld: int = 0  # team states not sent for want of tokens
    _t: float = 0.0
    _last: TeamState | None = None

    def __post_init__(self) -> None:
        self.tokens = self.config.burst
        c = self.config
        self.rate = c.messages * c.margin * self.share / (c.minutes * 60.0)  # tokens per second

    @property
    def share(self) -> float:
        """This sender's share of the team's messages."""
        c = self.config
        return c.coordinator_share if self.coordinator else (1 - c.coordinator_share) / self.robots

    def follow(self, remaining: int, secs_left: float) -> None:
        """``remaining`` messages of the team over ``secs_left`` seconds of the game (at least a minute): the
        rate spreads this sender's share of them over that time."""
        self.rate = max(0, remaining) * self.config.margin * self.share / max(secs_left, 60.0)

    def follow_game(self, game: GameState | None) -> None:
        """The GameController's count of the team's messages left (its ``message_budget``), when it gives one,
        over the game's time left (this half's, and a whole second half while in the first)."""
        if game is not None and game.message_budget > 0:
            self.follow(game.message_budget, game.secs_left(self.config.minutes * 30.0))

    def _refill(self, t: float) -> None:
        if t > self._t:
            self.tokens = min(self.config.burst, self.tokens + (t - self._t) * self.rate)
        self._t = t

    def can_afford(self, t: float, cost: float) -> bool:
        self._refill(t)
        return self.tokens >= cost

    def charge(self, t: float, tokens: float) -> None:
        self._refill(t)
        self.tokens -= tokens

    def spend(self, t: float, out: Iterable[Outgoing]) -> None:
        """Pay for what goes on the air (``out``: everything this sender sends now)."""
        self._refill(t)
        n = sum(1 for o in out if o.dst is None or o.dst != self.local)
        self.tokens -= n
        self.spent += n

    def team_state_due(self, t: float, s: TeamState) -> bool:
        """Whether a robot sends the team state ``s`` now (and, if so, it is remembered as the last sent)."""
        c, last = self.config, self._last
        if last is not None:
            age = t - last.t
            if age < c.min_interval:
                return False
            free = RobotState.WAIT_INFO  # available for a case, or not
            changed = ((last.state == free) != (s.state == free)
                       or math.hypot(s.x - last.x, s.y - last.y) > c.move
                       or abs((s.theta - last.theta + math.pi) % (2 * math.pi) - math.pi) > c.turn
                       or (last.ball is None) != (s.ball is None)
                       or (s.ball is not None and last.ball is not None
                           and math.hypot(s.ball[0] - last.ball[0], s.ball[1] - last.ball[1]) > c.ball))
            if not changed and age < c.max_interval:
                return False
        if not self.can_afford(t, 1.0):
            self.withheld += 1
            return False
        self._last = s
        return True
