"""What a run looks like, for people watching it: the HTML replay (:mod:`lab.watch.replay`), the Foxglove scenes of
the logs (:mod:`lab.watch.foxglove`) and the live view (``casecoord view``) draw the same scene.

Sans-IO. A :class:`SceneRecorder` keeps one team's run: the robots and the ball a few times per second, and
every event (state machine transitions, case executions with their roles, adapted positions and planned lanes,
the READY and GO barriers, aborts with their reason, kicks and the referee's classes). It is fed by the
in-process engine (:class:`EngineFeed`) or by the team's Zenoh samples (:class:`ZenohFeed`: the lab's games
over the daemons, ``casecoord up``, the live view). :meth:`SceneRecorder.data` is the JSON the replay embeds
(docs/watching.md, "The scene data"); :class:`Timeline` reads it back at any time, :meth:`SceneRecorder.now` gives
the latest state. Units: mm, radians, seconds of the team's clock.
"""

from __future__ import annotations

import bisect
import json
import math
from collections import Counter, deque
from collections.abc import Callable, Iterable, Mapping, MutableSequence, Sequence
from dataclasses import dataclass
from typing import Any

from casecoord.cases.library import Library
from casecoord.cases.model import MIRROR_SUFFIX
from casecoord.config.coordination import CoordinationConfig
from casecoord.config.field import FieldConfig, FieldGeometry
from casecoord.config.teamfile import COORDINATOR
from casecoord.domain.machines import CoordinatorState
from casecoord.domain.percepts import ContractError, decode_perception
from casecoord.net.bus import Bus, Inbox
from casecoord.net.transport import decode_signed
from casecoord.protocol.messages import (
    ENDED_PHASES,
    Abort,
    Assign,
    Done,
    Go,
    Message,
    Ready,
    Rejected,
    Status,
    TeamState,
)
from casecoord.retrieval.plan import plan_case

FORMAT = "casecoord.scene/1"
SHOT_COLOURS = {"pass": "#fff176", "to_goal": "#ff5252", "free": "#b0bec5"}
CLASS_NAMES = {"pass": "kick to pass", "to_goal": "kick to goal", "free": "free ball"}
LANE_KINDS = ("pass", "shoot", "kick", "dribble")
KEPT_EVENTS = frozenset({"out", "goal", "penalty_area", "reset", "score", "goal_scored", "run"})
TRAIL_S = 3.0
OPEN_MAX = 180.0  # s: a case still open this long after its Assign ended unheard (the live view lets it go)
BAD_REASONS = 32  # distinct reasons counted for unreadable payloads; the rest are "other"


@dataclass(slots=True)
class RobotView:
    id: str
    side: str  # own | opponent
    x: float
    y: float
    theta: float
    state: str | None = None
    role: str | None = None


@dataclass
class Snapshot:
    """The scene at one time."""

    t: float
    ball: tuple[float, float] | None
    trail: list[tuple[float, float]]
    robots: list[RobotView]
    execution: dict[str, Any] | None  # an element of the data's "executions", the one running at t
    counters: dict[str, int]
    coordinator: str | None = None  # the coordinator's state


def _list(limit: int | None) -> MutableSequence[Any]:
    return deque(maxlen=limit) if limit else []


