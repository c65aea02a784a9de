"""The map of the packages, drawn from their own imports (docs/architecture.md): every package of casecoord, the
daemons and the lab in the rows of the layers that ``pyproject.toml``'s import-linter contracts state, and an arrow
for every package that imports another (grimp's graph of the modules, the same that ``lint-imports`` checks).

``python -m lab.watch.packagemap docs/images/packages.png`` redraws it; a test fails when the picture is stale.
grimp comes with import-linter, a development dependency.
"""

from __future__ import annotations

import sys
import tomllib
from pathlib import Path

import grimp
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import FancyArrowPatch

ROOT = Path(__file__).resolve().parents[2]
ROOTS = ("casecoord", "robotd", "retrieverd", "fieldsim", "lab")


def layers() -> list[list[str]]:
    """The packages in rows, the lowest first: casecoord's and the lab's layer contracts, with the daemons
    between them (the contract of the three)."""
    contracts = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["importlinter"]["contracts"]
    stacks = [c["layers"] for c in contracts if c["type"] == "layers"]
    top = next(s for s in stacks if s[-1] == "casecoord")
    rows: list[list[str]] = []
    casecoord = next(s for s in stacks if s[0] == "casecoord.net")
    lab = next(s for s in stacks if s[0] == "lab.cli")
    for stack in (casecoord, [top[1]], lab):
        rows += [[p.strip() for p in layer.split("|")] for layer in reversed(stack)]
    return rows


def package_of(module: str, packages: set[str]) -> str | None:
    parts = module.split(".")
    for k in range(len(parts), 0, -1):
        name = ".".join(parts[:k])
        if name in packages:
            return name
    return None


def edges(packages: set[str]) -> set[tuple[str, str]]:
    """(importer, imported) for every pair of packages one of whose modules imports a module of the other."""
    graph = grimp.build_graph(*ROOTS)
    out = set()
    for module in graph.modules:
        a = package_of(module, packages)
        for imported in graph.find_modules_directly_imported_by(module):
            b = package_of(imported, packages)
            if a and b and a != b:
                out.add((a, b))
    return out


def draw(path: str | Path) -> Path:
    rows = layers()
    packages = {p for row in rows for p in row}
    pos = {}
    for y, row in enumerate(rows):
        for x, p in enumerate(row):
            pos[p] = ((x + 0.5) / len(row), y)
    fig = Figure(figsize=(10.0, 0.75 * len(rows) + 0.8))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    ax.set_xlim(-0.05, 1.05)
    ax.set_ylim(-0.6, len(rows) - 0.4)
    ax.axis("off")
    for a, b in sorted(edges(packages)):
        (xa, ya), (xb, yb) = pos[a], pos[b]
        d = abs(ya - yb)
        if xa == xb:  # one column: a skip over layers bends aside, each length to its own distance
            rad = 0.0 if d == 1 else (0.12 + 0.04 * d) * (1 if d % 2 else -1)
        else:
            rad = 0.0 if d == 1 else 0.12 * (1 if xa < xb else -1)
        ax.add_patch(FancyArrowPatch((xa, ya), (xb, yb), connectionstyle=f"arc3,rad={rad}", arrowstyle="-|>",
                                     mutation_scale=9, shrinkA=13, shrinkB=13, color="#90a4ae", linewidth=0.6,
                                     alpha=0.8))
    colours = {"casecoord": "#e3f2fd", "lab": "#f3e5f5"}
    for p, (x, y) in pos.items():
        ax.text(x, y, p, ha="center", va="center", fontsize=8.5, fontweight="bold", zorder=5,
                bbox={"boxstyle": "round,pad=0.35", "facecolor": colours.get(p.split(".")[0], "#e8f5e9"),
                      "edgecolor": "#546e7a"})
    ax.set_title("casecoord's packages: the layers (rows, lowest first) and every import between packages "
                 "(arrows point to what is imported)", fontsize=9)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    return path


if __name__ == "__main__":
    print(draw(sys.argv[1] if len(sys.argv) > 1 else ROOT / "docs/images/packages.png"))
