"""Foxglove messages of a scene (sans-IO): what a :class:`lab.watch.scene.Snapshot` looks like in Foxglove's 3D panel,
and what a team's transitions, aborts and case executions look like in its Log panel.

Everything is in Foxglove's well-known schemas (``foxglove.messages``, protobuf): one ``SceneUpdate`` per
snapshot with an entity per robot (a body turned to its heading, an arrow, a label ``1 · tm1 · EXECUTE``), the
ball and its trail, the running case (its lanes as arrows coloured by kind, the adapted targets) and a line of
text (the clock and the counts). The field's lines are static: :func:`field_update` makes them once, as one
entity that lives forever. Positions are in metres on the frame ``field`` (x along the length, we attack +x).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from typing import TYPE_CHECKING, Any

import foxglove.messages as fm

from casecoord.config.field import FieldGeometry
from lab.watch.render import BALL, OPPONENT, STYLE, TEAM

if TYPE_CHECKING:
    from lab.watch.scene import Snapshot

FRAME = "field"
WORLD = "world"
MM = 0.001
LANE_COLOURS = {kind: STYLE[kind][0] for kind in ("pass", "shoot", "kick", "dribble")} | {"go_to": STYLE["go_to"][0]}
SIDE_COLOURS = {"own": TEAM, "opponent": OPPONENT}
BODY = (0.30, 0.18, 0.20)  # metres: length, width, height of a robot's body
FOREVER = fm.Duration(0)


def colour(hex_rgb: str, alpha: float = 1.0) -> fm.Color:
    """A Foxglove colour from ``#rrggbb``."""
    h = hex_rgb.lstrip("#")
    r, g, b = (int(h[i:i + 2], 16) / 255.0 for i in (0, 2, 4))
    return fm.Color(r=r, g=g, b=b, a=alpha)


