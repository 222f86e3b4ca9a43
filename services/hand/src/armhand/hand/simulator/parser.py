"""The SSC-32 simulator's own command parser.

Deliberately independent of `armhand.hand.protocol` (the driver's encoder): if both shared
code, an encoder bug would be mirrored here and every test would still pass. This side
reads the line the way the firmware does: CR ends a command, spaces are
ignored, letters are case-insensitive, and a line it cannot understand is dropped without
a reply. It is stricter than the firmware on purpose: a line with any malformed part is
dropped whole, so a driver bug shows up as "nothing happened" instead of a half move.

Values are reported as written; the firmware's clamping (P1..499 -> 500 etc.) is the
model's job (`model`), since it is behaviour, not syntax.
"""

from __future__ import annotations

import functools
import re
from dataclasses import dataclass

__all__ = [
    "SimGroupMove",
    "SimLine",
    "SimQueryMoving",
    "SimQueryPulses",
    "SimStop",
    "SimVersion",
    "Ssc32LineReader",
    "parse_line",
]

MAX_LINE_BYTES = 512  # a longer line is garbage (the firmware's buffer is far smaller)
ESCAPE = 0x1B  # the firmware discards the partial command on ESC

# Values the firmware's number fields can hold; anything beyond is not a valid command.
_MAX_CHANNEL = 31
_MAX_PULSE = 3000
_MAX_SPEED = 65535
_MAX_TIME = 65535


@dataclass(frozen=True)
class SimServoTarget:
    channel: int
    pulse_us: int
    speed_us_per_s: int | None


@dataclass(frozen=True)
class SimGroupMove:
    servos: tuple[SimServoTarget, ...]
    time_ms: int | None


@dataclass(frozen=True)
class SimQueryMoving:
    pass


@dataclass(frozen=True)
class SimQueryPulses:
    channels: tuple[int, ...]


@dataclass(frozen=True)
class SimVersion:
    pass


@dataclass(frozen=True)
class SimStop:
    channel: int


SimCommand = SimGroupMove | SimQueryMoving | SimQueryPulses | SimVersion | SimStop


@dataclass(frozen=True)
class SimLine:
    """One received line: the raw bytes (without CR) and what it meant (None: ignored)."""

    raw: bytes
    command: SimCommand | None


_SERVO = re.compile(r"#(\d{1,3})P(\d{1,5})(?:S(\d{1,6}))?")
_TIME = re.compile(r"T(\d{1,6})")
_QP = re.compile(r"QP(\d{1,3})")


def _scan_all(pattern: re.Pattern[str], text: str, start: int = 0) -> tuple[list[re.Match[str]], int]:
    """Consecutive matches of `pattern` from `start`; returns them and where they stopped."""
    matches = []
    position = start
    while (match := pattern.match(text, position)) is not None:
        matches.append(match)
        position = match.end()
    return matches, position


def _parse_group_move(text: str) -> SimGroupMove | None:
    matches, position = _scan_all(_SERVO, text)
    if not matches:
        return None
    time_ms = None
    time_match = _TIME.match(text, position)
    if time_match is not None:
        time_ms = int(time_match.group(1))
        position = time_match.end()
    if position != len(text) or (time_ms is not None and time_ms > _MAX_TIME):
        return None
    servos = []
    for match in matches:
        channel, pulse = int(match.group(1)), int(match.group(2))
        speed = int(match.group(3)) if match.group(3) is not None else None
        if channel > _MAX_CHANNEL or pulse > _MAX_PULSE or (speed is not None and speed > _MAX_SPEED):
            return None
        servos.append(SimServoTarget(channel, pulse, speed))
    return SimGroupMove(tuple(servos), time_ms)


@functools.lru_cache(maxsize=256)  # a poll sends the same lines 100 times a second
def parse_line(raw: bytes) -> SimCommand | None:
    """The command in one line (CR already removed), or None if the firmware would ignore it."""
    try:
        text = raw.decode("ascii")
    except UnicodeDecodeError:
        return None
    # Spaces (and stray LF / tabs from terminal programs) carry no meaning to the firmware.
    text = re.sub(r"[ \t\n]", "", text).upper()
    if not text:
        return None
    if text == "Q":
        return SimQueryMoving()
    if text == "VER":
        return SimVersion()
    if text.startswith("STOP"):
        digits = text[4:]
        if digits.isdigit() and len(digits) <= 3 and int(digits) <= _MAX_CHANNEL:
            return SimStop(int(digits))
        return None
    if text.startswith("QP"):
        matches, position = _scan_all(_QP, text)
        channels = tuple(int(match.group(1)) for match in matches)
        if position != len(text) or any(channel > _MAX_CHANNEL for channel in channels):
            return None
        return SimQueryPulses(channels)
    if text.startswith("#"):
        return _parse_group_move(text)
    return None


class Ssc32LineReader:
    """Splits the received byte stream into lines at CR and parses each one."""

    def __init__(self) -> None:
        self._partial = bytearray()
        self._overflowed = False

    def feed(self, data: bytes) -> list[SimLine]:
        lines = []
        # Whole stretches at a time (a poll is ~60 bytes 100 times a second), not byte by byte.
        while data:
            escape = data.rfind(ESCAPE, 0, _end_of_line(data))
            if escape >= 0:  # the firmware discards the partial command on ESC
                self._partial.clear()
                self._overflowed = False
                data = data[escape + 1 :]
                continue
            end = data.find(b"\r")
            chunk = data if end < 0 else data[:end]
            room = MAX_LINE_BYTES - len(self._partial)
            if len(chunk) > room:
                self._overflowed = True  # drop the whole line when its CR comes
            else:
                self._partial += chunk
            if end < 0:
                break
            raw = bytes(self._partial)
            lines.append(SimLine(raw, None if self._overflowed else parse_line(raw)))
            self._partial.clear()
            self._overflowed = False
            data = data[end + 1 :]
        return lines


def _end_of_line(data: bytes) -> int:
    end = data.find(b"\r")
    return len(data) if end < 0 else end
