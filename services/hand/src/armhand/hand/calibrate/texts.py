"""What the calibration tool shows: the keys, a servo's heading and its status line."""

from __future__ import annotations

from armhand.hand.calibrate.marks import MARKS, ServoMarks
from armhand.hand.calibration import JointCalibration

KEYS_HELP = """keys:
  - / +  or  left / right   jog the pulse down / up by one step (hold or repeat: the jogs add up)
  1 2 3  or  down / up      step 1, 10, 100 us  (down / up: smaller / larger)
  [   ]                     mark the lower / upper mechanical end here
  {   }                     the lower / upper end is out of the servo's reach (it stops short of it)
  0   9                     mark zero (joint straight) / 90 deg here
  a                         mark here at an angle you type (where an end or 90 deg is out of reach)
  c                         clear this servo's marks
  Enter or n                done with this servo (fits its line from the marks), next servo
  s   b                     skip this servo (keep the file's values) / back to the previous one
  p                         position: send the current pulse without a time (after a power loss)
  space                     STOP the hand at once
  w                         write the file now (servos not done keep the file's values)
  q                         quit without writing (asks first)
  ?                         these keys"""

MARK_KEYS = {"[": "lower", "]": "upper", "0": "zero", "9": "ninety"}
UNREACHABLE_KEYS = {"{": "lower", "}": "upper"}


def heading(number: int, total: int, joint: JointCalibration, marks: ServoMarks) -> str:
    lo, hi = joint.pulse_range_us
    wanted = ", ".join(f"{kind.label} ({marks.angle_of(kind):g} deg)" for kind in MARKS if marks.applies(kind))
    return (f"servo {number} of {total}: {joint.id}, channel {joint.channel}, {joint.servo.name}, "
            f"pulses {lo}..{hi} us\n"
            f"  mechanical range {marks.lo_deg:g}..{marks.hi_deg:g} deg; mark where you see it at: {wanted}, "
            "or an angle you type (two at least, as far apart as the servo reaches)")


def status(joint: JointCalibration, pulse: int | None, step: int, marks: ServoMarks, note: str = "") -> str:
    shown = "-" if pulse is None else str(pulse)
    parts = [f"[ch {joint.channel}] pulse {shown} us, step {step} us"]
    for kind in MARKS:
        if not marks.applies(kind):
            continue
        if kind.key in marks.pulses:
            value = str(marks.pulses[kind.key])
        elif kind.key in marks.out_of_reach:
            value = "out of reach"
        else:
            value = "-"
        name = f"{kind.label} ({marks.angle_of(kind):g} deg)" if kind.end else kind.label
        parts.append(f"{name}: {value}")
    parts.extend(f"{angle:g} deg: {pulse}" for angle, pulse in sorted(marks.typed.items()))
    text = " | ".join(parts)
    return f"{text}  {note}" if note else text