class SceneRecorder:
    """One team's run (one mode of a game, or trials one after the other). ``limit``: keep only the newest
    ``limit`` items of each list (the live view, which runs for days)."""

    def __init__(self, name: str, label: str, robots: Iterable[tuple[str, str]], library: Library | None,
                 config: FieldConfig, coord: CoordinationConfig | None = None, every: float = 0.2,
                 limit: int | None = None) -> None:
        self.name, self.label = name, label
        self.robots: list[tuple[str, str]] = list(robots)
        self._index = {rid: i for i, (rid, _) in enumerate(self.robots)}
        self.library, self.config, self.coord = library, config, coord or CoordinationConfig()
        self.every = every
        self.summary: dict[str, Any] = {}
        self.frames: MutableSequence[list[Any]] = _list(limit)
        self.states: MutableSequence[list[Any]] = _list(limit)
        self.executions: MutableSequence[dict[str, Any]] = _list(limit)
        self.barriers: MutableSequence[list[Any]] = _list(limit)
        self.aborts: MutableSequence[dict[str, Any]] = _list(limit)
        self.kicks: MutableSequence[dict[str, Any]] = _list(limit)
        self.events: MutableSequence[dict[str, Any]] = _list(limit)
        self.t = 0.0
        self.next_sample = -math.inf
        self.poses: dict[str, tuple[float, float, float]] = {}
        self.ball_at: tuple[float, float] | None = None
        self.state: dict[str, str] = {}
        self._open: dict[int, dict[str, Any]] = {}  # running executions by exec id
        self._barriers: set[tuple[int, str, str]] = set()
        self._aborted: dict[tuple[int, str], None] = {}  # the newest aborts (a robot's may follow the case's end)
        self._kick_at: dict[float, dict[str, Any]] = {}
        self._case_of: dict[int, str] = {}  # the case of each execution seen lately (a robot's late abort)
        self.counters: Counter[str] = Counter()
        self.unknown_cases = 0
        self._trail: deque[tuple[float, float, float]] = deque(maxlen=64)

    # --- feeding --------------------------------------------------------------------------------------------

    def clock(self, t: float) -> None:
        self.t = max(self.t, t)

    def pose(self, t: float, robot: str, x: float, y: float, theta: float, side: str = "own") -> None:
        if robot not in self._index:
            self._index[robot] = len(self.robots)
            self.robots.append((robot, side))
        self.clock(t)
        self.poses[robot] = (x, y, theta)

    def ball(self, t: float, x: float | None, y: float | None) -> None:
        self.clock(t)
        self.ball_at = None if x is None or y is None else (x, y)

    def sample(self, t: float | None = None) -> bool:
        """A frame of the poses and the ball, when ``every`` seconds have passed since the last one."""
        t = self.t if t is None else t
        if t < self.next_sample:
            return False
        self.next_sample = t + self.every - 1e-9
        ball = self.ball_at
        row: list[Any] = [round(t, 3), None if ball is None else round(ball[0]),
                          None if ball is None else round(ball[1])]
        for rid, _ in self.robots:
            p = self.poses.get(rid)
            row += [None, None, None] if p is None else [round(p[0]), round(p[1]), round(p[2], 2)]
        self.frames.append(row)
        if ball is not None:
            self._trail.append((t, ball[0], ball[1]))
        return True

    def transition(self, t: float, robot: str, old: str, new: str, why: str = "") -> None:
        self.clock(t)
        self.states.append([round(t, 3), robot, old, new, why])
        self.state[robot] = new

    def assign(self, t: float, exec_id: int, case_id: str, robots: tuple[str, ...], ball: tuple[float, float],
               ) -> dict[str, Any] | None:
        """A case execution starts (an Assign; repeats of one are ignored). Its roles, adapted positions and
        lanes come from the library, as the robots plan them."""
        old = self._open.get(exec_id)
        if old is not None and old["case"] == case_id and tuple(old["roles"].values()) == tuple(robots):
            return None  # a retransmission
        self.clock(t)
        if self._open:  # one case at a time: an older one whose end was not seen is over
            self.close_open(t, "its end was not seen before the next case started")
        ex: dict[str, Any] = {"exec": exec_id, "case": case_id, "t": round(t, 3), "ended": None, "outcome": "",
                              "origin": "", "detail": "", "roles": {}, "targets": {}, "lanes": [],
                              "ready": None, "go": None, "ball": [round(ball[0]), round(ball[1])]}
        entry = self.library.by_id.get(case_id) if self.library is not None else None
        if entry is None:
            self.unknown_cases += 1
            ex["roles"] = {f"tm{i}": r for i, r in enumerate(robots, 1)}
        else:
            roles = list(entry.case.roles)
            ex["roles"] = dict(zip(roles, robots, strict=False))
            plans = plan_case(entry, ball, self.config, self.coord)
            for role, rid in ex["roles"].items():
                plan = plans[role]
                x, y, th = plan.start
                ex["targets"][rid] = [round(x), round(y), round(th, 3)]
                pos = (x, y)
                for a in plan.actions:
                    if a.kind in LANE_KINDS and a.target is not None:
                        ex["lanes"].append({"robot": rid, "role": role, "kind": a.kind,
                                            "from": [round(pos[0]), round(pos[1])],
                                            "to": [round(a.target[0]), round(a.target[1])]})
                    if a.kind in ("go_to", "dribble") and a.target is not None:
                        pos = a.target
                    elif a.kind == "get_ball":
                        pos = ball
        for key in [k for k in self._aborted if k[0] == exec_id]:  # an id used again (a coordinator restarted)
            del self._aborted[key]
        self.executions.append(ex)
        self._open[exec_id] = ex
        self._case_of[exec_id] = case_id
        if len(self._case_of) > 64:
            self._case_of.pop(next(iter(self._case_of)))
        self.counters["cases started"] += 1
        return ex

    def barrier(self, t: float, exec_id: int, kind: str, robot: str) -> None:
        """READY (a robot at its position) or GO (the coordinator's go) of the running case; repeats, and the
        barriers of a case not running (late, or its Assign unheard), are ignored."""
        if (exec_id, kind, robot) in self._barriers or exec_id not in self._open:
            return
        self._barriers.add((exec_id, kind, robot))
        self.clock(t)
        self.barriers.append([round(t, 3), exec_id, kind, robot])
        ex = self._open.get(exec_id)
        if ex is None:
            return
        if kind == "GO" and ex["go"] is None:
            ex["go"] = round(t, 3)
        elif kind == "READY" and all((exec_id, "READY", r) in self._barriers for r in ex["roles"].values()):
            ex["ready"] = round(t, 3)

    def abort(self, t: float, robot: str, exec_id: int, reason: str, detail: str = "") -> None:
        if (exec_id, robot) in self._aborted:
            return
        self._aborted[(exec_id, robot)] = None
        if len(self._aborted) > 256:
            self._aborted.pop(next(iter(self._aborted)))
        self.clock(t)
        self.aborts.append({"t": round(t, 3), "robot": robot, "exec": exec_id,
                            "case": self._case_of.get(exec_id), "reason": reason, "detail": detail})

    def end(self, t: float, exec_id: int, outcome: str, origin: str = "", detail: str = "") -> None:
        ex = self._open.pop(exec_id, None)
        if ex is None:
            return
        self.clock(t)
        ex.update(ended=round(t, 3), outcome=outcome, origin=origin, detail=detail)
        self.counters["cases succeeded" if outcome == "success" else "cases aborted"] += 1
        self._barriers.clear()  # one case at a time

    def close_open(self, t: float, why: str) -> None:
        """Forget the executions still running (their end was not seen), without an outcome."""
        for ex in self._open.values():
            ex.update(ended=round(t, 3), detail=why)
        self._open.clear()
        self._barriers.clear()
        self._aborted.clear()

    def field_event(self, e: dict[str, Any]) -> None:
        """An event of the field (``fieldsim.world.Event.as_dict()``): kicks, the referee's classes, outs..."""
        kind, t = e.get("kind"), float(e.get("t", self.t))
        self.clock(t)
        robots = [str(r) for r in e.get("robots", [])]
        if kind == "kick":
            k = {"t": round(t, 3), "robot": robots[0] if robots else None, "type": e.get("type"),
                 "from": e.get("from"), "to": None, "class": None, "until": None}
            self.kicks.append(k)
            self._kick_at[round(t, 4)] = k
            if len(self._kick_at) > 64:
                self._kick_at.pop(next(iter(self._kick_at)))
        elif kind == "classified":
            cls = e.get("class")
            k = self._kick_at.pop(round(float(e.get("kicked_at", -1.0)), 4), None)
            if k is not None:
                k.update({"class": cls, "to": e.get("ball"), "until": round(t, 3)})
            if cls in SHOT_COLOURS:
                self.counters[CLASS_NAMES[cls]] += 1
        elif kind in KEPT_EVENTS:
            why = e.get("why") or e.get("line") or e.get("area") or e.get("goal") or e.get("team") or ""
            self.events.append({"t": round(t, 3), "kind": kind, "robots": robots, "why": str(why)})

    def note(self, t: float, kind: str, why: str) -> None:
        """An event of the list that the field did not make (a trial's start)."""
        self.events.append({"t": round(t, 3), "kind": kind, "robots": [], "why": why})

    # --- reading --------------------------------------------------------------------------------------------

    def data(self) -> dict[str, Any]:
        return {"name": self.name, "label": self.label, "summary": self.summary,
                "robots": [{"id": r, "side": s} for r, s in self.robots], "every": self.every,
                "frames": list(self.frames), "states": list(self.states), "executions": list(self.executions),
                "barriers": list(self.barriers), "aborts": list(self.aborts), "kicks": list(self.kicks),
                "events": list(self.events)}

    def now(self) -> Snapshot:
        ex = next(reversed(self._open.values()), None) if self._open else None
        if ex is not None and self.t - ex["t"] > OPEN_MAX:  # its end was not heard
            self.close_open(self.t, f"no end heard within {OPEN_MAX:g} s")
            ex = None
        robots = []
        for rid, side in self.robots:
            p = self.poses.get(rid)
            if p is not None:
                robots.append(RobotView(rid, side, p[0], p[1], p[2], self.state.get(rid),
                                        _role_of(ex, rid)))
        trail = [(x, y) for t, x, y in self._trail if t >= self.t - TRAIL_S]
        return Snapshot(self.t, self.ball_at, trail, robots, ex, dict(self.counters), self.state.get(COORDINATOR))


