"""MOV / MVJ: joint-interpolated moves."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..arm import default_rv2a
from .params import DEFAULT_PARAMS, MotionParams
from .profile import TrapezoidProfile
from .timing import MotionTiming, timing_of

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class JointMotion:
    """A joint move from ``q_from`` to ``q_to``: every joint follows the same normalised
    trapezoid ``s(t)`` in [0, 1], so all start and stop together; the profile's cruise speed
    is that of the slowest joint (largest |dq| / allowed speed). After the profile the arm
    holds the target for ``settle_s`` before the controller reports the move over."""

    q_from: FloatArray
    q_to: FloatArray
    profile: TrapezoidProfile  # over s in [0, 1]
    settle_s: float = 0.0

    @property
    def duration(self) -> float:
        """Seconds the controller reports the move running: the profile, then the settling."""
        return self.profile.duration + self.settle_s

    @property
    def kind(self) -> str:
        return "joint"

    def sample(self, t: ArrayLike) -> FloatArray:
        """Joint vector(s) at time(s) t (s): scalar t -> (6,), t of shape (n,) -> (n, 6)."""
        s = np.asarray(self.profile.position(t))
        return self.q_from + s[..., None] * (self.q_to - self.q_from)

    def joint_velocity(self, t: ArrayLike) -> FloatArray:
        """Joint speeds (deg/s) at time(s) t."""
        v = np.asarray(self.profile.velocity(t))
        return v[..., None] * (self.q_to - self.q_from)


def plan_mov(q_from: ArrayLike, q_to: ArrayLike, params: MotionParams = DEFAULT_PARAMS, robot=None) -> JointMotion:
    """Joint-interpolated move between joint vectors (degrees).

    ``robot`` (an RV2A; default the packaged RV-2A) gives the timing (``timing_of``): each
    joint may go at its top speed x JOVRD% x OVRD%, and the slowest joint sets the time.
    """
    robot = default_rv2a() if robot is None else robot
    q_from = np.array(q_from, dtype=np.float64)
    q_to = np.array(q_to, dtype=np.float64)
    if q_from.shape != (6,) or q_to.shape != (6,):
        raise ValueError("plan_mov needs two joint vectors of 6 angles")
    if not (np.isfinite(q_from).all() and np.isfinite(q_to).all()):
        raise ValueError("joint vectors must be finite")
    profile, settle = joint_profile(q_from, q_to, params, timing_of(robot))
    q_from.setflags(write=False)
    q_to.setflags(write=False)
    return JointMotion(q_from, q_to, profile, settle)


def joint_profile(q_from: FloatArray, q_to: FloatArray, params: MotionParams,
                  timing: MotionTiming) -> tuple[TrapezoidProfile, float]:
    """The normalised profile (distance 1) of a joint move and its settling time."""
    t_acc, t_dec = timing.ramp_times(params)
    slowest_time = float((np.abs(q_to - q_from) / timing.joint_speeds(params)).max())
    # Normalised path: distance 1 covered at cruise speed 1 / slowest_time.
    if slowest_time == 0.0:  # nothing to do: over at once, no settling
        return TrapezoidProfile(0.0, 1.0, t_acc, t_dec), 0.0
    return TrapezoidProfile(1.0, 1.0 / slowest_time, t_acc, t_dec), timing.settle_s
