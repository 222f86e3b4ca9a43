"""SSC-32 wire protocol, sans-I/O: commands to bytes, received bytes to replies.

Nothing here touches a port or a clock (in the style of h11/wsproto): the hand server
encodes a command, writes the bytes itself, and feeds whatever the port returns into a
`ReplyParser`, which knows which replies the commands in flight owe.

Encoding refuses invalid values instead of sending them: the SSC-32 has no error reply
and would silently ignore (or, worse, half-execute) a malformed line.

Replies: `Q` -> one byte `.` (idle) or `+` (moving); each `QP<ch>` -> one
binary byte = pulse width / 10; `VER` -> text ending in CR. Moves and `STOP` answer nothing.
"""

from __future__ import annotations

import operator
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

__all__ = [
    "CHANNELS",
    "MAX_SPEED_US_PER_S",
    "MAX_TIME_MS",
    "PULSE_MAX_US",
    "PULSE_MIN_US",
    "PULSE_OFF",
    "Command",
    "GroupMove",
    "LocalProtocolError",
    "MovingReply",
    "PulsesReply",
    "QueryMoving",
    "QueryPulses",
    "QueryVersion",
    "RemoteProtocolError",
    "Reply",
    "ReplyParser",
    "ServoMove",
    "StopServo",
    "VersionReply",
    "encode",
    "expected_reply_length",
]

CHANNELS = range(32)
PULSE_MIN_US = 500
PULSE_MAX_US = 2500
PULSE_OFF = 0  # `P0` switches the channel's pulse off
MAX_TIME_MS = 65535
MAX_SPEED_US_PER_S = 65535  # the firmware's S field is 16-bit
MAX_VERSION_LENGTH = 64  # a VER reply longer than this without CR means we lost sync
TERMINATOR = b"\r"


class LocalProtocolError(ValueError):
    """We were asked to encode something the SSC-32 must never receive."""


class RemoteProtocolError(ValueError):
    """The controller sent bytes that do not fit the replies we expect (lost sync)."""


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
        return cls(tuple(ServoMove(channel, pulse, speed_us_per_s)
                         for channel, pulse in pulses.items()), time_ms)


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


@dataclass(frozen=True)
class MovingReply:
    """Answer to `Q`."""

    moving: bool


@dataclass(frozen=True)
class PulsesReply:
    """Answer to `QP...`: pulse width by channel, in µs (10 µs resolution; 0 = off)."""

    pulses: Mapping[int, int]

    def __post_init__(self) -> None:
        object.__setattr__(self, "pulses", MappingProxyType(dict(self.pulses)))

    def __eq__(self, other: object) -> bool:
        return isinstance(other, PulsesReply) and dict(self.pulses) == dict(other.pulses)

    def __hash__(self) -> int:
        return hash(tuple(sorted(self.pulses.items())))


@dataclass(frozen=True)
class VersionReply:
    """Answer to `VER`, without the CR."""

    text: str


Reply = MovingReply | PulsesReply | VersionReply


class ReplyParser:
    """Turns received bytes into replies, in the order the commands were sent.

    Call `expect(command)` for every command written (commands without a reply are
    accepted and ignored, so the caller can pass everything it sends), then `feed(data)`
    with each chunk the port delivers; it returns the replies completed by that chunk.
    Bytes that arrive with no reply owed, or a `Q` answer that is neither `.` nor `+`,
    raise `RemoteProtocolError`; after that (or after a timeout) call `reset()` and
    discard the port's input to resynchronise.
    """

    def __init__(self) -> None:
        self._in_flight: deque[Command] = deque()
        self._buffer = bytearray()

    @property
    def pending(self) -> tuple[Command, ...]:
        """Commands whose reply has not been (completely) received yet."""
        return tuple(self._in_flight)

    @property
    def awaiting_reply(self) -> bool:
        return bool(self._in_flight)

    @property
    def buffered(self) -> bytes:
        """Bytes received that do not yet complete a reply."""
        return bytes(self._buffer)

    def expect(self, command: Command) -> None:
        """Record that `command` was sent, so its reply is parsed when it comes."""
        if expected_reply_length(command) != 0:
            self._in_flight.append(command)

    def send(self, command: Command) -> bytes:
        """`encode(command)` and `expect(command)` in one step; write the bytes returned."""
        data = encode(command)
        self.expect(command)
        return data

    def reset(self) -> None:
        """Forget every command in flight and every buffered byte."""
        self._in_flight.clear()
        self._buffer.clear()

    def feed(self, data: bytes) -> list[Reply]:
        self._buffer.extend(data)
        replies: list[Reply] = []
        while self._buffer:
            if not self._in_flight:
                junk = bytes(self._buffer)
                self._buffer.clear()
                raise RemoteProtocolError(f"unexpected bytes with no reply owed: {junk!r}")
            reply = self._take_reply(self._in_flight[0])
            if reply is None:
                break
            self._in_flight.popleft()
            replies.append(reply)
        return replies

    def _take_reply(self, command: Command) -> Reply | None:
        if isinstance(command, QueryMoving):
            byte = self._buffer[0]
            del self._buffer[0]
            if byte == ord("."):
                return MovingReply(False)
            if byte == ord("+"):
                return MovingReply(True)
            self._in_flight.popleft()
            raise RemoteProtocolError(f"Q answered {bytes([byte])!r}, expected b'.' or b'+'")
        if isinstance(command, QueryPulses):
            count = len(command.channels)
            if len(self._buffer) < count:
                return None
            values = self._buffer[:count]
            del self._buffer[:count]
            return PulsesReply({channel: value * 10
                                for channel, value in zip(command.channels, values, strict=True)})
        # QueryVersion: text up to CR
        end = self._buffer.find(TERMINATOR)
        if end < 0:
            if len(self._buffer) > MAX_VERSION_LENGTH:
                junk = bytes(self._buffer)
                self._in_flight.popleft()
                self._buffer.clear()
                raise RemoteProtocolError(f"VER reply without CR: {junk!r}")
            return None
        text = bytes(self._buffer[:end]).decode("ascii", errors="replace")
        del self._buffer[:end + 1]
        return VersionReply(text.strip())

