"""Smooth joint paths inside the limits, for the recordings the monitor tests make."""

from __future__ import annotations

import numpy as np

from armhand.kinematics import ArmHand

_CELL = ArmHand()


def arm_trajectory(n: int) -> np.ndarray:
    """`n` arm joint vectors (n, 6) along a smooth path inside the limits."""
    s = np.linspace(0.0, 1.0, n)[:, None]
    start, end = np.array([-30.0, 10.0, 80.0, -40.0, 20.0, -90.0]), np.array([40.0, 50.0, 130.0, 50.0, 80.0, 120.0])
    return start + (end - start) * (3 * s**2 - 2 * s**3)


def hand_trajectory(n: int) -> np.ndarray:
    """`n` hand postures (n, 4, 5) from 10 % to 90 % of every joint's range."""
    lo, hi = _CELL.hand.lower, _CELL.hand.upper
    return lo + (hi - lo) * np.linspace(0.1, 0.9, n)[:, None, None]
