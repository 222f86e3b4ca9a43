"""Operation right, servo power, STOP and alarm reset: the commands without arguments."""

from __future__ import annotations

from dataclasses import dataclass

from armhand.arm.protocol.command_base import Command

__all__ = ["Control", "ResetAlarm", "Servo", "Stop"]


@dataclass(frozen=True)
class Control(Command):
    """CNTLON / CNTLOFF: take or release the operation right."""

    on: bool

    def body(self) -> str:
        return "CNTLON" if self.on else "CNTLOFF"


@dataclass(frozen=True)
class Servo(Command):
    """SRVON / SRVOFF: servo power."""

    on: bool

    def body(self) -> str:
        return "SRVON" if self.on else "SRVOFF"


@dataclass(frozen=True)
class Stop(Command):
    """STOP: stop the running move (served even while one runs)."""

    def body(self) -> str:
        return "STOP"


@dataclass(frozen=True)
class ResetAlarm(Command):
    """RSTALRM: clear a pending alarm."""

    def body(self) -> str:
        return "RSTALRM"
