"""armhand's messages as ROS 2 messages (plain dicts in the shape of the .msg definitions
of ros_definitions, which mcap-ros2-support encodes to CDR). ROS units: metres, radians,
quaternions [x, y, z, w], stamps as (sec, nanosec)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from armhand.client.monitor.spatial import METRES_PER_MM, rotation_to_quaternion
from armhand.client.monitor.urdf_model import CellModel
from armhand.schemas.arm import ArmState
from armhand.schemas.events import Event
from armhand.schemas.hand import HandState

JOINT_STATE = "sensor_msgs/msg/JointState"
TF_MESSAGE = "tf2_msgs/msg/TFMessage"
POSE_STAMPED = "geometry_msgs/msg/PoseStamped"
LOG = "rcl_interfaces/msg/Log"
# rcl_interfaces/msg/Log's levels; armhand has no fatal.
LOG_LEVELS = {"debug": 10, "info": 20, "warning": 30, "error": 40}


def stamp(t: float) -> dict[str, int]:
    ns = nanoseconds(t)
    return {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}


def nanoseconds(t: float) -> int:
    return round(t * 1e9)


def header(t: float, frame_id: str = "") -> dict[str, Any]:
    return {"stamp": stamp(t), "frame_id": frame_id}


class JointNames:
    """The URDF joint names (as `armhand urdf` writes them) driven by the arm's q and the
    hand's q matrix, so robot_state_publisher with that URDF animates the bag."""

    def __init__(self, model: CellModel) -> None:
        arm = model.actuated("arm")
        hand = model.actuated("hand")
        self.arm = [(j.name, j.drive.index[0]) for j in arm if j.drive is not None]
        self.hand = [(j.name, j.drive.index) for j in hand if j.drive is not None]

    def arm_state(self, state: ArmState) -> dict[str, Any]:
        return _joint_state(state.t, [(name, state.q[i]) for name, i in self.arm])

    def hand_state(self, state: HandState) -> dict[str, Any]:
        return _joint_state(state.t, [(name, state.q[row][column]) for name, (row, column) in self.hand])


def _joint_state(t: float, named_degrees: list[tuple[str, float]]) -> dict[str, Any]:
    """Joints without a reading (NaN: never commanded, servo off) are left out, as ROS
    allows: a JointState may name any subset of the joints."""
    known = [(name, value) for name, value in named_degrees if value is not None and math.isfinite(value)]
    return {"header": header(t), "name": [name for name, _ in known],
            "position": [math.radians(value) for _, value in known], "velocity": [], "effort": []}  # fmt: skip


def placement(xyzabc: list[float]) -> tuple[np.ndarray, np.ndarray] | None:
    """A MELFA pose (mm, deg) as (translation in m, quaternion xyzw); None when it holds no
    finite pose."""
    from armhand.kinematics import xyzabc_to_matrix  # the monitor extra's, as everything here

    if len(xyzabc) != 6 or not all(math.isfinite(v) for v in xyzabc):
        return None
    T = np.asarray(xyzabc_to_matrix(np.asarray(xyzabc, dtype=np.float64))).reshape(4, 4)
    return T[:3, 3] * METRES_PER_MM, rotation_to_quaternion(T[:3, :3])


def pose_from_xyzabc(t: float, frame_id: str, xyzabc: list[float]) -> dict[str, Any] | None:
    """A MELFA pose as a PoseStamped; None when it holds no finite pose."""
    placed = placement(xyzabc)
    return None if placed is None else pose_from_matrix(t, frame_id, *placed)


def pose_from_matrix(t: float, frame_id: str, translation_m, quaternion_xyzw) -> dict[str, Any]:
    x, y, z = (float(v) for v in translation_m)
    qx, qy, qz, qw = (float(v) for v in quaternion_xyzw)
    return {"header": header(t, frame_id),
            "pose": {"position": {"x": x, "y": y, "z": z}, "orientation": {"x": qx, "y": qy, "z": qz, "w": qw}}}


def transform(t: float, parent: str, child: str, translation_m, quaternion_xyzw) -> dict[str, Any]:
    x, y, z = (float(v) for v in translation_m)
    qx, qy, qz, qw = (float(v) for v in quaternion_xyzw)
    return {"header": header(t, parent), "child_frame_id": child,
            "transform": {"translation": {"x": x, "y": y, "z": z}, "rotation": {"x": qx, "y": qy, "z": qz, "w": qw}}}


def log_message(source: str, event: Event, text: str) -> dict[str, Any]:
    """An event as a /rosout line: the logger is armhand.<publisher>, the function its op."""
    return {"stamp": stamp(event.t), "level": LOG_LEVELS.get(event.level, LOG_LEVELS["info"]),
            "name": f"armhand.{source}", "msg": text, "file": "", "function": event.op or "", "line": 0}  # fmt: skip
