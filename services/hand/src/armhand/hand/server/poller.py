"""Polling the SSC-32 for the state, as often as the line allows up to `state_hz`.

A cycle is one exchange: `Q` and one `QP` line for the 16 hand channels (17 answer bytes);
one HandState goes out after each. A command does not wait for it: it is written right
behind the poll's lines while their answer arrives (see line). Before each cycle the
poller keeps off the line if a synchronised start would find the exchange still on it
(see start_window).

The handshake on connect asks VER, Q and QP: a port with nothing (or something else)
behind it never counts as connected."""

from __future__ import annotations

import asyncio
from collections.abc import Callable

from armhand.hand.server.line import HandLine
from armhand.hand.server.model import HandModel
from armhand.runtime.device_link import NotConnected
from armhand.runtime.logs import EventLog
from armhand.runtime.serial_link import SerialLink, SerialTimeout

__all__ = ["HandPoller"]

_IDLE_WHILE_DISCONNECTED_S = 0.2
_AFTER_FAILED_POLL_S = 0.05
# Beyond the poll's wire time: the answer's way through the pty or USB adapter, and the loop.
_EXCHANGE_MARGIN_S = 0.002


class HandPoller:
    def __init__(self, line: HandLine, model: HandModel, *, publish: Callable[[], None], log: EventLog,
                 state_hz: float) -> None:
        self.line = line
        self.model = model
        self._publish = publish
        self._log = log
        self.period_s = 1.0 / state_hz
        self.exchange_s = line.poll_exchange_s(model.channels) + _EXCHANGE_MARGIN_S

    async def handshake(self, link: SerialLink) -> None:
        version = await self.line.version(link)
        moving, pulses = await self.line.query(link, self.model.channels)
        self.model.connected(version, moving, pulses)

    async def cycle(self) -> tuple[float, bool, dict[int, int]]:
        """One poll, after any synchronised start it would be in the way of: (asked at, moving, pulses)."""
        await self.line.starts.keep_clear(self.exchange_s)
        asked_at = asyncio.get_running_loop().time()
        moving, pulses = await self.line.poll(self.model.channels)
        return asked_at, moving, pulses

    async def run(self) -> None:
        loop = asyncio.get_running_loop()
        while True:
            started = loop.time()
            if not self.line.connected:
                self._publish()
                await asyncio.sleep(_IDLE_WHILE_DISCONNECTED_S)
                continue
            try:
                asked_at, moving, pulses = await self.cycle()
            except (NotConnected, SerialTimeout, ValueError) as error:
                self._log.debug("poll_failed", error=str(error))
                await asyncio.sleep(_AFTER_FAILED_POLL_S)
                continue
            # A Q asked before our latest command reached the controller says nothing of it;
            # nor does one whose answer a command written behind it overtook in the model.
            self.model.polled(asked_at, moving, pulses, superseded=self.line.command_written_at >= asked_at)
            self._publish()
            await asyncio.sleep(max(0.0, self.period_s - (loop.time() - started)))