def _role_of(ex: dict[str, Any] | None, rid: str) -> str | None:
    if ex is None:
        return None
    return next((role for role, r in ex["roles"].items() if r == rid), None)


class Timeline:
    """One team's scene data read back: the scene at any time (the last frame at or before it)."""

    def __init__(self, team: dict[str, Any]) -> None:
        self.team = team
        self.robots = [(r["id"], r["side"]) for r in team["robots"]]
        self.frames = team["frames"]
        self._ft = [f[0] for f in self.frames]
        self._states: dict[str, tuple[list[float], list[str]]] = {}
        for t, robot, _, new, _ in team["states"]:
            ts, ss = self._states.setdefault(robot, ([], []))
            ts.append(t)
            ss.append(new)
        self.executions = sorted(team["executions"], key=lambda e: e["t"])
        self._et = [e["t"] for e in self.executions]
        self._counted: list[tuple[float, str]] = sorted(
            [(k["until"], CLASS_NAMES[k["class"]]) for k in team["kicks"] if k.get("class") in CLASS_NAMES]
            + [(e["t"], "cases started") for e in self.executions]
            + [(e["ended"], "cases succeeded" if e["outcome"] == "success" else "cases aborted")
               for e in self.executions if e["ended"] is not None])
        self._ct = [c[0] for c in self._counted]

    @property
    def start(self) -> float:
        return self._ft[0] if self._ft else 0.0

    @property
    def end(self) -> float:
        return self._ft[-1] if self._ft else 0.0

    def state_at(self, robot: str, t: float) -> str | None:
        ts, ss = self._states.get(robot, ((), ()))
        i = bisect.bisect_right(ts, t)
        return ss[i - 1] if i else None

    def execution_at(self, t: float) -> dict[str, Any] | None:
        i = bisect.bisect_right(self._et, t)
        for ex in reversed(self.executions[max(0, i - 4):i]):
            if ex["ended"] is None or ex["ended"] >= t:
                return ex
        return None

    def at(self, t: float) -> Snapshot:
        i = bisect.bisect_right(self._ft, t)
        row = self.frames[i - 1] if i else None
        ex = self.execution_at(t)
        robots = []
        if row is not None:
            for k, (rid, side) in enumerate(self.robots):
                x, y, th = [*row[3 + 3 * k: 6 + 3 * k], None, None, None][:3]
                if x is not None:
                    robots.append(RobotView(rid, side, x, y, th, self.state_at(rid, t), _role_of(ex, rid)))
        ball = None if row is None or row[1] is None else (row[1], row[2])
        lo = bisect.bisect_left(self._ft, t - TRAIL_S)
        trail = [(f[1], f[2]) for f in self.frames[lo:i] if f[1] is not None]
        counters = Counter(name for _, name in self._counted[:bisect.bisect_right(self._ct, t)])
        return Snapshot(t, ball, trail, robots, ex, dict(counters), self.state_at(COORDINATOR, t))


