"""Vectorised retrieval over the whole library with numpy.

Arrays are built once per library: for each robot count R a layout holds every case with at most R roles, in
groups of equal opponent count, so one query costs a fixed number of numpy calls per group plus work
proportional to its ball candidates. The arithmetic follows the reference implementation operation by
operation, so both give bit-identical costs and the same ranking.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from casecoord.cases.library import Library
from casecoord.config import RetrievalConfig
from casecoord.retrieval.common import Candidate, Query, permutations, similarity


@dataclass(slots=True)
class _Group:
    """Cases with the same number of opponents, roles padded to the query's robot count; case index last."""

    k: int  # case opponents
    start: int  # slice of the layout's arrays
    stop: int
    role_x: np.ndarray  # (R, M); padding roles are masked out by ``slot``
    role_y: np.ndarray
    slot: np.ndarray  # (R, 1, M) 1.0 for a real role, 0.0 for padding
    opp_x: np.ndarray  # (k, M) case opponents and their scopes
    opp_y: np.ndarray
    opp_tx: np.ndarray
    opp_ty: np.ndarray
    lane_row: np.ndarray  # (L,) group-local case row of each lane
    lane_sx: np.ndarray  # (L,)
    lane_sy: np.ndarray
    lane_ex: np.ndarray
    lane_ey: np.ndarray
    lane_fixed: np.ndarray  # (L,) bool: the end is a goal point, not adapted


@dataclass(slots=True)
class _Layout:
    """Every case with at most R roles, for queries with R robots.

    A case with n < R roles gets R - n padding roles at distance 0 from every robot, so one set of full
    permutations of the R robots serves all cases: the first minimal full permutation starts with the first
    minimal selection of n robots, and adding 0.0 leaves the cost bit-identical.
    """

    case: np.ndarray  # library entry of each row
    n: np.ndarray
    id_rank: np.ndarray
    ball_x: np.ndarray
    ball_y: np.ndarray
    tau_x: np.ndarray
    tau_y: np.ndarray
    groups: list[_Group]


_DENSE = 256  # groups up to this size are evaluated whole: cheaper than gathering their candidates


