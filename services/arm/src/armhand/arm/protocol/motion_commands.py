"""MOV, MVS and the arcs: the commands that start a move (EXEC answers on acceptance)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, Literal

from armhand.arm.protocol.command_base import Command, exec_statement, store_normalised
from armhand.arm.protocol.errors import LocalProtocolError
from armhand.arm.protocol.wire_format import check_joint_name, check_position_expression

__all__ = ["ARC_KINDS", "ArcKind", "ArcMove", "Move", "MoveLinear"]

ArcKind = Literal["MVR", "MVR2", "MVR3", "MVC"]
ARC_KINDS = ("MVR", "MVR2", "MVR3", "MVC")


def _motion_target(target: object, allow_joints: bool) -> str:
    if allow_joints and isinstance(target, str) and target.strip().upper().startswith("J"):
        return check_joint_name(target, "target")
    return check_position_expression(target, "target")


@dataclass(frozen=True)
class Move(Command):
    """`EXECMOV P1`, `EXECMOV P1*P3`, `EXECMOV P_CURR*P9`, `EXECMOV J1`: joint interpolation."""

    target: str
    starts_motion: ClassVar[bool] = True

    def __post_init__(self) -> None:
        store_normalised(self, "target", _motion_target(self.target, allow_joints=True))
        super().__post_init__()

    def body(self) -> str:
        return exec_statement(f"MOV {self.target}")


@dataclass(frozen=True)
class MoveLinear(Command):
    """`EXECMVS P1`, `EXECMVS P_CURR*P9`: straight-line move."""

    target: str
    starts_motion: ClassVar[bool] = True

    def __post_init__(self) -> None:
        store_normalised(self, "target", _motion_target(self.target, allow_joints=False))
        super().__post_init__()

    def body(self) -> str:
        return exec_statement(f"MVS {self.target}")


@dataclass(frozen=True)
class ArcMove(Command):
    """`EXECMVR P1,P2,P3` and MVR2 / MVR3 (P2 = centre) / MVC (full circle)."""

    kind: ArcKind
    start: str
    via: str
    end: str
    starts_motion: ClassVar[bool] = True

    def __post_init__(self) -> None:
        kind = self.kind.upper() if isinstance(self.kind, str) else self.kind
        if kind not in ARC_KINDS:
            raise LocalProtocolError(f"arc kind must be one of {', '.join(ARC_KINDS)}, got {self.kind!r}")
        store_normalised(self, "kind", kind)
        for field in ("start", "via", "end"):
            store_normalised(self, field, check_position_expression(getattr(self, field), f"arc {field}"))
        super().__post_init__()

    def body(self) -> str:
        return exec_statement(f"{self.kind} {self.start},{self.via},{self.end}")
