"""A daemon's own record of what it decided, for the failover's invariant checker (lab.verify.invariants): an MCAP
file with one JSON channel, ``/events``, each message a list ``[kind, t, who, ...]`` (claims of terms, terms
adopted, executions started and ended, restarts), stamped with the team's clock.

Written unchunked and flushed after every event, so a daemon killed with SIGKILL leaves every event it wrote;
:func:`read_events` reads such a file (no footer) up to its last whole record. A daemon started again with the
same path writes a new file beside it (``name.1.mcap``, ``name.2.mcap``, ...): no run overwrites another.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import IO, Any

from mcap import records
from mcap.exceptions import McapError
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer


def fresh_path(path: Path) -> Path:
    """``path``, or the first ``stem.N.suffix`` beside it that does not exist yet."""
    if not path.exists():
        return path
    n = 1
    while (p := path.with_name(f"{path.stem}.{n}{path.suffix}")).exists():
        n += 1
    return p


class EventLog:
    def __init__(self, path: str | Path) -> None:
        self.path = fresh_path(Path(path))
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._fh: IO[bytes] = self.path.open("wb")
        self._w = Writer(self._fh, use_chunking=False, compression=CompressionType.NONE)
        self._w.start(profile="", library="casecoord")
        schema = self._w.register_schema("casecoord.event", "jsonschema",
                                         json.dumps({"type": "array"}).encode())
        self._channel = self._w.register_channel("/events", "json", schema)
        self._fh.flush()
        self.count = 0

    def write(self, event: tuple[Any, ...]) -> None:
        t = float(event[1])
        ns = max(0, round(t * 1e9))
        self._w.add_message(self._channel, ns, json.dumps(list(event)).encode(), ns)
        self._fh.flush()
        self.count += 1

    def close(self) -> None:
        if not self._fh.closed:
            self._w.finish()
            self._fh.close()


def read_events(path: str | Path) -> list[list[Any]]:
    """The events of one file, in order; a file cut short (its daemon was killed) up to its last whole one."""
    out: list[list[Any]] = []
    with Path(path).open("rb") as fh:
        try:
            for rec in StreamReader(fh, skip_magic=False).records:
                if isinstance(rec, records.Message):
                    out.append(json.loads(rec.data))
        except (McapError, EOFError, ValueError, json.JSONDecodeError):
            pass  # the end of a file whose writer was killed
    return out
