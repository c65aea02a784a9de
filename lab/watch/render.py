"""Pictures of the field and of cases (matplotlib, no global pyplot state, safe in any process)."""

from __future__ import annotations

import math
import textwrap
from pathlib import Path
from typing import TYPE_CHECKING, Any

from matplotlib.animation import FuncAnimation, PillowWriter
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Ellipse, Polygon, Rectangle

from casecoord.cases.model import Dribble, GetBall, GoTo, Kick, Pass, Shoot
from casecoord.config.field import FieldGeometry
from lab.watch.scene import Timeline

if TYPE_CHECKING:
    from matplotlib.axes import Axes

    from casecoord.cases.library import CaseEntry

GRASS = "#2e7d32"
LINE = "white"
TEAM = "#d32f2f"
OPPONENT = "#1565c0"
BALL = "#ff9800"
STYLE = {  # arrow colour, line style, width, label
    "go_to": ("#eeeeee", (0, (4, 3)), 1.2, "walk"),
    "dribble": ("#ffcc80", (0, (1, 2)), 2.0, "dribble"),
    "pass": ("#fff176", "-", 2.0, "pass"),
    "shoot": ("#ff5252", "-", 2.6, "shot"),
    "kick": ("#ce93d8", "-", 2.0, "kick"),
}


def draw_field(ax: Axes, geometry: FieldGeometry, margin: float = 250.0) -> None:
    """Lines, goals (ours blue at -x, theirs yellow at +x), penalty areas and the centre circle."""
    hl, hw = geometry.half_length, geometry.half_width
    ax.set_facecolor(GRASS)
    ax.set_xlim(-hl - margin - geometry.goal_depth, hl + margin + geometry.goal_depth)
    ax.set_ylim(-hw - margin, hw + margin)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    kw: dict[str, Any] = {"fill": False, "edgecolor": LINE, "linewidth": 1.5}
    ax.add_patch(Rectangle((-hl, -hw), geometry.length, geometry.width, **kw))
    ax.plot([0, 0], [-hw, hw], color=LINE, linewidth=1.5)
    ax.add_patch(Circle((0, 0), geometry.centre_circle_diameter / 2, **kw))
    pd, pw = geometry.penalty_area_depth, geometry.penalty_area_width
    ax.add_patch(Rectangle((-hl, -pw / 2), pd, pw, **kw))
    ax.add_patch(Rectangle((hl - pd, -pw / 2), pd, pw, **kw))
    gw, gd = geometry.goal_width, geometry.goal_depth
    ax.add_patch(Rectangle((-hl - gd, -gw / 2), gd, gw, facecolor="#42a5f5", edgecolor=LINE, linewidth=1.5))
    ax.add_patch(Rectangle((hl, -gw / 2), gd, gw, facecolor="#fdd835", edgecolor=LINE, linewidth=1.5))


def draw_robot(ax: Axes, x: float, y: float, theta_deg: float, label: str, color: str) -> None:
    """A robot body (300 x 180 mm) turned to its heading, with a heading tick and a label."""
    th = math.radians(theta_deg)
    c, s = math.cos(th), math.sin(th)
    corners = [(-150, -90), (150, -90), (190, 0), (150, 90), (-150, 90)]
    pts = [(x + c * px - s * py, y + s * px + c * py) for px, py in corners]
    ax.add_patch(Polygon(pts, closed=True, facecolor=color, edgecolor="black", linewidth=1.0, zorder=5))
    ax.annotate(label, (x, y), xytext=(0, -17), textcoords="offset points", ha="center", va="top",
                fontsize=8, color="white", fontweight="bold", zorder=6)


def draw_ellipse(ax: Axes, x: float, y: float, tau_x: float, tau_y: float, color: str) -> None:
    ax.add_patch(Ellipse((x, y), 2 * tau_x, 2 * tau_y, fill=False, edgecolor=color, linestyle="--",
                         linewidth=1.3, zorder=3))


def _arrow(ax: Axes, start: tuple[float, float], end: tuple[float, float], kind: str, number: int) -> None:
    color, style, width, _ = STYLE[kind]
    ax.annotate("", xy=end, xytext=start, zorder=4,
                arrowprops={"arrowstyle": "-|>", "color": color, "linestyle": style, "linewidth": width,
                            "shrinkA": 0, "shrinkB": 4, "mutation_scale": 12})
    mx, my = (start[0] + end[0]) / 2, (start[1] + end[1]) / 2
    ax.text(mx, my, str(number), fontsize=7, color="black", ha="center", va="center", zorder=7,
            bbox={"boxstyle": "circle,pad=0.15", "facecolor": color, "edgecolor": "none"})


