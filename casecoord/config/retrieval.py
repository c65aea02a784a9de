"""``retrieval.toml``: how retrieval ranks cases and checks their lanes."""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from pydantic import Field

from casecoord.config.base import config_dir
from casecoord.config.loading import Strict, load_model


class RetrievalConfig(Strict):
    cost: Literal["total", "max"] = "total"
    max_cost: float = Field(2500.0, gt=0)
    lane_half_width: float = Field(120.0, ge=0)
    lane_widening: float = Field(0.12, ge=0)
    # a shot's lane ignores opponents this close to its end (mm along it): the goalkeeper, whom the aim must beat,
    # not avoid (0: every opponent blocks)
    keeper_depth: float = Field(400.0, ge=0)

    def keeper(self, kind: str) -> float:
        """How much of a lane's end ignores opponents: ``keeper_depth`` for a shot, none for a pass."""
        return self.keeper_depth if kind == "shot" else 0.0


class _RetrievalFile(Strict):
    retrieval: RetrievalConfig = RetrievalConfig()


def load_retrieval_config(path: Path | None = None) -> RetrievalConfig:
    """Load ``retrieval.toml``; without a path, ``config_dir()/retrieval.toml`` or the defaults."""
    if path is None:
        path = config_dir() / "retrieval.toml"
        if not path.exists():
            return RetrievalConfig()
    return load_model(Path(path), _RetrievalFile).retrieval  # type: ignore[attr-defined]