def size_text(n: int) -> str:
    """A file's size as a person reads it."""
    return f"{n / 1e6:.1f} MB" if n >= 100_000 else f"{max(1, round(n / 1000))} kB"


def scene_json(title: str, geometry: FieldGeometry, teams: list[dict[str, Any]],
               summary: dict[str, Any] | None = None) -> dict[str, Any]:
    """The whole scene of a run: the field, and one or more teams' :meth:`SceneRecorder.data`."""
    return {"format": FORMAT, "title": title, "summary": summary or {}, "field": geometry.model_dump(),
            "colours": SHOT_COLOURS, "classes": CLASS_NAMES, "teams": teams}


# --- feeds ------------------------------------------------------------------------------------------------


class FieldFeed:
    """Feeds a recorder from a simulated field (:class:`fieldsim.field.Simulation`): its events, every robot's
    pose and the ball; call :meth:`step` after each of its frames. ``offset``: added to every time (runs one after
    the other)."""

    def __init__(self, sim: Any, recorder: SceneRecorder, offset: float = 0.0) -> None:
        self.sim, self.rec, self.offset = sim, recorder, offset
        world = sim.world
        self._who = list(enumerate(world.ids))
        sides = ["own" if s == 0 else "opponent" for s in world.team]
        for i, rid in self._who:
            recorder.pose(offset, rid, world.x[i], world.y[i], world.th[i], sides[i])

    def step(self, events: Sequence[Any]) -> None:
        """The field's new events (``fieldsim.world.Event``) since the last step."""
        rec, off = self.rec, self.offset
        for e in events:
            d = e.as_dict()
            d["t"] = d["t"] + off
            if "kicked_at" in d:
                d["kicked_at"] = round(d["kicked_at"] + off, 4)
            rec.field_event(d)
        t = self.sim.t + off
        if t >= rec.next_sample:
            w = self.sim.world
            for i, rid in self._who:
                rec.pose(t, rid, w.x[i], w.y[i], w.th[i])
            rec.ball(t, w.bx, w.by)
            rec.sample(t)


