"""The cell in Rerun: the URDF animated from the states, the world/TOOL/palm frames, the
tool's trail and target, and the joint and speed plots.

Runs on the logging thread only. Each call takes a whole batch of states and sends every
entity with one `send_columns` (not one `log` per value): the joint transforms of a batch
of hand states are one call, however many states and joints. Timelines: `time` is the
publisher's `t`, `arm_seq` / `hand_seq` the state's `seq`."""

from __future__ import annotations

import tempfile
from collections import deque
from collections.abc import Callable
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.urdf

from armhand.client.monitor import entity_paths as paths
from armhand.client.monitor.spatial import (
    METRES_PER_MM,
    quaternion_multiply,
    rotation_to_quaternion,
    z_rotation_quaternion,
)
from armhand.client.monitor.urdf import to_urdf
from armhand.client.monitor.urdf_model import CellModel, Joint
from armhand.kinematics import xyzabc_to_matrix
from armhand.schemas.arm import ArmState
from armhand.schemas.hand import HandState

# (level, text, t, source) -> a text-log line; source 'monitor' (the default) or a publisher.
Note = Callable[..., None]

# A new trail point once the tool has moved this far: a resting arm adds nothing. The
# trail is sent whole, so not more often than every TRAIL_PERIOD_S.
TRAIL_STEP_MM = 0.5
TRAIL_PERIOD_S = 0.2
# A joint's transform is logged again once it has turned this far: a resting hand at
# 100 Hz would otherwise fill a recording with identical transforms (about 100 bytes each,
# 16 per state). The plots keep every value.
JOINT_STEP_DEG = 1e-3
# Likewise the BASE (mm for the position part, deg for the angles).
BASE_STEP = 1e-6
ARM_SERIES = ("J1", "J2", "J3", "J4", "J5", "J6")
SPEED_SERIES = ("SPD (mm/s)", "tool speed (mm/s)")
OVERRIDE_SERIES = ("OVRD %", "JOVRD %", "ACCEL acc %", "ACCEL dec %")
ARM_STATUS_SERIES = ("connected", "control", "servo", "moving")
HAND_STATUS_SERIES = ("connected", "moving")


class JointSet:
    """The actuated joints of one device in the model, ready for batched transforms: each
    joint's transform is its fixed origin followed by a rotation about z by its angle."""

    def __init__(self, joints: tuple[Joint, ...]) -> None:
        self.joints = joints
        origins = np.array([j.origin for j in joints]) if joints else np.zeros((0, 4, 4))
        self.origin_quaternions = rotation_to_quaternion(origins[:, :3, :3]) if joints else np.zeros((0, 4))
        self.translations = origins[:, :3, 3] * METRES_PER_MM
        self.parents = [j.parent for j in joints]
        self.children = [j.child for j in joints]

    def quaternions(self, joint_index: np.ndarray, angles_deg: np.ndarray) -> np.ndarray:
        """The rotations (M, 4) of joints `joint_index` (M,) at `angles_deg` (M,)."""
        return quaternion_multiply(self.origin_quaternions[joint_index], z_rotation_quaternion(np.deg2rad(angles_deg)))


class ChangeFilter:
    """Which values to log again: those that moved since they were last logged, and (with
    `min_interval_s`) not sooner than that after their last logged time. A value that
    stops moving is still logged once the interval has passed, so the final pose is
    always in the recording. NaN means no value: never logged."""

    def __init__(self, width: int, tolerance: float, min_interval_s: float = 0.0) -> None:
        self.last = np.full(width, np.nan)
        self.last_t = np.full(width, -np.inf)
        self.tolerance = tolerance
        self.min_interval_s = min_interval_s

    def select(self, values: np.ndarray, t: np.ndarray) -> np.ndarray:
        """(n, width) values at times t (n,), in time order -> (n, width) mask to log."""
        chosen = np.zeros(values.shape, dtype=bool)
        for i, row in enumerate(values):
            elapsed = t[i] - self.last_t
            due = (elapsed >= self.min_interval_s) | (elapsed < 0.0)  # < 0: a publisher restarted with another clock
            moved = np.isfinite(row) & ~(np.abs(row - self.last) <= self.tolerance) & due
            chosen[i] = moved
            self.last = np.where(moved, row, self.last)
            self.last_t = np.where(moved, t[i], self.last_t)
        return chosen


