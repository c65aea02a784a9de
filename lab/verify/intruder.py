"""``casecoord intrude --config TEAM.toml``: the other team on our Zenoh network, for testing a team's defences.

It reads only the ``[team]`` and ``[bus]`` tables of the config (never the team key), joins the network like a
daemon, records the team's real messages and, while the game clock runs (``--from``/``--until``, simulated
seconds), puts under the team's own keys:

* forged coordination messages (Abort, Assign, Go, Status, Done, team states), unsigned and signed with a key of
  its own, in the coordinator's and the robots' names;
* replays of real messages, byte for byte, ``--replay-delay`` simulated seconds after they were sent (a replay
  within the sender's retransmission time is a duplicate: the receiver acks it again and drops it);
* forged control ops (a trial set-up, a pause), unsigned.

It prints (and with ``--json FILE`` writes) what it put, per key, so that a test can check that every one of
them was refused. Once it listens it declares the liveliness token ``alive/tool/intruder``, so that a lab that
starts it before the team (``lab.launch.daemon_runs.play_zenoh``'s ``extra``) knows when the game may begin.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import json
import random
import sys
import time
from collections import Counter, deque
from pathlib import Path
from typing import Any

import zenoh
from pydantic import ValidationError

from casecoord.config import args as A
from casecoord.config.base import ConfigError
from casecoord.config.loading import one_line, read_toml
from casecoord.config.network import BusConfig
from casecoord.config.teamfile import COORDINATOR
from casecoord.domain.machines import RobotState
from casecoord.net.bus import Bus, Keys
from casecoord.net.node import join_bus
from casecoord.protocol.auth import Signer
from casecoord.protocol.messages import Abort, Assign, Done, Go, Status, TeamState, encode

OWN_KEY = b"the other team's key, not ours!!"
FORGED_SEQ = 2**30


def forgeries(rng: random.Random, robots: list[str], exec_id: int) -> list[tuple[str, Any]]:
    """(sender, message) pairs an attacker would like a team to believe."""
    seq = rng.randrange(FORGED_SEQ, 2**31)  # far above any real sequence: a forgery that got in would show
    c = COORDINATOR
    r = rng.choice(robots)
    return [
        (c, Abort(c, seq, exec_id, "network", c)),
        (c, Assign(c, seq + 1, exec_id + 1, "att-wing-cross", False, bytes(8), tuple(robots[:2]), (0.0, 0.0))),
        (c, Go(c, seq + 2, exec_id)),
        (c, Status(c, seq + 3, exec_id, "aborted", "att-wing-cross", False, bytes(8), tuple(robots[:2]), (0.0, 0.0))),
        (r, Done(r, seq + 4, exec_id, True)),
        (r, TeamState(r, seq + 5, 1.0, 4000.0, 0.0, 0.0, (4200.0, 0.0), 0.0, RobotState.WAIT_INFO, 0)),
    ]


async def intrude(bus: Bus, cfg: dict[str, Any], start: float, until: float, replay_delay: float, period: float,
                  seed: int, idle: float = 30.0) -> dict[str, Any]:
    """The attack over ``bus`` (opened) on the team of ``cfg``; what it put."""
    team = cfg.get("team", {})
    robots = [str(r) for r in team.get("robots", ["1", "2"])]
    keys = Keys(team.get("name", "blue"))
    rng = random.Random(seed)
    sent: dict[str, Counter[str]] = {}  # key -> {"forged": n, "replay": n, "control": n}
    kinds: Counter[str] = Counter()
    ours: set[bytes] = set()  # what we put comes back to our own subscriber: not a real message
    try:
        clock = bus.subscribe(keys.clock)
        real = bus.subscribe(keys.coord("*", "*"))
        bus.subscribe(keys.team_state("*"), inbox=real)
        bus.token(keys.alive("tool", "intruder"))  # watching: a lab that started it first may start the game
        # then reach every daemon (in peer mode the links to each form one by one, and peers do not relay)
        tokens = bus.watch(keys.alive("*", "*"))
        want = {*(f"robot/{r}" for r in robots), f"retriever/{team.get('retriever', robots[0])}", "fieldsim/field"}
        seen: set[str] = set()
        end = time.monotonic() + 20
        while not want <= seen and time.monotonic() < end:
            for key, change in await tokens.get(timeout=0.2):
                (seen.add if change == b"+" else seen.discard)("/".join(key.split("/")[-2:]))
        recorded: deque[tuple[float, str, bytes]] = deque(maxlen=4096)
        t, exec_id, last = 0.0, 1, -1e9

        def put(key: str, data: bytes, kind: str) -> None:
            # blocking: none of the intruder's puts is dropped on its own side, so the daemons' counts can be
            # checked against what it sent (the daemons' own puts stay best effort)
            bus.session.put(key, data, congestion_control=zenoh.CongestionControl.BLOCK, express=True)
            ours.add(data)
            sent.setdefault(key, Counter())[kind.split()[0]] += 1
            kinds[kind] += 1

        ticked = time.monotonic()
        while t < until and time.monotonic() - ticked < idle:  # the game ended early: stop too
            for _, data in clock.drain():
                with contextlib.suppress(ValueError, KeyError, TypeError):
                    t = float(json.loads(data)["t"])
                    ticked = time.monotonic()
            for key, data in await real.get(timeout=0.05):
                if data not in ours and len(recorded) < recorded.maxlen:
                    recorded.append((t, key, data))
            if t < start or t - last < period:
                continue
            last = t
            for sender, msg in forgeries(rng, robots, exec_id):
                dst = COORDINATOR if sender != COORDINATOR else rng.choice([*robots, "all"])
                key = keys.team_state(sender) if isinstance(msg, TeamState) else keys.coord(sender, dst)
                data = encode(msg)
                put(key, data, f"forged {type(msg).__name__} (unsigned)")
                put(key, Signer(OWN_KEY, 1).sign(key, data), f"forged {type(msg).__name__} (another key)")
            while recorded and recorded[0][0] <= t - replay_delay:
                _, key, data = recorded.popleft()
                put(key, data, "replay")
            for op in ({"op": "pause", "id": "x"}, {"op": "trial", "id": "x", "seed": 1, "ball": [0, 0],
                                                     "robots": [[robots[0], 0, 0, 0]]}):
                put(keys.control, json.dumps(op).encode(), f"control {op['op']} (forged)")
            exec_id = rng.randrange(1, 50)
    finally:
        await bus.close()
    return {"until": t, "put": sum(kinds.values()), "by_key": {k: dict(v) for k, v in sent.items()},
            "by_kind": dict(kinds)}


def bus_config(path: str, cfg: dict[str, Any]) -> BusConfig | str:
    """The ``[bus]`` table of a team config (``tls`` relative to the file, as the daemons read it), or what is
    wrong with it."""
    raw = dict(cfg.get("bus", {})) if isinstance(cfg.get("bus", {}), dict) else {}
    if isinstance(raw.get("tls"), str):
        raw["tls"] = str(Path(path).resolve().parent / raw["tls"])
    try:
        return BusConfig.model_validate(raw)
    except ValidationError as exc:
        return f"{path}: bus.{one_line(exc)}"


def run(args: argparse.Namespace) -> int:
    who = "casecoord intrude"
    if args.until <= args.start:
        raise A.UsageError(f"--until {args.until:g} must come after --from {args.start:g}")
    try:
        cfg = read_toml(Path(args.config))
    except ConfigError as exc:
        print(f"{who}: {exc}", file=sys.stderr)
        return 2
    config = bus_config(str(args.config), cfg)
    if isinstance(config, str):
        print(f"{who}: {config}", file=sys.stderr)
        return 2
    if config.tls and not args.identity:
        print(f"{who}: the team's bus is TLS ({config.tls}): --identity NAME picks the certificate to join with",
              file=sys.stderr)
        return 2
    t0 = time.monotonic()

    async def main() -> dict[str, Any] | int:
        bus = Bus(config, identity=args.identity)
        failed = await join_bus(bus, None, who)
        if failed is not None:
            return failed
        return await intrude(bus, cfg, args.start, args.until, args.replay_delay, args.period, args.seed, args.idle)

    summary = asyncio.run(main())
    if isinstance(summary, int):
        return summary
    summary["wall_s"] = round(time.monotonic() - t0, 2)
    print(json.dumps(summary))
    if args.json:
        Path(args.json).write_text(json.dumps(summary))
    return 0
