"""``field.toml``: the field, the robots, the ball, kicks, localisation, perception, the referee, the scripted
opponents and the simulation step, as validated models."""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from pydantic import Field, model_validator

from casecoord.config.base import config_dir
from casecoord.config.loading import Strict, load_model


class FieldGeometry(Strict):
    length: float = Field(5400.0, gt=0)
    width: float = Field(3600.0, gt=0)
    goal_width: float = Field(800.0, gt=0)
    goal_depth: float = Field(300.0, gt=0)
    penalty_area_depth: float = Field(650.0, gt=0)
    penalty_area_width: float = Field(1300.0, gt=0)
    centre_circle_diameter: float = Field(360.0, gt=0)
    ball_radius: float = Field(42.0, gt=0)

    @property
    def half_length(self) -> float:
        return self.length / 2

    @property
    def half_width(self) -> float:
        return self.width / 2

    def inside(self, x: float, y: float) -> bool:
        """True when (x, y) lies on or inside the field lines."""
        return abs(x) <= self.half_length and abs(y) <= self.half_width

    def region(self, x: float, y: float) -> str:
        """A coach's name for where (x, y) is: third of the field and channel (left = +y when attacking +x)."""
        third = self.length / 3
        zone = "defence" if x < -third / 2 else "attack" if x > third / 2 else "midfield"
        channel = self.width / 3
        side = "left" if y > channel / 2 else "right" if y < -channel / 2 else "centre"
        return f"{zone}/{side}"


class PlayLimits(Strict):
    pass_min: float = Field(400.0, gt=0)
    pass_max: float = Field(3200.0, gt=0)
    shot_max: float = Field(3600.0, gt=0)
    dribble_max: float = Field(1800.0, gt=0)
    shot_post_offset: float = Field(250.0, ge=0)
    kick_forward_distance: float = Field(2150.0, gt=0)
    kick_side_distance: float = Field(1000.0, gt=0)
    hold_wait_max: float = Field(2.0, gt=0)  # s a robot holding the ball may wait in all, within [grab] hold_limit


class LibraryLimits(Strict):
    """What one case file may hold, and how many files a library folder may; a file over a limit is refused before
    it is read or parsed in full."""

    max_file_bytes: int = Field(1_048_576, gt=0)
    max_values: int = Field(200_000, gt=0)  # every scalar, list and mapping, aliases counted as what they stand for
    max_files: int = Field(1000, gt=0)  # case files under one folder (a wrong folder is refused, not walked through)


class RobotConfig(Strict):
    """An AIBO-like robot: walk limits (mm/s, rad/s), accelerations and the body (a 300 x 180 mm box)."""

    max_forward: float = Field(250.0, gt=0)
    max_backward: float = Field(150.0, gt=0)
    max_sideways: float = Field(150.0, gt=0)
    max_turn: float = Field(1.5, gt=0)
    accel: float = Field(600.0, gt=0)
    turn_accel: float = Field(6.0, gt=0)
    length: float = Field(300.0, gt=0)
    width: float = Field(180.0, gt=0)


class BallConfig(Strict):
    deceleration: float = Field(500.0, gt=0)  # constant rolling deceleration on carpet, mm/s^2
    restitution: float = Field(0.4, ge=0, le=1)  # bounce off a robot body


class GrabConfig(Strict):
    """Taking hold of the ball: its centre within ``reach`` of the chest and ``half_width`` of the axis."""

    reach: float = Field(90.0, gt=0)
    half_width: float = Field(60.0, gt=0)
    max_ball_speed: float = Field(700.0, gt=0)  # a faster ball cannot be trapped
    hold_limit: float = Field(3.0, gt=0)  # the rules' ball-holding limit; the ball is released after it
    after_kick: float = Field(0.6, ge=0)  # a kick motion takes this long: no grabbing again before


class KickConfig(Strict):
    """Kick noise. Distances in mm, angles in degrees (standard deviations unless named otherwise)."""

    # forward kick: a lognormal body plus a share of long kicks (mean ~2150, a third under 2000, max 4050)
    forward_median: float = Field(2080.0, gt=0)
    forward_sigma: float = Field(0.12, ge=0)
    forward_long_share: float = Field(0.08, ge=0, le=1)
    forward_long_min: float = Field(2500.0, gt=0)
    forward_max: float = Field(4050.0, gt=0)
    forward_direction_sd: float = Field(9.0, ge=0)  # ~90 % within +-550 mm at 2 m
    side_median: float = Field(1000.0, gt=0)  # left/right kicks, 90 degrees to a side
    side_sigma: float = Field(0.2, ge=0)
    side_direction_sd: float = Field(12.0, ge=0)
    pass_distance_sd: float = Field(0.10, ge=0)  # relative to the target distance
    pass_direction_sd: float = Field(4.0, ge=0)
    pass_max: float = Field(3500.0, gt=0)
    shot_overshoot: float = Field(1.4, ge=1)  # a shot is kicked to travel this many times the distance
    shot_direction_sd: float = Field(4.0, ge=0)
    dribble_distance: float = Field(350.0, gt=0)  # one push of the ball
    dribble_distance_sd: float = Field(0.15, ge=0)
    dribble_direction_sd: float = Field(8.0, ge=0)


