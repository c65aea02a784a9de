"""What every daemon shares: its command line, structured logs, the team config check, joining the bus with a
liveliness token and an info record, and a clean exit on SIGTERM/SIGINT (exit 0, token gone)."""

from __future__ import annotations

import argparse
import asyncio
import faulthandler
import gc
import json
import logging
import math
import os
import signal
import sys
import time
from collections import Counter
from collections.abc import Awaitable, Callable
from typing import Any

from casecoord.config.args import Parser, input_file
from casecoord.config.network import BusConfigError
from casecoord.config.teamfile import COORDINATOR
from casecoord.net.bus import Bus, Interrupted, Keys, Unreachable, exit_code
from casecoord.net.team import Team, TeamError, load_team
from casecoord.net.transport import Transport
from casecoord.protocol.auth import ControlAuth

VERSION = "0.5"


class _JsonFormatter(logging.Formatter):
    def format(self, record: logging.LogRecord) -> str:
        out: dict[str, Any] = {"ts": round(record.created, 3), "level": record.levelname.lower(),
                               "daemon": record.name, "msg": record.getMessage()}
        out.update(getattr(record, "fields", {}))
        return json.dumps(out, separators=(",", ":"))


class _TextFormatter(logging.Formatter):
    def format(self, record: logging.LogRecord) -> str:
        fields = getattr(record, "fields", {})
        extra = "".join(f" {k}={v}" for k, v in fields.items())
        return f"{time.strftime('%H:%M:%S', time.localtime(record.created))} {record.name} " \
               f"{record.levelname.lower()}: {record.getMessage()}{extra}"


class Log:
    """Structured log lines: ``log.info("msg", key=value, ...)``."""

    def __init__(self, name: str, fmt: str = "text", level: str = "info") -> None:
        self.logger = logging.getLogger(name)
        self.logger.handlers.clear()
        handler = logging.StreamHandler(sys.stderr)
        handler.setFormatter(_JsonFormatter() if fmt == "json" else _TextFormatter())
        self.logger.addHandler(handler)
        self.logger.setLevel(level.upper())
        self.logger.propagate = False

    def _log(self, level: int, msg: str, fields: dict[str, Any]) -> None:
        self.logger.log(level, msg, extra={"fields": fields})

    def debug(self, msg: str, **fields: Any) -> None:
        self._log(logging.DEBUG, msg, fields)

    def info(self, msg: str, **fields: Any) -> None:
        self._log(logging.INFO, msg, fields)

    def warning(self, msg: str, **fields: Any) -> None:
        self._log(logging.WARNING, msg, fields)

    def error(self, msg: str, **fields: Any) -> None:
        self._log(logging.ERROR, msg, fields)


class Throttle:
    """Log a repeated problem once per burst: the first time, then a count at most every ``period`` seconds."""

    def __init__(self, log: Log, period: float = 5.0) -> None:
        self.log, self.period = log, period
        self._last: dict[str, float] = {}
        self._count: Counter[str] = Counter()

    def warn(self, what: str, **fields: Any) -> None:
        now = time.monotonic()
        self._count[what] += 1
        if now - self._last.get(what, -1e9) >= self.period:
            self.log.warning(what, count=self._count[what], **fields)
            self._last[what] = now
            self._count[what] = 0


CONTROL_OPS = ("report", "trial", "run", "pause")


def control_op(data: bytes) -> dict[str, Any]:
    """A control message (``{"op": ..., "id": ..., ...}``), checked; ``ValueError`` says what is wrong with it."""
    try:
        op = json.loads(data)
    except ValueError:
        raise ValueError("not JSON") from None
    if not isinstance(op, dict):
        raise ValueError(f"not a JSON object but {type(op).__name__}")
    if op.get("op") not in CONTROL_OPS:
        raise ValueError(f"unknown op {op.get('op')!r} (known: {', '.join(CONTROL_OPS)})")
    if not isinstance(op.get("id"), str | int | type(None)) or isinstance(op.get("id"), bool):
        raise ValueError("id must be a string or an integer")
    if "seed" in op and (not isinstance(op["seed"], int) or isinstance(op["seed"], bool)):
        raise ValueError("seed must be an integer")
    if op["op"] == "trial":
        _check_trial(op)
    return op


