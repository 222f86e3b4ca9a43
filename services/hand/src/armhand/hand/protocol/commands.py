"""SSC-32 commands and their exact bytes.

Encoding refuses invalid values instead of sending them: the SSC-32 has no error reply
and would silently ignore (or, worse, half-execute) a malformed line."""

from __future__ import annotations

import operator
from collections.abc import Mapping
from dataclasses import dataclass

from armhand.hand.protocol.errors import LocalProtocolError

CHANNELS = range(32)
PULSE_MIN_US = 500
PULSE_MAX_US = 2500
PULSE_OFF = 0  # `P0` switches the channel's pulse off
MAX_TIME_MS = 65535
MAX_SPEED_US_PER_S = 65535  # the firmware's S field is 16-bit
TERMINATOR = b"\r"


def _as_int(value: object, what: str) -> int:
    """An exact integer (int or numpy integer); floats, bools and NaN are refused."""
    if isinstance(value, bool):
        raise LocalProtocolError(f"{what} must be an integer, got {value!r}")
    try:
        return operator.index(value)  # type: ignore[arg-type]
    except TypeError:
        raise LocalProtocolError(f"{what} must be an integer, got {value!r}") from None


def _check_channel(value: object) -> int:
    channel = _as_int(value, "channel")
    if channel not in CHANNELS:
        raise LocalProtocolError(f"channel must be 0..31, got {channel}")
    return channel


@dataclass(frozen=True)
class ServoMove:
    """One `#<ch>P<pw>[S<spd>]` element of a group move."""

    channel: int
    pulse_us: int
    speed_us_per_s: int | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "channel", _check_channel(self.channel))
        pulse = _as_int(self.pulse_us, f"pulse of channel {self.channel}")
        if pulse != PULSE_OFF and not PULSE_MIN_US <= pulse <= PULSE_MAX_US:
            raise LocalProtocolError(
                f"pulse of channel {self.channel} must be {PULSE_MIN_US}..{PULSE_MAX_US} "
                f"or {PULSE_OFF} (off), got {pulse}")
        object.__setattr__(self, "pulse_us", pulse)
        if self.speed_us_per_s is not None:
            speed = _as_int(self.speed_us_per_s, f"speed of channel {self.channel}")
            if not 1 <= speed <= MAX_SPEED_US_PER_S:
                raise LocalProtocolError(
                    f"speed of channel {self.channel} must be 1..{MAX_SPEED_US_PER_S} us/s, got {speed}")
            object.__setattr__(self, "speed_us_per_s", speed)


def _checked_servo(channel: int, pulse: int) -> ServoMove:
    servo = object.__new__(ServoMove)
    object.__setattr__(servo, "channel", channel)
    object.__setattr__(servo, "pulse_us", pulse)
    object.__setattr__(servo, "speed_us_per_s", None)
    return servo


@dataclass(frozen=True)
class GroupMove:
    """`#a P.. #b P.. T<ms>`: every servo in it starts and ends together."""

    servos: tuple[ServoMove, ...]
    time_ms: int | None = None

    def __post_init__(self) -> None:
        servos = tuple(self.servos)
        if not servos:
            raise LocalProtocolError("a group move needs at least one servo")
        if not all(isinstance(servo, ServoMove) for servo in servos):
            raise LocalProtocolError("group move servos must be ServoMove instances")
        channels = [servo.channel for servo in servos]
        if len(set(channels)) != len(channels):
            # The firmware would keep the last one; a duplicate is always a caller bug.
            raise LocalProtocolError(f"channel given twice in one group move: {channels}")
        object.__setattr__(self, "servos", servos)
        if self.time_ms is not None:
            time_ms = _as_int(self.time_ms, "move time")
            if not 0 <= time_ms <= MAX_TIME_MS:
                raise LocalProtocolError(f"move time must be 0..{MAX_TIME_MS} ms, got {time_ms}")
            object.__setattr__(self, "time_ms", time_ms)

    @classmethod
    def from_pulses(cls, pulses: Mapping[int, int], time_ms: int | None = None,
                    speed_us_per_s: int | None = None) -> GroupMove:
        """A group move from `{channel: pulse}` (e.g. `HandCalibration.check_joints(...).pulses`)."""
        if speed_us_per_s is not None or not all(
                type(channel) is int and type(pulse) is int and channel in CHANNELS
                and (pulse == PULSE_OFF or PULSE_MIN_US <= pulse <= PULSE_MAX_US)
                for channel, pulse in pulses.items()):
            # Anything unusual gets ServoMove's own checks and their messages.
            return cls(tuple(ServoMove(channel, pulse, speed_us_per_s) for channel, pulse in pulses.items()), time_ms)
        # Plain valid ints, checked just above (every move request comes here): the
        # servos are built without running the same checks again one by one.
        return cls(tuple(_checked_servo(channel, pulse) for channel, pulse in pulses.items()), time_ms)


@dataclass(frozen=True)
class QueryMoving:
    """`Q`: is any move still running?"""


@dataclass(frozen=True)
class QueryPulses:
    """`QP<a>QP<b>...`: the current pulse width of each channel, one byte each."""

    channels: tuple[int, ...]

    def __post_init__(self) -> None:
        channels = tuple(_check_channel(channel) for channel in self.channels)
        if not channels:
            raise LocalProtocolError("QP needs at least one channel")
        if len(set(channels)) != len(channels):
            raise LocalProtocolError(f"channel queried twice in one QP line: {list(channels)}")
        object.__setattr__(self, "channels", channels)


@dataclass(frozen=True)
class QueryVersion:
    """`VER`: the firmware version string."""


@dataclass(frozen=True)
class StopServo:
    """`STOP <ch>` (SSC-32U): the servo halts where it is."""

    channel: int

    def __post_init__(self) -> None:
        object.__setattr__(self, "channel", _check_channel(self.channel))


Command = GroupMove | QueryMoving | QueryPulses | QueryVersion | StopServo


def encode(command: Command) -> bytes:
    """The exact bytes to send for `command`, CR included."""
    if isinstance(command, GroupMove):
        parts = []
        for servo in command.servos:
            parts.append(f"#{servo.channel}P{servo.pulse_us}")
            if servo.speed_us_per_s is not None:
                parts.append(f"S{servo.speed_us_per_s}")
        if command.time_ms is not None:
            parts.append(f"T{command.time_ms}")
        text = "".join(parts)
    elif isinstance(command, QueryMoving):
        text = "Q"
    elif isinstance(command, QueryPulses):
        text = "".join(f"QP{channel}" for channel in command.channels)
    elif isinstance(command, QueryVersion):
        text = "VER"
    elif isinstance(command, StopServo):
        text = f"STOP {command.channel}"
    else:
        raise LocalProtocolError(f"not an SSC-32 command: {command!r}")
    return text.encode("ascii") + TERMINATOR


def expected_reply_length(command: Command) -> int | None:
    """Bytes the reply to `command` has: 0 (none), n, or None (up to CR: VER)."""
    if isinstance(command, QueryMoving):
        return 1
    if isinstance(command, QueryPulses):
        return len(command.channels)
    if isinstance(command, QueryVersion):
        return None
    return 0
