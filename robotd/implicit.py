"""The implicit, role-based behaviours (docs/coordination.md): what every robot does outside cases, and all the paper's
baseline team does.

Roles are decided by each robot from its own belief and its teammates' team states (no negotiation): the
attacker is the robot with the least estimated time to reach the ball (the current attacker keeps the role
unless another is clearly faster); the others support. The attacker takes the ball facing the opponent goal
and shoots within range, clears from our defensive third, and otherwise kicks the ball up the field; a
supporter stays behind the ball and to its side, ready to win it back; with three or more robots the last
one stays back as a defender. The team's goalkeeper (``[team] goalkeeper``, if any) keeps goal: it stands on our
goal line between the ball and the goal, clears a slow ball that comes into our penalty area, and takes no
other role (the others leave it out when they decide theirs).
"""

from __future__ import annotations

import math

from casecoord.config.field import FieldConfig
from casecoord.domain.motion import wrap
from robotd.skills import IDLE, Act, Body, GetBall, KickBall

SHOOT_RANGE = 2300.0  # mm from the goal centre
HYSTERESIS = 1.5  # s: another robot must be this much faster to take the attacker role


def time_to_ball(x: float, y: float, theta: float, bx: float, by: float, config: FieldConfig) -> float:
    """Estimated seconds to reach the ball: walking plus turning towards it."""
    rc = config.robot
    turn = abs(wrap(math.atan2(by - y, bx - x) - theta))
    return math.hypot(bx - x, by - y) / rc.max_forward + turn / rc.max_turn


class Implicit:
    """One robot's implicit behaviour; call :meth:`act` every frame it is not in a case."""

    def __init__(self, me: str, config: FieldConfig, goalkeeper: str | None = None) -> None:
        self.me = me
        self.config = config
        self.goalkeeper = goalkeeper
        self.role = "goalie" if me == goalkeeper else "supporter"
        self.fetch: GetBall | None = None
        self.kick: KickBall | None = None
        self.attacker = me

    def decide_role(self, body: Body, mates: dict[str, tuple[float, float, float]]) -> str:
        """``mates``: fresh teammate poses (x, y, theta) by id. Every robot decides the same way."""
        if self.me == self.goalkeeper:
            return "goalie"
        if body.ball is None:
            return self.role
        bx, by = body.ball
        c = self.config
        mine = -1.0 if body.holding else time_to_ball(body.x, body.y, body.theta, bx, by, c)
        times = [(mine, self.me)] + [(time_to_ball(x, y, th, bx, by, c), rid) for rid, (x, y, th) in mates.items()
                                     if rid != self.goalkeeper]
        best_t, best = min(times)
        current = next((tt for tt, rid in times if rid == self.attacker), None)
        if current is None or best_t < current - HYSTERESIS:
            self.attacker = best
        if self.attacker == self.me:
            return "attacker"
        if len(times) >= 3 and max(times)[1] == self.me:  # the slowest of three or more
            return "defender"
        return "supporter"

    def act(self, body: Body, mates: dict[str, tuple[float, float, float]]) -> Act:
        role = self.decide_role(body, mates)
        if role != self.role:
            self.fetch = self.kick = None
        self.role = role
        if body.ball is None or body.ball_age > 3.0:
            return Act(0.0, 0.0, 1.2)  # search for the ball
        geo = self.config.field
        hl, hw = body.half_length, body.half_width
        bx, by = body.ball
        goal = (hl, 0.0)
        if role == "attacker":
            if body.holding or self.kick is not None:
                if self.kick is None:
                    dist_goal = math.hypot(hl - body.x, body.y)
                    if dist_goal <= SHOOT_RANGE:
                        aim_y = -geo.goal_width / 4 if body.y > 0 else geo.goal_width / 4  # the far post
                        self.kick = KickBall("shot", (hl, aim_y))
                    elif self.fetch is not None and self.fetch.trapped and self.fetch.aim is not None:
                        ax, ay = self.fetch.aim  # trapped under pressure: turn first
                        self.kick = KickBall("forward", heading=math.atan2(ay - body.y, ax - body.x))
                    else:
                        self.kick = KickBall("forward")
                act = self.kick.step(body)
                if self.kick.status != "running":
                    self.kick = None
                return act
            # up the field: towards the goal, or along our side when deep in our half
            aim = goal if bx > -hl / 3 else (bx + 2000.0, max(-hw + 600, min(hw - 600, by * 1.2)))
            if self.fetch is None or self.fetch.aim is None or math.dist(self.fetch.aim, aim) > 300:
                self.fetch = GetBall(aim)
            return self.fetch.step(body)
        if role == "goalie":
            return self._keep_goal(body, bx, by)
        if role == "defender":
            tx = max(-hl + 500, min(bx - 1500, -hl / 3))
            ty = by * 0.4
            return body.go(tx, ty, math.atan2(by - ty, bx - tx))
        # supporter: behind the ball and to the side, to win back a lost ball (the 2005-era support position)
        side = -1.0 if by > 0 else 1.0
        tx = max(-hl + 500, min(hl - 900, bx - 900))
        ty = max(-hw + 300, min(hw - 300, by + side * 700))
        if math.hypot(tx - body.x, ty - body.y) < 120 and abs(wrap(math.atan2(by - ty, bx - tx) - body.theta)) < 0.3:
            return IDLE
        return body.go(tx, ty, math.atan2(by - ty, bx - tx))

    def _keep_goal(self, body: Body, bx: float, by: float) -> Act:
        """On our goal line, between the ball and the goal's centre; a slow ball in our penalty area is cleared
        up the field, away from the middle."""
        geo = self.config.field
        hl, gw = geo.half_length, geo.goal_width
        clear = (0.0, max(-geo.half_width + 600, min(geo.half_width - 600, 2.5 * by)))
        if body.holding or self.kick is not None:
            if self.kick is None:
                self.kick = KickBall("forward", heading=math.atan2(clear[1] - body.y, clear[0] - body.x))
            act = self.kick.step(body)
            if self.kick.status != "running":
                self.kick = None
            return act
        in_area = bx < -hl + geo.penalty_area_depth + 150 and abs(by) < geo.penalty_area_width / 2 + 150
        if in_area and body.ball_speed < 700:
            if self.fetch is None or self.fetch.aim is None or math.dist(self.fetch.aim, clear) > 300:
                self.fetch = GetBall(clear)
            return self.fetch.step(body)
        self.fetch = None
        tx = -hl + 220
        ty = max(-gw / 2 + 80, min(gw / 2 - 80, 0.5 * by))
        facing = math.atan2(by - ty, bx - tx)
        if math.hypot(tx - body.x, ty - body.y) < 80 and abs(wrap(facing - body.theta)) < 0.3:
            return IDLE
        return body.go(tx, ty, facing)
