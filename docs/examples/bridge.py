"""An example bridge between real robots and casecoord's robotd: copy this file, then replace its two marked parts.

    python docs/examples/bridge.py --config config/team.toml --robot 1,2 [--rate 30] [--ball X Y]
                                   [--pose ID X Y DEGREES] [--command-timeout S] [--status S]

It joins the team's Zenoh network from the team config, as the daemons do ([bus], waiting for the router up to
``connect_timeout``; with ``[bus] tls`` it uses the ``fieldsim`` certificate, the one the access control lets
put perceptions). Then, at ``--rate`` Hz, it puts each robot's ``Perception`` on
``casecoord/<team>/perception/<id>``, and it applies each ``Command`` that robotd puts on
``casecoord/<team>/command/<id>``. It answers the lab's ``report`` control op on ``report/fieldsim/bridge``.

The robots here are stand-ins: kinematic bodies that do what they are told, and a ball at a fixed spot that they
see within the field of view of the team's field config. Replace ``perceive`` (PERCEPTION) with your perception
and localisation, and ``command`` (MOTION) with your motion layer. The contract: docs/contract.md.

Exit status: 0 stopped by SIGTERM or SIGINT, 2 an invalid command line or config, 3 no network.
"""

from __future__ import annotations

import asyncio
import math
import sys
import time
from dataclasses import dataclass, field

from casecoord.config.args import COORDINATE, DEGREES, ROBOT, ROBOTS, Fields, number, seconds
from casecoord.config.field import FieldConfig
from casecoord.domain.ballmodel import relative, to_frame
from casecoord.domain.motion import wrap
from casecoord.domain.percepts import Command, ContractError, Perception, decode_command, encode_perception
from casecoord.net.node import Log, Node, Throttle, base_parser, control_ops, load_or_exit, quit_on_signals, run

IDENT = "bridge"  # alive/fieldsim/bridge, info/..., report/...


@dataclass
class Robot:
    """One stand-in robot: its pose (exact: the believed pose is the truth here), its walk and its counters."""

    rid: str
    x: float
    y: float
    theta: float
    walk: tuple[float, float, float] = (0.0, 0.0, 0.0)
    holding: bool = False
    held_since: float = 0.0
    ball: tuple[float, float] | None = None  # the last ball estimate (field frame)
    seen_at: float = -math.inf
    frame: int = 0
    commanded: float = -math.inf  # monotonic time of the last command
    commands: int = 0
    actions: dict[str, int] = field(default_factory=dict)
    rejected: int = 0
    sent: dict[int, float] = field(default_factory=dict)  # frame -> when its perception went out (monotonic)
    latency: float | None = None  # s from a perception to the command that answers it
    start: tuple[float, float, float] = field(init=False)  # where it was switched on: its odometry's origin

    def __post_init__(self) -> None:
        self.start = (self.x, self.y, self.theta)


