"""Experiment logs: every message sent, received and dropped, every state machine transition, every case
execution (the coordinator's record: case id, robots and roles, outcome, who decided it and why) and every
robot's outcome of one (why it aborted: which action timed out, why the case was lost); game logs also hold the
field's events (kicks, classified kicks, outs, kicks to goal, the ball put back at the centre).

``.mcap`` files use JSON message encoding with JSON schemas, one topic per record kind (``/messages``,
``/transitions``, ``/executions``, ``/outcomes``, ``/field``, ``/trials``), so Foxglove opens them; any other
suffix gives JSON lines. Given the run's scene (``lab.watch.scene.scene_json``), an ``.mcap`` log also holds what
Foxglove draws, in its own schemas (protobuf): ``/scene`` (a ``foxglove.SceneUpdate`` per frame, 5 Hz; with two
teams one topic per team, ``/cbr/scene`` and ``/implicit/scene``, on the same clock as their rows),
``/scene/field`` (the field's lines, once), ``/tf`` (the frame ``field``) and ``/log`` (``foxglove.Log``: every
transition, case start and end, and abort). :func:`read_log` reads the JSON records of either back (it skips
the scene), and :func:`analyze` recomputes experiment 1's table from a log alone.
"""

from __future__ import annotations

import bisect
import heapq
import json
import struct
from collections import Counter
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import foxglove.messages as fm
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.writer import Writer

from casecoord.domain.machines import CoordinatorState
from lab.watch import foxglove as fx
from lab.watch.scene import Timeline

TOPICS = {"sent": "/messages", "received": "/messages", "dropped": "/messages", "transition": "/transitions",
          "trial": "/trials", "execution": "/executions", "outcome": "/outcomes", "field": "/field"}
_SCHEMAS = {
    "/messages": {"type": "object", "title": "casecoord.Message", "properties": {
        "t": {"type": "number"}, "event": {"enum": ["sent", "received", "dropped"]}, "from": {"type": "string"},
        "to": {"type": "string"}, "type": {"type": "string"}, "exec_id": {"type": ["integer", "null"]},
        "bytes": {"type": "integer"}, "trial": {"type": "integer"}, "mode": {"type": "string"}}},
    "/transitions": {"type": "object", "title": "casecoord.Transition", "properties": {
        "t": {"type": "number"}, "robot": {"type": "string"}, "from": {"type": "string"}, "to": {"type": "string"},
        "why": {"type": "string"}, "trial": {"type": "integer"}, "mode": {"type": "string"}}},
    "/executions": {"type": "object", "title": "casecoord.Execution", "properties": {
        "t": {"type": "number"}, "exec_id": {"type": "integer"}, "case": {"type": "string"},
        "robots": {"type": "array", "items": {"type": "string"}},
        "roles": {"type": "array", "items": {"type": "string"}},
        "outcome": {"type": "string"}, "origin": {"type": "string"}, "detail": {"type": "string"},
        "ended": {"type": "number"}, "trial": {"type": "integer"}, "mode": {"type": "string"}}},
    "/outcomes": {"type": "object", "title": "casecoord.RobotOutcome", "properties": {
        "t": {"type": "number"}, "robot": {"type": "string"}, "exec_id": {"type": "integer"},
        "case": {"type": "string"}, "outcome": {"type": "string"}, "origin": {"type": "string"},
        "detail": {"type": "string"}, "trial": {"type": "integer"}, "mode": {"type": "string"}}},
    "/field": {"type": "object", "title": "casecoord.FieldEvent", "properties": {
        "t": {"type": "number"}, "kind": {"type": "string"}, "robots": {"type": "array", "items": {"type": "string"}},
        "mode": {"type": "string"}}},
    "/trials": {"type": "object", "title": "casecoord.Trial", "properties": {
        "t": {"type": "number"}, "trial": {"type": "integer"}, "case": {"type": ["string", "null"]},
        "outcome": {"type": "string"}, "detail": {"type": "string"}}},
    "/other": {"type": "object", "title": "casecoord.Record"},
}
TRIAL_SPAN = 1000.0  # seconds of log time reserved for each trial, so that times stay in order


