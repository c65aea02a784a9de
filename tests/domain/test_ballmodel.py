"""The odometry-frame ball model: localisation jumps do not move a ball at rest; rolling balls and resets."""

import math

import msgpack

from casecoord.config.field import FieldConfig, LocalisationConfig
from casecoord.domain.ballmodel import BallModel, relative, to_frame
from casecoord.domain.percepts import Perception, decode_perception, encode_perception
from fieldsim.sensing import Senses
from fieldsim.world import RobotSpec, World
from robotd.skills import Body

CFG = FieldConfig()


def test_frames_round_trip():
    pose = (120.0, -40.0, 0.7)
    assert all(math.isclose(a, b) for a, b in zip(to_frame(pose, *relative(pose, 900.0, 300.0)), (900.0, 300.0),
                                                 strict=True))


def test_a_resting_ball_stays_still_while_the_believed_pose_slides():
    body = Body(CFG)
    for i in range(60):  # the robot stands still; localisation drifts 1.5 m in two seconds
        t = i / 30
        bias = 750.0 * t
        ball = (1000.0 + bias, 0.0)  # the field-frame estimate moves with the belief
        body.update(Perception("1", t, i, bias, 0.0, 0.0, ball, True, 0.0, False, odometry=(0.0, 0.0, 0.0)))
    naive = 750.0  # what a field-frame track would report, in mm/s
    assert body.ball_speed < 0.05 * naive
    assert math.dist(body.ball_odo, (1000.0, 0.0)) < 1e-6


def test_a_rolling_ball_and_a_reset():
    m = BallModel(0.5)
    for i in range(30):
        m.add(i / 30, 1000.0 * i / 30, 0.0)
    vx, vy = m.velocity()
    assert abs(vx - 1000.0) < 1.0 and abs(vy) < 1.0
    m.add(1.0, -2500.0, 0.0)  # put back on the centre spot: further than any kick in a frame
    assert len(m.samples) == 1 and m.velocity() == (0.0, 0.0) and m.mean() is None


def test_odometry_follows_the_steps_not_the_localisation():
    loc = LocalisationConfig(drift_rate=30.0, drift_xy=800.0)  # drifting all the time
    w = World(CFG, [RobotSpec("1", 0, -1000.0, 0.0, 0.0)], seed=3)
    senses = Senses(w, seed=3, localisation=loc)
    first = senses.perceive(0)
    worst_belief = 0.0
    for _ in range(150):  # five seconds straight ahead
        w.walk(0, 200.0, 0.0, 0.0)
        w.step()
        p = senses.perceive(0)
        worst_belief = max(worst_belief, abs(p.x - w.x[0]))
    walked = w.x[0] + 1000.0
    odo = math.dist(p.odometry[:2], first.odometry[:2])
    assert walked > 500 and abs(odo - walked) < 0.05 * walked
    assert worst_belief > 200  # while the believed pose was well off


def test_the_wire_carries_odometry_and_accepts_senders_without_it():
    p = Perception("2", 3.0, 90, 10.0, 20.0, 0.1, (500.0, 0.0), True, 0.0, False, odometry=(1.0, 2.0, 0.3))
    assert decode_perception(encode_perception(p)) == p
    older = msgpack.packb(msgpack.unpackb(encode_perception(p))[:-1])  # a body that predates odometry
    assert decode_perception(older).odometry is None
