"""casecoord.net.bus on real Zenoh sessions in one process (a unix-socket link): delivery into inboxes, the send
hook, bounded inboxes, liveliness, and a clean close."""

from __future__ import annotations

import asyncio
import tempfile
import time
from pathlib import Path

import pytest

from casecoord.config.network import BusConfig
from casecoord.net.bus import Bus, Keys, zenoh_config
from tests.support import ROOT

pytestmark = pytest.mark.timeout(60)


async def pair(sock: str, hook=None) -> tuple[Bus, Bus]:
    a = await Bus(BusConfig(mode="peer", listen=(sock,)), send_hook=hook).open()
    b = await Bus(BusConfig(mode="peer", connect=(sock,))).open()
    assert await b.wait_connected(5.0)
    return a, b


async def test_inbox_delivery_send_hook_bound_and_liveliness() -> None:
    keys = Keys("t")
    with tempfile.TemporaryDirectory(prefix="cc-bus-", dir="/tmp") as d:
        sock = f"unixsock-stream/{Path(d) / 'a.sock'}"
        a, b = await pair(sock, hook=lambda key, payload: not payload.startswith(b"drop"))
        try:
            inbox = b.subscribe(keys.team_state("*"))
            small = b.subscribe(keys.clock, maxlen=3)
            alive = b.watch(keys.alive("robot", "*"))
            await asyncio.sleep(0.3)  # the subscriptions reach the other session
            for payload in (b"one", b"drop me", b"two"):
                a.put(keys.team_state("1"), payload)
            got: list[tuple[str, bytes]] = []
            while len(got) < 2:
                batch = await inbox.get(timeout=2.0)
                assert batch, "samples arrive"
                got += batch
            assert got == [(keys.team_state("1"), b"one"), (keys.team_state("1"), b"two")]
            assert (a.sent, a.dropped) == (2, 1)  # the hook dropped one put

            for k in range(5):
                a.put(keys.clock, str(k).encode())
            await asyncio.sleep(0.3)
            assert [p for _, p in small.drain()] == [b"2", b"3", b"4"] and small.overflow == 2  # oldest went

            token = a.token(keys.alive("robot", "1"))
            change = await alive.get(timeout=2.0)
            assert change == [(keys.alive("robot", "1"), b"+")]
            token.undeclare()
            change = await alive.get(timeout=2.0)
            assert change == [(keys.alive("robot", "1"), b"-")]
            assert await inbox.get(timeout=0.05) == []  # a timeout is an empty batch, not an error
        finally:
            assert await b.close() and await a.close()


async def test_a_stale_wake_up_does_not_end_the_wait_early() -> None:
    """A wake-up scheduled for samples that a drain already took must not make ``get`` return early, empty."""
    import time

    from casecoord.net.bus import Inbox

    inbox = Inbox(8, asyncio.get_running_loop())
    inbox._push(("k", b"x"))  # schedules the wake-up ...
    assert inbox.drain() == [("k", b"x")]  # ... but the sample is taken before it runs
    t0 = time.monotonic()
    assert await inbox.get(timeout=0.2) == []
    assert time.monotonic() - t0 >= 0.15  # it waited for its timeout
    asyncio.get_running_loop().call_later(0.05, inbox._push, ("k", b"y"))
    assert await inbox.get(timeout=2.0) == [("k", b"y")]


async def test_a_wake_ends_a_wait_at_once_and_a_passive_inbox_wakes_nobody() -> None:
    import threading
    import time

    from casecoord.net.bus import Inbox

    loop = asyncio.get_running_loop()
    inbox = Inbox(8, loop)
    threading.Timer(0.05, inbox.wake).start()  # a handler's thread: "the next frame cannot follow"
    t0 = time.monotonic()
    assert await inbox.get(timeout=5.0) == [] and time.monotonic() - t0 < 2.0
    inbox.wake()  # before the wait: the next get returns at once, with what there is
    inbox._push(("k", b"x"))
    assert await inbox.get(timeout=5.0) == [("k", b"x")]
    t0 = time.monotonic()
    assert await inbox.get(timeout=0.1) == [] and time.monotonic() - t0 >= 0.08  # the wake was used up

    passive = Inbox(8, loop, passive=True)
    passive._push(("k", b"x"))
    await asyncio.sleep(0.01)
    assert not passive._event.is_set()
    assert passive.drain() == [("k", b"x")]


