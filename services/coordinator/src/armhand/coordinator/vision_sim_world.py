"""What the simulated camera sees: one object that lies on the table until the hand grasps
it, travels with the palm while held, and drops onto the table where the hand lets go.

A grasp is taken when the hand is closed to at least GRASPED_AT of one of the cell's grasp
shapes (the shapes with a grasp offset) while that shape's grasp point (the object's place
in the palm frame by the cell's grasp offset) lies within GRASP_REACH_MM of the object. The
offset between palm and object is captured then; while held the object is `palm x offset`.
A synchronised grasp closes the fingers while the palm still descends, so the grasp may be
taken a few mm above its end: the table stops the object, the fingers slide down it, and
the offset is taken again there (a held object never goes below its resting height).

The hand lets go when it has opened below RELEASED_BELOW of the shape it grasped with (the
gap between the two thresholds keeps a hand near one of them from grasping and letting go
in turn). The object then drops onto the table: its x, y and yaw are kept, its height is
its resting height on the table (where it lay at first) and it lands flat. Released in the
air it falls.

The simulator models no contact otherwise: fingers close to their shape whether an object
is in them or not, and a hand closing anywhere else grasps nothing."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from armhand.kinematics import invert_transform, matrix_to_xyzabc, xyzabc_to_matrix

__all__ = ["GRASPED_AT", "GRASP_REACH_MM", "RELEASED_BELOW", "Grasp", "SimulatedObject", "closure"]

GRASPED_AT = 0.8
RELEASED_BELOW = 0.5
GRASP_REACH_MM = 5.0
# Rows q2..q4 of a 4x5 hand matrix flex the fingers; q1 spreads them (or turns the thumb).
_FLEXION_ROWS = slice(1, 4)


@dataclass(frozen=True)
class Grasp:
    """A grasp shape (4x5, deg) and the palm's pose relative to the object when grasping
    with it (4x4, the cell's grasp offset)."""

    shape_name: str
    shape: np.ndarray
    palm_in_object: np.ndarray

    @property
    def object_in_palm(self) -> np.ndarray:
        return invert_transform(self.palm_in_object)


def closure(hand_q: np.ndarray, shape: np.ndarray) -> float:
    """How far the hand has closed towards `shape`: the fraction of the shape's finger flexion
    (q2..q4) the hand's joints reach, 0 (straight) to 1 (the shape or beyond). Joints with no
    known position (NaN) count as straight."""
    target = np.clip(np.asarray(shape, dtype=float)[_FLEXION_ROWS], 0.0, None)
    total = float(target.sum())
    if total <= 0.0:
        return 0.0
    reached = np.nan_to_num(np.asarray(hand_q, dtype=float)[_FLEXION_ROWS], nan=0.0)
    return float(np.minimum(np.clip(reached, 0.0, None), target).sum() / total)


class SimulatedObject:
    """`at`: where the object lies at first (x, y, z, yaw; world, mm/deg); `z` is also its
    resting height on the table. `moving_mm`: until first grasped, it circles `at` with that
    radius once every `period_s` (a conveyor, a pushed object)."""

    def __init__(self, at: tuple[float, float, float, float], grasps: list[Grasp], *, moving_mm: float = 0.0,
                 period_s: float = 20.0, t0: float = 0.0) -> None:
        x, y, z, yaw = at
        self.rest_z = z
        self.grasps = grasps
        self.moving_mm = moving_mm
        self.period_s = period_s
        self.t0 = t0
        self._lying = xyzabc_to_matrix(np.array([x, y, z, 0.0, 0.0, yaw]))
        self._touched = False  # once taken, it no longer follows its circle
        self._held: tuple[Grasp, np.ndarray] | None = None  # the grasp and the object in the palm frame
        self._palm: np.ndarray | None = None

    @property
    def held_with(self) -> str | None:
        """The grasp shape holding the object, None while it lies on the table."""
        return None if self._held is None else self._held[0].shape_name

    def pose(self, t: float) -> np.ndarray:
        """The object's pose in the world (4x4) at time `t` (the clock of `t0`)."""
        if self._held is not None and self._palm is not None:
            return self._palm @ self._held[1]
        if self.moving_mm and not self._touched:
            phase = 2 * math.pi * (t - self.t0) / self.period_s
            moved = self._lying.copy()
            moved[0, 3] += self.moving_mm * math.cos(phase)
            moved[1, 3] += self.moving_mm * math.sin(phase)
            return moved
        return self._lying

    def update(self, t: float, palm: np.ndarray | None, hand_q: np.ndarray | None) -> None:
        """Follow the arm and the hand as they are at `t`: `palm` the palm's pose in the world
        (None: unknown), `hand_q` the hand's joints (4x5, None: unknown)."""
        if palm is not None:
            self._palm = palm
        if self._held is not None:
            grasp, in_palm = self._held
            if hand_q is not None and closure(hand_q, grasp.shape) < RELEASED_BELOW:
                self._lying = self._dropped(self.pose(t))
                self._held = None
            elif palm is not None and (palm @ in_palm)[2, 3] < self.rest_z:
                on_table = palm @ in_palm
                on_table[2, 3] = self.rest_z
                self._held = (grasp, invert_transform(palm) @ on_table)
            return
        if palm is None or hand_q is None:
            return
        where = self.pose(t)
        for grasp in self.grasps:
            if closure(hand_q, grasp.shape) < GRASPED_AT:
                continue
            grasp_point = (palm @ grasp.object_in_palm)[:3, 3]
            if np.linalg.norm(grasp_point - where[:3, 3]) <= GRASP_REACH_MM:
                self._held = (grasp, invert_transform(palm) @ where)
                self._touched = True
                return

    def _dropped(self, pose: np.ndarray) -> np.ndarray:
        x, y, _z, _a, _b, yaw = matrix_to_xyzabc(pose)
        return xyzabc_to_matrix(np.array([x, y, self.rest_z, 0.0, 0.0, yaw]))
