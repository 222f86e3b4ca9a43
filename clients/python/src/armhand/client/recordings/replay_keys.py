"""Which recorded keys a replay publishes: what the cell's publishers send, never what
makes something happen. States and events of the arm, hand and coordinator, and the
detections of the cameras, are published; command keys (`*/cmd/**`), lease and
liveliness tokens, kinematics queries, and anything else are not."""

from __future__ import annotations

import re

PUBLISHED = ("arm/state", "hand/state", "coord/state", "arm/event", "hand/event", "coord/event",
             "vision/<camera>/objects")  # fmt: skip
_CAMERA_OBJECTS = re.compile(r"^vision/[A-Za-z0-9_.-]+/objects$")
_FIXED = frozenset(PUBLISHED[:-1])


def publishable(key: str) -> bool:
    """`key` is below the prefix ("arm/state")."""
    return key in _FIXED or bool(_CAMERA_OBJECTS.match(key))


def why_not(key: str) -> str:
    """Why a recorded key is left out of a replay."""
    chunks = key.split("/")
    if "cmd" in chunks:
        return "a command key"
    if chunks[0] == "lease":
        return "a motion-lease key"
    if chunks[0] == "alive":
        return "a liveliness key"
    if chunks[0] == "kin":
        return "a kinematics query key"
    if chunks[0] == "vision":
        return "not a camera's detections"
    return "not a state, event or detection key"


def published_list() -> str:
    return ", ".join(f"P/{key}" for key in PUBLISHED)
