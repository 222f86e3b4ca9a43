"""A device's command set: the one description its server dispatches from, its client builds
requests from and its command line is derived from."""

from __future__ import annotations

import typing
from dataclasses import dataclass, field
from typing import Any

from armhand.schemas.common import Command

__all__ = ["DeviceCommands"]


@dataclass(frozen=True)
class DeviceCommands:
    """`union` is the tagged union the server decodes; `commands` the same structs in the
    order help texts list them; `stop` the op that stops the device (it stays open to
    everyone, and a lost lease holder's device gets it)."""

    device: str
    union: Any
    commands: tuple[type[Command], ...]
    stop: type[Command]
    by_op: dict[str, type[Command]] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        members = set(typing.get_args(self.union))
        if members != set(self.commands):
            raise TypeError(f"{self.device}: the command union and the command list differ: "
                            f"{sorted(c.__name__ for c in members ^ set(self.commands))}")
        if self.stop not in members:
            raise TypeError(f"{self.device}: the stop op {self.stop.__name__} is not in the command union")
        object.__setattr__(self, "by_op", {c.op_name(): c for c in self.commands})

    @property
    def ops(self) -> tuple[str, ...]:
        return tuple(self.by_op)

    @property
    def motions(self) -> tuple[type[Command], ...]:
        return tuple(c for c in self.commands if c.motion)

    @property
    def reads(self) -> tuple[type[Command], ...]:
        return tuple(c for c in self.commands if c.reads)

    @property
    def open_ops(self) -> tuple[str, ...]:
        """What a caller without an identity may still send where identities are required:
        the stop and the reads."""
        return tuple(c.op_name() for c in (self.stop, *self.reads))

    def build(self, op: str, **fields: Any) -> Command:
        """The command struct for `op` (KeyError naming the accepted ops if unknown). The
        struct is not validated yet: `armhand.schemas.codec.checked` does that."""
        try:
            kind = self.by_op[op]
        except KeyError:
            raise KeyError(f"the {self.device} has no op {op!r}; accepted: {', '.join(self.ops)}") from None
        return kind(**fields)