class EngineFeed:
    """Feeds a recorder from an in-process engine (:class:`lab.sim.engine.Engine`): its machines' transitions, the
    executions and aborts, the messages of the barriers, and the field (:class:`FieldFeed`); call :meth:`step`
    after each of its frames. ``offset``: added to every time (trials one after the other)."""

    def __init__(self, engine: Any, recorder: SceneRecorder, offset: float = 0.0) -> None:
        self.eng, self.rec, self.offset = engine, recorder, offset
        self._machines = [engine.coordinator, *engine.brains.values()]
        self._seen = [0] * len(self._machines)
        self._outcomes = {rid: 0 for rid in engine.brains}
        self._records = 0
        self._events = 0
        self.field = FieldFeed(engine.sim, recorder, offset)
        engine.watch = self.message

    def message(self, t: float, src: str, msg: Message) -> None:
        t += self.offset
        rec = self.rec
        if isinstance(msg, Assign):
            self._ends()  # the last case's end first, if it came in this frame
            case = msg.case + (MIRROR_SUFFIX if msg.mirror else "")
            rec.assign(t, msg.exec_id, case, msg.robots, msg.ball)
        elif isinstance(msg, Ready):
            rec.barrier(t, msg.exec_id, "READY", msg.sender)
        elif isinstance(msg, Go):
            rec.barrier(t, msg.exec_id, "GO", COORDINATOR)

    def _ends(self) -> None:
        records = self.eng.coordinator.records
        for r in records[max(0, self._records - 1):]:
            if r.outcome and r.exec_id in self.rec._open:
                self.rec.end(r.ended + self.offset, r.exec_id, r.outcome, r.origin, r.detail)
        self._records = len(records)

    def step(self) -> None:
        eng, rec, off = self.eng, self.rec, self.offset
        for k, m in enumerate(self._machines):
            trs = m.transitions
            if len(trs) > self._seen[k]:
                for tr in trs[self._seen[k]:]:
                    rec.transition(tr.t + off, tr.robot, tr.old, tr.new, tr.why)
                self._seen[k] = len(trs)
        for rid, b in eng.brains.items():
            if len(b.outcomes) > self._outcomes[rid]:
                for o in b.outcomes[self._outcomes[rid]:]:
                    if o.outcome != "success":
                        rec.abort(o.t + off, rid, o.exec_id, o.outcome, o.detail)
                self._outcomes[rid] = len(b.outcomes)
        self._ends()
        self.field.step(eng.events[self._events:])
        self._events = len(eng.events)


