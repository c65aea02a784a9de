"""A thin asyncio layer over Eclipse Zenoh for the daemons (see ../shared/notes/zenoh.md for the pitfalls).

* :class:`BusConfig` (the ``[bus]`` table of a team config): mode, endpoints, multicast scouting (off unless
  asked for), lease.
* :class:`Bus`: publishers, subscribers that feed bounded :class:`Inbox` es (the Zenoh callback thread only
  appends and wakes the event loop when the inbox goes from empty to non-empty), liveliness tokens and watchers,
  and a close with a timeout (run in a thread: ``close()`` can block under loss).
* A daemon's *frames* (``Bus.handle``): a handler that runs on the Zenoh callback thread itself, under the bus's
  :attr:`Bus.lock`, so a perception is stepped and answered without waking the event loop's thread at all. The
  daemon's loop takes the same lock whenever it touches what the handlers touch (its sans-IO core). The handler's
  subscription takes remote samples only: a put made under the lock never waits for a callback of its own
  session that waits for the lock (Zenoh's callback channel is bounded, and a full one blocks the put).
* :class:`Keys`: every key expression of a team. One writer per key.

Zenoh's threads stay in this module: the daemons see asyncio, and handlers that are plain functions called
under a lock.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import os
import threading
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
    # Zenoh's LowLatency transport on the links whose other end allows it too (no QoS priorities, which the
    # daemons do not use): a put is written out without the batching pipeline. Peers that learn of each other
    # through gossip dial one way only (the greater Zenoh id): with this transport, two peers that dialled each
    # other at once could keep a link that carried nothing
    transport: Literal["lowlatency", "universal"] = "lowlatency"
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
        c.insert_json5("scouting/gossip/autoconnect_strategy",
                       json.dumps({"peer": {"to_router": "always", "to_peer": "greater-zid"}}))
        if self.transport == "lowlatency":
            c.insert_json5("transport/unicast/lowlatency", "true")
            c.insert_json5("transport/unicast/qos/enabled", "false")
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
                 acl: dict[str, Any] | None = None) -> None:
        self.config = config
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
            with self._declaring:  # a handler's thread and the loop's may both put first on a key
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

        self._declared.append(self.session.declare_subscriber(key, on_sample, allowed_origin=zenoh.Locality.REMOTE))

    def token(self, key: str) -> Any:
        tok = self.session.liveliness().declare_token(key)
        self._declared.append(tok)
        return tok

    def watch(self, key: str, inbox: Inbox | None = None) -> Inbox:
        """Liveliness changes under ``key`` as ``(key, b"+")`` (alive, also for tokens that already exist) and
        ``(key, b"-")`` (gone)."""
        inbox = inbox or Inbox(self.config.inbox, self._loop)

        def on_sample(sample: Any) -> None:
            inbox._push((str(sample.key_expr), b"+" if sample.kind == zenoh.SampleKind.PUT else b"-"))

        self._declared.append(self.session.liveliness().declare_subscriber(key, on_sample, history=True))
        return inbox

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
