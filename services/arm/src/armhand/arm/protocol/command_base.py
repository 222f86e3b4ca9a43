"""What every R-protocol command shares: its line frame, its slot, its typed result.

A command validates itself when built: an instance that exists is one the controller
accepts syntactically, so `Move("X1")` or `SetPosition("P1", [nan, ...])` raise
`LocalProtocolError` and nothing reaches the wire. `command.encode()` gives the bytes;
`command.result(reply)` reads a successful answer into the query's typed result.
"""

from __future__ import annotations

from typing import ClassVar

from armhand.arm.protocol.replies import Reply
from armhand.arm.protocol.wire_format import ROBOT_NUMBER, frame_line

__all__ = ["EDIT_SLOT", "EXECUTION_SLOT", "Command", "exec_statement", "store_normalised"]

EXECUTION_SLOT = 1
EDIT_SLOT = 9  # the toolbox read PPOSF/JPOSF here; queries work on either slot


def store_normalised(instance: object, field: str, value: object) -> None:
    object.__setattr__(instance, field, value)  # frozen dataclasses store the normalised value


class Command:
    """Base of every command. `slot` is the R-protocol task slot of the line."""

    slot: ClassVar[int] = EXECUTION_SLOT
    starts_motion: ClassVar[bool] = False  # EXEC answers on acceptance; poll DSTATE for the end

    def body(self) -> str:
        raise NotImplementedError

    def encode(self, robot: int = ROBOT_NUMBER) -> bytes:
        """`1;1;<body>` CR."""
        if robot == ROBOT_NUMBER:
            line = self.__dict__.get("_line")
            if line is not None:
                return line
        return frame_line(self.body(), self.slot, robot)

    def result(self, reply: Reply) -> object | None:
        """The typed result of a successful answer; None for commands that only acknowledge."""
        return None

    def __post_init__(self) -> None:
        # The line is built once, here: an over-long command fails at construction, and the
        # move path does not format its numbers again when it sends them.
        store_normalised(self, "_line", frame_line(self.body(), self.slot, ROBOT_NUMBER))


def exec_statement(statement: str) -> str:
    return "EXEC" + statement
