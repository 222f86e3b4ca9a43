"""Hand messages: HandState, HandCommand and replies.

Extensions to the wire contract for the servos' power-up state: after power-up (or a pulse
switched off with P0) the SSC-32 does not know where a servo is, answers QP 0 for it and
ignores the time of its first move, so the servo jumps at full speed. HandState lists those
servos (`unpositioned`, `unpositioned_joints`); a timed move (`ms` > 0 or a `start_at`) of
any of them is refused `not_ready` with `unpositioned_refusal`'s sentence; `home` positions
every servo with one move without a time."""

from __future__ import annotations

from collections.abc import Iterable
from typing import Annotated

import msgspec
from msgspec import Meta

from armhand.schemas import checks
from armhand.schemas.arm import (
    WAIT_MODE_LIMIT_S,
    WAIT_MODE_REPLY_MARGIN_S,
    WAIT_STOP_REPLY_MARGIN_S,
    Acquire,
    LeaseClient,
    Release,
    StartAt,
    StopReply,
    TimeoutS,
)
from armhand.schemas.common import Command, HandJoints, Message, Mode, Reply
from armhand.schemas.device import DeviceCommands

DurationMs = Annotated[int, Meta(ge=0, le=65535, description="move duration, ms (SSC-32 T, up to 65535)")]
Channel = Annotated[
    str, Meta(pattern=r"^([0-9]|[12][0-9]|3[01])$", description="SSC-32 channel 0..31, as a string key")
]
Pulse = Annotated[int, Meta(ge=500, le=2500, description="pulse width, us, 500..2500")]


def _nan_grid() -> list[list[float]]:
    return [[float("nan")] * 5 for _ in range(4)]


class HandServo(msgspec.Struct, kw_only=True):
    """One hand servo: the joint it drives and its SSC-32 channel."""

    finger: Annotated[int, Meta(description="finger 1..5 (index, middle, ring, little, thumb)")]
    joint: Annotated[int, Meta(description="joint 1..4 (q1..q4)")]
    channel: Annotated[int, Meta(description="SSC-32 channel")]
    name: Annotated[str, Meta(description="readable, e.g. 'finger 1 (index) q2'")]


Unpositioned = Annotated[
    list[int],
    Meta(description="extension: channels whose servo has no known position (the SSC-32 answers QP 0: not "
         "commanded since power-up, or switched off); every hand channel while disconnected. A timed move of "
         "any of them is refused until `home`"),
]
UnpositionedJoints = Annotated[
    list[HandServo], Meta(description="extension: the same servos as `unpositioned`, by joint, finger by finger")
]


def unpositioned_refusal(servos: Iterable[HandServo]) -> str:
    """Why a timed move of servos with no known position is refused, and what to do instead
    (the hand server and the coordinator say the same)."""
    named = ", ".join(f"{servo.name} (channel {servo.channel})" for servo in servos)
    return (f"no known position for {named}: the SSC-32 has not positioned these servos since power-up "
            "or reconnect (QP answers 0), so it would ignore the move's time and they would jump at full "
            "speed; send `home` first (armhand hand home), or move them with ms 0")


class HandState(Message, kw_only=True):
    connected: bool = False
    moving: bool = False
    q: list[list[float]] = msgspec.field(default_factory=_nan_grid)
    pw: Annotated[dict[str, int], Meta(description=(
        "pulse width per channel (us) as last read from the board; at rest one channel is re-read a poll "
        "(each within 16 polls) and Q every poll watches for motion; while moving, after a command or a "
        "reading that differs, every channel every poll"))] = msgspec.field(default_factory=dict)
    # Extension to the wire contract: the serial line's fault now, None when healthy.
    fault: str | None = None
    unpositioned: Unpositioned = msgspec.field(default_factory=list)
    unpositioned_joints: UnpositionedJoints = msgspec.field(default_factory=list)


# -- replies (each command names its own in `reply`) ---------------------------------


class Clamped(msgspec.Struct, kw_only=True):
    finger: int
    joint: int
    asked: float
    used: float


class HandMoveReply(Reply, kw_only=True):
    clamped: list[Clamped] = msgspec.field(default_factory=list)
    ms: int = 0


