"""Configuration files (TOML) as validated models.

The shipped files live in ``config/``; the defaults below are the same values, so that the library also works
without them (tests check that the two agree).
"""

from __future__ import annotations

import os
import tomllib
from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class FieldGeometry(_Strict):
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


class PlayLimits(_Strict):
    pass_min: float = Field(400.0, gt=0)
    pass_max: float = Field(3200.0, gt=0)
    shot_max: float = Field(3600.0, gt=0)
    dribble_max: float = Field(1800.0, gt=0)
    shot_post_offset: float = Field(250.0, ge=0)
    kick_forward_distance: float = Field(2150.0, gt=0)
    kick_side_distance: float = Field(1000.0, gt=0)


class FieldConfig(_Strict):
    field: FieldGeometry = FieldGeometry()
    plays: PlayLimits = PlayLimits()


class RetrievalConfig(_Strict):
    cost: Literal["total", "max"] = "total"
    max_cost: float = Field(2500.0, gt=0)
    lane_half_width: float = Field(120.0, ge=0)
    lane_widening: float = Field(0.12, ge=0)


class _RetrievalFile(_Strict):
    retrieval: RetrievalConfig = RetrievalConfig()


class ConfigError(Exception):
    """A configuration file that cannot be used; the message names the file and the key."""


def config_dir() -> Path:
    """``$CASECOORD_CONFIG`` if set, else ``./config``."""
    return Path(os.environ.get("CASECOORD_CONFIG", "config"))


def _load(path: Path, model: type[_Strict]) -> _Strict:
    try:
        with path.open("rb") as fh:
            raw = tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: {exc}") from None
    try:
        return model.model_validate(raw)
    except ValidationError as exc:
        lines = [
            f"{path}: {'.'.join(str(p) for p in err['loc'])}: {err['msg']}" for err in exc.errors()
        ]
        raise ConfigError("\n".join(lines)) from None


def load_field_config(path: Path | None = None) -> FieldConfig:
    """Load ``field.toml``; without a path, ``config_dir()/field.toml`` or the defaults if it is absent."""
    if path is None:
        path = config_dir() / "field.toml"
        if not path.exists():
            return FieldConfig()
    return _load(Path(path), FieldConfig)  # type: ignore[return-value]


def load_retrieval_config(path: Path | None = None) -> RetrievalConfig:
    """Load ``retrieval.toml``; without a path, ``config_dir()/retrieval.toml`` or the defaults."""
    if path is None:
        path = config_dir() / "retrieval.toml"
        if not path.exists():
            return RetrievalConfig()
    return _load(Path(path), _RetrievalFile).retrieval  # type: ignore[attr-defined]