def stamp(t: float) -> fm.Timestamp:
    """A Foxglove time stamp of ``t`` seconds (the team's clock)."""
    ns = max(0, round(t * 1e9))
    return fm.Timestamp(ns // 1_000_000_000, ns % 1_000_000_000)


def pose(x_mm: float, y_mm: float, z: float = 0.0, theta: float = 0.0) -> fm.Pose:
    """A pose on the field: millimetres in, metres out; ``theta`` a heading in radians (about z)."""
    return fm.Pose(position=fm.Vector3(x=x_mm * MM, y=y_mm * MM, z=z),
                   orientation=fm.Quaternion(x=0.0, y=0.0, z=math.sin(theta / 2), w=math.cos(theta / 2)))


def _point(x_mm: float, y_mm: float, z: float = 0.0) -> fm.Point3:
    return fm.Point3(x=x_mm * MM, y=y_mm * MM, z=z)


def _geometry(geometry: FieldGeometry | Mapping[str, Any]) -> FieldGeometry:
    return geometry if isinstance(geometry, FieldGeometry) else FieldGeometry.model_validate(dict(geometry))


Segment = tuple[tuple[float, float], tuple[float, float]]


def field_segments(geometry: FieldGeometry | Mapping[str, Any]) -> list[Segment]:
    """The field's white lines as segments in mm: the outline, the halfway line, both penalty areas and the
    centre circle (48 chords), as :func:`lab.watch.render.draw_field` draws them."""
    g = _geometry(geometry)
    hl, hw = g.half_length, g.half_width
    pd, pw = g.penalty_area_depth, g.penalty_area_width / 2

    def loop(pts: list[tuple[float, float]]) -> list[Segment]:
        return [(pts[i], pts[(i + 1) % len(pts)]) for i in range(len(pts))]

    segs = loop([(-hl, -hw), (hl, -hw), (hl, hw), (-hl, hw)])
    segs.append(((0.0, -hw), (0.0, hw)))
    segs += [((-hl, -pw), (-hl + pd, -pw)), ((-hl + pd, -pw), (-hl + pd, pw)), ((-hl + pd, pw), (-hl, pw))]
    segs += [((hl, -pw), (hl - pd, -pw)), ((hl - pd, -pw), (hl - pd, pw)), ((hl - pd, pw), (hl, pw))]
    r = g.centre_circle_diameter / 2
    segs += loop([(r * math.cos(2 * math.pi * k / 48), r * math.sin(2 * math.pi * k / 48)) for k in range(48)])
    return segs


def goal_outlines(geometry: FieldGeometry | Mapping[str, Any]) -> dict[str, list[tuple[float, float]]]:
    """Each goal's outline in mm (ours at -x, theirs at +x), open at the goal line."""
    g = _geometry(geometry)
    hl, gw, gd = g.half_length, g.goal_width / 2, g.goal_depth
    return {"own": [(-hl, -gw), (-hl - gd, -gw), (-hl - gd, gw), (-hl, gw)],
            "opponent": [(hl, -gw), (hl + gd, -gw), (hl + gd, gw), (hl, gw)]}


GOAL_COLOURS = {"own": "#42a5f5", "opponent": "#fdd835"}


def field_entity(geometry: FieldGeometry | Mapping[str, Any], t: float = 0.0) -> fm.SceneEntity:
    """The static field: grass, white lines (one line list), both goals."""
    g = _geometry(geometry)
    margin = 250.0 + g.goal_depth
    points = [p for a, b in field_segments(g) for p in (_point(*a, 0.002), _point(*b, 0.002))]
    lines = [fm.LinePrimitive(type=fm.LinePrimitiveLineType.LineList, pose=pose(0, 0), thickness=0.025,
                              points=points, color=colour("#ffffff"))]
    lines += [fm.LinePrimitive(type=fm.LinePrimitiveLineType.LineStrip, pose=pose(0, 0), thickness=0.04,
                               points=[_point(x, y, 0.003) for x, y in outline], color=colour(GOAL_COLOURS[side]))
              for side, outline in goal_outlines(g).items()]
    grass = fm.CubePrimitive(pose=pose(0, 0, -0.006),
                             size=fm.Vector3(x=(g.length + 2 * margin) * MM, y=(g.width + 2 * margin) * MM, z=0.01),
                             color=colour("#2e7d32"))
    return fm.SceneEntity(timestamp=stamp(t), frame_id=FRAME, id="field", lifetime=FOREVER, lines=lines,
                          cubes=[grass])


def field_update(geometry: FieldGeometry | Mapping[str, Any], t: float = 0.0) -> fm.SceneUpdate:
    return fm.SceneUpdate(entities=[field_entity(geometry, t)])


def frame_transform(t: float = 0.0) -> fm.FrameTransform:
    """``field`` at the origin of ``world`` (a root the 3D panel can follow)."""
    return fm.FrameTransform(timestamp=stamp(t), parent_frame_id=WORLD, child_frame_id=FRAME,
                             translation=fm.Vector3(x=0.0, y=0.0, z=0.0),
                             rotation=fm.Quaternion(x=0.0, y=0.0, z=0.0, w=1.0))


def robot_label(robot: Any) -> str:
    """``1 · tm1 · EXECUTE`` (the role is left out when the robot has none)."""
    return " · ".join(str(p) for p in (robot.id, robot.role, robot.state) if p)


def robot_entity(robot: Any, t: float) -> fm.SceneEntity:
    """A robot: its body turned to its heading, an arrow along the heading, its label above it."""
    c = colour(SIDE_COLOURS.get(robot.side, TEAM))
    length, width, height = BODY
    body = fm.CubePrimitive(pose=pose(robot.x, robot.y, height / 2, robot.theta),
                            size=fm.Vector3(x=length, y=width, z=height), color=c)
    heading = fm.ArrowPrimitive(pose=pose(robot.x, robot.y, height + 0.01, robot.theta), shaft_length=0.18,
                                shaft_diameter=0.03, head_length=0.1, head_diameter=0.09, color=colour("#ffffff"))
    label = fm.TextPrimitive(pose=pose(robot.x, robot.y, height + 0.25), billboard=True, font_size=14.0,
                             scale_invariant=True, color=colour("#ffffff"), text=robot_label(robot))
    return fm.SceneEntity(timestamp=stamp(t), frame_id=FRAME, id=f"robot/{robot.id}", lifetime=FOREVER,
                          cubes=[body], arrows=[heading], texts=[label])


def ball_entity(ball: tuple[float, float], trail: Sequence[tuple[float, float]], t: float, radius_mm: float
                ) -> fm.SceneEntity:
    """The ball (a sphere) and its trail (a line strip through its last positions)."""
    d = 2 * radius_mm * MM
    sphere = fm.SpherePrimitive(pose=pose(ball[0], ball[1], d / 2), size=fm.Vector3(x=d, y=d, z=d),
                                color=colour(BALL))
    lines = []
    if len(trail) >= 2:
        lines.append(fm.LinePrimitive(type=fm.LinePrimitiveLineType.LineStrip, pose=pose(0, 0), thickness=0.02,
                                      points=[_point(x, y, 0.01) for x, y in trail], color=colour(BALL, 0.6)))
    return fm.SceneEntity(timestamp=stamp(t), frame_id=FRAME, id="ball", lifetime=FOREVER, spheres=[sphere],
                          lines=lines)


def lane_arrow(lane: Mapping[str, Any]) -> fm.ArrowPrimitive:
    """A lane of the case (pass, shoot, kick, dribble) as an arrow from its start to its end."""
    (x0, y0), (x1, y1) = lane["from"], lane["to"]
    length = math.hypot(x1 - x0, y1 - y0) * MM
    head = min(0.15, length * 0.5)
    return fm.ArrowPrimitive(pose=pose(x0, y0, 0.03, math.atan2(y1 - y0, x1 - x0)),
                             shaft_length=max(0.0, length - head), shaft_diameter=0.035, head_length=head,
                             head_diameter=0.11, color=colour(LANE_COLOURS.get(lane.get("kind", ""), "#ce93d8")))


def case_entity(execution: Mapping[str, Any], robots: Iterable[Any], t: float,
                label_at: tuple[float, float] = (0.0, 2050.0)) -> fm.SceneEntity:
    """The running case: its lanes, each robot's adapted target (a disc and its heading, a thin line from the
    robot to it) and the case's name at ``label_at`` (mm; above the field's top line)."""
    where = {r.id: r for r in robots}
    arrows = [lane_arrow(lane) for lane in execution.get("lanes", [])]
    cylinders, lines = [], []
    for rid, target in execution.get("targets", {}).items():
        x, y, th = target
        side = where[rid].side if rid in where else "own"
        c = SIDE_COLOURS.get(side, TEAM)
        cylinders.append(fm.CylinderPrimitive(pose=pose(x, y, 0.005), size=fm.Vector3(x=0.3, y=0.3, z=0.01),
                                              bottom_scale=1.0, top_scale=1.0, color=colour(c, 0.45)))
        arrows.append(fm.ArrowPrimitive(pose=pose(x, y, 0.015, th), shaft_length=0.12, shaft_diameter=0.02,
                                        head_length=0.07, head_diameter=0.06, color=colour(c)))
        if rid in where:
            lines.append(fm.LinePrimitive(type=fm.LinePrimitiveLineType.LineStrip, pose=pose(0, 0), thickness=0.01,
                                          points=[_point(where[rid].x, where[rid].y, 0.01), _point(x, y, 0.01)],
                                          color=colour(c, 0.6)))
    roles = ", ".join(f"{role}={rid}" for role, rid in execution.get("roles", {}).items())
    text = fm.TextPrimitive(pose=pose(*label_at, 0.1), billboard=True, font_size=13.0, scale_invariant=True,
                            color=colour("#fff176"),
                            text=f"exec {execution.get('exec')}: {execution.get('case')} ({roles})")
    return fm.SceneEntity(timestamp=stamp(t), frame_id=FRAME, id="case", lifetime=FOREVER, arrows=arrows,
                          cylinders=cylinders, lines=lines, texts=[text])


def hud_text(snapshot: Snapshot) -> str:
    """``t 12.3 s · kicks pass 3, to_goal 1 · cases 5 started, 3 succeeded``: the counters at a glance."""
    counts = ", ".join(f"{k} {v}" for k, v in snapshot.counters.items())
    return f"t {snapshot.t:.1f} s" + (f" · {counts}" if counts else "")


def scene_update(snapshot: Snapshot, geometry: FieldGeometry | Mapping[str, Any],
                 field: bool = False) -> fm.SceneUpdate:
    """The scene at one snapshot: an entity per robot, the ball (deleted while it is unknown), the running
    case (deleted when none runs) and a line of text; ``field``: the static field too."""
    g = _geometry(geometry)
    t = snapshot.t
    entities = [robot_entity(r, t) for r in snapshot.robots]
    deletions = []
    if snapshot.ball is not None:
        entities.append(ball_entity(snapshot.ball, snapshot.trail, t, g.ball_radius))
    else:
        deletions.append(fm.SceneEntityDeletion(timestamp=stamp(t), id="ball"))
    if snapshot.execution is not None:
        entities.append(case_entity(snapshot.execution, snapshot.robots, t, (0.0, g.half_width + 250)))
    else:
        deletions.append(fm.SceneEntityDeletion(timestamp=stamp(t), id="case"))
    entities.append(fm.SceneEntity(
        timestamp=stamp(t), frame_id=FRAME, id="hud", lifetime=FOREVER,
        texts=[fm.TextPrimitive(pose=pose(0, -g.half_width - 350, 0.1), billboard=True, font_size=13.0,
                                scale_invariant=True, color=colour("#ffffff"), text=hud_text(snapshot))]))
    if field:
        entities.insert(0, field_entity(g, t))
    return fm.SceneUpdate(entities=entities, deletions=deletions)


def _log(t: float, level: fm.LogLevel, name: str, message: str) -> tuple[float, fm.Log]:
    return t, fm.Log(timestamp=stamp(t), level=level, message=message, name=name)


def transition_log(row: Sequence[Any], prefix: str = "") -> tuple[float, fm.Log]:
    """A transition ``[t, robot, old, new, why]`` (Info)."""
    t, robot, old, new, why = row
    return _log(t, fm.LogLevel.Info, f"{prefix}{robot}", f"{old} -> {new}" + (f": {why}" if why else ""))


def start_log(ex: Mapping[str, Any], prefix: str = "") -> tuple[float, fm.Log]:
    """A case execution's start (Info, from the coordinator ``c``)."""
    roles = ", ".join(f"{role}={rid}" for role, rid in ex.get("roles", {}).items())
    return _log(ex["t"], fm.LogLevel.Info, f"{prefix}c", f"case {ex['case']} started (exec {ex['exec']}: {roles})")


def end_log(ex: Mapping[str, Any], prefix: str = "") -> tuple[float, fm.Log]:
    """A case execution's end (Info for a success, else Warning)."""
    level = fm.LogLevel.Info if ex.get("outcome") == "success" else fm.LogLevel.Warning
    detail = f": {ex['detail']}" if ex.get("detail") else ""
    return _log(ex["ended"], level, f"{prefix}c",
                f"exec {ex['exec']} ({ex['case']}) ended: {ex.get('outcome') or 'unknown'}{detail}")


def abort_log(ab: Mapping[str, Any], prefix: str = "") -> tuple[float, fm.Log]:
    """A robot's abort (Warning; the name is the robot's)."""
    return _log(ab["t"], fm.LogLevel.Warning, f"{prefix}{ab['robot']}",
                f"aborted exec {ab.get('exec')} ({ab.get('case')}): {ab.get('reason')}: {ab.get('detail', '')}")


def log_entries(team: Mapping[str, Any], name_prefix: str = "") -> list[tuple[float, fm.Log]]:
    """A team's scene data (``SceneRecorder.data()``) as Foxglove log lines, by time: each transition (Info),
    each case's start and end (from the coordinator ``c``), each abort (Warning). The name is the robot's id
    (``c``: the coordinator), after ``name_prefix`` (``cbr/`` with two teams in one log)."""
    out = [transition_log(row, name_prefix) for row in team.get("states", [])]
    for ex in team.get("executions", []):
        out.append(start_log(ex, name_prefix))
        if ex.get("ended") is not None:
            out.append(end_log(ex, name_prefix))
    out += [abort_log(ab, name_prefix) for ab in team.get("aborts", [])]
    return sorted(out, key=lambda e: e[0])
