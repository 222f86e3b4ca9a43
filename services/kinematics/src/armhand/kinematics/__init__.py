"""armhand.kinematics: closed-form RV-2A and TALOS kinematics and the CR1 motion-time model.

Pure math (the only I/O is reading the robot-description TOML files); no Zenoh here: the
kinematics service is its own distribution (armhand-kinservice), serving the answers of
`armhand.kinematics.queries`. Public units: mm and degrees, arm angles are the controller's
q (the DH model's ``theta = q + [0, -90, -90, 0, 0, 180]``).

    from armhand.kinematics import RV2A, Talos, ArmHand, xyzabc_to_matrix, matrix_to_xyzabc
    arm = RV2A()
    T, flag = arm.fk([0, 0, 90, 0, 0, 0])
    solutions = arm.ik(T)            # (8, 6), row = FL1, NaN rows where unreachable
"""

# Before any kernel module: numba decides where its cache goes when a kernel is decorated, and
# raises if it finds nowhere (a home-less service user, a read-only install).
from ._numba_cache import ensure_cache_dir

ensure_cache_dir()

from .arm import RV2A, default_rv2a
from .arm_description import ArmDescription
from .arm_hand import ArmHand
from .errors import OutOfRangeError, UnreachableError
from .hand import Talos
from .hand_description import HandDescription
from .motion import (
    CartesianMotion,
    JointMotion,
    JointTrack,
    MotionParams,
    MotionSequence,
    TrapezoidProfile,
    duration,
    plan,
    plan_arc,
    plan_mov,
    plan_mvs,
    track_joints,
)
from .transforms import (
    as_transform,
    invert_transform,
    matrix_to_xyzabc,
    transform_error,
    wrap_degrees,
    xyzabc_to_matrix,
)

FL1_NAMES = ("LBF", "LBN", "LAF", "LAN", "RBF", "RBN", "RAF", "RAN")

__all__ = [
    "FL1_NAMES",
    "RV2A",
    "ArmDescription",
    "ArmHand",
    "CartesianMotion",
    "HandDescription",
    "JointMotion",
    "JointTrack",
    "MotionParams",
    "MotionSequence",
    "OutOfRangeError",
    "Talos",
    "TrapezoidProfile",
    "UnreachableError",
    "as_transform",
    "default_rv2a",
    "duration",
    "invert_transform",
    "matrix_to_xyzabc",
    "plan",
    "plan_arc",
    "plan_mov",
    "plan_mvs",
    "track_joints",
    "transform_error",
    "warmup",
    "wrap_degrees",
    "xyzabc_to_matrix",
]


def warmup() -> None:
    """Load (on a cold cache: compile) every compiled kernel now rather than on first use.

    A service calls this at start-up so that its first request is not the slow one.
    """
    import numpy as np

    from .rotations import matrix_to_quaternion, quaternion_to_matrix, slerp

    arm = default_rv2a()
    q = np.array([0.0, 0.0, 90.0, 0.0, 30.0, 0.0])
    T, _ = arm.fk(q)  # single-pose path
    arm.fk(np.tile(q, (2, 1)))  # serial batch
    arm.fk(np.tile(q, (300, 1)))  # parallel batch
    arm.ik(T)
    arm.ik(matrix_to_xyzabc(T))
    arm.ik(np.stack([T] * 2))
    arm.ik(np.stack([T] * 300))
    arm.ik(np.stack([matrix_to_xyzabc(T)] * 2))
    arm.ik_best(T, q)
    arm.ik_best(np.stack([T] * 2), q)
    # The quaternion kernels, through the path check every MVS and arc gets.
    T_end = T.copy()
    T_end[0, 3] += 10.0
    motion = plan_mvs(T, T_end)
    track_joints(motion, np.linspace(0.0, motion.duration, 3), q)
    keys = matrix_to_quaternion(np.stack([T, T_end]))
    quaternion_to_matrix(slerp(keys[0], keys[1], np.linspace(0.0, 1.0, 3)))  # the arcs' orientation
