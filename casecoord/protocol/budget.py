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

from pydantic import BaseModel, ConfigDict, Field

from casecoord.config import CoordinationConfig, MessagingConfig
from casecoord.domain.gamecontroller import GameState
from casecoord.protocol.messages import TeamState
from casecoord.protocol.messenger import Outgoing


class BudgetConfig(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    messages: int = Field(1200, gt=0)  # per game, for the whole team
    minutes: float = Field(20.0, gt=0)  # the game's length those are for
    margin: float = Field(0.85, gt=0, le=1)  # plan for this share of the budget: losses, retransmissions, extra time
    burst: float = Field(25.0, gt=0)  # tokens a bucket holds (and starts with)
    min_interval: float = Field(0.5, gt=0)  # s between two team states of a robot, at least
    max_interval: float = Field(10.0, gt=0)  # s between two team states of a robot, at most
    move: float = Field(400.0, gt=0)  # mm: a significant change of position ...
    turn: float = Field(0.8, gt=0)  # rad: ... of heading ...
    ball: float = Field(700.0, gt=0)  # mm: ... of where the ball is seen
    # a case costs the team about 12 messages: the coordinator's (assignment, go, done, statuses, acks) are paid
    # as they go, the robots' (ready, done, acks) are charged to the coordinator when it starts the case, so that
    # it starts only as many cases as the team can pay for
    case_cost: float = Field(12.0, gt=0)  # tokens a coordinator needs before it starts a case
    case_reserve: float = Field(5.0, ge=0)  # tokens it is charged then, for the robots' messages
    coordinator_share: float = Field(0.4, gt=0, lt=1)  # of the team's budget; the robots share the rest evenly
    status_period: float = Field(5.0, gt=0)  # s between the coordinator's status re-announcements


SPL = BudgetConfig()


def budget_settings(messaging: MessagingConfig, coord: CoordinationConfig, config: BudgetConfig = SPL
                    ) -> tuple[MessagingConfig, CoordinationConfig]:
    """The protocol's settings under a budget: fewer status re-announcements, and teammates' team states taken as
    true for longer than the longest interval between two of them."""
    return (messaging.model_copy(update={"status_period": max(messaging.status_period, config.status_period)}),
            coord.model_copy(update={"teammate_timeout": max(coord.teammate_timeout, config.max_interval + 2.0)}))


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
            changed = ((last.state == "WAIT_INFO") != (s.state == "WAIT_INFO")  # available for a case, or not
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