def write_log(path: str | Path, rows: list[dict[str, Any]], scene: dict[str, Any] | None = None) -> Path:
    """Write ``rows`` as an MCAP log (``.mcap``) or JSON lines (any other suffix); ``scene``: the run's scene
    JSON, drawn in an MCAP log's Foxglove topics (JSON lines leave it out)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.suffix != ".mcap":
        with path.open("w") as fh:
            for row in rows:
                fh.write(json.dumps(row) + "\n")
        return path

    with path.open("wb") as fh:
        writer = Writer(fh)
        writer.start(profile="", library="casecoord")
        channels = {}
        for topic, schema in _SCHEMAS.items():
            sid = writer.register_schema(schema["title"], "jsonschema", json.dumps(schema).encode())
            channels[topic] = writer.register_channel(topic, "json", sid)
        ordered = sorted(rows, key=lambda r: (r.get("trial", 0), r.get("t", 0.0)))
        streams = [((int((row.get("trial", 0) * TRIAL_SPAN + row.get("t", 0.0)) * 1e9),
                     channels[TOPICS.get(row.get("event", ""), "/other")], json.dumps(row).encode())
                    for row in ordered)]
        if scene is not None:
            streams += _scene_streams(writer, scene)
        for seq, (ns, channel, data) in enumerate(heapq.merge(*streams, key=lambda m: m[0])):
            writer.add_message(channel, log_time=ns, publish_time=ns, sequence=seq, data=data)
        writer.finish()
    return path


SCENE_EVERY = 0.2  # seconds between two scene messages in a log (5 Hz)


def _scene_streams(writer: Any, scene: dict[str, Any]) -> list[Iterator[tuple[int, int, bytes]]]:
    """The Foxglove topics of a scene, each a stream of (log time in ns, channel, data) in time order."""
    def channel(topic: str, message: Any) -> int:
        schema = message.get_schema()
        sid = writer.register_schema(schema.name, schema.encoding, schema.data)
        return writer.register_channel(topic, "protobuf", sid)

    teams = scene.get("teams", [])
    field = scene["field"]
    clocks = [_log_clock(team) for team in teams]
    start = min((clock(team["frames"][0][0]) for clock, team in zip(clocks, teams, strict=True)
                 if team.get("frames")), default=0.0)
    ns0 = int(start * 1e9)
    streams: list[Iterator[tuple[int, int, bytes]]] = [
        iter([(ns0, channel("/tf", fm.FrameTransform), fx.frame_transform(start).encode())]),
        iter([(ns0, channel("/scene/field", fm.SceneUpdate), fx.field_update(field, start).encode())])]
    log_channel = channel("/log", fm.Log)
    entries = []
    for clock, team in zip(clocks, teams, strict=True):
        topic = "/scene" if len(teams) == 1 else f"/{team['name']}/scene"
        streams.append(_team_scenes(Timeline(team), team, field, channel(topic, fm.SceneUpdate), clock))
        entries.append((int(clock(t) * 1e9), log_channel, log.encode())
                       for t, log in fx.log_entries(team, "" if len(teams) == 1 else f"{team['name']}/"))
    streams.append(heapq.merge(*entries, key=lambda m: m[0]))
    return streams


def _team_scenes(timeline: Any, team: dict[str, Any], field: dict[str, Any], channel: int,
                 clock: Callable[[float], float]) -> Iterator[tuple[int, int, bytes]]:
    last = None
    for frame in team.get("frames", []):
        t = frame[0]
        if last is not None and t < last + SCENE_EVERY - 1e-6:
            continue
        last = t
        yield int(clock(t) * 1e9), channel, fx.scene_update(timeline.at(t), field).encode()


def _log_clock(team: dict[str, Any]) -> Callable[[float], float]:
    """Scene times on the log's clock. Trials put their runs one after the other in the scene (a ``run`` event
    at each start) but each at ``trial * TRIAL_SPAN`` in the log's rows: the k-th run goes to the k-th span."""
    starts = [e["t"] for e in team.get("events", []) if e.get("kind") == "run"]

    def clock(t: float) -> float:
        if not starts or t < starts[0]:
            return t
        k = bisect.bisect_right(starts, t) - 1
        return k * TRIAL_SPAN + (t - starts[k])

    return clock


def read_log(path: str | Path) -> list[dict[str, Any]]:
    """The records of a log; raises ``OSError`` when it cannot be read and ``ValueError`` (naming the line or
    record) when it is not a log: not MCAP, not JSON, or a record that is not a JSON object."""
    path = Path(path)
    if path.suffix != ".mcap":
        rows = []
        for n, line in enumerate(path.read_text(errors="replace").splitlines(), 1):
            if line.strip():
                rows.append(_record(line, f"line {n}"))
        return rows

    with path.open("rb") as fh:
        try:
            return [_record(m.data, f"record {n}")
                    for n, (_, c, m) in enumerate(make_reader(fh).iter_messages(), 1) if c.message_encoding == "json"]
        except (McapError, struct.error, EOFError) as exc:
            raise ValueError(f"not a readable MCAP file ({type(exc).__name__}: {exc or 'truncated'})") from None


def _record(data: str | bytes, where: str) -> dict[str, Any]:
    try:
        row = json.loads(data)
    except (ValueError, UnicodeDecodeError) as exc:
        raise ValueError(f"{where}: not JSON ({exc})") from None
    if not isinstance(row, dict):
        raise ValueError(f"{where}: expected a JSON object, got {type(row).__name__}")
    return row


def analyze(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Experiment 1's table from the messages and transitions alone (the trial summaries are not used).

    A trial's outcome is the coordinator's: the reason it gives when it leaves an execution for INIT. A trial
    whose coordinator never started an execution counts as a timeout, as the trials command does.
    """
    trials: dict[int, str | None] = {}
    traffic: Counter[str] = Counter()
    for r in rows:
        k = r.get("trial", 0)
        trials.setdefault(k, None)
        if r.get("event") == "transition" and r.get("robot") == "c" and r.get("to") == CoordinatorState.INIT \
                and r.get("from") in (CoordinatorState.WAIT_SYNC, CoordinatorState.EXECUTE) and trials[k] is None:
            reason = r.get("why", "").split(":", 1)[0]
            trials[k] = "network" if reason == "refused" else reason
        elif r.get("event") in ("sent", "dropped"):
            traffic[r["event"]] += 1
    counts = Counter(v or "timeout" for v in trials.values())
    return {"trials": len(trials), "succeeded": counts["success"],
            "failed": {k: counts[k] for k in ("timeout", "network", "lost_case")}, "messages": dict(traffic)}
