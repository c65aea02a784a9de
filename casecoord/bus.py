"""A thin asyncio layer over Eclipse Zenoh for the daemons (see ../shared/notes/zenoh.md for the pitfalls).

* :class:`BusConfig` (the ``[bus]`` table of a team config): mode, endpoints, multicast scouting (off unless
  asked for), lease.
* :class:`Bus`: publishers, subscribers that feed bounded :class:`Inbox` es (the Zenoh callback thread only
  appends and wakes the event loop when the inbox goes from empty to non-empty), liveliness tokens and watchers,
  and a close with a timeout (run in a thread: ``close()`` can block under loss).
* A daemon's *hot* inbox (its frames: ``subscribe(..., hot=True)``) is waited for on the loop's thread itself,
  blocked on a :class:`Doorbell` in slices of at most :data:`SLICE` seconds: the callback thread wakes it
  directly, without the event loop's self-pipe, poll and task hand-off. The other tasks run at every call, between
  slices, and whenever another inbox of the bus gets a sample.
* :class:`Keys`: every key expression of a team. One writer per key.

Everything Zenoh does on its own threads stays in this module; the daemons only ever see asyncio.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import os
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

try:  # zenoh is a pinned dependency; the import is guarded only so that the error names what is missing
    import zenoh
except ImportError as exc:  # pragma: no cover
    raise ImportError("casecoord.bus needs eclipse-zenoh (pip install -e .)") from exc


class BusConfig(BaseModel):
    """How a daemon joins the Zenoh network."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    mode: Literal["peer", "client", "router"] = "client"
    connect: tuple[str, ...] = ()  # e.g. tcp/192.168.1.10:7447 (the router)
    listen: tuple[str, ...] = ()
    multicast_scouting: bool = False  # on, it would mix this team with anything else on the LAN
    lease_ms: int = Field(2000, ge=500, le=60_000)  # a hung node is noticed after about 3/4 of this
    namespace: str | None = None  # isolates sessions sharing a router (tests)
    inbox: int = Field(1024, ge=8)  # bounded inboxes: the oldest sample goes when a reader falls behind
    express: bool = True  # send each sample at once instead of batching it (latency over throughput)
    # worker threads of each of Zenoh's runtimes in this process (``ZENOH_RUNTIME``, unless it is set); 0: Zenoh's
    # own default (more threads than a small robot CPU or a lockstep game on a few cores gains from)
    threads: int = Field(1, ge=0, le=64)
    # mutual TLS (``casecoord security init DIR``): DIR holds ca.pem and <identity>.pem/.key for every daemon;
    # relative to the team config's directory
    tls: str | None = None

    def zenoh_config(self, identity: str | None = None, acl: dict[str, Any] | None = None) -> zenoh.Config:
        """The Zenoh config; ``identity``: whose certificate to use with ``tls``; ``acl``: access-control rules
        (a router's)."""
        c = zenoh.Config()
        if self.tls:
            if identity is None:
                raise ValueError("a TLS bus needs the identity of the daemon (its certificate's name)")
            d = self.tls.rstrip("/")
            for k, v in (("root_ca_certificate", f"{d}/ca.pem"), ("enable_mtls", True),
                         ("listen_private_key", f"{d}/{identity}.key"), ("listen_certificate", f"{d}/{identity}.pem"),
                         ("connect_private_key", f"{d}/{identity}.key"),
                         ("connect_certificate", f"{d}/{identity}.pem")):
                c.insert_json5(f"transport/link/tls/{k}", json.dumps(v))
        if acl is not None:
            c.insert_json5("access_control", json.dumps(acl))
        c.insert_json5("mode", json.dumps(self.mode))
        c.insert_json5("scouting/multicast/enabled", json.dumps(self.multicast_scouting))
        c.insert_json5("connect/endpoints", json.dumps(list(self.connect)))
        c.insert_json5("listen/endpoints", json.dumps(list(self.listen)))
        c.insert_json5("transport/link/tx/lease", json.dumps(self.lease_ms))
        if self.namespace:
            c.insert_json5("namespace", json.dumps(self.namespace))
        return c

    def runtime(self) -> str | None:
        """The ``ZENOH_RUNTIME`` value for :attr:`threads` (None: Zenoh's default)."""
        if not self.threads:
            return None
        return "(" + ",".join(f"{r}:(worker_threads:{self.threads})" for r in ZENOH_RUNTIMES) + ")"


