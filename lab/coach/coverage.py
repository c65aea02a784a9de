"""Which ball positions a library covers (`casecoord cases coverage`): for each team size, the share of a grid
of ball positions over the field that lies inside the ball scope of some open-play case of that size without
opponents (mirrored twins included; set plays are not open play), and the uncovered positions merged into gaps.

A ball position is covered by a case when retrieval's ball filter lets the case through: ``q < 1`` with
``q = ((x - xc) / tau_x)^2 + ((y - yc) / tau_y)^2``. The grid runs over the whole field, lines included, at
most ``step`` mm apart in x and in y. Gaps are the 4-connected groups of uncovered grid positions, reported with
the field region (third and channel, as ``cases list`` names them) they lie in and the bounding box of their
positions; a gap never spans two regions, so that an uncovered stretch reads as the regions it leaves open.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle

from casecoord.cases.library import CaseEntry, Library
from casecoord.config.field import FieldGeometry
from lab.watch.render import draw_ellipse, draw_field

DEFAULT_STEP = 50.0
STEP_RANGE = (10.0, 1000.0)
_CHUNK = 128  # cases evaluated on the grid at once
COVERED_RGBA = (1.0, 1.0, 1.0, 0.22)
GAP_RGBA = (0.9, 0.1, 0.1, 0.7)


@dataclass(frozen=True)
class Gap:
    """Uncovered grid positions of one field region that touch each other (4-connected)."""

    region: str
    x: tuple[float, float]  # the bounding box of the positions, mm
    y: tuple[float, float]
    points: int
    percent: float  # of the grid's positions
    of_region: float  # percent of the region's positions
    at: tuple[float, float]  # the gap's position nearest to its centroid (where a picture labels it)

    def describe(self) -> str:
        share = "all of it" if self.of_region == 100.0 else f"{self.of_region:.1f} % of it"
        where = f"{self.region:<16} x {self.x[0]:>5.0f}..{self.x[1]:<5.0f} y {self.y[0]:>5.0f}..{self.y[1]:<5.0f}"
        plural = "s" if self.points != 1 else " "
        return f"{where} {self.points:>5} position{plural}, {self.percent:4.1f} % of the field ({share})"

    def as_json(self) -> dict[str, Any]:
        return {"region": self.region, "x": list(self.x), "y": list(self.y), "points": self.points,
                "percent": self.percent, "of_region": self.of_region}


@dataclass
class SizeCoverage:
    """The coverage of one team size: cases with exactly ``robots`` roles and no opponents."""

    robots: int
    cases: int
    covered: np.ndarray = field(repr=False)  # (ny, nx) bool
    gaps: list[Gap]

    @property
    def points(self) -> int:
        return int(self.covered.size)

    @property
    def percent(self) -> float:
        return percent(int(self.covered.sum()), self.points)

    def as_json(self) -> dict[str, Any]:
        return {"cases": self.cases, "percent": self.percent, "covered": int(self.covered.sum()),
                "points": self.points, "gaps": [g.as_json() for g in self.gaps]}


@dataclass
class Coverage:
    step: float
    xs: np.ndarray = field(repr=False)
    ys: np.ndarray = field(repr=False)
    sizes: dict[int, SizeCoverage]
    digest: str
    cases: int  # every case of the library, with opponents or not

    def as_json(self) -> dict[str, Any]:
        return {"robots": {str(n): s.as_json() for n, s in self.sizes.items()}, "digest": self.digest,
                "step": self.step, "grid": [int(self.xs.size), int(self.ys.size)]}


def percent(part: int, whole: int) -> float:
    """``part`` of ``whole`` in percent with one decimal; never 100.0 while something is missing, nor 0.0 while
    something is there."""
    if not whole:
        return 0.0
    value = round(100.0 * part / whole, 1)
    if part < whole:
        value = min(value, 99.9)
    if part > 0:
        value = max(value, 0.1)
    return value


def grid(geometry: FieldGeometry, step: float) -> tuple[np.ndarray, np.ndarray]:
    """Ball positions over the whole field, lines included, evenly spaced at most ``step`` mm apart."""
    nx = math.ceil(geometry.length / step - 1e-9) + 1
    ny = math.ceil(geometry.width / step - 1e-9) + 1
    return (np.linspace(-geometry.half_length, geometry.half_length, nx),
            np.linspace(-geometry.half_width, geometry.half_width, ny))


def covered_by(entries: Sequence[CaseEntry], xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
    """(ny, nx) bool: the grid positions inside the ball scope of at least one of ``entries`` (``q < 1``)."""
    out = np.zeros((ys.size, xs.size), dtype=bool)
    if not entries:
        return out
    ball = np.array([(e.case.problem.ball.x, e.case.problem.ball.y, e.case.scope.ball.tau_x,
                      e.case.scope.ball.tau_y) for e in entries]).T  # (4, M)
    px, py = xs[None, None, :], ys[None, :, None]
    for lo in range(0, ball.shape[1], _CHUNK):
        cx, cy, tx, ty = (a[lo:lo + _CHUNK, None, None] for a in ball)
        u = (px - cx) / tx  # the retrieval's arithmetic, operation by operation
        v = (py - cy) / ty
        out |= (u * u + v * v < 1.0).any(axis=0)
    return out


def components(mask: np.ndarray, label: np.ndarray) -> list[np.ndarray]:
    """The groups of True cells of a 2-D mask, 4-connected through cells of the same ``label``, each as an
    (k, 2) array of (row, column)."""
    seen = np.zeros_like(mask, dtype=bool)
    rows, cols = mask.shape
    out = []
    for start in zip(*np.nonzero(mask), strict=True):
        if seen[start]:
            continue
        seen[start] = True
        queue, cells, own = deque([start]), [], label[start]
        while queue:
            r, c = queue.popleft()
            cells.append((r, c))
            for nr, nc in ((r - 1, c), (r + 1, c), (r, c - 1), (r, c + 1)):
                if (0 <= nr < rows and 0 <= nc < cols and mask[nr, nc] and not seen[nr, nc]
                        and label[nr, nc] == own):
                    seen[nr, nc] = True
                    queue.append((nr, nc))
        out.append(np.array(cells, dtype=np.intp))
    return out


def regions(xs: np.ndarray, ys: np.ndarray, geometry: FieldGeometry) -> tuple[list[str], np.ndarray]:
    """The field's region names and the (ny, nx) index of each grid position's region."""
    names: list[str] = []
    label = np.empty((ys.size, xs.size), dtype=np.intp)
    for r, y in enumerate(ys.tolist()):
        for c, x in enumerate(xs.tolist()):
            name = geometry.region(x, y)
            if name not in names:
                names.append(name)
            label[r, c] = names.index(name)
    return names, label


def gaps(covered: np.ndarray, xs: np.ndarray, ys: np.ndarray, geometry: FieldGeometry) -> list[Gap]:
    """The uncovered groups of grid positions, one field region each, largest first."""
    names, label = regions(xs, ys, geometry)
    size = np.bincount(label.ravel(), minlength=len(names))
    out = []
    for cells in components(~covered, label):
        gx, gy = xs[cells[:, 1]], ys[cells[:, 0]]
        k = int(label[cells[0, 0], cells[0, 1]])
        near = int(np.argmin((gx - gx.mean()) ** 2 + (gy - gy.mean()) ** 2))
        out.append(Gap(names[k], (float(gx.min()), float(gx.max())), (float(gy.min()), float(gy.max())),
                       len(cells), percent(len(cells), covered.size), percent(len(cells), int(size[k])),
                       (float(gx[near]), float(gy[near]))))
    return sorted(out, key=lambda g: (-g.points, g.x[0], g.y[0]))


def coverage(library: Library, step: float = DEFAULT_STEP) -> Coverage:
    """The coverage of every team size the library has cases for (1 to 4 robots)."""
    if not STEP_RANGE[0] <= step <= STEP_RANGE[1]:
        raise ValueError(f"--step must be between {STEP_RANGE[0]:g} and {STEP_RANGE[1]:g} mm, got {step:g}")
    geometry = library.config.field
    xs, ys = grid(geometry, step)
    sizes = {}
    for n in sorted({len(e.case.roles) for e in library.entries}):
        entries = [e for e in library.entries if len(e.case.roles) == n and not e.case.problem.opponents
                   and e.case.set_play is None]
        mask = covered_by(entries, xs, ys)
        sizes[n] = SizeCoverage(n, len(entries), mask, gaps(mask, xs, ys, geometry))
    return Coverage(step, xs, ys, sizes, library.digest, len(library))


def print_coverage(cov: Coverage, shown: int = 8) -> None:
    """The table of team sizes, then each size's gaps (the ``shown`` largest)."""
    nx, ny = cov.xs.size, cov.ys.size
    dx, dy = cov.xs[1] - cov.xs[0], cov.ys[1] - cov.ys[0]
    print(f"ball positions covered by cases without opponents (mirrored twins included); library of {cov.cases} "
          f"cases, digest {cov.digest[:16]}")
    print(f"grid: {nx} x {ny} = {nx * ny} ball positions over the field, lines included, {dx:g} x {dy:g} mm apart "
          f"(--step {cov.step:g})")
    print(f"\n{'robots':>6}  {'cases':>5}  {'covered':>8}  {'gaps':>4}")
    for n, s in cov.sizes.items():
        print(f"{n:>6}  {s.cases:>5}  {s.percent:>6.1f} %  {len(s.gaps):>4}")
    for n, s in cov.sizes.items():
        if not s.gaps:
            continue
        print(f"\ngaps of the {n}-robot cases (largest first):")
        for k, g in enumerate(s.gaps[:shown], 1):
            print(f"  #{k:<2} {g.describe()}")
        if len(s.gaps) > shown:
            rest = s.gaps[shown:]
            print(f"  ... and {len(rest)} smaller gap(s), {sum(g.points for g in rest)} positions in all")


