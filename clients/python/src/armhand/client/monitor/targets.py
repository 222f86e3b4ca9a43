"""The commanded target pose of a move, from the arm's `accepted` / `started` events.

Queries to P/arm/cmd are not visible to a subscriber, so the monitor learns a move's target
from the event the arm server publishes when it accepts or starts the move. An event's
`data` may carry (first match wins):

    target_pose   the tool pose in the world: MELFA vector or 4x4
    final_q       the joints the move ends at (6 numbers): FK with the state's TOOL and BASE
    target        a MELFA vector / 4x4 (mov, mvs) or 6 joints (mvj); a variable name
                  ("P1") or a description cannot be drawn and is left to the text log
"""

from __future__ import annotations

from typing import Any

import numpy as np

from armhand.kinematics import RV2A, as_transform
from armhand.schemas.arm import ArmState
from armhand.schemas.events import Event

_MOVE_EVENTS = ("accepted", "started")
_POSE_OPS = ("mov", "mvs")


def target_pose(event: Event, arm: RV2A, state: ArmState | None) -> np.ndarray | None:
    """The target tool pose (4x4, mm) this event names, or None."""
    if event.kind not in _MOVE_EVENTS or not isinstance(event.data, dict):
        return None
    data = event.data
    pose = _pose(data.get("target_pose"))
    if pose is not None:
        return pose
    q = _joints(data.get("final_q"))
    if q is None and event.op == "mvj":
        q = _joints(data.get("target"))
    if q is not None:
        tool = None if state is None else state.tool
        base = None if state is None else state.base
        return arm.fk(q, tool=tool, base=base)[0]
    if event.op in _POSE_OPS:
        return _pose(data.get("target"))
    return None


def _joints(value: Any) -> np.ndarray | None:
    if not isinstance(value, list) or len(value) != 6 or not all(isinstance(v, int | float) for v in value):
        return None
    q = np.array(value, dtype=np.float64)
    return q if np.all(np.isfinite(q)) else None


def _pose(value: Any) -> np.ndarray | None:
    if not isinstance(value, list):
        return None
    try:
        return as_transform(np.array(value, dtype=np.float64))
    except (ValueError, TypeError):
        return None
