"""Vectorised retrieval over the whole library with numpy.

Arrays are built once per library. Cases are sorted into groups of equal (roles, opponents) count, each a
contiguous slice of the global arrays, so one query costs a fixed number of numpy calls per group plus work
proportional to the ball candidates. The arithmetic is done in the same order as the reference implementation,
so both give bit-identical costs and the same ranking.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from casecoord.cases.library import Library
from casecoord.config import RetrievalConfig
from casecoord.retrieval.common import Candidate, Query, permutations, similarity


@dataclass(slots=True)
class _Group:
    n: int  # roles
    k: int  # case opponents
    start: int  # slice of the global arrays
    stop: int
    role_x: np.ndarray  # (M, n)
    role_y: np.ndarray
    opp_x: np.ndarray  # (M, k)
    opp_y: np.ndarray
    opp_tx: np.ndarray
    opp_ty: np.ndarray
    lane_row: np.ndarray  # (L,) group-local case row of each lane
    lane_sx: np.ndarray
    lane_sy: np.ndarray
    lane_ex: np.ndarray
    lane_ey: np.ndarray
    lane_fixed: np.ndarray  # (L,) bool: the end is a goal point, not adapted


@dataclass(frozen=True, slots=True)
class Ranking:
    """The ranked candidates of one query as arrays (best first); :meth:`candidates` makes objects."""

    retriever: Retriever
    query: Query
    entry: np.ndarray  # index into the library's entries
    n: np.ndarray
    cost: np.ndarray
    q: np.ndarray
    perm: np.ndarray  # (C, 4) robot index per role, -1 padded
    opp: np.ndarray  # (C, 4) problem opponent per case opponent, -1 padded

    def __len__(self) -> int:
        return len(self.entry)

    def candidates(self, top: int | None = None) -> list[Candidate]:
        lib = self.retriever.library
        robots = self.query.robots
        bx, by = self.query.ball
        out = []
        end = len(self.entry) if top is None else min(top, len(self.entry))
        for i in range(end):
            e = lib.entries[int(self.entry[i])]
            case = e.case
            n = int(self.n[i])
            k = len(case.problem.opponents)
            q = float(self.q[i])
            out.append(
                Candidate(
                    case.id, n, float(self.cost[i]), q, similarity(q),
                    tuple((case.roles[j], robots[int(self.perm[i, j])].id) for j in range(n)),
                    (bx - case.problem.ball.x, by - case.problem.ball.y),
                    tuple(int(self.opp[i, j]) for j in range(k)),
                )
            )
        return out


class Retriever:
    """Retrieval over a loaded library; build once, query many times."""

    def __init__(self, library: Library, config: RetrievalConfig | None = None) -> None:
        self.library = library
        self.config = config or library.retrieval
        geometry = library.config.field
        self._hl, self._hw = geometry.half_length, geometry.half_width
        entries = library.entries
        order = sorted(
            range(len(entries)),
            key=lambda i: (len(entries[i].case.roles), len(entries[i].case.problem.opponents), i),
        )
        self._order = np.array(order, dtype=np.intp)
        cases = [entries[i].case for i in order]
        self._ball_x = np.array([c.problem.ball.x for c in cases], dtype=float)
        self._ball_y = np.array([c.problem.ball.y for c in cases], dtype=float)
        self._tau_x = np.array([c.scope.ball.tau_x for c in cases], dtype=float)
        self._tau_y = np.array([c.scope.ball.tau_y for c in cases], dtype=float)
        ids = [entries[i].id for i in order]
        rank_of = {cid: r for r, cid in enumerate(sorted(ids))}
        self._id_rank = np.array([rank_of[cid] for cid in ids], dtype=np.intp)
        self._groups: list[_Group] = []
        start = 0
        while start < len(cases):
            n, k = len(cases[start].roles), len(cases[start].problem.opponents)
            stop = start
            while stop < len(cases) and (len(cases[stop].roles), len(cases[stop].problem.opponents)) == (n, k):
                stop += 1
            self._groups.append(self._group(n, k, start, stop, [entries[i] for i in order[start:stop]]))
            start = stop

    @staticmethod
    def _group(n: int, k: int, start: int, stop: int, entries: list) -> _Group:
        def arr(rows: list, width: int) -> np.ndarray:
            return np.array(rows, dtype=float).reshape(len(entries), width)

        cases = [e.case for e in entries]
        lanes = [(row, lane) for row, e in enumerate(entries) for lane in e.play.lanes]
        return _Group(
            n, k, start, stop,
            arr([[c.problem.teammates[r].x for r in c.roles] for c in cases], n),
            arr([[c.problem.teammates[r].y for r in c.roles] for c in cases], n),
            arr([[o.x for o in c.problem.opponents] for c in cases], k),
            arr([[o.y for o in c.problem.opponents] for c in cases], k),
            arr([[t.tau_x for t in c.scope.opponents] for c in cases], k),
            arr([[t.tau_y for t in c.scope.opponents] for c in cases], k),
            np.array([row for row, _ in lanes], dtype=np.intp),
            np.array([lane.start[0] for _, lane in lanes], dtype=float),
            np.array([lane.start[1] for _, lane in lanes], dtype=float),
            np.array([lane.end[0] for _, lane in lanes], dtype=float),
            np.array([lane.end[1] for _, lane in lanes], dtype=float),
            np.array([lane.end_fixed for _, lane in lanes], dtype=bool),
        )

    def rank(self, query: Query) -> Ranking:
        cfg = self.config
        hl, hw = self._hl, self._hw
        bx, by = query.ball
        n_robots = len(query.robots)
        rx = np.array([r.x for r in query.robots])
        ry = np.array([r.y for r in query.robots])
        n_opp = len(query.opponents)
        ox = np.array([o[0] for o in query.opponents])
        oy = np.array([o[1] for o in query.opponents])

        u = (bx - self._ball_x) / self._tau_x
        v = (by - self._ball_y) / self._tau_y
        q_all = u * u + v * v

        parts: list[tuple] = []
        for g in self._groups:
            if g.n > n_robots or g.k > n_opp:
                continue
            rows = np.flatnonzero(q_all[g.start : g.stop] < 1.0)
            if rows.size == 0:
                continue
            glob = rows + g.start
            offx = bx - self._ball_x[glob]
            offy = by - self._ball_y[glob]
            q = q_all[glob]

            # robots to roles
            ax = np.clip(g.role_x[rows] + offx[:, None], -hl, hl)
            ay = np.clip(g.role_y[rows] + offy[:, None], -hw, hw)
            dx = ax[:, :, None] - rx
            dy = ay[:, :, None] - ry
            dist = np.sqrt(dx * dx + dy * dy)  # (m, n, R)
            perms = permutations(n_robots, g.n)
            acc = dist[:, 0, perms[:, 0]]
            for j in range(1, g.n):
                col = dist[:, j, perms[:, j]]
                acc = acc + col if cfg.cost == "total" else np.maximum(acc, col)
            best = acc.argmin(axis=1)
            cost = acc[np.arange(rows.size), best]
            keep = cost <= cfg.max_cost

            # opponents to case opponents
            opp_best = np.zeros(rows.size, dtype=np.intp)
            if g.k:
                cx = np.clip(g.opp_x[rows] + offx[:, None], -hl, hl)
                cy = np.clip(g.opp_y[rows] + offy[:, None], -hw, hw)
                ou = (ox - cx[:, :, None]) / g.opp_tx[rows][:, :, None]
                ov = (oy - cy[:, :, None]) / g.opp_ty[rows][:, :, None]
                qo = ou * ou + ov * ov  # (m, k, P)
                qo = np.where(qo < 1.0, qo, np.inf)
                operms = permutations(n_opp, g.k)
                tot = 0.0 + qo[:, 0, operms[:, 0]]
                for j in range(1, g.k):
                    tot = tot + qo[:, j, operms[:, j]]
                opp_best = tot.argmin(axis=1)
                q_opp = tot[np.arange(rows.size), opp_best]
                keep &= np.isfinite(q_opp)
                q = q + q_opp

            # free lanes
            if n_opp and g.lane_row.size:
                slot = np.full(g.stop - g.start, -1, dtype=np.intp)
                slot[rows[keep]] = np.flatnonzero(keep)
                lane_slot = slot[g.lane_row]
                sel = np.flatnonzero(lane_slot >= 0)
                if sel.size:
                    ls = lane_slot[sel]
                    loffx, loffy = offx[ls], offy[ls]
                    sx = np.clip(g.lane_sx[sel] + loffx, -hl, hl)
                    sy = np.clip(g.lane_sy[sel] + loffy, -hw, hw)
                    fixed = g.lane_fixed[sel]
                    ex = np.where(fixed, g.lane_ex[sel], np.clip(g.lane_ex[sel] + loffx, -hl, hl))
                    ey = np.where(fixed, g.lane_ey[sel], np.clip(g.lane_ey[sel] + loffy, -hw, hw))
                    vx = (ex - sx)[:, None]
                    vy = (ey - sy)[:, None]
                    length2 = vx * vx + vy * vy
                    px = ox - sx[:, None]
                    py = oy - sy[:, None]
                    with np.errstate(divide="ignore", invalid="ignore"):
                        t = (px * vx + py * vy) / length2
                    perp_x = px - t * vx
                    perp_y = py - t * vy
                    along = t * np.sqrt(length2)
                    clearance = np.sqrt(perp_x * perp_x + perp_y * perp_y) - (
                        cfg.lane_half_width + cfg.lane_widening * along
                    )
                    blocked = ((t > 0.0) & (t <= 1.0) & (clearance < 0.0)).any(axis=1)
                    keep[ls[blocked]] = False

            if not keep.any():
                continue
            perm_rows = perms[best[keep]]
            opp_rows = operms[opp_best[keep]] if g.k else np.empty((int(keep.sum()), 0), dtype=np.intp)
            parts.append((glob[keep], g.n, cost[keep], q[keep], perm_rows, opp_rows))

        if not parts:
            empty = np.empty(0, dtype=np.intp)
            return Ranking(self, query, empty, empty, np.empty(0), np.empty(0),
                           np.empty((0, 4), np.intp), np.empty((0, 4), np.intp))
        glob = np.concatenate([p[0] for p in parts])
        n_arr = np.concatenate([np.full(p[0].size, p[1], dtype=np.intp) for p in parts])
        cost = np.concatenate([p[2] for p in parts])
        q = np.concatenate([p[3] for p in parts])
        perm = np.full((glob.size, 4), -1, dtype=np.intp)
        opp = np.full((glob.size, 4), -1, dtype=np.intp)
        at = 0
        for p in parts:
            m = p[0].size
            perm[at : at + m, : p[4].shape[1]] = p[4]
            opp[at : at + m, : p[5].shape[1]] = p[5]
            at += m
        order = np.lexsort((self._id_rank[glob], q, cost, -n_arr))
        return Ranking(
            self, query, self._order[glob[order]], n_arr[order], cost[order], q[order], perm[order], opp[order]
        )

    def retrieve(self, query: Query, top: int | None = None) -> list[Candidate]:
        """The ranked candidates (all, or the first ``top``); same answer as the reference implementation."""
        return self.rank(query).candidates(top)
