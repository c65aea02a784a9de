"""casecoord.bus on real Zenoh sessions in one process (a unix-socket link): delivery into inboxes, the send
hook, bounded inboxes, liveliness, and a clean close."""

from __future__ import annotations

import asyncio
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
