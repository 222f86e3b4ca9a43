"""The envelope check: does any body enter any keep-out volume, or leave the workspace,
anywhere along a sampled arm path, with the hand in any of the postures it may have?"""

from __future__ import annotations

from dataclasses import dataclass
from os import PathLike

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .bodies import BodyModel
from .volumes import Volume, Workspace

FloatArray = NDArray[np.float64]

__all__ = ["Envelope", "Violation"]


@dataclass(frozen=True)
class Violation:
    """Where the first pose of a path that breaks the envelope breaks it."""

    volume: str
    volume_description: str
    body: str
    pose_index: int
    poses: int
    point: tuple[float, float, float]
    depth_mm: float  # how far the body's surface is inside (or beyond the margin)
    posture: int | None  # which hand posture, None for an arm link

    @property
    def fraction(self) -> float:
        return 0.0 if self.poses <= 1 else self.pose_index / (self.poses - 1)

    def message(self, what: str = "the move") -> str:
        where = "at its target" if self.poses <= 1 else f"at {100 * self.fraction:.0f} % of its path"
        x, y, z = self.point
        return (f"{what} would bring the {self.body} into {self.volume!r} ({self.volume_description}) {where}, "
                f"at [{x:.0f}, {y:.0f}, {z:.0f}] mm ({self.depth_mm:.0f} mm too close)")


class Envelope:
    """Keep-out volumes and the workspace of a cell, and the bodies checked against them.

    `margin_mm` is kept between every body and every volume, on top of the bodies' radii."""

    def __init__(self, keep_out: tuple[Volume, ...], workspace: Workspace | None, bodies: BodyModel,
                 margin_mm: float = 0.0, source: str = "") -> None:
        self.keep_out = keep_out
        self.workspace = workspace
        self.bodies = bodies
        self.margin_mm = float(margin_mm)
        self.source = source

    @property
    def volumes(self) -> tuple[Volume, ...]:
        return self.keep_out + (() if self.workspace is None else (self.workspace,))

    @classmethod
    def from_file(cls, path: str | PathLike[str] | None = None) -> Envelope:
        from .description import read_envelope

        return read_envelope(path)

    def check(self, q_path: ArrayLike, postures: ArrayLike, base: ArrayLike | None = None) -> Violation | None:
        """The first violation along q_path ((N, 6) or (6,)) with the hand in any of
        `postures` ((M, 4, 5) or (4, 5); NaN joints count as 0), the arm's BASE `base`
        (4x4, default identity); None if the whole path is clear."""
        q = np.atleast_2d(np.asarray(q_path, dtype=np.float64))
        J = np.nan_to_num(np.asarray(postures, dtype=np.float64))
        J = J[None] if J.ndim == 2 else J
        W0 = np.eye(4) if base is None else np.asarray(base, dtype=np.float64)
        capsules = self.bodies.capsules(q, J, W0)
        reach = capsules.radius + self.margin_mm
        n = q.shape[0]
        first, found = n, None
        for volume in self.volumes:
            shortfall = reach - _segment_clearance(volume, capsules.a, capsules.b, capsules.radius, reach)
            hit = shortfall > 0.0  # (N, S)
            rows = np.flatnonzero(hit.any(axis=1))
            if rows.size == 0 or rows[0] >= first:
                continue
            pose = int(rows[0])
            column = int(np.argmax(np.where(hit[pose], shortfall[pose], -np.inf)))
            first, found = pose, (volume, column, float(shortfall[pose, column]))
        if found is None:
            return None
        volume, column, depth = found
        a, b = capsules.a[first, column], capsules.b[first, column]
        point = a if volume.clearance(a) <= volume.clearance(b) else b
        posture = int(capsules.posture[column])
        return Violation(volume.name, volume.describe(), capsules.body[column], first, n,
                         (float(point[0]), float(point[1]), float(point[2])), depth, None if posture < 0 else posture)


# A capsule near a box or cylinder is sampled at most this finely along its axis.
_MAX_SAMPLES = 128


def _segment_clearance(volume: Volume, a: FloatArray, b: FloatArray, radius: FloatArray,
                       reach: FloatArray) -> FloatArray:
    """A lower bound of each segment's least clearance (N, S): exact where the volume's
    clearance is concave along the segment; elsewhere from samples every half radius (the
    clearance changes by at most the distance moved, so half the spacing is subtracted)."""
    if volume.ends_suffice:
        return np.minimum(volume.clearance(a), volume.clearance(b))
    half = 0.5 * np.linalg.norm(b - a, axis=-1)
    bound = volume.clearance(0.5 * (a + b)) - half  # no point of the segment is nearer than this
    near = np.nonzero(bound < reach)
    if near[0].size == 0:
        return bound
    sa, sb = a[near], b[near]
    r = np.broadcast_to(radius, bound.shape)[near]
    length = 2.0 * half[near]
    count = int(min(_MAX_SAMPLES, max(2, int(np.ceil(np.max(length / (0.5 * r)))) + 1)))
    t = np.linspace(0.0, 1.0, count)
    samples = sa[:, None, :] + t[None, :, None] * (sb - sa)[:, None, :]
    fine = np.min(volume.clearance(samples), axis=1) - 0.5 * length / (count - 1)
    refined = bound.copy()
    refined[near] = np.maximum(bound[near], fine)
    return refined
