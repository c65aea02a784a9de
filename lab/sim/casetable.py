"""Which plays fail and why: a per-case table of case executions (``cases_by_id`` in ``game --json``,
``casecoord cases stats LOG``, ``casecoord cases try``).

An execution is the coordinator's record of one retrieved case (its id, the robots in role order, the outcome
and who decided it); the robots' own outcomes say why a robot aborted: which of its actions timed out, why the
case was lost. Both engines give the same rows (the in-process engine from its objects, the daemons from their
reports), and so do logs, so that one function makes the table for all of them.
"""

from __future__ import annotations

import re
from collections import Counter
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

from casecoord.cases.library import Library

ABORTS = ("timeout", "network", "lost_case")
_ROBOT_ABORTED = re.compile(r"robot (\S+) aborted")

Row = dict[str, Any]


def execution_rows(records: Iterable[Sequence[Any]], library: Library) -> list[Row]:
    """Rows of coordinator records given as ``(exec_id, case_id, robots, started, outcome, origin, detail,
    ended)`` (the retriever daemon's report form); ``roles`` is the role of each robot, in the same order."""
    rows = []
    for exec_id, case_id, robots, started, outcome, origin, detail, ended in records:
        entry = library.by_id.get(case_id)
        rows.append({"event": "execution", "t": round(float(started), 3), "exec_id": exec_id, "case": case_id,
                     "robots": list(robots), "roles": list(entry.case.roles[:len(robots)]) if entry else [],
                     "outcome": outcome, "origin": origin, "detail": detail, "ended": round(float(ended), 3)})
    return rows


def outcome_rows(outcomes: Mapping[str, Iterable[Sequence[Any]]]) -> list[Row]:
    """Rows of each robot's outcomes given as ``(exec_id, case_id, outcome, origin, t, detail)`` (the robot
    daemon's report form)."""
    return [{"event": "outcome", "t": round(float(t), 3), "robot": rid, "exec_id": exec_id, "case": case_id,
             "outcome": outcome, "origin": origin, "detail": detail}
            for rid, rows in outcomes.items() for exec_id, case_id, outcome, origin, t, detail in rows]


def engine_rows(engine: Any) -> tuple[list[Row], list[Row]]:
    """The execution and outcome rows of an in-process engine (:class:`lab.sim.engine.Engine`)."""
    records = [(r.exec_id, r.case_id, r.robots, r.started, r.outcome, r.origin, r.detail, r.ended)
               for r in engine.coordinator.records]
    outcomes = {rid: [(o.exec_id, o.case_id, o.outcome, o.origin, o.t, o.detail) for o in b.outcomes]
                for rid, b in engine.brains.items()}
    return execution_rows(records, engine.library), outcome_rows(outcomes)


def transition_rows(engine: Any) -> list[Row]:
    return [{"t": tr.t, "event": "transition", "robot": tr.robot, "from": tr.old, "to": tr.new, "why": tr.why}
            for tr in engine.transitions()]


def _key(row: Row) -> tuple[Any, Any, Any]:
    return (row.get("trial"), row.get("mode"), row.get("exec_id"))


def reason(execution: Row, outcomes: Iterable[Row]) -> str | None:
    """Why an execution failed, as a coach reads it: the role of the robot that aborted and its reason (``tm2:
    action 2 (receive) took too long``), or the coordinator's (``coordinator: the ball left the case's scope``).
    None for a success or an execution still running. ``outcomes``: the robots' outcomes of this execution."""
    if execution["outcome"] in ("success", ""):
        return None
    role_of = dict(zip(execution["robots"], execution["roles"], strict=False))
    m = _ROBOT_ABORTED.fullmatch(execution["detail"])
    if m is None:
        return f"coordinator: {execution['detail']}"
    rid = m.group(1)
    who = role_of.get(rid, f"robot {rid}")
    if execution["outcome"] == "refused":
        return f"{who}: refused the assignment (another library, or an unknown case)"
    own = [o for o in outcomes if o["robot"] == rid and o["origin"] == rid and not o["detail"].startswith("aborted")]
    return f"{who}: {own[0]['detail'] if own else 'aborted'}"