ZENOH_RUNTIMES = ("app", "acc", "tx", "rx", "net")


@dataclass(frozen=True)
class Keys:
    """The key expressions of one team (README, "Key expressions")."""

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
    def control(self) -> str:  # the launcher / lab -> every daemon (JSON: op, ...)
        return f"{self.root}/control"

    def last(self, key: str) -> str:
        """The last chunk of a key (the robot id of ``.../perception/<id>``)."""
        return key.rsplit("/", 1)[-1]


SLICE = 0.005  # the longest a hot inbox blocks the loop's thread before the other tasks get a turn


class Doorbell:
    """What the hot inbox of a bus waits on while it blocks the loop's thread: every inbox of the bus rings it
    when it goes from empty to non-empty during such a wait.

    A binary semaphore on a :class:`threading.Lock`, held while nobody has rung. Not a ``queue.SimpleQueue``:
    on Python 3.11 its ``get(timeout=...)``, interrupted by a signal near the end of its timeout, goes on to
    wait forever (its timeout turns negative, which means "no timeout"). A daemon that got SIGTERM there never
    woke again once the traffic stopped. ``Lock.acquire`` rechecks its deadline after a signal."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._lock.acquire()
        self.waiting = False  # the hot inbox is blocked on it now (set and cleared on the loop's thread)

    def ring(self) -> None:  # any thread
        with contextlib.suppress(RuntimeError):  # already rung, not yet answered
            self._lock.release()

    def wait(self, timeout: float) -> bool:
        """Until a ring (True; a ring that came before the call counts) or ``timeout`` seconds (False)."""
        return self._lock.acquire(timeout=timeout)


@dataclass
class Inbox:
    """Samples ``(key, payload)`` from a subscriber, bounded; :meth:`get` waits on the event loop, or, for the
    ``hot`` inbox, blocks the loop's thread on the ``bell`` in short slices. A ``passive`` inbox wakes nobody:
    it is only drained."""

    maxlen: int
    loop: asyncio.AbstractEventLoop
    bell: Doorbell | None = None
    hot: bool = False
    passive: bool = False
    items: deque[tuple[str, bytes]] = field(init=False)
    overflow: int = 0
    _event: asyncio.Event = field(init=False)
    _lock: threading.Lock = field(default_factory=threading.Lock, init=False)

    def __post_init__(self) -> None:
        if self.hot and self.bell is None:
            raise ValueError("a hot inbox needs its bus's doorbell")
        self.items = deque()
        self._event = asyncio.Event()

    def _push(self, item: tuple[str, bytes]) -> None:  # Zenoh's thread
        with self._lock:
            was_empty = not self.items
            if len(self.items) >= self.maxlen:
                self.items.popleft()
                self.overflow += 1
            self.items.append(item)
            ring = was_empty and self.bell is not None and self.bell.waiting
        if not was_empty or self.passive:
            return
        if ring:
            self.bell.ring()
        if self.hot:  # its reader looks at the items before it blocks: it never needs the event loop's wake-up
            return
        with contextlib.suppress(RuntimeError):  # the loop closed during shutdown
            self.loop.call_soon_threadsafe(self._event.set)

    def drain(self) -> list[tuple[str, bytes]]:
        with self._lock:
            out = list(self.items)
            self.items.clear()
            self._event.clear()
        return out

    async def get(self, timeout: float | None = None) -> list[tuple[str, bytes]]:
        """Everything waiting, after waiting for at least one sample (empty on timeout)."""
        if self.hot:
            return await self._get_blocking(timeout)
        if not self.items:
            try:
                async with asyncio.timeout(timeout):  # cheaper than wait_for, which makes a task per call
                    while not self.items:  # a wake-up for samples an earlier drain already took: wait on
                        self._event.clear()  # (set only on this thread, by call_soon_threadsafe: no race)
                        await self._event.wait()
            except TimeoutError:
                return []
        return self.drain()

    async def _get_blocking(self, timeout: float | None) -> list[tuple[str, bytes]]:
        loop, bell = self.loop, self.bell
        end = None if timeout is None else time.monotonic() + timeout
        # the other tasks' turn first, on every call: samples that keep coming (a lockstep game) must not starve
        # the signal handlers, timers and watchers, which run only when this task yields
        await asyncio.sleep(0)
        while not self.items:
            if getattr(loop, "_ready", None):  # other tasks are ready to run (the standard loop says): let them
                await asyncio.sleep(0)
                continue
            left = SLICE if end is None else min(SLICE, end - time.monotonic())
            if left <= 0:
                return []
            bell.waiting = True
            try:
                with self._lock:
                    empty = not self.items
                if empty:
                    bell.wait(left)
            finally:
                bell.waiting = False
            if not self.items:  # a slice ended, or another inbox got a sample: the other tasks' turn
                await asyncio.sleep(0)
        return self.drain()


SendHook = Callable[[str, bytes], bool]  # (key, payload) -> False drops the put (fault injection)


class Bus:
    """One daemon's Zenoh session, used from the event loop's thread."""

    def __init__(self, config: BusConfig, send_hook: SendHook | None = None, identity: str | None = None,
                 acl: dict[str, Any] | None = None) -> None:
        self.config = config
        self.send_hook = send_hook
        self.identity, self.acl = identity, acl
        self.session: Any = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._publishers: dict[str, Any] = {}
        self._declared: list[Any] = []
        self.bell = Doorbell()
        self._hot: Inbox | None = None
        self.sent = 0
        self.sent_bytes = 0
        self.dropped = 0

    async def open(self) -> Bus:
        self._loop = asyncio.get_running_loop()
        runtime = self.config.runtime()
        if runtime is not None:  # read once, when the process's first session starts Zenoh's runtimes
            os.environ.setdefault("ZENOH_RUNTIME", runtime)
        self.session = await asyncio.to_thread(zenoh.open, self.config.zenoh_config(self.identity, self.acl))
        return self

    def connected(self) -> bool:
        """Whether the session has a link (a failed connection or authentication is silent in Zenoh)."""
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

    def put(self, key: str, payload: bytes) -> None:
        if self.send_hook is not None and not self.send_hook(key, payload):
            self.dropped += 1
            return
        pub = self._publishers.get(key)
        if pub is None:
            pub = self._publishers[key] = self.session.declare_publisher(key, express=self.config.express)
        pub.put(payload)
        self.sent += 1
        self.sent_bytes += len(payload)

    def put_json(self, key: str, value: Any) -> None:
        self.put(key, json.dumps(value, separators=(",", ":")).encode())

    def subscribe(self, key: str, maxlen: int | None = None, inbox: Inbox | None = None, hot: bool = False,
                  passive: bool = False) -> Inbox:
        """Samples of ``key`` into a new inbox (or into ``inbox``, shared with other subscriptions); ``hot``: the
        daemon's frames (one per bus), waited for on the loop's thread; ``passive``: only ever drained."""
        if inbox is None:
            if hot and self._hot is not None:
                raise ValueError("a bus has one hot inbox")
            inbox = Inbox(maxlen or self.config.inbox, self._loop, self.bell, hot, passive)
            if hot:
                self._hot = inbox

        def on_sample(sample: Any) -> None:
            inbox._push((str(sample.key_expr), sample.payload.to_bytes()))

        self._declared.append(self.session.declare_subscriber(key, on_sample))
        return inbox

    def token(self, key: str) -> Any:
        tok = self.session.liveliness().declare_token(key)
        self._declared.append(tok)
        return tok

    def watch(self, key: str, inbox: Inbox | None = None) -> Inbox:
        """Liveliness changes under ``key`` as ``(key, b"+")`` (alive, also for tokens that already exist) and
        ``(key, b"-")`` (gone)."""
        inbox = inbox or Inbox(self.config.inbox, self._loop, self.bell)

        def on_sample(sample: Any) -> None:
            inbox._push((str(sample.key_expr), b"+" if sample.kind == zenoh.SampleKind.PUT else b"-"))

        self._declared.append(self.session.liveliness().declare_subscriber(key, on_sample, history=True))
        return inbox

    async def close(self, timeout: float = 3.0) -> bool:
        """Undeclare everything (tokens vanish for the others) and close the session, within ``timeout``.
        False when the close did not finish in time (it goes on in a daemon thread; exit with ``os._exit``)."""
        if self.session is None:
            return True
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
