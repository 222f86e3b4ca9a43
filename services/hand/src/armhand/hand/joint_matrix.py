"""The hand's 4x5 joint matrix convention.

Row = joint q1..q4, column = finger 1..5 (1 index, 2 middle, 3 ring, 4 little, 5 thumb),
as the lab's MOVEHAND took it. Fingers and joints are named by their 1-based numbers
everywhere in the public API; only array indexing is 0-based.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "FINGERS",
    "FINGER_NAMES",
    "JOINTS",
    "MATRIX_SHAPE",
    "THUMB",
    "JointId",
    "as_joint_matrix",
    "check_joint_id",
    "joint_label",
]

FINGERS = (1, 2, 3, 4, 5)
JOINTS = (1, 2, 3, 4)
THUMB = 5
MATRIX_SHAPE = (len(JOINTS), len(FINGERS))
FINGER_NAMES = {1: "index", 2: "middle", 3: "ring", 4: "little", 5: "thumb"}


class JointId(NamedTuple):
    """A joint by finger (1..5) and joint number (1..4)."""

    finger: int
    joint: int

    @property
    def index(self) -> tuple[int, int]:
        """(row, column) in the 4x5 matrix."""
        return self.joint - 1, self.finger - 1

    def __str__(self) -> str:
        return joint_label(self.finger, self.joint)


def joint_label(finger: int, joint: int) -> str:
    """Human-readable name, e.g. 'finger 1 (index) q2'."""
    return f"finger {finger} ({FINGER_NAMES.get(finger, '?')}) q{joint}"


def check_joint_id(finger: int, joint: int) -> JointId:
    if finger not in FINGERS:
        raise ValueError(f"finger must be 1..5, got {finger!r}")
    if joint not in JOINTS:
        raise ValueError(f"joint must be 1..4, got {joint!r}")
    return JointId(finger, joint)


def as_joint_matrix(values: ArrayLike, *, batched: bool = False) -> NDArray[np.float64]:
    """A float copy of a 4x5 joint matrix; None becomes NaN ("leave that joint").

    With `batched=True` any leading dimensions are allowed: shape (..., 4, 5).
    Raises ValueError for another shape or for non-numeric entries.
    """
    try:
        matrix = np.array(values, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"joint matrix must be numeric (None/NaN allowed): {exc}") from None
    if matrix.shape[-2:] != MATRIX_SHAPE or (not batched and matrix.ndim != 2):
        expected = "(..., 4, 5)" if batched else "(4, 5)"
        raise ValueError(f"joint matrix must have shape {expected} "
                         f"(rows q1..q4, columns fingers 1..5), got {matrix.shape}")
    return matrix
