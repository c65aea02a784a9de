"""Pictures of the simulated field: one state as PNG, a whole run as a self-contained HTML replay or a GIF.

A :class:`Recorder` keeps a compact trace of a run (every robot and the ball a few times per second, every
event); the HTML replay draws it on a canvas with play/pause, speed and a time slider, the ball's trail,
kicks coloured by their class, and the event list with times.
"""

from __future__ import annotations

import html
import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from matplotlib.animation import FuncAnimation, PillowWriter
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from casecoord.config.field import FieldGeometry
from fieldsim.world import Event, World
from lab.watch.render import BALL, GRASS, OPPONENT, TEAM, draw_field, draw_robot

SHOT_COLOURS = {"pass": "#fff176", "to_goal": "#ff5252", "free": "#b0bec5"}


class Recorder:
    """Samples a world every ``every`` frames and keeps every event given to :meth:`record`."""

    def __init__(self, world: World, every: int = 6) -> None:
        self.world = world
        self.every = max(1, every)
        self.frames: list[list[float]] = []
        self.events: list[dict[str, Any]] = []
        self.kicks: list[dict[str, Any]] = []
        self._open: dict[float, dict[str, Any]] = {}

    def record(self, events: list[Event]) -> None:
        w = self.world
        for e in events:
            d = e.as_dict()
            self.events.append(d)
            if e.kind == "kick":
                k = {"t": d["t"], "robot": e.robots[0], "type": d["type"], "from": d["from"], "to": None,
                     "class": None}
                self.kicks.append(k)
                self._open[round(d["t"], 4)] = k
            elif e.kind == "classified":
                k = self._open.pop(round(e.data["kicked_at"], 4), None)
                if k is not None:
                    k["class"], k["to"], k["until"] = e.data["class"], e.data["ball"], d["t"]
        if w.frame % self.every == 0:
            row = [round(w.t, 3), round(w.bx), round(w.by), w.holder]
            for i in range(len(w.x)):
                row += [round(w.x[i]), round(w.y[i]), round(w.th[i], 3)]
            self.frames.append(row)

    def note(self, t: float, kind: str, why: str, robots: Sequence[str] = ()) -> None:
        """An event of the replay's list that the field did not make (a state change, a run's start)."""
        self.events.append({"t": round(t, 4), "kind": kind, "robots": list(robots), "why": why})

    def data(self, title: str = "", summary: dict[str, Any] | None = None) -> dict[str, Any]:
        geo = self.world.config.field
        return {
            "title": title,
            "summary": summary or {},
            "field": geo.model_dump(),
            "robots": [{"id": rid, "team": t} for rid, t in zip(self.world.ids, self.world.team, strict=True)],
            "frames": self.frames,
            "events": [e for e in self.events if e["kind"] != "stop"],
            "kicks": self.kicks,
            "colours": SHOT_COLOURS,
        }

    def write_html(self, path: str | Path, title: str = "fieldsim replay",
                   summary: dict[str, Any] | None = None) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        payload = json.dumps(self.data(title, summary), separators=(",", ":")).replace("</", "<\\/")
        page = (Path(__file__).with_name("fieldreplay.html")).read_text()
        path.write_text(page.replace("__TITLE__", html.escape(title)).replace("__DATA__", payload))
        return path

    def write_gif(self, path: str | Path, start: float = 0.0, seconds: float = 30.0, fps: int = 5) -> Path:
        """An animated GIF of a window of the run (matplotlib + Pillow)."""
        rows = [r for r in self.frames if start <= r[0] <= start + seconds]
        geo = self.world.config.field
        fig = Figure(figsize=(7.2, 5.0))
        FigureCanvasAgg(fig)
        ax = fig.add_subplot(1, 1, 1)
        fig.subplots_adjust(left=0.02, right=0.98, bottom=0.02, top=0.93)
        step = max(1, round(len(rows) / max(1, seconds * fps)))
        rows = rows[::step]

        def draw(k: int) -> list:
            ax.clear()
            _draw_row(ax, rows[k], self.world, geo, [r[1:3] for r in rows[max(0, k - 15) : k + 1]])
            return []

        anim = FuncAnimation(fig, draw, frames=len(rows), blit=False)
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        anim.save(str(path), writer=PillowWriter(fps=fps))
        return path


def concatenate(recorders: Sequence[Recorder], labels: Sequence[str], gap: float = 2.0) -> Recorder:
    """One replay of several runs with the same robots, one after the other: each run's times follow the last
    run's end (plus ``gap`` seconds), and a ``run`` event with its label marks where it starts."""
    if not recorders:
        raise ValueError("no runs to concatenate")
    out = Recorder(recorders[0].world, recorders[0].every)
    offset = 0.0
    for rec, label in zip(recorders, labels, strict=True):
        out.note(offset, "run", label)
        out.frames += [[round(r[0] + offset, 3), *r[1:]] for r in rec.frames]
        out.events += [{**e, "t": round(e["t"] + offset, 4)} for e in sorted(rec.events, key=lambda e: e["t"])]
        for k in rec.kicks:
            out.kicks.append({**k, "t": round(k["t"] + offset, 4),
                              **({"until": round(k["until"] + offset, 4)} if "until" in k else {})})
        end = max([offset, *(r[0] + offset for r in rec.frames[-1:]), *(e["t"] + offset for e in rec.events)])
        offset = end + gap
    return out


def _draw_row(ax: Any, row: list[float], world: World, geo: FieldGeometry, trail: list) -> None:
    draw_field(ax, geo)
    if len(trail) > 1:
        ax.plot([p[0] for p in trail], [p[1] for p in trail], color=BALL, alpha=0.5, linewidth=1.5, zorder=4)
    for i, rid in enumerate(world.ids):
        x, y, th = row[4 + 3 * i : 7 + 3 * i]
        draw_robot(ax, x, y, math.degrees(th), rid, TEAM if world.team[i] == 0 else OPPONENT)
    ax.plot(row[1], row[2], marker="o", markersize=8, color=BALL, markeredgecolor="black", zorder=8)
    ax.set_title(f"t = {row[0]:.1f} s", fontsize=9)


def render_state(world: World, path: str | Path, title: str | None = None, dpi: int = 110) -> Path:
    """The world's current state as a PNG."""
    fig = Figure(figsize=(8.4, 6.0))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    row = [world.t, world.bx, world.by, world.holder]
    for i in range(len(world.x)):
        row += [world.x[i], world.y[i], world.th[i]]
    _draw_row(ax, row, world, world.config.field, [])
    ax.set_facecolor(GRASS)
    if title:
        ax.set_title(title, fontsize=9)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    return path
