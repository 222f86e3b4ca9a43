"""What the SSC-32 answers: `Q` -> one byte `.` (idle) or `+` (moving); each `QP<ch>` -> one
binary byte = pulse width / 10; `VER` -> text ending in CR. Moves and `STOP` answer nothing."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

__all__ = ["MovingReply", "PulsesReply", "Reply", "VersionReply"]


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
