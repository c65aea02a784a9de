"""The simulated Four-Legged field: robots, ball, holding and kicks (sans-IO, plain floats, seeded).

A :class:`World` advances by fixed frames. Robots are driven by walk commands in their own frame (forward,
left, turn), limited by speeds and accelerations; a robot close to and facing the ball can take hold of it
and then kick it, with seeded noise in distance and direction. The ball rolls with constant deceleration,
bounces off robot bodies (300 x 180 mm boxes) and leaves the field over a line.

The world reports what happened as low-level events (kicks, touches, grabs, the ball out, in a penalty
area, stopping); the referee turns them into the game's events. The hot loop keeps to lists of floats.
"""

from __future__ import annotations

import math
import random
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from casecoord.config.field import FieldConfig

OWN, OPPONENT = 0, 1
KICK_KINDS = ("forward", "left", "right", "pass", "shot", "dribble")


@dataclass(frozen=True, slots=True)
class RobotSpec:
    id: str
    team: int = OWN  # OWN attacks +x; OPPONENT defends the +x goal
    x: float = 0.0
    y: float = 0.0
    theta: float = 0.0  # radians


@dataclass(frozen=True, slots=True)
class Event:
    """Something that happened: sim time, kind, the robots involved, details."""

    t: float
    kind: str
    robots: tuple[str, ...] = ()
    data: dict[str, Any] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        return {"t": round(self.t, 4), "kind": self.kind, "robots": list(self.robots), **self.data}


