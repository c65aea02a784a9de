"""What the tests share: the repository's paths, a case for the library tests, and helpers for the tests that
run the daemons (a team on a unix socket, the next matching message, free ports)."""

from __future__ import annotations

import asyncio
import socket
import struct
import time
from collections.abc import Callable
from pathlib import Path

from casecoord.net.bus import Inbox
from casecoord.net.team import load_team
from casecoord.net.transport import decode_signed
from casecoord.protocol.messages import Message, Rejected
from lab.launch.processes import Processes, unix_endpoint
from lab.launch.teamfile import LabTeam, write_team

ROOT = Path(__file__).resolve().parents[2]

CASES = ROOT / "cases"

CONFIG = ROOT / "config"


GOOD_CASE = """\
- id: demo-pass
  description: Pass forward and shoot.
  roles: [tm1, tm2]
  problem:
    ball: {x: 0, y: 300}
    teammates:
      tm1: {x: -200, y: 300, theta: 0}
      tm2: {x: 900, y: 900, theta: 180}
  scope:
    ball: {tau_x: 500, tau_y: 400}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
    tm2:
      - go_to: {x: 1000, y: 800, theta: -30}
      - receive: {from: tm1}
      - shoot: {target: left}
"""


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


async def listening(port: int, timeout: float) -> None:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return
        await asyncio.sleep(0.1)
    raise AssertionError(f"the router does not listen on port {port}")


def short_dir(tmp_path: Path) -> Path:
    """Unix socket paths are limited to 107 bytes; pytest's tmp paths can be long."""
    import atexit
    import shutil
    import tempfile

    if len(str(tmp_path)) <= 60:
        return tmp_path
    path = tempfile.mkdtemp(prefix="cc-", dir="/tmp")
    atexit.register(shutil.rmtree, path, ignore_errors=True)  # pytest keeps its own tmp dirs, not this one
    return Path(path)


def a_team(tmp_path: Path, **team: object) -> tuple[Path, str, Path, bytes | None, Processes]:
    """A team config on a unix-socket endpoint in a short directory: (dir, endpoint, config, key, processes)."""
    base = short_dir(tmp_path)
    endpoint = unix_endpoint(base)
    path = write_team(base / "team", LabTeam(endpoint, **team))
    return base, endpoint, path, load_team(path).key, Processes(base / "logs")


async def next_message(inbox: Inbox, match: Callable[[Message], bool], timeout: float,
                       key: bytes | None = None) -> Message:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        for key_expr, data in await inbox.get(timeout=0.2):
            m = decode_signed(key, key_expr, data)
            if not isinstance(m, Rejected) and match(m):
                return m
    raise AssertionError(f"no matching message within {timeout} s")


def png_size(path):
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">II", data[16:24])
