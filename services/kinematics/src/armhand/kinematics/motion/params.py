"""The controller's speed settings for one move (SPD, OVRD, JOVRD, ACCEL)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

# ACCEL 100 % means 0.2 s from standstill to full speed (t = 0.2 s * 100 / ACCEL).
_ACCEL_TIME_AT_100 = 0.2


@dataclass(frozen=True)
class MotionParams:
    """Speed parameters, with the controller's power-up values as defaults.

    - ``spd``: linear tool speed for Cartesian moves, mm/s (default 3500, the RV-2A's maximum;
      a value above the arm's ``max_spd`` is capped at it).
    - ``ovrd``: override, % of everything (1..100).
    - ``jovrd``: joint override, % of each joint's maximum speed in joint moves (1..100).
    - ``acc`` / ``dec``: ACCEL percentages (1..400); the time to reach / leave full speed is
      ``ramp * 100 / value``, ramp = the arm's (``MotionTiming``; nominally 0.2 s).
    - ``rot_spd``: *model assumption*, not a controller setting: the fastest the tool's
      orientation turns in a Cartesian move, deg/s before OVRD (default 180). The manual does
      not say how a move that is mostly rotation is timed; this keeps it finite.
    """

    spd: float = 3500.0
    ovrd: float = 100.0
    jovrd: float = 100.0
    acc: float = 100.0
    dec: float = 100.0
    rot_spd: float = 180.0

    def __post_init__(self) -> None:
        for name, lo, hi in (("ovrd", 1, 100), ("jovrd", 1, 100), ("acc", 1, 400), ("dec", 1, 400)):
            value = getattr(self, name)
            if not lo <= value <= hi:
                raise ValueError(f"{name} must be in {lo}..{hi}, got {value}")
        if not self.spd > 0 or not np.isfinite(self.spd):
            raise ValueError(f"spd must be a positive number of mm/s, got {self.spd}")
        if not self.rot_spd > 0 or not np.isfinite(self.rot_spd):
            raise ValueError(f"rot_spd must be a positive number of deg/s, got {self.rot_spd}")

    @property
    def t_acc(self) -> float:
        """Seconds from standstill to full speed at the nominal ramp (0.2 s at ACCEL 100); the
        motion model takes the arm's own from its timing (``MotionTiming.ramp_times``)."""
        return _ACCEL_TIME_AT_100 * 100.0 / self.acc

    @property
    def t_dec(self) -> float:
        """Seconds from full speed to standstill at the nominal ramp (see ``t_acc``)."""
        return _ACCEL_TIME_AT_100 * 100.0 / self.dec

    def linear_speed(self, max_spd: float | None = None) -> float:
        """Cruise tool speed of a Cartesian move, mm/s: min(SPD, max) x OVRD%."""
        spd = self.spd if max_spd is None else min(self.spd, max_spd)
        return spd * self.ovrd / 100.0

    def rotation_speed(self) -> float:
        """Cruise orientation speed of a Cartesian move, deg/s: rot_spd x OVRD%."""
        return self.rot_spd * self.ovrd / 100.0

    def joint_speeds(self, max_speed: ArrayLike) -> NDArray[np.float64]:
        """Per-joint speed limits of a joint move, deg/s: max x JOVRD% x OVRD% (the motion
        model uses ``MotionTiming.joint_speeds``, the same rule on the arm's top speeds)."""
        return np.asarray(max_speed, dtype=np.float64) * (self.jovrd / 100.0) * (self.ovrd / 100.0)


# The controller's power-up settings, shared as the default of every planning function.
DEFAULT_PARAMS = MotionParams()