class World:
    """The field's state and physics. Robots are indexed 0..n-1 in the order given."""

    def __init__(self, config: FieldConfig, robots: Sequence[RobotSpec], seed: int = 0) -> None:
        self.config = config
        self.rng = random.Random(f"{seed}:world")
        geo, rc = config.field, config.robot
        self.hl, self.hw = geo.half_length, geo.half_width
        self.border = 300.0  # carpet beyond the lines
        self.ball_r = geo.ball_radius
        self.goal_hw = geo.goal_width / 2
        self.pen_x = geo.half_length - geo.penalty_area_depth
        self.pen_hw = geo.penalty_area_width / 2
        self.dt = config.sim.dt / config.sim.substeps
        self.substeps = config.sim.substeps
        self.half_l, self.half_w = rc.length / 2, rc.width / 2
        self.robot_r = 0.5 * (rc.length + rc.width) / 2  # a circle between the box's half sides, for robot-robot
        self.ids = [r.id for r in robots]
        self.team = [r.team for r in robots]
        n = len(robots)
        self.x = [float(r.x) for r in robots]
        self.y = [float(r.y) for r in robots]
        self.th = [float(r.theta) for r in robots]
        self.vx = [0.0] * n  # world frame, mm/s
        self.vy = [0.0] * n
        self.w = [0.0] * n
        self.cmd_f = [0.0] * n  # commanded, robot frame: forward, left, turn
        self.cmd_l = [0.0] * n
        self.cmd_w = [0.0] * n
        self.contact = [False] * n  # touching the ball last frame
        self.bx = self.by = self.bvx = self.bvy = 0.0
        self.holder = -1
        self.hold_t = 0.0
        self.last_kicker = -1
        self.last_kick_t = -1e9
        self.t = 0.0
        self.frame = 0
        self.events: list[Event] = []  # events of commands since the last step; step() returns and clears them
        self._dec = config.ball.deceleration
        self._restitution = config.ball.restitution
        self._hold_limit = config.grab.hold_limit
        self._kicker_grace = config.referee.kicker_grace
        self._inside = True
        self._area = 0  # 1 = in the opponent penalty area, -1 = in ours
        self._moving = False

    # --- commands ---------------------------------------------------------------------------------------

    def walk(self, i: int, forward: float, left: float, turn: float) -> None:
        """Command robot i's walk in its own frame (mm/s, mm/s, rad/s).

        The command is scaled down to the gait's limits: (f/f_max)^2 + (l/l_max)^2 + (w/w_max)^2 <= 1.
        """
        rc = self.config.robot
        f = forward / (rc.max_forward if forward >= 0 else rc.max_backward)
        sl = left / rc.max_sideways
        t = turn / rc.max_turn
        norm = math.sqrt(f * f + sl * sl + t * t)  # a gait's limits form an ellipsoid, not a box
        k = 1.0 / norm if norm > 1.0 else 1.0
        self.cmd_f[i], self.cmd_l[i], self.cmd_w[i] = forward * k, left * k, turn * k

    def can_grab(self, i: int) -> bool:
        """The ball is free, slow, and in front of robot i's chest."""
        if self.holder >= 0:
            return False
        g = self.config.grab
        if i == self.last_kicker and self.t - self.last_kick_t < g.after_kick:
            return False
        if math.hypot(self.bvx, self.bvy) > g.max_ball_speed:
            return False
        c, s = math.cos(self.th[i]), math.sin(self.th[i])
        dx, dy = self.bx - self.x[i], self.by - self.y[i]
        lx, ly = c * dx + s * dy, -s * dx + c * dy
        return self.half_l <= lx <= self.half_l + g.reach and abs(ly) <= g.half_width

    def grab(self, i: int) -> bool:
        """Robot i takes hold of the ball if it can; the ball then moves with it (up to the holding limit)."""
        if not self.can_grab(i):
            return False
        self.holder = i
        self.hold_t = 0.0
        self.bvx = self.bvy = 0.0
        self._place_held()
        self.events.append(Event(self.t, "grab", (self.ids[i],)))
        return True

    def release(self, i: int) -> bool:
        if self.holder != i:
            return False
        self._drop("released")
        return True

    def kick(self, i: int, kind: str, target: tuple[float, float] | None = None) -> bool:
        """Kick the ball robot i holds. ``pass`` and ``shot`` aim at ``target``; the others follow the heading.

        Returns False (and does nothing) if robot i does not hold the ball.
        """
        if self.holder != i:
            return False
        if kind not in KICK_KINDS:
            raise ValueError(f"unknown kick {kind!r}; expected one of {', '.join(KICK_KINDS)}")
        k, rng = self.config.kicks, self.rng
        heading = math.degrees(self.th[i])
        if kind in ("pass", "shot"):
            if target is None:
                raise ValueError(f"a {kind} kick needs a target")
            aim = math.degrees(math.atan2(target[1] - self.by, target[0] - self.bx))
            dist = math.hypot(target[0] - self.bx, target[1] - self.by)
            if kind == "pass":
                distance = min(max(rng.gauss(dist, k.pass_distance_sd * dist), 100.0), k.pass_max)
                direction = aim + rng.gauss(0.0, k.pass_direction_sd)
            else:
                distance = min(dist * k.shot_overshoot, k.forward_max)
                direction = aim + rng.gauss(0.0, k.shot_direction_sd)
        elif kind == "forward":
            if rng.random() < k.forward_long_share:
                distance = rng.uniform(k.forward_long_min, k.forward_max)
            else:
                distance = min(k.forward_median * math.exp(rng.gauss(0.0, k.forward_sigma)), k.forward_max)
            direction = heading + rng.gauss(0.0, k.forward_direction_sd)
        elif kind == "dribble":
            distance = k.dribble_distance * max(0.2, 1.0 + rng.gauss(0.0, k.dribble_distance_sd))
            direction = heading + rng.gauss(0.0, k.dribble_direction_sd)
        else:
            distance = k.side_median * math.exp(rng.gauss(0.0, k.side_sigma))
            direction = heading + (90.0 if kind == "left" else -90.0) + rng.gauss(0.0, k.side_direction_sd)
        speed = math.sqrt(2.0 * self.config.ball.deceleration * distance)
        rad = math.radians(direction)
        self.holder = -1
        self.bvx, self.bvy = speed * math.cos(rad), speed * math.sin(rad)
        self.last_kicker, self.last_kick_t = i, self.t
        self.contact[i] = True
        self._moving = True
        self.events.append(Event(self.t, "kick", (self.ids[i],), {
            "type": kind, "from": [round(self.bx, 1), round(self.by, 1)],
            "aim": None if target is None else [round(target[0], 1), round(target[1], 1)],
            "distance": round(distance, 1), "direction": round(direction, 2),
        }))
        return True

    def place_ball(self, x: float, y: float) -> None:
        """Put the ball at rest at (x, y), taking it from a holder."""
        self.holder = -1
        self.bx, self.by, self.bvx, self.bvy = float(x), float(y), 0.0, 0.0
        self.last_kicker = -1
        self._moving = False
        self._inside = abs(x) <= self.hl and abs(y) <= self.hw
        self._area = self._area_of(x, y)

    def place_robot(self, i: int, x: float, y: float, theta: float) -> None:
        self.x[i], self.y[i], self.th[i] = float(x), float(y), float(theta)
        self.vx[i] = self.vy[i] = self.w[i] = 0.0

    # --- stepping --------------------------------------------------------------------------------------

    def step(self) -> list[Event]:
        """Advance one frame; returns the events of commands since the last step and of this frame."""
        events = self.events
        self.events = []
        for _ in range(self.substeps):
            self._substep(events)
        self.frame += 1
        return events

    def _substep(self, events: list[Event]) -> None:
        dt = self.dt
        rc = self.config.robot
        dv = rc.accel * dt
        dw = rc.turn_accel * dt
        xs, ys, ths, vxs, vys, ws = self.x, self.y, self.th, self.vx, self.vy, self.w
        cos, sin, hypot = math.cos, math.sin, math.hypot
        lim_x, lim_y = self.hl + self.border, self.hw + self.border
        n = len(xs)
        for i in range(n):
            th = ths[i]
            c, s = cos(th), sin(th)
            f, left = self.cmd_f[i], self.cmd_l[i]
            ex = c * f - s * left - vxs[i]
            ey = s * f + c * left - vys[i]
            e = hypot(ex, ey)
            if e > dv:
                ex, ey = ex * dv / e, ey * dv / e
            vx = vxs[i] + ex
            vy = vys[i] + ey
            ew = self.cmd_w[i] - ws[i]
            w = ws[i] + (ew if -dw <= ew <= dw else (dw if ew > 0 else -dw))
            vxs[i], vys[i], ws[i] = vx, vy, w
            x = xs[i] + vx * dt
            y = ys[i] + vy * dt
            xs[i] = x if -lim_x <= x <= lim_x else (lim_x if x > 0 else -lim_x)
            ys[i] = y if -lim_y <= y <= lim_y else (lim_y if y > 0 else -lim_y)
            th += w * dt
            ths[i] = th - 6.283185307179586 if th > math.pi else (th + 6.283185307179586 if th < -math.pi else th)

        rr = 2.0 * self.robot_r
        for i in range(n - 1):
            for j in range(i + 1, n):
                dx, dy = xs[j] - xs[i], ys[j] - ys[i]
                d2 = dx * dx + dy * dy
                if d2 < rr * rr:
                    d = math.sqrt(d2) or 1e-9
                    push = 0.5 * (rr - d) / d
                    xs[i] -= dx * push
                    ys[i] -= dy * push
                    xs[j] += dx * push
                    ys[j] += dy * push

        if self.holder >= 0:
            self.hold_t += dt
            self._place_held()
            if self.hold_t >= self._hold_limit:
                self._drop("hold_limit", events)
        else:
            self._roll(events, dt)
            self._bounce(events)
        self.t += dt
        self._check_lines(events)

    def _roll(self, events: list[Event], dt: float) -> None:
        vx, vy = self.bvx, self.bvy
        if vx == 0.0 and vy == 0.0:
            return
        speed = math.hypot(vx, vy)
        slow = speed - self._dec * dt
        if slow <= 0.0:
            self.bx += vx * (speed / self._dec) * 0.5
            self.by += vy * (speed / self._dec) * 0.5
            self.bvx = self.bvy = 0.0
            if self._moving:
                self._moving = False
                events.append(Event(self.t + dt, "stop", (), {"at": [round(self.bx, 1), round(self.by, 1)]}))
            return
        k = slow / speed
        self.bx += 0.5 * (vx + vx * k) * dt
        self.by += 0.5 * (vy + vy * k) * dt
        self.bvx, self.bvy = vx * k, vy * k
        self._moving = True
        lim_x, lim_y = self.hl + self.border, self.hw + self.border
        if not -lim_x <= self.bx <= lim_x:  # the barrier around the carpet
            self.bx = lim_x if self.bx > 0 else -lim_x
            self.bvx = -0.3 * self.bvx
        if not -lim_y <= self.by <= lim_y:
            self.by = lim_y if self.by > 0 else -lim_y
            self.bvy = -0.3 * self.bvy

    def _bounce(self, events: list[Event]) -> None:
        """Ball against robot boxes: push out, reflect the approach speed, record first contacts as touches."""
        bx, by, r = self.bx, self.by, self.ball_r
        hl_, hw_ = self.half_l, self.half_w
        reach = hl_ + r
        for i in range(len(self.x)):
            dx, dy = bx - self.x[i], by - self.y[i]
            if dx > reach + hw_ or dx < -reach - hw_ or dy > reach + hw_ or dy < -reach - hw_:
                self.contact[i] = False
                continue
            c, s = math.cos(self.th[i]), math.sin(self.th[i])
            lx, ly = c * dx + s * dy, -s * dx + c * dy
            qx = lx if -hl_ <= lx <= hl_ else (hl_ if lx > 0 else -hl_)
            qy = ly if -hw_ <= ly <= hw_ else (hw_ if ly > 0 else -hw_)
            ox, oy = lx - qx, ly - qy
            d2 = ox * ox + oy * oy
            if d2 >= r * r:
                self.contact[i] = False
                continue
            if d2 > 1e-12:
                d = math.sqrt(d2)
                nlx, nly = ox / d, oy / d
            else:  # centre inside the box: out through the nearest side
                d = 0.0
                if hl_ - abs(lx) < hw_ - abs(ly):
                    nlx, nly = (1.0 if lx >= 0 else -1.0), 0.0
                else:
                    nlx, nly = 0.0, (1.0 if ly >= 0 else -1.0)
                qx, qy = (hl_ * nlx if nlx else lx), (hw_ * nly if nly else ly)
            nx, ny = c * nlx - s * nly, s * nlx + c * nly
            # move the ball out of the body
            px = self.x[i] + c * qx - s * qy + nx * r
            py = self.y[i] + s * qx + c * qy + ny * r
            bx, by = px, py
            rvx, rvy = self.bvx - self.vx[i], self.bvy - self.vy[i]
            vn = rvx * nx + rvy * ny
            if vn < 0.0:
                e = 1.0 + self._restitution
                self.bvx -= e * vn * nx
                self.bvy -= e * vn * ny
                self._moving = True
            if not self.contact[i]:
                self.contact[i] = True
                if not (i == self.last_kicker and self.t - self.last_kick_t < self._kicker_grace):
                    events.append(Event(self.t, "touch", (self.ids[i],), {
                        "at": [round(bx, 1), round(by, 1)],
                        "ball_speed": round(math.hypot(self.bvx, self.bvy), 1)}))
        self.bx, self.by = bx, by

    def _place_held(self) -> None:
        i = self.holder
        off = self.half_l + self.ball_r
        self.bx = self.x[i] + off * math.cos(self.th[i])
        self.by = self.y[i] + off * math.sin(self.th[i])

    def _drop(self, why: str, events: list[Event] | None = None) -> None:
        i = self.holder
        self.holder = -1
        self.bvx, self.bvy = self.vx[i], self.vy[i]
        self._moving = self.bvx != 0.0 or self.bvy != 0.0
        (self.events if events is None else events).append(Event(self.t, "release", (self.ids[i],), {"why": why}))

    def _area_of(self, x: float, y: float) -> int:
        if abs(y) <= self.pen_hw:
            if x >= self.pen_x and x <= self.hl:
                return 1
            if x <= -self.pen_x and x >= -self.hl:
                return -1
        return 0

    def _check_lines(self, events: list[Event]) -> None:
        x, y = self.bx, self.by
        inside = -self.hl <= x <= self.hl and -self.hw <= y <= self.hw
        if inside != self._inside:
            self._inside = inside
            if not inside:
                if abs(x) > self.hl and abs(y) <= self.goal_hw:
                    events.append(Event(self.t, "goal", (), {"goal": "opponent" if x > 0 else "own"}))
                if abs(x) > self.hl:
                    line = "end_opponent" if x > 0 else "end_own"
                else:
                    line = "side_left" if y > 0 else "side_right"
                events.append(Event(self.t, "out", (), {"line": line, "at": [round(x, 1), round(y, 1)]}))
        area = self._area_of(x, y) if inside else 0
        if area != self._area:
            if area:
                events.append(Event(self.t, "penalty_area", (), {"area": "opponent" if area > 0 else "own"}))
            self._area = area

    # --- views ----------------------------------------------------------------------------------------

    def index(self, robot_id: str) -> int:
        return self.ids.index(robot_id)

    def ball_speed(self) -> float:
        return math.hypot(self.bvx, self.bvy)

    def snapshot(self) -> dict[str, Any]:
        """The state as plain data (for pictures, replays and logs)."""
        return {
            "t": round(self.t, 4),
            "ball": [round(self.bx, 1), round(self.by, 1)],
            "holder": self.ids[self.holder] if self.holder >= 0 else None,
            "robots": [
                {"id": self.ids[i], "team": self.team[i], "x": round(self.x[i], 1), "y": round(self.y[i], 1),
                 "theta": round(self.th[i], 4)}
                for i in range(len(self.x))
            ],
        }
