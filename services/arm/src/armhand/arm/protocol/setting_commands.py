"""Speed parameters (SPD, OVRD, JOVRD, ACCEL) and frames (BASE, TOOL), range-checked."""

from __future__ import annotations

from dataclasses import dataclass

from armhand.arm.protocol.command_base import Command, exec_statement, store_normalised
from armhand.arm.protocol.errors import LocalProtocolError
from armhand.arm.protocol.wire_format import check_position_name, format_parameter

__all__ = ["ACCEL_RANGE", "MAX_SPEED_MM_S", "PERCENT_RANGE", "Acceleration", "Base", "JointOverride",
           "Override", "Speed", "Tool"]

MAX_SPEED_MM_S = 3500.0  # the RV-2A's maximum tool speed: the SPD upper bound
PERCENT_RANGE = (1.0, 100.0)  # OVRD, JOVRD
ACCEL_RANGE = (1.0, 400.0)  # ACCEL, in % (100 % = 0.2 s to full speed)


@dataclass(frozen=True)
class Speed(Command):
    """`EXECSPD 400`: linear tool speed in mm/s (0 < SPD <= 3500)."""

    mm_per_s: float

    def body(self) -> str:
        text = format_parameter(self.mm_per_s, "SPD", 0.0, MAX_SPEED_MM_S)
        if float(self.mm_per_s) == 0.0:  # a move at SPD 0 would never end
            raise LocalProtocolError("SPD must be above 0 mm/s, got 0")
        return exec_statement("SPD " + text)


@dataclass(frozen=True)
class Override(Command):
    """`EXECOVRD 50`: overall speed override in % (1..100)."""

    percent: float

    def body(self) -> str:
        return exec_statement("OVRD " + format_parameter(self.percent, "OVRD", *PERCENT_RANGE))


@dataclass(frozen=True)
class JointOverride(Command):
    """`EXECJOVRD 60`: joint-move speed in % of each joint's maximum (1..100)."""

    percent: float

    def body(self) -> str:
        return exec_statement("JOVRD " + format_parameter(self.percent, "JOVRD", *PERCENT_RANGE))


@dataclass(frozen=True)
class Acceleration(Command):
    """`EXECACCEL 60,70` (or `EXECACCEL 60` for both): % of the default ramp, 1..400."""

    accel: float
    decel: float | None = None

    def body(self) -> str:
        text = format_parameter(self.accel, "ACCEL acceleration", *ACCEL_RANGE)
        if self.decel is not None:
            text += "," + format_parameter(self.decel, "ACCEL deceleration", *ACCEL_RANGE)
        return exec_statement("ACCEL " + text)


@dataclass(frozen=True)
class Base(Command):
    """`EXECBASE P9`; `EXECBASE P_NBASE` resets the base frame to identity."""

    frame: str

    def __post_init__(self) -> None:
        store_normalised(self, "frame", check_position_name(self.frame, "base frame"))
        super().__post_init__()

    def body(self) -> str:
        return exec_statement(f"BASE {self.frame}")


@dataclass(frozen=True)
class Tool(Command):
    """`EXECTOOL P9`; `EXECTOOL P_NTOOL` resets the tool frame to the flange."""

    frame: str

    def __post_init__(self) -> None:
        store_normalised(self, "frame", check_position_name(self.frame, "tool frame"))
        super().__post_init__()

    def body(self) -> str:
        return exec_statement(f"TOOL {self.frame}")