def draw_coverage(cov: Coverage, library: Library, path: str | Path, dpi: int = 100) -> Path:
    """One field per team size: the covered positions shaded, the scope ellipses, the gaps in red and numbered."""
    geometry = library.config.field
    n = len(cov.sizes)
    cols = 1 if n == 1 else 2
    rows = math.ceil(n / cols)
    fig = Figure(figsize=(7.2 * cols, 5.2 * rows))
    FigureCanvasAgg(fig)
    dx, dy = cov.xs[1] - cov.xs[0], cov.ys[1] - cov.ys[0]
    extent = (cov.xs[0] - dx / 2, cov.xs[-1] + dx / 2, cov.ys[0] - dy / 2, cov.ys[-1] + dy / 2)
    for k, (size, s) in enumerate(cov.sizes.items()):
        ax = fig.add_subplot(rows, cols, k + 1)
        draw_field(ax, geometry)
        ax.imshow(np.where(s.covered[:, :, None], COVERED_RGBA, GAP_RGBA), origin="lower", extent=extent,
                  interpolation="nearest", zorder=1)
        for e in library.entries:
            if len(e.case.roles) == size and not e.case.problem.opponents and e.case.set_play is None:
                b, t = e.case.problem.ball, e.case.scope.ball
                draw_ellipse(ax, b.x, b.y, t.tau_x, t.tau_y, "#fff59d")
        for j, g in enumerate(s.gaps, 1):
            ax.add_patch(Rectangle((g.x[0] - dx / 2, g.y[0] - dy / 2), g.x[1] - g.x[0] + dx, g.y[1] - g.y[0] + dy,
                                   fill=False, edgecolor="#b71c1c", linewidth=1.4, zorder=6))
            if j <= 12:
                ax.text(*g.at, f"#{j}", color="white", fontsize=8, fontweight="bold", ha="center",
                        va="center", zorder=7, bbox={"boxstyle": "round,pad=0.2", "facecolor": "#b71c1c",
                                                     "edgecolor": "none"})
        gaps_text = f", {len(s.gaps)} gap{'s' if len(s.gaps) != 1 else ''}" if s.gaps else ", no gaps"
        ax.set_title(f"{size} robot{'s' if size > 1 else ''}: {s.percent:.1f} % covered by {s.cases} "
                     f"case{'s' if s.cases != 1 else ''}{gaps_text}", fontsize=10)
    fig.suptitle(f"Ball positions covered by cases without opponents (red: gaps; grid {cov.step:g} mm; "
                 f"digest {cov.digest[:12]})", fontsize=10)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    return path
