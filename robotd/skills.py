"""The skill layer: a case's actions (and the implicit behaviours' moves) turned into walk and kick commands,
using only what the robot believes (its noisy pose and ball estimate).

Close-range ball handling works from the ball's position relative to the robot, which localisation errors do
not affect; positioning and aiming work in field coordinates through the believed pose, so localisation
errors make robots slow to reach their positions and kicks miss their targets, as on real robots.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from casecoord.cases.play import lane_clearance
from casecoord.config.field import FieldConfig
from casecoord.config.retrieval import RetrievalConfig
from casecoord.domain.ballmodel import BallModel, relative, rotate, to_frame
from casecoord.domain.motion import round_behind, walk_to, wrap
from casecoord.domain.percepts import Command, Perception

XY = tuple[float, float]


@dataclass(slots=True)
class Act:
    """One frame's output of a skill."""

    forward: float = 0.0
    left: float = 0.0
    turn: float = 0.0
    action: str = "none"
    kick: str | None = None
    target: XY | None = None  # robot frame

    def command(self, robot: str, frame: int) -> Command:
        return Command(robot, frame, self.forward, self.left, self.turn, self.action, self.kick, self.target)


IDLE = Act()


class Body:
    """The robot as it believes itself to be, updated from each perception."""

    def __init__(self, config: FieldConfig) -> None:
        self.config = config
        rc, g = config.robot, config.grab
        self.speed = rc.max_forward
        self.turn = rc.max_turn
        self.chest = rc.length / 2
        self.half_length, self.half_width = config.field.half_length, config.field.half_width  # read once (properties)
        self.reach = g.reach
        self.grab_half = g.half_width
        self.t = 0.0
        self.x = self.y = self.theta = 0.0
        self.ball: XY | None = None
        self.ball_age = math.inf
        self.ball_seen = False
        self.holding = False
        self.hold_since = -1.0
        self.opponents: tuple[XY, ...] = ()
        self.odo = (0.0, 0.0, 0.0)  # the odometry pose (the believed pose when the body has no odometry)
        self.ball_model = BallModel(0.5)

    def update(self, p: Perception) -> None:
        self.t, self.x, self.y, self.theta = p.t, p.x, p.y, p.theta
        self.ball, self.ball_age, self.ball_seen = p.ball, p.ball_age, p.ball_seen
        if p.holding and not self.holding:
            self.hold_since = p.t
        self.holding = p.holding
        self.opponents = p.opponents
        self.odo = self.ball_model.observe(p)

    @property
    def ball_v(self) -> XY:
        """The ball's velocity in field axes, from the odometry-frame track (localisation cannot move it)."""
        return self.field_vector(*self.ball_model.velocity())

    @property
    def ball_odo(self) -> XY | None:
        """The latest sighting in the odometry frame."""
        return self.ball_model.last

    @property
    def ball_mean_odo(self) -> XY | None:
        """The sightings of the last half second averaged, in the odometry frame (None: too few)."""
        return self.ball_model.mean()

    def odo_point(self, gx: float, gy: float) -> XY:
        """A field point (as the robot believes it) in the odometry frame."""
        return to_frame(self.odo, *self.rel(gx, gy))

    def field_point(self, ox: float, oy: float) -> XY:
        """An odometry-frame point as a field point (through the believed pose)."""
        return to_frame((self.x, self.y, self.theta), *relative(self.odo, ox, oy))

    def field_vector(self, ox: float, oy: float) -> XY:
        """An odometry-frame displacement in field axes."""
        return rotate(ox, oy, self.theta - self.odo[2])

    @property
    def ball_speed(self) -> float:
        return math.hypot(*self.ball_v)

    @property
    def hold_time(self) -> float:
        return self.t - self.hold_since if self.holding else 0.0

    def rel(self, gx: float, gy: float) -> XY:
        """A field point in the robot's frame (through the believed pose)."""
        dx, dy = gx - self.x, gy - self.y
        c, s = math.cos(self.theta), math.sin(self.theta)
        return (c * dx + s * dy, -s * dx + c * dy)

    def bearing(self, gx: float, gy: float) -> float:
        lx, ly = self.rel(gx, gy)
        return math.atan2(ly, lx)

    def distance(self, gx: float, gy: float) -> float:
        return math.hypot(gx - self.x, gy - self.y)

    def face(self, gx: float, gy: float, deadband: float, limit: float | None = None) -> Act:
        """Turn on the spot towards a field point; stand still once within ``deadband`` (rad) of it."""
        err = self.bearing(gx, gy)
        if abs(err) <= deadband:
            return Act()
        limit = self.turn if limit is None else limit
        return Act(0.0, 0.0, max(-limit, min(limit, 2.0 * err)))

    def go(self, tx: float, ty: float, ttheta: float | None, speed: float | None = None) -> Act:
        f, left, turn = walk_to(self.x, self.y, self.theta, tx, ty, ttheta, speed=speed or self.speed,
                                turn=self.turn)
        return Act(f, left, turn)

    def at(self, tx: float, ty: float, ttheta: float | None, tol: float, tol_theta: float) -> bool:
        if self.distance(tx, ty) > tol:
            return False
        return ttheta is None or abs(wrap(ttheta - self.theta)) <= tol_theta


