"""Walking controllers shared by the robots' skills and the simulator's scripted players (pure functions)."""

from __future__ import annotations

import math

TAU = 2.0 * math.pi


def wrap(angle: float) -> float:
    """An angle in radians wrapped to [-pi, pi)."""
    return (angle + math.pi) % TAU - math.pi


def walk_to(
    x: float, y: float, theta: float, tx: float, ty: float, ttheta: float | None = None,
    speed: float = 250.0, turn: float = 1.5, near: float = 450.0,
) -> tuple[float, float, float]:
    """A walk command (forward, left, turn) in the robot's frame that brings a robot at (x, y, theta) to
    (tx, ty), facing ``ttheta`` on arrival (None: keep facing the direction of travel).

    Far away it turns towards the target and walks forward; within ``near`` it walks omnidirectionally
    while turning to the final heading, so it arrives without circling.
    """
    dx, dy = tx - x, ty - y
    dist = math.hypot(dx, dy)
    c, s = math.cos(theta), math.sin(theta)
    fx, fy = c * dx + s * dy, -s * dx + c * dy  # the target in the robot's frame
    if dist > near:
        bearing = math.atan2(fy, fx)
        ahead = max(0.0, 1.0 - abs(bearing) / 1.2)  # turn on the spot first when it points away
        return (speed * ahead, 0.3 * speed * math.sin(bearing), max(-turn, min(turn, 2.5 * bearing)))
    face = wrap(ttheta - theta) if ttheta is not None else (math.atan2(fy, fx) if dist > 50 else 0.0)
    gain = 2.0
    return (max(-speed, min(speed, gain * fx)), max(-speed, min(speed, gain * fy)),
            max(-turn, min(turn, 2.5 * face)))


def round_behind(x: float, y: float, bx: float, by: float, heading: float, off: float) -> tuple[float, float] | None:
    """For a robot at (x, y) that should end ``off`` behind the ball at (bx, by) seen along ``heading``: while
    it is not behind the ball yet, a waypoint that takes it round the ball at a distance, never through it
    (first aside, then back past the ball, with no threshold to flip across); None once it is behind."""
    ux, uy = math.cos(heading), math.sin(heading)
    rx, ry = x - bx, y - by
    along, across = rx * ux + ry * uy, -rx * uy + ry * ux
    if along <= -off + 40:
        return None
    side = 1.0 if across >= 0 else -1.0
    a, b = (along, side * 420.0) if abs(across) < 300 else (-(off + 150.0), side * 380.0)
    return (bx + a * ux - b * uy, by + a * uy + b * ux)
