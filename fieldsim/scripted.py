"""Scripted players that act on the true world state: simple own-team robots (walk to the ball, kick) and
the opponents of the 2-vs-2 setting (a goalie and defenders). Used by benchmarks, tests, the scenarios and
games against opponents; the real team runs robotd on noisy beliefs.

The opponents see the ball through :class:`Eyes` (``[opponents]`` of the field config): as it was ``reaction``
seconds ago, off by a slowly drifting error, so that they react late and not exactly; they walk at ``speed`` of an
AIBO's top speed. Taking hold of the ball needs the true ball in reach, as for everyone.
"""

from __future__ import annotations

import math
import random
from collections import deque

from casecoord.domain.motion import round_behind, walk_to, wrap
from fieldsim.world import OPPONENT, OWN, World


class Eyes:
    """The ball as the opponents see it: the true ball ``reaction`` seconds ago (position and velocity, moved on
    by that velocity for the delay is not known to them) plus an error that drifts (AR(1), ``ball_noise`` mm sd).
    Call :meth:`update` once a frame, before they act. Seeded by the world's seed."""

    def __init__(self, world: World, seed: int = 0) -> None:
        c = world.config.opponents
        self.world, self.config = world, c
        self.rng = random.Random(f"{seed}:opponents")
        self.lag = max(0, round(c.reaction / world.config.sim.dt))
        self.history: deque[tuple[float, float, float, float]] = deque(maxlen=self.lag + 1)
        self.ox = self.oy = 0.0
        self.bx = self.by = self.bvx = self.bvy = 0.0

    def update(self) -> None:
        w, c = self.world, self.config
        self.history.append((w.bx, w.by, w.bvx, w.bvy))
        self.bx, self.by, self.bvx, self.bvy = self.history[0]
        keep = 0.97
        step = c.ball_noise * math.sqrt(1 - keep * keep)
        self.ox = keep * self.ox + self.rng.gauss(0.0, step)
        self.oy = keep * self.oy + self.rng.gauss(0.0, step)
        self.bx += self.ox
        self.by += self.oy


class _Player:
    def __init__(self, world: World, index: int, eyes: Eyes | None = None) -> None:
        self.world = world
        self.i = index
        self.hold_started = -1.0
        self.eyes = eyes  # None: the true ball (the own-team scripted players)
        self.top = world.config.robot.max_forward * (world.config.opponents.speed if eyes else 1.0)

    def act(self) -> None:
        """This frame's walk and action (each kind of player its own)."""
        raise NotImplementedError

    def ball(self) -> tuple[float, float, float, float]:
        """The ball as this player sees it: x, y, vx, vy."""
        if self.eyes is None:
            w = self.world
            return w.bx, w.by, w.bvx, w.bvy
        e = self.eyes
        return e.bx, e.by, e.bvx, e.bvy

    def _go(self, tx: float, ty: float, tth: float | None, speed: float = 250.0) -> None:
        w, i = self.world, self.i
        w.walk(i, *walk_to(w.x[i], w.y[i], w.th[i], tx, ty, tth, speed=min(speed, self.top)))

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
        bx, by, bvx, bvy = self.ball()
        near = math.hypot(bx - w.x[i], by - w.y[i]) < 700 and bx > w.pen_x - 150
        if near and w.holder < 0 and math.hypot(bvx, bvy) < 900:
            self._fetch(-w.hl, by)
            return
        ty = by
        if bvx > 200:  # a ball coming at the goal: where it crosses the goal line
            ty = by + bvy * (line_x - bx) / bvx
        ty = max(-w.goal_hw + 60, min(w.goal_hw - 60, 0.6 * ty if bvx <= 200 else ty))
        self._go(line_x, ty, math.pi, speed=250.0)


class Defender(_Player):
    """Opponent defender: intercepts a rolling ball that comes its way, takes a free ball it is nearest to,
    and otherwise marks: the defender nearest the ball marks the ball between it and its goal; the others, in
    their order of distance to the ball, mark our robots away from the ball in theirs (the second defender the
    nearest such robot, ...), goal side, so that passes meet them."""

    def __init__(self, world: World, index: int, eyes: Eyes | None = None) -> None:
        super().__init__(world, index, eyes)
        self.mates: list[int] = []  # every defender of the team, itself included (opponents_for)

    def act(self) -> None:
        w, i = self.world, self.i
        if w.holder == i:
            self._aim_and_kick(-w.hl, 0.0, 0.0)
            return
        bx, by, bvx, bvy = self.ball()
        speed = math.hypot(bvx, bvy)
        if w.holder < 0 and speed > 300:
            # a pass or a shot on its way: the nearest point of its path before it stops
            stop = speed * speed / (2 * w.config.ball.deceleration)
            ux, uy = bvx / speed, bvy / speed
            along = max(0.0, min(stop, (w.x[i] - bx) * ux + (w.y[i] - by) * uy))
            px, py = bx + ux * along, by + uy * along
            if math.hypot(px - w.x[i], py - w.y[i]) < 800:
                self._go(px, py, math.atan2(-uy, -ux))
                return
        own = [j for j, t in enumerate(w.team) if t == OWN]
        d_me = math.hypot(bx - w.x[i], by - w.y[i])
        d_own = min((math.hypot(bx - w.x[j], by - w.y[j]) for j in own), default=math.inf)
        if w.holder < 0 and d_me < d_own:
            self._fetch(-w.hl, 0.0)
            return
        self._go(*self.marking())

    def marking(self) -> tuple[float, float, float]:
        """Where it marks, and facing where: the ball (its holder), or, when a defender nearer the ball does, one
        of our robots, goal side."""
        w, i = self.world, self.i
        bx, by, _, _ = self.ball()
        own = [j for j, t in enumerate(w.team) if t == OWN]
        mx, my, mark = bx, by, 450.0
        order = sorted(self.mates or [i], key=lambda j: math.hypot(bx - w.x[j], by - w.y[j]))
        rank = order.index(i)
        if rank > 0:
            free = sorted((j for j in own if math.hypot(bx - w.x[j], by - w.y[j]) > 500),
                          key=lambda j: math.hypot(bx - w.x[j], by - w.y[j]))
            if len(free) >= rank:
                j = free[rank - 1]
                mx, my, mark = w.x[j], w.y[j], 350.0
        gx, gy = w.hl, 0.0
        d = math.hypot(gx - mx, gy - my) or 1.0
        mark = min(mark, d - 200)
        tx, ty = mx + (gx - mx) / d * mark, my + (gy - my) / d * mark
        return tx, ty, math.atan2(by - ty, bx - tx)


def goalie_of(world: World) -> int | None:
    """The index of the world's opponent goalie: its first opponent robot (None without opponents)."""
    return next((i for i, t in enumerate(world.team) if t == OPPONENT), None)


def opponents_for(world: World, seed: int = 0) -> tuple[list[_Player], Eyes | None]:
    """The scripted opponents of a world (the goalie, :func:`goalie_of`, and defenders) and the eyes they share
    (None without opponents)."""
    idx = [i for i, t in enumerate(world.team) if t == OPPONENT]
    if not idx:
        return [], None
    eyes = Eyes(world, seed)
    goalie = goalie_of(world)
    players: list[_Player] = [Goalie(world, i, eyes) if i == goalie else Defender(world, i, eyes) for i in idx]
    for p in players:
        if isinstance(p, Defender):
            p.mates = idx[1:]
    return players, eyes
