"""Seeded synthetic case libraries of any size, for benchmarks and property tests (every case is valid)."""

from __future__ import annotations

import math
import random
from typing import Any

from casecoord.cases.errors import LibraryError
from casecoord.cases.library import CaseEntry, Library, library_from_cases
from casecoord.config.field import FieldConfig
from casecoord.config.retrieval import RetrievalConfig


def synthetic_case(rng: random.Random, index: int, roles: int, opponents: int, config: FieldConfig) -> dict[str, Any]:
    """One plausible case in file form: tm1 at the ball passes to tm2 (or kicks), tm2 shoots, others move."""
    geo, plays = config.field, config.plays
    hl, hw = geo.half_length - 250, geo.half_width - 250

    def point(cx: float, cy: float, lo: float, hi: float) -> tuple[float, float]:
        r, a = rng.uniform(lo, hi), rng.uniform(-math.pi, math.pi)
        return (round(min(max(cx + r * math.cos(a), -hl), hl)), round(min(max(cy + r * math.sin(a), -hw), hw)))

    bx, by = round(rng.uniform(-hl, hl)), round(rng.uniform(-hw, hw))
    names = [f"tm{i}" for i in range(1, roles + 1)]
    pos = {"tm1": (max(bx - 200, -hl), by)}
    for name in names[1:]:
        pos[name] = point(bx, by, plays.pass_min + 100, plays.pass_max - 300)
    teammates = {r: {"x": x, "y": y, "theta": round(rng.uniform(-180, 180))} for r, (x, y) in pos.items()}
    teammates["tm1"]["theta"] = 0.0
    solution: dict[str, list[Any]] = {r: [] for r in names}
    if roles >= 2:
        solution["tm1"] = ["get_ball", {"pass": {"to": "tm2"}}]
        x2, y2 = pos["tm2"]
        shot = math.hypot(geo.half_length - x2, y2) <= plays.shot_max
        solution["tm2"] = [{"receive": {"from": "tm1"}}, {"shoot": {"target": "center"}} if shot else
                           {"kick": {"type": "forward"}}]
    else:
        solution["tm1"] = ["get_ball", {"kick": {"type": "forward"}}]
    for name in names[2:]:
        x, y = point(*pos[name], 200, 900)
        solution[name] = [{"go_to": {"x": x, "y": y}}]
    opp = [dict(zip(("x", "y"), point(bx, by, 400, 2000), strict=True)) for _ in range(opponents)]
    return {
        "id": f"syn-{roles}r-{opponents}o-{index:06d}",
        "description": "synthetic case",
        "mirror": False,
        "roles": names,
        "problem": {"ball": {"x": bx, "y": by}, "teammates": teammates, "opponents": opp},
        "scope": {
            "ball": {"tau_x": rng.uniform(350, 700), "tau_y": rng.uniform(300, 600)},
            "opponents": [{"tau_x": rng.uniform(250, 500), "tau_y": rng.uniform(250, 500)} for _ in opp],
        },
        "solution": solution,
    }


def synthetic_library(
    count: int,
    roles: int | tuple[int, ...] = 2,
    opponents: int | tuple[int, ...] = 0,
    seed: int = 0,
    config: FieldConfig | None = None,
    retrieval: RetrievalConfig | None = None,
) -> Library:
    """``count`` valid random cases; ``roles`` and ``opponents`` are fixed or drawn from a tuple per case.

    Cases whose opponents happen to block their own lanes are drawn again, so the result always loads.
    """
    config = config or FieldConfig()
    retrieval = retrieval or RetrievalConfig()
    rng = random.Random(seed)
    role_choices = (roles,) if isinstance(roles, int) else roles
    opp_choices = (opponents,) if isinstance(opponents, int) else opponents
    source = f"(synthetic seed {seed})"
    entries: list[CaseEntry] = []
    for i in range(count):
        n, k = rng.choice(role_choices), rng.choice(opp_choices)
        for _attempt in range(50):
            try:
                one = library_from_cases([synthetic_case(rng, i, n, k, config)], config, retrieval, source)
            except LibraryError:  # an unlucky draw (e.g. an opponent in its own lane): draw again
                continue
            entries.extend(one.entries)
            break
        else:
            raise RuntimeError("could not draw a valid synthetic case")
    return Library(tuple(entries), (source,), config, retrieval)