def _failures(entry: Row) -> int:
    return sum(entry["aborted"].values())


def cases_by_id(executions: Iterable[Row], outcomes: Iterable[Row]) -> dict[str, Row]:
    """For each case id: retrieved, succeeded, aborted by outcome, running (at the end) and the reasons of the
    failures by outcome; the plays that failed most come first."""
    by_exec: dict[tuple[Any, Any, Any], list[Row]] = {}
    for o in outcomes:
        by_exec.setdefault(_key(o), []).append(o)
    table: dict[str, Row] = {}
    for ex in executions:
        entry = table.setdefault(ex["case"], {"retrieved": 0, "succeeded": 0, "aborted": dict.fromkeys(ABORTS, 0),
                                              "running": 0, "reasons": {}})
        entry["retrieved"] += 1
        outcome = ex["outcome"]
        if outcome == "success":
            entry["succeeded"] += 1
        elif not outcome:
            entry["running"] += 1
        else:
            entry["aborted"][outcome] = entry["aborted"].get(outcome, 0) + 1
            why = reason(ex, by_exec.get(_key(ex), []))
            reasons = entry["reasons"].setdefault(outcome, {})
            reasons[why] = reasons.get(why, 0) + 1
    for entry in table.values():
        entry["reasons"] = {k: dict(sorted(v.items(), key=lambda kv: (-kv[1], kv[0])))
                            for k, v in sorted(entry["reasons"].items(), key=lambda kv: -sum(kv[1].values()))}
    order = sorted(table, key=lambda cid: (-_failures(table[cid]), table[cid]["succeeded"] / table[cid]["retrieved"],
                                           cid))
    return {cid: table[cid] for cid in order}


def totals(table: Mapping[str, Row]) -> Row:
    """The game's case totals (``started``, ``succeeded``, ``aborted`` by outcome) from a per-case table."""
    aborted: Counter[str] = Counter(dict.fromkeys(ABORTS, 0))
    for entry in table.values():
        aborted.update(entry["aborted"])
    return {"started": sum(e["retrieved"] for e in table.values()),
            "succeeded": sum(e["succeeded"] for e in table.values()),
            "aborted": {k: v for k, v in aborted.items() if k in ABORTS or v},
            "running": sum(e["running"] for e in table.values())}


_FIELDS = {  # what a log's records must hold for the tables, and of which type
    "execution": {"t": (int, float), "case": str, "robots": list, "roles": list, "outcome": str, "detail": str},
    "outcome": {"robot": str, "outcome": str, "origin": str, "detail": str},
    "field": {"t": (int, float), "kind": str},
}


def check_record(row: Row, where: str) -> None:
    """Raise ``ValueError`` naming ``where`` when a record the tables use lacks a field or has a wrong type."""
    for name, kind in _FIELDS.get(row.get("event"), {}).items():
        if name not in row:
            raise ValueError(f"{where}: {row['event']} record without {name!r}")
        if not isinstance(row[name], kind) or isinstance(row[name], bool):
            raise ValueError(f"{where}: {row['event']} record: {name!r} is {row[name]!r}")


def from_log(rows: Iterable[Row]) -> dict[str, dict[str, Row]]:
    """The per-case tables of a game or trials log, by mode (a trials log's is ``trials``); ``ValueError`` when
    a record is malformed or none is an execution."""
    executions: dict[str, list[Row]] = {}
    outcomes: list[Row] = []
    for n, r in enumerate(rows, 1):
        check_record(r, f"record {n}")
        if r.get("event") == "execution":
            group = r.get("mode") or ("trials" if "trial" in r else "game")
            executions.setdefault(group, []).append(r)
        elif r.get("event") == "outcome":
            outcomes.append(r)
    if not executions:
        raise ValueError("no case executions in it (an implicit-only game, or a log from before casecoord logged "
                         "them: play the game again with --log)")
    return {group: cases_by_id(rows_, outcomes) for group, rows_ in executions.items()}