async def test_a_handler_runs_on_zenohs_thread_under_the_bus_lock_for_remote_samples_only() -> None:
    """``Bus.handle``: the handler runs on a thread of Zenoh's, holding the bus's lock (so the loop's thread,
    holding it, keeps it out); the bus's own puts never reach it; a fault in it is counted and reported, and
    the next sample is handled; once the bus closes, it never runs again."""
    import threading
    import time

    keys = Keys("t")
    with tempfile.TemporaryDirectory(prefix="cc-bus-", dir="/tmp") as d:
        sock = f"unixsock-stream/{Path(d) / 'a.sock'}"
        a, b = await pair(sock)
        calls: list[tuple[bytes, bool, bool]] = []
        errors: list[tuple[str, str]] = []

        def handler(key: str, data: bytes) -> None:
            calls.append((data, b.lock.locked(), threading.get_ident() != threading.main_thread().ident))
            if data == b"boom":
                raise RuntimeError("a fault of ours")

        b.on_handler_error = lambda key, exc: errors.append((key, str(exc)))
        try:
            b.handle(keys.command("*"), handler)
            await asyncio.sleep(0.3)  # the subscription reaches the other session

            async def until(n: int) -> None:
                end = time.monotonic() + 5.0
                while len(calls) < n and time.monotonic() < end:
                    await asyncio.sleep(0.01)

            b.put(keys.command("2"), b"mine")  # our own put: not for our handler
            a.put(keys.command("1"), b"one")
            await until(1)
            assert calls == [(b"one", True, True)]

            with b.lock:  # the loop's thread holds it: the handler waits for it
                a.put(keys.command("1"), b"two")
                time.sleep(0.3)
                assert len(calls) == 1
            await until(2)
            assert calls[1] == (b"two", True, True)

            a.put(keys.command("1"), b"boom")
            a.put(keys.command("1"), b"after")
            await until(4)
            assert [c[0] for c in calls] == [b"one", b"two", b"boom", b"after"]
            assert b.handler_errors == 1 and errors == [(keys.command("1"), "a fault of ours")]
        finally:
            assert await b.close()
        a.put(keys.command("1"), b"late")
        await asyncio.sleep(0.3)
        assert len(calls) == 4
        assert await a.close()


async def test_puts_made_under_the_lock_never_wait_for_our_own_handlers() -> None:
    """Zenoh's callback channel is bounded and a full one blocks the put. A handler's subscription takes no
    local samples, so a daemon that puts on a key it also handles, holding the lock, never deadlocks."""
    import threading

    keys = Keys("t")
    with tempfile.TemporaryDirectory(prefix="cc-bus-", dir="/tmp") as d:
        sock = f"unixsock-stream/{Path(d) / 'a.sock'}"
        a, b = await pair(sock)
        try:
            b.handle(keys.team_state("*"), lambda key, data: None)

            def burst() -> None:
                with b.lock:
                    for _ in range(20_000):
                        b.put(keys.team_state("1"), b"x")

            t = threading.Thread(target=burst, daemon=True)
            t.start()
            await asyncio.to_thread(t.join, 30.0)
            assert not t.is_alive(), "a put under the lock waited for our own handler"
        finally:
            assert await b.close() and await a.close()


def test_zenoh_runtime_threads() -> None:
    assert BusConfig().runtime() == ("(app:(worker_threads:1),acc:(worker_threads:1),tx:(worker_threads:1),"
                                     "rx:(worker_threads:1),net:(worker_threads:1))")
    assert BusConfig(threads=3).runtime().count("worker_threads:3") == 5
    assert BusConfig(threads=0).runtime() is None
    with pytest.raises(ValueError):
        BusConfig(threads=-1)