def keys_to_subscribe(keys: Any) -> list[str]:
    """What :class:`ZenohFeed` takes: fieldsim's true states and clock, perceptions, team states and the
    coordination messages (``keys``: :class:`casecoord.net.bus.Keys`)."""
    return [keys.field, keys.clock, keys.perception("*"), keys.team_state("*"), keys.coord("*", "*")]


class ZenohFeed:
    """Feeds a recorder from the team's Zenoh samples; never raises on a bad payload (counted in :attr:`bad`).

    Poses: fieldsim's true states (``field``) where fieldsim runs, else each robot's perception (its believed
    pose), else its team states (a real field whose perceptions stay on the robots). The ball: fieldsim's, else
    the retriever robot's perception or team state. States: the team states; executions: the coordination
    messages (an execution ends with the coordinator's Done for all, its Abort or its Status). When the team's
    clock goes back (fieldsim restarted, the next trial), later times are shifted so that the scene's time
    keeps growing, and a ``restart`` event marks the place."""

    def __init__(self, recorder: SceneRecorder, keys: Any, key: bytes | None = None,
                 retriever: str | None = None, on_time: Callable[[float], None] | None = None) -> None:
        self.rec, self.keys, self.key, self.retriever = recorder, keys, key, retriever
        self._decode = decode_signed
        self.root = keys.root + "/"
        self.bad: Counter[str] = Counter()
        self.taken: Counter[str] = Counter()
        self.source = "none"  # where the poses come from: field | perception | team
        self.on_time = on_time
        self.offset = 0.0
        self.last = -math.inf
        self.restarts = 0
        self.inbox: Any = None  # the subscription's inbox, where a shell keeps it (its overflow: samples dropped)

    def take(self, key_expr: str, payload: bytes) -> None:
        try:
            self._take(str(key_expr), bytes(payload))
        except Exception as exc:  # a watcher never dies of what it reads
            self._bad(type(exc).__name__)

    def _bad(self, reason: str) -> None:
        """Count a payload it could not read; a forger's endless variety of reasons goes under "other"."""
        self.bad[reason if reason in self.bad or len(self.bad) < BAD_REASONS else "other"] += 1

    def _take(self, key_expr: str, payload: bytes) -> None:
        if not key_expr.startswith(self.root):
            self._bad("foreign key")
            return
        parts = key_expr[len(self.root):].split("/")
        kind = parts[0]
        self.taken[kind] += 1
        rec = self.rec
        if kind == "field":
            self._field(json.loads(payload))
        elif kind == "clock":
            c = json.loads(payload)
            if self.source != "field":
                rec.clock(self._t(c["t"]))
        elif kind == "perception" and len(parts) == 2:
            self._perception(parts[1], payload)
        elif (kind == "team" and len(parts) == 2) or (kind == "coord" and len(parts) == 3):
            self._message(self._decode(self.key, key_expr, payload))
        else:
            self._bad("unknown key")

    def _t(self, t: float) -> float:
        """The team's time ``t`` on the scene's clock."""
        t = float(t) + self.offset
        if not math.isfinite(t):
            raise ValueError("a time that is not finite")
        if t < self.last - 1.0:
            self.restarts += 1
            self.offset += self.last - t + 1.0
            t = self.last + 1.0
            self.rec.note(t, "restart", "the team's clock started again (fieldsim restarted, or a new trial)")
            self.rec.close_open(t, "the team's clock started again")
            self.rec.next_sample = -math.inf
        self.last = max(self.last, t)
        if self.on_time is not None:
            self.on_time(t)
        return t

    def _field(self, d: dict[str, Any]) -> None:
        rec = self.rec
        t = self._t(d["t"])
        self.source = "field"
        for rid, x, y, th, side in d["robots"]:
            rec.pose(t, str(rid), float(x), float(y), float(th), str(side))
        b = d.get("ball")
        rec.ball(t, *(b if b else (None, None)))
        for e in d.get("events", []):
            e = {**e, "t": float(e["t"]) + self.offset}
            if "kicked_at" in e:
                e["kicked_at"] = round(float(e["kicked_at"]) + self.offset, 4)
            rec.field_event(e)
        rec.sample(t)

    def _perception(self, rid: str, payload: bytes) -> None:
        try:
            p = decode_perception(payload)
        except ContractError:
            self._bad("perception")
            return
        if p.robot != rid:
            self._bad("perception under another robot's key")
            return
        if self.source == "field":
            return
        self.source = "perception"
        rec = self.rec
        t = self._t(p.t)
        rec.pose(t, rid, p.x, p.y, p.theta)
        if p.ball is not None and (self.retriever is None or rid == self.retriever):
            rec.ball(t, *p.ball)
        rec.sample(t)

    def _message(self, m: Message | Rejected) -> None:
        rec = self.rec
        if isinstance(m, Rejected):
            self._bad(m.reason.split(" (", 1)[0][:60])
            return
        t = rec.t
        if isinstance(m, TeamState):
            if self.source in ("none", "team"):
                self.source = "team"
                t = self._t(m.t)
                rec.pose(t, m.sender, m.x, m.y, m.theta)
                if m.ball is not None and (self.retriever is None or m.sender == self.retriever):
                    rec.ball(t, *m.ball)
                rec.sample(t)
            old = rec.state.get(m.sender)
            if old != m.state:
                rec.transition(t, m.sender, old or "", m.state, "team state")
        elif isinstance(m, Assign):
            if rec.assign(t, m.exec_id, m.case + (MIRROR_SUFFIX if m.mirror else ""), m.robots, m.ball):
                self._coordinator(t, CoordinatorState.WAIT_SYNC, "Assign sent")
        elif isinstance(m, Ready):
            rec.barrier(t, m.exec_id, "READY", m.sender)
        elif isinstance(m, Go):
            rec.barrier(t, m.exec_id, "GO", COORDINATOR)
            self._coordinator(t, CoordinatorState.EXECUTE, "all Ready: Go")
        elif isinstance(m, Abort):
            rec.abort(t, m.sender, m.exec_id, m.reason, f"decided by {m.origin}")
            if m.sender == COORDINATOR:
                self._ended(t, m.exec_id, m.reason, m.origin, f"decided by {m.origin}")
        elif isinstance(m, Done) and m.sender == COORDINATOR and m.all_done:
            self._ended(t, m.exec_id, "success", COORDINATOR, "every robot done")
        elif isinstance(m, Status) and m.phase in ENDED_PHASES:
            self._ended(t, m.exec_id, "success" if m.phase == "ended" else m.phase, COORDINATOR, f"status {m.phase}")

    def _ended(self, t: float, exec_id: int, outcome: str, origin: str, detail: str) -> None:
        if exec_id in self.rec._open:
            self.rec.end(t, exec_id, outcome, origin, detail)
            self._coordinator(t, CoordinatorState.INIT, "abort" if outcome != "success" else "all Done")

    def _coordinator(self, t: float, state: str, why: str) -> None:
        """The coordinator's state as its messages show it (it sends no team state): WAIT_SYNC after an Assign,
        EXECUTE after its Go, INIT after the end; its SEARCH and RETRIEVE are not seen."""
        old = self.rec.state.get(COORDINATOR, "")
        if old != state:
            self.rec.transition(t, COORDINATOR, old, state, f"{why} (from its messages)")


