"""Trapezoidal velocity profile over a path parameter (the shape of every move's timing)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._kernels import kernels


@dataclass(frozen=True)
class TrapezoidProfile:
    """Travel ``distance`` with cruise speed ``speed``, ramping up in ``t_acc`` and down in ``t_dec``.

    The ramps keep their *rates* (speed / t_acc, speed / t_dec). A move too short to reach
    cruise speed becomes a triangle: same rates, a lower peak, shorter ramps.
    """

    distance: float
    speed: float
    t_acc: float
    t_dec: float

    def __post_init__(self) -> None:
        if self.distance < 0 or self.speed <= 0 or self.t_acc < 0 or self.t_dec < 0:
            raise ValueError("a profile needs distance >= 0, speed > 0 and ramp times >= 0")

    @property
    def peak_speed(self) -> float:
        ramps = self.t_acc + self.t_dec
        if self.distance >= self.speed * ramps / 2.0:
            return self.speed
        # Triangle: distance = peak^2 * (t_acc + t_dec) / (2 speed).
        return math.sqrt(2.0 * self.distance * self.speed / ramps)

    @property
    def ramp_up(self) -> float:
        return self.peak_speed * self.t_acc / self.speed

    @property
    def ramp_down(self) -> float:
        return self.peak_speed * self.t_dec / self.speed

    @property
    def cruise(self) -> float:
        if self.distance < self.speed * (self.t_acc + self.t_dec) / 2.0:
            return 0.0  # a triangle never cruises
        return self.distance / self.speed - (self.t_acc + self.t_dec) / 2.0

    @property
    def duration(self) -> float:
        if self.distance == 0.0:
            return 0.0
        return self.ramp_up + self.cruise + self.ramp_down

    def position(self, t: ArrayLike) -> NDArray[np.float64] | float:
        """Distance travelled at time(s) t (s from the start), clamped to [0, distance]."""
        t_arr = np.asarray(t, dtype=np.float64)
        out = np.empty(t_arr.shape)
        kernels("motion._motion_kernels").trapezoid_positions(
            np.ascontiguousarray(t_arr).reshape(-1), out.reshape(-1), self.distance, self.peak_speed, self.ramp_up,
            self.cruise, self.ramp_down, self.duration)
        return float(out) if out.ndim == 0 else out

    def velocity(self, t: ArrayLike) -> NDArray[np.float64] | float:
        """Speed at time(s) t."""
        t_arr = np.asarray(t, dtype=np.float64)
        if self.distance == 0.0:
            out = np.zeros_like(t_arr)
        else:
            peak, t1, t2, total, t3 = self.peak_speed, self.ramp_up, self.cruise, self.duration, self.ramp_down
            up = peak * t_arr / t1 if t1 > 0 else np.full_like(t_arr, peak)
            down = peak * (total - t_arr) / t3 if t3 > 0 else np.full_like(t_arr, peak)
            out = np.where(t_arr < t1, up, np.where(t_arr < t1 + t2, peak, down))
            out = np.where((t_arr <= 0) | (t_arr >= total), 0.0, out)
        return float(out) if np.ndim(t) == 0 else out
