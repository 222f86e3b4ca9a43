"""The hand's ops, one method per op of schemas.hand.HAND, each answering with its
command's reply struct (the lease ops are the skeleton's).

Every command is checked before the wire: a refused move sends nothing. A move that the
board took is announced `accepted` (its ms, channels and clamped joints), then `started`;
the poller's `done` or a stop's `stopped` ends it.

A timed move (ms > 0, or a start_at) of a servo with no known position is refused
`not_ready`: the board would ignore its time and the servo would jump. `home` positions
every servo first, with one move without a time."""

from __future__ import annotations

import asyncio
import math
from collections.abc import Callable, Iterable, Mapping

import numpy as np

from armhand.hand.protocol import GroupMove
from armhand.hand.server.line import HandLine
from armhand.hand.server.model import HandModel
from armhand.runtime import Refused
from armhand.runtime.logs import EventLog
from armhand.schemas import hand as msg
from armhand.schemas.arm import WAIT_MODE_LIMIT_S

__all__ = ["DEFAULT_MS", "HandOps"]

DEFAULT_MS = 1000
Emit = Callable[..., None]


class HandOps:
    def __init__(self, line: HandLine, model: HandModel, *, emit: Emit, log: EventLog,
                 default_ms: int = DEFAULT_MS) -> None:
        self.line, self.model = line, model
        self.cal = model.cal
        self._emit, self._log = emit, log
        self.default_ms = default_ms

    # -- moves ----------------------------------------------------------------------------

    async def move(self, command: msg.Move) -> msg.HandMoveReply:
        q = np.array([[math.nan if v is None else v for v in row] for row in command.q], dtype=float)
        check = self.cal.check_joints(q, clamp=command.clamp)
        if not check.ok:
            raise Refused("out_of_range", check.describe() + "; pass clamp: true to move to the range ends instead")
        clamped = [
            msg.Clamped(finger=c.finger, joint=c.joint, asked=c.angle_deg, used=c.clamped_deg) for c in check.clamped
        ]
        if not check.pulses:  # every joint NaN: MOVEHAND leaves all of them
            self._accepted("move", {}, 0, clamped)
            return msg.HandMoveReply(clamped=clamped, ms=0)
        ms = self.default_ms if command.ms is None else command.ms
        timed = ms > 0 or command.start_at is not None
        self.line.require()
        self._require_positioned(check.pulses, timed)
        await self._gate(command.mode)
        self._require_positioned(check.pulses, timed)  # the board may have been lost while it waited
        await self._send("move", GroupMove.from_pulses(check.pulses, time_ms=ms), clamped, command.start_at)
        return msg.HandMoveReply(clamped=clamped, ms=ms)

    async def move_pulses(self, command: msg.MovePulses) -> msg.HandMoveReply:
        pulses = {int(ch): pw for ch, pw in command.pw.items()}
        for channel, pulse in sorted(pulses.items()):
            joint = self.cal.joint_of(channel)
            if joint is None:
                wired = ", ".join(map(str, self.model.channels))
                raise Refused("out_of_range", f"channel {channel} is not wired to the hand; hand channels are {wired}")
            lo, hi = self.cal.pulse_range(joint.finger, joint.joint)
            if not lo <= pulse <= hi:
                raise Refused(
                    "out_of_range", f"channel {channel} ({joint}): {pulse} us asked, its servo takes {lo}..{hi} us"
                )
        self.line.require()
        self._require_positioned(pulses, command.ms > 0)
        await self._gate(None)
        await self._send("move_pulses", GroupMove.from_pulses(pulses, time_ms=command.ms), [])
        return msg.HandMoveReply(ms=command.ms)

    async def home(self, command: msg.HandHome) -> msg.HandHomeReply:
        home = self.cal.home_deg
        pulses = self.cal.check_joints(home).pulses  # checked when the calibration was loaded
        self.line.require()
        await self._gate(command.mode)
        positioned = self.model.servos(self.model.unpositioned & set(pulses))
        ms = self.model.travel_ms(pulses)
        await self._send("home", GroupMove.from_pulses(pulses), [], hold_ms=ms)
        return msg.HandHomeReply(q=home.tolist(), channels=sorted(pulses), positioned=positioned, ms=ms)

    def _require_positioned(self, channels: Iterable[int], timed: bool) -> None:
        unknown = self.model.unpositioned.intersection(channels)
        if timed and unknown:
            raise Refused("not_ready", msg.unpositioned_refusal(self.model.servos(unknown)) + "; nothing was sent")

    async def _gate(self, mode: str | None) -> None:
        """mode None refuses while moving; 'wait' waits for the move to end; 'now' goes
        ahead: a new SSC-32 group move starts from where the servos are."""
        if not self.model.moving or mode == "now":
            return
        if mode == "wait":
            generation = self.model.stop_generation
            await self._wait_idle(WAIT_MODE_LIMIT_S)
            if generation != self.model.stop_generation:
                raise Refused(
                    "busy",
                    "a stop cancelled this move while it waited for the running one (mode 'wait'); nothing was sent",
                )
            return
        raise Refused("busy", "the hand is moving; send mode 'now' to pre-empt the move or 'wait' to queue after it")

    async def _send(self, op: str, move: GroupMove, clamped: list[msg.Clamped], start_at: float | None = None,
                    *, hold_ms: int = 0) -> None:
        """`hold_ms`: a move without a time, which the servos make at their own speed in up to that long."""
        moving = await self.line.send_move(move, start_at)
        pulses = {servo.channel: servo.pulse_us for servo in move.servos}
        self.model.move_sent(op, pulses, moving, asyncio.get_running_loop().time(), hold_ms=hold_ms)
        ms = move.time_ms or hold_ms
        untimed = move.time_ms is None
        self._accepted(op, pulses, ms, clamped, untimed=untimed)
        self._emit("started", f"{op}: {_servos_in(len(move.servos), ms, untimed)}", op=op,
                   data={"ms": ms, "channels": list(pulses)})

    def _accepted(self, op: str, pulses: Mapping[int, int], ms: int, clamped: list[msg.Clamped], *,
                  untimed: bool = False) -> None:
        what = _servos_in(len(pulses), ms, untimed) if pulses else "every joint left where it is"
        self._emit("accepted", f"{op}: {what}", op=op,
                   data={"ms": ms, "channels": list(pulses), "clamped": [_plain(c) for c in clamped]})

    # -- the others -----------------------------------------------------------------------

    async def stop(self, _command: msg.HandStop) -> msg.StopReply:
        self.line.require()
        self.model.stop_generation += 1  # moves queued with mode 'wait' are cancelled by a stop
        still_moving = await self.line.send_stop(self.model.channels)
        if still_moving:
            self._log.warning("stop_not_confirmed", detail="Q answered '+' after STOP on every channel")
        was_moving = self.model.stopped(asyncio.get_running_loop().time())
        self._emit("stopped", "hand stopped" + (" mid-move" if was_moving else ""), op="stop",
                   level="warning" if was_moving else "info")
        return msg.StopReply(was_moving=was_moving)

    async def wait_stop(self, command: msg.HandWaitStop) -> msg.HandWaitStopReply:
        self.line.require()
        await self._wait_idle(command.timeout_s)
        return msg.HandWaitStopReply(moving=False)

    async def get_state(self, _command: msg.HandGetState) -> msg.HandStateReply:
        state = self.model.to_state(connected=self.line.connected, fault=self.line.fault)
        return msg.HandStateReply(connected=state.connected, moving=state.moving, q=state.q, pw=state.pw,
                                  fault=state.fault, unpositioned=state.unpositioned,
                                  unpositioned_joints=state.unpositioned_joints)

    async def limits(self, _command: msg.HandLimits) -> msg.HandLimitsReply:
        return msg.HandLimitsReply(lo=self.cal.usable_lo.tolist(), hi=self.cal.usable_hi.tolist(),
                                   home=self.cal.home_deg.tolist())

    async def _wait_idle(self, timeout_s: float) -> None:
        try:
            async with asyncio.timeout(timeout_s):
                await self.model.idle.wait()
        except TimeoutError:
            raise Refused("timeout", f"the hand was still moving after {timeout_s} s") from None


def _servos_in(count: int, ms: int, untimed: bool) -> str:
    if untimed:
        return f"{count} servos without a time (up to {ms} ms at their own speed)"
    return f"{count} servos in {ms} ms"


def _plain(clamped: msg.Clamped) -> dict[str, float]:
    return {"finger": clamped.finger, "joint": clamped.joint, "asked": clamped.asked, "used": clamped.used}