def control_ops(samples: list[tuple[str, bytes]], throttle: Throttle, trials: bool, name: str,
                auth: ControlAuth | None = None, rejected: Counter[str] | None = None) -> list[dict[str, Any]]:
    """The well-formed control ops of a batch; the others, and trial ops for a daemon not started with
    ``--trials`` (``name`` says which), are logged as rejected (and counted by reason in ``rejected``). With a
    team key (``auth``) only signed, fresh ops are taken."""
    ops = []

    def refuse(why: str) -> None:
        throttle.warn("control message rejected", why=why)
        if rejected is not None:
            rejected[why.split(":")[0][:60]] += 1

    for key, data in samples:
        if auth is not None:
            opened = auth.open(key, data, time.time())
            if isinstance(opened, str):
                refuse(opened)
                continue
            data = opened
        try:
            op = control_op(data)
        except ValueError as exc:
            refuse(str(exc))
            continue
        if op["op"] == "trial" and not trials:
            refuse(f"a trial needs {name} --trials")
            continue
        ops.append(op)
    return ops


def _number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v) and abs(v) <= 1e6


def _check_trial(op: dict[str, Any]) -> None:
    """A trial's set-up: its id and seed, the robots' poses ``[[id, x, y, theta], ...]``, the ball, the limit."""
    if op.get("id") is None or "seed" not in op:
        raise ValueError("a trial needs an id and a seed")
    robots = op.get("robots")
    if not isinstance(robots, list) or not robots or not all(
            isinstance(r, list) and len(r) == 4 and isinstance(r[0], str) and all(_number(v) for v in r[1:])
            for r in robots):
        raise ValueError("robots must be a list of [id, x, y, theta]")
    ball = op.get("ball")
    if not (isinstance(ball, list) and len(ball) == 2 and all(_number(v) for v in ball)):
        raise ValueError("ball must be [x, y]")
    if "limit" in op and not (_number(op["limit"]) and 0 < op["limit"] <= 3600):
        raise ValueError("limit must be a number of seconds in (0, 3600]")


def base_parser(prog: str, description: str) -> argparse.ArgumentParser:
    p = Parser(prog=prog, description=description,
               epilog="exit status: 0 stopped cleanly (SIGTERM, SIGINT, or the game's end), 1 a fault, 2 an invalid "
                      "command line or config, 3 the Zenoh network could not be reached")
    p.add_argument("--config", default="config/team.toml", type=input_file(),
                   help="the team config (default config/team.toml)")
    p.add_argument("--log-format", choices=("text", "json"), default="text")
    p.add_argument("--log-level", choices=("debug", "info", "warning", "error"), default="info")
    return p


def load_or_exit(path: str | os.PathLike[str], log: Log) -> Team:
    """The team config, or exit 2 with the full report of what is wrong."""
    try:
        return load_team(path)
    except TeamError as exc:
        log.error("refusing to start: invalid configuration", config=str(path))
        print(str(exc), file=sys.stderr)
        raise SystemExit(2) from None


