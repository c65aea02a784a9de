"""A thin asyncio layer over Eclipse Zenoh for the daemons.

* :class:`BusConfig` (the ``[bus]`` table of a team config): mode, endpoints (checked), multicast scouting (off
  unless asked for), lease, and how long to wait for the network at the start (``connect_timeout``).
* :meth:`Bus.open`: joining the network, whatever started first. A client retries its router with backoff (Zenoh
  gives up at once when nothing answers), a peer waits for its first link, both until ``connect_timeout``, with
  a line for the log at most every few seconds; then :class:`Unreachable`, one line. A config that cannot work
  raises :class:`BusConfigError` instead.
* :class:`Bus`: publishers, subscribers that feed bounded :class:`Inbox` es (the Zenoh callback thread only
  appends and wakes the event loop when the inbox goes from empty to non-empty), liveliness tokens and watchers,
  and a close with a timeout (run in a thread: ``close()`` can block under loss).
* A daemon's *frames* (``Bus.handle``): a handler that runs on the Zenoh callback thread itself, under the bus's
  :attr:`Bus.lock`, so a perception is stepped and answered without waking the event loop's thread at all. The
  daemon's loop takes the same lock whenever it touches what the handlers touch (its sans-IO core). The handler's
  subscription takes remote samples only: a put made under the lock never waits for a callback of its own
  session that waits for the lock (Zenoh's callback channel is bounded, and a full one blocks the put).
* :class:`Keys`: every key expression of a team. One writer per key.
* A daemon's bus has a watchdog (``watchdog=True``): a declaration that has not returned after
  :data:`WEDGED_AFTER` seconds met Zenoh's peer-mode deadlock (a declaration while the peers' links open, at a
  team's start); the process writes why and its stacks to stderr and exits :data:`EXIT_WEDGED`, so that its
  supervisor starts it again (docs/architecture.md).

Zenoh's threads stay in this module: the daemons see asyncio, and handlers that are plain functions called
under a lock.
"""

from __future__ import annotations

import asyncio
import contextlib
import faulthandler
import json
import logging
import os
import re
import sys
import threading
import time
from collections import deque
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any, NoReturn

from casecoord.config.network import BusConfig, BusConfigError
from casecoord.net import tcp

try:  # zenoh is a pinned dependency; the import is guarded only so that the error names what is missing
    import zenoh
except ImportError as exc:  # pragma: no cover
    raise ImportError("casecoord.net.bus needs eclipse-zenoh (pip install -e .)") from exc


WEDGED_AFTER = 10.0  # s a Zenoh declaration may take (it takes a millisecond) before the session counts as wedged
EXIT_WEDGED = 4  # a wedged session: the service manager (or the lab) starts the daemon again


_zenoh_started = False  # a session was opened (or tried) in this process: Zenoh's threads run until it exits


def leave_process(code: int) -> NoReturn:
    """End the process with ``code`` without Python's finalization once a Zenoh session ran in it.

    Python 3.11 ends a thread that takes the GIL while the interpreter finalizes with ``pthread_exit``. In one of
    Zenoh's callback threads that unwinds into Rust, which catches it, and glibc aborts the whole process ("FATAL:
    exception not rethrown", status -6): now and then, after a clean stop whose sessions had all closed. Logs and
    the standard streams are flushed first; every file a daemon writes is closed by its own ``finally``."""
    with contextlib.suppress(Exception):
        logging.shutdown()
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(Exception):
            stream.flush()
    os._exit(code)


def exit_code(code: int) -> int:
    """``code``, or no return at all once a Zenoh session ran in this process: :func:`leave_process` ends it."""
    if _zenoh_started:
        leave_process(code)
    return code


class Unreachable(Exception):
    """The network could not be joined: no router (or peer) within ``connect_timeout``, or a listener that could
    not open; one line. Exit 3."""


class Interrupted(Exception):
    """Told to stop while waiting for the network."""


def zenoh_reason(exc: BaseException) -> str:
    """A Zenoh error without its Rust source locations."""
    text = re.sub(r"\s*\bat /\S+\.rs:\d+\.?", "", str(exc)).strip()
    return re.sub(r"Single\(([^)]*)\)", r"\1", text).rstrip("!. ")


WAIT_LOG_PERIOD = 5.0  # s between two "waiting for the router" lines
RETRY_FIRST, RETRY_MAX = 0.1, 1.0  # s: the first pause between a client's attempts, doubled up to this


