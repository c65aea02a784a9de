"""The shared walk controller brings a simulated robot to any pose without circling."""

import math

import pytest

from casecoord.config.field import FieldConfig
from casecoord.domain.motion import walk_to, wrap
from fieldsim.world import RobotSpec, World


@pytest.mark.parametrize("start_heading", [0.0, 1.5, 3.1, -2.0])
@pytest.mark.parametrize(("tx", "ty", "tth"), [(1200.0, 300.0, 0.0), (-800.0, -900.0, math.pi / 2), (0.0, 300.0, None)])
def test_walk_to_arrives(start_heading, tx, ty, tth):
    cfg = FieldConfig()
    w = World(cfg, [RobotSpec("a", 0, 0.0, 0.0, start_heading)])
    w.place_ball(2500, 1700)
    for _ in range(int(20 / cfg.sim.dt)):
        w.walk(0, *walk_to(w.x[0], w.y[0], w.th[0], tx, ty, tth))
        w.step()
        if math.hypot(tx - w.x[0], ty - w.y[0]) < 40 and (tth is None or abs(wrap(tth - w.th[0])) < 0.1):
            break
    assert math.hypot(tx - w.x[0], ty - w.y[0]) < 40
    assert tth is None or abs(wrap(tth - w.th[0])) < 0.1
    assert w.t < 12.0  # ~1.3 m at 250 mm/s plus turning


def test_wrap():
    assert wrap(3 * math.pi) == pytest.approx(-math.pi)
    assert wrap(-0.5) == -0.5
