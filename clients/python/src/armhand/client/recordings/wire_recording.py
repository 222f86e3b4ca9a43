"""The raw messages of a recording (what the recorder keeps under `/wire`), in the order
the recorder received them."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from armhand.client.monitor import entity_paths as paths
from armhand.client.recordings.rrd_rows import RecordingError, RrdRows, read_rrd


@dataclass(frozen=True, slots=True)
class WireMessage:
    key: str  # below the prefix, e.g. "arm/state"
    payload: bytes  # the msgpack bytes as the publisher sent them
    received: float  # UNIX s, the recorder's clock
    t: float  # UNIX s, the publisher's stamp (`received` when the message did not decode)


@dataclass(frozen=True)
class WireRecording:
    path: Path
    prefix: str  # the prefix the messages were recorded under
    messages: tuple[WireMessage, ...]

    @property
    def duration_s(self) -> float:
        return self.messages[-1].received - self.messages[0].received if self.messages else 0.0

    def keys(self) -> dict[str, int]:
        counts: dict[str, int] = {}
        for message in self.messages:
            counts[message.key] = counts.get(message.key, 0) + 1
        return counts


def read_wire(path: Path) -> WireRecording:
    """RecordingError when the file holds no raw messages (not a recording, or one made
    before the recorder kept them)."""
    return wire_from_rows(read_rrd(path, entities=(paths.WIRE,)))


def wire_from_rows(rows: RrdRows) -> WireRecording:
    path = rows.path
    prefix_rows = rows.static.get(paths.WIRE, [])
    if not prefix_rows:
        raise RecordingError(f"{path} holds no raw messages (no {paths.WIRE} entity): record it again with "
                             "`armhand record FILE.rrd` (or `armhand monitor --save FILE.rrd`) of this version")
    prefix = prefix_rows[-1]["prefix"][0]
    messages = []
    for entity in rows.entities_under(paths.WIRE):
        keys = [row["key"][0] for row in rows.static.get(entity, []) if row.get("key")]
        if not keys:
            continue  # not a key's messages
        for row in rows.rows[entity]:
            if row.get("payload") is None or row.get(paths.TIME) is None:
                continue
            messages.append(WireMessage(keys[-1], bytes(row["payload"][0]), float(row["received"][0]),
                                        row[paths.TIME] / 1e9))  # fmt: skip
    messages.sort(key=lambda m: m.received)
    return WireRecording(path, prefix, tuple(messages))