class HandStateReply(Reply, kw_only=True):
    connected: bool
    moving: bool
    q: list[list[float]]
    pw: dict[str, int]
    fault: str | None = None
    unpositioned: Unpositioned = msgspec.field(default_factory=list)
    unpositioned_joints: UnpositionedJoints = msgspec.field(default_factory=list)


class HandHomeReply(Reply, kw_only=True):
    q: Annotated[list[list[float]], Meta(description="the home posture every servo was sent to (deg, 4x5)")]
    channels: Annotated[list[int], Meta(description="every channel the move commanded")]
    positioned: Annotated[
        list[HandServo], Meta(description="the servos that had no known position before this move")
    ] = msgspec.field(default_factory=list)
    ms: Annotated[int, Meta(description="how long the servos may take at their own full speed (the move has no "
                                        "time); the state shows moving until then and QP reads the targets")] = 0


class HandLimitsReply(Reply, kw_only=True):
    lo: list[list[float]]
    hi: list[list[float]]
    home: Annotated[
        list[list[float]] | None, Meta(description="extension: the posture `home` sends every servo to (deg, 4x5)")
    ] = None


class HandWaitStopReply(Reply, kw_only=True):
    moving: bool = False


# -- commands -------------------------------------------------------------------------


class Move(Command, tag="move"):
    """MOVEHAND: one group move of every joint given; out-of-range joints are refused unless `clamp`,
    a timed move of a servo with no known position until `home`."""

    reply = HandMoveReply
    motion = True
    q: HandJoints
    ms: DurationMs | None = None
    clamp: bool = False
    mode: Mode | None = None
    start_at: StartAt | None = None
    client: LeaseClient | None = None

    def reply_timeout_s(self) -> float | None:
        return WAIT_MODE_LIMIT_S + WAIT_MODE_REPLY_MARGIN_S if self.mode == "wait" else None

    def __post_init__(self) -> None:
        # NaN and nil both mean "leave that joint"; only infinities are wrong here.
        checks.finite("q", self.q, allow_none=True)


class MovePulses(Command, tag="move_pulses"):
    """Raw pulse widths by channel, for calibration work (ms 0 to position servos that have no known position)."""

    reply = HandMoveReply
    motion = True

    pw: Annotated[dict[Channel, Pulse], Meta(min_length=1, max_length=32)]
    ms: DurationMs = 1000
    client: LeaseClient | None = None


class HandHome(Command, tag="home"):
    """Position every hand servo: one move without a time to the calibration's home posture
    (after power-up the SSC-32 knows no servo's position and a timed move is refused; send this first)."""

    reply = HandHomeReply
    motion = True
    mode: Mode | None = None
    client: LeaseClient | None = None

    def reply_timeout_s(self) -> float | None:
        return WAIT_MODE_LIMIT_S + WAIT_MODE_REPLY_MARGIN_S if self.mode == "wait" else None


class HandStop(Command, tag="stop"):
    """Stop every hand servo where it is (open to every caller, whoever holds the motion lease)."""

    reply = StopReply


class HandWaitStop(Command, tag="wait_stop"):
    """Answer once the hand has stopped (refused `timeout` after timeout_s)."""

    reply = HandWaitStopReply
    reads = True
    timeout_s: TimeoutS = 60.0

    def reply_timeout_s(self) -> float | None:
        return self.timeout_s + WAIT_STOP_REPLY_MARGIN_S


class HandGetState(Command, tag="get_state"):
    """Connected, moving, joint angles and pulse widths."""

    reply = HandStateReply
    reads = True


class HandLimits(Command, tag="limits"):
    """Extension: the usable range of every joint (mechanical ∩ 500..2500 µs ∩ servo range), and the home posture."""

    reply = HandLimitsReply
    reads = True


HAND_COMMANDS = (Move, MovePulses, HandHome, HandStop, HandWaitStop, HandGetState, HandLimits, Acquire, Release)
HandCommand = (Move | MovePulses | HandHome | HandStop | HandWaitStop | HandGetState | HandLimits | Acquire
               | Release)

HAND = DeviceCommands("hand", HandCommand, HAND_COMMANDS, stop=HandStop)
