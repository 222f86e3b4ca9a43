"""Homogeneous transforms and MELFA pose vectors, batched over leading axes.

A MELFA pose vector is ``[X, Y, Z, A, B, C]``: position in mm, then fixed-axis X-Y-Z
angles in degrees, ``T = Trans(X, Y, Z) · Rot_z(C) · Rot_y(B) · Rot_x(A)``.
Every function takes one item or a batch: ``(6,)`` or ``(..., 6)`` vectors, ``(4, 4)`` or
``(..., 4, 4)`` matrices, and returns the matching shape.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._kernels import ready

FloatArray = NDArray[np.float64]

# Below this |cos B| we call it gimbal lock (B = +-90, where only A - C or A + C is
# defined) and report C = 0, putting the whole rotation about the locked axis in A. Doing
# so drops a rotation of at most this many radians, far below the 1e-9 rad anyone checks.
_GIMBAL_LOCK_COS = 1e-14


def wrap_degrees(angles: ArrayLike) -> FloatArray:
    """Reduce angles in degrees to [-180, 180] (180 stays 180, -180 stays -180)."""
    a = np.asarray(angles, dtype=np.float64)
    wrapped = a - 360.0 * np.round(a / 360.0)
    return wrapped


def rot_x(deg: ArrayLike) -> FloatArray:
    """Rotation matrices about x, (..., 3, 3)."""
    return _axis_rotation(deg, 0)


def rot_y(deg: ArrayLike) -> FloatArray:
    """Rotation matrices about y, (..., 3, 3)."""
    return _axis_rotation(deg, 1)


def rot_z(deg: ArrayLike) -> FloatArray:
    """Rotation matrices about z, (..., 3, 3)."""
    return _axis_rotation(deg, 2)


def _axis_rotation(deg: ArrayLike, axis: int) -> FloatArray:
    rad = np.deg2rad(np.asarray(deg, dtype=np.float64))
    c, s = np.cos(rad), np.sin(rad)
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    out = np.zeros(rad.shape + (3, 3))
    out[..., axis, axis] = 1.0
    out[..., i, i] = c
    out[..., j, j] = c
    out[..., i, j] = -s
    out[..., j, i] = s
    return out


def xyzabc_to_matrix(v: ArrayLike) -> FloatArray:
    """MELFA vector(s) ``[X, Y, Z, A, B, C]`` -> homogeneous transform(s) (..., 4, 4)."""
    v = np.asarray(v, dtype=np.float64)
    kernel = ready("_kernel_common", "xyzabc_to_matrix_one") if v.shape == (6,) else None
    if kernel is not None:
        # One pose in a process that has the kernels loaded (a server): the compiled formula
        # the IK kernels use, without numpy's dispatch. Elsewhere (a camera, the monitor, a
        # server still loading) numpy's below, equal within an ulp, rather than numba's import.
        T = np.empty((4, 4))
        kernel(np.array(v), T)  # a fresh C array: the one compiled signature
        return T
    if v.shape[-1:] != (6,):
        raise ValueError(f"a MELFA pose vector has 6 numbers, got shape {v.shape}")
    a, b, c = (np.deg2rad(v[..., k]) for k in (3, 4, 5))
    ca, sa, cb, sb, cc, sc = np.cos(a), np.sin(a), np.cos(b), np.sin(b), np.cos(c), np.sin(c)
    T = np.zeros(v.shape[:-1] + (4, 4))
    T[..., 0, 0] = cc * cb
    T[..., 0, 1] = cc * sb * sa - sc * ca
    T[..., 0, 2] = cc * sb * ca + sc * sa
    T[..., 1, 0] = sc * cb
    T[..., 1, 1] = sc * sb * sa + cc * ca
    T[..., 1, 2] = sc * sb * ca - cc * sa
    T[..., 2, 0] = -sb
    T[..., 2, 1] = cb * sa
    T[..., 2, 2] = cb * ca
    T[..., :3, 3] = v[..., :3]
    T[..., 3, 3] = 1.0
    return T


def matrix_to_xyzabc(T: ArrayLike) -> FloatArray:
    """Homogeneous transform(s) (..., 4, 4) -> MELFA vector(s) (..., 6), angles in [-180, 180].

    B is taken in [-90, 90]. C comes from the first column; A is then solved from the
    rotation with C removed, which stays exact even close to gimbal lock (where A and C
    individually are ill-conditioned but the matrix they make is not). At B = +-90
    (|cos B| below 1e-14) C is set to 0.
    """
    T = np.asarray(T, dtype=np.float64)
    if T.shape[-2:] != (4, 4):
        raise ValueError(f"a homogeneous transform is 4x4, got shape {T.shape}")
    if T.ndim == 2:
        return _matrix_to_xyzabc_one(T)
    r11, r21, r31 = T[..., 0, 0], T[..., 1, 0], T[..., 2, 0]
    r12, r22 = T[..., 0, 1], T[..., 1, 1]
    r13, r23 = T[..., 0, 2], T[..., 1, 2]
    cos_b = np.hypot(r11, r21)
    b = np.arctan2(-r31, cos_b)
    c = np.where(cos_b < _GIMBAL_LOCK_COS, 0.0, np.arctan2(r21, r11))
    cc, sc = np.cos(c), np.sin(c)
    # Rot_z(C)^T · R = Rot_y(B) · Rot_x(A), whose second row is [0, cos A, -sin A].
    a = np.arctan2(sc * r13 - cc * r23, cc * r22 - sc * r12)
    out = np.empty(T.shape[:-2] + (6,))
    out[..., :3] = T[..., :3, 3]
    out[..., 3] = np.rad2deg(a)
    out[..., 4] = np.rad2deg(b)
    out[..., 5] = np.rad2deg(c)
    return out


def _matrix_to_xyzabc_one(T: FloatArray) -> FloatArray:
    """The same formulas on one matrix with scalar math: numpy's per-call overhead
    dominates a single pose (a service answering one query at a time)."""
    (r11, r12, r13, x), (r21, r22, r23, y), (r31, _, _, z) = T[:3].tolist()
    cos_b = math.hypot(r11, r21)
    b = math.atan2(-r31, cos_b)
    c = 0.0 if cos_b < _GIMBAL_LOCK_COS else math.atan2(r21, r11)
    cc, sc = math.cos(c), math.sin(c)
    a = math.atan2(sc * r13 - cc * r23, cc * r22 - sc * r12)
    return np.array([x, y, z, math.degrees(a), math.degrees(b), math.degrees(c)])


def as_transform(pose: ArrayLike, *, what: str = "pose") -> FloatArray:
    """A 4x4 transform or MELFA vector (or a batch of either) -> (..., 4, 4) float64.

    Raises ValueError for any other shape, a non-finite number, or a bottom row that is not
    ``[0, 0, 0, 1]``.
    """
    arr = np.asarray(pose, dtype=np.float64)
    if arr.shape == (4, 4):  # one transform, the common case: checked without broadcasting
        if not (arr[3, 0] == 0.0 and arr[3, 1] == 0.0 and arr[3, 2] == 0.0 and arr[3, 3] == 1.0):
            raise ValueError(f"{what}: the bottom row of a homogeneous transform must be [0, 0, 0, 1]")
        if not np.isfinite(arr).all():
            raise ValueError(f"{what}: contains NaN or infinity")
        return arr
    if arr.shape[-1:] == (6,) and not (arr.ndim >= 2 and arr.shape[-2:] == (4, 4)):
        matrix = xyzabc_to_matrix(arr)
    elif arr.ndim >= 2 and arr.shape[-2:] == (4, 4):
        matrix = arr
        if not np.array_equal(arr[..., 3, :], np.broadcast_to([0.0, 0.0, 0.0, 1.0], arr.shape[:-1])):
            raise ValueError(f"{what}: the bottom row of a homogeneous transform must be [0, 0, 0, 1]")
    else:
        raise ValueError(f"{what}: expected a 4x4 matrix or a MELFA vector [x,y,z,a,b,c], got shape {arr.shape}")
    if not np.all(np.isfinite(matrix)):
        raise ValueError(f"{what}: contains NaN or infinity")
    return matrix


def invert_transform(T: ArrayLike) -> FloatArray:
    """Inverse of rigid transform(s) (..., 4, 4): ``[R^T, -R^T p]``."""
    T = np.asarray(T, dtype=np.float64)
    out = np.zeros_like(T)
    Rt = np.swapaxes(T[..., :3, :3], -1, -2)
    out[..., :3, :3] = Rt
    out[..., :3, 3] = -np.einsum("...ij,...j->...i", Rt, T[..., :3, 3])
    out[..., 3, 3] = 1.0
    return out


def transform_error(T_a: ArrayLike, T_b: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """(position error in mm, rotation error in rad) between transforms, batched.

    The rotation error is the angle of ``R_a^T R_b``, computed from its skew part and trace
    with atan2 so that tiny errors are resolved to ~1e-16 rad (acos of the trace is not).
    """
    T_a = np.asarray(T_a, dtype=np.float64)
    T_b = np.asarray(T_b, dtype=np.float64)
    dp = np.linalg.norm(T_a[..., :3, 3] - T_b[..., :3, 3], axis=-1)
    Rd = np.swapaxes(T_a[..., :3, :3], -1, -2) @ T_b[..., :3, :3]
    skew = np.stack(
        [Rd[..., 2, 1] - Rd[..., 1, 2], Rd[..., 0, 2] - Rd[..., 2, 0], Rd[..., 1, 0] - Rd[..., 0, 1]],
        axis=-1,
    )
    trace = Rd[..., 0, 0] + Rd[..., 1, 1] + Rd[..., 2, 2]
    angle = np.arctan2(0.5 * np.linalg.norm(skew, axis=-1), 0.5 * (trace - 1.0))
    return dp, angle
