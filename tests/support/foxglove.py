"""Reading an MCAP log back as Foxglove does: its protobuf messages decoded from the schemas the log carries."""

from __future__ import annotations

import json
from collections import defaultdict
from pathlib import Path
from typing import Any

from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from mcap.reader import make_reader


def decoder(schema: Any) -> Any:
    """The message class of an MCAP schema record (protobuf: a FileDescriptorSet)."""
    fds = descriptor_pb2.FileDescriptorSet.FromString(schema.data)
    pool = descriptor_pool.DescriptorPool()
    for f in fds.file:
        pool.Add(f)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(schema.name))


def read_topics(path: Path) -> dict[str, list[tuple[int, Any]]]:
    """Every message by topic: (log time in ns, the decoded message: protobuf or JSON)."""
    out: dict[str, list[tuple[int, Any]]] = defaultdict(list)
    classes: dict[int, Any] = {}
    with path.open("rb") as fh:
        for schema, channel, m in make_reader(fh).iter_messages():
            if channel.message_encoding == "protobuf":
                assert schema.encoding == "protobuf"
                cls = classes.setdefault(schema.id, decoder(schema))
                out[channel.topic].append((m.log_time, cls.FromString(m.data)))
            else:
                out[channel.topic].append((m.log_time, json.loads(m.data)))
    return out
