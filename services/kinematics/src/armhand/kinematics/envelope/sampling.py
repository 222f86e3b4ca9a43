"""Sampling a move for the envelope check, and the hand postures to check when the hand's
posture is not known.

A joint path (the straight line of a MOV/MVJ, or the joints an MVS or arc is followed
through) is sampled so that between two neighbouring samples no point of any body moves
more than `step_mm`: then every pose in between lies within `step_mm / 2` of a sampled one,
and checking the samples with that much more margin covers the whole path. How far a
point can move follows from the lever arms: a point turned by joint j moves at most r_j
per radian, r_j bounding its distance from that joint's axis (`lever_arms`).

Checking coarse samples with a large extra margin first is cheap and settles nearly every
move (`Envelope.check_path`); only a path that comes near a volume is sampled finely."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .bodies import BodyModel

FloatArray = NDArray[np.float64]

__all__ = ["doubt_postures", "flexed_posture", "lever_arms", "open_posture", "postures_for", "sample_joint_path"]


def lever_arms(bodies: BodyModel) -> FloatArray:
    """(6,) mm per radian: for each arm joint, a bound on the distance from its axis of any
    point of the links after it and of the hand in any posture."""
    arm, hand = bodies.arm, bodies.hand
    hub = float(np.linalg.norm(hand.handhub[:3, 3]))
    fingers = np.linalg.norm(hand.bases[:, :3, 3], axis=1) + hand.links.sum(axis=1)
    beyond_flange = float(np.linalg.norm(arm.flange[:3, 3])) + hub + float(fingers.max())
    # Frame j+1's origin lies on joint j's axis; each later frame is at most |a| + |d| further.
    steps = np.abs(np.asarray(arm.dh_a)) + np.abs(np.asarray(arm.dh_d))
    return np.array([steps[j + 1:].sum() + beyond_flange for j in range(6)])


def sample_joint_path(q_points: ArrayLike, levers: FloatArray, step_mm: float) -> FloatArray:
    """Poses (N, 6) along the piecewise-linear joint path through `q_points` ((K, 6),
    degrees), spaced so that no body point moves more than `step_mm` between two; the
    first and last points are always samples."""
    q = np.atleast_2d(np.asarray(q_points, dtype=np.float64))
    if q.shape[0] == 1:
        return q
    moved = np.abs(np.diff(q, axis=0)) @ (np.deg2rad(levers))  # (K-1,) bound per segment, mm
    along = np.concatenate(([0.0], np.cumsum(moved)))
    total = float(along[-1])
    if total == 0.0:
        return q[:1]
    count = max(2, math.ceil(total / step_mm) + 1)
    at = np.linspace(0.0, total, count)
    return np.column_stack([np.interp(at, along, q[:, j]) for j in range(6)])


def open_posture() -> FloatArray:
    """Every hand joint at 0 (fingers straight; the thumb points 120 mm out of the palm)."""
    return np.zeros((4, 5))


def flexed_posture(bodies: BodyModel) -> FloatArray:
    """Every flexion joint (q2..q4) at its upper limit, no abduction: the fist as far as the
    fingers curl."""
    flexed = np.array(bodies.hand.upper, dtype=np.float64)
    flexed[0, :] = 0.0
    return flexed


def doubt_postures(bodies: BodyModel) -> FloatArray:
    """(2, 4, 5): the open hand and the fully flexed one, checked when the hand's posture is
    not known (refuse rather than move in doubt)."""
    return np.stack([open_posture(), flexed_posture(bodies)])


def postures_for(J: ArrayLike, bodies: BodyModel) -> FloatArray:
    """(M, 4, 5) postures standing for a known 4x5 posture whose NaN joints are unknown: the
    posture itself when every joint is known, else with the unknown joints open and flexed."""
    J = np.asarray(J, dtype=np.float64)
    unknown = np.isnan(J)
    if not unknown.any():
        return J[None]
    flexed = flexed_posture(bodies)
    return np.stack([np.where(unknown, 0.0, J), np.where(unknown, flexed, J)])
