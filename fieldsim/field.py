"""A whole simulated field: the world, the referee, every robot's senses, and the scripted opponents.

Robots of the team are driven from outside through the perception/command contract
(:mod:`casecoord.domain.percepts`); opponent robots are scripted unless told otherwise.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from casecoord.config.field import FieldConfig
from casecoord.domain.percepts import Command, Perception
from fieldsim.referee import Referee
from fieldsim.scripted import opponents_for
from fieldsim.sensing import Senses
from fieldsim.world import OPPONENT, OWN, Event, RobotSpec, World

LINEUP = ((-1900.0, -500.0), (-1900.0, 500.0), (-1750.0, -1000.0), (-1750.0, 1000.0),  # the paper's pair first
          (-2400.0, 0.0), (-1200.0, -500.0), (-1200.0, 500.0))  # up to an SPL team of 7: one in front of our goal
OPPONENT_LINEUP = ((2500.0, 0.0), (1100.0, 0.0), (1100.0, 400.0), (1100.0, 800.0), (1100.0, 1200.0),  # goalie first
                   (600.0, -600.0), (1700.0, -800.0))


def paper_lineup(robots: int = 2, opponents: int = 0) -> list[RobotSpec]:
    """The paper's experiment-2 start: our robots (up to 7) in their defence area; opponents (goalie first) at
    their end."""
    if not 0 <= robots <= len(LINEUP):
        raise ValueError(f"a lineup has up to {len(LINEUP)} of our robots, got {robots}")
    if not 0 <= opponents <= len(OPPONENT_LINEUP):
        raise ValueError(f"a lineup has up to {len(OPPONENT_LINEUP)} opponents, got {opponents}")
    ours = [RobotSpec(str(k + 1), OWN, *LINEUP[k], 0.0) for k in range(robots)]
    theirs = [RobotSpec("g" if k == 0 else f"d{k}", OPPONENT, *OPPONENT_LINEUP[k], math.pi) for k in range(opponents)]
    return ours + theirs


class Simulation:
    """One field. Call :meth:`perceive` for each controlled robot, :meth:`apply` its command, then :meth:`step`."""

    def __init__(self, config: FieldConfig, robots: Sequence[RobotSpec], seed: int = 0,
                 scripted_opponents: bool = True, reset_on_out: bool = True, keep_events: int | None = None) -> None:
        self.config = config
        self.world = World(config, robots, seed)
        self.world.place_ball(0.0, 0.0)
        self.referee = Referee(self.world, reset_on_out=reset_on_out, keep=keep_events)
        self.senses = Senses(self.world, seed)
        self.opponents, self.eyes = opponents_for(self.world, seed) if scripted_opponents else ([], None)
        self._index = {rid: i for i, rid in enumerate(self.world.ids)}
        self.benched: set[str] = set()  # robots the GameController's penalties took off the field

    @property
    def t(self) -> float:
        return self.world.t

    def follow_penalties(self, penalised: set[str]) -> list[str]:
        """The GameController's penalties, as the SPL's assistant referees carry them out: a robot newly penalised
        is taken off the field (it lets go of the ball) and stands beside the touchline in our half; one
        unpenalised comes back onto the touchline there, facing the field. Returns the robots moved."""
        w = self.world
        moved = []
        for rid in sorted(set(self.benched) ^ (penalised & set(self._index))):
            i = self._index[rid]
            side = 1.0 if w.y[i] >= 0 else -1.0
            x = -w.hl / 2
            if rid in penalised:
                if w.holder == i:
                    w.place_ball(w.bx, w.by)
                w.place_robot(i, x, side * (w.hw + 200.0), -side * math.pi / 2)
                self.benched.add(rid)
            else:
                w.place_robot(i, x, side * (w.hw - 100.0), -side * math.pi / 2)
                self.benched.discard(rid)
            moved.append(rid)
        return moved

    def index(self, robot: str) -> int:
        try:
            return self._index[robot]
        except KeyError:
            raise KeyError(f"unknown robot {robot!r}; the field has {', '.join(self._index)}") from None

    def perceive(self, robot: str) -> Perception:
        return self.senses.perceive(self.index(robot))

    def apply(self, command: Command) -> bool:
        """Walk as commanded and do the action; returns whether the action happened (a grab or kick can fail)."""
        i = self.index(command.robot)
        w = self.world
        w.walk(i, command.forward, command.left, command.turn)
        if command.action == "grab":
            return w.grab(i)
        if command.action == "kick":
            target = None
            if command.target is not None:  # the aim is in the robot's own frame: it turns with the true pose
                lx, ly = command.target
                c, s = math.cos(w.th[i]), math.sin(w.th[i])
                target = (w.x[i] + c * lx - s * ly, w.y[i] + s * lx + c * ly)
            return w.kick(i, command.kick or "forward", target)
        if command.action == "release":
            return w.release(i)
        return True

    def step(self) -> list[Event]:
        """Scripted opponents act, the world advances a frame, the referee rules; all of the frame's events."""
        if self.eyes is not None:
            self.eyes.update()
        for o in self.opponents:
            o.act()
        events = self.world.step()
        ruled = self.referee.observe(events)
        return events + ruled if ruled else events
