"""The short seeded game whose scene docs/watching.md shows: ``python -m lab.sim.showcase docs/images/scene.png``
plays it and draws what Foxglove's 3D panel is sent (:mod:`lab.watch.scenepicture`; protobuf, which reads the
messages back, is a development dependency)."""

from __future__ import annotations

import sys
from pathlib import Path

from casecoord.cases.library import load_library
from casecoord.config.field import FieldConfig
from lab.sim.game import play
from lab.watch.scene import SceneRecorder
from lab.watch.scenepicture import picture

ROOT = Path(__file__).resolve().parents[2]


def showcase(path: str | Path, seed: int = 1, minutes: float = 1.5) -> Path:
    """Play ``minutes`` of a seeded cbr game and draw its scene to ``path``."""
    lib = load_library([ROOT / "cases"])
    config = FieldConfig()
    rec = SceneRecorder("cbr", "cbr", [("1", "own"), ("2", "own")], lib, config)
    play(lib, config, "cbr", minutes, seed, scene=rec)
    return picture(path, rec.data(), config, seed)


if __name__ == "__main__":
    try:
        import google.protobuf  # noqa: F401  (optional: a development dependency)
    except ImportError:
        sys.exit("lab.sim.showcase: needs protobuf (pip install -r requirements-dev.lock)")
    print(showcase(sys.argv[1] if len(sys.argv) > 1 else ROOT / "docs/images/scene.png"))