def execution_record(ex: Mapping[str, Any]) -> dict[str, Any]:
    """A scene's execution as the logs' execution records have it (without the planned geometry)."""
    return {"t": ex["t"], "exec_id": ex["exec"], "case": ex["case"], "robots": list(ex["roles"].values()),
            "roles": list(ex["roles"]), "outcome": ex["outcome"], "origin": ex["origin"], "detail": ex["detail"],
            "ended": ex["ended"]}


def scene_rows(data: dict[str, Any], tag: bool = False) -> list[dict[str, Any]]:
    """The log records (lab.watch.logs) a scene holds: transitions, executions, the robots' aborts and the field's
    kicks and events; with several teams or ``tag``, each row names its team as ``mode``."""
    rows: list[dict[str, Any]] = []
    many = tag or len(data["teams"]) > 1
    for team in data["teams"]:
        tag = {"mode": team["name"]} if many else {}
        rows += [{"t": t, "event": "transition", "robot": r, "from": old, "to": new, "why": why, **tag}
                 for t, r, old, new, why in team["states"]]
        for ex in team["executions"]:
            row = execution_record(ex)
            rows.append({**row, "event": "execution", "ended": row["ended"] if row["ended"] is not None else 0.0,
                         **tag})
        rows += [{"t": a["t"], "event": "outcome", "robot": a["robot"], "exec_id": a["exec"], "case": a["case"],
                  "outcome": a["reason"], "origin": a["robot"], "detail": a["detail"], **tag}
                 for a in team["aborts"] if a["robot"] != COORDINATOR]
        for k in team["kicks"]:
            rows.append({"t": k["t"], "event": "field", "kind": "kick", "robots": [k["robot"]], "type": k["type"],
                         "from": k["from"], **tag})
            if k["class"] is not None:
                rows.append({"t": k["until"], "event": "field", "kind": "classified", "robots": [k["robot"]],
                             "class": k["class"], "kicked_at": k["t"], "ball": k["to"], **tag})
        rows += [{**e, "event": "field", **tag} for e in team["events"]]
    return sorted(rows, key=lambda r: r["t"])


