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
from .warm import load_in_background, wait_for_kernels, warmup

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
    "load_in_background",
    "matrix_to_xyzabc",
    "plan",
    "plan_arc",
    "plan_mov",
    "plan_mvs",
    "track_joints",
    "transform_error",
    "wait_for_kernels",
    "warmup",
    "wrap_degrees",
    "xyzabc_to_matrix",
]