def test_wake_latency_request_is_held_while_open_and_refused_without_access(tmp_path: Path) -> None:
    """The PM QoS request: a 32-bit 0 written to the file, held until released; no file (or no right to it):
    the daemon runs on and says why."""
    import sys

    from casecoord.net.node import Log, WakeLatency

    target = tmp_path / "cpu_dma_latency"
    target.write_bytes(b"")
    w = WakeLatency(Log("test", "text", "warning"), str(target))
    assert not w.held and not w.taken
    assert w.hold() and w.held and w.hold()  # a second hold keeps the one request
    assert target.read_bytes() == (0).to_bytes(4, sys.byteorder, signed=True)
    w.release()
    assert not w.held and w.taken
    w.release()  # twice is harmless

    missing = WakeLatency(Log("test", "text", "warning"), str(tmp_path / "none"))
    assert not missing.hold() and not missing.held and not missing.taken


def test_the_zenoh_config_asks_for_the_low_latency_transport_and_one_way_gossip_dials() -> None:
    on, off = BusConfig(mode="peer"), BusConfig(mode="peer", transport="universal")
    assert zenoh_config(on).get_json("transport/unicast/lowlatency") == "true"
    assert zenoh_config(on).get_json("transport/unicast/qos/enabled") == "false"
    assert zenoh_config(off).get_json("transport/unicast/lowlatency") == "false"
    assert '"greater-zid"' in zenoh_config(off).get_json("scouting/gossip/autoconnect_strategy")


PEER = """
import asyncio, json, sys, time
from casecoord.net.bus import Bus, BusConfig, Keys, leave_process

async def main(me, sock):
    keys = Keys("t")
    bus = Bus(BusConfig(mode="peer", connect=(sock,), listen=("tcp/127.0.0.1:0",)), watchdog=True)
    bus.wedged_after = 3.0  # as a daemon: a declaration that never returns exits EXIT_WEDGED
    await bus.open()
    inbox = bus.subscribe(keys.team_state("*"))
    heard, end = set(), time.monotonic() + 10.0
    while time.monotonic() < end and len(heard) < 3:
        bus.put(keys.team_state(me), b"x")
        await asyncio.sleep(0.05)
        heard |= {k.rsplit("/", 1)[-1] for k, _ in inbox.drain()} - {me}
    for _ in range(20):  # the others may still be waiting for this one
        bus.put(keys.team_state(me), b"x")
        await asyncio.sleep(0.05)
    print(json.dumps(sorted(heard)), flush=True)
    await bus.close()

asyncio.run(main(sys.argv[1], sys.argv[2]))
leave_process(0)  # as the daemons leave: Python's finalization aborts a process now and then (Zenoh's threads)
"""


@pytest.mark.timeout(300)
async def test_peers_that_meet_through_gossip_all_hear_each_other() -> None:
    """Four peers that know only a rendezvous find each other through gossip and talk directly. Over the
    LowLatency transport, two peers that dialled each other at the same time kept, now and then, a link that
    carried nothing (2 of every 5 meshes here); with one-way dials, none does.

    Each peer is a process of its own, as a daemon is: five sessions in one process share one GIL, and there a
    declaration made while the others' samples flow hung now and then in Zenoh's routing lock (the declaring
    thread held the GIL that the callback threads emptying Zenoh's bounded channels needed), which no daemon
    can meet. In separate processes a declaration still hangs now and then (a few in a thousand here, with
    samples flowing); a peer then does what a daemon does, exits EXIT_WEDGED, and the mesh is formed again, as a
    service manager would start that daemon again. Anything else failing fails the test."""
    import json
    import subprocess
    import sys

    from casecoord.net.bus import EXIT_WEDGED

    meshes, wedged = 0, 0
    while meshes < 3:
        with tempfile.TemporaryDirectory(prefix="cc-bus-", dir="/tmp") as d:
            sock = f"unixsock-stream/{Path(d) / 'r.sock'}"
            rendezvous = await Bus(BusConfig(mode="peer", listen=(sock,))).open()
            try:
                peers = [subprocess.Popen([sys.executable, "-c", PEER, str(i), sock], stdout=subprocess.PIPE,
                                          stderr=subprocess.PIPE, text=True) for i in range(4)]
                outs = [await asyncio.to_thread(p.communicate, timeout=40) for p in peers]
            finally:
                for p in peers:
                    if p.poll() is None:
                        p.kill()
                await rendezvous.close()
        codes = [p.returncode for p in peers]
        if EXIT_WEDGED in codes and wedged < 3:
            assert all(c in (0, EXIT_WEDGED) for c in codes), [o[1][-2000:] for o in outs]
            wedged += 1
            continue
        assert codes == [0, 0, 0, 0], [o[1][-2000:] for o in outs]
        heard = [set(json.loads(o[0].strip().splitlines()[-1])) for o in outs]
        assert all(len(h) == 3 for h in heard), f"who heard whom: {heard}"
        meshes += 1


