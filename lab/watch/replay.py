"""The HTML replay of a game or of trials: one self-contained page (lab/watch/replay.html) with the scene's JSON inside.

The page needs nothing from the network: no script, style or font is fetched. The scene is the JSON of
lab/watch/scene.py's ``scene_json`` (docs/watching.md says what the page shows and how to drive it).
"""

from __future__ import annotations

import json
from importlib import resources
from pathlib import Path
from typing import Any

MARK = "/*__SCENE__*/null"


def template() -> str:
    """The page, with the place for the scene's JSON."""
    return resources.files("lab.watch").joinpath("replay.html").read_text(encoding="utf-8")


def embed(scene: dict[str, Any]) -> str:
    """The scene as compact JSON that is safe inside a <script> element.

    Every ``<`` is written as ``\\u003c`` (it occurs only inside JSON strings), so no string can close the
    script or open a comment; U+2028 and U+2029 are escaped too. The text stays valid JSON.
    """
    text = json.dumps(scene, separators=(",", ":"), ensure_ascii=False, allow_nan=False)
    return text.replace("<", "\\u003c").replace("\u2028", "\\u2028").replace("\u2029", "\\u2029")


def render(scene: dict[str, Any]) -> str:
    """The whole page for a scene."""
    page = template()
    if page.count(MARK) != 1:
        raise RuntimeError("lab/watch/replay.html has no single place for the scene")
    title = str(scene.get("title", "casecoord replay"))
    for a, b in (("&", "&amp;"), ("<", "&lt;"), (">", "&gt;")):
        title = title.replace(a, b)
    before, after = page.split(MARK)
    return before.replace("__TITLE__", title) + embed(scene) + after


def write_replay(scene: dict[str, Any], path: str | Path) -> Path:
    """Write the replay page of ``scene`` (lab/watch/scene.py's scene_json) to ``path``; returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(render(scene), encoding="utf-8")
    return path