@dataclass(slots=True)
class Ranking:
    """The candidates of one query as arrays in evaluation order, and ``order``, best first.

    :meth:`candidates` turns the first ones into :class:`Candidate` objects.
    """

    retriever: Retriever
    query: Query
    entry: np.ndarray  # index into the library's entries
    n: np.ndarray
    cost: np.ndarray
    q: np.ndarray
    perm: np.ndarray  # (C, R) robot index for each role slot
    opp: np.ndarray | None  # (C, 4) problem opponent per case opponent, -1 padded; None without opponents
    order: np.ndarray

    def __len__(self) -> int:
        return len(self.order)

    def candidates(self, top: int | None = None) -> list[Candidate]:
        entries = self.retriever.library.entries
        robots = self.query.robots
        bx, by = self.query.ball
        out = []
        for i in self.order[:top].tolist():
            case = entries[int(self.entry[i])].case
            n = int(self.n[i])
            q = float(self.q[i])
            perm = self.perm[i].tolist()
            opp = () if self.opp is None else tuple(self.opp[i, : len(case.problem.opponents)].tolist())
            out.append(
                Candidate(
                    case.id, n, float(self.cost[i]), q, similarity(q),
                    tuple((case.roles[j], robots[perm[j]].id) for j in range(n)),
                    (bx - case.problem.ball.x, by - case.problem.ball.y),
                    opp,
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
        size = len(entries)
        cases = [e.case for e in entries]
        n = np.array([len(c.roles) for c in cases], dtype=np.intp)
        k = np.array([len(c.problem.opponents) for c in cases], dtype=np.intp)
        roles = np.zeros((2, 4, size))  # x/y, role, case
        opp = np.ones((4, 4, size))  # x/y/tau_x/tau_y, opponent, case
        for i, c in enumerate(cases):
            for j, r in enumerate(c.roles):
                roles[:, j, i] = (c.problem.teammates[r].x, c.problem.teammates[r].y)
            for j, (o, t) in enumerate(zip(c.problem.opponents, c.scope.opponents, strict=True)):
                opp[:, j, i] = (o.x, o.y, t.tau_x, t.tau_y)
        ball = np.array(
            [(c.problem.ball.x, c.problem.ball.y, c.scope.ball.tau_x, c.scope.ball.tau_y) for c in cases]
        ).reshape(size, 4).T
        rank_of = {cid: r for r, cid in enumerate(sorted(e.id for e in entries))}
        id_rank = np.array([rank_of[e.id] for e in entries], dtype=np.intp)
        lanes = [(i, lane) for i, e in enumerate(entries) for lane in e.play.lanes]
        lane_case = np.array([i for i, _ in lanes], dtype=np.intp)
        lane_xy = np.array([(*ln.start, *ln.end) for _, ln in lanes], dtype=float).reshape(len(lanes), 4).T
        lane_fixed = np.array([ln.end_fixed for _, ln in lanes], dtype=bool)

        def c(a: np.ndarray) -> np.ndarray:
            return np.ascontiguousarray(a)

        self._layouts: dict[int, _Layout] = {}
        for robots in range(1, 5):
            rows = np.flatnonzero(n <= robots)
            rows = rows[np.lexsort((rows, k[rows]))]  # by opponent count, then library order
            row_of = np.full(size, -1, dtype=np.intp)
            row_of[rows] = np.arange(rows.size)
            slot = (np.arange(robots)[:, None] < n[rows][None, :]).astype(float)[:, None, :]
            groups = []
            for kk in np.unique(k[rows]).tolist():
                at = np.flatnonzero(k[rows] == kk)
                g0, g1 = int(at[0]), int(at[-1]) + 1
                sel = rows[g0:g1]
                lsel = np.flatnonzero((row_of[lane_case] >= g0) & (row_of[lane_case] < g1))
                groups.append(_Group(
                    kk, g0, g1,
                    c(roles[0, :robots][:, sel]), c(roles[1, :robots][:, sel]), c(slot[:, :, g0:g1]),
                    *(c(opp[f, :kk][:, sel]) for f in range(4)),
                    row_of[lane_case[lsel]] - g0,
                    *(c(lane_xy[f, lsel]) for f in range(4)),
                    lane_fixed[lsel],
                ))
            self._layouts[robots] = _Layout(
                rows, n[rows], id_rank[rows], *(c(ball[f, rows]) for f in range(4)), groups
            )

    def rank(self, query: Query) -> Ranking:
        cfg = self.config
        total = cfg.cost == "total"
        hl, hw = self._hl, self._hw
        n_robots = len(query.robots)
        lay = self._layouts[n_robots]
        bx, by = query.ball
        rx = np.array([r.x for r in query.robots])[:, None]  # (R, 1)
        ry = np.array([r.y for r in query.robots])[:, None]
        n_opp = len(query.opponents)
        ox = np.array([o[0] for o in query.opponents])
        oy = np.array([o[1] for o in query.opponents])
        perms = permutations(n_robots, n_robots)

        u = (bx - lay.ball_x) / lay.tau_x
        v = (by - lay.ball_y) / lay.tau_y
        q_all = u * u + v * v

        parts: list[tuple] = []
        for g in lay.groups:
            if g.k > n_opp:
                continue
            q_group = q_all[g.start : g.stop]
            if g.stop - g.start <= _DENSE:
                # small group: evaluate every case (views, no gathers) and filter at the end
                rows: np.ndarray | slice = slice(None)
                glob: np.ndarray | slice = slice(g.start, g.stop)
                m = g.stop - g.start
                valid = q_group < 1.0
                if not valid.any():
                    continue
            else:
                rows = np.nonzero(q_group < 1.0)[0]
                if rows.size == 0:
                    continue
                glob = rows + g.start
                m = rows.size
                valid = None
            offx = bx - lay.ball_x[glob]  # (m,)
            offy = by - lay.ball_y[glob]
            q = q_all[glob]

            # robots to roles
            ax = np.minimum(np.maximum(g.role_x[:, rows] + offx, -hl), hl)  # (R roles, m)
            ay = np.minimum(np.maximum(g.role_y[:, rows] + offy, -hw), hw)
            dx = ax[:, None, :] - rx  # (R roles, R robots, m)
            dy = ay[:, None, :] - ry
            dist = np.sqrt(dx * dx + dy * dy) * g.slot[:, :, rows]
            acc = dist[0, perms[:, 0]]  # (P, m)
            for j in range(1, n_robots):
                col = dist[j, perms[:, j]]
                acc = acc + col if total else np.maximum(acc, col)
            best = acc.argmin(axis=0)
            cost = acc[best, np.arange(m)]
            keep = cost <= cfg.max_cost
            if valid is not None:
                keep &= valid

            # opponents to case opponents
            opp_rows = None
            if g.k:
                cx = np.minimum(np.maximum(g.opp_x[:, rows] + offx, -hl), hl)  # (k, m)
                cy = np.minimum(np.maximum(g.opp_y[:, rows] + offy, -hw), hw)
                ou = (ox[None, :, None] - cx[:, None, :]) / g.opp_tx[:, rows][:, None, :]  # (k, P, m)
                ov = (oy[None, :, None] - cy[:, None, :]) / g.opp_ty[:, rows][:, None, :]
                qo = ou * ou + ov * ov
                qo = np.where(qo < 1.0, qo, np.inf)
                operms = permutations(n_opp, g.k)
                tot = 0.0 + qo[0, operms[:, 0]]  # (Pk, m)
                for j in range(1, g.k):
                    tot = tot + qo[j, operms[:, j]]
                opp_best = tot.argmin(axis=0)
                q_opp = tot[opp_best, np.arange(m)]
                keep &= np.isfinite(q_opp)
                q = q + q_opp
                opp_rows = np.full((m, 4), -1, dtype=np.intp)
                opp_rows[:, : g.k] = operms[opp_best]

            # free lanes
            if n_opp and g.lane_row.size:
                slot = np.full(g.stop - g.start, -1, dtype=np.intp)
                slot[np.arange(g.stop - g.start)[rows][keep]] = np.flatnonzero(keep)
                lane_slot = slot[g.lane_row]
                sel = np.flatnonzero(lane_slot >= 0)
                if sel.size:
                    ls = lane_slot[sel]
                    loffx, loffy = offx[ls], offy[ls]
                    sx = np.minimum(np.maximum(g.lane_sx[sel] + loffx, -hl), hl)
                    sy = np.minimum(np.maximum(g.lane_sy[sel] + loffy, -hw), hw)
                    fixed = g.lane_fixed[sel]
                    ex = np.where(fixed, g.lane_ex[sel], np.minimum(np.maximum(g.lane_ex[sel] + loffx, -hl), hl))
                    ey = np.where(fixed, g.lane_ey[sel], np.minimum(np.maximum(g.lane_ey[sel] + loffy, -hw), hw))
                    vx = (ex - sx)[:, None]  # (l, 1)
                    vy = (ey - sy)[:, None]
                    length2 = vx * vx + vy * vy
                    px = ox - sx[:, None]  # (l, P)
                    py = oy - sy[:, None]
                    with np.errstate(divide="ignore", invalid="ignore"):  # a zero-length lane gives NaN: ignored
                        t = (px * vx + py * vy) / length2
                        perp_x = px - t * vx
                        perp_y = py - t * vy
                        along = t * np.sqrt(length2)
                        clearance = np.sqrt(perp_x * perp_x + perp_y * perp_y) - (
                            cfg.lane_half_width + cfg.lane_widening * along
                        )
                        blocked = ((t > 0.0) & (t <= 1.0) & (clearance < 0.0)).any(axis=1)
                    keep[ls[blocked]] = False

            kept = np.nonzero(keep)[0]
            if kept.size:
                at = kept + g.start if valid is not None else glob[kept]
                parts.append((at, cost[kept], q[kept], best[kept], None if opp_rows is None else opp_rows[kept]))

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
        n_arr = lay.n[glob]
        order = np.lexsort((lay.id_rank[glob], q, cost, -n_arr)) if glob.size > 1 else np.arange(glob.size)
        return Ranking(self, query, lay.case[glob], n_arr, cost, q, perms[best], opp, order)

    def retrieve(self, query: Query, top: int | None = None) -> list[Candidate]:
        """The ranked candidates (all, or the first ``top``); same answer as the reference implementation."""
        return self.rank(query).candidates(top)