def zenoh_config(cfg: BusConfig, identity: str | None = None, acl: dict[str, Any] | None = None,
                 open_timeout: float | None = None) -> zenoh.Config:
    """The Zenoh config of a :class:`BusConfig`; ``identity``: whose certificate to use with ``tls``; ``acl``:
    access-control rules (a router's); ``open_timeout``: s a link may take to open (Zenoh's default: 10)."""
    c = zenoh.Config()
    if cfg.tls:
        cfg.tls_files(identity)
        d = cfg.tls.rstrip("/")
        for k, v in (("root_ca_certificate", f"{d}/ca.pem"), ("enable_mtls", True),
                     ("listen_private_key", f"{d}/{identity}.key"), ("listen_certificate", f"{d}/{identity}.pem"),
                     ("connect_private_key", f"{d}/{identity}.key"),
                     ("connect_certificate", f"{d}/{identity}.pem")):
            c.insert_json5(f"transport/link/tls/{k}", json.dumps(v))
    if acl is not None:
        c.insert_json5("access_control", json.dumps(acl))
    c.insert_json5("mode", json.dumps(cfg.mode))
    c.insert_json5("scouting/multicast/enabled", json.dumps(cfg.multicast_scouting))
    c.insert_json5("connect/endpoints", json.dumps(list(cfg.connect)))
    c.insert_json5("listen/endpoints", json.dumps(list(cfg.listen)))
    c.insert_json5("transport/link/tx/lease", json.dumps(cfg.lease_ms))
    # Zenoh redials a lost router (or a peer it has not reached yet) after 0.25 s, then up to every second
    c.insert_json5("connect/retry", json.dumps({"period_init_ms": 250, "period_max_ms": 1000,
                                                "period_increase_factor": 2}))
    if open_timeout is not None:
        c.insert_json5("transport/unicast/open_timeout", json.dumps(round(open_timeout * 1000)))
    c.insert_json5("scouting/gossip/autoconnect_strategy",
                   json.dumps({"peer": {"to_router": "always", "to_peer": "greater-zid"}}))
    if cfg.transport == "lowlatency":
        c.insert_json5("transport/unicast/lowlatency", "true")
        c.insert_json5("transport/unicast/qos/enabled", "false")
    if cfg.namespace:
        c.insert_json5("namespace", json.dumps(cfg.namespace))
    if cfg.listen and cfg.send_buffer:
        for link in ("tcp", "tls"):
            c.insert_json5(f"transport/link/{link}/so_sndbuf", json.dumps(cfg.send_buffer))
    return c


@dataclass(frozen=True)
class Keys:
    """The key expressions of one team (docs/protocol.md, "Key expressions")."""

    team: str

    @property
    def root(self) -> str:
        return f"casecoord/{self.team}"

    def perception(self, robot: str) -> str:  # fieldsim (or a real robot's perception layer) -> robot
        return f"{self.root}/perception/{robot}"

    def command(self, robot: str) -> str:  # robot -> fieldsim (or the real robot's motion layer)
        return f"{self.root}/command/{robot}"

    def sync(self, participant: str) -> str:  # a lockstep participant that has no command: "frame k done"
        return f"{self.root}/sync/{participant}"

    def team_state(self, robot: str) -> str:  # a robot's team-state broadcast
        return f"{self.root}/team/{robot}"

    def coord(self, sender: str, receiver: str) -> str:  # coordination messages; receiver "all" = broadcast
        return f"{self.root}/coord/{sender}/{receiver}"

    def game(self, robot: str) -> str:  # the GameController's state as a robot heard it (JSON, signed with a key)
        return f"{self.root}/game/{robot}"

    def alive(self, role: str, ident: str) -> str:  # liveliness tokens; role robot | retriever | fieldsim
        return f"{self.root}/alive/{role}/{ident}"

    def info(self, role: str, ident: str) -> str:  # who a daemon is: library digest, version, pid (JSON)
        return f"{self.root}/info/{role}/{ident}"

    def report(self, role: str, ident: str) -> str:  # a daemon's figures, on request (JSON)
        return f"{self.root}/report/{role}/{ident}"

    @property
    def clock(self) -> str:  # fieldsim's simulation clock (JSON: t, frame)
        return f"{self.root}/clock"

    @property
    def field(self) -> str:  # fieldsim's true state for watching (JSON: t, ball, robots, events); never an input
        return f"{self.root}/field"

    @property
    def control(self) -> str:  # the launcher / lab -> every daemon (JSON: op, ...)
        return f"{self.root}/control"

    def last(self, key: str) -> str:
        """The last chunk of a key (the robot id of ``.../perception/<id>``)."""
        return key.rsplit("/", 1)[-1]


