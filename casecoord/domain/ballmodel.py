"""The ball as one robot tracks it: recent sightings in the robot's odometry frame, their mean and their
least-squares velocity, kept up to date in O(1) per sighting.

Localisation corrects the believed pose by jumps and drifts, and every field-frame ball estimate moves with it
(a robot re-localising by a metre would see the ball "roll" a metre). Odometry only integrates the robot's own
steps, so a ball at rest stays at rest in its frame: the ball's motion is judged there, and turned into field
directions through the current belief only when needed. Used by the robots' skill layer and the coordinator.
"""

from __future__ import annotations

import math
from collections import deque

from casecoord.domain.percepts import Perception

XY = tuple[float, float]
Pose = tuple[float, float, float]


def to_frame(pose: Pose, lx: float, ly: float) -> XY:
    """A point given relative to ``pose`` (ahead, left) in the frame ``pose`` is expressed in."""
    c, s = math.cos(pose[2]), math.sin(pose[2])
    return (pose[0] + c * lx - s * ly, pose[1] + s * lx + c * ly)


def relative(pose: Pose, x: float, y: float) -> XY:
    """A point of ``pose``'s frame relative to ``pose`` (ahead, left)."""
    dx, dy = x - pose[0], y - pose[1]
    c, s = math.cos(pose[2]), math.sin(pose[2])
    return (c * dx + s * dy, -s * dx + c * dy)


def rotate(vx: float, vy: float, angle: float) -> XY:
    c, s = math.cos(angle), math.sin(angle)
    return (c * vx - s * vy, s * vx + c * vy)


class BallModel:
    """Sightings of the last ``window`` seconds, in the odometry frame."""

    JUMP = 600.0  # mm: more than sighting noise, at any range
    MAX_SPEED = 4500.0  # mm/s: faster than any kick

    def __init__(self, window: float = 0.5, min_samples: int = 6) -> None:
        self.window = window
        self.min_samples = min_samples
        self.samples: deque[tuple[float, float, float]] = deque()
        self.last: XY | None = None  # the latest sighting (odometry frame)
        self._t0 = 0.0
        self._sums = [0.0] * 6  # t, x, y, t*t, t*x, t*y (t relative to _t0)

    def clear(self) -> None:
        self.samples.clear()
        self._sums = [0.0] * 6

    def _add(self, t: float, x: float, y: float, sign: float) -> None:
        r = t - self._t0
        s = self._sums
        s[0] += sign * r
        s[1] += sign * x
        s[2] += sign * y
        s[3] += sign * r * r
        s[4] += sign * r * x
        s[5] += sign * r * y

    def add(self, t: float, x: float, y: float) -> None:
        """A sighting at ``(x, y)`` of the odometry frame. One further from the last than a kicked ball goes
        starts the track again (the ball was put back on the field, or picked up)."""
        samples = self.samples
        if samples:
            lt, lx, ly = samples[-1]
            if math.hypot(x - lx, y - ly) > self.JUMP + self.MAX_SPEED * (t - lt):
                self.clear()
        if not samples or t - self._t0 > 60.0:  # rebase, so that the sums stay small
            self._t0 = t
            self._sums = [0.0] * 6
            for sample in samples:
                self._add(*sample, 1.0)
        samples.append((t, x, y))
        self.last = (x, y)
        s, r = self._sums, t - self._t0  # _add(t, x, y, 1.0), inlined: this runs every frame the ball is seen
        s[0] += r
        s[1] += x
        s[2] += y
        s[3] += r * r
        s[4] += r * x
        s[5] += r * y
        cutoff = t - self.window
        while samples[0][0] < cutoff:
            self._add(*samples.popleft(), -1.0)

    def observe(self, p: Perception) -> Pose:
        """Take one frame's perception: its sighting, if the ball was seen; forget the track once the ball has
        been out of sight for half a second. Returns the odometry pose (the believed pose without odometry)."""
        odo = p.odometry or (p.x, p.y, p.theta)
        if p.ball_seen and p.ball is not None:  # the sighting relative to the robot, then into the odometry frame
            dx, dy = p.ball[0] - p.x, p.ball[1] - p.y
            c, s = math.cos(p.theta), math.sin(p.theta)
            lx, ly = c * dx + s * dy, -s * dx + c * dy
            c, s = math.cos(odo[2]), math.sin(odo[2])
            self.add(p.t, odo[0] + c * lx - s * ly, odo[1] + s * lx + c * ly)
        elif p.ball_age > 0.5:
            self.clear()
        return odo

    def mean(self) -> XY | None:
        """The recent sightings averaged (steadier than one; lags a rolling ball by half the window)."""
        n = len(self.samples)
        if n < self.min_samples:
            return None
        return (self._sums[1] / n, self._sums[2] / n)

    def velocity(self) -> XY:
        """Least-squares velocity (mm/s, odometry frame); zero until there are enough sightings."""
        n = len(self.samples)
        if n < self.min_samples:
            return (0.0, 0.0)
        st, sx, sy, stt, stx, sty = self._sums
        var = n * stt - st * st
        if var <= 1e-9:
            return (0.0, 0.0)
        return ((n * stx - st * sx) / var, (n * sty - st * sy) / var)
