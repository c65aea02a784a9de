"""``casecoord gc``: a scripted GameController for tests and demos, on UDP. It sends the SPL GameController's
packets (casecoord.domain.gamecontroller: ``RGme`` version 18) to an address, following a timeline file
(:mod:`lab.sim.gcscript`, sans-IO), and prints the return packets (``RGrt`` version 4) the robots send back; with
``--referee`` it follows fieldsim's referee over the team's keys (:func:`run_referee`).
"""
from __future__ import annotations

import asyncio
import json
import signal
import socket
import sys
import time
from collections import Counter
from collections.abc import Callable
from typing import Any

from casecoord.domain import gamecontroller as gc
from casecoord.net.bus import Bus, Keys
from casecoord.net.node import join_bus, team_or_say
from lab.sim.gcscript import RefereeGameController, ScriptedGameController, Timeline, describe, load_timeline


class _Returns(asyncio.DatagramProtocol):
    def __init__(self, on: Callable[[bytes, tuple[str, int]], None]) -> None:
        self.on = on

    def datagram_received(self, data: bytes, addr: tuple[str, int]) -> None:
        self.on(data, addr)


async def run(timeline: Timeline, to: tuple[str, int], returns: tuple[str, int] | None, speed: float = 1.0,
              linger: float = 1.0, say: Callable[[str], None] = print, verbose: bool = False) -> dict[str, Any]:
    """Send the timeline's packets to ``to`` (broadcast allowed) at its rate, ``speed`` times as fast as written;
    listen for return packets on ``returns``; the figures at the end."""
    loop = asyncio.get_running_loop()
    script = ScriptedGameController(timeline)
    got: Counter[str] = Counter()
    bad: Counter[str] = Counter()
    last: dict[str, gc.ReturnData] = {}
    t0 = time.monotonic()

    def on_return(data: bytes, addr: tuple[str, int]) -> None:
        try:
            r = gc.decode_return(data)
        except gc.PacketError as exc:
            bad[str(exc)] += 1
            return
        who = f"{r.team_num}/{r.player_num}"
        if who not in got or verbose:
            x, y, th = r.pose
            say(f"t={(time.monotonic() - t0) * speed:7.1f} s  return from team {r.team_num} player {r.player_num} "
                f"at {addr[0]}: pose ({x:.0f}, {y:.0f}, {th:.2f}), ball {r.ball_age:.1f} s old, "
                f"{'fallen' if r.fallen else 'up'}")
        got[who] += 1
        last[who] = r

    sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sender.setsockopt(socket.SOL_SOCKET, socket.SO_BROADCAST, 1)
    sender.setblocking(False)
    listener = None
    if returns is not None:
        try:
            listener, _ = await loop.create_datagram_endpoint(lambda: _Returns(on_return), local_addr=returns,
                                                              reuse_port=True)
        except OSError as exc:
            sender.close()
            raise OSError(f"--bind {returns[0]} --returns {returns[1]}: cannot listen there "
                          f"({exc.strerror or exc})") from None
    sent = 0
    try:
        period = 1.0 / timeline.rate
        while True:
            t = (time.monotonic() - t0) * speed
            for e in script.advance(t):
                say(f"t={e.t:7.1f} s  {describe(e, timeline)}")
            try:
                sender.sendto(script.packet(t).encode(), to)
            except OSError as exc:
                raise OSError(f"--to {to[0]}:{to[1]}: cannot send there ({exc.strerror or exc})") from None
            sent += 1
            if t >= timeline.end + linger * speed:
                break
            await asyncio.sleep(period / speed)
    finally:
        sender.close()
        if listener is not None:
            listener.close()
    return {"packets_sent": sent, "returns": dict(sorted(got.items())), "bad_returns": dict(bad),
            "last": {k: {"pose": list(r.pose), "ball_age": r.ball_age, "ball": list(r.ball), "fallen": r.fallen}
                     for k, r in sorted(last.items())},
            "score": dict(script.score), "state": script.state}


def main_referee(args: Any) -> int:
    """``casecoord gc --referee``: exit 0 when stopped or the field's game ended, 2 for a config that cannot work,
    3 without a network to join or an address to send to."""
    team = team_or_say(args.config, "casecoord gc")
    if team is None:
        return 2
    if team.field.referee.restarts != "spl":
        print("casecoord gc: the field's referee puts the ball back at the centre after outs ([referee] restarts = "
              "\"centre\"): there will be kick-offs but no set plays; set restarts = \"spl\" in the field config for "
              "them", file=sys.stderr)
    host, _, port = args.to.rpartition(":")
    print(f"casecoord gc: fieldsim's referee of team {team.name} drives the packets to {host}:{port}", flush=True)

    async def go() -> dict[str, Any]:
        stop = asyncio.Event()
        loop = asyncio.get_running_loop()
        for sig in (signal.SIGTERM, signal.SIGINT):
            loop.add_signal_handler(sig, stop.set)
        return await run_referee(team, (host, int(port)), lambda s: print(s, flush=True), stop)

    try:
        out = asyncio.run(go())
    except OSError as exc:
        print(f"casecoord gc: {exc}", file=sys.stderr)
        return 3
    if "exit" in out:
        return out["exit"]
    print(f"sent {out['packets_sent']} packets; score {out['score'].get('home', 0)}:{out['score'].get('away', 0)}, "
          f"{out['kick_offs']} kick-offs, set plays {out['set_plays'] or 'none'}")
    if args.json:
        print(json.dumps(out))
    return 0