class Node:
    """A daemon's presence on the bus: the session, its liveliness token ``alive/<role>/<id>`` and its info
    record ``info/<role>/<id>`` (library digest, version, pid), republished every second."""

    def __init__(self, team: Team, role: str, ident: str, log: Log, bus: Bus | None = None) -> None:
        self.team, self.role, self.ident, self.log = team, role, ident, log
        self.keys = Keys(team.name)
        if bus is None:
            bus = Bus(team.file.bus, identity=f"robot-{ident}" if role == "robot" else role, watchdog=True)
            bus.on_wedged = lambda msg: log.error(msg)
        self.bus = bus
        self.started = time.time()
        self.control_auth = ControlAuth(team.key) if team.key is not None else None  # signed control ops only
        self.control_rejected: Counter[str] = Counter()

    def transport(self, bus: Any, me: str, local: str | None, throttle: Throttle) -> Transport:
        """Endpoint ``me``'s team and coordination messages over ``bus`` (the Zenoh bus, or a fuzzer's stand-in),
        signed with the team key, each rejection logged once per burst; ``local``: the endpoint on this robot."""
        t = self.team

        def rejected(reason: str, key: str) -> None:
            throttle.warn(f"message rejected: {reason}", key=key)

        return Transport(bus, self.keys, me, [*t.file.team.robots, COORDINATOR], t.file.channel, t.file.play.seed,
                         local, key=t.key, reliable=t.messaging.mode == "reliable",
                         retransmit=t.messaging.deadline + 1.0, on_reject=rejected, shared=COORDINATOR)

    async def follow(self, tokens: Any, handle: Callable[[list[tuple[str, bytes]], bool], None],
                     throttle: Throttle) -> None:
        """Liveliness changes as they come (and every 50 ms, for debounce timers) into ``handle(samples,
        connected)``, under the bus's lock (the handlers' state); a fault in it is logged, and the watch goes on."""
        while True:
            try:
                samples = await tokens.get(timeout=0.05)
                connected = self.bus.connected()
                with self.bus.lock:
                    handle(samples, connected)
            except Exception as exc:
                throttle.warn("liveliness handling failed", error=f"{type(exc).__name__}: {exc}"[:200])

    def health(self, inboxes: list[Any], reload: Reload) -> dict[str, Any]:
        """What robotd and retrieverd report alike: rejected control ops, inbox overflows, the library and its
        reloads."""
        return {"control_rejected": dict(self.control_rejected), "inbox_overflow": sum(i.overflow for i in inboxes),
                "digest": self.team.library.digest[:16], "reloads": reload.reloads, "reloads_refused": reload.refused}

    @property
    def info(self) -> dict[str, Any]:
        return {"role": self.role, "id": self.ident, "digest": self.team.library.digest, "version": VERSION,
                "pid": os.getpid(), "started": round(self.started, 3), "cases": len(self.team.library.entries),
                "signed": self.team.key is not None}

    async def join(self, stop: asyncio.Event | None = None) -> None:
        """Join the Zenoh network, whatever started first (:meth:`casecoord.net.bus.Bus.open`): it waits up to
        ``[bus] connect_timeout`` with a line every few seconds, then exits 3 with the reason in one line. A bus
        config that cannot work exits 2; SIGTERM while waiting, 0."""
        try:
            await self.bus.open(stop, self.log.warning)
        except (BusConfigError, Unreachable, Interrupted) as exc:
            raise SystemExit(join_failure(exc, self.log)) from None

    def announce(self, *puts: str) -> None:
        """Declare the liveliness token: call once the subscriptions are in place. The publishers of the report,
        the info and ``puts`` (the keys this daemon writes) are declared first. What was loaded so far (the
        library, the config, the modules) leaves the garbage collector's scans: no long pauses mid-game."""
        self.bus.declare(self.keys.report(self.role, self.ident), self.keys.info(self.role, self.ident), *puts)
        gc.collect()
        gc.freeze()
        self.bus.token(self.keys.alive(self.role, self.ident))
        self.bus.put_json(self.keys.info(self.role, self.ident), self.info)
        self.log.info("up", role=self.role, id=self.ident, digest=self.team.library.digest[:16],
                      team=self.team.name)

    async def heartbeat(self) -> None:
        while True:
            await asyncio.sleep(1.0)
            self.bus.put_json(self.keys.info(self.role, self.ident), self.info)

    async def leave(self) -> None:
        if not await self.bus.close():  # its thread may hold the process: run() leaves without waiting for it
            self.log.warning("the Zenoh session did not close within 3 s; exiting anyway")


EXIT_CONFIG, EXIT_UNREACHABLE = 2, 3  # 0: stopped, 1: a runtime failure


def join_failure(exc: BusConfigError | Unreachable | Interrupted, log: Log) -> int:
    """Why :meth:`Bus.open <casecoord.net.bus.Bus.open>` failed, logged in one line; the exit code."""
    if isinstance(exc, Interrupted):
        log.info(str(exc))
        return 0
    if isinstance(exc, BusConfigError):
        log.error(f"refusing to start: {exc}", exit=EXIT_CONFIG)
        return EXIT_CONFIG
    log.error(f"cannot join the Zenoh network: {exc}", exit=EXIT_UNREACHABLE)
    return EXIT_UNREACHABLE


class WakeLatency:
    """A PM QoS request for no CPU wake-up latency, held while its file is open (``/dev/cpu_dma_latency``): idle
    CPUs poll instead of sleeping, so a thread woken by another runs at once. The kernel drops the request when
    the file closes, also when the process dies. It takes write access to the file (root); without it,
    :meth:`hold` says why and the daemon runs on without."""

    PATH = "/dev/cpu_dma_latency"

    def __init__(self, log: Log, path: str = PATH) -> None:
        self.log, self.path = log, path
        self._fd: int | None = None
        self.taken = False  # held at some time (what the reports say)

    @property
    def held(self) -> bool:
        return self._fd is not None

    def hold(self) -> bool:
        if self._fd is None:
            fd = None
            try:
                fd = os.open(self.path, os.O_WRONLY | os.O_CLOEXEC)
                os.write(fd, (0).to_bytes(4, sys.byteorder, signed=True))  # a 32-bit latency, in microseconds
            except OSError as exc:
                if fd is not None:
                    os.close(fd)
                self.log.info("CPU wake-up latency left to the kernel", path=self.path, why=exc.strerror or str(exc))
                return False
            self._fd, self.taken = fd, True
            self.log.info("holding no CPU wake-up latency (PM QoS) while playing", path=self.path)
        return True

    def release(self) -> None:
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None


def wake_on(stop: asyncio.Event, inbox: Any) -> asyncio.Task:
    """A task that wakes ``inbox``'s reader once ``stop`` is set: a daemon whose loop waits on its control ops
    stops at once on SIGTERM (a daemon that lingered would see the others' tokens vanish and call them lost)."""
    task = asyncio.ensure_future(stop.wait())
    task.add_done_callback(lambda t: t.cancelled() or inbox.wake())
    return task


