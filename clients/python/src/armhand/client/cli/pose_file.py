"""Teach a named pose into the cell file's [poses] table (the coordinator's cell TOML), keeping
the rest of the file as it was: comments, order, other tables.

A pose is written as joints, `name = { q = [...] }` (a MVJ when a sequence uses it): joints
replay exactly the taught arm posture whatever TOOL and BASE are set later, where a MELFA
vector would be read with the coordinator's TOOL and might pick another posture. The pose
vector and FL1 of the moment follow in a comment, for the reader. An existing pose of that
name is replaced on its own line. The edit is checked by reading the file back (only that
pose may differ) and written in one step."""

from __future__ import annotations

import re
import tomllib
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from armhand.runtime.files import write_atomically

__all__ = ["NAME", "PoseFileError", "pose_names", "save_pose"]

NAME = re.compile(r"^[A-Za-z0-9_-]{1,64}$")  # a bare TOML key, as the cell file's poses are written
_HEADER = re.compile(r"^\s*\[")
_POSES = re.compile(r"^\s*\[\s*poses\s*\]\s*(#.*)?$")


class PoseFileError(ValueError):
    """The pose cannot be saved there; the sentence says why."""


def _load(text: str, path: Path) -> dict[str, Any]:
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise PoseFileError(f"{path} is not valid TOML: {error}") from None


def pose_names(path: Path) -> set[str]:
    poses = _load(path.read_text(encoding="utf-8"), path).get("poses", {})
    return set(poses) if isinstance(poses, dict) else set()


def _entry(name: str, q: Sequence[float], note: str | None) -> str:
    values = ", ".join(f"{value:.3f}" for value in q)
    comment = f"  # {note}" if note else ""
    return f"{name} = {{ q = [{values}] }}{comment}\n"


def save_pose(path: Path, name: str, q: Sequence[float], note: str | None = None) -> str:
    """Write pose `name` (6 joint angles, deg) into `path`; returns "added" or "replaced"."""
    if not NAME.match(name):
        raise PoseFileError(f"{name!r} is not a pose name: use letters, digits, _ and - (at most 64)")
    if len(q) != 6:
        raise PoseFileError(f"a pose needs 6 joint angles, got {len(q)}")
    text = path.read_text(encoding="utf-8")
    before = _load(text, path)
    lines = text.splitlines(keepends=True)
    if lines and not lines[-1].endswith("\n"):
        lines[-1] += "\n"
    new = _entry(name, q, note)
    start = next((i for i, line in enumerate(lines) if _POSES.match(line)), None)
    if start is None:
        lines += ["\n", "[poses]\n", new]
        outcome = "added"
    else:
        end = next((i for i in range(start + 1, len(lines)) if _HEADER.match(lines[i])), len(lines))
        key = re.compile(rf"^\s*{re.escape(name)}\s*=")
        existing = [i for i in range(start + 1, end) if key.match(lines[i])]
        if existing:
            lines[existing[0]] = new
            outcome = "replaced"
        else:
            last = max((i for i in range(start, end) if lines[i].strip() and not lines[i].lstrip().startswith("#")),
                       default=start)
            lines.insert(last + 1, new)
            outcome = "added"
    result = "".join(lines)
    try:
        after = tomllib.loads(result)
    except tomllib.TOMLDecodeError as error:  # e.g. the pose is also defined as a [poses.<name>] table
        raise PoseFileError(f"{path}: saving {name!r} on its own line would make the file invalid ({error}): "
                            "nothing saved") from None
    _check(before, after, name, q, path)
    write_atomically(path, result)
    return outcome


def _check(before: dict[str, Any], after: dict[str, Any], name: str, q: Sequence[float], path: Path) -> None:
    poses = after.get("poses")
    written = poses.get(name) if isinstance(poses, dict) else None
    if written != {"q": [round(float(v), 3) for v in q]}:
        raise PoseFileError(f"{path}: the pose {name!r} did not read back as written (a pose spread over several "
                            "lines, or [poses] defined in pieces?): nothing saved")
    expected = dict(before)
    expected["poses"] = {**before.get("poses", {}), name: written}
    if after != expected:
        raise PoseFileError(f"{path}: saving {name!r} would change more than that pose: nothing saved")
