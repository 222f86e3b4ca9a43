"""Setting P (pose) and J (joint) variables on the controller: literals and copies."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from armhand.arm.protocol.command_base import Command, exec_statement, store_normalised
from armhand.arm.protocol.wire_format import (
    check_assignable_name,
    check_flag1,
    check_joint_name,
    check_position_expression,
    check_position_name,
    check_vector,
    format_checked_vector,
    format_flags,
)

__all__ = ["CopyJoints", "CopyPosition", "SetJoints", "SetPosition"]


@dataclass(frozen=True)
class SetPosition(Command):
    """`EXECP1=(x,y,z,a,b,c)(FL1,0)`: a pose literal, FL1 optional."""

    name: str
    pose: Sequence[float]
    flag1: int | None = None

    def __post_init__(self) -> None:
        store_normalised(self, "name", check_assignable_name(check_position_name(self.name), "position variable"))
        store_normalised(self, "pose", check_vector(self.pose, "pose"))
        if self.flag1 is not None:
            store_normalised(self, "flag1", check_flag1(self.flag1))
        super().__post_init__()

    def body(self) -> str:
        flags = "" if self.flag1 is None else format_flags(self.flag1)
        return exec_statement(f"{self.name}={format_checked_vector(self.pose)}{flags}")


@dataclass(frozen=True)
class CopyPosition(Command):
    """`EXECP0=P_CURR`, `EXECP2=P1*P3`: a position variable from another or a product."""

    name: str
    source: str

    def __post_init__(self) -> None:
        store_normalised(self, "name", check_assignable_name(check_position_name(self.name), "position variable"))
        store_normalised(self, "source", check_position_expression(self.source, "source"))
        super().__post_init__()

    def body(self) -> str:
        return exec_statement(f"{self.name}={self.source}")


@dataclass(frozen=True)
class SetJoints(Command):
    """`EXECJ1=(q1,...,q6)`: a joint literal in degrees (limits are checked on the move)."""

    name: str
    q: Sequence[float]

    def __post_init__(self) -> None:
        store_normalised(self, "name", check_assignable_name(check_joint_name(self.name), "joint variable"))
        store_normalised(self, "q", check_vector(self.q, "q"))
        super().__post_init__()

    def body(self) -> str:
        return exec_statement(f"{self.name}={format_checked_vector(self.q)}")


@dataclass(frozen=True)
class CopyJoints(Command):
    """`EXECJ0=J_CURR`: a joint variable from another one."""

    name: str
    source: str

    def __post_init__(self) -> None:
        store_normalised(self, "name", check_assignable_name(check_joint_name(self.name), "joint variable"))
        store_normalised(self, "source", check_joint_name(self.source, "source"))
        super().__post_init__()

    def body(self) -> str:
        return exec_statement(f"{self.name}={self.source}")
