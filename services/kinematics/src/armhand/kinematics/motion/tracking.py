"""Following a Cartesian move in joint space, to see where it leaves the workspace or limits."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._kernels import kernels
from ..arm import default_rv2a

FloatArray = NDArray[np.float64]

# The controller follows a Cartesian path in fine steps: 4 ms keeps successive samples within
# a millimetre at any speed this arm reaches.
GRID_STEP_S = 0.004
# A posture-keeping IK solution that jumps this much between two samples is a wrist flip
# through a singularity (J5 near 0): the arm cannot follow it.
MAX_JUMP_DEG = 30.0


def path_points(duration: float, max_points: int) -> int:
    """How many samples `path_times` takes over a move of `duration` seconds."""
    return min(max_points, max(2, math.ceil(duration / GRID_STEP_S) + 1))


def path_times(duration: float, max_points: int) -> FloatArray:
    """Sample times over a Cartesian move: every GRID_STEP_S, at most `max_points`."""
    return np.linspace(0.0, duration, path_points(duration, max_points))


@dataclass(frozen=True)
class JointTrack:
    """Joints along a sampled Cartesian move.

    ``q`` (n, 6): joints at each sample time, NaN from the first sample the arm cannot
    follow on; ``valid`` (n,) bool; ``flag``: the posture kept throughout (that of
    ``q_start``); ``first_invalid``: index of the first failing sample, or None;
    ``first_jump``: index of the first sample before that which a joint reaches by a step over
    MAX_JUMP_DEG (the first step counted from ``q_start``, not from ``q[0]``), or None.
    """

    t: FloatArray
    q: FloatArray
    valid: NDArray[np.bool_]
    flag: int
    first_invalid: int | None
    first_jump: int | None = None

    @property
    def first_invalid_time(self) -> float | None:
        return None if self.first_invalid is None else float(self.t[self.first_invalid])


def track_joints(motion, t: ArrayLike, q_start: ArrayLike, robot=None, tool=None, base=None) -> JointTrack:
    """Joint vectors following ``motion`` (a CartesianMotion or MotionSequence) at times t.

    The controller keeps the start posture (FL1 of ``q_start``) during a linear or circular
    move, so each sample takes that posture's IK solution; this equals calling
    ``robot.ik_best(pose, q_previous, flag)`` sample by sample: joints whose range exceeds a
    turn (J6) are continued from the previous sample rather than wrapped to [-180, 180].
    A sample with no solution in that posture, or a continued J6 past its limit, ends the
    track: it and every later sample are invalid.
    """
    robot = default_rv2a() if robot is None else robot
    t = np.atleast_1d(np.asarray(t, dtype=np.float64))
    q_start = np.asarray(q_start, dtype=np.float64)
    flag = int(robot.flag(q_start))
    poses = motion.sample(t).reshape(-1, 4, 4)
    solutions = robot.ik(poses, tool=tool, base=base)
    lower, upper = robot.lower, robot.upper
    q = np.empty((len(t), 6))
    first, jump = kernels("motion._motion_kernels").keep_posture(
        np.ascontiguousarray(solutions), flag, np.ascontiguousarray(q_start), (upper - lower) > 360.0, lower, upper,
        MAX_JUMP_DEG, q)
    valid = np.ones(len(t), dtype=bool)
    valid[first:] = False
    n = len(t)
    return JointTrack(t, q, valid, flag, None if first == n else int(first), None if jump == n else int(jump))
