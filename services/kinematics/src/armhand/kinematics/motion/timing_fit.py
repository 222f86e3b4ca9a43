"""Fitting the arm's motion timing (``MotionTiming``) to moves seen on its controller.

Pure: the records come from whoever watched the controller (`armhand calibrate arm-timing`
polls it on the serial line); every time is on one clock, in seconds.

A record is one move: its kind (``"joint"`` for MOV/MVJ, ``"line"`` for an MVS that only
translates the tool), the settings it ran under, the joints at rest before and after, the
moment the controller had the move's line, and what the controller said meanwhile: JPOSF
answers (joints at the moment the query was evaluated) and DSTATE answers (the RUN bit).

The fit, in two steps:

1. **Speeds and ramps** from the JPOSF samples: each sample's progress along the move
   (``s`` in [0, 1], the projection of its joints, or of its flange position for a line, on
   the move) against the model's profile for the same settings, in degrees or mm; a
   Levenberg-Marquardt fit of each joint's top speed and the two ramp times at ACCEL 100,
   refitted without the moves and the samples far off it (a controller or computer busy for
   a moment makes a sample's or a start's time wrong); a move whose start is not known to
   a few ms gives no samples.
   A joint's speed is measured only by moves it limits (the slowest joint sets a joint
   move's time); the others keep their starting value and are reported as not measured.
2. **Settling** from the DSTATE answers, given step 1's profiles: a RUN bit still set at t
   says ``settle > t - profile end``, a clear one says ``settle <= t - profile end``; the
   estimate is the middle of what every answer of every move leaves open.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from ..arm import RV2A, default_rv2a
from ._least_squares import levenberg_marquardt
from .cartesian_motion import timed_path
from .joint_motion import joint_profile
from .params import MotionParams
from .paths import LinePath
from .profile import TrapezoidProfile
from .timing import MotionTiming

__all__ = ["KINDS", "PARAMETER_NAMES", "START_SLACK_S", "MoveRecord", "TimingFit", "fit_timing",
           "predicted_running_s", "profile_of", "running_interval", "settle_bounds"]

FloatArray = NDArray[np.float64]
KINDS = ("joint", "line")
PARAMETER_NAMES = ("J1 speed", "J2 speed", "J3 speed", "J4 speed", "J5 speed", "J6 speed",
                   "accel_s", "decel_s", "settle_s")
# How far the fit may take a value from where it started (factor either way).
_SPEED_RANGE = 5.0
_RAMP_RANGE = 20.0
# A sample this many robust standard deviations off the fit (and more than the floor, in
# deg or mm: JPOSF reports 0.01 deg) was taken at another moment than it says: dropped.
# So is a whole move whose median residual is this many times the moves' (its start was not
# when it says).
_OUTLIER_SIGMAS = 5.0
_OUTLIER_FLOOR = 0.02
_OUTLIER_ROUNDS = 10
# A move whose start is less sure than this gives no samples to the fit (only its bounds).
START_SLACK_S = 0.005


@dataclass(frozen=True)
class MoveRecord:
    """One move and what the controller said while it ran (see the module docstring)."""

    label: str
    kind: str
    params: MotionParams
    q_from: tuple[float, ...]
    q_to: tuple[float, ...]
    started_at: float
    joints: tuple[tuple[float, tuple[float, ...]], ...] = ()  # (evaluated at, q) of each JPOSF
    running: tuple[tuple[float, bool], ...] = ()  # (evaluated at, RUN bit) of each DSTATE
    start_slack: float = 0.0  # the move may have started up to this much after started_at

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"kind must be one of {KINDS}, got {self.kind!r}")
        if len(self.q_from) != 6 or len(self.q_to) != 6:
            raise ValueError("q_from and q_to must be 6 joint angles")


@dataclass(frozen=True)
class TimingFit:
    """The fitted timing, which of its values the moves determined, and how well it fits."""

    timing: MotionTiming
    measured: tuple[str, ...]  # the PARAMETER_NAMES the records determined
    settle_bounds: tuple[float, float]  # what the DSTATE answers leave open for settle_s
    rms: float  # of the samples' distance from the fitted profile (deg for joint moves, mm for lines)
    samples: int
    moves: int

    def not_measured(self) -> tuple[str, ...]:
        return tuple(name for name in PARAMETER_NAMES if name not in self.measured)


class _Move:
    """A record made ready for the fit: its path and its samples' progress along it."""

    def __init__(self, record: MoveRecord, robot: RV2A) -> None:
        self.record = record
        self.q_from = np.asarray(record.q_from, dtype=np.float64)
        self.q_to = np.asarray(record.q_to, dtype=np.float64)
        self.line: LinePath | None = None
        if record.kind == "line":
            T0, _ = robot.fk(self.q_from)
            T1, _ = robot.fk(self.q_to)
            self.line = LinePath.between(T0, T1)
            self.length = self.line.length
        else:
            self.length = float(np.linalg.norm(self.q_to - self.q_from))
        self.t, self.s = self._progress(robot)

    def drop(self, index: int | None = None) -> None:
        """Leave out one sample (None: all of them, the whole move)."""
        keep = np.zeros(self.t.size, dtype=bool)
        if index is not None:
            keep[:] = True
            keep[index] = False
        self.t, self.s = self.t[keep], self.s[keep]

    def _progress(self, robot: RV2A) -> tuple[FloatArray, FloatArray]:
        samples = [(t, q) for t, q in self.record.joints if t >= self.record.started_at]
        if not samples or self.length == 0.0:
            return np.empty(0), np.empty(0)
        t = np.array([t for t, _ in samples]) - self.record.started_at
        q = np.array([q for _, q in samples], dtype=np.float64)
        if self.line is None:
            delta = self.q_to - self.q_from
            return t, (q - self.q_from) @ delta / float(delta @ delta)
        T, _ = robot.fk(q)
        p0, p1 = self.line.start[:3, 3], self.line.end[:3, 3]
        return t, (T[:, :3, 3] - p0) @ (p1 - p0) / (self.length ** 2)

    def profile(self, timing: MotionTiming, robot: RV2A) -> tuple[TrapezoidProfile, float]:
        if self.line is None:
            return joint_profile(self.q_from, self.q_to, self.record.params, timing)
        motion = timed_path(self.line, self.record.params, float(robot.max_spd), timing)
        return motion.profile, motion.settle_s

    def residuals(self, timing: MotionTiming, robot: RV2A) -> FloatArray:
        profile, _ = self.profile(timing, robot)
        return (self.s - np.asarray(profile.position(self.t))) * self.length