class StandIn:
    """The robots' bodies and the ball, as a team's perception and motion layers would see and drive them."""

    def __init__(self, config: FieldConfig, robots: list[Robot], ball: tuple[float, float]) -> None:
        self.config, self.robots, self.ball = config, {r.rid: r for r in robots}, ball
        self.carpet = (config.field.half_length + 300.0, config.field.half_width + 300.0)

    # --- PERCEPTION: replace with your robot's perception and localisation ----------------------------------

    def perceive(self, r: Robot, t: float) -> Perception:
        """What robot ``r`` perceives at time ``t`` (s, on a clock the team's robots share: here the wall clock).

        Yours: the pose your localisation believes (field frame, mm, rad in [-pi, pi]); the ball as seen now,
        turned into the field frame through that same pose, or the last estimate when not seen; your odometry
        (dead reckoning, no jumps) or None; what the robot sees of the others (``opponents`` matter to robotd)."""
        seen = r.holding or self._in_view(r, *self.ball)
        if seen:
            r.ball, r.seen_at = self.ball, t
        mates = tuple((o.rid, o.x, o.y) for o in self.robots.values() if o is not r and self._in_view(r, o.x, o.y))
        odometry = (*relative(r.start, r.x, r.y), wrap(r.theta - r.start[2]))  # dead reckoning from where it started
        r.frame += 1
        return Perception(r.rid, t, r.frame, r.x, r.y, r.theta, r.ball, seen, 0.0 if seen else t - r.seen_at,
                          r.holding, teammates=mates, odometry=odometry)

    def _in_view(self, r: Robot, x: float, y: float) -> bool:
        lx, ly = relative((r.x, r.y, r.theta), x, y)
        pc = self.config.perception
        return math.hypot(lx, ly) <= pc.max_range and abs(math.atan2(ly, lx)) <= math.radians(pc.fov_half)

    # --- MOTION: replace with your robot's motion layer -----------------------------------------------------

    def command(self, r: Robot, c: Command, now: float) -> None:
        """Take robotd's command: the walk holds until the next one (or the timeout); the action happens once."""
        rc = self.config.robot
        f = c.forward / (rc.max_forward if c.forward >= 0 else rc.max_backward)
        norm = math.sqrt(f * f + (c.left / rc.max_sideways) ** 2 + (c.turn / rc.max_turn) ** 2)
        k = 1.0 / norm if norm > 1.0 else 1.0  # the gait's limits: an ellipsoid of forward, left and turn
        r.walk = (c.forward * k, c.left * k, c.turn * k)
        if c.action == "grab" and not r.holding:
            g, lx, ly = self.config.grab, *relative((r.x, r.y, r.theta), *self.ball)
            if rc.length / 2 <= lx <= rc.length / 2 + g.reach and abs(ly) <= g.half_width:
                r.holding, r.held_since = True, now
        elif c.action == "release":
            r.holding = False
        elif c.action == "kick" and r.holding:  # the ball lands where the kick sends it (no rolling here)
            r.holding = False
            kc = self.config.kicks
            if c.target is not None:  # pass and shot: the aim point, in the robot's own frame
                self.ball = self._clip(to_frame((r.x, r.y, r.theta), *c.target))
            else:
                turn = {"left": math.pi / 2, "right": -math.pi / 2}.get(c.kick or "", 0.0)
                dist = {"forward": kc.forward_median, "dribble": kc.dribble_distance}.get(c.kick or "", kc.side_median)
                self.ball = self._clip((self.ball[0] + dist * math.cos(r.theta + turn),
                                        self.ball[1] + dist * math.sin(r.theta + turn)))
        if c.action != "none":
            r.actions[c.action] = r.actions.get(c.action, 0) + 1

    def advance(self, dt: float, now: float, timeout: float) -> None:
        """Move every robot by its walk for ``dt`` s; a robot without a command for ``timeout`` s stands."""
        for r in self.robots.values():
            if now - r.commanded > timeout:
                r.walk = (0.0, 0.0, 0.0)
            f, left, turn = r.walk
            c, s = math.cos(r.theta), math.sin(r.theta)
            r.x, r.y = self._clip((r.x + (c * f - s * left) * dt, r.y + (s * f + c * left) * dt))
            r.theta = wrap(r.theta + turn * dt)
            if r.holding and now - r.held_since >= self.config.grab.hold_limit:
                r.holding = False  # the rules' holding limit
            if r.holding:
                self.ball = to_frame((r.x, r.y, r.theta), self.config.robot.length / 2 + self.config.field.ball_radius,
                                     0.0)

    def _clip(self, p: tuple[float, float]) -> tuple[float, float]:
        hx, hy = self.carpet
        return (max(-hx, min(hx, p[0])), max(-hy, min(hy, p[1])))


# --- the bridge: the bus, the clock, the counters (keep) -------------------------------------------------------


