"""Sending a command's controller lines on its behalf: the link must be up, the reply comes
only after the controller answered, and every failure becomes a refusal with a reason.

A STOP, whoever sends it, takes the line's STOP lane (see runtime.line_arbiter). A move is
stoppable: a STOP that asks for the line after the move was asked for drops it (`busy`),
whether it still waited for the line or held it for a synchronised start.

Literal assignments the controller accepted are remembered in the variable mirror here,
so no code path can set a variable without the server knowing its value."""

from __future__ import annotations

import asyncio
from collections.abc import Sequence

from armhand.arm.protocol import Command, Stop
from armhand.arm.server.line import Answer, ControllerLine, GarbledAnswer
from armhand.arm.server.model import ArmModel
from armhand.arm.server.motion_tracker import MotionTracker
from armhand.arm.server.refusals import controller_refusal, line_failure
from armhand.arm.server.targets import VariableMirror
from armhand.runtime import Refused
from armhand.runtime.device_link import NotConnected, StoppedFirst
from armhand.runtime.serial_link import SerialTimeout

__all__ = ["ArmRequests"]


class ArmRequests:
    def __init__(self, line: ControllerLine, model: ArmModel, tracker: MotionTracker, mirror: VariableMirror) -> None:
        self.line = line
        self.model = model
        self.tracker = tracker
        self.mirror = mirror

    def require_link(self, what: str) -> None:
        if not self.line.connected:
            raise Refused("not_ready", f"the CR1 is not connected ({self.line.reason}); {what} was not sent")

    @property
    def stops(self) -> int:
        """The line's STOP count: a move asked for at this count passes it as `since_stop`."""
        return self.line.stops

    async def send(self, commands: Sequence[Command], what: str, *, start_at: float | None = None,
                   since_stop: int | None = None) -> list[Answer]:
        """Send `commands` in turn (no poll between them); all answers, or the refusal of
        the first one the controller refused. `start_at`: see ControllerLine.ask_in_turn.
        With a move among them, `since_stop` is the `stops` count when the move was asked
        for (default: now); a STOP since then refuses it `busy` before its statement goes out."""
        self.require_link(what)
        since = None
        if any(command.starts_motion for command in commands):
            since = self.stops if since_stop is None else since_stop
        try:
            if len(commands) == 1 and isinstance(commands[0], Stop):
                answers = [await self.line.stop(commands[0])]
            elif len(commands) == 1 and start_at is None and since is None:
                answers = [await self.line.ask(commands[0])]
            else:
                answers = await self.line.ask_in_turn(commands, start_at=start_at, since=since)
        except StoppedFirst as stopped:
            self._record(stopped.done)
            raise Refused("busy", f"a stop came first: {what} was dropped before its move went out; "
                                  "nothing moved (send it again to move)") from None
        except (NotConnected, SerialTimeout, GarbledAnswer) as error:
            raise line_failure(error, what, sent=not isinstance(error, NotConnected)) from None
        self._record(answers)
        last = answers[-1]
        if not last.ok:
            no = last.reply.error_no or 0
            alarm = self.model.alarm
            pending = "" if alarm is None else f"{alarm.no} {alarm.message}".strip()
            raise controller_refusal(last, await self.line.error_text(no), pending)
        return answers

    def _record(self, answers: Sequence[object]) -> None:
        for answer in answers:
            if isinstance(answer, Answer) and answer.ok:
                self.mirror.record(answer.command)

    async def query(self, command: Command, what: str) -> Answer:
        return (await self.send([command], what))[-1]

    async def wait_idle(self, timeout_s: float, what: str) -> None:
        """Until the running move has ended (see MotionTracker); refused `timeout` after
        `timeout_s`, `not_ready` if the link goes away meanwhile."""
        try:
            async with asyncio.timeout(timeout_s):
                while True:
                    self.require_link(what)
                    if not self.tracker.moving:
                        return
                    await self.tracker.idle.wait()
                    await asyncio.sleep(0)  # let a link-loss callback land before re-checking
        except TimeoutError:
            raise Refused("timeout", f"the arm was still moving after {timeout_s:g} s; {what} gave up") from None
