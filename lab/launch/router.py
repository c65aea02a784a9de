"""A Zenoh router for the team: the lab's own (in process, for the experiments over the daemons) and ``casecoord
router`` (its own process, over mutual TLS with the team's access control).
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import time
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from casecoord.config.loading import one_line
from casecoord.config.network import BusConfig, BusConfigError
from casecoord.net.bus import Bus, Interrupted, Keys, Unreachable
from casecoord.net.node import Log, join_failure, run
from casecoord.protocol.auth import ControlAuth
from lab.launch.processes import Processes
from lab.launch.teamfile import process_name


class Router:
    """A Zenoh router session in this process, plus a client view of the team: the daemons' reports (kept by
    ``(daemon, request)``), liveliness, control messages."""

    def __init__(self, listen: tuple[str, ...], team: str = "blue", mode: str = "router",
                 key: bytes | None = None, tls: Path | None = None) -> None:
        # over mutual TLS (a ``casecoord security init`` directory): the router's certificate, and the access
        # control of tls/acl.json5 enforced here (AclError when it cannot be read)
        acl = load_acl(tls) if tls is not None else None
        self.bus = Bus(BusConfig(mode=mode, listen=listen, tls=str(tls) if tls else None),
                       identity="router" if tls else None, acl=acl)
        self.keys = Keys(team)
        self.auth = ControlAuth(key) if key is not None else None  # the daemons take only signed control ops
        self._request = 0
        self._nonce = 0
        self.got: dict[tuple[str, Any], dict[str, Any]] = {}
        self.alive: set[str] = set()

    async def __aenter__(self) -> Router:
        await self.bus.open()  # listens only: it does not wait
        self.reports = self.bus.subscribe(self.keys.report("*", "*"))
        self._alive = self.bus.watch(self.keys.alive("*", "*"))
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.bus.close()

    def _take(self, samples: list[tuple[str, bytes]]) -> None:
        for key, data in samples:
            with contextlib.suppress(ValueError, TypeError, AttributeError):  # not a report of ours: ignored
                r = json.loads(data)
                self.got[("/".join(key.split("/")[-2:]), r.get("request"))] = r

    async def _poll(self, procs: Processes | None) -> None:
        self._take(await self.reports.get(timeout=0.05))
        for key, change in self._alive.drain():
            who = "/".join(key.split("/")[-2:])
            (self.alive.add if change == b"+" else self.alive.discard)(who)
        if procs is not None and procs.respawn:
            procs.respawn_wedged()
        if procs is not None and procs.failed():
            name, code = next(iter(procs.failed().items()))
            raise RuntimeError(f"{name} exited with {code}:\n{procs.log_tail(name)}")

    async def wait_alive(self, want: set[str], timeout: float, procs: Processes | None = None) -> None:
        """Until every daemon named (``robot/1``, ``fieldsim/field``, ...) has its liveliness token."""
        end = time.monotonic() + timeout
        while not want <= self.alive:
            if time.monotonic() > end:
                raise TimeoutError(f"not up within {timeout:.0f} s: {', '.join(sorted(want - self.alive))}")
            await self._poll(procs)

    async def wait_for(self, names: set[str], requests: tuple[Any, ...], timeout: float,
                       procs: Processes | None = None) -> dict[str, Any]:
        """The first report of one of ``names`` answering one of ``requests``."""
        end = time.monotonic() + timeout
        while True:
            for name in names:
                for req in requests:
                    if (name, req) in self.got:
                        return self.got[(name, req)]
            if time.monotonic() > end:
                raise TimeoutError(f"no report {requests} from {sorted(names)} within {timeout:.0f} s")
            await self._poll(procs)

    async def wait_final(self, timeout: float, procs: Processes | None = None) -> dict[str, Any]:
        """fieldsim's final report (the game is over), failing early when a daemon died."""
        end = time.monotonic() + timeout
        while True:
            r = await self.wait_for({"fieldsim/field"}, (None,), max(0.0, end - time.monotonic()), procs)
            if r.get("final"):
                return r
            self.got.pop(("fieldsim/field", None), None)  # a report someone else asked for, mid-game

    def put_control(self, op: dict[str, Any]) -> None:
        """A control op for every daemon, signed with the team key when there is one."""
        if self.auth is None:
            self.bus.put_json(self.keys.control, op)
            return
        self._nonce += 1  # the same op twice is two ops, not a replay
        data = json.dumps({**op, "nonce": self._nonce}, separators=(",", ":")).encode()
        self.bus.put(self.keys.control, self.auth.sign(self.keys.control, data, time.time()))

    async def control(self, op: dict[str, Any], want: set[str], request: Any, timeout: float = 10.0,
                      procs: Processes | None = None) -> dict[str, dict[str, Any]]:
        """Send a control message and gather the answer of every daemon in ``want`` (asked again every second:
        a control message can be lost like any other)."""
        end = time.monotonic() + timeout
        sent = -1e9
        while not all((name, request) in self.got for name in want):
            now = time.monotonic()
            if now > end:
                missing = sorted(n for n in want if (n, request) not in self.got)
                tails = "" if procs is None else "".join(
                    f"\n{n}'s log ends:\n{procs.log_tail(process_name(n))}" for n in missing)
                raise TimeoutError(f"no answer to {op.get('op')} from {', '.join(missing)}{tails}")
            if now - sent >= 1.0:
                self.put_control(op)
                sent = now
            await self._poll(procs)
        return {name: self.got.pop((name, request)) for name in want}

    async def collect(self, want: set[str], timeout: float = 10.0,
                      procs: Processes | None = None) -> dict[str, dict[str, Any]]:
        """Every daemon's report (``want``: ``robot/1``, ``retriever/1``, ...)."""
        self._request += 1
        return await self.control({"op": "report", "id": self._request}, want, self._request, timeout, procs)


