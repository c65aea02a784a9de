"""Scripted players that act on the true world state: simple own-team robots (walk to the ball, kick) and
the opponents of the 2-vs-2 setting (a goalie and a defender). Used by benchmarks, tests and demonstrations;
the real team runs robotd on noisy beliefs."""

from __future__ import annotations

import math

from casecoord.motion import round_behind, walk_to, wrap
from fieldsim.world import OPPONENT, OWN, World


class _Player:
    def __init__(self, world: World, index: int) -> None:
        self.world = world
        self.i = index
        self.hold_started = -1.0

    def _go(self, tx: float, ty: float, tth: float | None, speed: float = 250.0) -> None:
        w, i = self.world, self.i
        w.walk(i, *walk_to(w.x[i], w.y[i], w.th[i], tx, ty, tth, speed=speed))

    def _fetch(self, aim_x: float, aim_y: float) -> None:
        """Walk round behind the ball, facing ``aim``, and take hold of it."""
        w, i = self.world, self.i
        aim = math.atan2(aim_y - w.by, aim_x - w.bx)
        if w.can_grab(i) and abs(wrap(aim - w.th[i])) < 1.0:  # take it only when roughly facing the aim
            w.grab(i)
            self.hold_started = w.t
            w.walk(i, 0, 0, 0)
            return
        off = w.half_l + w.ball_r + 20
        detour = round_behind(w.x[i], w.y[i], w.bx, w.by, aim, off)
        if detour is not None:
            self._go(detour[0], detour[1], aim)
            return
        self._go(w.bx - off * math.cos(aim), w.by - off * math.sin(aim), aim)

    def _aim_and_kick(self, aim_x: float, aim_y: float, shoot_within: float) -> None:
        """Holding the ball: turn towards ``aim``, then shoot (close) or kick forward (far)."""
        w, i = self.world, self.i
        want = math.atan2(aim_y - w.y[i], aim_x - w.x[i])
        err = wrap(want - w.th[i])
        held = w.t - self.hold_started
        if abs(err) > 0.15 and held < 2.4:  # the holding limit is 3 s
            w.walk(i, 0, 0, max(-1.5, min(1.5, 3.0 * err)))
            return
        if math.hypot(aim_x - w.bx, aim_y - w.by) <= shoot_within:
            w.kick(i, "shot", (aim_x, aim_y))
        else:
            w.kick(i, "forward")
        w.walk(i, -100, 0, 0)


class ScriptedTeam:
    """Own-team robots: the one nearest the ball (with hysteresis) fetches it and kicks towards the opponent
    goal, shooting when close; the others hold a supporting position behind the ball."""

    def __init__(self, world: World, indices: list[int] | None = None) -> None:
        self.world = world
        self.players = [_Player(world, i) for i in (indices or [j for j, t in enumerate(world.team) if t == OWN])]
        self.attacker = self.players[0].i if self.players else -1

    def act(self) -> None:
        w = self.world
        if not self.players:
            return
        dist = {p.i: math.hypot(w.bx - w.x[p.i], w.by - w.y[p.i]) for p in self.players}
        best = min(dist, key=dist.__getitem__)
        if w.holder in dist:
            self.attacker = w.holder
        elif dist[best] < dist.get(self.attacker, math.inf) - 300:
            self.attacker = best
        goal_x = w.hl
        for k, p in enumerate(self.players):
            if p.i == self.attacker:
                if w.holder == p.i:
                    p._aim_and_kick(goal_x, 0.0, 2300.0)
                else:
                    p._fetch(goal_x, 0.0)
            else:
                side = -1.0 if w.by > 0 else 1.0
                tx = max(-w.hl + 400, min(w.hl - 700, w.bx - 900))
                ty = side * (500 + 250 * k)
                p._go(tx, ty, math.atan2(w.by - ty, w.bx - tx))


class Goalie(_Player):
    """Opponent goalie: covers the +x goal along its line, clears a close ball towards -x."""

    def act(self) -> None:
        w, i = self.world, self.i
        line_x = w.hl - 180
        if w.holder == i:
            self._aim_and_kick(-w.hl, 0.0, 0.0)
            return
        near = math.hypot(w.bx - w.x[i], w.by - w.y[i]) < 700 and w.bx > w.pen_x - 150
        if near and w.holder < 0 and w.ball_speed() < 900:
            self._fetch(-w.hl, w.by)
            return
        ty = max(-w.goal_hw + 60, min(w.goal_hw - 60, 0.6 * w.by))
        self._go(line_x, ty, math.pi, speed=200.0)


class Defender(_Player):
    """Opponent defender: intercepts a rolling ball that comes its way, takes a free ball it is nearest to,
    and otherwise marks the ball between it and its goal."""

    def act(self) -> None:
        w, i = self.world, self.i
        if w.holder == i:
            self._aim_and_kick(-w.hl, 0.0, 0.0)
            return
        speed = w.ball_speed()
        if w.holder < 0 and speed > 300:
            # where the ball will stop, and the nearest point of its path
            stop = speed * speed / (2 * w.config.ball.deceleration)
            ux, uy = w.bvx / speed, w.bvy / speed
            along = max(0.0, min(stop, (w.x[i] - w.bx) * ux + (w.y[i] - w.by) * uy))
            px, py = w.bx + ux * along, w.by + uy * along
            if math.hypot(px - w.x[i], py - w.y[i]) < 800:
                self._go(px, py, math.atan2(-uy, -ux))
                return
        own = [j for j, t in enumerate(w.team) if t == OWN]
        d_me = math.hypot(w.bx - w.x[i], w.by - w.y[i])
        d_own = min((math.hypot(w.bx - w.x[j], w.by - w.y[j]) for j in own), default=math.inf)
        if w.holder < 0 and d_me < d_own:
            self._fetch(-w.hl, 0.0)
            return
        gx, gy = w.hl, 0.0
        d = math.hypot(gx - w.bx, gy - w.by) or 1.0
        mark = min(450.0, d - 200)
        tx, ty = w.bx + (gx - w.bx) / d * mark, w.by + (gy - w.by) / d * mark
        self._go(tx, ty, math.atan2(w.by - ty, w.bx - tx))


def opponents_for(world: World) -> list[_Player]:
    """The scripted opponents of a world: its first opponent robot is the goalie, the others defenders."""
    idx = [i for i, t in enumerate(world.team) if t == OPPONENT]
    return [Goalie(world, i) if k == 0 else Defender(world, i) for k, i in enumerate(idx)]