class CellLogger:
    """`joint_hz` caps how often one joint's transform is logged (0: at every state); the
    plots always get every state."""

    def __init__(self, rec: rr.RecordingStream, model: CellModel, *, trail_points: int = 600, joint_hz: float = 30.0,
                 note: Note | None = None) -> None:
        self.rec = rec
        self.model = model
        self.note = note or (lambda level, text, t, source="monitor": None)
        self.arm_joints = JointSet(model.actuated("arm"))
        self.hand_joints = JointSet(model.actuated("hand"))
        # The hand's 16 actuated joints as (row, column) of the 4x5 joint matrix.
        self._hand_cells = (
            tuple(zip(*(j.drive.index for j in self.hand_joints.joints), strict=True))
            if self.hand_joints.joints
            else ((), ())
        )
        self.hand_series = [f"{j.child.split('_')[0]} q{j.drive.index[0] + 1}" for j in self.hand_joints.joints]
        self._trail: deque[np.ndarray] = deque(maxlen=trail_points)
        self._trail_pending = False
        self._trail_sent_at = -np.inf
        self._last_tool: tuple[str, float, np.ndarray] | None = None  # (run, t, position mm)
        self._arm_runs: set[str] = set()
        self._announced: set[str] = set()
        interval = 1.0 / joint_hz if joint_hz > 0 else 0.0
        self._arm_moved = ChangeFilter(len(self.arm_joints.joints), JOINT_STEP_DEG, interval)
        self._base_moved = ChangeFilter(6, BASE_STEP)
        self._hand_moved = ChangeFilter(len(self.hand_joints.joints), JOINT_STEP_DEG, interval)

    # -- once, at the start ---------------------------------------------------------------

    def log_static(self) -> None:
        rec = self.rec
        rec.log("/", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        with tempfile.TemporaryDirectory(prefix="armhand-urdf-") as folder:
            urdf_path = Path(folder) / f"{self.model.name}.urdf"
            # Rerun draws every element it loads: the collision capsules would hide the visuals.
            urdf_path.write_text(to_urdf(self.model, collisions=False))
            rerun.urdf.UrdfTree.from_file_path(
                urdf_path, entity_path_prefix=paths.CELL.lstrip("/")
            ).log_urdf_to_recording(rec)
        # Where the robot stands until the first ArmState says (its BASE): the world origin.
        rec.log(
            paths.TF_DEFAULTS, rr.Transform3D(parent_frame=paths.WORLD_FRAME, child_frame=self.model.root), static=True
        )
        rec.log(
            paths.WORLD_AXES,
            rr.CoordinateFrame(paths.WORLD_FRAME),
            rr.TransformAxes3D(0.25, show_frame=True),
            static=True,
        )
        if paths.PALM_FRAME in self.model.links:
            rec.log(
                paths.PALM_AXES,
                rr.CoordinateFrame(paths.PALM_FRAME),
                rr.TransformAxes3D(0.06, show_frame=True),
                static=True,
            )
        rec.log(paths.TOOL_PATH, rr.CoordinateFrame(paths.WORLD_FRAME), static=True)
        for path, names in ((paths.ARM_JOINTS, ARM_SERIES), (paths.ARM_SPEED, SPEED_SERIES),
                            (paths.ARM_OVERRIDE, OVERRIDE_SERIES), (paths.ARM_STATUS, ARM_STATUS_SERIES),
                            (paths.HAND_JOINTS, self.hand_series or None),
                            (paths.HAND_STATUS, HAND_STATUS_SERIES)):  # fmt: skip
            if names:
                rec.log(path, rr.SeriesLines(names=list(names)), static=True)

    # -- arm --------------------------------------------------------------------------------

    def log_arm_states(self, states: list[ArmState]) -> None:
        n = len(states)
        t = np.array([s.t for s in states], dtype=np.float64)
        seq = np.array([s.seq for s in states], dtype=np.int64)
        q = np.array([s.q for s in states], dtype=np.float64)
        pose = np.array([s.pose for s in states], dtype=np.float64)
        index = _indexes(t, paths.ARM_SEQ, seq)
        send = self.rec.send_columns
        send(paths.ARM_JOINTS, indexes=index, columns=rr.Scalars.columns(scalars=q).partition([6] * n))
        speeds = np.column_stack([[s.spd for s in states], self._tool_speeds(states, t, pose)])
        send(paths.ARM_SPEED, indexes=index, columns=rr.Scalars.columns(scalars=speeds).partition([2] * n))
        overrides = np.array(
            [[s.ovrd, s.jovrd, *(list(s.accel) + [np.nan, np.nan])[:2]] for s in states], dtype=np.float64
        )
        send(paths.ARM_OVERRIDE, indexes=index, columns=rr.Scalars.columns(scalars=overrides).partition([4] * n))
        status = np.array([[s.connected, s.control, s.servo, s.moving] for s in states], dtype=np.float64)
        send(paths.ARM_STATUS, indexes=index, columns=rr.Scalars.columns(scalars=status).partition([4] * n))
        self._log_arm_transforms(states, t, seq, q, pose)
        self._note_standing_alarms(states)

    def _log_arm_transforms(
        self, states: list[ArmState], t: np.ndarray, seq: np.ndarray, q: np.ndarray, pose: np.ndarray
    ) -> None:
        """One send for the batch: world -> base_link (the BASE) and joint1..joint6, each when
        it moved, and world -> tool (ArmState.pose) at every state."""
        joints = self.arm_joints
        base = np.array([s.base for s in states], dtype=np.float64)
        base_rows = np.nonzero(self._base_moved.select(base, t).any(axis=1))[0] if joints.joints else np.zeros(0, int)
        state_of, joint_of = np.nonzero(self._arm_moved.select(q, t)) if joints.joints else (np.zeros(0, int),) * 2
        tool_rows = np.nonzero(np.all(np.isfinite(pose), axis=1))[0]
        if len(base_rows) + len(state_of) + len(tool_rows) == 0:
            return
        base_T = xyzabc_to_matrix(base[base_rows]).reshape(-1, 4, 4)
        tool_T = xyzabc_to_matrix(pose[tool_rows]).reshape(-1, 4, 4)
        rows = np.concatenate([base_rows, state_of, tool_rows])
        order = np.argsort(rows, kind="stable")  # time order; within a state: BASE, joints, tool
        translations = np.concatenate([base_T[:, :3, 3] * METRES_PER_MM, joints.translations[joint_of],
                                       tool_T[:, :3, 3] * METRES_PER_MM])[order]  # fmt: skip
        quaternions = np.concatenate([rotation_to_quaternion(base_T[:, :3, :3]).reshape(-1, 4),
                                      joints.quaternions(joint_of, q[state_of, joint_of]),
                                      rotation_to_quaternion(tool_T[:, :3, :3]).reshape(-1, 4)])[order]  # fmt: skip
        parents = np.array([paths.WORLD_FRAME] * len(base_rows) + [joints.parents[j] for j in joint_of]
                           + [paths.WORLD_FRAME] * len(tool_rows))[order]  # fmt: skip
        children = np.array([paths.BASE_FRAME] * len(base_rows) + [joints.children[j] for j in joint_of]
                            + [paths.TOOL_FRAME] * len(tool_rows))[order]  # fmt: skip
        rows = rows[order]
        self.rec.send_columns(
            paths.TF_ARM,
            indexes=_indexes(t[rows], paths.ARM_SEQ, seq[rows]),
            columns=rr.Transform3D.columns(translation=translations, quaternion=quaternions,
                                           parent_frame=parents.tolist(), child_frame=children.tolist()),
        )
        if len(tool_rows):
            self._announce_axes(paths.TOOL, paths.TOOL_FRAME, 0.1, float(t[tool_rows[0]]))
        self._extend_trail(t[tool_rows], pose[tool_rows, :3])

    def _announce_axes(self, path: str, frame: str, length_m: float, t: float) -> None:
        """Axes for a frame, from the moment it first exists: logged statically they would
        stand before it, where the viewer reports a frame with no path to the world."""
        if path in self._announced:
            return
        self._announced.add(path)
        columns = [
            *rr.CoordinateFrame.columns(frame=[frame]),
            *rr.TransformAxes3D.columns(axis_length=[length_m], show_frame=[True]),
        ]
        self.rec.send_columns(path, indexes=[rr.TimeColumn(paths.TIME, timestamp=[t])], columns=columns)

    def _extend_trail(self, t: np.ndarray, positions: np.ndarray) -> None:
        """The tool's trail, sent at most every TRAIL_PERIOD_S: the whole strip goes each time."""
        for point in positions:
            if not self._trail or np.linalg.norm(point - self._trail[-1]) >= TRAIL_STEP_MM:
                self._trail.append(point.copy())
                self._trail_pending = True
        if not len(t) or not self._trail_pending or len(self._trail) < 2 \
                or 0.0 <= t[-1] - self._trail_sent_at < TRAIL_PERIOD_S:
            return
        self._trail_pending, self._trail_sent_at = False, float(t[-1])
        strip = np.array(self._trail) * METRES_PER_MM
        self.rec.send_columns(paths.TOOL_PATH, indexes=[rr.TimeColumn(paths.TIME, timestamp=[t[-1]])],
                              columns=rr.LineStrips3D.columns(strips=[strip], colors=[[80, 180, 255]], radii=[0.002]))

    def _tool_speeds(self, states: list[ArmState], t: np.ndarray, pose: np.ndarray) -> np.ndarray:
        """Linear tool speed between consecutive states of the same publisher run (mm/s)."""
        speeds = np.full(len(states), np.nan)
        last = self._last_tool
        for i, state in enumerate(states):
            position = pose[i, :3]
            if not np.all(np.isfinite(position)):
                continue
            if last is not None and last[0] == state.run and t[i] > last[1]:
                speeds[i] = float(np.linalg.norm(position - last[2])) / (t[i] - last[1])
            last = (state.run, float(t[i]), position)
        self._last_tool = last
        return speeds

    def _note_standing_alarms(self, states: list[ArmState]) -> None:
        """An alarm already standing when the monitor first hears a publisher run gets a
        line in the arm's log: its `alarm` event went out before anyone listened. Later
        alarms come with their own events (no duplicate lines)."""
        for state in states:
            if state.run in self._arm_runs:
                continue
            self._arm_runs.add(state.run)
            if state.alarm is not None:
                self.note(
                    "error", f"alarm {state.alarm.no} standing: {state.alarm.message or '(no text)'}", state.t, "arm"
                )

    # -- hand -------------------------------------------------------------------------------

    def log_hand_states(self, states: list[HandState]) -> None:
        n = len(states)
        t = np.array([s.t for s in states], dtype=np.float64)
        seq = np.array([s.seq for s in states], dtype=np.int64)
        index = _indexes(t, paths.HAND_SEQ, seq)
        status = np.array([[s.connected, s.moving] for s in states], dtype=np.float64)
        self.rec.send_columns(
            paths.HAND_STATUS, indexes=index, columns=rr.Scalars.columns(scalars=status).partition([2] * n)
        )
        joints = self.hand_joints
        if not joints.joints:
            return
        J = np.array([s.q for s in states], dtype=np.float64)  # (n, 4, 5); NaN: no value
        rows, columns = self._hand_cells
        angles = J[:, list(rows), list(columns)]  # (n, 16)
        self.rec.send_columns(paths.HAND_JOINTS, indexes=index,
                              columns=rr.Scalars.columns(scalars=angles).partition([angles.shape[1]] * n))
        # A joint the hand cannot read (NaN: never commanded, servo off) keeps its last pose.
        state_of, joint_of = np.nonzero(self._hand_moved.select(angles, t))
        if len(state_of) == 0:
            return
        parents, children = np.array(joints.parents), np.array(joints.children)
        self.rec.send_columns(
            paths.TF_HAND,
            indexes=_indexes(t[state_of], paths.HAND_SEQ, seq[state_of]),
            columns=rr.Transform3D.columns(
                translation=joints.translations[joint_of],
                quaternion=joints.quaternions(joint_of, angles[state_of, joint_of]),
                parent_frame=parents[joint_of].tolist(), child_frame=children[joint_of].tolist(),
            ),
        )  # fmt: skip

    # -- the commanded target -----------------------------------------------------------------

    def log_target(self, t: float, T: np.ndarray) -> None:
        self._announce_axes(paths.TARGET, paths.TARGET_FRAME, 0.08, t)
        self.rec.send_columns(
            paths.TARGET,
            indexes=[rr.TimeColumn(paths.TIME, timestamp=[t])],
            columns=rr.Transform3D.columns(
                translation=[T[:3, 3] * METRES_PER_MM], quaternion=[rotation_to_quaternion(T[:3, :3])],
                parent_frame=[paths.WORLD_FRAME], child_frame=[paths.TARGET_FRAME],
            ),
        )  # fmt: skip


def _indexes(t: np.ndarray, seq_timeline: str, seq: np.ndarray) -> list[rr.TimeColumn]:
    return [rr.TimeColumn(paths.TIME, timestamp=t), rr.TimeColumn(seq_timeline, sequence=seq)]

