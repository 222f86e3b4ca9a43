"""The volumes of a cell's safety envelope, in world coordinates (mm).

Each volume answers one question for a batch of points: how far each point is from
entering it (`clearance`, negative inside). A keep-out volume is entered when a body's
clearance drops below the body's radius; the workspace is the one keep-in volume, and
leaving it counts as entering its outside. Where the clearance is concave along a line (a
half-space, the workspace), a segment's least clearance is at one of its ends:
`ends_suffice` says so, and the check then needs no points in between.

`kind` and `params` are the volume as the compiled check reads it (_envelope_kernels)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .volume_kinds import KIND_BOX, KIND_CYLINDER, KIND_HALF_SPACE, KIND_WORKSPACE

FloatArray = NDArray[np.float64]

__all__ = ["Box", "Cylinder", "HalfSpace", "Volume", "Workspace"]


@dataclass(frozen=True)
class HalfSpace:
    """Everything below a plane: `normal · x < offset` is inside (a table: normal +z,
    offset its height)."""

    ends_suffice = True

    name: str
    normal: FloatArray  # unit (3,)
    offset: float

    kind = KIND_HALF_SPACE

    @property
    def params(self) -> FloatArray:
        return np.array([*self.normal, self.offset, 0.0, 0.0])

    def clearance(self, points: FloatArray) -> FloatArray:
        return points @ self.normal - self.offset

    def describe(self) -> str:
        n = self.normal
        if np.allclose(n, (0.0, 0.0, 1.0)):
            return f"below z = {self.offset:g} mm"
        return f"behind the plane n = [{n[0]:.3g}, {n[1]:.3g}, {n[2]:.3g}], n·x = {self.offset:g} mm"


@dataclass(frozen=True)
class Box:
    """An axis-aligned box, `lo <= x <= hi`."""

    ends_suffice = False

    name: str
    lo: FloatArray
    hi: FloatArray

    kind = KIND_BOX

    @property
    def params(self) -> FloatArray:
        return np.concatenate([self.lo, self.hi])

    def clearance(self, points: FloatArray) -> FloatArray:
        below = self.lo - points
        above = points - self.hi
        outside = np.maximum(np.maximum(below, above), 0.0)
        distance = np.sqrt(np.sum(outside * outside, axis=-1))
        # Inside: minus the depth to the nearest face.
        depth = np.min(np.minimum(-below, -above), axis=-1)
        return np.where(distance > 0.0, distance, -np.maximum(depth, 0.0))

    def describe(self) -> str:
        return f"box {_vec(self.lo)}..{_vec(self.hi)} mm"


@dataclass(frozen=True)
class Cylinder:
    """A vertical cylinder: axis through (x, y) = `center`, `radius`, from z = `z_lo` to `z_hi`."""

    ends_suffice = False

    name: str
    center: FloatArray  # (2,)
    radius: float
    z_lo: float
    z_hi: float

    kind = KIND_CYLINDER

    @property
    def params(self) -> FloatArray:
        return np.array([*self.center, self.radius, self.z_lo, self.z_hi, 0.0])

    def clearance(self, points: FloatArray) -> FloatArray:
        radial = np.sqrt(np.sum((points[..., :2] - self.center) ** 2, axis=-1)) - self.radius
        axial = np.maximum(self.z_lo - points[..., 2], points[..., 2] - self.z_hi)
        outside = np.sqrt(np.maximum(radial, 0.0) ** 2 + np.maximum(axial, 0.0) ** 2)
        return np.where((radial > 0.0) | (axial > 0.0), outside, np.maximum(radial, axial))

    def describe(self) -> str:
        return (f"cylinder at x, y = {_vec(self.center)} mm, radius {self.radius:g} mm, "
                f"z {self.z_lo:g}..{self.z_hi:g} mm")


@dataclass(frozen=True)
class Workspace:
    """The box every body must stay inside; its clearance is the distance to its walls."""

    ends_suffice = True

    lo: FloatArray
    hi: FloatArray
    name: str = "workspace"

    kind = KIND_WORKSPACE

    @property
    def params(self) -> FloatArray:
        return np.concatenate([self.lo, self.hi])

    def clearance(self, points: FloatArray) -> FloatArray:
        return np.min(np.minimum(points - self.lo, self.hi - points), axis=-1)

    def describe(self) -> str:
        return f"outside the workspace {_vec(self.lo)}..{_vec(self.hi)} mm"


Volume = HalfSpace | Box | Cylinder | Workspace


def _vec(values: FloatArray) -> str:
    return "[" + ", ".join(f"{v:g}" for v in values) + "]"
