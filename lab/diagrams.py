"""The two state machines drawn from their own tables (``retrieverd.core.TRANSITIONS``,
``robotd.core.TRANSITIONS``), so the docs' picture cannot drift from the code.

``python -m lab.diagrams docs/images/state-machines.png`` redraws the README's figure.
"""

from __future__ import annotations

import sys
from pathlib import Path

from retrieverd import core as coordinator
from robotd import core as robot

MACHINES = (("the retriever / coordinator (Figure 2a)", coordinator.STATES, coordinator.TRANSITIONS),
            ("every robot (Figure 2b)", robot.STATES, robot.TRANSITIONS))


def draw_machines(path: str | Path) -> Path:
    """Both machines, one above the other: the states in a row in the order of their ``STATES``, a transition
    to the next state a straight arrow, any other an arc (forward above the row, back below), each labelled with
    its event."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.patches import FancyArrowPatch

    fig = Figure(figsize=(11.0, 7.0))
    FigureCanvasAgg(fig)
    for k, (title, states, table) in enumerate(MACHINES):
        ax = fig.add_subplot(2, 1, k + 1)
        ax.set_xlim(-0.6, len(states) - 0.4)
        ax.set_ylim(-1.25, 0.75)
        ax.set_aspect("equal")  # arc3 bends in display space: equal scales keep the labels on the arcs
        ax.axis("off")
        ax.set_title(title, fontsize=10, loc="left")
        for (a, b), label in table.items():
            ia, ib = states.index(a), states.index(b)
            d = abs(ib - ia)
            if ib == ia + 1:
                rad, apex = 0.0, 0.13
            else:  # the arc's middle lies rad * d / 2 off the row: above for forward arcs, below for back ones
                depth = (0.45 if ib > ia else 0.3 + 0.2 * (d - 1))
                rad = -2 * depth / d
                apex = depth if ib > ia else -depth
            ax.add_patch(FancyArrowPatch((ia, 0.0), (ib, 0.0), connectionstyle=f"arc3,rad={rad}",
                                         arrowstyle="-|>", mutation_scale=13, shrinkA=34, shrinkB=34,
                                         color="#455a64", linewidth=1.1))
            ax.text((ia + ib) / 2, apex, label, fontsize=7.5, ha="center", va="center", color="#263238",
                    bbox={"boxstyle": "round,pad=0.15", "facecolor": "white", "edgecolor": "none", "alpha": 0.9})
        for i, s in enumerate(states):
            ax.text(i, 0.0, s, ha="center", va="center", fontsize=8.5, fontweight="bold",
                    bbox={"boxstyle": "round,pad=0.4", "facecolor": "#e3f2fd", "edgecolor": "#1e88e5"})
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110, metadata={"Software": None})
    return path


if __name__ == "__main__":
    print(draw_machines(sys.argv[1] if len(sys.argv) > 1 else "docs/images/state-machines.png"))
