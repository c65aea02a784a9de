"""The state machines drawn from their own tables (``retrieverd.core.TRANSITIONS``, ``robotd.core.TRANSITIONS``, the
approach inside it, ``robotd.core.APPROACH``, and the game's states around it, ``robotd.gamestate.TRANSITIONS``; each
derived from the machine's (state, event) rules), so the docs' picture cannot drift from the code.

``python -m lab.watch.diagrams docs/images/state-machines.png`` redraws the README's figure.
"""

from __future__ import annotations

import sys
from pathlib import Path

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import FancyArrowPatch

from retrieverd import core as coordinator
from robotd import core as robot
from robotd import gamestate as game

# (title, states in drawing order, transitions, states drawn below the row joined to the others by straight lines)
MACHINES = (("the retriever / coordinator (Figure 2a)", coordinator.STATES, coordinator.TRANSITIONS, ()),
            ("every robot (Figure 2b)", robot.STATES, robot.TRANSITIONS, ()),
            ("how a robot gets ready: the approach, the sub-states of ADAPT and WAIT_AT_POS",
             (robot.WALK, robot.SECURE, robot.SECURE_GO, robot.WALK_GO), robot.APPROACH_TRANSITIONS, ()),
            ("every robot's game states, around Figure 2b (PLAYING runs it; the GameController decides)",
             game.STATES, game.TRANSITIONS, (game.PENALIZED,)))


def draw_machines(path: str | Path) -> Path:
    """The machines, one above the other: the states in a row in the order of their ``STATES``, a transition
    to the next state a straight arrow, any other an arc (forward above the row, back below), each labelled with
    its event."""
    fig = Figure(figsize=(11.0, 3.5 * len(MACHINES)))
    FigureCanvasAgg(fig)
    for k, (title, states, table, below) in enumerate(MACHINES):
        ax = fig.add_subplot(len(MACHINES), 1, k + 1)
        hubs = _hubs(table, below)
        row = [s for s in states if s not in hubs]
        ax.set_xlim(-0.6, len(row) - 0.4)
        ax.set_ylim(-1.25 - (0.9 if hubs else 0.0), 0.75)
        ax.set_aspect("equal")  # arc3 bends in display space: equal scales keep the labels on the arcs
        ax.axis("off")
        ax.set_title(title, fontsize=10, loc="left")
        for (a, b), label in table.items():
            if a in hubs or b in hubs:
                continue
            ia, ib = row.index(a), row.index(b)
            d = abs(ib - ia)
            if ib == ia + 1:
                rad, apex = 0.0, 0.13
            else:  # the arc's middle lies rad * d / 2 off the row: above for forward arcs, below for back ones
                depth = (0.35 + 0.12 * (d - 2) if ib > ia else 0.3 + 0.2 * (d - 1))
                rad = -2 * depth / d
                apex = depth if ib > ia else -depth
            ax.add_patch(FancyArrowPatch((ia, 0.0), (ib, 0.0), connectionstyle=f"arc3,rad={rad}",
                                         arrowstyle="-|>", mutation_scale=13, shrinkA=34, shrinkB=34,
                                         color="#455a64", linewidth=1.1))
            ax.text((ia + ib) / 2, apex, label, fontsize=7.5, ha="center", va="center", color="#263238",
                    bbox={"boxstyle": "round,pad=0.15", "facecolor": "white", "edgecolor": "none", "alpha": 0.9})
        for i, s in enumerate(row):
            ax.text(i, 0.0, s, ha="center", va="center", fontsize=8.5, fontweight="bold",
                    bbox={"boxstyle": "round,pad=0.4", "facecolor": "#e3f2fd", "edgecolor": "#1e88e5"})
        for hub, (into, out) in hubs.items():  # below the row, a straight line to each state it joins
            cx, y = (len(row) - 1) / 2, -1.85
            ax.text(cx, y, hub, ha="center", va="center", fontsize=8.5, fontweight="bold",
                    bbox={"boxstyle": "round,pad=0.4", "facecolor": "#fff3e0", "edgecolor": "#fb8c00"})
            for i, st in enumerate(row):
                style = {(True, True): "<|-|>", (True, False): "-|>", (False, True): "<|-"}.get(
                    (st in into[1], st in out[1]))
                if style is None:
                    continue
                ax.add_patch(FancyArrowPatch((i, -0.12), (cx + (i - cx) * 0.12, y + 0.12), arrowstyle=style,
                                             mutation_scale=11, shrinkA=4, shrinkB=6, color="#ef6c00",
                                             linewidth=0.9, alpha=0.8))
            ax.text(cx, y - 0.32, f"{into[0]} (down) from {', '.join(into[1])}; {out[0]} (up) back to the game's "
                    f"state", fontsize=7.5, ha="center", va="center", color="#263238")
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110, metadata={"Software": None})
    return path


def _hubs(table: dict[tuple[str, str], str], names: tuple[str, ...]) -> dict[str, tuple[tuple[str, list[str]],
                                                                                       tuple[str, list[str]]]]:
    """The states ``names`` that many states enter under one label and leave under one label (the
    GameController's PENALIZED), drawn below the row: ``{hub: ((in label, from), (out label, to))}``."""
    hubs = {}
    for hub in names:
        ins = {a: lab for (a, b), lab in table.items() if b == hub}
        outs = {b: lab for (a, b), lab in table.items() if a == hub}
        assert len(set(ins.values())) == 1 and len(set(outs.values())) == 1, f"{hub}: one label in, one out"
        hubs[hub] = ((next(iter(ins.values())), list(ins)), (next(iter(outs.values())), list(outs)))
    return hubs


if __name__ == "__main__":
    print(draw_machines(sys.argv[1] if len(sys.argv) > 1 else "docs/images/state-machines.png"))
