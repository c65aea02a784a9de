"""SIGHUP reloads the case library of robotd and retrieverd (real processes): a broken library is refused with
its report and the old one stays; a good one is taken by everyone between executions, and cases go on."""

from __future__ import annotations

import asyncio
import json
import shutil
import signal
import time
from pathlib import Path

import pytest

from casecoord.net.bus import Keys
from casecoord.net.team import load_team
from casecoord.protocol.messages import Status
from lab.launch.processes import Processes, unix_endpoint
from lab.launch.router import Router
from lab.launch.teamfile import LabTeam, daemon_commands, write_team
from tests.support import ROOT, next_message, short_dir

KEYS = Keys("blue")
pytestmark = pytest.mark.timeout(180)
RELOADING = ("robotd.1", "robotd.2", "retrieverd", "fieldsim")
WHO = {"robot/1", "robot/2", "retriever/1"}


async def digests(info, want: set[str], timeout: float, until=None) -> dict[str, str]:
    """The library digest every daemon in ``want`` announces (waiting until ``until(digests)`` holds)."""
    got: dict[str, str] = {}
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        for key, data in await info.get(timeout=0.2):
            d = json.loads(data)
            got["/".join(key.split("/")[-2:])] = d["digest"]
        if want <= set(got) and (until is None or until(got)):
            return got
    raise AssertionError(f"digests: {got}")


def test_sighup_reloads_the_library_and_refuses_a_broken_one(tmp_path: Path) -> None:
    base = short_dir(tmp_path)
    cases = base / "cases"
    shutil.copytree(ROOT / "cases", cases)
    endpoint = unix_endpoint(base)
    path = write_team(base / "team", LabTeam(endpoint, cases=(str(cases),)))
    key = load_team(path).key
    procs = Processes(base / "logs")

    def hup() -> None:
        for name in RELOADING:
            procs.procs[name].send_signal(signal.SIGHUP)

    async def scenario() -> tuple[str, str]:
        async with Router((endpoint,), "blue", key=key) as router:
            info = router.bus.subscribe(KEYS.info("*", "*"))
            coord = router.bus.subscribe(KEYS.coord("c", "*"))
            procs.start(daemon_commands(path, ("1", "2")))
            old = await digests(info, WHO | {"fieldsim/field"}, 60)  # every daemon up, its SIGHUP handler too
            assert len(set(old.values())) == 1
            (cases / "broken.yaml").write_text("cases:\n  - id: [unclosed\n")
            hup()
            end = time.monotonic() + 30  # the reload runs off the event loop; a busy machine takes its time
            while not all("reload refused" in procs.log_tail(n, 200) for n in RELOADING) and time.monotonic() < end:
                await asyncio.sleep(0.2)
            assert all("reload refused" in procs.log_tail(n, 200) for n in RELOADING), \
                {n: procs.log_tail(n, 5) for n in RELOADING}
            assert set((await digests(info, WHO, 5)).values()) == set(old.values())  # the old one stays
            assert not procs.failed()
            (cases / "broken.yaml").unlink()
            (cases / "single.yaml").unlink()  # a smaller, valid library
            hup()
            everyone = WHO | {"fieldsim/field"}
            new = await digests(info, everyone, 60, until=lambda d: len({d.get(w) for w in everyone}) == 1 and
                                d["robot/1"] != old["robot/1"])
            coord.drain()
            await next_message(coord, lambda m: isinstance(m, Status) and m.phase == "executing", 120, key)
            reports = await router.collect(WHO)
            assert all(r["reloads"] == 1 and r["reloads_refused"] == 1 for r in reports.values()), reports
            return next(iter(old.values())), next(iter(new.values()))

    try:
        old, new = asyncio.run(scenario())
    finally:
        codes = procs.stop()
    assert old != new
    for name in RELOADING:
        log = procs.log_tail(name, 400)
        assert "broken.yaml" in log and "case library reloaded" in log, log
        assert "assignment refused" not in log  # everyone switched together: no digest mismatch
    assert all(c == 0 for c in codes.values()), procs.explain(codes)