def _around_ball(body: Body, tx: float, ty: float, clearance: float = 300.0) -> XY | None:
    """A waypoint beside the ball when the straight walk to (tx, ty) would run into it (None: walk straight)."""
    if body.ball is None or body.ball_age > 2.0:
        return None
    bx, by = body.ball
    dx, dy = tx - body.x, ty - body.y
    length2 = dx * dx + dy * dy
    if length2 < 1.0:
        return None
    u = ((bx - body.x) * dx + (by - body.y) * dy) / length2
    clearance = min(clearance, math.hypot(tx - bx, ty - by) - 20.0)  # a target next to the ball allows less
    if not 0.0 < u < 1.0 or clearance < 140.0:
        return None  # the ball is not in the way, or the target touches it
    px, py = body.x + u * dx, body.y + u * dy
    off = math.hypot(px - bx, py - by)
    if off >= clearance:
        return None
    length = math.sqrt(length2)
    nx, ny = -dy / length, dx / length
    side = 1.0 if (body.x - bx) * nx + (body.y - by) * ny >= 0 else -1.0
    return (bx + side * nx * (clearance + 80), by + side * ny * (clearance + 80))


class Skill:
    """An action in progress: :meth:`step` gives this frame's act; ``status`` becomes done or failed."""

    status = "running"
    reason = ""

    def step(self, body: Body) -> Act:  # pragma: no cover - interface
        raise NotImplementedError

    def remaining(self, body: Body) -> float | None:
        """How far (mm, as the robot believes) it still is from what it works towards; None: not a distance."""
        return None

    def fail(self, reason: str) -> Act:
        self.status, self.reason = "failed", reason
        return IDLE

    def finish(self) -> Act:
        self.status = "done"
        return IDLE


def pass_coming(body: Body, spot: XY, lane: float = 700.0) -> bool:
    """The ball rolls towards ``spot``: ahead of it, its path passes within ``lane`` of the spot."""
    if body.ball is None:
        return False
    vx, vy = body.ball_v
    speed = math.hypot(vx, vy)
    if speed < 400:
        return False
    vx, vy = vx / speed, vy / speed
    sx, sy = spot[0] - body.ball[0], spot[1] - body.ball[1]
    return sx * vx + sy * vy > 0 and abs(sx * vy - sy * vx) < lane


class GoTo(Skill):
    """Walk to a spot; with ``watch`` (the spot of the receive that follows), also notice a pass already on its
    way there (``pass_seen``)."""

    def __init__(self, x: float, y: float, theta: float | None, tol: float = 150.0, tol_theta: float = 0.4,
                 watch: XY | None = None) -> None:
        self.x, self.y, self.theta, self.tol, self.tol_theta = x, y, theta, tol, tol_theta
        self.watch = watch
        self.pass_seen = False

    def remaining(self, body: Body) -> float | None:
        return body.distance(self.x, self.y)

    def step(self, body: Body) -> Act:
        if self.watch is not None and not self.pass_seen:
            self.pass_seen = pass_coming(body, self.watch) or pass_coming(body, (body.x, body.y))
            if self.pass_seen:  # the pass is on its way (to the spot, or led to the robot): receive it now
                return self.finish()
        theta = self.theta
        if theta is None and body.ball is not None:
            theta = math.atan2(body.ball[1] - self.y, body.ball[0] - self.x)
        if body.at(self.x, self.y, theta, self.tol, self.tol_theta):
            return self.finish()
        detour = _around_ball(body, self.x, self.y)
        if detour is not None:
            return body.go(detour[0], detour[1], None)
        return body.go(self.x, self.y, theta)


