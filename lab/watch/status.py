"""``casecoord status [--config TEAM.toml] [--json] [--wait S]``: what a running team is doing, in one look: the
GameController's state as the robots hear it, and each robot's state machine, game state, penalty and the case
it plays (from the daemons' reports, asked over the team's keys). With ``--json`` the last line is one JSON
object (docs/gamecontroller.md)."""

from __future__ import annotations

import asyncio
import contextlib
import json
import sys
import time
from collections import Counter
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from casecoord.domain.gamecontroller import GameView, SharedStates
from casecoord.domain.percepts import ContractError, decode_perception
from casecoord.net.bus import Bus, Keys
from casecoord.net.node import join_bus, team_or_say
from casecoord.net.transport import decode_signed
from casecoord.protocol.auth import ControlAuth
from casecoord.protocol.messages import Rejected, Status, TeamState


def summary(team: Any, reports: dict[str, dict], game: dict | None) -> dict[str, Any]:
    """The status JSON from the robots' reports (``robot/<id>``) and the game state they publish."""
    robots: dict[str, Any] = {}
    packets = 0
    for rid in team.file.team.robots:
        r = reports.get(f"robot/{rid}")
        if r is None:
            robots[rid] = {"state": None, "penalized": None, "game_state": None, "execution": None,
                           "answered": False}
            continue
        gc = r.get("gamecontroller") or {}
        packets += gc.get("packets", 0)
        robots[rid] = {"state": r.get("state"), "penalized": bool(r.get("penalized")),
                       "game_state": r.get("game_state"), "execution": r.get("execution"), "answered": True}
    # on in the file, or for this run (`casecoord up --gamecontroller`): the robots' reports say
    enabled = team.file.gamecontroller.enabled or any(r.get("gamecontroller") for r in reports.values())
    if game is None:
        g = {"state": None if enabled else "PLAYING", "set_play": None if enabled else "NONE", "secs_remaining": None,
             "kicking_team": None, "score": None}
    else:
        g = {"state": game["state"], "set_play": game["set_play"], "secs_remaining": game["secs_remaining"],
             "kicking_team": game["kicking"], "score": game["score"], "first_half": game["first_half"],
             "source": game["source"]}
    return {"game": {**g, "packets": packets, "gamecontroller": enabled}, "robots": robots}


def table(s: dict[str, Any]) -> str:
    g = s["game"]
    if not g["gamecontroller"]:
        head = "game: no GameController ([gamecontroller] enabled = false): always PLAYING"
    elif g["state"] is None:
        head = f"game: no GameController state heard yet ({g['packets']} packets)"
    else:
        secs = g["secs_remaining"]
        clock = f"{secs // 60}:{secs % 60:02d} left" if secs >= 0 else f"{-secs} s over"
        head = (f"game: {g['state']}  set play {g['set_play']}  {clock} "
                f"({'first' if g['first_half'] else 'second'} half)  kicking {g['kicking_team']}  "
                f"score {g['score'][0]}:{g['score'][1]}  packets {g['packets']}  from {g['source']}")
    rows = [f"{'robot':<6} {'state':<12} {'game':<10} {'penalised':<10} execution"]
    for rid, r in s["robots"].items():
        if not r["answered"]:
            rows.append(f"{rid:<6} (no answer)")
            continue
        rows.append(f"{rid:<6} {r['state']:<12} {r['game_state']:<10} {'yes' if r['penalized'] else 'no':<10} "
                    f"{r['execution'] or '-'}")
    return "\n".join([head, *rows])


async def gather(team: Any, wait: float, who: str) -> tuple[int | None, dict[str, dict], dict | None]:
    """Join the team's bus, ask every robot for its report and listen to the game states for ``wait`` seconds
    (less once every robot answered and a game state came, or none is expected)."""
    keys = Keys(team.name)
    bus = Bus(team.file.bus, identity="lab")
    failed = await join_bus(bus, None, who)
    if failed is not None:
        return failed, {}, None
    try:
        inbox = bus.subscribe(keys.report("*", "*"))
        games = bus.subscribe(keys.game("*"))
        auth = ControlAuth(team.key) if team.key else None
        shared = SharedStates(GameView("", 1e9), auth)
        request = f"status-{time.time_ns()}"
        want = {f"robot/{r}" for r in team.file.team.robots}
        got: dict[str, dict] = {}
        end = time.monotonic() + wait
        sent = -1e9
        nonce = 0
        while time.monotonic() < end:
            if time.monotonic() - sent >= 1.0:
                nonce += 1
                op = json.dumps({"op": "report", "id": request, "nonce": nonce}, separators=(",", ":")).encode()
                bus.put(keys.control, auth.sign(keys.control, op, time.time()) if auth else op)
                sent = time.monotonic()
            for key, data in await inbox.get(timeout=0.1):
                try:
                    r = json.loads(data)
                except ValueError:
                    continue
                if isinstance(r, dict) and r.get("request") == request:
                    got["/".join(key.split("/")[-2:])] = r
            for key, data in games.drain():
                shared.heard(key, data, time.monotonic(), time.time())
            listening = any(r.get("gamecontroller") for r in got.values())
            if want <= set(got) and (shared.view.current is not None or not listening):
                break
        game = shared.view.current.to_dict() if shared.view.current is not None else None
        if game is None:  # no state on the keys within the wait: the robots' last one, from their reports
            for r in got.values():
                state = (r.get("gamecontroller") or {}).get("state")
                if state is not None:
                    game = state
                    break
        return None, got, game
    finally:
        await bus.close()