def profile_of(record: MoveRecord, timing: MotionTiming, robot: RV2A | None = None) -> tuple[TrapezoidProfile, float]:
    """The model's profile of ``record``'s move under ``timing``, and its settling time."""
    robot = robot if robot is not None else default_rv2a()
    return _Move(replace(record, joints=()), robot).profile(timing, robot)


def predicted_running_s(record: MoveRecord, timing: MotionTiming, robot: RV2A | None = None) -> float:
    """How long the model says the controller shows ``record``'s move running."""
    profile, settle = profile_of(record, timing, robot)
    return profile.duration + settle if profile.duration > 0 else 0.0


def running_interval(record: MoveRecord) -> tuple[float, float] | None:
    """The running time DSTATE shows for the move, as (at least, at most) seconds: from the
    start to the last answer with the RUN bit set, and to the first clear one after it.
    None when no clear answer came after the start."""
    t0 = record.started_at
    answers = sorted((t, bit) for t, bit in record.running if t >= t0)
    last_running = max((t for t, bit in answers if bit), default=t0 + record.start_slack)
    first_clear = next((t for t, bit in answers if not bit and t >= last_running), None)
    if first_clear is None:
        return None
    return max(0.0, last_running - t0 - record.start_slack), first_clear - t0


def fit_timing(records: list[MoveRecord], start: MotionTiming, robot: RV2A | None = None) -> TimingFit:
    """The timing that fits ``records`` best, starting from (and bounded around) ``start``."""
    robot = robot if robot is not None else default_rv2a()
    moves = [_Move(r, robot) for r in records]
    moves = [m for m in moves if m.t.size and m.length > 0 and m.record.start_slack <= START_SLACK_S]
    x0 = np.array([*start.joint_speed, start.accel_s, start.decel_s])
    lower = np.concatenate([x0[:6] / _SPEED_RANGE, x0[6:] / _RAMP_RANGE])
    upper = np.concatenate([x0[:6] * _SPEED_RANGE, np.minimum(x0[6:] * _RAMP_RANGE, 10.0)])
    scale = x0.copy()  # the solver works on x / start: every unknown near 1

    def timing_at(u: FloatArray) -> MotionTiming:
        x = u * scale
        return replace(start, joint_speed=tuple(x[:6]), accel_s=float(x[6]), decel_s=float(x[7]))

    def residuals(u: FloatArray) -> FloatArray:
        timing = timing_at(u)
        parts = [m.residuals(timing, robot) for m in moves]
        return np.concatenate(parts) if parts else np.zeros(0)

    if not moves:
        raise ValueError("no JPOSF answer during any move: nothing to fit")
    solution = levenberg_marquardt(residuals, np.ones(8), lower=lower / scale, upper=upper / scale)
    # One at a time, the worst first, then fit again: the sample furthest off when it stands
    # out from its move, else a move off as a whole (by its median, which one bad sample does
    # not move).
    for _ in range(max(_OUTLIER_ROUNDS, sum(m.t.size for m in moves) // 5)):
        parts = [m.residuals(timing_at(solution.x), robot) for m in moves]
        limit = max(_OUTLIER_SIGMAS * 1.4826 * float(np.median(np.abs(np.concatenate(parts)))), _OUTLIER_FLOOR)
        typical = np.array([float(np.median(np.abs(r))) if r.size else 0.0 for r in parts])
        worst = max(range(len(moves)), key=lambda k: float(np.abs(parts[k]).max(initial=0.0)))
        furthest = float(np.abs(parts[worst]).max(initial=0.0))
        worst_move = int(np.argmax(typical))
        if furthest > limit and furthest > _OUTLIER_SIGMAS * typical[worst_move]:
            moves[worst].drop(int(np.argmax(np.abs(parts[worst]))))
        elif len(moves) > 2 and typical[worst_move] > max(_OUTLIER_SIGMAS * float(np.median(typical)), _OUTLIER_FLOOR):
            moves[worst_move].drop()
        else:
            break
        solution = levenberg_marquardt(residuals, solution.x, lower=lower / scale, upper=upper / scale)
    samples = int(sum(m.t.size for m in moves))
    kept = sum(1 for m in moves if m.t.size)
    determined = solution.determined()
    timing = timing_at(solution.x)
    bounds = settle_bounds(records, timing, robot)
    measured = [name for name, ok in zip(PARAMETER_NAMES[:8], determined, strict=True) if ok]
    if bounds is not None:
        timing = replace(timing, settle_s=max(0.0, (bounds[0] + bounds[1]) / 2.0))
        measured.append("settle_s")
    else:
        bounds = (math.nan, math.nan)
    rms = math.sqrt(solution.cost / samples)
    return TimingFit(timing, tuple(measured), bounds, rms, samples, kept)


def settle_bounds(records: list[MoveRecord], timing: MotionTiming,
                  robot: RV2A | None = None) -> tuple[float, float] | None:
    """What the records' DSTATE answers leave open for the settling under ``timing``'s
    profiles, as (low, high) seconds; None when no answer bounds it from above."""
    robot = robot if robot is not None else default_rv2a()
    low, high = 0.0, math.inf
    seen = False
    for record in records:
        profile, _ = profile_of(record, timing, robot)
        if profile.duration == 0.0:
            continue
        end = record.started_at + profile.duration  # at the earliest: the start may be later by its slack
        for t, bit in record.running:
            if t < record.started_at:
                continue
            seen = True
            if bit:
                low = max(low, t - end - record.start_slack)
            else:
                high = min(high, t - end)
    if not seen or not math.isfinite(high):
        return None
    if high < low:  # the answers disagree by more than the profiles' error: take their middle
        low, high = high, low
    return max(0.0, low), max(0.0, high)
