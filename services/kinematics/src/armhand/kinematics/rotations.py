"""Unit quaternions for orientation interpolation (slerp), batched over leading axes.

Quaternions are ``[w, x, y, z]`` with ``w >= 0`` as returned by ``matrix_to_quaternion``.
The arithmetic is in compiled kernels (_rotation_kernels); these functions shape the
batches for them.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._kernels import kernels

FloatArray = NDArray[np.float64]


def matrix_to_quaternion(R: ArrayLike) -> FloatArray:
    """Rotation matrices (..., 3, 3) (or the rotation part of (..., 4, 4)) -> (..., 4).

    Shepperd's method: the largest of the four squared components is taken from the
    diagonal, so no component is divided by a small number.
    """
    R = np.asarray(R, dtype=np.float64)[..., :3, :3]
    out = np.empty(R.shape[:-2] + (4,))
    kernels("_rotation_kernels").matrices_to_quaternions(np.ascontiguousarray(R).reshape(-1, 3, 3), out.reshape(-1, 4))
    return out


def quaternion_to_matrix(q: ArrayLike) -> FloatArray:
    """Unit quaternions (..., 4) -> rotation matrices (..., 3, 3)."""
    q = np.asarray(q, dtype=np.float64)
    out = np.empty(q.shape[:-1] + (3, 3))
    kernels("_rotation_kernels").quaternions_to_matrices(np.ascontiguousarray(q).reshape(-1, 4), out.reshape(-1, 3, 3))
    return out


def quaternion_angle(q0: ArrayLike, q1: ArrayLike) -> FloatArray:
    """Angle (rad, in [0, pi]) of the shortest rotation taking q0 to q1."""
    q0, q1 = _flat_quaternions(q0, q1)
    lead = q0.shape[:-1]
    out = np.empty(lead)
    kernels("_rotation_kernels").quaternion_angles(q0.reshape(-1, 4), q1.reshape(-1, 4), out.reshape(-1))
    return out[()] if out.ndim == 0 else out


def slerp(q0: ArrayLike, q1: ArrayLike, s: ArrayLike) -> FloatArray:
    """Spherical linear interpolation, the short way round: rotation about one fixed axis at
    a constant rate, ``s`` in [0, 1] (broadcast against the quaternions' leading axes)."""
    s = np.asarray(s, dtype=np.float64)
    q0, q1 = _flat_quaternions(q0, q1, s.shape)
    out = np.empty(q0.shape)
    s = _contiguous(s, q0.shape[:-1])
    kernels("_rotation_kernels").slerps(q0.reshape(-1, 4), q1.reshape(-1, 4), s.reshape(-1), out.reshape(-1, 4))
    return out


def _flat_quaternions(
    q0: ArrayLike, q1: ArrayLike, lead: tuple[int, ...] | None = None
) -> tuple[FloatArray, FloatArray]:
    """Both quaternion arrays broadcast to one shape (..., 4) (with `lead` too), contiguous."""
    q0 = np.asarray(q0, dtype=np.float64)
    q1 = np.asarray(q1, dtype=np.float64)
    shape = q0.shape
    if q1.shape != shape or (lead is not None and lead != shape[:-1]):
        shape = np.broadcast_shapes(q0.shape[:-1], q1.shape[:-1], lead or ()) + (4,)
    return _contiguous(q0, shape), _contiguous(q1, shape)


def _contiguous(array: FloatArray, shape: tuple[int, ...]) -> FloatArray:
    # The common case (already that shape, in C order) skips numpy's broadcasting, which
    # costs more than the kernel on a dozen quaternions.
    if array.shape == shape and array.flags.c_contiguous:
        return array
    return np.ascontiguousarray(np.broadcast_to(array, shape))
