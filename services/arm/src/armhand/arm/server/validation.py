"""Checks a move before any byte of it goes out, and predicts how long it takes.

Joint targets against the RV-2A's limits (`out_of_range` naming joint, value and limits);
Cartesian targets through IK with the current TOOL/BASE and the requested FL1
(`unreachable` naming the posture); MVS lines and arcs followed through IK in the start
posture, as the controller does, so a path that leaves the workspace, a limit or passes a
wrist singularity is refused here instead of raising an alarm on the controller. Then the
whole joint path (a straight line in joint space for MOV/MVJ, the followed joints for MVS
and arcs) against the cell's envelope, with the hand in the postures it may have
(`out_of_range` naming the volume, the body and where on the path; envelope_guard). The
duration comes from the same motion-time model the simulator runs (armhand.kinematics.motion).

Pure computation on copies of the server's state. Joint moves and MOV cost tens of
microseconds; following a path costs about a millisecond plus a few microseconds per grid
point, so the server follows long paths (`grid_points` above `INLINE_GRID_POINTS`) in a
worker thread, and short ones where it is, sparing the reply the thread hop."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from armhand.arm.server.envelope_guard import EnvelopeCheck
from armhand.arm.server.model import ArmSettings
from armhand.arm.server.targets import PoseTarget, describe_pose, posture
from armhand.kinematics import RV2A, plan_arc, plan_mov, plan_mvs, track_joints, xyzabc_to_matrix
from armhand.kinematics.motion import path_points, path_times
from armhand.runtime import Refused

__all__ = ["INLINE_GRID_POINTS", "MAX_GRID_POINTS", "EnvelopeRefused", "MotionCheck", "MotionPlan"]

# Paths are followed on the controller's grid (kinematics' path_times; the wrist-flip rule
# is kinematics' too, which the simulator uses as well), capped so a long path stays cheap.
MAX_GRID_POINTS = 5000
# Paths up to this many grid points (about a second of motion) cost the event loop under
# 2 ms to follow here; longer ones go to a worker thread.
INLINE_GRID_POINTS = 250


class EnvelopeRefused(Refused):
    """The path meets the cell's envelope with the hand as it is known now: a move queued
    behind a running one is checked again when its turn comes, when the hand may be
    elsewhere (a sequence's hand move running meanwhile)."""


@dataclass(frozen=True)
class MotionPlan:
    predicted_s: float
    final_q: np.ndarray


class MotionCheck:
    """Validation of one move from `q_start` with the given settings (and, unless None, the
    cell's envelope)."""

    def __init__(self, robot: RV2A, settings: ArmSettings, q_start: np.ndarray,
                 envelope: EnvelopeCheck | None = None) -> None:
        self.robot = robot
        self.envelope = envelope
        self.settings = settings
        self.params = settings.motion_params()
        self.tool = settings.tool_array
        self.base = settings.base_array
        self.q_start = np.asarray(q_start, dtype=np.float64)

    # -- helpers ----------------------------------------------------------------------------

    def _frames_note(self) -> str:
        parts = []
        if np.any(self.tool != 0):
            parts.append(f"TOOL {describe_pose(self.tool)}")
        if np.any(self.base != 0):
            parts.append(f"BASE {describe_pose(self.base)}")
        return (" with " + " and ".join(parts)) if parts else ""

    @functools.cached_property
    def start(self) -> tuple[np.ndarray, int]:
        """Tool pose (4x4) in the world and FL1 where the move starts (one FK for the whole check)."""
        return self.robot.fk(self.q_start, tool=self.tool, base=self.base)

    def _start_pose(self) -> np.ndarray:
        return self.start[0]

    def _reachable_postures(self, solutions: np.ndarray) -> str:
        rows = [posture(f) for f in range(8) if not math.isnan(solutions[f, 0])]
        return ", ".join(rows) if rows else "none"

    def check_joints(self, q: np.ndarray, label: str) -> None:
        violations = self.robot.limit_violations(q)
        if violations:
            raise Refused("out_of_range", f"{label}: " + "; ".join(violations))

    def check_envelope(self, q_path: np.ndarray, op: str) -> None:
        if self.envelope is not None:
            try:
                self.envelope.path(q_path, op)
            except Refused as refused:
                raise EnvelopeRefused(refused.code, refused.message) from None

    # -- moves ------------------------------------------------------------------------------

    def joint_move(self, q_target: np.ndarray, label: str, op: str = "mvj") -> MotionPlan:
        """MOV to joints (MVJ)."""
        self.check_joints(q_target, f"joint target {label}")
        self.check_envelope(np.stack([self.q_start, q_target]), op)
        motion = plan_mov(self.q_start, q_target, self.params, robot=self.robot)
        return MotionPlan(float(motion.duration), np.asarray(q_target, dtype=float))

    def pose_move(self, target: PoseTarget, op: str = "mov") -> MotionPlan:
        """MOV to a pose: the posture asked for, or the one of least joint travel."""
        solutions = self.robot.ik(target.xyzabc, tool=self.tool, base=self.base)
        if target.flag is not None and math.isnan(solutions[target.flag, 0]):
            raise Refused(
                "unreachable",
                f"{target.label} is out of reach in posture {posture(target.flag)}"
                f"{self._frames_note()}; postures that reach it: {self._reachable_postures(solutions)}",
            )
        best = self.robot.ik_best(target.xyzabc, self.q_start, flag=target.flag, tool=self.tool, base=self.base)
        if best is None:
            raise Refused("unreachable", f"{target.label} is out of reach in every posture within the joint limits"
                                         f"{self._frames_note()}")
        q_end, _ = best
        self.check_envelope(np.stack([self.q_start, q_end]), op)
        motion = plan_mov(self.q_start, q_end, self.params, robot=self.robot)
        return MotionPlan(float(motion.duration), q_end)

    def plan_linear(self, target: PoseTarget, op: str = "mvs"):
        """MVS: a straight line in the current posture, after checking its end there (follow it next)."""
        keep = self.start[1]
        if target.flag is not None and target.flag != keep:
            raise Refused("unreachable", f"{op} keeps the current posture {posture(keep)} but {target.label} asks for "
                                         f"{posture(target.flag)}; change posture with mov first")
        solutions = self.robot.ik(target.xyzabc, tool=self.tool, base=self.base)
        if math.isnan(solutions[keep, 0]):
            raise Refused(
                "unreachable",
                f"{target.label} is out of reach in the current posture {posture(keep)}"
                f"{self._frames_note()}; postures that reach it: {self._reachable_postures(solutions)}",
            )
        return plan_mvs(self._start_pose(), xyzabc_to_matrix(target.xyzabc), self.params, robot=self.robot)

    def plan_arc(self, kind: str, targets: list[PoseTarget]):
        """MVR / MVR2 / MVR3 / MVC through three poses, with the approach line to P1 if needed
        (follow it next)."""
        try:
            return plan_arc(kind, self._start_pose(), *(xyzabc_to_matrix(t.xyzabc) for t in targets),
                            self.params, robot=self.robot)
        except ValueError as error:
            raise Refused("bad_request", f"{kind} through {', '.join(t.label for t in targets)}: {error}") from None

    @staticmethod
    def grid_points(motion) -> int:
        """How many poses `follow` samples along `motion`."""
        return path_points(float(motion.duration), MAX_GRID_POINTS)

    def follow(self, motion, op: str) -> MotionPlan:
        """`motion` followed through IK in the start posture, on a fine time grid: refused
        where it leaves the workspace or a limit, or flips the wrist, or where the joints it
        is followed through break the cell's envelope."""
        duration = float(motion.duration)
        if duration == 0.0:
            self.check_envelope(self.q_start[None], op)
            return MotionPlan(0.0, self.q_start.copy())
        times = path_times(duration, MAX_GRID_POINTS)
        track = track_joints(motion, times, self.q_start, robot=self.robot, tool=self.tool, base=self.base)
        keep = posture(track.flag)
        if track.first_invalid is not None:
            at = float(times[track.first_invalid])
            pose = motion.sample_xyzabc(at)
            raise Refused(
                "unreachable",
                f"the {op} path leaves the workspace or a joint limit in posture {keep} "
                f"{at:.2f} s into the move, at {describe_pose(np.ravel(pose))}{self._frames_note()}",
            )
        if track.first_jump is not None:
            at = float(times[track.first_jump])
            raise Refused(
                "unreachable",
                f"the {op} path passes a wrist singularity (J5 near 0) {at:.2f} s into "
                f"the move in posture {keep}; move off it first (e.g. mvj with J5 away from 0) "
                "or use mov",
            )
        self.check_envelope(track.q, op)
        return MotionPlan(duration, track.q[-1].copy())
