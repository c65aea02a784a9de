"""casecoord.protocol.presence: a daemon that died is lost at once (after a short hold); a router that restarted is not
a robot that died."""

from casecoord.protocol.presence import Presence


def test_a_loss_is_confirmed_after_the_hold_when_the_link_is_up() -> None:
    p = Presence(hold=0.1, grace=3.0)
    assert p.change("2", True, 0.0) == [("2", True)]
    assert p.change("2", False, 1.0) == []
    assert p.tick(1.05, connected=True) == []
    assert p.tick(1.1, connected=True) == [("2", False)]
    assert p.alive == set()


def test_a_flap_inside_the_hold_is_nothing() -> None:
    p = Presence(hold=0.1)
    p.change("2", True, 0.0)
    p.change("2", False, 1.0)
    assert p.change("2", True, 1.05) == []
    assert p.tick(2.0, connected=True) == [] and p.alive == {"2"}


def test_a_router_restart_is_not_a_robot_loss() -> None:
    p = Presence(hold=0.1, grace=3.0, max_outage=5.0)
    for r in ("1", "2"):
        p.change(r, True, 0.0)
    p.change("1", False, 10.0)
    p.change("2", False, 10.0)
    assert p.tick(10.02, connected=False) == []  # every token went at once, and so did our link
    assert p.tick(11.0, connected=False) == []
    assert p.tick(11.5, connected=True) == []  # the link is back; the tokens come back with the routes
    assert p.change("1", True, 11.7) == []  # back before the grace ran out: never lost
    assert p.tick(14.0, connected=True) == []
    assert p.tick(14.6, connected=True) == [("2", False)]  # 2 did not come back within the grace: it is gone
    assert p.alive == {"1"}


def test_cut_off_for_too_long_everyone_else_is_gone() -> None:
    p = Presence(hold=0.1, grace=3.0, max_outage=5.0)
    p.change("c", True, 0.0)
    p.change("c", False, 1.0)
    assert p.tick(1.2, connected=False) == []
    assert p.tick(6.3, connected=False) == [("c", False)]


def test_feed_is_changes_then_a_tick() -> None:
    p = Presence(hold=0.1)
    assert p.feed([("1", True), ("2", True)], 0.0, connected=True) == [("1", True), ("2", True)]
    assert p.feed([("2", False)], 1.0, connected=True) == []
    assert p.feed([], 1.2, connected=True) == [("2", False)]