class Hold(Skill):
    """Stay at a spot facing a point (waiting at the initial position)."""

    def __init__(self, x: float, y: float, theta: float) -> None:
        self.x, self.y, self.theta = x, y, theta

    def step(self, body: Body) -> Act:
        if body.at(self.x, self.y, self.theta, 60.0, 0.15):
            return IDLE
        return body.go(self.x, self.y, self.theta, speed=120.0)


PRESSURE = 900.0  # mm: an opponent this close to the ball puts the robot under pressure (GetBall)
TRAP_TURN = 1.75  # rad: under pressure, a robot this far round from behind the ball traps it and turns with it


class GetBall(Skill):
    """Walk round behind the ball, facing ``aim``, and take hold of it; with ``aim`` None, walk straight at
    it and trap it from wherever the robot comes (turning with the ball is for the next action).

    Under pressure (an opponent within ``PRESSURE`` of the ball) a robot that comes at the ball from no more
    than ``TRAP_TURN`` off the aim traps it at once and turns with it in the next action, as a player does with
    a defender closing in; walking round the ball would hand it over. ``trapped`` says it did."""

    def __init__(self, aim: XY | None, search_after: float = 1.5) -> None:
        self.aim = aim
        self.search_after = search_after
        self.trapped = False

    def remaining(self, body: Body) -> float | None:
        return body.distance(*body.ball) if body.ball is not None and body.ball_age < 1.0 else None

    def step(self, body: Body) -> Act:
        if body.holding:
            return self.finish()
        if body.ball is None or body.ball_age > self.search_after:
            return Act(0.0, 0.0, 1.2)  # look for it
        bx, by = body.ball
        # out of play: past the carpet's edge for a second, further than localisation drift usually puts it
        if abs(bx) > body.half_length + 450 or abs(by) > body.half_width + 450:
            self.out_frames = getattr(self, "out_frames", 0) + 1
            if self.out_frames > 30:
                return self.fail("the ball is out of play")
        else:
            self.out_frames = 0
        lx, ly = body.rel(bx, by)
        if self.aim is not None and self._pressed(body, bx, by):
            self.trapped = True
        if self.aim is None or self.trapped:  # trap: face the ball and walk onto it
            if body.chest - 10 <= lx <= body.chest + body.reach - 15 and abs(ly) <= body.grab_half - 15:
                return Act(action="grab")
            bearing = math.atan2(ly, lx)
            if abs(bearing) > 0.35 or math.hypot(lx, ly) > body.chest + 250:
                spot = body.chest + 40.0
                aim = math.atan2(by - body.y, bx - body.x)
                return body.go(bx - spot * math.cos(aim), by - spot * math.sin(aim), aim)
            return Act(100.0, max(-60.0, min(60.0, 1.5 * ly)), max(-0.8, min(0.8, 2.0 * bearing)))
        aim = math.atan2(self.aim[1] - by, self.aim[0] - bx)
        facing = abs(wrap(aim - body.theta))
        if body.chest - 10 <= lx <= body.chest + body.reach - 15 and abs(ly) <= body.grab_half - 15 and facing < 0.6:
            return Act(action="grab")
        off = body.chest + 60.0
        detour = round_behind(body.x, body.y, bx, by, aim, off)
        if detour is not None:
            return body.go(detour[0], detour[1], aim)
        if math.hypot(lx - off, ly) < 90 and facing < 0.4:  # lined up: creep onto the ball
            return Act(90.0, max(-60.0, min(60.0, 1.5 * ly)), max(-0.6, min(0.6, 2.0 * wrap(aim - body.theta))))
        return body.go(bx - off * math.cos(aim), by - off * math.sin(aim), aim)

    def _pressed(self, body: Body, bx: float, by: float) -> bool:
        """An opponent is close to the ball and the robot comes at it from near enough behind to turn with it."""
        if not any(math.hypot(ox - bx, oy - by) < PRESSURE for ox, oy in body.opponents) or self.aim is None:
            return False
        aim = math.atan2(self.aim[1] - by, self.aim[0] - bx)
        approach = math.atan2(by - body.y, bx - body.x)
        return abs(wrap(approach - aim)) <= TRAP_TURN