def main(args: Any) -> int:
    """``casecoord gc`` (lab.cli parses the options)."""
    if args.referee:
        if args.timeline is not None:
            print("casecoord gc: give a TIMELINE or --referee, not both", file=sys.stderr)
            return 2
        return main_referee(args)
    if args.timeline is None:
        print("casecoord gc: give a TIMELINE file, or --referee to follow fieldsim's referee", file=sys.stderr)
        return 2
    timeline = load_timeline(args.timeline)
    host, _, port = args.to.rpartition(":")
    returns = None if args.returns == 0 else (args.bind, args.returns)
    print(f"casecoord gc: {len(timeline.events)} events over {timeline.end:g} s to {host}:{port} at "
          f"{timeline.rate:g} packets/s" + (f", return packets on {args.bind}:{args.returns}" if returns else ""),
          flush=True)
    try:
        out = asyncio.run(run(timeline, (host, int(port)), returns, args.speed, say=lambda s: print(s, flush=True),
                              verbose=args.verbose))
    except BrokenPipeError:
        raise
    except OSError as exc:
        print(f"casecoord gc: {exc}", file=sys.stderr)
        return 3
    print(f"sent {out['packets_sent']} packets; return packets: "
          + (", ".join(f"team {k.split('/')[0]} player {k.split('/')[1]}: {n}" for k, n in out["returns"].items())
             or "none") + (f"; bad ones: {out['bad_returns']}" if out["bad_returns"] else ""))
    if args.json:
        print(json.dumps(out))
    return 0


class _FieldEvent:
    """A field event as fieldsim puts it on ``field`` (its ``as_dict``), with the attributes the controller reads."""

    __slots__ = ("data", "kind", "robots")

    def __init__(self, d: dict[str, Any]) -> None:
        self.kind = d.get("kind", "")
        self.robots = tuple(str(r) for r in d.get("robots", ()))
        self.data = d


async def run_referee(team: Any, to: tuple[str, int], say: Callable[[str], None] = print,
                      stop: asyncio.Event | None = None, half_seconds: int = 600) -> dict[str, Any]:
    """``casecoord gc --referee``: a GameController that fieldsim's referee drives over the team's keys. It reads
    fieldsim's true states and events (``field``: goals, kick-offs, set plays, kicks; in the field's clock), runs
    a :class:`RefereeGameController` on them, and sends its packets to ``to``: at once on every change, and twice
    a second of wall time. Ends when ``stop`` is set or the field's game is over."""
    keys = Keys(team.name)
    bus = Bus(team.file.bus, identity="lab")
    failed = await join_bus(bus, stop, "casecoord gc")
    if failed is not None:
        return {"exit": failed}
    inbox = bus.subscribe(keys.field)
    sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sender.setsockopt(socket.SOL_SOCKET, socket.SO_BROADCAST, 1)
    sender.setblocking(False)
    ctrl: RefereeGameController | None = None
    sent, last_wall, shown = 0, 0.0, ""
    last_t = -1.0
    stop = stop or asyncio.Event()
    try:
        while not stop.is_set():
            changed = False
            for _, data in await inbox.get(timeout=0.25):
                try:
                    f = json.loads(data)
                    t = float(f["t"])
                except (ValueError, TypeError, KeyError):
                    continue
                if ctrl is None or t < last_t - 1.0:  # the first state, or a new game (the field's clock went back)
                    team_of = {str(r[0]): str(r[4]) for r in f.get("robots", []) if len(r) >= 5}
                    ctrl = RefereeGameController(team_of, home=team.file.gamecontroller.team_number,
                                                 away=(team.file.gamecontroller.team_number % 254) + 1,
                                                 half_seconds=half_seconds, players=len(team.file.team.robots),
                                                 start=t)
                    say(f"t={t:7.1f} s  following fieldsim's referee (robots {', '.join(sorted(team_of))})")
                last_t = t
                before = (ctrl.script.state, ctrl.script.set_play, ctrl.script.kicking, dict(ctrl.script.score))
                ctrl.observe(t, [_FieldEvent(e) for e in f.get("events", []) if isinstance(e, dict)])
                now = (ctrl.script.state, ctrl.script.set_play, ctrl.script.kicking, dict(ctrl.script.score))
                if now != before:
                    changed = True
                    state, set_play, kicking, score = now
                    line = (f"{state}" + (f", {set_play.lower().replace('_', ' ')}" if set_play != "NONE" else "")
                            + (f", kicking {kicking}" if kicking != "none" else "")
                            + f", score {score['home']}:{score['away']}")
                    if line != shown:
                        say(f"t={t:7.1f} s  {line}")
                        shown = line
                if f.get("final"):
                    stop.set()
            if ctrl is not None and (changed or time.monotonic() - last_wall >= 0.5):
                try:
                    sender.sendto(ctrl.packet(last_t).encode(), to)
                except OSError as exc:
                    raise OSError(f"--to {to[0]}:{to[1]}: cannot send there ({exc.strerror or exc})") from None
                sent += 1
                last_wall = time.monotonic()
    finally:
        sender.close()
        await bus.close()
    s = ctrl.script if ctrl is not None else None
    return {"packets_sent": sent, "score": dict(s.score) if s else {}, "state": s.state if s else None,
            "set_plays": dict(ctrl.set_plays) if ctrl else {}, "kick_offs": ctrl.kickoffs if ctrl else 0}
