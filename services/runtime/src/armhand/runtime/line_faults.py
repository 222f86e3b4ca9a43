"""Fault switches for the device simulators: what a bad cable, a hung or a confused device
does to a serial line, on demand.

    drop      the device vanishes (the pty closes, as when the USB cable is pulled);
              clearing it brings the device back on the same link path
    mute      the device reads but never answers (hung firmware)
    garbage   every answer byte is replaced by noise (CRs stay: the framing survives)
    truncate  answers stop halfway (the rest, and the terminator, are lost)
    slow      the device's output runs `factor` times slower than the baud rate says

Each switch acts on the bytes at the pty, below the simulator's own parser and above
the pacing, so the driver meets the fault exactly as it would on a real line. A
simulator adds device-specific faults (the CR1's alarm) on top of `FaultSwitches`.
"""

from __future__ import annotations

import random
from typing import TYPE_CHECKING, Protocol

__all__ = ["LINE_FAULTS", "FaultSwitches", "LineFaults", "UnknownFault"]

LINE_FAULTS = ("drop", "mute", "garbage", "truncate", "slow")


class UnknownFault(ValueError):
    pass


class LineFaults:
    """The output side of the switches; PtyLink runs every answer through `outgoing`."""

    def __init__(self, seed: int | None = None) -> None:
        self.mute = False
        self.garbage = False
        self.truncate = False
        self.slow_factor = 1.0  # set through PtyLink.set_output_slowdown, which also paces by it
        self._random = random.Random(seed)

    def outgoing(self, data: bytes) -> bytes:
        if self.mute:
            return b""
        if self.truncate:
            data = data[: len(data) // 2]
        if self.garbage:
            # High-bit noise is what a line at the wrong speed or with a bad ground shows;
            # CRs stay where they were so a line-framed driver still sees "lines".
            data = bytes(b if b == 0x0D else self._random.randint(0x80, 0xFE) for b in data)
        return data


class _SimulatorLink(Protocol):
    faults: LineFaults

    def set_output_slowdown(self, factor: float) -> None: ...


class FaultSwitches:
    """Mixin for a simulator with a `_link` (PtyLink) and `start()` / `stop()`."""

    _link: _SimulatorLink
    _dropped: bool = False
    # start() and stop() come from the simulator itself: no stubs here, so a simulator
    # without them fails loudly instead of silently not dropping its line.
    if TYPE_CHECKING:

        async def start(self) -> None: ...

        async def stop(self) -> None: ...

    @property
    def faults(self) -> list[str]:
        """The faults switched on now, e.g. ['mute', 'slow x10']."""
        line = self._link.faults
        on = [name for name in ("mute", "garbage", "truncate") if getattr(line, name)]
        if line.slow_factor != 1.0:
            on.append(f"slow x{line.slow_factor:g}")
        return (["drop"] if self._dropped else []) + on

    async def inject(self, fault: str, value: float | None = None) -> None:
        """Switch a fault on (`value`: the slowdown factor for 'slow', default 10)."""
        line = self._link.faults
        if fault == "drop":
            if not self._dropped:
                self._dropped = True
                await self.stop()
        elif fault in ("mute", "garbage", "truncate"):
            setattr(line, fault, True)
        elif fault == "slow":
            factor = 10.0 if value is None else float(value)
            if not factor >= 1.0:
                raise UnknownFault(f"slow takes a factor >= 1 (how many times slower), got {value!r}")
            self._link.set_output_slowdown(factor)
        else:
            raise UnknownFault(f"unknown fault {fault!r}; known: {', '.join(self.fault_kinds())}")

    async def clear(self, fault: str | None = None) -> None:
        """Switch one fault (or, with None, every fault) off; 'drop' reopens the device."""
        kinds = self.fault_kinds() if fault is None else (fault,)
        for kind in kinds:
            if kind not in self.fault_kinds():
                raise UnknownFault(f"unknown fault {kind!r}; known: {', '.join(self.fault_kinds())}")
            if kind == "drop" and self._dropped:
                self._dropped = False
                await self.start()
            elif kind in ("mute", "garbage", "truncate"):
                setattr(self._link.faults, kind, False)
            elif kind == "slow":
                self._link.set_output_slowdown(1.0)
            else:
                await self._clear_device_fault(kind)

    def fault_kinds(self) -> tuple[str, ...]:
        return LINE_FAULTS

    async def _clear_device_fault(self, kind: str) -> None:
        """Device-specific faults (none here) are cleared by the device's own means."""