class KickBall(Skill):
    """Holding the ball: turn towards ``target`` (when given) and kick it."""

    def __init__(self, kind: str, target: XY | None = None, lane_check: RetrievalConfig | None = None,
                 heading: float | None = None) -> None:
        self.kind, self.target, self.lane = kind, target, lane_check
        self.kicked = False
        self.heading = heading  # forward/side kicks: the heading to kick along (None: as the robot stands)
        self.fetch: GetBall | None = None

    def remaining(self, body: Body) -> float | None:
        return self.fetch.remaining(body) if self.fetch is not None else None

    def step(self, body: Body) -> Act:
        if self.kicked:
            return self.finish() if not body.holding else Act()
        if not body.holding:
            # the ball slipped (the holding limit, a bump): take it again if it is close, else it is lost
            if body.ball is None or body.ball_age > 1.0 or body.distance(*body.ball) > 700:
                return self.fail("possession lost")
            aim = self.target
            if aim is None:
                h = self.heading if self.heading is not None else body.theta
                aim = (body.ball[0] + 1000 * math.cos(h), body.ball[1] + 1000 * math.sin(h))
            self.fetch = self.fetch or GetBall(aim)
            return self.fetch.step(body)
        self.fetch = None
        if self.target is None:
            if self.heading is not None and body.hold_time < 2.3:
                err = wrap(self.heading - body.theta)
                if abs(err) > 0.12:
                    return Act(0.0, 0.0, max(-body.turn, min(body.turn, 3.0 * err)))
            self.kicked = True
            return Act(action="kick", kick=self.kind)
        err = body.bearing(*self.target)
        if abs(err) > 0.1 and body.hold_time < 2.3:
            return Act(0.0, 0.0, max(-body.turn, min(body.turn, 3.0 * err)))
        if self.lane is not None:
            for opp in body.opponents:
                c = lane_clearance((body.x, body.y), self.target, opp, self.lane.lane_half_width,
                                   self.lane.lane_widening, self.lane.keeper(self.kind))
                if c is not None and c < 0:
                    return self.fail("an opponent is in the lane")
        self.kicked = True
        return Act(action="kick", kick=self.kind, target=body.rel(*self.target))


