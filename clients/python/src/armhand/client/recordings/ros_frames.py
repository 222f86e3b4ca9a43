"""The moving tf frames of every state, from the recorded message itself: per ArmState
world -> base_link (its BASE), the six arm joints and world -> tool (its pose); per
HandState the hand's 16 joints. The same frames and joint model as the monitor's 3D view,
but every frame at every state (the monitor logs a joint only when it moved, at most 30
times a second): tf drops transforms older than its buffer (10 s by default), so a frame
that stopped moving would leave tf users with nothing to look up."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from armhand.client.monitor import entity_paths as paths
from armhand.client.monitor.logging_sink import JointSet
from armhand.client.monitor.urdf_model import CellModel
from armhand.client.recordings.ros_messages import placement, transform
from armhand.schemas.arm import ArmState
from armhand.schemas.hand import HandState


class StateFrames:
    def __init__(self, model: CellModel) -> None:
        self.arm = JointSet(model.actuated("arm"))
        self.hand = JointSet(model.actuated("hand"))
        self._arm_index = [j.drive.index[0] for j in self.arm.joints if j.drive is not None]
        self._hand_cells = [j.drive.index for j in self.hand.joints if j.drive is not None]

    @property
    def children(self) -> set[str]:
        """Every frame these transforms move (so none of them is also static)."""
        return {paths.BASE_FRAME, paths.TOOL_FRAME, *self.arm.children, *self.hand.children}

    def arm_state(self, state: ArmState) -> list[dict[str, Any]]:
        out = []
        for parent, child, xyzabc in ((paths.WORLD_FRAME, paths.BASE_FRAME, state.base),
                                      (paths.WORLD_FRAME, paths.TOOL_FRAME, state.pose)):  # fmt: skip
            placed = placement(list(xyzabc))
            if placed is not None:
                out.append(transform(state.t, parent, child, *placed))
        q = [state.q[i] for i in self._arm_index]
        out.extend(self._joints(self.arm, state.t, q))
        return out

    def hand_state(self, state: HandState) -> list[dict[str, Any]]:
        angles = [state.q[row][column] for row, column in self._hand_cells]
        return self._joints(self.hand, state.t, angles)

    @staticmethod
    def _joints(joints: JointSet, t: float, angles_deg: list[float]) -> list[dict[str, Any]]:
        """A joint without a reading (NaN) is left out: tf keeps its last transform."""
        index = np.array([i for i, a in enumerate(angles_deg) if a is not None and math.isfinite(a)], dtype=int)
        if len(index) == 0:
            return []
        quaternions = joints.quaternions(index, np.array([angles_deg[i] for i in index], dtype=np.float64))
        return [transform(t, joints.parents[i], joints.children[i], joints.translations[i], quaternion)
                for i, quaternion in zip(index, quaternions, strict=True)]  # fmt: skip
