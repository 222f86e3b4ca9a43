"""An .rrd read back as rows: for each entity, a list of {column: value} (timestamps as
UNIX nanoseconds), kept apart for static and temporal data."""

from __future__ import annotations

import sys
import tempfile
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

STDIN = "-"


class RecordingError(ValueError):
    """The file is not a recording this can use; the message says why and what would do."""


@dataclass
class RrdRows:
    path: Path
    rows: dict[str, list[dict[str, Any]]] = field(default_factory=lambda: defaultdict(list))
    static: dict[str, list[dict[str, Any]]] = field(default_factory=lambda: defaultdict(list))

    def entities_under(self, prefix: str) -> list[str]:
        return sorted(e for e in self.rows if e == prefix or e.startswith(prefix + "/"))


def read_rrd(path: Path, *, entities: tuple[str, ...] | None = None) -> RrdRows:
    """Every chunk of `path` (only those of entities at or under one of `entities`, when
    given); `-` reads the recording from standard input. RecordingError if the file is
    missing or not an .rrd."""
    from rerun.chunk import RrdReader

    if str(path) == STDIN:  # Rerun reads files only: through a private copy
        if sys.stdin is None or sys.stdin.isatty():
            raise RecordingError("'-' reads the recording from standard input: pipe it in (`... < RUN.rrd`)")
        with tempfile.TemporaryDirectory(prefix="armhand-rrd-") as directory:
            copy = Path(directory) / "stdin.rrd"
            copy.write_bytes(sys.stdin.buffer.read())
            rows = read_rrd(copy, entities=entities)
        rows.path = path
        return rows
    if not path.is_file():
        raise RecordingError(f"{path}: no such file (give an .rrd written by `armhand record` or `armhand monitor "
                             "--save`)")
    out = RrdRows(path)
    try:
        for chunk in RrdReader(path).stream().to_chunks():
            entity = chunk.entity_path
            if entities is not None and not any(entity == e or entity.startswith(e + "/") for e in entities):
                continue
            batch = chunk.to_record_batch()
            columns = {}
            for name in batch.schema.names:
                column = batch.column(name)
                if str(column.type).startswith("timestamp"):
                    column = column.cast("int64")
                columns[name] = column.to_pylist()
            target = out.static if chunk.is_static else out.rows
            for i in range(chunk.num_rows):
                target[entity].append({name: values[i] for name, values in columns.items()})
    except (RuntimeError, ValueError) as error:
        raise RecordingError(f"{path} is not a readable Rerun recording (.rrd): {error}") from error
    return out