class Receive(Skill):
    """Wait at the spot facing the ball, intercept it as it comes, and take hold of it."""

    def __init__(self, spot: XY, aim: XY, passed: bool = False, origin: XY | None = None) -> None:
        self.spot, self.aim, self.origin = spot, aim, origin
        self.fetch = GetBall(None)  # trap it; the next action turns with the ball
        self.ball0: XY | None = None  # where the ball lay, and the spot, when the wait began (odometry frame)
        self.spot0: XY = spot
        self.settled = False
        self.passed = passed  # the pass is on its way (or has arrived): before that, wait at the spot

    def _arrived(self, bx: float, by: float) -> bool:
        """The ball lies near the spot, clearly away from where the pass is kicked from: the pass came
        unseen (the robot was walking into position facing elsewhere)."""
        if self.origin is None:
            return False
        near = math.hypot(bx - self.spot[0], by - self.spot[1])
        return near < 1000 and near < math.hypot(bx - self.origin[0], by - self.origin[1]) - 500

    def remaining(self, body: Body) -> float | None:
        if self.passed:
            return self.fetch.remaining(body)
        return body.distance(*self.spot)

    def step(self, body: Body) -> Act:
        if body.holding:
            return self.finish()
        if body.ball is None or body.ball_age > 1.5:  # not seen lately: at the spot, look where it comes from
            if body.distance(*self.spot) > 150:
                return body.go(*self.spot, None)
            act = body.face(*(self.origin or (0.0, 0.0)), 0.3)
            return act if act.turn else Act(0.0, 0.0, 1.0)  # facing the passer and still unseen: scan
        bx, by = body.ball
        dist = body.distance(bx, by)
        vx, vy = body.ball_v
        speed = math.hypot(vx, vy)
        if not self.passed:
            # the pass is on: the ball rolls towards the spot, or it came clearly closer to it or moved away from
            # where it lay (judged on the averaged estimate, which noise alone does not move that far)
            mean = body.ball_mean_odo  # odometry frame: re-localising does not move the ball there
            if mean is not None:
                if self.ball0 is None:
                    self.ball0, self.spot0 = mean, body.odo_point(*self.spot)
                sx, sy = self.spot0
                d0 = math.hypot(self.ball0[0] - sx, self.ball0[1] - sy)
                d = math.hypot(mean[0] - sx, mean[1] - sy)
                moved = math.hypot(mean[0] - self.ball0[0], mean[1] - self.ball0[1])
                self.passed = pass_coming(body, self.spot) or d < d0 - 400 or moved > 600 or self._arrived(bx, by)
            if not self.passed:
                # at the spot, stand and face the ball: following a drifting belief would only walk it away
                self.settled = self.settled or body.distance(*self.spot) < 150
                if self.settled:
                    return body.face(bx, by, 0.15)
                return body.go(self.spot[0], self.spot[1], math.atan2(by - self.spot[1], bx - self.spot[0]))
        if speed > 400 and (body.x - bx) * vx + (body.y - by) * vy > 0 and dist > 500:
            ux, uy = vx / speed, vy / speed
            along = (body.x - bx) * ux + (body.y - by) * uy
            px, py = bx + ux * along, by + uy * along  # where its path passes closest
            return body.go(px, py, math.atan2(-uy, -ux))
        if dist < 1300 or (speed < 250 and dist < 2600):
            act = self.fetch.step(body)
            if self.fetch.status == "done":
                return self.finish()
            return act
        return body.go(self.spot[0], self.spot[1], math.atan2(by - self.spot[1], bx - self.spot[0]))


class Dribble(Skill):
    """Carry the ball to ``target``: walk with it held (up to the holding limit), push it on, pick it up."""

    def __init__(self, target: XY) -> None:
        self.target = target
        self.fetch: GetBall | None = None

    def remaining(self, body: Body) -> float | None:
        if body.holding or body.ball is None or body.ball_age > 1.0:
            return body.distance(*self.target)
        bx, by = body.ball
        return body.distance(bx, by) + math.hypot(self.target[0] - bx, self.target[1] - by)

    def step(self, body: Body) -> Act:
        tx, ty = self.target
        if body.holding:
            self.fetch = None
            if body.distance(tx, ty) < 180:
                return self.finish()
            if body.hold_time > 2.2:
                err = body.bearing(tx, ty)
                if abs(err) > 0.15:
                    return Act(0.0, 0.0, max(-body.turn, min(body.turn, 3.0 * err)))
                return Act(action="kick", kick="dribble")
            act = body.go(tx, ty, None, speed=200.0)
            act.left = 0.0
            return act
        if body.ball is not None and math.hypot(body.ball[0] - tx, body.ball[1] - ty) < 150:
            return self.finish()
        self.fetch = self.fetch or GetBall(self.target)
        return self.fetch.step(body)


class Wait(Skill):
    def __init__(self, seconds: float | None, until_moving: bool, start: float, ball: XY | None) -> None:
        self.until = start + seconds if seconds is not None else None
        self.moving = until_moving
        self.ball0 = ball

    def step(self, body: Body) -> Act:
        if self.until is not None:
            return self.finish() if body.t >= self.until else IDLE
        if body.ball_speed > 300:
            return self.finish()
        if self.ball0 is not None and body.ball is not None:
            if math.hypot(body.ball[0] - self.ball0[0], body.ball[1] - self.ball0[1]) > 300:
                return self.finish()
        elif self.ball0 is None:
            self.ball0 = body.ball
        return IDLE
