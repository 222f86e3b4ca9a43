"""Rotations and units shared by the URDF export and the Rerun logging.

armhand speaks millimetres and degrees; URDF and the Rerun scene speak metres and radians
(so a ROS tool reads the URDF as it is and the viewer's grid is in metres). Quaternions are
``[x, y, z, w]``, the order Rerun takes. Functions take one item or a batch (leading axes).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from armhand.kinematics import matrix_to_xyzabc

FloatArray = NDArray[np.float64]

METRES_PER_MM = 1e-3


def rotation_to_quaternion(R: ArrayLike) -> FloatArray:
    """Rotation matrices (..., 3, 3) -> unit quaternions (..., 4) as [x, y, z, w], w >= 0.

    Shepperd's method: each rotation uses the branch whose divisor is largest, so the result
    keeps full precision for every rotation (the plain trace formula loses it near 180 deg)."""
    R = np.asarray(R, dtype=np.float64)
    m = [[R[..., i, j] for j in range(3)] for i in range(3)]
    traces = np.stack([1.0 + m[0][0] + m[1][1] + m[2][2], 1.0 + m[0][0] - m[1][1] - m[2][2],
                       1.0 - m[0][0] + m[1][1] - m[2][2], 1.0 - m[0][0] - m[1][1] + m[2][2]], axis=-1)
    s = 2.0 * np.sqrt(np.maximum(traces, 1e-12))  # 4 * the chosen component
    d21, d02, d10 = m[2][1] - m[1][2], m[0][2] - m[2][0], m[1][0] - m[0][1]
    s01, s02, s12 = m[0][1] + m[1][0], m[0][2] + m[2][0], m[1][2] + m[2][1]
    branches = np.stack([
        np.stack([d21 / s[..., 0], d02 / s[..., 0], d10 / s[..., 0], s[..., 0] / 4.0], axis=-1),
        np.stack([s[..., 1] / 4.0, s01 / s[..., 1], s02 / s[..., 1], d21 / s[..., 1]], axis=-1),
        np.stack([s01 / s[..., 2], s[..., 2] / 4.0, s12 / s[..., 2], d02 / s[..., 2]], axis=-1),
        np.stack([s02 / s[..., 3], s12 / s[..., 3], s[..., 3] / 4.0, d10 / s[..., 3]], axis=-1),
    ], axis=-2)  # fmt: skip
    best = np.argmax(traces, axis=-1)[..., None, None]
    q = np.take_along_axis(branches, best, axis=-2)[..., 0, :]
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    return np.where(q[..., 3:4] < 0.0, -q, q)


def quaternion_multiply(a: ArrayLike, b: ArrayLike) -> FloatArray:
    """Hamilton product a ⊗ b of [x, y, z, w] quaternions (rotation b first, then a), batched."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    ax, ay, az, aw = (a[..., k] for k in range(4))
    bx, by, bz, bw = (b[..., k] for k in range(4))
    return np.stack(
        [
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz,
        ],
        axis=-1,
    )


def z_rotation_quaternion(angle_rad: ArrayLike) -> FloatArray:
    """Quaternions of rotations about z by the given angles (radians), batched."""
    half = 0.5 * np.asarray(angle_rad, dtype=np.float64)
    zeros = np.zeros_like(half)
    return np.stack([zeros, zeros, np.sin(half), np.cos(half)], axis=-1)


def rotation_to_rpy(R: ArrayLike) -> FloatArray:
    """URDF roll-pitch-yaw (radians) of a rotation: R = Rz(yaw) · Ry(pitch) · Rx(roll).

    That is the MELFA A, B, C convention (fixed X-Y-Z), so the kinematics' conversion, which
    stays exact near gimbal lock, does the work."""
    R = np.asarray(R, dtype=np.float64)
    T = np.zeros(R.shape[:-2] + (4, 4))
    T[..., :3, :3] = R
    T[..., 3, 3] = 1.0
    return np.deg2rad(matrix_to_xyzabc(T)[..., 3:6])


def rotation_aligning_z(direction: ArrayLike) -> FloatArray:
    """A rotation whose z axis points along `direction` (URDF cylinders lie along their z)."""
    z = np.asarray(direction, dtype=np.float64)
    z = z / np.linalg.norm(z)
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return np.stack([x, y, z], axis=-1)


def transform(rotation: ArrayLike | None = None, translation: ArrayLike | None = None) -> FloatArray:
    """A 4x4 homogeneous transform from a 3x3 rotation and a translation (either may be omitted)."""
    T = np.eye(4)
    if rotation is not None:
        T[:3, :3] = rotation
    if translation is not None:
        T[:3, 3] = translation
    return T


def rot_x(deg: float) -> FloatArray:
    c, s = np.cos(np.deg2rad(deg)), np.sin(np.deg2rad(deg))
    return transform(np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]]))


def rot_z(deg: float) -> FloatArray:
    c, s = np.cos(np.deg2rad(deg)), np.sin(np.deg2rad(deg))
    return transform(np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]))


def trans(x: float = 0.0, y: float = 0.0, z: float = 0.0) -> FloatArray:
    return transform(translation=[x, y, z])
