"""Experiment logs: every message sent, received and dropped, and every state machine transition."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any


def write_log(path: str | Path, rows: list[dict[str, Any]]) -> Path:
    """JSON lines (MCAP output is a later step)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w") as fh:
        for row in rows:
            fh.write(json.dumps(row) + "\n")
    return path
