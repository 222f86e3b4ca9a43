"""Write calibrated pulses into a copy of a calibration file, keeping everything else.

The base file (talos_hand.toml, or the lab's own copy) is edited line by line: in each
calibrated `[[joint]]` entry the values of `pulse_at_0_us` and `pulse_at_90_us` are replaced
and a `# calibrated ...` comment above them says when and from which marks; comments, order
and the other tables stay as they were. The result is then read back: it must parse to the
base's data with exactly those numbers changed, and load as a calibration (the hand server's
own loader), or nothing is written.

A `[home]` posture the new pulses would put outside a joint's usable range (the open hand
asks 35 deg of the little finger's q2, which a new calibration may no longer reach) is moved
to the nearest usable angle, and the change is reported: the `home` op must stay valid."""

from __future__ import annotations

import math
import re
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from armhand.hand.calibrate.marks import ServoLine
from armhand.hand.calibration import CalibrationError
from armhand.hand.calibration_file import calibration_from_mapping
from armhand.hand.joint_matrix import JointId, as_joint_matrix

__all__ = ["Calibrated", "CalibrationWriteError", "calibrated_text"]

_HEADER = re.compile(r"^\s*\[")
_JOINT_HEADER = re.compile(r"^\s*\[\[\s*joint\s*\]\]\s*(#.*)?$")
_HOME_HEADER = re.compile(r"^\s*\[\s*home\s*\]\s*(#.*)?$")
_INTEGER_KEY = re.compile(r"^\s*(finger|joint)\s*=\s*(\d+)\s*(#.*)?$")
_PULSE_KEY = re.compile(r"^(\s*(pulse_at_0_us|pulse_at_90_us)\s*=\s*)([^\s#]+)(.*)$")
_COMMENT_MARK = "# calibrated "
_HOME_Q = re.compile(r"^(\s*q\s*=\s*)")


class CalibrationWriteError(ValueError):
    """The base file cannot be edited, or the edit would not be a valid calibration."""


@dataclass(frozen=True)
class Calibrated:
    """One joint's new line and the words for its comment."""

    line: ServoLine
    note: str


def _number(value: float) -> str:
    return str(round(value))


def calibrated_text(base: str, joints: Mapping[JointId, Calibrated], *, stamp: str,
                    source: str = "the base file") -> tuple[str, list[str]]:
    """`base` with the joints' pulses replaced; also the [home] changes made (sentences).
    Pulses are written in whole microseconds, as the lab's table has them."""
    lines = base.splitlines(keepends=True)
    blocks = _joint_blocks(lines)
    missing = [str(joint) for joint in joints if joint not in blocks]
    if missing:
        raise CalibrationWriteError(
            f"{source} has no [[joint]] entry with finger, joint, pulse_at_0_us and pulse_at_90_us on lines of "
            f"their own for {', '.join(missing)}: the calibration tool edits files laid out as talos_hand.toml")
    inserts: dict[int, str] = {}
    for joint, calibrated in joints.items():
        block = blocks[joint]
        for key, value in (("pulse_at_0_us", calibrated.line.pulse_at_0_us),
                           ("pulse_at_90_us", calibrated.line.pulse_at_90_us)):
            index = block.pulses[key]
            match = _PULSE_KEY.match(lines[index])
            assert match is not None  # found by the same pattern
            lines[index] = match.group(1) + _number(value) + match.group(4)
            if not lines[index].endswith("\n"):
                lines[index] += "\n"
        comment = f"{block.indent}{_COMMENT_MARK}{stamp}: {calibrated.note}\n"
        if block.comment is not None:
            lines[block.comment] = comment
        else:
            inserts[block.first_pulse] = comment
    for index in sorted(inserts, reverse=True):
        lines.insert(index, inserts[index])
    text = "".join(lines)
    text, home_changes = _keep_home_usable(text, source)
    _check(base, text, joints, source)
    return text, home_changes


@dataclass
class _Block:
    pulses: dict[str, int]
    comment: int | None
    indent: str

    @property
    def first_pulse(self) -> int:
        return min(self.pulses.values())