@dataclass
class Inbox:
    """Samples ``(key, payload)`` from a subscriber, bounded; :meth:`get` waits on the event loop. A ``passive``
    inbox wakes nobody: it is only drained (a daemon's frame handler reads it)."""

    maxlen: int
    loop: asyncio.AbstractEventLoop
    passive: bool = False
    items: deque[tuple[str, bytes]] = field(init=False)
    overflow: int = 0
    _event: asyncio.Event = field(init=False)
    _lock: threading.Lock = field(default_factory=threading.Lock, init=False)
    _woken: bool = field(default=False, init=False)

    def __post_init__(self) -> None:
        self.items = deque()
        self._event = asyncio.Event()

    def _push(self, item: tuple[str, bytes]) -> None:  # Zenoh's thread
        with self._lock:
            was_empty = not self.items
            if len(self.items) >= self.maxlen:
                self.items.popleft()
                self.overflow += 1
            self.items.append(item)
        if was_empty and not self.passive:
            self._set()

    def _set(self) -> None:
        with contextlib.suppress(RuntimeError):  # the loop closed during shutdown
            self.loop.call_soon_threadsafe(self._event.set)

    def wake(self) -> None:
        """End a :meth:`get` that waits now (or the next one) with what there is, perhaps nothing; any thread."""
        self._woken = True
        self._set()

    def drain(self) -> list[tuple[str, bytes]]:
        with self._lock:
            out = list(self.items)
            self.items.clear()
            self._event.clear()
        return out

    async def get(self, timeout: float | None = None) -> list[tuple[str, bytes]]:
        """Everything waiting, after waiting for at least one sample or a :meth:`wake` (empty on timeout)."""
        if not self.items and not self._woken:
            try:
                async with asyncio.timeout(timeout):  # cheaper than wait_for, which makes a task per call
                    while not self.items and not self._woken:  # a wake-up for samples an earlier drain took
                        self._event.clear()  # (set only on this thread, by call_soon_threadsafe: no race)
                        await self._event.wait()
            except TimeoutError:
                return []
        self._woken = False
        return self.drain()


Handler = Callable[[str, bytes], None]  # (key, payload), on Zenoh's callback thread, under Bus.lock
SendHook = Callable[[str, bytes], bool]  # (key, payload) -> False drops the put (fault injection)


