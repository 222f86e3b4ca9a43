"""Coordinator messages (system.md section 7): sequences, commands, progress."""

from __future__ import annotations

from typing import Annotated

import msgspec
from msgspec import Meta

from armhand.schemas.arm import ArmCommand
from armhand.schemas.common import Command, Message, Reply
from armhand.schemas.hand import HandCommand


class Step(msgspec.Struct, kw_only=True, forbid_unknown_fields=True):
    arm: ArmCommand | None = None
    hand: HandCommand | None = None
    sync: bool | None = None
    """Default true when both parts are present: start together, finish together."""
    settle_ms: Annotated[int, Meta(ge=0, le=600_000)] = 0

    def __post_init__(self) -> None:
        if self.arm is None and self.hand is None:
            raise ValueError("a step needs an arm part, a hand part, or both")


class Sequence(msgspec.Struct, kw_only=True, forbid_unknown_fields=True):
    name: Annotated[str, Meta(min_length=1, max_length=128)]
    steps: Annotated[list[Step], Meta(min_length=1, max_length=10_000)]


class Run(Command, tag="run"):
    sequence: Sequence | None = None
    name: str | None = None

    def __post_init__(self) -> None:
        if (self.sequence is None) == (self.name is None):
            raise ValueError("give exactly one of sequence (a document) and name (a stored sequence)")


class CoordStop(Command, tag="stop"):
    pass


class CoordStatus(Command, tag="status"):
    pass


CoordCommand = Run | CoordStop | CoordStatus
COORD_COMMANDS = (Run, CoordStop, CoordStatus)


class CoordState(Message, kw_only=True):
    state: str = "idle"
    """idle, validating, running, done, aborted"""
    sequence: str | None = None
    step: int = 0
    steps: int = 0
    elapsed_s: float = 0.0
    remaining_s: float | None = None
    reason: str | None = None


class CoordStatusReply(Reply, kw_only=True):
    state: CoordState
