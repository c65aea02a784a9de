"""``casecoord view``: a team's game live in Foxglove, over the Foxglove WebSocket server of the foxglove sdk.

It joins the team's Zenoh network as a listener (the team config's ``[bus]``, as ``lab``), feeds what it hears to
a bounded :class:`lab.watch.scene.SceneRecorder` (:class:`lab.watch.scene.ZenohFeed`: fieldsim's true states
where fieldsim runs, else the robots' perceptions, else their team states) and publishes, for any Foxglove that
connects:

* ``/scene`` (``foxglove.SceneUpdate``, 10 Hz), ``/scene/field`` (the field's lines) and ``/tf``;
* ``/log`` (``foxglove.Log``: transitions, case starts and ends, aborts);
* ``/executions`` and ``/transitions`` (JSON, as in the logs), ``/status`` (JSON: the clock, the robots seen,
  samples taken, dropped and refused, slow clients).

Nothing here can slow the team down: Zenoh's callbacks only append to a bounded inbox (the oldest sample goes
when the view falls behind, and is counted), and the sdk's server keeps a bounded queue per client (the oldest
message goes when a client stops reading; it says so in its log, which the view counts). Zenoh client sessions
reconnect by themselves when the router restarts; fieldsim's restarts shift the scene's clock (ZenohFeed).
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import signal
import socket
import sys
import time
from collections.abc import Mapping
from typing import Any

import foxglove
from foxglove.channels import FrameTransformChannel, LogChannel, SceneUpdateChannel

from casecoord.net.bus import Bus, Keys, leave_process
from casecoord.net.node import join_bus, team_or_say
from lab.watch import foxglove as fx
from lab.watch.scene import SceneRecorder, ZenohFeed, execution_record, subscribe_scene
from lab.watch.status import status_line

SCENE_HZ = 10.0
STATUS_EVERY = 1.0  # s between two /status messages
FIELD_EVERY = 2.0  # s between two /scene/field and /tf messages (for clients that connect later)
PRINT_EVERY = 5.0  # s between two status lines on stdout
LIMIT = 2000  # items kept per list of the recorder
SEEN = 4 * LIMIT  # keys kept of the transitions and aborts handed out
INBOX = 8192  # samples waiting for the view, at most
PERCEPTIONS_AFTER = 3.0  # s without fieldsim's states before the robots' perceptions are subscribed too
PROTOCOL = "foxglove.sdk.v1"


class SdkLog(logging.Handler):
    """The foxglove sdk's log: counts the clients whose queue overflowed, prints warnings in one line."""

    def __init__(self) -> None:
        super().__init__(logging.INFO)
        self.outbox_full = 0
        self.clients = 0

    def emit(self, record: logging.LogRecord) -> None:
        text = record.getMessage()
        if "outbox" in text and "full" in text:
            self.outbox_full += 1
        elif text.startswith("Registered client"):
            self.clients += 1
        elif text.startswith("Unregistered client"):
            self.clients = max(0, self.clients - 1)
        if record.levelno >= logging.WARNING:
            print(f"view: foxglove: {text}", file=sys.stderr, flush=True)


def _sdk_log() -> SdkLog:
    handler = SdkLog()
    logger = logging.getLogger("foxglove")
    logger.addHandler(handler)
    logger.propagate = False
    logger.setLevel(logging.INFO)
    foxglove.set_log_level("INFO")
    return handler


def fresh(items: Any, seen: dict[Any, None], key: Any) -> list[Any]:
    """The items at the end of a growing (bounded) deque that ``seen`` does not hold yet, oldest first; they are
    added to ``seen``, which keeps the newest :data:`SEEN` keys."""
    out = []
    for item in reversed(items):
        k = key(item)
        if k in seen:
            break
        out.append(item)
    for item in reversed(out):
        seen[key(item)] = None
    while len(seen) > SEEN:
        del seen[next(iter(seen))]
    return out[::-1]


def status(rec: Any, feed: Any, inbox: Any, sdk: SdkLog, bus: Bus) -> dict[str, Any]:
    """What ``/status`` says."""
    return {"t": round(rec.t, 3), "source": feed.source, "robots": {r: rec.state.get(r) for r, _ in rec.robots},
            "seen": sorted(rec.poses), "taken": sum(feed.taken.values()), "taken_by_kind": dict(feed.taken),
            "dropped": inbox.overflow if inbox is not None else 0, "bad": sum(feed.bad.values()),
            "bad_by_reason": dict(feed.bad), "restarts": feed.restarts, "clients": sdk.clients,
            "client_queue_overflows": sdk.outbox_full, "connected": bus.connected()}


def view_line(s: Mapping[str, Any]) -> str:
    return "view: " + status_line(s["t"], s["robots"], f"from {s['source']}", f"taken {s['taken']}",
                                  f"dropped {s['dropped']}", f"bad {s['bad']}",
                                  f"clients {s['clients']} (queue overflows {s['client_queue_overflows']})",
                                  *(() if s["connected"] else ("(no link to the router)",)))


def execution_row(ex: Mapping[str, Any]) -> dict[str, Any]:
    """An execution as ``/executions`` shows it: the logs' record, and when its barriers passed."""
    return {**execution_record(ex), "ready": ex.get("ready"), "go": ex.get("go")}


def bind_problem(host: str, port: int) -> tuple[int, str] | None:
    """Why the server could not listen on ``host:port``, with the exit code (None: it can): 2 for a name that
    does not resolve, 3 (as the router) for an address this host does not have or a port taken."""
    try:
        infos = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM, flags=socket.AI_PASSIVE)
    except (socket.gaierror, UnicodeError, OverflowError) as exc:
        return 2, f"not an address or a name this host resolves ({exc})"
    family, kind, proto, _, address = infos[0]
    with socket.socket(family, kind, proto) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind(address)
        except OSError as exc:
            return 3, f"cannot listen there ({exc.strerror or exc})"
    return None


