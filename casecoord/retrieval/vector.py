"""Vectorised retrieval over the whole library with numpy.

Arrays are built once per library: for each robot count R a layout holds every case with at most R roles, in
groups of equal opponent count, each group sorted by the x of its case ball. A query evaluates a small group
whole; in a large one it binary-searches the window of cases whose ball is within reach in x and gathers only
the ball candidates, so the cost grows gently with library size. The arithmetic follows the reference
implementation operation by operation, so both give bit-identical costs and the same ranking; both sum a cost's
(and an opponent match's) terms in ascending order, so that cases whose costs are mathematically equal (a case
and its mirrored twin whose roles are symmetric, say) get bit-equal costs and fall to the documented tie-break.
"""

from __future__ import annotations

import itertools
import weakref
from dataclasses import dataclass
from functools import cache

import numpy as np

from casecoord.cases.library import Library
from casecoord.config.retrieval import RetrievalConfig
from casecoord.retrieval.common import (
    MAX_ROBOTS,
    MAX_ROLES,
    Candidate,
    Query,
    similarity,
)

_DENSE = 256  # groups up to this size are evaluated whole: cheaper than gathering their candidates


@cache
def permutations(n_items: int, k: int) -> np.ndarray:
    """All ordered selections of k of n items, in ``itertools.permutations`` order, as a read-only (P, k) int
    array (made once per size)."""
    perms = list(itertools.permutations(range(n_items), k))
    out = np.array(perms, dtype=np.intp).reshape(len(perms), k)
    out.flags.writeable = False
    return out


@cache
def permutation_lists(n_items: int) -> list[list[int]]:
    """The assignments of n robots to a case's role slots as Python lists (for building results): every
    ordered selection of ``min(n, MAX_ROLES)`` of them."""
    return permutations(n_items, min(n_items, MAX_ROLES)).tolist()


@dataclass(slots=True)
class _Group:
    """Cases with the same number of opponents, roles padded to the query's robot count.

    Points are stored relative to their case's ball, x and y on the first axis, the case index last.
    """

    k: int  # case opponents
    start: int  # slice of the layout's arrays
    stop: int
    local: np.ndarray  # arange(stop - start)
    max_tau_x: float
    rel: np.ndarray  # (2, R, M) role positions; padding roles are masked out by ``slot``
    slot: np.ndarray  # (R, 1, M) 1.0 for a real role, 0.0 for padding
    opp_rel: np.ndarray  # (2, k, M) case opponents
    opp_tau: np.ndarray  # (2, k, M)
    lane_row: np.ndarray  # (L,) group-local case row of each lane
    lane_start: np.ndarray  # (2, L) relative to the case ball
    lane_end: np.ndarray  # (2, L) relative, or absolute where ``lane_fixed``
    lane_fixed: np.ndarray  # (L,) bool: the end is a goal point, not adapted
    lane_keeper: np.ndarray  # (L,) mm at the end where opponents do not count (RetrievalConfig.keeper)


# compare-exchange pairs of optimal sorting networks for 3 and 4 values; one or two values need none for a sum
# (a + b == b + a exactly)
_NETWORKS = {1: (), 2: (), 3: ((0, 1), (1, 2), (0, 1)), 4: ((0, 1), (2, 3), (0, 2), (1, 3), (1, 2))}


def _ascending(cols: list[np.ndarray]) -> list[np.ndarray]:
    """The arrays in an order whose left-to-right sum equals the sum of the values sorted ascending, element-wise
    (1 to 4 arrays): equal sets of terms give bit-equal sums whatever order the roles came in."""
    for i, j in _NETWORKS[len(cols)]:
        cols[i], cols[j] = np.minimum(cols[i], cols[j]), np.maximum(cols[i], cols[j])
    return cols


@dataclass(slots=True)
class _Layout:
    """Every case with at most R roles, for queries with R robots.

    Each case has S = min(R, 4) role slots: a case with n < S roles gets S - n padding roles at distance 0
    from every robot, so one set of ordered selections of S of the R robots serves all cases: the first minimal
    selection of S (in ``itertools.permutations`` order) starts with the first minimal selection of n robots,
    and adding 0.0 leaves the cost bit-identical. With more robots than roles, the robots outside the best
    selection keep their implicit behaviours.
    """

    case: np.ndarray  # library entry of each row
    case_list: list[int]
    n: np.ndarray
    id_rank: np.ndarray
    ball_x: np.ndarray
    ball_y: np.ndarray
    tau_x: np.ndarray
    tau_y: np.ndarray
    groups: list[_Group]


