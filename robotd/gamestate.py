"""The game's states around the paper's Figure 2b: the robot's outer state machine (sans-IO), fed with the
GameController's state (:class:`casecoord.domain.gamecontroller.GameState`, docs/gamecontroller.md).

``INITIAL`` (stand) -> ``READY`` (walk to its kick-off position) -> ``SET`` (stand) -> ``PLAYING`` (Figure 2b: the
implicit behaviours and the cases) -> ``READY`` after a goal, or ``FINISHED`` (stop) at a half's end;
``STANDBY`` (stand) before READY; ``PENALIZED`` from any state while the GameController penalises the robot,
back to the game's state when it is unpenalised. In PLAYING, while the other team takes a set play, a robot
keeps :data:`SET_PLAY_DISTANCE` from the ball.

The machine is one table, :data:`RULES`: (state, the GameController's word for this robot) -> the handler that
enters the new state (READY's also sets the walk to the kick-off spot afresh). Without a GameController the game
is always PLAYING, as in the paper's laboratory. The GameController's word is final: a change the table does not
list (an operator's correction) is still followed, and counted in :attr:`GameMachine.unexpected`.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field

from casecoord.domain.gamecontroller import GameState
from casecoord.domain.machines import GamePhase, Rule, Transition, edges, keep_newest
from robotd import skills

INITIAL, STANDBY, READY, SET, PLAYING, FINISHED, PENALIZED = GamePhase
STATES = tuple(GamePhase)


def _enter(to: GamePhase, label: str) -> Rule:
    return Rule("_enter_ready" if to == READY else "_enter", {to: label})


# The whole machine in one place: (state, the GameController's word) -> the handler that enters the new state,
# with the edge's label in the docs' figure (drawn from TRANSITIONS, lab.watch.diagrams)
RULES: dict[tuple[GamePhase, GamePhase], Rule] = {
    (INITIAL, STANDBY): _enter(STANDBY, "STANDBY"),
    (INITIAL, READY): _enter(READY, "READY"),
    (STANDBY, READY): _enter(READY, "READY"),
    (READY, SET): _enter(SET, "SET"),
    (SET, PLAYING): _enter(PLAYING, "PLAYING: kick-off"),
    (PLAYING, READY): _enter(READY, "goal: READY"),
    (PLAYING, FINISHED): _enter(FINISHED, "half over"),
    (FINISHED, INITIAL): _enter(INITIAL, "next half"),
    (INITIAL, SET): _enter(SET, "penalty shoot-out"),
    **{(s, INITIAL): _enter(INITIAL, "timeout") for s in (READY, SET, PLAYING)},
    **{(s, PENALIZED): _enter(PENALIZED, "penalised") for s in (INITIAL, STANDBY, READY, SET, PLAYING)},
    **{(PENALIZED, s): _enter(s, "unpenalised") for s in (INITIAL, STANDBY, READY, SET, PLAYING, FINISHED)},
}
TRANSITIONS: dict[tuple[str, str], str] = edges(RULES, STATES)
SET_PLAY_DISTANCE = 750.0  # mm from the ball while the other team takes a set play (SPL rules)
KEPT = 256  # transitions remembered


def game_label(game: GameState | None, me: str) -> GamePhase:
    """The state the GameController puts this robot in: PENALIZED, or the game's state (PLAYING without one)."""
    if game is None:
        return PLAYING
    return PENALIZED if game.penalized(me) else GamePhase(game.state)


@dataclass
class GameMachine:
    """One robot's game state. :meth:`update` takes each new :class:`GameState`; :meth:`act` is what the body does
    outside PLAYING (or during the other team's set play); PLAYING hands the robot to Figure 2b."""

    me: str
    kickoff_own: tuple[float, float, float]  # x, y (mm), theta (rad): where it stands for our kick-off
    kickoff_opponent: tuple[float, float, float]
    state: GamePhase = PLAYING
    game: GameState | None = None
    transitions: list[Transition] = field(default_factory=list)
    unexpected: Counter[str] = field(default_factory=Counter)  # changes outside RULES, "A -> B": count

    def __post_init__(self) -> None:
        self._walk: skills.GoTo | None = None

    @property
    def playing(self) -> bool:
        return self.state == PLAYING

    @property
    def their_set_play(self) -> bool:
        g = self.game
        return self.playing and g is not None and g.set_play != "NONE" and g.kicking == "opponent"

    def update(self, t: float, game: GameState | None) -> str | None:
        """A new game state; returns the reason an execution in progress ends (``penalized``, ``game_stopped``)
        when the robot leaves PLAYING or the other team's set play begins, else None."""
        was_theirs = self.their_set_play
        self.game = game
        new = game_label(game, self.me)
        old = self.state
        if new != old:
            rule = RULES.get((old, new))
            if rule is None:  # the GameController's word is final: followed, and counted
                edge = f"{old} -> {new}"
                self.unexpected[edge] += 1
                rule, why = _enter(new, ""), "the GameController's correction"
            else:
                why = rule.to[new]
            if game is not None and new == PENALIZED:
                why = f"penalised: {game.penalties[self.me][0]}"
            if rule.handler is not None:
                getattr(self, rule.handler)(t, new, why)
        if old == PLAYING and new != PLAYING:
            return "penalized" if new == PENALIZED else "game_stopped"
        if self.their_set_play and not was_theirs:
            return "game_stopped"
        return None

    def _enter(self, t: float, new: GamePhase, why: str) -> None:
        self.transitions.append(Transition(t, self.me, self.state, new, why))
        keep_newest(self.transitions, KEPT)
        self.state = new

    def _enter_ready(self, t: float, new: GamePhase, why: str) -> None:
        """READY: it walks to its kick-off spot, chosen afresh for this kick-off."""
        self._enter(t, new, why)
        self._walk = None

    def kickoff_pose(self) -> tuple[float, float, float]:
        g = self.game
        return self.kickoff_opponent if g is not None and g.kicking == "opponent" else self.kickoff_own

    def act(self, body: skills.Body) -> skills.Act:
        """The body's command outside PLAYING: walk to the kick-off position (READY), else stand (INITIAL, SET,
        STANDBY, PENALIZED, FINISHED). In PLAYING, Figure 2b decides (and :meth:`keep_clear` during the other
        team's set play)."""
        if self.state == READY:
            x, y, th = self.kickoff_pose()
            if self._walk is None or (self._walk.x, self._walk.y) != (x, y):
                self._walk = skills.GoTo(x, y, th, 120.0, 0.3)
            act = self._walk.step(body)
            return skills.IDLE if self._walk.status == "done" else act
        return skills.IDLE

    @staticmethod
    def keep_clear(body: skills.Body) -> skills.Act:
        """Back away from the ball to SET_PLAY_DISTANCE (with a margin) on the line to our own goal, else stand
        facing it."""
        bx, by = body.ball  # type: ignore[misc]  # called with the ball seen
        d = body.distance(bx, by)
        if d >= SET_PLAY_DISTANCE + 100.0:
            return body.face(bx, by, 0.3, limit=1.0)
        gx = -body.config.field.length / 2
        dx, dy = gx - bx, -by
        n = math.hypot(dx, dy) or 1.0
        away = SET_PLAY_DISTANCE + 250.0
        return body.go(bx + dx / n * away, by + dy / n * away, math.atan2(by - body.y, bx - body.x))
