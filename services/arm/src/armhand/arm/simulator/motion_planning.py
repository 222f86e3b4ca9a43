"""From a motion statement to joints over time, or an alarm before anything moves.

Timing comes from the kinematics' motion-time model (`armhand.kinematics.motion`), so the
simulator and any duration prediction agree. Cartesian moves (MVS, arcs) are followed
through IK in the start posture on a dense time grid before they start: a path that leaves
the workspace or a limit is refused with an alarm instead of moving part way.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from armhand.arm.simulator.alarms import (
    ARC_UNDEFINED,
    PATH_OUT_OF_RANGE,
    POSITION_OUT_OF_RANGE,
    POSTURE_MISMATCH,
    Alarm,
    joint_limit_alarm,
)
from armhand.kinematics import (
    FL1_NAMES,
    RV2A,
    MotionParams,
    plan_arc,
    plan_mov,
    plan_mvs,
    track_joints,
)
from armhand.kinematics.motion import path_times

__all__ = ["FrameSettings", "PlannedMotion", "plan_arc_move", "plan_joint_move", "plan_linear_move",
           "plan_pose_move"]

# Joints of a Cartesian move are tracked on kinematics' grid (path_times, every 4 ms).
_MAX_GRID_POINTS = 20000


@dataclass(frozen=True)
class FrameSettings:
    """TOOL and BASE as MELFA vectors."""

    tool: tuple[float, ...]
    base: tuple[float, ...]


class PlannedMotion:
    """Joints as a function of the time since the start, `q_at(tau)`, over `duration` s."""

    def __init__(self, kind: str, duration: float, times: np.ndarray | None = None,
                 joints: np.ndarray | None = None, joint_motion=None) -> None:
        self.kind = kind
        self.duration = float(duration)
        self._times = times
        self._joints = joints
        self._joint_motion = joint_motion

    def q_at(self, tau: float) -> np.ndarray:
        tau = min(max(tau, 0.0), self.duration)
        if self._joint_motion is not None:
            return np.asarray(self._joint_motion.sample(tau), dtype=np.float64)
        return np.array([np.interp(tau, self._times, self._joints[:, j]) for j in range(6)])

    @property
    def final_q(self) -> np.ndarray:
        return self.q_at(self.duration)


def _check_limits(robot: RV2A, q: np.ndarray, what: str) -> None:
    for j in range(6):
        if not robot.lower[j] - 1e-9 <= q[j] <= robot.upper[j] + 1e-9:
            raise Alarm(joint_limit_alarm(j),
                        f"{what}: J{j + 1} = {q[j]:.2f} outside {robot.lower[j]:g}..{robot.upper[j]:g}")


def plan_joint_move(robot: RV2A, q_now: np.ndarray, q_target, params: MotionParams) -> PlannedMotion:
    """MOV to joint values: alarm 2601..2606 if a target joint is outside its limits."""
    q_target = np.asarray(q_target, dtype=np.float64)
    _check_limits(robot, q_target, "MOV target")
    motion = plan_mov(q_now, q_target, params, robot=robot)
    return PlannedMotion("MOV", motion.duration, joint_motion=motion)


def plan_pose_move(robot: RV2A, q_now: np.ndarray, target_xyzabc, flag1: int | None,
                   frames: FrameSettings, params: MotionParams) -> PlannedMotion:
    """MOV to a pose: the given posture, or without FL1 the one of least joint travel."""
    chosen = robot.ik_best(np.asarray(target_xyzabc, dtype=np.float64), q_now, flag=flag1,
                           tool=np.array(frames.tool), base=np.array(frames.base))
    if chosen is None:
        posture = "any posture" if flag1 is None else f"posture {flag1} ({FL1_NAMES[flag1]})"
        raise Alarm(POSITION_OUT_OF_RANGE, f"{_fmt(target_xyzabc)} is out of reach for {posture}")
    q_target, _ = chosen
    return plan_joint_move(robot, q_now, q_target, params)


def _track(robot: RV2A, motion, q_now: np.ndarray, frames: FrameSettings, kind: str) -> PlannedMotion:
    duration = float(motion.duration)
    if duration == 0.0:
        return PlannedMotion(kind, 0.0, np.array([0.0]), q_now[None, :].copy())
    times = path_times(duration, _MAX_GRID_POINTS)
    track = track_joints(motion, times, q_now, robot=robot,
                         tool=np.array(frames.tool), base=np.array(frames.base))
    if track.first_invalid is not None:
        at = float(times[track.first_invalid])
        raise Alarm(PATH_OUT_OF_RANGE, f"{kind} path leaves the operating range "
                                       f"{at:.3f} s into the move (posture {FL1_NAMES[track.flag]})")
    joints = track.q
    # Joint 0 of the track is the IK of the start pose: tie it to the actual joints.
    joints[0] = q_now
    if track.first_jump is not None:  # a wrist flip (kinematics' MAX_JUMP_DEG rule)
        at = float(times[track.first_jump])
        raise Alarm(PATH_OUT_OF_RANGE, f"{kind} path passes a wrist singularity {at:.3f} s into the move")
    return PlannedMotion(kind, duration, times, joints)


def _current_pose(robot: RV2A, q_now: np.ndarray, frames: FrameSettings) -> np.ndarray:
    T, _ = robot.fk(q_now, tool=np.array(frames.tool), base=np.array(frames.base))
    return T


def plan_linear_move(robot: RV2A, q_now: np.ndarray, target_xyzabc, flag1: int | None,
                     frames: FrameSettings, params: MotionParams) -> PlannedMotion:
    """MVS: straight line in the current posture; a target in another posture is an alarm."""
    posture = int(robot.flag(q_now))
    if flag1 is not None and flag1 != posture:
        raise Alarm(POSTURE_MISMATCH, f"MVS keeps posture {posture} ({FL1_NAMES[posture]}); "
                                      f"the target asks for {flag1} ({FL1_NAMES[flag1]})")
    target = np.asarray(target_xyzabc, dtype=np.float64)
    solutions = robot.ik(target, tool=np.array(frames.tool), base=np.array(frames.base))
    if np.isnan(solutions[posture, 0]):
        raise Alarm(POSITION_OUT_OF_RANGE,
                    f"{_fmt(target)} is out of reach in the current posture {posture} ({FL1_NAMES[posture]})")
    motion = plan_mvs(_current_pose(robot, q_now, frames), target, params, robot=robot)
    return _track(robot, motion, q_now, frames, "MVS")


def plan_arc_move(robot: RV2A, q_now: np.ndarray, kind: str, points, frames: FrameSettings,
                  params: MotionParams) -> PlannedMotion:
    """MVR / MVR2 / MVR3 / MVC through three poses (approach line to P1 first if needed)."""
    try:
        motion = plan_arc(kind.lower(), _current_pose(robot, q_now, frames),
                          *(np.asarray(p, dtype=np.float64) for p in points), params, robot=robot)
    except ValueError as exc:
        raise Alarm(ARC_UNDEFINED, f"{kind}: {exc}") from None
    return _track(robot, motion, q_now, frames, kind)


def _fmt(xyzabc) -> str:
    return "(" + ",".join(f"{v:.2f}" for v in np.asarray(xyzabc, dtype=np.float64)) + ")"
