"""The plain parts of configuration, which a command line needs before it loads any model: the error every
unusable config raises, where the config folder is, and the team's size limits."""

from __future__ import annotations

import os
from pathlib import Path

MAX_TEAM = 7  # robots in a team: an SPL team (retrieval takes as many)
MAX_OPPONENTS = MAX_TEAM  # opponents the simulated field plays against: a whole SPL team


class ConfigError(Exception):
    """A configuration file that cannot be used; the message names the file and the key."""


def config_dir() -> Path:
    """``$CASECOORD_CONFIG`` if set, else ``./config``."""
    return Path(os.environ.get("CASECOORD_CONFIG", "config"))
