"""DSTATE, PPOSF, JPOSF, ERROR, ERRORMES: the queries, each with its typed result."""

from __future__ import annotations

import operator
from dataclasses import dataclass
from typing import ClassVar

from armhand.arm.protocol.command_base import EDIT_SLOT, Command, store_normalised
from armhand.arm.protocol.errors import LocalProtocolError
from armhand.arm.protocol.replies import (
    AlarmReport,
    ControllerState,
    ErrorMessage,
    JointsReport,
    PositionReport,
    Reply,
    parse_alarm,
    parse_error_message,
    parse_joints,
    parse_position,
    parse_state,
)

__all__ = ["QueryAlarm", "QueryErrorMessage", "QueryJoints", "QueryPosition", "QueryState"]


@dataclass(frozen=True)
class QueryState(Command):
    """DSTATE: servo, running, operation right, stop state, pending error."""

    def body(self) -> str:
        return "DSTATE"

    def result(self, reply: Reply) -> ControllerState | None:
        return parse_state(reply.text) if reply.ok else None


@dataclass(frozen=True)
class QueryPosition(Command):
    """PPOSF (on the edit slot, as the toolbox did): the current tool pose and FL1."""

    slot: ClassVar[int] = EDIT_SLOT

    def body(self) -> str:
        return "PPOSF"

    def result(self, reply: Reply) -> PositionReport | None:
        return parse_position(reply.text) if reply.ok else None


@dataclass(frozen=True)
class QueryJoints(Command):
    """JPOSF (on the edit slot): the current joint angles."""

    slot: ClassVar[int] = EDIT_SLOT

    def body(self) -> str:
        return "JPOSF"

    def result(self, reply: Reply) -> JointsReport | None:
        return parse_joints(reply.text) if reply.ok else None


@dataclass(frozen=True)
class QueryAlarm(Command):
    """ERROR: the pending alarm's number and level, if any."""

    def body(self) -> str:
        return "ERROR"

    def result(self, reply: Reply) -> AlarmReport | None:
        return parse_alarm(reply.text) if reply.ok else None


@dataclass(frozen=True)
class QueryErrorMessage(Command):
    """`ERRORMES<no.>`: the controller's text for an error number."""

    no: int

    def __post_init__(self) -> None:
        try:
            no = None if isinstance(self.no, bool) else operator.index(self.no)
        except TypeError:
            no = None
        if no is None or not 0 < no <= 9999:
            raise LocalProtocolError(f"an error number is an integer 1..9999, got {self.no!r}")
        store_normalised(self, "no", no)
        super().__post_init__()

    def body(self) -> str:
        return f"ERRORMES{self.no}"

    def result(self, reply: Reply) -> ErrorMessage | None:
        return parse_error_message(self.no, reply.text) if reply.ok else None
