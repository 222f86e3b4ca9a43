"""Events published on P/arm/event, P/hand/event, P/coord/event."""

from __future__ import annotations

from typing import Any, Literal

import msgspec

from armhand.schemas.common import Message

EventKind = Literal[
    "accepted", "started", "done", "stopped", "refused", "error", "alarm", "alarm_reset",
    "connected", "disconnected", "lease", "progress", "aborted",
    "fault", "fault_cleared",  # extension: the device's line health (LineHealth)
]  # fmt: skip
Level = Literal["debug", "info", "warning", "error"]


class Event(Message, kw_only=True):
    kind: EventKind
    level: Level = "info"
    message: str = ""
    op: str | None = None
    data: dict[str, Any] = msgspec.field(default_factory=dict)