LEAVER = """
import asyncio, atexit, logging, sys
from casecoord.net.bus import Bus, BusConfig, exit_code

print("no session yet:", exit_code(5))

async def main():
    bus = await Bus(BusConfig(mode="peer", listen=(sys.argv[1],))).open()
    bus.subscribe("t/**")
    await bus.close()

asyncio.run(main())
atexit.register(lambda: print("finalized", flush=True))
logging.basicConfig(stream=sys.stderr)
logging.getLogger("t").warning("logged")
sys.stdout.write("unflushed")
exit_code(3)
print("after")
"""


def test_a_process_that_held_a_session_leaves_without_finalization_and_keeps_its_output() -> None:
    """Python 3.11 ends a thread that takes the GIL during finalization with pthread_exit; in Zenoh's callback
    threads that aborts the process ("FATAL: exception not rethrown", -6) now and then after a clean stop. So
    once a session ran, :func:`~casecoord.net.bus.exit_code` leaves at once with the code, after flushing the streams
    and the logs, and Python's finalization (here an atexit handler) never runs; before any session it just
    returns the code."""
    import subprocess
    import sys

    with tempfile.TemporaryDirectory(prefix="cc-bus-", dir="/tmp") as d:
        p = subprocess.run([sys.executable, "-c", LEAVER, f"unixsock-stream/{Path(d) / 'l.sock'}"],
                           capture_output=True, text=True, timeout=30)
    assert p.returncode == 3, p.stderr
    assert p.stdout == "no session yet: 5\nunflushed"
    assert "logged" in p.stderr


WEDGED = """
import sys, threading, time
from casecoord.net.bus import Bus, BusConfig

class Session:  # a session whose declarations never return: Zenoh's deadlock
    def declare_publisher(self, key, express=True):
        if key == "never":
            threading.Event().wait()
        return object()

bus = Bus(BusConfig(mode="peer"), watchdog=True)
bus.wedged_after = 0.3
bus.on_wedged = lambda msg: print("LOG", msg, file=sys.stderr, flush=True)
bus.session = Session()
bus.declare("quick")
print("declared", flush=True)
bus.declare(sys.argv[1])
time.sleep(2)
print("still here", flush=True)
"""


@pytest.mark.parametrize("key", ["never", "quick"])
def test_a_declaration_that_never_returns_ends_the_daemon_with_its_stacks(key: str) -> None:
    """The daemons' watchdog: a declaration stuck past ``wedged_after`` (Zenoh's peer-mode deadlock) logs why,
    writes every thread's stack and exits EXIT_WEDGED, so that a supervisor starts the daemon again; quick
    declarations never trip it."""
    import subprocess
    import sys

    from casecoord.net.bus import EXIT_WEDGED

    t0 = time.monotonic()
    p = subprocess.run([sys.executable, "-c", WEDGED, key], capture_output=True, text=True, timeout=30,
                       cwd=ROOT)
    assert p.stdout.startswith("declared")
    if key == "quick":
        assert p.returncode == 0 and "still here" in p.stdout and "wedged" not in p.stderr
        return
    assert p.returncode == EXIT_WEDGED, p.stderr
    assert time.monotonic() - t0 < 10
    assert "LOG the Zenoh session is wedged: declaring the publishers of 1 keys has not returned" in p.stderr
    assert "in declare_publisher" in p.stderr and "in declare" in p.stderr  # the stacks say where it hung
    assert "still here" not in p.stdout
