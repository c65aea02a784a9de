"""A picture of what Foxglove's 3D panel is sent (docs/watching.md): one scene of a short seeded game,
encoded as the logs and the live view encode it, decoded again with protobuf from the sdk's schema, and its
primitives drawn top-down with matplotlib. It is a rendering of the scene messages, not a screenshot of Foxglove.

``python -m lab.sim.showcase docs/images/scene.png`` plays the game and redraws it (protobuf, which reads the
messages back, is a development dependency).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Circle, FancyArrow, Polygon

from casecoord.config.field import FieldConfig
from lab.watch import foxglove as fx
from lab.watch.scene import Timeline


def decode(update: Any) -> Any:
    """A ``foxglove.messages.SceneUpdate`` read back with protobuf, as Foxglove reads it."""
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory  # optional: a dev dependency

    schema = update.get_schema()
    pool = descriptor_pool.DescriptorPool()
    for f in descriptor_pb2.FileDescriptorSet.FromString(schema.data).file:
        pool.Add(f)
    cls = message_factory.GetMessageClass(pool.FindMessageTypeByName(schema.name))
    return cls.FromString(update.encode())


def _rgba(c: Any) -> tuple[float, float, float, float]:
    return (c.r, c.g, c.b, c.a)


def _yaw(q: Any) -> float:
    return 2 * math.atan2(q.z, q.w)


def draw(ax: Any, updates: list[Any]) -> None:
    """The primitives of decoded scene updates, seen from above (z orders them)."""
    for update in updates:
        for e in update.entities:
            for c in e.cubes:
                x, y, th = c.pose.position.x, c.pose.position.y, _yaw(c.pose.orientation)
                hx, hy = c.size.x / 2, c.size.y / 2
                cs, sn = math.cos(th), math.sin(th)
                pts = [(x + cs * px - sn * py, y + sn * px + cs * py) for px, py in
                       ((-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy))]
                ax.add_patch(Polygon(pts, closed=True, facecolor=_rgba(c.color), edgecolor="black", linewidth=0.6,
                                     zorder=1 + c.pose.position.z * 10))
            for line in e.lines:
                pts = [(p.x, p.y) for p in line.points]
                if line.type == 2:  # LineList: pairs
                    for a, b in zip(pts[::2], pts[1::2], strict=True):
                        ax.plot([a[0], b[0]], [a[1], b[1]], color=_rgba(line.color), linewidth=1.4, zorder=2)
                else:
                    ax.plot(*zip(*pts, strict=True), color=_rgba(line.color), linewidth=1.4, zorder=2)
            for c in e.cylinders:
                ax.add_patch(Circle((c.pose.position.x, c.pose.position.y), c.size.x / 2,
                                    facecolor=_rgba(c.color), edgecolor="none", zorder=2.5))
            for a in e.arrows:
                th = _yaw(a.pose.orientation)
                length = a.shaft_length + a.head_length
                ax.add_patch(FancyArrow(a.pose.position.x, a.pose.position.y, length * math.cos(th),
                                        length * math.sin(th), width=a.shaft_diameter, head_width=a.head_diameter,
                                        head_length=a.head_length, length_includes_head=True,
                                        color=_rgba(a.color), zorder=4))
            for s in e.spheres:
                ax.add_patch(Circle((s.pose.position.x, s.pose.position.y), s.size.x / 2,
                                    facecolor=_rgba(s.color), edgecolor="black", linewidth=0.5, zorder=5))
            for t in e.texts:
                ax.text(t.pose.position.x, t.pose.position.y + 0.12, t.text, color=_rgba(t.color), fontsize=8,
                        ha="center", va="bottom", zorder=6)


def picture(path: str | Path, team: dict[str, Any], config: FieldConfig, seed: int) -> Path:
    """The scene in the middle of the longest case with lanes of a recorded team (``SceneRecorder.data()``),
    drawn to ``path``."""
    ex = max((e for e in team["executions"] if e["lanes"] and e["ended"] is not None),
             key=lambda e: e["ended"] - e["t"])
    t = ex["go"] + 0.4 if ex["go"] is not None else (ex["t"] + ex["ended"]) / 2
    snapshot = Timeline(team).at(t)
    updates = [decode(fx.field_update(config.field, t)), decode(fx.scene_update(snapshot, config.field))]
    fig = Figure(figsize=(9.0, 6.4))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    fig.patch.set_facecolor("#121217")
    ax.set_facecolor("#121217")
    g = config.field
    ax.set_xlim(-g.half_length / 1000 - 0.6, g.half_length / 1000 + 0.6)
    ax.set_ylim(-g.half_width / 1000 - 0.6, g.half_width / 1000 + 0.5)
    ax.set_aspect("equal")
    ax.axis("off")
    draw(ax, updates)
    ax.set_title(f"/scene at t = {t:.1f} s (seed {seed}): the SceneUpdate entities, decoded and drawn top-down",
                 color="white", fontsize=9)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110, facecolor=fig.get_facecolor())
    return path