class LocalisationConfig(Strict):
    """Believed pose = true pose + per-frame noise + occasional drift episodes (a bias that builds up, holds,
    then recovers)."""

    noise_xy: float = Field(30.0, ge=0)  # mm, per frame
    noise_theta: float = Field(2.0, ge=0)  # degrees, per frame
    drift_rate: float = Field(1 / 60, ge=0)  # episodes per robot per second
    drift_xy: float = Field(450.0, ge=0)  # size of an episode's bias (standard deviation, mm)
    drift_theta: float = Field(15.0, ge=0)  # degrees
    drift_duration: float = Field(8.0, gt=0)  # seconds an episode lasts, the last third recovering
    odometry_noise: float = Field(0.03, ge=0)  # error of each step's dead reckoning, a share of the step (sd)


class PerceptionConfig(Strict):
    fov_half: float = Field(100.0, gt=0, le=180)  # degrees either side of the heading (head scan)
    max_range: float = Field(3500.0, gt=0)
    ball_noise: float = Field(15.0, ge=0)  # mm at 0 m ...
    ball_noise_per_m: float = Field(45.0, ge=0)  # ... plus this per metre of distance
    see_robots: bool = True


class RefereeConfig(Strict):
    pass_grace: float = Field(1.0, ge=0)  # a pass may be taken up to this long after the ball stopped
    kicker_grace: float = Field(0.3, ge=0)  # contacts of the kicker right after its kick are not touches
    reset_on_penalty_area: bool = True  # the paper's experiment 2: a kick to goal counts as scoring and resets
    # after a ball out: "centre" (the paper's experiment 2: back to the centre) or "spl" (the SPL rules: a kick-in,
    # goal kick or corner kick for the team that did not touch it last, the ball placed on its spot; a kick-off
    # at the centre after a goal; the GameController's set plays, lab.launch.scripted_gc.RefereeGameController)
    restarts: Literal["centre", "spl"] = "centre"


class OpponentsConfig(Strict):
    """The scripted opponents (fieldsim.scripted): they act on the true state, but see the ball as it was
    ``reaction`` seconds ago, off by a slowly drifting error of ``ball_noise`` mm, and walk at ``speed`` of an
    AIBO's top speed: beatable, not trivial."""

    reaction: float = Field(0.3, ge=0, le=2.0)  # s
    ball_noise: float = Field(80.0, ge=0)  # mm, the standard deviation of their error on the ball
    speed: float = Field(0.8, gt=0, le=1.0)  # share of [robot] max_forward


class SimConfig(Strict):
    dt: float = Field(1 / 30, gt=0, le=0.1)
    substeps: int = Field(1, ge=1, le=20)


class FieldConfig(Strict):
    field: FieldGeometry = FieldGeometry()
    plays: PlayLimits = PlayLimits()
    library: LibraryLimits = LibraryLimits()
    robot: RobotConfig = RobotConfig()
    ball: BallConfig = BallConfig()
    grab: GrabConfig = GrabConfig()
    kicks: KickConfig = KickConfig()
    localisation: LocalisationConfig = LocalisationConfig()
    perception: PerceptionConfig = PerceptionConfig()
    referee: RefereeConfig = RefereeConfig()
    opponents: OpponentsConfig = OpponentsConfig()
    sim: SimConfig = SimConfig()

    @model_validator(mode="after")
    def _hold_wait_within_hold_limit(self) -> FieldConfig:
        if self.plays.hold_wait_max >= self.grab.hold_limit:
            raise ValueError(
                f"plays.hold_wait_max ({self.plays.hold_wait_max:g} s) must be less than grab.hold_limit "
                f"({self.grab.hold_limit:g} s): a robot must have time to play the ball before it is released"
            )
        return self


def load_field_config(path: Path | None = None) -> FieldConfig:
    """Load ``field.toml``; without a path, ``config_dir()/field.toml`` or the defaults if it is absent."""
    if path is None:
        path = config_dir() / "field.toml"
        if not path.exists():
            return FieldConfig()
    return load_model(Path(path), FieldConfig)  # type: ignore[return-value]