def quit_on_signals() -> None:
    """Until the event loop takes over: SIGTERM/SIGINT during start-up (loading the library) exit 0 as well,
    and a SIGHUP (a reload asked for too early) does not kill the daemon. For good: SIGUSR1 writes every
    Python thread's stack to stderr (a daemon that hangs can be asked where; the lab does before it kills one)."""
    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, lambda *_: sys.exit(0))
    signal.signal(signal.SIGHUP, signal.SIG_IGN)
    faulthandler.register(signal.SIGUSR1, all_threads=True)


class Reload:
    """SIGHUP: the team config and case library loaded again, off the event loop, and validated; a broken one is
    refused with its report and the old library stays. The daemon takes :attr:`pending` when it is safe (not
    in the middle of an execution) and calls :meth:`done`."""

    def __init__(self, team: Team, log: Log) -> None:
        self.team, self.log = team, log
        self.pending: Team | None = None
        self.refused = 0
        self.reloads = 0

    async def request(self) -> None:
        try:
            team = await asyncio.to_thread(load_team, self.team.path)
        except TeamError as exc:
            self.refused += 1
            self.log.error("reload refused: the case library stays as it was", digest=self.team.library.digest[:16],
                           report=str(exc).replace("\n", " | ")[:2000])
            return
        if team.library.digest == self.team.library.digest:
            self.log.info("reload: the case library is unchanged", digest=team.library.digest[:16])
            return
        # the GameController link opened at the start stays as it runs (as the file, or `--gamecontroller`, set it)
        self.pending = team.with_gamecontroller_of(self.team)
        self.log.info("reload: a new case library, taken between executions", digest=team.library.digest[:16],
                      cases=len(team.library.entries))

    def done(self) -> Team:
        """The new team, now in use."""
        team, self.pending = self.pending, None
        assert team is not None
        self.log.info("case library reloaded", old=self.team.library.digest[:16], new=team.library.digest[:16],
                      cases=len(team.library.entries))
        self.team = team
        self.reloads += 1
        return team


def run(main: Callable[[asyncio.Event], Awaitable[int | None]],
        reload: Callable[[], Awaitable[None]] | None = None) -> int:
    """Run a daemon's main coroutine until it returns or SIGTERM/SIGINT arrives; the exit code is what it
    returns (0 for None, and on a signal), or that of the ``SystemExit`` it raises (a failed join). SIGHUP runs
    ``reload`` (when given). Once a Zenoh session ran, the process ends here
    (:func:`~casecoord.net.bus.leave_process`)."""

    async def _wrapper() -> int | None:
        stop = asyncio.Event()
        loop = asyncio.get_running_loop()
        for sig in (signal.SIGTERM, signal.SIGINT):
            loop.add_signal_handler(sig, stop.set)
        tasks: set[asyncio.Task] = set()

        def hup() -> None:
            if reload is not None:
                task = asyncio.ensure_future(reload())
                tasks.add(task)
                task.add_done_callback(tasks.discard)

        loop.add_signal_handler(signal.SIGHUP, hup)
        return await main(stop)

    try:
        code = asyncio.run(_wrapper())
    except SystemExit as exc:  # a daemon that could not join, or a signal during start-up
        if exc.code is not None and not isinstance(exc.code, int):
            print(exc.code, file=sys.stderr)
        code = exc.code if isinstance(exc.code, int) else 0 if exc.code is None else 1
    return exit_code(code or 0)


async def join_bus(bus: Bus, stop: asyncio.Event | None, who: str) -> int | None:
    """Open a client's bus (a lab command, a tool of the team's) as the daemons do (:meth:`Bus.open`: waits for
    the router up to ``connect_timeout``, a line on stderr every few seconds); None once joined, else the exit
    code, having said why in one line (2: a config that cannot work, 3: no router, 0: stopped while waiting)."""
    try:
        await bus.open(stop, lambda line: print(f"{who}: {line}", file=sys.stderr, flush=True))
    except Interrupted as exc:
        print(f"{who}: {exc}", file=sys.stderr)
        return 0
    except BusConfigError as exc:
        print(f"{who}: refusing to start: {exc}", file=sys.stderr)
        return 2
    except Unreachable as exc:
        print(f"{who}: cannot join the Zenoh network: {exc}", file=sys.stderr)
        return 3
    return None


def team_or_say(path: str | os.PathLike[str], who: str) -> Team | None:
    """The team config at ``path``, or None after saying on stderr why it is invalid (the command exits 2)."""
    try:
        return load_team(path)
    except TeamError as exc:
        print(f"{who}: invalid configuration\n{exc}", file=sys.stderr)
        return None