def status(args: Any) -> int:
    """Exit 0 when every robot answered, 1 when some did not, 2 for a config that cannot work, 3 without a
    network to join."""
    who = "casecoord status"
    team = team_or_say(args.config, who)
    if team is None:
        return 2
    failed, reports, game = asyncio.run(gather(team, args.wait, who))
    if failed is not None:
        return failed
    s = summary(team, reports, game)
    print(table(s), flush=True)
    missing = [r for r, v in s["robots"].items() if not v["answered"]]
    if missing:
        print(f"{who}: no answer from robot {', '.join(missing)} within {args.wait:g} s (is the team up? "
              f"`casecoord up --config {args.config}` starts one)", file=sys.stderr)
    if args.json:
        print(json.dumps(s, separators=(",", ":")))
    return 1 if missing else 0


@dataclass
class Arrivals:
    """What a real field sends (``casecoord up --no-fieldsim``): perceptions per robot, the newest one's field
    time, when it came, and how many could not be decoded."""

    robots: tuple[str, ...]
    count: Counter[str] = field(default_factory=Counter)
    came: dict[str, float] = field(default_factory=dict)  # monotonic
    t: float | None = None
    bad: int = 0

    def take(self, key: str, data: bytes, now: float) -> str | None:
        """One sample of ``perception/<id>``; the robot id when it is that robot's first perception."""
        rid = key.rsplit("/", 1)[-1]
        try:
            p = decode_perception(data)
        except ContractError:
            self.bad += 1
            return None
        if p.robot != rid or rid not in self.robots:
            self.bad += 1
            return None
        self.count[rid] += 1
        self.came[rid] = now
        self.t = p.t if self.t is None else max(self.t, p.t)
        return rid if self.count[rid] == 1 else None

    def line(self, now: float) -> str:
        parts = [f"{r}: {self.count[r]} ({now - self.came[r]:.1f} s ago)" if self.count[r] else f"{r}: none yet"
                 for r in self.robots]
        return "perceptions " + "  ".join(parts) + (f"  undecodable {self.bad}" if self.bad else "")


def status_line(t: float | None, robots: Mapping[str, str | None], *parts: str) -> str:
    """A live line of what a team does (``casecoord up``, ``casecoord view``): the game's time, each robot's
    state, then what the command adds."""
    head = "t=      -" if t is None else f"t={t:7.1f}s"
    return "  ".join([head, " ".join(f"{rid}:{s or '-'}" for rid, s in sorted(robots.items())), *parts])


def up_line(state: dict[str, Any], arrivals: Arrivals | None = None, now: float | None = None) -> str:
    """The launcher's live line: the case, and the kicks (fieldsim's clock) or, with a real field
    (``arrivals``), what perceptions came."""
    case = f"case={state.get('case') or '-'}"
    if arrivals is not None:
        return status_line(arrivals.t, state.get("robots", {}), case,
                           arrivals.line(time.monotonic() if now is None else now))
    kicks = state.get("kicks", {})
    return status_line(state.get("t", 0.0), state.get("robots", {}), case,
                       f"pass={kicks.get('pass', 0)} to_goal={kicks.get('to_goal', 0)} free={kicks.get('free', 0)}")


async def watch_status(bus: Bus, keys: Keys, state: dict[str, Any], key: bytes | None = None,
                       arrivals: Arrivals | None = None, first: Callable[[str], None] | None = None) -> None:
    """Keep ``state`` current from the clock, the team states and the coordinator's status announcements
    (``key``: the team key, when messages are signed); with ``arrivals``, the perceptions too (``first(rid)``
    at each robot's first)."""
    clock = bus.subscribe(keys.clock)
    msgs = bus.subscribe(keys.team_state("*"))
    bus.subscribe(keys.coord("*", "*"), inbox=msgs)  # with a [channel], team states go per receiver here
    perceptions = bus.subscribe(keys.perception("*")) if arrivals is not None else None
    while True:
        for _, data in clock.drain():
            with contextlib.suppress(ValueError):
                c = json.loads(data)
                state.update(t=c.get("t", 0.0), kicks=c.get("kicks", {}))
        if perceptions is not None:
            now = time.monotonic()
            for key_expr, data in perceptions.drain():
                rid = arrivals.take(key_expr, data, now)
                if rid is not None and first is not None:
                    first(rid)
        for key_expr, data in await msgs.get(timeout=0.2):
            m = decode_signed(key, key_expr, data)
            if isinstance(m, Rejected):
                continue
            if isinstance(m, TeamState):
                state.setdefault("robots", {})[m.sender] = m.state
            elif isinstance(m, Status):
                state["case"] = m.case if m.phase in ("assigned", "executing") else None
                state.setdefault("executions", set()).add(m.exec_id)
