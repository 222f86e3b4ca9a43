"""Polling the SSC-32 for the state, as often as the line allows up to `state_hz`.

A poll is a full or a light one (see poll_plan: QP for the 16 hand channels in short lines
and a Q, or at rest one QP and a Q); one HandState goes out after each. When `state_hz`
asks for more than one poll's time allows, the next poll goes out right behind the one
before, while its answer comes back (see poll_stream). A command does not wait for a
poll: it is written right behind the poll's lines handed over so far, cutting it (see
line). The poller keeps off the line while a synchronised start would find a poll still
on it (see start_window).

The handshake on connect asks VER, Q and QP: a port with nothing (or something else)
behind it never counts as connected."""

from __future__ import annotations

import asyncio
from collections.abc import Callable

from armhand.hand.server.line import HandLine
from armhand.hand.server.model import HandModel
from armhand.hand.server.poll_plan import PollPlan
from armhand.hand.server.poll_request import PollRequest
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
        self.plan = PollPlan(model.channels, line.framing.char_time_s)
        # A synchronised start keeps off the longest poll (the kind is chosen after the wait).
        self.exchange_s = self.plan.cycle_chars(full=True) * line.framing.char_time_s + _EXCHANGE_MARGIN_S
        self._asked_at = 0.0  # loop time the latest poll was asked

    async def handshake(self, link: SerialLink) -> None:
        version = await self.line.version(link)
        moving, pulses = await self.line.query(link, self.plan.full_request)
        self.plan.restart()
        self.model.connected(version, bool(moving), pulses)

    async def run(self) -> None:
        try:
            await self._poll_forever()
        finally:
            self.line.close()

    async def _poll_forever(self) -> None:
        loop = asyncio.get_running_loop()
        # Polls are due on a fixed grid of `period_s`: a sleep wakes up to a millisecond late
        # (epoll's resolution), and counting each period from the last poll would lose that
        # every cycle (86 states/s for 100 asked, measured here).
        due = loop.time()
        while True:
            if not self.line.connected:
                self._publish()
                await asyncio.sleep(_IDLE_WHILE_DISCONNECTED_S)
                continue
            # Off the line while a synchronised start would find a poll still on it.
            await self.line.starts.keep_clear(self.exchange_s)
            self._asked_at = loop.time()
            request = self.plan.next(moving=self.model.moving, command_written_at=self.line.command_written_at)
            try:
                await self.line.poll(request, self._took, self._follow)
            except (NotConnected, SerialTimeout, ValueError) as error:
                self.plan.failed()
                self._log.debug("poll_failed", error=str(error))
                await asyncio.sleep(_AFTER_FAILED_POLL_S)
                continue
            now = loop.time()
            # Behind by more than a period (a stall, polls back to back): start the grid again.
            due = max(due + self.period_s, now - self.period_s)
            if due > now:  # at the line's own pace no sleep: the exchange gave the loop its turns
                await asyncio.sleep(due - now)

    def _follow(self, at: float) -> PollRequest | None:
        """The next poll to begin right behind the one going out, its first byte at `at`;
        None while the state rate, a synchronised start or a suspect line says no."""
        take = self.line.starts.next_take()
        if at - self._asked_at < self.period_s or self.plan.suspect or (take is not None
                                                                      and take <= at + self.exchange_s):
            return None
        self._asked_at = at
        return self.plan.next(moving=self.model.moving, command_written_at=self.line.command_written_at)

    def _took(self, request: PollRequest, asked_at: float, moving: bool | None, pulses: dict[int, int]) -> None:
        # A Q asked before our latest command reached the controller says nothing of it;
        # nor does one whose answer a command written behind it overtook in the model,
        # nor a poll that command cut before its Q.
        superseded = self.line.command_written_at >= asked_at or moving is None
        took_s = asyncio.get_running_loop().time() - asked_at
        self.plan.took(request, asked_at, pulses, self.model.pulses, superseded=superseded, took_s=took_s)
        self.model.polled(asked_at, bool(moving), pulses, superseded=superseded)
        self._publish()