def subscribe_scene(bus: Bus, feed: ZenohFeed, perceptions: bool = False, maxlen: int = 4096) -> Inbox:
    """Subscribe the keys a :class:`lab.watch.scene.ZenohFeed` takes into one bounded inbox (kept as ``feed.inbox``;
    its overflow counts the samples dropped); ``perceptions``: also every robot's perception, for a field
    without fieldsim (a few hundred samples a second)."""
    inbox = None
    for key in keys_to_subscribe(feed.keys):
        if perceptions or "/perception/" not in key:
            inbox = bus.subscribe(key, maxlen=maxlen, inbox=inbox)
    feed.inbox = inbox
    return inbox


async def watch_scene(bus: Bus, feed: Any, perceptions: bool = False) -> None:
    """Feed a :class:`lab.watch.scene.ZenohFeed` from the team's keys (:func:`subscribe_scene`) until cancelled."""
    inbox = subscribe_scene(bus, feed, perceptions)
    while True:
        for key_expr, data in await inbox.get(timeout=0.5):
            feed.take(key_expr, data)


def drain_scene(feed: Any) -> None:
    """What a feed's inbox holds now, into the feed."""
    inbox = getattr(feed, "inbox", None)
    if inbox is not None:
        for key_expr, data in inbox.drain():
            feed.take(key_expr, data)


def reconcile_scene(scene: Any, records: list[Any], outcomes: dict[str, list[Any]] | None = None,
                    offset: float = 0.0) -> None:
    """The coordinator's own records and the robots' outcomes (their final reports) complete what the messages
    said of each execution and abort: the outcome, who decided it and why (an Abort carries only its reason)."""
    detail = {(rid, o[0], o[1]): o[5] for rid, os_ in (outcomes or {}).items() for o in os_}
    for a in scene.aborts:
        a["detail"] = detail.get((a["robot"], a["exec"], a["case"])) or a["detail"]
    by_id: dict[int, list[Any]] = {}
    for r in records:
        by_id.setdefault(r[0], []).append(r)
    for ex in scene.executions:
        for r in by_id.get(ex["exec"], []):
            if r[1] == ex["case"] and abs(r[3] + offset - ex["t"]) < 2.0:
                ex.update(outcome=r[4] or ex["outcome"], origin=r[5] or ex["origin"], detail=r[6] or ex["detail"],
                          ended=round(r[7] + offset, 3) if r[4] else ex["ended"])
                break
