"""casecoord.bus on real Zenoh sessions in one process (a unix-socket link): delivery into inboxes, the send
hook, bounded inboxes, liveliness, and a clean close."""

from __future__ import annotations

import asyncio
import itertools
import tempfile
from pathlib import Path

import pytest

from casecoord.bus import Bus, BusConfig, Keys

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

    from casecoord.bus import Inbox

    inbox = Inbox(8, asyncio.get_running_loop())
    inbox._push(("k", b"x"))  # schedules the wake-up ...
    assert inbox.drain() == [("k", b"x")]  # ... but the sample is taken before it runs
    t0 = time.monotonic()
    assert await inbox.get(timeout=0.2) == []
    assert time.monotonic() - t0 >= 0.15  # it waited for its timeout
    asyncio.get_running_loop().call_later(0.05, inbox._push, ("k", b"y"))
    assert await inbox.get(timeout=2.0) == [("k", b"y")]


async def test_a_hot_inbox_blocks_for_its_samples_and_lets_the_other_tasks_run() -> None:
    """The hot inbox waits on the loop's thread: it returns its own samples without the event loop's wake-up,
    returns on its timeout, and a sample for another inbox of the bus (or a slice's end) gives the other tasks
    their turn while it waits."""
    import threading
    import time

    from casecoord.bus import SLICE, Doorbell, Inbox

    loop = asyncio.get_running_loop()
    bell = Doorbell()
    hot, other = Inbox(8, loop, bell, hot=True), Inbox(8, loop, bell)
    with pytest.raises(ValueError, match="doorbell"):
        Inbox(8, loop, hot=True)

    threading.Timer(0.05, hot._push, (("k", b"a"),)).start()  # a Zenoh thread's sample
    t0 = time.monotonic()
    assert await hot.get(timeout=2.0) == [("k", b"a")]
    assert time.monotonic() - t0 < 1.0 and not bell.waiting

    t0 = time.monotonic()
    assert await hot.get(timeout=0.05) == []  # its timeout, in slices
    assert 0.04 <= time.monotonic() - t0 < 1.0

    seen: list[tuple[float, list]] = []

    async def reader() -> None:
        got = await other.get(timeout=2.0)
        seen.append((time.monotonic(), got))

    task = asyncio.create_task(reader())
    await asyncio.sleep(0)  # the reader waits on the event loop
    threading.Timer(0.05, other._push, (("o", b"b"),)).start()
    threading.Timer(0.3, hot._push, (("k", b"c"),)).start()
    t0 = time.monotonic()
    assert await hot.get(timeout=2.0) == [("k", b"c")]
    await task
    assert seen and seen[0][1] == [("o", b"b")]
    assert seen[0][0] - t0 < 0.2  # the other inbox's reader ran while the hot one waited (not after it)

    ticks: list[float] = []

    async def ticker() -> None:  # a timer task (a heartbeat) is late by at most a slice
        for _ in range(5):
            await asyncio.sleep(0.01)
            ticks.append(time.monotonic())

    task = asyncio.create_task(ticker())
    assert await hot.get(timeout=0.2) == []
    await task
    assert len(ticks) == 5 and max(b - a for a, b in itertools.pairwise(ticks)) < 0.01 + SLICE + 0.05


async def test_a_passive_inbox_wakes_nobody() -> None:
    from casecoord.bus import Doorbell, Inbox

    loop = asyncio.get_running_loop()
    bell = Doorbell()
    passive = Inbox(8, loop, bell, passive=True)
    bell.waiting = True
    passive._push(("k", b"x"))
    assert not bell.wait(0) and not passive._event.is_set()
    assert passive.drain() == [("k", b"x")]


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

    from casecoord.daemon import Log, WakeLatency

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


async def test_samples_that_keep_coming_do_not_starve_the_other_tasks() -> None:
    """A lockstep game: the hot inbox has a sample every time its reader comes back. The timers and the signal
    handlers must still run (they run only when the reader yields)."""
    import threading
    import time

    from casecoord.bus import Doorbell, Inbox

    loop = asyncio.get_running_loop()
    hot = Inbox(1024, loop, Doorbell(), hot=True)
    stop = threading.Event()

    def feed() -> None:  # a Zenoh thread
        while not stop.is_set():
            hot._push(("k", b"frame"))
            time.sleep(0.0002)

    ticks = 0

    async def ticker() -> None:
        nonlocal ticks
        while True:
            await asyncio.sleep(0.01)
            ticks += 1

    called = asyncio.Event()
    loop.call_soon_threadsafe(called.set)  # what a signal handler or a to_thread completion does
    feeder = threading.Thread(target=feed)
    feeder.start()
    task = asyncio.create_task(ticker())
    try:
        end = time.monotonic() + 0.5
        frames = 0
        while time.monotonic() < end:
            frames += len(await hot.get(timeout=1.0))
            sum(range(2000))  # a frame's work
    finally:
        stop.set()
        feeder.join()
        task.cancel()
    assert frames > 100 and called.is_set()
    assert ticks >= 20, ticks  # about 50 when nothing starves it


def test_the_doorbell_keeps_a_ring_that_came_first_and_times_out() -> None:
    import threading
    import time

    from casecoord.bus import Doorbell

    bell = Doorbell()
    t0 = time.monotonic()
    assert not bell.wait(0.02) and time.monotonic() - t0 >= 0.015
    bell.ring()
    bell.ring()  # twice before an answer: one wake-up
    assert bell.wait(1.0) and not bell.wait(0)
    threading.Timer(0.02, bell.ring).start()
    assert bell.wait(2.0)


CHILD = """
import asyncio, signal, sys, time
from casecoord.bus import Doorbell, Inbox

async def main():
    signal.signal(signal.SIGUSR2, lambda *_: None)
    hot = Inbox(8, asyncio.get_running_loop(), Doorbell(), hot=True)
    print("up", flush=True)
    last = time.monotonic()
    while True:
        await hot.get(timeout=0.0005)  # short waits: a signal often lands near the end of one
        if time.monotonic() - last > 0.05:
            print("alive", flush=True)
            last = time.monotonic()

asyncio.run(main())
"""


def test_a_storm_of_signals_never_wedges_the_hot_inbox(tmp_path: Path) -> None:
    """On Python 3.11 ``queue.SimpleQueue.get(timeout=...)`` waits forever when a signal lands near its
    deadline; a daemon that got its SIGTERM there never woke again (CI saw robots killed after the grace).
    The hot inbox must come back from every wait, however many signals arrive."""
    import os
    import select
    import signal
    import subprocess
    import sys
    import time

    child = tmp_path / "child.py"
    child.write_text(CHILD)
    root = Path(__file__).resolve().parents[1]
    p = subprocess.Popen([sys.executable, str(child)], stdout=subprocess.PIPE,
                         env={**os.environ, "PYTHONPATH": str(root)})
    out = p.stdout.fileno()

    def alive(within: float) -> bool:
        """It wrote within ``within`` seconds (what it wrote is read)."""
        ready, _, _ = select.select([out], [], [], within)
        return bool(ready) and bool(os.read(out, 1 << 16))

    try:
        assert alive(20.0)
        end = time.monotonic() + 3.0
        while time.monotonic() < end:
            for _ in range(20):
                os.kill(p.pid, signal.SIGUSR2)
                time.sleep(0.0001)
            alive(0)
        alive(0)
        assert alive(2.0) and alive(2.0), "the hot inbox stopped coming back from its waits"
    finally:
        p.kill()
        p.wait()