@dataclass(slots=True)
class Ranking:
    """The candidates of one query as arrays in evaluation order; ``order`` lists the best first.

    ``order`` covers every candidate, or only the best ``top`` when :meth:`Retriever.rank` was given one.
    """

    retriever: Retriever
    query: Query
    layout: _Layout
    rows: np.ndarray  # layout row of each candidate
    best: np.ndarray  # index of its robot permutation
    cost: np.ndarray
    q: np.ndarray
    opp: np.ndarray | None  # (C, 4) problem opponent per case opponent, -1 padded; None without opponents
    order: np.ndarray

    def __len__(self) -> int:
        """The number of candidates (ordered or not)."""
        return len(self.rows)

    @property
    def entry(self) -> np.ndarray:
        """Index into the library's entries, in evaluation order."""
        return self.layout.case[self.rows]

    def candidates(self, top: int | None = None) -> list[Candidate]:
        """The first ``top`` candidates of ``order`` (all of it by default) as objects."""
        meta = self.retriever._meta
        case_of = self.layout.case_list
        perms = permutation_lists(len(self.query.robots))
        ids = [r.id for r in self.query.robots]
        bx, by = self.query.ball
        order = self.order[:top]
        if len(self.rows) <= 32:  # few candidates: whole lists are cheaper than gathers
            take = order.tolist()
            rows, best, cost, q = self.rows.tolist(), self.best.tolist(), self.cost.tolist(), self.q.tolist()
            opp = None if self.opp is None else self.opp.tolist()
        else:
            take = range(len(order))
            rows, best = self.rows[order].tolist(), self.best[order].tolist()
            cost, q = self.cost[order].tolist(), self.q[order].tolist()
            opp = None if self.opp is None else self.opp[order].tolist()
        out = []
        for i in take:
            cid, roles, cbx, cby, k = meta[case_of[rows[i]]]
            qi = q[i]
            out.append(Candidate(
                cid, len(roles), cost[i], qi, similarity(qi),
                tuple(zip(roles, [ids[p] for p in perms[best[i]]], strict=False)),
                (bx - cbx, by - cby), () if opp is None else tuple(opp[i][:k]),
            ))
        return out


def _assign(dist: np.ndarray, perms: np.ndarray, slots: int, total: bool) -> tuple[np.ndarray, np.ndarray]:
    """The first least-cost selection (index into ``perms``) and its cost for every case: ``dist`` is (slots,
    robots, cases), the cost of a selection its summed distances in ascending order, as the reference sums them
    (equal terms give bit-equal sums), or the largest."""
    if total:
        cols = _ascending([dist[j, perms[:, j]] for j in range(slots)])  # slots x (P, m)
        acc = cols[0]
        for j in range(1, slots):
            acc = acc + cols[j]
    else:
        acc = dist[0, perms[:, 0]]  # (P, m)
        for j in range(1, slots):
            acc = np.maximum(acc, dist[j, perms[:, j]])
    return acc.argmin(axis=0), acc.min(axis=0)


@cache
def _extension(robots: int, n: int) -> np.ndarray:
    """For each selection of n of the robots, the index of the first selection of min(robots, MAX_ROLES) that
    starts with it (what a result's assignment is built from)."""
    wide = permutations(robots, min(robots, MAX_ROLES)).tolist()
    first: dict[tuple[int, ...], int] = {}
    for i, p in enumerate(wide):
        first.setdefault(tuple(p[:n]), i)
    return np.array([first[tuple(p)] for p in permutations(robots, n).tolist()], dtype=np.intp)


def _pick(a: np.ndarray, rows: np.ndarray | slice) -> np.ndarray:
    """Cases ``rows`` (last axis) of a group array: a view for a slice, a gather otherwise."""
    return a[..., rows] if isinstance(rows, slice) else np.take(a, rows, axis=-1)


