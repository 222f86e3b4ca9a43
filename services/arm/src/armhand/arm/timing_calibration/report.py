"""What a calibration found, for a person (tables) and for a program (a JSON-able dict).

The check moves were not used by the fit: for each, the running time DSTATE showed (the
middle of the interval between the last answer with the RUN bit set and the first without,
and that half-width), and what the timing in use before and the fitted timing predict."""

from __future__ import annotations

import math
from typing import Any

from armhand.arm.timing_calibration.session import CalibrationResult
from armhand.kinematics import RV2A
from armhand.kinematics.motion import MotionTiming
from armhand.kinematics.motion.timing_fit import PARAMETER_NAMES, predicted_running_s, running_interval

__all__ = ["check_rows", "parameter_rows", "summary", "text_report"]


def _values(timing: MotionTiming) -> list[float]:
    return [*timing.joint_speed, timing.accel_s, timing.decel_s, timing.settle_s]


def parameter_rows(result: CalibrationResult) -> list[dict[str, Any]]:
    measured = set(result.fit.measured)
    rows = []
    for name, before, after in zip(PARAMETER_NAMES, _values(result.start), _values(result.fit.timing), strict=True):
        rows.append({"parameter": name, "before": before, "fitted": after, "measured": name in measured,
                     "unit": "deg/s" if name.endswith("speed") else "s"})
    return rows


def check_rows(result: CalibrationResult, robot: RV2A) -> list[dict[str, Any]]:
    rows = []
    for record in result.checks:
        interval = running_interval(record)
        if interval is None:
            continue
        measured = (interval[0] + interval[1]) / 2.0
        before = predicted_running_s(record, result.start, robot)
        after = predicted_running_s(record, result.fit.timing, robot)
        rows.append({"move": record.label, "measured_s": measured,
                     "resolution_s": (interval[1] - interval[0]) / 2.0,
                     "before_s": before, "after_s": after,
                     "before_error_s": before - measured, "after_error_s": after - measured})
    return rows


def _mean_abs(rows: list[dict[str, Any]], key: str) -> float:
    return sum(abs(r[key]) for r in rows) / len(rows) if rows else math.nan


def summary(result: CalibrationResult, robot: RV2A, written: str | None) -> dict[str, Any]:
    checks = check_rows(result, robot)
    return {
        "file": written,
        "timing": result.fit.timing.values(),
        "before": result.start.values(),
        "before_source": result.start.source,
        "measured": list(result.fit.measured),
        "not_measured": list(result.fit.not_measured()),
        "settle_bounds_s": list(result.fit.settle_bounds),
        "rms": result.fit.rms,
        "samples": result.fit.samples,
        "moves": {"fit": len(result.fit_moves), "settle": len(result.settle_moves), "check": len(result.checks)},
        "parameters": parameter_rows(result),
        "checks": checks,
        "mean_abs_error_s": {"before": _mean_abs(checks, "before_error_s"),
                             "after": _mean_abs(checks, "after_error_s")},
    }


def text_report(result: CalibrationResult, robot: RV2A, written: str | None) -> str:
    lines = [f"{'parameter':<10} {'before':>9} {'fitted':>9} {'change':>8}"]
    for row in parameter_rows(result):
        before, after = row["before"], row["fitted"]
        digits = 1 if row["unit"] == "deg/s" else 3
        change = f"{(after - before) / before * 100:+.1f} %" if before else ""
        note = "" if row["measured"] else "   not measured (no move it limited): kept"
        lines.append(f"{row['parameter']:<10} {before:>9.{digits}f} {after:>9.{digits}f} {change:>8}  "
                     f"{row['unit']}{note}")
    low, high = result.fit.settle_bounds
    if math.isfinite(low):
        lines.append(f"settling: between {low:.4f} and {high:.4f} s by the DSTATE answers")
    lines.append(f"fit: {result.fit.samples} JPOSF samples from {result.fit.moves} moves, rms {result.fit.rms:.4f} "
                 "(deg for joint moves, mm for lines)")
    checks = check_rows(result, robot)
    if checks:
        lines += ["", "prediction on fresh moves (not used by the fit), running time by DSTATE:",
                  f"{'move':<24} {'measured':>15} {'before':>15} {'after':>15}"]
        for row in checks:
            lines.append(f"{row['move']:<24} {row['measured_s']:>8.3f} ±{row['resolution_s']:.3f} s"
                         f" {row['before_s']:>7.3f} ({row['before_error_s']:+.3f})"
                         f" {row['after_s']:>7.3f} ({row['after_error_s']:+.3f})")
        lines.append(f"{'mean |error|':<24} {'':>15} {_mean_abs(checks, 'before_error_s'):>15.3f}"
                     f" {_mean_abs(checks, 'after_error_s'):>15.3f}")
    if written:
        lines += ["", f"wrote {written}: load it with `armhand serve arm --timing {written}` (and kin, coord)"]
    return "\n".join(lines)
