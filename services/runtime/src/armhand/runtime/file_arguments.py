"""`-` as a file argument means standard input, as for most Unix tools (`cat pose.json |
armhand kin hand-ik -`, `armhand up --config - < lab.toml`).

Standard input can be read once only, while a command may load its file more than once (the
settings of --config are read per role): the text read is kept for the stream it came from, so
every `-` of one command line reads the same text."""

from __future__ import annotations

import json
import sys
import tomllib
from pathlib import Path
from typing import Any

STDIN = "-"

_kept: tuple[Any, str] | None = None  # (the stream read, its text)


def is_stdin(path: str | Path | None) -> bool:
    return path is not None and str(path) == STDIN


def read_stdin() -> str:
    """All of standard input (the same text on every call while sys.stdin is the same stream)."""
    global _kept
    stream = sys.stdin
    if _kept is None or _kept[0] is not stream:
        if stream is None or stream.closed:
            raise OSError("standard input is closed: give a file instead of '-'")
        if stream.isatty():
            raise OSError("'-' reads standard input, which is a terminal here: pipe the file in "
                          "(`... < FILE`) or give its path")
        _kept = (stream, stream.read())
    return _kept[1]


def name_of(path: str | Path) -> str:
    """How messages name the file: its path, or "standard input"."""
    return "standard input" if is_stdin(path) else str(path)


def read_text(path: str | Path) -> str:
    """The text of the file `path`, or of standard input for `-`."""
    return read_stdin() if is_stdin(path) else Path(path).read_text(encoding="utf-8")


def load_document(path: str | Path) -> Any:
    """A JSON or TOML document from `path` (by its suffix: .toml is TOML, anything else JSON) or
    from standard input for `-` (JSON when it starts with `{`, else TOML, whose table headers
    start with `[`). ValueError naming the file when it does not parse; OSError when it cannot
    be read."""
    text = read_text(path)
    name = name_of(path)
    as_toml = not text.lstrip().startswith("{") if is_stdin(path) else Path(path).suffix == ".toml"
    try:
        return tomllib.loads(text) if as_toml else json.loads(text)
    except ValueError as error:  # TOMLDecodeError and JSONDecodeError are ValueErrors
        raise ValueError(f"{name} is not valid {'TOML' if as_toml else 'JSON'}: {error}") from None