RESET_WINDOW = 1.0  # s: a failed execution retrieved this close to the ball being put back at the centre


def near_resets(rows: Iterable[Row]) -> dict[str, dict[str, int]]:
    """For each mode of a game log, the failed executions of each case that were retrieved within
    :data:`RESET_WINDOW` of the referee putting the ball back at the centre (the log's field events): the robots'
    ball estimates still lag the jump then, and a play that ``cases try`` finds sound can fail."""
    resets: dict[str, list[float]] = {}
    failed: list[Row] = []
    for r in rows:
        if r.get("event") == "field" and r.get("kind") == "reset":
            resets.setdefault(r.get("mode") or "game", []).append(r["t"])
        elif r.get("event") == "execution" and r["outcome"] not in ("success", ""):
            failed.append(r)
    out: dict[str, dict[str, int]] = {}
    for ex in failed:
        mode = ex.get("mode") or "game"
        if mode in resets and any(abs(ex["t"] - t) <= RESET_WINDOW for t in resets[mode]):
            counts = out.setdefault(mode, {})
            counts[ex["case"]] = counts.get(ex["case"], 0) + 1
    return {m: out.get(m, {}) for m in resets}


def worst(table: Mapping[str, Row], n: int = 3) -> list[str]:
    """One line for each of the ``n`` plays that failed most (those that failed at all)."""
    lines = []
    for cid, e in list(table.items())[:n]:
        if not _failures(e):
            break
        top = max(((k, why, c) for k, v in e["reasons"].items() for why, c in v.items()), key=lambda x: x[2])
        lines.append(f"{cid}: {_failures(e)} of {e['retrieved']} failed, most often {top[0]} ({top[1]}) x{top[2]}")
    return lines


def print_table(table: Mapping[str, Row], title: str, near_reset: Mapping[str, int] | None = None) -> None:
    """The per-case table, worst plays first, each failing play's reasons under it (and, from a game log, how many
    of its failures were retrieved as the ball was put back at the centre)."""
    t = totals(table)
    ab = ", ".join(f"{k} {v}" for k, v in t["aborted"].items())
    print(f"{title}: {t['started']} case executions of {len(table)} cases: {t['succeeded']} succeeded; aborted: "
          f"{ab}; running at the end: {t['running']}")
    width = max([len("case"), *map(len, table)])
    extra = sorted({k for e in table.values() for k in e["aborted"]} - set(ABORTS))
    heads = [*ABORTS, *extra]
    print(f"{'case':<{width}}  {'retrieved':>9}  {'succeeded':>9}  " + "  ".join(f"{h:>9}" for h in heads)
          + f"  {'success':>7}")
    for cid, e in table.items():
        share = 100 * e["succeeded"] / e["retrieved"]
        print(f"{cid:<{width}}  {e['retrieved']:>9}  {e['succeeded']:>9}  "
              + "  ".join(f"{e['aborted'].get(h, 0):>9}" for h in heads) + f"  {share:>5.0f} %")
        for outcome, reasons in e["reasons"].items():
            for why, count in reasons.items():
                print(f"{'':<4}{count:>3} x {outcome:<9} {why}")
        if near_reset and near_reset.get(cid):
            print(f"{'':<4}({near_reset[cid]} of its failures retrieved within {RESET_WINDOW:g} s of the ball being "
                  "put back at the centre)")
    if near_reset is not None:
        failed = sum(_failures(e) for e in table.values())
        print(f"failures retrieved within {RESET_WINDOW:g} s of the ball being put back at the centre: "
              f"{sum(near_reset.values())} of {failed}")