def _joint_blocks(lines: list[str]) -> dict[JointId, _Block]:
    blocks: dict[JointId, _Block] = {}
    current: dict[str, Any] | None = None

    def close() -> None:
        if current is not None and {"finger", "joint"} <= current.keys() and len(current["pulses"]) == 2:
            blocks[JointId(current["finger"], current["joint"])] = _Block(
                current["pulses"], current["comment"], current["indent"])

    for index, line in enumerate(lines):
        if _HEADER.match(line):
            close()
            current = {"pulses": {}, "comment": None, "indent": ""} if _JOINT_HEADER.match(line) else None
            continue
        if current is None:
            continue
        if (match := _INTEGER_KEY.match(line)) is not None:
            current[match.group(1)] = int(match.group(2))
        elif (match := _PULSE_KEY.match(line)) is not None:
            current["pulses"][match.group(2)] = index
            current["indent"] = line[: len(line) - len(line.lstrip())]
        elif line.strip().startswith(_COMMENT_MARK):
            current["comment"] = index
    close()
    return blocks


def _keep_home_usable(text: str, source: str) -> tuple[str, list[str]]:
    data = _parse(text, source)
    home = data.get("home")
    if not isinstance(home, dict) or "q" not in home:
        return text, []
    without_home = {key: value for key, value in data.items() if key != "home"}
    try:
        calibration = calibration_from_mapping(without_home, source=source)
        q = as_joint_matrix(home["q"])
    except (CalibrationError, ValueError) as error:
        raise CalibrationWriteError(f"the new calibration is not valid: {error}") from None
    changes = []
    for joint in calibration.joints:
        angle = float(q[joint.id.index])
        lo, hi = joint.usable_deg
        if not math.isfinite(angle) or lo <= angle <= hi:
            continue
        # Rounded inwards to a tenth of a degree, so the written value stays usable.
        moved = math.ceil(lo * 10) / 10 if angle < lo else math.floor(hi * 10) / 10
        q[joint.id.index] = moved
        changes.append(f"[home] {joint.id}: {angle:g} deg is outside its usable range {lo:.1f}..{hi:.1f} deg "
                       f"with the new pulses; written as {moved:g} deg")
    if not changes:
        return text, []
    return _replace_home_q(text, q, source), changes


def _replace_home_q(text: str, q: np.ndarray, source: str) -> str:
    lines = text.splitlines(keepends=True)
    in_home = False
    for index, line in enumerate(lines):
        if _HEADER.match(line):
            in_home = bool(_HOME_HEADER.match(line))
            continue
        match = _HOME_Q.match(line) if in_home else None
        if match is None:
            continue
        end, depth = index, 0
        for end in range(index, len(lines)):  # the array may span several lines
            depth += lines[end].split("#", 1)[0].count("[") - lines[end].split("#", 1)[0].count("]")
            if depth <= 0:
                break
        lead = match.group(1)
        rows = ["[" + ", ".join(f"{value:g}" for value in row) + "]" for row in q.tolist()]
        joined = (",\n" + " " * (len(lead) + 1)).join(rows)
        lines[index:end + 1] = [f"{lead}[{joined}]\n"]
        return "".join(lines)
    raise CalibrationWriteError(f"{source}: [home] has no `q = [...]` the tool can rewrite")


def _parse(text: str, source: str) -> dict[str, Any]:
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise CalibrationWriteError(f"{source}: not valid TOML: {error}") from None


def _check(base: str, text: str, joints: Mapping[JointId, Calibrated], source: str) -> None:
    """The edit changed exactly the calibrated pulses (and the [home] moves), and loads."""
    before, after = _parse(base, source), _parse(text, source)
    for entry in before.get("joint", []):
        joint = JointId(entry.get("finger"), entry.get("joint"))
        if joint in joints:
            entry["pulse_at_0_us"] = round(joints[joint].line.pulse_at_0_us)
            entry["pulse_at_90_us"] = round(joints[joint].line.pulse_at_90_us)
    if "home" in after and "home" in before:
        before["home"] = after["home"]  # checked for usability below, by the loader
    if before != after:
        raise CalibrationWriteError(f"editing {source} would change more than the calibrated pulses; "
                                    "the tool edits files laid out as talos_hand.toml")
    try:
        calibration_from_mapping(after, source=source)
    except CalibrationError as error:
        raise CalibrationWriteError(f"the new calibration is not valid: {error}") from None
