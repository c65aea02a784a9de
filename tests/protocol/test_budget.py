"""The SPL message budget (casecoord.protocol.budget): team states only on significant change, a token bucket
per sender, and a 20-minute game within 1200 messages on the air that still plays cases."""

from __future__ import annotations

import pytest

from casecoord.cases.library import load_library
from casecoord.config.field import FieldConfig
from casecoord.config.network import SPL, BudgetConfig, ChannelConfig, protocol_settings
from casecoord.protocol.budget import Budget
from casecoord.protocol.messages import Ack, TeamState
from casecoord.protocol.messenger import Outgoing
from lab.sim.game import play
from tests.support import ROOT


def state(t: float, x: float = 0.0, st: str = "WAIT_INFO", ball: tuple[float, float] | None = (0.0, 0.0)):
    return TeamState("2", 0, t, x, 0.0, 0.0, ball, 0.0, st, 0)


def test_team_states_only_on_significant_change() -> None:
    b = Budget(BudgetConfig(min_interval=0.5, max_interval=10.0, move=400.0), robots=2)
    assert b.team_state_due(0.0, state(0.0))
    assert not b.team_state_due(1.0, state(1.0, x=100.0))  # moved a little: nothing to say
    assert b.team_state_due(2.0, state(2.0, x=500.0))  # moved enough
    assert not b.team_state_due(2.2, state(2.2, x=1500.0))  # too soon after the last
    assert b.team_state_due(3.0, state(3.0, x=500.0, st="ADAPT"))  # no longer available for a case
    assert not b.team_state_due(4.0, state(4.0, x=500.0, st="EXECUTE"))  # still not available: no news
    assert b.team_state_due(5.0, state(5.0, x=500.0, st="EXECUTE", ball=None))  # lost the ball
    assert b.team_state_due(15.1, state(15.1, x=500.0, st="EXECUTE", ball=None))  # the heartbeat


def test_the_bucket_pays_for_what_is_on_the_air_only() -> None:
    b = Budget(BudgetConfig(burst=3.0), robots=2, local="c")
    b.spend(0.0, [Outgoing("c", Ack("1", 1, "c", 1)), Outgoing(None, state(0.0)), Outgoing("2", Ack("1", 2, "2", 1))])
    assert b.spent == 2 and b.tokens == pytest.approx(1.0)
    assert b.rate == pytest.approx(SPL.messages * SPL.margin * (1 - SPL.coordinator_share) / 2 / (SPL.minutes * 60))
    assert b.team_state_due(0.0, state(0.0))
    b.spend(0.0, [Outgoing(None, state(0.0))])
    assert not b.team_state_due(1.0, state(1.0, x=3000.0)) and b.withheld == 1  # no token: it waits
    assert b.team_state_due(1.0 + 1.0 / b.rate, state(5.0, x=3000.0))  # refilled at its share's rate


@pytest.mark.slow
@pytest.mark.parametrize("loss", [0.0, 0.2])
def test_a_20_minute_game_stays_within_1200_messages_and_plays_cases(loss: float) -> None:
    lib = load_library([ROOT / "cases"])
    messaging, coord = protocol_settings("reliable")
    channel = ChannelConfig(loss=loss)
    budgeted, _ = play(lib, FieldConfig(), "cbr", 20.0, 1, messaging, channel, coord, budget=SPL)
    assert budgeted.messages["packets"] <= SPL.messages
    assert budgeted.cases["succeeded"] >= 15 and budgeted.kicks["pass"] >= 10, (budgeted.cases, budgeted.kicks)
    assert budgeted.cases["aborted"]["network"] <= 2
    if loss == 0:
        free, _ = play(lib, FieldConfig(), "cbr", 20.0, 1, messaging, channel, coord)
        assert free.messages["packets"] > 10 * SPL.messages  # without the budget the team would lose the game
