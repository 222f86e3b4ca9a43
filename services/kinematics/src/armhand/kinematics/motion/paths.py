"""Cartesian tool paths parameterised by s in [0, 1] (proportional to arc length).

Orientation follows keyframes placed at values of s and is interpolated between them by
slerp (rotation about one fixed axis at a constant rate, the short way round).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._kernels import kernels
from ..rotations import matrix_to_quaternion, quaternion_angle, quaternion_to_matrix, slerp

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class OrientationKeys:
    """Rotations (as quaternions) at increasing path parameters, slerped in between."""

    s: FloatArray  # (k,), s[0] = 0, s[-1] = 1
    quaternions: FloatArray  # (k, 4)

    @classmethod
    def from_matrices(cls, s: ArrayLike, rotations: ArrayLike) -> OrientationKeys:
        return cls(np.asarray(s, dtype=np.float64), matrix_to_quaternion(rotations))

    @property
    def angles(self) -> FloatArray:
        """Rotation angle (rad) of each segment between keys."""
        return quaternion_angle(self.quaternions[:-1], self.quaternions[1:])

    def max_rate(self) -> float:
        """Largest d(angle)/ds over the segments, rad per unit s."""
        if len(self.s) == 2:  # one segment (every MVS): the same rule in scalars
            width, angle = float(self.s[1] - self.s[0]), float(self.angles[0])
            return angle / width if width > 0 else (math.inf if angle > 0 else 0.0)
        widths = np.diff(self.s)
        angles = self.angles
        rates = np.where(widths > 0, angles / np.where(widths > 0, widths, 1.0), np.where(angles > 0, np.inf, 0.0))
        return float(np.max(rates)) if rates.size else 0.0

    def at(self, s: ArrayLike) -> FloatArray:
        """Rotation matrices (..., 3, 3) at path parameter(s) s."""
        s = np.clip(np.asarray(s, dtype=np.float64), 0.0, 1.0)
        seg = np.clip(np.searchsorted(self.s, s, side="right") - 1, 0, len(self.s) - 2)
        width = self.s[seg + 1] - self.s[seg]
        local = np.where(width > 0, (s - self.s[seg]) / np.where(width > 0, width, 1.0), 1.0)
        return quaternion_to_matrix(slerp(self.quaternions[seg], self.quaternions[seg + 1], local))


@dataclass(frozen=True)
class LinePath:
    """Straight line between two poses (MVS)."""

    start: FloatArray  # (4, 4)
    end: FloatArray
    orientation: OrientationKeys

    @classmethod
    def between(cls, T0: ArrayLike, T1: ArrayLike) -> LinePath:
        T0, T1 = np.asarray(T0, dtype=np.float64), np.asarray(T1, dtype=np.float64)
        return cls(T0, T1, OrientationKeys.from_matrices([0.0, 1.0], np.stack([T0[:3, :3], T1[:3, :3]])))

    @property
    def length(self) -> float:
        step = self.end[:3, 3] - self.start[:3, 3]
        return math.sqrt(float(step @ step))  # what np.linalg.norm computes, without its dispatch

    def position(self, s: ArrayLike) -> FloatArray:
        s = np.clip(np.asarray(s, dtype=np.float64), 0.0, 1.0)[..., None]
        return self.start[:3, 3] + s * (self.end[:3, 3] - self.start[:3, 3])

    def poses(self, s: ArrayLike) -> FloatArray:
        """Tool poses (..., 4, 4) at path parameter(s) s, in one compiled pass."""
        s = np.asarray(s, dtype=np.float64)
        out = np.empty(s.shape + (4, 4))
        keys = self.orientation.quaternions
        kernels("motion._motion_kernels").line_poses(
            self.start[:3, 3].copy(), self.end[:3, 3].copy(), keys[0], keys[-1], np.ascontiguousarray(s).reshape(-1),
            out.reshape(-1, 4, 4))
        return out


@dataclass(frozen=True)
class ArcPath:
    """Circular arc: ``centre + radius (cos(sweep s) u + sin(sweep s) v)``."""

    centre: FloatArray  # (3,)
    radius: float
    u: FloatArray  # unit vector from the centre to the start point
    v: FloatArray  # unit vector, u x v = the arc's axis
    sweep: float  # rad, signed: positive turns from u towards v
    orientation: OrientationKeys

    @property
    def length(self) -> float:
        return abs(self.sweep) * self.radius

    def position(self, s: ArrayLike) -> FloatArray:
        s = np.clip(np.asarray(s, dtype=np.float64), 0.0, 1.0)[..., None]
        angle = self.sweep * s
        return self.centre + self.radius * (np.cos(angle) * self.u + np.sin(angle) * self.v)


def pose_at(path: LinePath | ArcPath, s: ArrayLike) -> FloatArray:
    """Tool pose(s) (..., 4, 4) at path parameter(s) s."""
    if isinstance(path, LinePath) and len(path.orientation.s) == 2:  # every MVS: the compiled pass
        return path.poses(s)
    s = np.asarray(s, dtype=np.float64)
    T = np.zeros(s.shape + (4, 4))
    T[..., :3, :3] = path.orientation.at(s)
    T[..., :3, 3] = path.position(s)
    T[..., 3, 3] = 1.0
    return T


def circle_through(p1: FloatArray, p2: FloatArray, p3: FloatArray) -> tuple[FloatArray, float, FloatArray]:
    """Centre, radius and unit axis of the circle through three points (axis makes p1->p2->p3
    counter-clockwise). ValueError if the points are (nearly) collinear or coincide."""
    a, b = p1 - p3, p2 - p3
    axb = np.cross(a, b)
    n2 = float(axb @ axb)
    # |a x b|^2 = |a|^2 |b|^2 sin^2: refuse an angle at p3 below ~1e-6 rad.
    if n2 <= 1e-12 * float(a @ a) * float(b @ b):
        raise ValueError("the three arc points are collinear (or coincide): no unique circle")
    centre = p3 + np.cross(float(a @ a) * b - float(b @ b) * a, axb) / (2.0 * n2)
    radius = float(np.linalg.norm(p1 - centre))
    axis = np.cross(p2 - p1, p3 - p1)
    return centre, radius, axis / np.linalg.norm(axis)


def angle_on_circle(point: FloatArray, centre: FloatArray, u: FloatArray, v: FloatArray) -> float:
    """Angle of ``point`` around the circle, in [0, 2 pi), measured from u towards v."""
    d = point - centre
    return math.atan2(float(d @ v), float(d @ u)) % (2.0 * math.pi)