class Bridge:
    def __init__(self, node: Node, world: StandIn, rate: float, timeout: float, status: float) -> None:
        self.node, self.world, self.log = node, world, node.log
        self.rate, self.timeout, self.status = rate, timeout, status
        self.throttle = Throttle(self.log)

    def take(self, key: str, data: bytes) -> None:
        """A sample of ``command/<id>`` (on Zenoh's thread, under the bus's lock, as it arrives): applied when it
        is well formed and for one of our robots."""
        now = time.monotonic()
        rid = self.node.keys.last(key)
        r = self.world.robots.get(rid)
        if r is None:
            return  # another bridge's robot
        try:
            c = decode_command(data)
        except ContractError as exc:
            r.rejected += 1
            self.throttle.warn("command rejected", robot=rid, why=str(exc)[:120])
            return
        if c.robot != rid:
            r.rejected += 1
            self.throttle.warn("command under another robot's key", key=key, robot=c.robot)
            return
        r.commanded, r.commands = now, r.commands + 1
        if c.frame in r.sent:
            r.latency = now - r.sent[c.frame]
        self.world.command(r, c, now)

    def report(self) -> dict:
        return {"role": "fieldsim", "id": IDENT, "ball": [round(v, 1) for v in self.world.ball], "robots": {
            r.rid: {"x": round(r.x, 1), "y": round(r.y, 1), "theta": round(r.theta, 4), "holding": r.holding,
                    "frames": r.frame, "commands": r.commands, "actions": r.actions, "rejected": r.rejected,
                    "latency_ms": None if r.latency is None else round(r.latency * 1000, 1)}
            for r in self.world.robots.values()}}

    async def main(self, stop: asyncio.Event) -> None:
        node, keys, bus, world = self.node, self.node.keys, self.node.bus, self.world
        await node.join(stop)  # exit 3 without the network, 2 for a bus config that cannot work, 0 on SIGTERM
        bus.on_handler_error = lambda key, exc: self.throttle.warn("command failed", key=key, error=repr(exc)[:200])
        bus.handle(keys.command("*"), self.take)
        control = bus.subscribe(keys.control)
        node.announce()
        beat = asyncio.create_task(node.heartbeat())
        stopper = asyncio.ensure_future(stop.wait())
        last = due = logged = time.monotonic()
        try:
            while not stop.is_set():
                with bus.lock:  # what the command handler touches
                    now = time.monotonic()
                    world.advance(now - last, now, self.timeout)
                    last = now
                    for op in control_ops(control.drain(), self.throttle, False, IDENT, node.control_auth,
                                          node.control_rejected):
                        if op["op"] == "report":
                            bus.put_json(keys.report("fieldsim", IDENT), {**self.report(), "request": op.get("id")})
                    t = time.time()
                    for r in world.robots.values():
                        bus.put(keys.perception(r.rid), encode_perception(world.perceive(r, t)))
                        r.sent[r.frame] = time.monotonic()
                        r.sent.pop(r.frame - 300, None)
                    if now - logged >= self.status:
                        logged = now
                        for rid, s in self.report()["robots"].items():
                            self.log.info("robot", robot=rid, **s)
                due = max(due + 1.0 / self.rate, now)  # late: no catching up
                wait = due - time.monotonic()
                if wait > 0:
                    await asyncio.wait({stopper}, timeout=wait)
        finally:
            beat.cancel()
            stopper.cancel()
            await node.leave()
            self.log.info("stopped", **{f"robot_{rid}": f"{s['frames']} perceptions, {s['commands']} commands, "
                                        f"{s['rejected']} rejected" for rid, s in self.report()["robots"].items()})


def main(argv: list[str] | None = None) -> int:
    quit_on_signals()
    p = base_parser("bridge", "An example bridge: stand-in robots' perceptions out, robotd's commands in.")
    p.add_argument("--robot", type=ROBOTS, metavar="IDS",
                   help="the robots it stands for, e.g. 1,2 (default: every robot of the team)")
    p.add_argument("--rate", type=number("Hz", 1.0, 200.0), default=30.0, metavar="HZ",
                   help="perceptions per second, per robot (default 30)")
    p.add_argument("--ball", nargs=2, type=COORDINATE, default=(0.0, 0.0), metavar=("X", "Y"),
                   help="where the ball lies, mm, field frame (default: the centre)")
    p.add_argument("--pose", action=Fields, slots=(ROBOT, COORDINATE, COORDINATE, DEGREES), default=[],
                   metavar=("ID", "X", "Y", "DEGREES"), help="a robot's start pose (default: in our half, facing +x)")
    p.add_argument("--command-timeout", type=seconds(0.05, 10.0), default=0.5, metavar="S",
                   help="s without a command after which a robot stands (default 0.5)")
    p.add_argument("--status", type=seconds(0.1, 3600.0), default=5.0, metavar="S",
                   help="s between status lines (default 5)")
    args = p.parse_args(argv)
    log = Log("bridge", args.log_format, args.log_level)
    team = load_or_exit(args.config, log)
    ids = args.robot or team.file.team.robots
    poses = {rid: (x, y, wrap(math.radians(deg))) for rid, x, y, deg in args.pose}
    hx, hy = team.field.field.half_length + 300.0, team.field.field.half_width + 300.0
    problems = [f"robot {rid} is not one of the team's robots {', '.join(team.file.team.robots)}"
                for rid in ids if rid not in team.file.team.robots]
    problems += [f"--pose {rid}: not one of --robot {','.join(ids)}" for rid in poses if rid not in ids]
    problems += [f"{what} ({x:g}, {y:g}) is off the carpet (|x| <= {hx:g}, |y| <= {hy:g} mm)"
                 for what, (x, y) in [("--ball", args.ball)] + [(f"--pose {rid}", v[:2]) for rid, v in poses.items()]
                 if abs(x) > hx or abs(y) > hy]
    if problems:
        log.error("refusing to start: " + "; ".join(problems), config=str(args.config))
        return 2
    robots = [Robot(rid, *poses.get(rid, (-1900.0, 600.0 * (k - (len(ids) - 1) / 2), 0.0))) for k, rid in
              enumerate(ids)]
    world = StandIn(team.field, robots, tuple(args.ball))
    bridge = Bridge(Node(team, "fieldsim", IDENT, log), world, args.rate, args.command_timeout, args.status)
    return run(bridge.main)


if __name__ == "__main__":
    sys.exit(main())
