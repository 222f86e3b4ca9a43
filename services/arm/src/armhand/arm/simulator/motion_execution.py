"""A planned motion running against the clock, and STOP as a deceleration along its path.

STOP does not cut the motion at once: the simulated arm keeps to the planned path and
slows its progress along it from the current rate to zero over the deceleration time of
ACCEL (0.2 s at 100 %), as a servo-controlled arm does. If the move would end sooner
anyway, it simply ends.
"""

from __future__ import annotations

import math

import numpy as np

from armhand.arm.simulator.motion_planning import PlannedMotion

__all__ = ["RunningMotion"]


class RunningMotion:
    def __init__(self, plan: PlannedMotion, started_at: float, decel_time_s: float) -> None:
        self.plan = plan
        self.started_at = started_at
        self.decel_time_s = max(decel_time_s, 1e-6)
        self.stop_requested_at: float | None = None

    def progress(self, now: float) -> float:
        """Time along the plan (tau) reached at `now`, warped by a STOP in progress."""
        elapsed = max(0.0, now - self.started_at)
        if self.stop_requested_at is None:
            return min(elapsed, self.plan.duration)
        stop_elapsed = self.stop_requested_at - self.started_at
        braking = min(max(0.0, now - self.stop_requested_at), self.decel_time_s)
        # d(tau)/dt falls linearly from 1 to 0 over the deceleration time.
        tau = stop_elapsed + braking - braking * braking / (2.0 * self.decel_time_s)
        return min(tau, self.plan.duration)

    def end_time(self) -> float:
        """When the arm comes to rest (the clock time)."""
        if self.stop_requested_at is None:
            return self.started_at + self.plan.duration
        d = self.decel_time_s
        remaining = self.plan.duration - (self.stop_requested_at - self.started_at)
        if remaining >= d / 2.0:  # braking (which covers d/2 of plan time) ends before the plan
            return self.stop_requested_at + d
        # The plan ends while braking: solve b - b^2 / (2 d) = remaining for b in [0, d].
        return self.stop_requested_at + d - math.sqrt(max(0.0, d * d - 2.0 * d * remaining))

    def finished(self, now: float) -> bool:
        return now >= self.end_time()

    def q_at(self, now: float) -> np.ndarray:
        return self.plan.q_at(self.progress(now))

    def request_stop(self, now: float) -> None:
        if self.stop_requested_at is None and not self.finished(now):
            self.stop_requested_at = now

    @property
    def stopped_early(self) -> bool:
        return self.stop_requested_at is not None
