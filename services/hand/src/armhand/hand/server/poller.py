"""Polling the SSC-32 for the state, as often as the line allows up to `state_hz`.

A cycle is `Q` + `QP<ch>...` for the 16 hand channels (17 reply bytes), asked in short
exchanges of POLL_CHUNK channels so that a command waits for at most one of them (not a
whole 16-channel QP line); one HandState goes out after each cycle.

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

__all__ = ["POLL_CHUNK", "HandPoller"]

POLL_CHUNK = 8  # channels per QP exchange: at 115200 a command waits <= ~4 ms for the line
_IDLE_WHILE_DISCONNECTED_S = 0.2
_AFTER_FAILED_POLL_S = 0.05


class HandPoller:
    def __init__(self, line: HandLine, model: HandModel, *, publish: Callable[[], None], log: EventLog,
                 state_hz: float) -> None:
        self.line = line
        self.model = model
        self._publish = publish
        self._log = log
        self.period_s = 1.0 / state_hz

    async def handshake(self, link: SerialLink) -> None:
        version = await self.line.version(link)
        moving, pulses = await self.line.query(link, self.model.channels)
        self.model.connected(version, bool(moving), pulses)

    async def cycle(self) -> tuple[bool, dict[int, int]]:
        pulses: dict[int, int] = {}
        moving = False
        channels = self.model.channels
        for i in range(0, len(channels), POLL_CHUNK):
            first = i == 0
            chunk_moving, chunk_pulses = await self.line.poll(channels[i : i + POLL_CHUNK], with_moving=first)
            moving = bool(chunk_moving) if first else moving
            pulses.update(chunk_pulses)
        return moving, pulses

    async def run(self) -> None:
        loop = asyncio.get_running_loop()
        while True:
            started = loop.time()
            if not self.line.connected:
                self._publish()
                await asyncio.sleep(_IDLE_WHILE_DISCONNECTED_S)
                continue
            try:
                moving, pulses = await self.cycle()
            except (NotConnected, SerialTimeout, ValueError) as error:
                self._log.debug("poll_failed", error=str(error))
                await asyncio.sleep(_AFTER_FAILED_POLL_S)
                continue
            # A Q asked before our latest command reached the controller says nothing of it.
            self.model.polled(started, moving, pulses)
            self._publish()
            await asyncio.sleep(max(0.0, self.period_s - (loop.time() - started)))
