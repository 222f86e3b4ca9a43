"""One calibration from start to end: the fit moves, the fit, the settle moves, the final
fit, the check moves; then the arm back where it started with the power-up settings."""

from __future__ import annotations

import math
from dataclasses import dataclass

from armhand.arm.timing_calibration.plan import PlannedMove
from armhand.arm.timing_calibration.runner import Calibrator
from armhand.kinematics import MotionParams
from armhand.kinematics.motion import MotionTiming
from armhand.kinematics.motion.timing_fit import START_SLACK_S, MoveRecord, TimingFit, fit_timing, settle_bounds

__all__ = ["POWER_UP", "CalibrationResult", "calibrate"]

# SPD, JOVRD and ACCEL as after power-up: what the arm server assumes when it connects
# (the R-protocol cannot read them back). OVRD is put back as found.
POWER_UP = MotionParams()
# Before any DSTATE bounds it: the settling is looked for within this (s).
_SETTLE_PRIOR = (0.0, 1.0)
# A fit move whose timing came out unsure (a busy moment on the controller or this
# computer) is made again from where it started, up to this many times in all.
_ATTEMPTS = 3
_MIN_SAMPLES = 4


@dataclass(frozen=True)
class CalibrationResult:
    start: MotionTiming  # the timing in use before (nominal, or the overlay given)
    fit: TimingFit
    fit_moves: tuple[MoveRecord, ...]
    settle_moves: tuple[MoveRecord, ...]
    checks: tuple[MoveRecord, ...]


async def calibrate(calibrator: Calibrator, plan: list[PlannedMove], start: MotionTiming,
                    q_home: tuple[float, ...], ovrd: float) -> CalibrationResult:
    """Make ``plan``'s moves and fit. A failure (a refusal, an alarm, an overrun) leaves the
    arm stopped where it is and raises; success ends at ``q_home`` with the power-up
    settings and OVRD ``ovrd``."""
    robot = calibrator.robot
    say = calibrator.progress
    fit_moves = [await _fit_move(calibrator, m, start) for m in plan if m.purpose == "fit"]
    first = fit_timing(fit_moves, start, robot)
    low, high = first.settle_bounds if math.isfinite(first.settle_bounds[0]) else _SETTLE_PRIOR
    say(f"speeds and ramps fitted from {first.samples} samples (rms {first.rms:.3f}); "
        f"settling between {low:.3f} and {high:.3f} s")
    settle_moves: list[MoveRecord] = []
    for move in (m for m in plan if m.purpose == "settle"):
        settle_moves.append(await calibrator.run(move, first.timing, settle_probe_s=(low + high) / 2.0))
        bounds = settle_bounds(fit_moves + settle_moves, first.timing, robot)
        if bounds is not None:
            low, high = bounds
    final = fit_timing(fit_moves + settle_moves, start, robot)
    checks = [await calibrator.run(m, final.timing) for m in plan if m.purpose == "check"]
    await _home(calibrator, q_home, ovrd, final.timing)
    return CalibrationResult(start, final, tuple(fit_moves), tuple(settle_moves), tuple(checks))


async def _fit_move(calibrator: Calibrator, move: PlannedMove, timing: MotionTiming) -> MoveRecord:
    for attempt in range(1, _ATTEMPTS + 1):
        record = await calibrator.run(move, timing)
        if (record.start_slack <= START_SLACK_S and len(record.joints) >= _MIN_SAMPLES) or attempt == _ATTEMPTS:
            return record
        calibrator.progress(f"{move.label}: its start or samples are unsure by {record.start_slack * 1000:.0f} ms "
                            f"({len(record.joints)} samples): again")
        back = PlannedMove(f"{move.label}: back to its start", "mvj", "check", move.params, record.q_from)
        await calibrator.run(back, timing)
    raise AssertionError("unreachable")


async def _home(calibrator: Calibrator, q_home: tuple[float, ...], ovrd: float, timing: MotionTiming) -> None:
    """Back where the arm started (if it is not there), then the power-up settings."""
    q, _, _ = await calibrator.joints()
    if max(abs(a - b) for a, b in zip(q, q_home, strict=True)) > 0.01:
        back = PlannedMove("back to the start", "mvj", "check", MotionParams(ovrd=ovrd, jovrd=10), q_home)
        await calibrator.run(back, timing)
    await calibrator.apply(MotionParams(spd=POWER_UP.spd, ovrd=ovrd, jovrd=POWER_UP.jovrd,
                                        acc=POWER_UP.acc, dec=POWER_UP.dec))
