"""Unit quaternions for orientation interpolation (slerp), batched over leading axes.

Quaternions are ``[w, x, y, z]`` with ``w >= 0`` as returned by ``matrix_to_quaternion``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]


def matrix_to_quaternion(R: ArrayLike) -> FloatArray:
    """Rotation matrices (..., 3, 3) (or the rotation part of (..., 4, 4)) -> (..., 4).

    Shepperd's method: the largest of the four squared components is taken from the
    diagonal, so no component is divided by a small number.
    """
    R = np.asarray(R, dtype=np.float64)[..., :3, :3]
    m00, m11, m22 = R[..., 0, 0], R[..., 1, 1], R[..., 2, 2]
    squares = np.stack(
        [1 + m00 + m11 + m22, 1 + m00 - m11 - m22, 1 - m00 + m11 - m22, 1 - m00 - m11 + m22], axis=-1
    )
    pick = np.argmax(squares, axis=-1)
    big = 0.5 * np.sqrt(np.take_along_axis(squares, pick[..., None], axis=-1)[..., 0])
    inv = 0.25 / big
    d21, d02, d10 = R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]
    s21, s02, s10 = R[..., 2, 1] + R[..., 1, 2], R[..., 0, 2] + R[..., 2, 0], R[..., 1, 0] + R[..., 0, 1]
    candidates = np.stack(
        [
            np.stack([big, d21 * inv, d02 * inv, d10 * inv], axis=-1),
            np.stack([d21 * inv, big, s10 * inv, s02 * inv], axis=-1),
            np.stack([d02 * inv, s10 * inv, big, s21 * inv], axis=-1),
            np.stack([d10 * inv, s02 * inv, s21 * inv, big], axis=-1),
        ],
        axis=-2,
    )
    q = np.take_along_axis(candidates, pick[..., None, None], axis=-2)[..., 0, :]
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    return np.where(q[..., :1] < 0.0, -q, q)


def quaternion_to_matrix(q: ArrayLike) -> FloatArray:
    """Unit quaternions (..., 4) -> rotation matrices (..., 3, 3)."""
    q = np.asarray(q, dtype=np.float64)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    R = np.empty(q.shape[:-1] + (3, 3))
    R[..., 0, 0] = 1 - 2 * (y * y + z * z)
    R[..., 0, 1] = 2 * (x * y - w * z)
    R[..., 0, 2] = 2 * (x * z + w * y)
    R[..., 1, 0] = 2 * (x * y + w * z)
    R[..., 1, 1] = 1 - 2 * (x * x + z * z)
    R[..., 1, 2] = 2 * (y * z - w * x)
    R[..., 2, 0] = 2 * (x * z - w * y)
    R[..., 2, 1] = 2 * (y * z + w * x)
    R[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return R


def quaternion_angle(q0: ArrayLike, q1: ArrayLike) -> FloatArray:
    """Angle (rad, in [0, pi]) of the shortest rotation taking q0 to q1."""
    q0 = np.asarray(q0, dtype=np.float64)
    q1 = np.asarray(q1, dtype=np.float64)
    q0 = np.where(np.sum(q0 * q1, axis=-1, keepdims=True) < 0.0, -q0, q0)
    # The quaternions are 2*beta apart on the unit sphere with beta = angle / 4; from the
    # chord lengths, 4*atan2(|q1 - q0|, |q1 + q0|) stays accurate for tiny angles (acos does not).
    return 4.0 * np.arctan2(np.linalg.norm(q1 - q0, axis=-1), np.linalg.norm(q1 + q0, axis=-1))


def slerp(q0: ArrayLike, q1: ArrayLike, s: ArrayLike) -> FloatArray:
    """Spherical linear interpolation, the short way round: rotation about one fixed axis at
    a constant rate, ``s`` in [0, 1] (broadcast against the quaternions' leading axes)."""
    q0 = np.asarray(q0, dtype=np.float64)
    q1 = np.asarray(q1, dtype=np.float64)
    s = np.asarray(s, dtype=np.float64)[..., None]
    dot = np.sum(q0 * q1, axis=-1, keepdims=True)
    q1 = np.where(dot < 0.0, -q1, q1)
    dot = np.abs(dot)
    half_angle = np.arccos(np.clip(dot, -1.0, 1.0))
    sin_half = np.sin(half_angle)
    small = sin_half < 1e-9
    safe = np.where(small, 1.0, sin_half)
    w0 = np.where(small, 1.0 - s, np.sin((1.0 - s) * half_angle) / safe)
    w1 = np.where(small, s, np.sin(s * half_angle) / safe)
    q = w0 * q0 + w1 * q1
    return q / np.linalg.norm(q, axis=-1, keepdims=True)
