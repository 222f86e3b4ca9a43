"""The envelope check: does any body enter any keep-out volume, or leave the workspace,
anywhere along a sampled arm path, with the hand in any of the postures it may have?"""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass
from os import PathLike

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._kernels import kernels
from .bodies import ARM_LINKS, BodyModel
from .sampling import lever_arms, sample_joint_path
from .volumes import Volume, Workspace

FloatArray = NDArray[np.float64]

__all__ = ["COARSE_STEP_MM", "FINE_STEP_MM", "Envelope", "HandSegments", "Violation", "segment_clearance"]



def _compiled():
    """The check's kernel module (loaded on the first check: see armhand.kinematics._kernels)."""
    return kernels("envelope._envelope_kernels")


# Path sampling for check_path: how far a body may move between two samples (mm).
COARSE_STEP_MM = 60.0
FINE_STEP_MM = 6.0


@dataclass(frozen=True)
class HandSegments:
    """The hand's segments in the palm frame for some postures (`Envelope.hand`), with the
    radius, body and posture (-1: an arm link) of every capsule the check looks at."""

    postures: FloatArray  # (M, 4, 5)
    a: FloatArray  # (M*H, 3)
    b: FloatArray
    radius: FloatArray  # (5 + M*H,): the arm's links first
    body: tuple[str, ...]
    posture: NDArray[np.int64]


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

    @functools.cached_property
    def levers(self) -> FloatArray:
        return lever_arms(self.bodies)

    @functools.cached_property
    def _packed(self) -> tuple[NDArray[np.int64], FloatArray]:
        volumes = self.volumes
        kinds = np.array([v.kind for v in volumes], dtype=np.int64)
        params = np.ascontiguousarray(np.array([v.params for v in volumes], dtype=np.float64).reshape(-1, 6))
        return kinds, params

    def hand(self, postures: ArrayLike) -> HandSegments:
        """The hand's segments for `postures` ((M, 4, 5) or (4, 5); NaN joints count as 0),
        ready for `check`: build them once for postures checked on several paths."""
        J = np.nan_to_num(np.asarray(postures, dtype=np.float64))
        J = J[None] if J.ndim == 2 else J
        a, b, body, posture = self.bodies.hand_segments(J)
        names = (*ARM_LINKS, *body)
        radius = np.array([self.bodies.radii[name] for name in names])
        return HandSegments(J, np.ascontiguousarray(a), np.ascontiguousarray(b), radius, names,
                            np.concatenate([np.full(len(ARM_LINKS), -1), posture]))

    def check(self, q_path: ArrayLike, postures: ArrayLike | HandSegments, base: ArrayLike | None = None, *,
              extra_mm: float = 0.0) -> Violation | None:
        """The first violation along q_path ((N, 6) or (6,)) with the hand in any of
        `postures` ((M, 4, 5) or (4, 5); NaN joints count as 0; or `hand(postures)`), the
        arm's BASE `base` (4x4, default identity), keeping `extra_mm` more than the margin;
        None if the whole path is clear."""
        q = np.ascontiguousarray(np.atleast_2d(np.asarray(q_path, dtype=np.float64)))
        hand = postures if isinstance(postures, HandSegments) else self.hand(postures)
        W0 = np.eye(4) if base is None else np.ascontiguousarray(base, dtype=np.float64)
        reach = hand.radius + (self.margin_mm + extra_mm)
        kinds, params = self._packed
        found = np.zeros(3)
        bodies = self.bodies
        first = _compiled().first_violation(q, bodies.dh_rows, W0, bodies.flange_palm, bodies.flange, hand.a, hand.b,
                                         hand.radius, reach, kinds, params, found)
        if first < 0:
            return None
        column, volume = int(found[0]), self.volumes[int(found[1])]
        ends_a, ends_b = np.empty((len(hand.radius), 3)), np.empty((len(hand.radius), 3))
        _compiled().segment_ends(q[first], bodies.dh_rows, W0, bodies.flange_palm, bodies.flange, hand.a, hand.b,
                              ends_a, ends_b)
        a, b = ends_a[column], ends_b[column]
        point = a if volume.clearance(a) <= volume.clearance(b) else b
        posture = int(hand.posture[column])
        return Violation(volume.name, volume.describe(), hand.body[column], first, q.shape[0],
                         (float(point[0]), float(point[1]), float(point[2])), float(found[2]),
                         None if posture < 0 else posture)

    def warm(self) -> None:
        """Load (on a cold cache: compile) the check's kernels now rather than on first use,
        the refusal's too."""
        hand = self.hand(np.zeros((4, 5)))
        q = np.array([[0.0, 0.0, 90.0, 0.0, 0.0, 0.0]])
        self.check(q, hand)
        ends = np.empty((len(hand.radius), 3))
        bodies = self.bodies
        _compiled().segment_ends(q[0], bodies.dh_rows, np.eye(4), bodies.flange_palm, bodies.flange, hand.a, hand.b,
                              ends, ends.copy())

    def check_path(self, q_points: ArrayLike, postures: ArrayLike | HandSegments,
                   base: ArrayLike | None = None) -> Violation | None:
        """The first violation anywhere along the piecewise-linear joint path through
        `q_points` ((K, 6): a joint move's two ends, or the joints a Cartesian path is
        followed through), not only at its points: sampled so that no body moves more than
        FINE_STEP_MM between samples, which are checked with half that more margin.

        A coarse pass first (COARSE_STEP_MM apart, with half of both steps more margin)
        settles a path that stays well clear. Any pose the fine pass refuses lies within half
        a coarse step of a coarse sample that the coarse pass refuses too, so the fine pass
        starts one coarse sample before the first one refused. The violation's pose index
        counts fine samples along the whole path."""
        q = np.atleast_2d(np.asarray(q_points, dtype=np.float64))
        hand = postures if isinstance(postures, HandSegments) else self.hand(postures)
        coarse = sample_joint_path(q, self.levers, COARSE_STEP_MM)
        rough = self.check(coarse, hand, base, extra_mm=0.5 * (COARSE_STEP_MM + FINE_STEP_MM))
        if rough is None:
            return None
        fine = sample_joint_path(q, self.levers, FINE_STEP_MM)
        skip = 0 if len(coarse) <= 1 else (max(rough.pose_index - 1, 0) * (len(fine) - 1)) // (len(coarse) - 1)
        violation = self.check(fine[skip:], hand, base, extra_mm=0.5 * FINE_STEP_MM)
        if violation is None:
            return None
        return dataclasses.replace(violation, pose_index=violation.pose_index + skip, poses=len(fine))


def segment_clearance(volume: Volume, a: ArrayLike, b: ArrayLike, radius: ArrayLike, reach: ArrayLike) -> FloatArray:
    """A lower bound of each segment's least clearance from `volume` (segments a, b of any
    shape (..., 3), radius and reach broadcast to (...)), as the check computes it: exact
    where the volume's clearance is concave along the segment, else from samples every half
    radius, refined only where the crude bound is within `reach`."""
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    shape = a.shape[:-1]
    flat_a, flat_b = np.ascontiguousarray(a.reshape(-1, 3)), np.ascontiguousarray(b.reshape(-1, 3))
    r = np.ascontiguousarray(np.broadcast_to(radius, shape).reshape(-1), dtype=np.float64)
    reach_flat = np.ascontiguousarray(np.broadcast_to(reach, shape).reshape(-1), dtype=np.float64)
    out = np.empty(flat_a.shape[0])
    _compiled().segment_clearances(volume.kind, np.ascontiguousarray(volume.params), flat_a, flat_b, r, reach_flat, out)
    return out.reshape(shape)