class Retriever:
    """Retrieval over a loaded library; build once, query many times."""

    def __init__(self, library: Library, config: RetrievalConfig | None = None, dense: int = _DENSE) -> None:
        """``dense``: groups of up to this many cases are evaluated whole (a tuning knob; answers do not change)."""
        self.library = library
        self.config = config or library.retrieval
        self._dense = dense
        entries = library.entries
        self._meta = [
            (e.id, tuple(e.case.roles), e.case.problem.ball.x, e.case.problem.ball.y, len(e.case.problem.opponents))
            for e in entries
        ]
        geometry = library.config.field
        self._lo = np.array([-geometry.half_length, -geometry.half_width])[:, None, None]
        self._hi = -self._lo
        size = len(entries)
        cases = [e.case for e in entries]
        n = np.array([len(c.roles) for c in cases], dtype=np.intp)
        k = np.array([len(c.problem.opponents) for c in cases], dtype=np.intp)
        ball = np.array(
            [(c.problem.ball.x, c.problem.ball.y, c.scope.ball.tau_x, c.scope.ball.tau_y) for c in cases]
        ).reshape(size, 4).T
        rel = np.zeros((2, 4, size))  # x/y, role, case
        opp = np.ones((4, 4, size))  # x/y relative, tau_x/tau_y; opponent; case
        for i, c in enumerate(cases):
            bx, by = c.problem.ball.x, c.problem.ball.y
            for j, r in enumerate(c.roles):
                rel[:, j, i] = (c.problem.teammates[r].x - bx, c.problem.teammates[r].y - by)
            for j, (o, t) in enumerate(zip(c.problem.opponents, c.scope.opponents, strict=True)):
                opp[:, j, i] = (o.x - bx, o.y - by, t.tau_x, t.tau_y)
        rank_of = {cid: r for r, cid in enumerate(sorted(e.id for e in entries))}
        id_rank = np.array([rank_of[e.id] for e in entries], dtype=np.intp)
        lanes = [(i, lane) for i, e in enumerate(entries) for lane in e.play.lanes]
        lane_case = np.array([i for i, _ in lanes], dtype=np.intp)
        lane_fixed = np.array([ln.end_fixed for _, ln in lanes], dtype=bool)
        lane_keeper = np.array([self.config.keeper(ln.kind) for _, ln in lanes], dtype=float)
        lane_xy = np.array([
            (ln.start[0] - b.x, ln.start[1] - b.y,
             ln.end[0] - (0.0 if ln.end_fixed else b.x), ln.end[1] - (0.0 if ln.end_fixed else b.y))
            for i, ln in lanes for b in (cases[i].problem.ball,)
        ], dtype=float).reshape(len(lanes), 4).T

        def c(a: np.ndarray) -> np.ndarray:
            return np.ascontiguousarray(a)

        self._layouts: dict[int, _Layout] = {}
        for robots in range(1, MAX_ROBOTS + 1):
            slots = min(robots, MAX_ROLES)
            rows = np.flatnonzero(n <= robots)
            rows = rows[np.lexsort((rows, ball[0, rows], k[rows]))]  # by opponent count, then ball x
            row_of = np.full(size, -1, dtype=np.intp)
            row_of[rows] = np.arange(rows.size)
            slot = (np.arange(slots)[:, None] < n[rows][None, :]).astype(float)[:, None, :]
            groups = []
            for kk in np.unique(k[rows]).tolist():
                at = np.flatnonzero(k[rows] == kk)
                g0, g1 = int(at[0]), int(at[-1]) + 1
                sel = rows[g0:g1]
                lsel = np.flatnonzero((row_of[lane_case] >= g0) & (row_of[lane_case] < g1))
                groups.append(_Group(
                    kk, g0, g1, np.arange(g1 - g0), float(ball[2, sel].max()),
                    c(rel[:, :slots][:, :, sel]), c(slot[:, :, g0:g1]),
                    c(opp[:2, :kk][:, :, sel]), c(opp[2:, :kk][:, :, sel]),
                    row_of[lane_case[lsel]] - g0, c(lane_xy[:2, lsel]), c(lane_xy[2:, lsel]), lane_fixed[lsel],
                    lane_keeper[lsel],
                ))
            self._layouts[robots] = _Layout(
                rows, rows.tolist(), n[rows], id_rank[rows], *(c(ball[f, rows]) for f in range(4)), groups
            )

    def rank(self, query: Query, top: int | None = None) -> Ranking:
        """Every candidate of ``query``; ``order`` holds all of them best first, or only the best ``top``."""
        cfg = self.config
        total = cfg.cost == "total"
        lo, hi = self._lo, self._hi  # (2, 1, 1)
        n_robots = len(query.robots)
        lay = self._layouts[n_robots]
        bx, by = query.ball
        ball = np.array(query.ball)[:, None, None]  # (2, 1, 1)
        robots = np.array([(r.x, r.y) for r in query.robots]).T[:, None, :, None]  # (2, 1, R, 1)
        n_opp = len(query.opponents)
        if n_opp:
            opps = np.array(query.opponents).T[:, None, :, None]  # (2, 1, P, 1)
        slots = min(n_robots, MAX_ROLES)
        perms = permutations(n_robots, slots)

        parts: list[tuple] = []
        for g in lay.groups:
            if g.k > n_opp:
                continue
            if g.stop - g.start <= self._dense:
                # small group: evaluate every case (views, no gathers) and filter at the end
                first, window = 0, slice(g.start, g.stop)
            else:
                # large group: only cases whose ball is within reach in x, then only the ball candidates
                first, last = lay.ball_x[g.start : g.stop].searchsorted((bx - g.max_tau_x, bx + g.max_tau_x))
                window = slice(g.start + first, g.start + last)
            u = (bx - lay.ball_x[window]) / lay.tau_x[window]
            v = (by - lay.ball_y[window]) / lay.tau_y[window]
            q = u * u + v * v
            if window.stop - window.start == g.stop - g.start and n_robots <= MAX_ROLES:
                rows: np.ndarray | slice = slice(None)  # group-local rows evaluated (gathered for wide teams)
                valid = q < 1.0
            else:
                hit = np.nonzero(q < 1.0)[0]
                if hit.size == 0:
                    continue
                q = q[hit]
                rows = hit + first
                valid = None

            # robots to roles
            adapted = np.minimum(np.maximum(ball + _pick(g.rel, rows), lo), hi)  # (2, R roles, m)
            diff = adapted[:, :, None, :] - robots  # (2, S roles, R robots, m)
            diff = diff * diff
            dist = np.sqrt(diff[0] + diff[1]) * _pick(g.slot, rows)
            if n_robots <= MAX_ROLES:
                best, cost = _assign(dist, perms, slots, total)
            else:  # more robots than any case has roles: each role count over its own selections
                n_eval = lay.n[g.start + g.local[rows]]
                best, cost = np.empty(n_eval.size, dtype=np.intp), np.empty(n_eval.size)
                for nn in np.unique(n_eval).tolist():
                    sel = np.flatnonzero(n_eval == nn)
                    b, cost[sel] = _assign(dist[:nn][:, :, sel], permutations(n_robots, nn), nn, total)
                    best[sel] = _extension(n_robots, nn)[b]
            keep = cost <= cfg.max_cost
            if valid is not None:
                keep &= valid

            # opponents to case opponents
            opp_rows = None
            if g.k:
                case_opp = np.minimum(np.maximum(ball + _pick(g.opp_rel, rows), lo), hi)  # (2, k, m)
                w = (opps - case_opp[:, :, None, :]) / _pick(g.opp_tau, rows)[:, :, None, :]  # (2, k, P, m)
                w = w * w
                qo = w[0] + w[1]
                qo = np.where(qo < 1.0, qo, np.inf)
                operms = permutations(n_opp, g.k)
                terms = _ascending([qo[j, operms[:, j]] for j in range(g.k)])  # k x (Pk, m)
                tot = 0.0 + terms[0]
                for j in range(1, g.k):
                    tot = tot + terms[j]
                opp_best = tot.argmin(axis=0)
                q_opp = tot.min(axis=0)
                keep &= np.isfinite(q_opp)
                q = q + q_opp
                opp_rows = np.full((q.size, 4), -1, dtype=np.intp)
                opp_rows[:, : g.k] = operms[opp_best]

            # free lanes
            local = g.local[rows]  # group-local row of each evaluated case
            if n_opp and g.lane_row.size:
                slot = np.full(g.stop - g.start, -1, dtype=np.intp)
                slot[local[keep]] = np.flatnonzero(keep)
                lane_slot = slot[g.lane_row]
                sel = np.flatnonzero(lane_slot >= 0)
                if sel.size:
                    lb, llo, lhi = ball[:, :, 0], lo[:, :, 0], hi[:, :, 0]  # (2, 1)
                    start = np.minimum(np.maximum(lb + g.lane_start[:, sel], llo), lhi)  # (2, l)
                    moved = np.minimum(np.maximum(lb + g.lane_end[:, sel], llo), lhi)
                    end = np.where(g.lane_fixed[sel], g.lane_end[:, sel], moved)
                    vec = (end - start)[:, :, None]  # (2, l, 1)
                    length2 = vec[0] * vec[0] + vec[1] * vec[1]
                    rel = opps[:, 0, :, 0][:, None, :] - start[:, :, None]  # (2, l, P)
                    with np.errstate(divide="ignore", invalid="ignore"):  # a zero-length lane gives NaN: ignored
                        t = (rel[0] * vec[0] + rel[1] * vec[1]) / length2
                        perp_x = rel[0] - t * vec[0]
                        perp_y = rel[1] - t * vec[1]
                        along = t * np.sqrt(length2)
                        clearance = np.sqrt(perp_x * perp_x + perp_y * perp_y) - (
                            cfg.lane_half_width + cfg.lane_widening * along
                        )
                        inside = (t > 0.0) & (t <= 1.0) & (clearance < 0.0)
                        keeper = g.lane_keeper[sel]
                        if keeper.any():  # a shot's end ignores the goalkeeper (lane_clearance)
                            inside &= ~((keeper > 0.0)[:, None] & (along > np.sqrt(length2) - keeper[:, None]))
                        blocked = inside.any(axis=1)
                    keep[lane_slot[sel][blocked]] = False

            kept = np.nonzero(keep)[0]
            if kept.size:
                parts.append(
                    (local[kept] + g.start, cost[kept], q[kept], best[kept],
                     None if opp_rows is None else opp_rows[kept])
                )

        if len(parts) == 1:
            glob, cost, q, best, opp = parts[0]
        elif parts:
            glob = np.concatenate([p[0] for p in parts])
            cost = np.concatenate([p[1] for p in parts])
            q = np.concatenate([p[2] for p in parts])
            best = np.concatenate([p[3] for p in parts])
            opp = None
            if any(p[4] is not None for p in parts):
                opp = np.concatenate(
                    [p[4] if p[4] is not None else np.full((p[0].size, 4), -1, dtype=np.intp) for p in parts]
                )
        else:
            glob = best = np.empty(0, dtype=np.intp)
            cost = q = np.empty(0)
            opp = None
        return Ranking(self, query, lay, glob, best, cost, q, opp, self._order(lay, glob, cost, q, top))

    @staticmethod
    def _order(lay: _Layout, glob: np.ndarray, cost: np.ndarray, q: np.ndarray, top: int | None) -> np.ndarray:
        """Indices of the candidates by (more roles, cost, q, id): all of them, or the first ``top``."""
        if glob.size <= 1:
            return np.arange(glob.size)
        n = lay.n[glob]
        if top is not None and glob.size > 2 * top:
            # the best `top` all have the most roles (if enough do) and a cost within the top-th smallest
            widest = np.nonzero(n == n.max())[0]
            if widest.size >= top:
                c = cost[widest]
                near = widest[c <= np.partition(c, top - 1)[top - 1]]
                return near[np.lexsort((lay.id_rank[glob[near]], q[near], cost[near]))][:top]
        return np.lexsort((lay.id_rank[glob], q, cost, -n))

    def retrieve(self, query: Query, top: int | None = None) -> list[Candidate]:
        """The ranked candidates (all, or the first ``top``); same answer as the reference implementation."""
        return self.rank(query, top).candidates(top)


_SHARED: weakref.WeakKeyDictionary[Library, dict[str | None, Retriever | None]] = weakref.WeakKeyDictionary()


def shared_retriever(library: Library, set_play: str | None = None) -> Retriever | None:
    """The retriever over ``library``'s cases for ``set_play`` (a case's ``set_play`` name; None: the open-play
    cases), or None when there are none. Built once per library and shared by every coordinator of the process (a
    game's candidates, each trial's and each seed's team): a Retriever never changes its answers once built, and the
    library's entry goes with the library."""
    by_play = _SHARED.setdefault(library, {})
    if set_play not in by_play:
        entries = tuple(e for e in library.entries if e.case.set_play == set_play)
        by_play[set_play] = (Retriever(library) if len(entries) == len(library.entries) else
                             Retriever(Library(entries, library.files, library.config, library.retrieval))
                             if entries else None)
    return by_play[set_play]