class AclError(ValueError):
    """An access-control file that cannot be used; one line."""


def load_acl(tls: Path) -> dict[str, Any]:
    """The router's access control, ``acl.json5`` of a ``casecoord security init`` directory."""
    path = tls / "acl.json5"
    try:
        acl = json.loads(path.read_text())
    except OSError as exc:
        raise AclError(f"{path}: {exc.strerror} (casecoord security init {tls} writes it)") from None
    except ValueError as exc:
        raise AclError(f"{path}: not JSON ({exc})") from None
    if not isinstance(acl, dict) or not isinstance(acl.get("rules"), list):
        raise AclError(f"{path}: not an access_control block (no list of rules)")
    return acl


def router(listen: tuple[str, ...], tls: Path | None = None) -> int:
    """Run a Zenoh router until SIGTERM/SIGINT; with ``tls`` (a ``casecoord security init`` directory) over
    mutual TLS, enforcing the access control of ``tls/acl.json5``. Exit 2 for a bad endpoint, certificate or
    access control, 3 when it cannot listen (the address is taken or not this host's)."""
    log = Log("router")
    try:
        acl = load_acl(tls) if tls is not None else None
        config = BusConfig(mode="router", listen=listen, tls=str(tls) if tls else None)
    except AclError as exc:
        log.error(f"refusing to start: {exc}", exit=2)
        return 2
    except ValidationError as exc:
        log.error(f"refusing to start: {one_line(exc)}", exit=2)
        return 2

    async def main(stop: asyncio.Event) -> int | None:
        bus = Bus(config, identity="router", acl=acl)
        try:
            await bus.open(stop)
        except (BusConfigError, Unreachable, Interrupted) as exc:
            return join_failure(exc, log)
        log.info("router up", listen=",".join(listen), zid=str(bus.session.info.zid()), tls=tls is not None,
                 acl_rules=len(acl["rules"]) if acl else 0, unacked_ms=config.unacked_bound() if bus.bounded else 0,
                 send_buffer=config.send_buffer)
        try:
            await stop.wait()
        finally:
            await bus.close()
            log.info("router stopped")

    return run(main)