def draw_case(ax: Axes, entry: CaseEntry, geometry: FieldGeometry) -> None:
    """The case on the field: ball and scope, roles, opponents and scopes, and the numbered play."""
    case = entry.case
    draw_field(ax, geometry)
    b, tau = case.problem.ball, case.scope.ball
    draw_ellipse(ax, b.x, b.y, tau.tau_x, tau.tau_y, BALL)
    for opp, otau in zip(case.problem.opponents, case.scope.opponents, strict=True):
        draw_ellipse(ax, opp.x, opp.y, otau.tau_x, otau.tau_y, "#90caf9")
        ax.plot(opp.x, opp.y, marker="X", markersize=13, color=OPPONENT, markeredgecolor="white", zorder=5)
    for role, pose in case.problem.teammates.items():
        draw_robot(ax, pose.x, pose.y, pose.theta, role, TEAM)

    number = 0
    for step in entry.play.steps:
        a = step.action
        if isinstance(a, GoTo | GetBall | Dribble) and step.start != step.end:
            number += 1
            _arrow(ax, step.start, step.end, "dribble" if isinstance(a, Dribble) else "go_to", number)
        if isinstance(a, Pass | Shoot | Kick) and step.ball_from and step.ball_to:
            number += 1
            _arrow(ax, step.ball_from, step.ball_to, a.kind, number)
    ax.plot(b.x, b.y, marker="o", markersize=9, color=BALL, markeredgecolor="black", zorder=8)

    handles = [Line2D([], [], color=c, linestyle=ls, linewidth=w, label=lab) for c, ls, w, lab in STYLE.values()]
    handles.append(Line2D([], [], color=BALL, linestyle="--", label="ball scope"))
    if case.problem.opponents:
        handles.append(Line2D([], [], marker="X", color=OPPONENT, linestyle="", label="opponent"))
    legend = ax.legend(handles=handles, loc="lower center", ncol=len(handles), fontsize=7, frameon=True,
                       facecolor="#1b5e20", edgecolor="none", labelcolor="white", bbox_to_anchor=(0.5, -0.08))
    legend.set_zorder(10)
    title = f"{case.id}  ({len(case.roles)} robot{'s' if len(case.roles) > 1 else ''})"
    ax.set_title(title + "\n" + "\n".join(textwrap.wrap(case.description, 90)), fontsize=9)


def render_case(entry: CaseEntry, geometry: FieldGeometry, path: str | Path, dpi: int = 110) -> Path:
    """Write one case as a PNG; returns the path."""
    fig = Figure(figsize=(8.4, 6.0))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    draw_case(ax, entry, geometry)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    return path


def render_gif(team: dict[str, Any], geometry: FieldGeometry, path: str | Path, start: float = 0.0,
               seconds: float = 30.0, fps: int = 5) -> Path:
    """An animated GIF (matplotlib and Pillow) of a window of a recorded team's scene (``SceneRecorder.data()``):
    the field, every robot and the ball with its trail, ``fps`` pictures a second of play."""
    timeline = Timeline(team)
    first = max(start, timeline.start)
    last = min(first + seconds, timeline.end)
    times = [first + k / fps for k in range(max(1, int((last - first) * fps) + 1))]
    fig = Figure(figsize=(7.2, 5.0))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    fig.subplots_adjust(left=0.02, right=0.98, bottom=0.02, top=0.93)

    def draw(k: int) -> list:
        snap = timeline.at(times[k])
        ax.clear()
        draw_field(ax, geometry)
        if len(snap.trail) > 1:
            ax.plot([p[0] for p in snap.trail], [p[1] for p in snap.trail], color=BALL, alpha=0.5, linewidth=1.5,
                    zorder=4)
        for r in snap.robots:
            draw_robot(ax, r.x, r.y, math.degrees(r.theta), r.id, TEAM if r.side == "own" else OPPONENT)
        if snap.ball is not None:
            ax.plot(*snap.ball, marker="o", markersize=8, color=BALL, markeredgecolor="black", zorder=8)
        ax.set_title(f"t = {snap.t:.1f} s", fontsize=9)
        return []

    anim = FuncAnimation(fig, draw, frames=len(times), blit=False)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    anim.save(str(path), writer=PillowWriter(fps=fps))
    return path
