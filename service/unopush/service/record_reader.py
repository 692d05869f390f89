"""Reading a run record back, complete or not: ``run.mcap`` of a goal that ended has a summary and a
``/result``; one whose service was killed ends after its last flushed chunk (no summary, perhaps a
cut record), which the ``mcap`` package's seeking reader refuses. :func:`read_record` streams the
file from its start and stops at the cut, so both read the same way.
"""

from __future__ import annotations

import json
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mcap.exceptions import McapError
from mcap.records import Channel, Footer, Message, Metadata, Schema
from mcap.stream_reader import StreamReader


@dataclass
class RecordContents:
    channels: dict[str, tuple[str, str, str]] = field(default_factory=dict)  # topic -> schema, its encoding, msg enc.
    counts: Counter = field(default_factory=Counter)                         # topic -> messages
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    json_messages: dict[str, list[dict[str, Any]]] = field(default_factory=dict)  # JSON channels, decoded
    finished: bool = False  # the file ends with its footer (closed)

    @property
    def complete(self) -> bool:
        """Closed with a result: the goal ended and the record says how."""
        return self.finished and self.counts["/result"] > 0


def read_record(path: str | Path) -> RecordContents:
    """Everything readable in ``path``, up to a cut if the writer was killed."""
    out = RecordContents()
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    with open(path, "rb") as f:
        try:
            for record in StreamReader(f, skip_magic=False).records:
                if isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    channels[record.id] = record
                    schema = schemas.get(record.schema_id)
                    out.channels[record.topic] = (schema.name if schema else "", schema.encoding if schema else "",
                                                  record.message_encoding)
                elif isinstance(record, Message):
                    _add_message(out, channels[record.channel_id], record)
                elif isinstance(record, Metadata):
                    out.metadata[record.name] = dict(record.metadata)
                elif isinstance(record, Footer):
                    out.finished = True
        except (McapError, EOFError, ValueError):  # the cut of a killed writer (EndOfFile is an McapError)
            pass
    return out


def _add_message(out: RecordContents, channel: Channel, message: Message) -> None:
    out.counts[channel.topic] += 1
    if channel.message_encoding == "json":
        out.json_messages.setdefault(channel.topic, []).append(json.loads(message.data))