class Bus:
    """One daemon's Zenoh session, used from the event loop's thread and from its handlers (:meth:`handle`)."""

    def __init__(self, config: BusConfig, send_hook: SendHook | None = None, identity: str | None = None,
                 acl: dict[str, Any] | None = None, watchdog: bool = False) -> None:
        self.config = config
        self.watchdog = watchdog  # exit EXIT_WEDGED when a declaration hangs (a daemon's; the lab's never does)
        self.wedged_after = WEDGED_AFTER
        self.on_wedged: Callable[[str], None] | None = None  # the daemon's log line, before the stacks and the exit
        self._pending: dict[int, tuple[float, str]] = {}  # declarations under way, by thread: since, what
        self._watcher: threading.Thread | None = None
        self.send_hook = send_hook
        self.identity, self.acl = identity, acl
        self.session: Any = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._publishers: dict[str, Any] = {}
        self._declared: list[Any] = []
        self.lock = threading.Lock()  # held while a handler runs; the daemon takes it to touch the same state
        self._closing = False
        self._declaring = threading.Lock()
        self.on_handler_error: Callable[[str, BaseException], None] | None = None
        self.handler_errors = 0
        self.sent = 0
        self.sent_bytes = 0
        self.dropped = 0
        self.bounded = 0  # TCP sockets of this session given the bound on unacknowledged data (casecoord.net.tcp)

    async def open(self, stop: asyncio.Event | None = None, on_wait: Callable[[str], None] | None = None) -> Bus:
        """Open the session and join the network, whichever came up first: a client retries its ``connect``
        endpoints with backoff, a peer waits for its first link, for up to ``connect_timeout``; ``on_wait``
        gets a line at most every :data:`WAIT_LOG_PERIOD` s meanwhile. Raises :class:`Unreachable` (one line)
        when that time is up or a listener cannot open, :class:`BusConfigError` for a config that cannot work,
        and :class:`Interrupted` once ``stop`` is set while waiting."""
        global _zenoh_started
        self._loop = loop = asyncio.get_running_loop()
        cfg = self.config
        runtime = cfg.runtime()
        if runtime is not None:  # read once, when the process's first session starts Zenoh's runtimes
            os.environ.setdefault("ZENOH_RUNTIME", runtime)
        if cfg.mode == "client" and not cfg.connect and not cfg.multicast_scouting:
            raise BusConfigError("bus.connect: a client needs the router's endpoint (e.g. tcp/192.168.1.10:7447)")
        zenoh_config(cfg, self.identity, self.acl)  # a config that cannot work fails now, not at each attempt
        waits = cfg.mode != "router" and bool(cfg.connect)
        what = "the router" if cfg.mode == "client" else "a peer"
        where = ", ".join(cfg.connect)
        start = loop.time()
        deadline = start + cfg.connect_timeout
        attempt, pause, logged = 0, RETRY_FIRST, -1e9

        def waiting(detail: str) -> None:
            nonlocal logged
            now = loop.time()
            if on_wait is not None and now - logged >= WAIT_LOG_PERIOD:
                on_wait(f"waiting for {what} at {where}: {detail}, {now - start:.1f} s of {cfg.connect_timeout:g} s")
                logged = now

        async def sleep(seconds: float) -> None:
            if stop is None:
                await asyncio.sleep(seconds)
                return
            with contextlib.suppress(TimeoutError):
                await asyncio.wait_for(stop.wait(), seconds)
            if stop.is_set():
                raise Interrupted(f"stopped while waiting for {what} at {where}")

        _zenoh_started = True
        sockets = tcp.socket_inodes() if cfg.listen else {}
        while self.session is None:
            attempt += 1
            # an attempt towards a host that drops packets ends by the deadline (within 1 to 5 s)
            timeout = min(5.0, max(1.0, deadline - loop.time())) if cfg.mode == "client" else None
            try:
                self.session = await asyncio.to_thread(
                    zenoh.open, zenoh_config(cfg, self.identity, self.acl, open_timeout=timeout))
            except zenoh.ZError as exc:
                reason = zenoh_reason(exc)
                if not (waits and cfg.mode == "client"):  # a listener (or the config) that cannot work now
                    raise Unreachable(f"cannot open the Zenoh session: {reason}") from None
                if loop.time() >= deadline:
                    hint = " (or it refused our certificate)" if cfg.tls else ""
                    raise Unreachable(f"no answer from {what} at {where}{hint} within {cfg.connect_timeout:g} s "
                                      f"({attempt} attempts)") from None
                waiting(f"attempt {attempt}")
                await sleep(min(pause, max(0.0, deadline - loop.time())))
                pause = min(pause * 2, RETRY_MAX)
        if cfg.listen:
            self.bounded = tcp.bound_unacked(sockets, cfg.unacked_bound())
        if not waits:
            return self
        while not self.connected():  # a peer: Zenoh dials in the background
            if loop.time() >= deadline:
                await self.close()
                raise Unreachable(f"no link to {what} at {where} within {cfg.connect_timeout:g} s")
            waiting("no link yet")
            try:
                await sleep(0.02)
            except Interrupted:
                await self.close()
                raise
        return self

    def connected(self) -> bool:
        """Whether the session has a link (a failed connection or authentication is silent in Zenoh)."""
        if self.session is None:
            return False
        info = self.session.info
        return bool(list(info.routers_zid()) or list(info.peers_zid())) or self.config.mode == "router"

    async def wait_connected(self, timeout: float) -> bool:
        loop = asyncio.get_running_loop()
        end = loop.time() + timeout
        while not self.connected():
            if loop.time() >= end:
                return False
            await asyncio.sleep(0.02)
        return True

    def declare(self, *keys: str) -> None:
        """Declare the publishers of ``keys`` now, at the start, rather than on their first put (a declaration
        late in a run, while peers leave, is when Zenoh's routing lock is busiest)."""
        with self._declaring, self._declaration(f"the publishers of {len(keys)} keys"):
            for key in keys:
                if key not in self._publishers:
                    self._publishers[key] = self.session.declare_publisher(key, express=self.config.express)

    def put(self, key: str, payload: bytes) -> None:
        if self.send_hook is not None and not self.send_hook(key, payload):
            self.dropped += 1
            return
        pub = self._publishers.get(key)
        if pub is None:
            with self._declaring, self._declaration(f"a publisher of {key}"):  # a handler's and the loop's thread
                pub = self._publishers.get(key)
                if pub is None:
                    pub = self._publishers[key] = self.session.declare_publisher(key, express=self.config.express)
        pub.put(payload)
        self.sent += 1
        self.sent_bytes += len(payload)

    def put_json(self, key: str, value: Any) -> None:
        self.put(key, json.dumps(value, separators=(",", ":")).encode())

    def subscribe(self, key: str, maxlen: int | None = None, inbox: Inbox | None = None,
                  passive: bool = False) -> Inbox:
        """Samples of ``key`` into a new inbox (or into ``inbox``, shared with other subscriptions); ``passive``:
        only ever drained."""
        if inbox is None:
            inbox = Inbox(maxlen or self.config.inbox, self._loop, passive)

        def on_sample(sample: Any) -> None:
            inbox._push((str(sample.key_expr), sample.payload.to_bytes()))

        with self._declaration(f"a subscriber of {key}"):
            self._declared.append(self.session.declare_subscriber(key, on_sample))
        return inbox

    def handle(self, key: str, handler: Handler) -> None:
        """``handler(key, payload)`` for every sample of ``key`` from another session, on Zenoh's callback thread,
        under :attr:`lock`; never once :meth:`close` began. What it raises is counted in :attr:`handler_errors`
        and given to :attr:`on_handler_error`; it never reaches Zenoh."""
        lock = self.lock

        def on_sample(sample: Any) -> None:
            k, data = str(sample.key_expr), sample.payload.to_bytes()
            with lock:
                if self._closing:
                    return
                try:
                    handler(k, data)
                except Exception as exc:
                    self.handler_errors += 1
                    if self.on_handler_error is not None:
                        with contextlib.suppress(Exception):
                            self.on_handler_error(k, exc)

        with self._declaration(f"a handler of {key}"):
            self._declared.append(self.session.declare_subscriber(key, on_sample,
                                                                  allowed_origin=zenoh.Locality.REMOTE))

    def token(self, key: str) -> Any:
        with self._declaration(f"the liveliness token {key}"):
            tok = self.session.liveliness().declare_token(key)
        self._declared.append(tok)
        return tok

    def watch(self, key: str, inbox: Inbox | None = None) -> Inbox:
        """Liveliness changes under ``key`` as ``(key, b"+")`` (alive, also for tokens that already exist) and
        ``(key, b"-")`` (gone)."""
        inbox = inbox or Inbox(self.config.inbox, self._loop)

        def on_sample(sample: Any) -> None:
            inbox._push((str(sample.key_expr), b"+" if sample.kind == zenoh.SampleKind.PUT else b"-"))

        with self._declaration(f"a liveliness watch of {key}"):
            self._declared.append(self.session.liveliness().declare_subscriber(key, on_sample, history=True))
        return inbox

    @contextlib.contextmanager
    def _declaration(self, what: str) -> Iterator[None]:
        """A Zenoh declaration, watched (with :attr:`watchdog`) for the deadlock that never lets it return."""
        if not self.watchdog:
            yield
            return
        me = threading.get_ident()
        self._pending[me] = (time.monotonic(), what)
        if self._watcher is None:
            self._watcher = threading.Thread(target=self._watch, name="casecoord-watchdog", daemon=True)
            self._watcher.start()
        try:
            yield
        finally:
            self._pending.pop(me, None)

    def _watch(self) -> None:
        while True:
            time.sleep(min(0.25, self.wedged_after / 4))
            now = time.monotonic()
            for since, what in list(self._pending.values()):
                if now - since > self.wedged_after:
                    self._wedged(what, now - since)

    def _wedged(self, what: str, seconds: float) -> None:
        msg = (f"the Zenoh session is wedged: declaring {what} has not returned in {seconds:.1f} s (Zenoh's "
               f"deadlock when a peer declares while its links open); exiting with status {EXIT_WEDGED} to be "
               "started again")
        with contextlib.suppress(Exception):
            if self.on_wedged is not None:
                self.on_wedged(msg)
            else:
                print(msg, file=sys.stderr, flush=True)
        with contextlib.suppress(Exception):
            faulthandler.dump_traceback(all_threads=True)
        os._exit(EXIT_WEDGED)

    async def close(self, timeout: float = 3.0) -> bool:
        """Undeclare everything (tokens vanish for the others) and close the session, within ``timeout``.
        False when the close did not finish in time (it goes on in a daemon thread; exit with ``os._exit``)."""
        if self.session is None:
            return True
        with self.lock:  # a handler that runs now finishes first; none runs after
            self._closing = True
        session, declared = self.session, self._declared
        self.session, self._declared = None, []

        def _close() -> None:
            for d in reversed(declared):
                with contextlib.suppress(Exception):  # already gone with its session
                    d.undeclare()
            for p in self._publishers.values():
                with contextlib.suppress(Exception):
                    p.undeclare()
            session.close()

        done = asyncio.get_running_loop().create_future()

        def _run() -> None:
            try:
                _close()
            finally:
                with contextlib.suppress(RuntimeError):
                    done.get_loop().call_soon_threadsafe(lambda: done.done() or done.set_result(None))

        threading.Thread(target=_run, name="zenoh-close", daemon=True).start()  # a daemon: exit never waits on it
        try:
            await asyncio.wait_for(done, timeout)
        except TimeoutError:
            return False
        return True
