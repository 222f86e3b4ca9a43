"""Hand messages: HandState, HandCommand and replies."""

from __future__ import annotations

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


class HandState(Message, kw_only=True):
    connected: bool = False
    moving: bool = False
    q: list[list[float]] = msgspec.field(default_factory=_nan_grid)
    pw: dict[str, int] = msgspec.field(default_factory=dict)
    # Extension to the wire contract: the serial line's fault now, None when healthy.
    fault: str | None = None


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


class HandLimitsReply(Reply, kw_only=True):
    lo: list[list[float]]
    hi: list[list[float]]


class HandWaitStopReply(Reply, kw_only=True):
    moving: bool = False


# -- commands -------------------------------------------------------------------------


class Move(Command, tag="move"):
    """MOVEHAND: one group move of every joint given; out-of-range joints are refused unless `clamp`."""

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
    """Raw pulse widths by channel, for calibration work."""

    reply = HandMoveReply
    motion = True

    pw: Annotated[dict[Channel, Pulse], Meta(min_length=1, max_length=32)]
    ms: DurationMs = 1000
    client: LeaseClient | None = None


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
    """Extension: the usable range of every joint (mechanical ∩ 500..2500 µs ∩ servo range)."""

    reply = HandLimitsReply
    reads = True


HAND_COMMANDS = (Move, MovePulses, HandStop, HandWaitStop, HandGetState, HandLimits, Acquire, Release)
HandCommand = Move | MovePulses | HandStop | HandWaitStop | HandGetState | HandLimits | Acquire | Release

HAND = DeviceCommands("hand", HandCommand, HAND_COMMANDS, stop=HandStop)
