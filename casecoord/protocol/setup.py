"""What every robot's brain and coordinator of a team is built from, the same in the in-process engine and in the
daemons (:func:`robotd.core.new_brain`, :func:`retrieverd.core.new_coordinator`): the library, the field, the
execution's timeouts, who plays and who may coordinate, the kick-off spots, the message budget and the
GameController. The daemons make it from their team config (:meth:`casecoord.net.team.Team.setup`), the engine
from its own settings."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

from casecoord.cases.library import Library
from casecoord.config.coordination import CoordinationConfig
from casecoord.config.field import FieldConfig
from casecoord.config.network import BudgetConfig
from casecoord.protocol.budget import Budget

Pose = tuple[float, float, float]  # x, y (mm), theta (rad)


@dataclass(frozen=True)
class TeamSetup:
    library: Library
    config: FieldConfig
    coord: CoordinationConfig
    robots: tuple[str, ...]  # the team, in order
    candidates: tuple[str, ...]  # the robots that may coordinate, in order (one: the retriever alone)
    kickoffs: Mapping[str, tuple[Pose, Pose]] = field(default_factory=dict)  # robot -> (ours, the other team's)
    budget: BudgetConfig | None = None  # a message budget for the team (None: none)
    gamecontroller: bool = False  # a GameController rules the game: INITIAL until it says otherwise
    goalkeeper: str | None = None  # it keeps goal and plays no case

    def budget_for(self, local: str | None, coordinator: bool = False) -> Budget | None:
        """One sender's share of the team's budget (``local``: the endpoint on the same robot), or None."""
        return Budget(self.budget, len(self.robots), local, coordinator) if self.budget is not None else None
