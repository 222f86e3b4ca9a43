"""Reading a sequence document (TOML or JSON) into the map the coordinator accepts.

Here, with the contract, because both sides read such files: the coordinator (stored
sequences, `--sequences DIR`) and the client (`armhand coord run FILE`)."""

from __future__ import annotations

import json
import tomllib
from pathlib import Path
from typing import Any


def read_sequence_document(path: str | Path) -> dict[str, Any]:
    path = Path(path)
    text = path.read_text()
    return tomllib.loads(text) if path.suffix == ".toml" else json.loads(text)