def view(args: Any) -> int:
    """``casecoord view``; exit 0 on Ctrl-C or SIGTERM, 2 for a config that cannot work, 3 when the network
    cannot be joined or the port cannot be listened on."""
    who = "casecoord view"
    team = team_or_say(args.config, who)
    if team is None:
        return 2
    problem = bind_problem(args.host, args.port)
    if problem is not None:  # before joining the team: not after a wait for the router
        print(f"{who}: --host {args.host} --port {args.port}: {problem[1]}", file=sys.stderr)
        return problem[0]

    async def main() -> int:
        stop = asyncio.Event()
        loop = asyncio.get_running_loop()
        for sig in (signal.SIGTERM, signal.SIGINT):
            loop.add_signal_handler(sig, stop.set)
        keys = Keys(team.name)
        rec = SceneRecorder(team.name, f"team {team.name}", [(r, "own") for r in team.file.team.robots],
                            team.library, team.field, team.coord, limit=LIMIT)
        feed = ZenohFeed(rec, keys, team.key, team.file.team.retriever)
        bus = Bus(team.file.bus, identity="lab")
        failed = await join_bus(bus, stop, who)
        if failed is not None:
            return failed
        sdk = _sdk_log()
        ctx = foxglove.Context()
        try:
            server = foxglove.start_server(name=f"casecoord view: team {team.name}", host=args.host, port=args.port,
                                           context=ctx, message_backlog_size=args.queue)
        except Exception as exc:  # the sdk raises its own error types for a taken or foreign address
            print(f"{who}: cannot listen on {args.host}:{args.port}: {exc}", file=sys.stderr)
            await bus.close()
            return 3
        scene = SceneUpdateChannel("/scene", context=ctx)
        field = SceneUpdateChannel("/scene/field", context=ctx)
        tf = FrameTransformChannel("/tf", context=ctx)
        log = LogChannel("/log", context=ctx)
        executions = foxglove.Channel("/executions", message_encoding="json", context=ctx)
        transitions = foxglove.Channel("/transitions", message_encoding="json", context=ctx)
        status_channel = foxglove.Channel("/status", message_encoding="json", context=ctx)
        inbox = subscribe_scene(bus, feed, maxlen=INBOX)
        print(f"view: ws://{args.host}:{server.port} ({PROTOCOL}), team {team.name}; open it in Foxglove: Open "
              f"connection, Foxglove WebSocket", flush=True)
        seen_states: dict[Any, None] = {}
        seen_aborts: dict[Any, None] = {}
        shown: dict[tuple[int, float], Any] = {}  # (exec id, start) -> its end as last published
        perceptions = False
        started = time.monotonic()
        next_scene = next_status = next_field = next_print = 0.0
        try:
            while not stop.is_set():
                for key_expr, data in await inbox.get(timeout=1 / SCENE_HZ):
                    feed.take(key_expr, data)
                now = time.monotonic()
                if not perceptions and feed.source != "field" and now - started >= PERCEPTIONS_AFTER:
                    perceptions = True  # no fieldsim: a real field, or fieldsim not up yet
                    bus.subscribe(keys.perception("*"), inbox=inbox)
                if now < next_scene:
                    continue
                next_scene = now + 1 / SCENE_HZ
                wall = time.time_ns()
                if now >= next_field:
                    next_field = now + FIELD_EVERY
                    tf.log(fx.frame_transform(rec.t), log_time=wall)
                    field.log(fx.field_update(team.field.field, rec.t), log_time=wall)
                if rec.poses or rec.ball_at is not None:
                    scene.log(fx.scene_update(rec.now(), team.field.field), log_time=wall)
                for row in fresh(rec.states, seen_states, tuple):
                    log.log(fx.transition_log(row)[1], log_time=wall)
                    transitions.log({"t": row[0], "event": "transition", "robot": row[1], "from": row[2],
                                     "to": row[3], "why": row[4]}, log_time=wall)
                for ab in fresh(rec.aborts, seen_aborts, lambda a: (a["t"], a["robot"], a["exec"])):
                    log.log(fx.abort_log(ab)[1], log_time=wall)
                live = {(ex["exec"], ex["t"]): ex for ex in list(rec.executions)[-16:]}
                for k, ex in live.items():
                    if k not in shown:
                        log.log(fx.start_log(ex)[1], log_time=wall)
                    if k not in shown or shown[k] != ex["ended"]:
                        if ex["ended"] is not None:
                            log.log(fx.end_log(ex)[1], log_time=wall)
                        shown[k] = ex["ended"]
                        executions.log(execution_row(ex), log_time=wall)
                for k in [k for k in shown if k not in live]:
                    del shown[k]
                if now >= next_status:
                    next_status = now + STATUS_EVERY
                    s = status(rec, feed, inbox, sdk, bus)
                    status_channel.log(s, log_time=wall)
                    if now >= next_print:
                        next_print = now + PRINT_EVERY
                        print(view_line(s), flush=True)
        finally:
            last = view_line(status(rec, feed, inbox, sdk, bus)).removeprefix("view: ")
            with contextlib.suppress(Exception):
                server.stop()
            await bus.close()
        print(f"view: stopped; {last}", flush=True)
        return 0

    code = asyncio.run(main())
    # the sdk's own threads call these handlers until the process ends: no line of theirs after the stop line
    logging.getLogger("foxglove").handlers.clear()
    leave_process(code)
