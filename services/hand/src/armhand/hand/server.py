"""The hand device server: TALOS joints on Zenoh, SSC-32 bytes on the serial line.

Polling: one line `Q` + `QP<ch>...` for the 16 hand channels per cycle (17 reply bytes),
as often as the link allows up to `state_hz`; each cycle publishes a HandState. A joint's
reported angle is its commanded target once QP (10 us resolution) agrees with it, and the
QP value otherwise, so a finished move reads back exactly what was asked.

Every command is validated before the wire: a refused move sends nothing."""

from __future__ import annotations

import asyncio
import math
from typing import Any

import numpy as np

from armhand.hand.calibration import HandCalibration
from armhand.hand.protocol import (
    GroupMove,
    QueryMoving,
    QueryPulses,
    QueryVersion,
    RemoteProtocolError,
    ReplyParser,
    StopServo,
    encode,
)
from armhand.runtime import Node, Refused
from armhand.runtime.device_link import DeviceLink, NotConnected
from armhand.runtime.line_health import emit_line_fault
from armhand.runtime.motion_lease import MotionLease
from armhand.runtime.serial_link import LineFraming, SerialLink, SerialTimeout
from armhand.runtime.sync_start import check_start_at, sleep_until_send
from armhand.schemas import hand as msg
from armhand.schemas import ops_of
from armhand.schemas.events import Event

QP_RESOLUTION_US = 10
POLL_CHUNK = 8  # channels per QP exchange: at 115200 a command waits <= ~4 ms for the line
DEFAULT_MS = 1000
# What an anonymous caller may still send when identities are required: stop and the reads.
_OPEN_OPS = ops_of(msg.HandStop, msg.HandWaitStop, msg.HandGetState, msg.HandLimits)


class HandServer:
    def __init__(self, node: Node, port: str, calibration: HandCalibration, *, baud: int = 115200,
                 state_hz: float = 100.0, default_ms: int = DEFAULT_MS, require_identity: bool = False) -> None:
        self.node = node
        self.cal = calibration
        self.channels = tuple(sorted(calibration.channels))
        self.framing = LineFraming(baud)
        self.link = DeviceLink(
            port,
            self.framing,
            handshake=self._handshake,
            on_change=self._link_changed,
            log=node.log,
            on_fault=self._line_fault,
            answer_errors=(RemoteProtocolError,),
        )
        self.state_period = 1.0 / state_hz
        self.default_ms = default_ms
        self.pulses: dict[int, int] = {}
        self.targets: dict[int, int] = {}
        self.moving = False
        self.version = ""
        self._idle = asyncio.Event()
        self._idle.set()
        self._last_move_sent = 0.0
        self._stop_generation = 0
        self._state_pub = node.publisher(node.keys.hand_state)
        self._event_pub = node.publisher(node.keys.hand_event, reliable=True)
        self.lease = MotionLease(node, "hand", self._lease_lost, emit=self.emit, require_identity=require_identity,
                                 open_ops=_OPEN_OPS)

    # -- lifecycle ----------------------------------------------------------------------

    async def run(self, stop: asyncio.Event) -> None:
        self.lease.start()
        self.node.serve(self.node.keys.hand_cmd, self.handle, msg.HandCommand, ops=ops_of(*msg.HAND_COMMANDS),
                        identity_key=self.node.keys.cmd_as("hand", "*"))
        tasks = [asyncio.create_task(self.link.run()), asyncio.create_task(self._poll_forever())]
        try:
            await stop.wait()
        finally:
            for task in tasks:
                task.cancel()
            _, stuck = await asyncio.wait(tasks, timeout=3.0)
            if stuck:
                self.node.log.error("shutdown_stuck", tasks=len(stuck))

    async def _handshake(self, link: SerialLink) -> None:
        link.discard_input()
        link.write(encode(QueryVersion()))
        reply = await link.read_until(b"\r", timeout=0.3 + self.framing.wire_time_s(40))
        self.version = reply.decode("ascii", "replace").strip()
        moving, pulses = await self._query(link)
        self.pulses = pulses
        # What the servos hold now is the target until someone commands otherwise.
        self.targets = {ch: pw for ch, pw in pulses.items() if pw > 0}
        self._set_moving(moving)

    def _link_changed(self, connected: bool, reason: str) -> None:
        self.emit("connected" if connected else "disconnected", reason, level="info" if connected else "error",
                  data={"version": self.version} if connected else {})
        if not connected:
            self._set_moving(False)
            self.publish_state()

    def _line_fault(self, kind: str | None, message: str | None) -> None:
        emit_line_fault(self.emit, "SSC-32", kind, message)
        self.publish_state()

    # -- polling ------------------------------------------------------------------------

    async def _query(self, link: SerialLink, channels: tuple[int, ...] | None = None,
                     with_moving: bool = True) -> tuple[bool | None, dict[int, int]]:
        parser = ReplyParser()
        channels = self.channels if channels is None else channels
        request = (parser.send(QueryMoving()) if with_moving else b"") + parser.send(QueryPulses(channels))
        link.discard_input()  # late bytes of an exchange that timed out are not this reply
        link.write(request)
        expected = len(channels) + (1 if with_moving else 0)
        answer = await link.read_exactly(expected, timeout=0.2 + 3 * self.framing.wire_time_s(len(request) + expected))
        replies = parser.feed(answer)
        moving = replies[0].moving if with_moving else None
        return moving, dict(replies[-1].pulses)

    async def _poll_cycle(self) -> tuple[bool, dict[int, int]]:
        """One state cycle in a few short exchanges, so that a command waits at most one
        short exchange for the line (not a whole 16-channel QP line)."""
        pulses: dict[int, int] = {}
        moving = False
        for i in range(0, len(self.channels), POLL_CHUNK):
            chunk = self.channels[i : i + POLL_CHUNK]
            first = i == 0

            async def talk(link: SerialLink, chunk=chunk, first=first):
                return await self._query(link, chunk, with_moving=first)

            chunk_moving, chunk_pulses = await self.link.exchange(talk, poll=True)
            moving = chunk_moving if first else moving
            pulses.update(chunk_pulses)
        return bool(moving), pulses

    async def _poll_forever(self) -> None:
        loop = asyncio.get_running_loop()
        while True:
            started = loop.time()
            if not self.link.connected:
                self.publish_state()
                await asyncio.sleep(0.2)
                continue
            try:
                moving, pulses = await self._poll_cycle()
            except (NotConnected, SerialTimeout, ValueError) as error:
                self.node.log.debug("poll_failed", error=str(error))
                await asyncio.sleep(0.05)
                continue
            self.pulses = pulses
            # A Q asked before our latest command reached the controller says nothing of it.
            if started > self._last_move_sent:
                self._set_moving(moving)
            self.publish_state()
            await asyncio.sleep(max(0.0, self.state_period - (loop.time() - started)))

    def _set_moving(self, moving: bool) -> None:
        if self.moving and not moving:
            self.emit("done", "hand move finished", op="move")
        self.moving = moving
        (self._idle.clear if moving else self._idle.set)()

    # -- state ----------------------------------------------------------------------------

    def joint_angles(self) -> np.ndarray:
        shown = {}
        for channel, pulse in self.pulses.items():
            target = self.targets.get(channel)
            if pulse <= 0:
                continue  # servo off or never commanded: no angle
            shown[channel] = target if target is not None and abs(pulse - target) <= QP_RESOLUTION_US else pulse
        angles = self.cal.pulses_by_channel_to_angles(shown)
        angles[0, :4] = 0.0  # fingers 1-4 have no abduction joint: always 0
        return angles

    def state(self) -> msg.HandState:
        return msg.HandState(
            connected=self.link.connected,
            moving=self.moving,
            q=self.joint_angles().tolist(),
            pw={str(ch): int(pw) for ch, pw in self.pulses.items()},
            fault=self.link.health.fault,
        )

    def publish_state(self) -> None:
        self._state_pub.publish(self.state())

    def emit(
        self, kind: str, message: str, *, level: str = "info", op: str | None = None, data: dict | None = None
    ) -> None:
        self._event_pub.publish(Event(kind=kind, level=level, message=message, op=op, data=data or {}))  # type: ignore[arg-type]

    # -- commands -----------------------------------------------------------------------

    async def handle(self, command: Any) -> Any:
        # Who may send this (identity, lease), before anything reaches the line.
        self.lease.admit(type(command).__struct_config__.tag, getattr(command, "client", None),
                         motion=isinstance(command, msg.Move | msg.MovePulses))
        if isinstance(command, msg.Move):
            return await self.move(command)
        if isinstance(command, msg.MovePulses):
            return await self.move_pulses(command)
        if isinstance(command, msg.Release):  # before Acquire: Release is its subclass
            return await self.lease.release(command.client)
        if isinstance(command, msg.Acquire):
            return await self.lease.acquire(command.client)
        if isinstance(command, msg.HandStop):
            return await self.stop()
        if isinstance(command, msg.HandWaitStop):
            return await self.wait_stop(command.timeout_s)
        if isinstance(command, msg.HandGetState):
            state = self.state()
            return msg.HandStateReply(connected=state.connected, moving=state.moving, q=state.q, pw=state.pw,
                                      fault=state.fault)
        if isinstance(command, msg.HandLimits):
            return msg.HandLimitsReply(lo=self.cal.usable_lo.tolist(), hi=self.cal.usable_hi.tolist())
        raise Refused("bad_request", f"op {type(command).__struct_config__.tag!r} is not served by the hand yet")

    async def _lease_lost(self, _client: str, _why: str) -> None:
        await self.stop()  # the holder is gone: STOP every channel, as the stop op does
        self.publish_state()

    def _require_link(self) -> None:
        if not self.link.connected:
            raise Refused("not_ready", f"the SSC-32 is not connected ({self.link.reason}); nothing was sent")

    async def _gate(self, mode: str | None, timeout_s: float = 60.0) -> None:
        """mode None refuses while moving; 'wait' waits for the move to end; 'now' goes
        ahead: a new SSC-32 group move starts from where the servos are."""
        if not self.moving or mode == "now":
            return
        if mode == "wait":
            generation = self._stop_generation
            await self._wait_idle(timeout_s)
            if generation != self._stop_generation:
                raise Refused(
                    "busy",
                    "a stop cancelled this move while it waited for the running one (mode 'wait'); nothing was sent",
                )
            return
        raise Refused("busy", "the hand is moving; send mode 'now' to pre-empt the move or 'wait' to queue after it")

    async def move(self, command: msg.Move) -> msg.HandMoveReply:
        q = np.array([[math.nan if v is None else v for v in row] for row in command.q], dtype=float)
        check = self.cal.check_joints(q, clamp=command.clamp)
        if not check.ok:
            raise Refused("out_of_range", check.describe() + "; pass clamp: true to move to the range ends instead")
        clamped = [
            msg.Clamped(finger=c.finger, joint=c.joint, asked=c.angle_deg, used=c.clamped_deg) for c in check.clamped
        ]
        if not check.pulses:
            return msg.HandMoveReply(clamped=clamped, ms=0)  # every joint NaN: MOVEHAND leaves all of them
        ms = self.default_ms if command.ms is None else command.ms
        self._require_link()
        await self._gate(command.mode)
        await self._send_move(GroupMove.from_pulses(check.pulses, time_ms=ms), "move", command.start_at)
        return msg.HandMoveReply(clamped=clamped, ms=ms)

    async def move_pulses(self, command: msg.MovePulses) -> msg.HandMoveReply:
        pulses = {int(ch): pw for ch, pw in command.pw.items()}
        for channel, pulse in sorted(pulses.items()):
            joint = self.cal.joint_of(channel)
            if joint is None:
                raise Refused(
                    "out_of_range",
                    f"channel {channel} is not wired to the hand; "
                    f"hand channels are {', '.join(map(str, self.channels))}",
                )
            lo, hi = self.cal.pulse_range(joint.finger, joint.joint)
            if not lo <= pulse <= hi:
                raise Refused(
                    "out_of_range", f"channel {channel} ({joint}): {pulse} us asked, its servo takes {lo}..{hi} us"
                )
        self._require_link()
        await self._gate(None)
        await self._send_move(GroupMove.from_pulses(pulses, time_ms=command.ms), "move_pulses")
        return msg.HandMoveReply(ms=command.ms)

    async def _send_move(self, move: GroupMove, op: str, start_at: float | None = None) -> None:
        # The SSC-32 does not answer a move; a Q right behind it is the controller's
        # acknowledgement that it took the line (and says whether anything moves).
        parser = ReplyParser()
        move_line = encode(move)
        line = move_line + parser.send(QueryMoving())
        check_start_at(start_at)

        async def write(link: SerialLink) -> bool:
            await sleep_until_send(start_at, self.framing.wire_time_s(len(move_line)))  # holding the line
            link.discard_input()  # late bytes of an exchange that timed out are not this reply
            link.write(line)
            answer = await link.read_exactly(1, timeout=0.2 + 3 * self.framing.wire_time_s(len(line) + 1))
            return parser.feed(answer)[0].moving

        try:
            moving = await self.link.exchange(write)
        except NotConnected as error:
            raise Refused("not_ready", f"the SSC-32 is not connected ({error}); nothing was sent") from None
        except SerialTimeout:
            raise Refused("timeout", "the SSC-32 did not acknowledge the move (no answer to Q)") from None
        except RemoteProtocolError as error:
            raise Refused(
                "device_error", f"the SSC-32 answered the move's Q with garbage ({error}); check the line"
            ) from None
        self._last_move_sent = asyncio.get_running_loop().time()
        self.targets.update({servo.channel: servo.pulse_us for servo in move.servos})
        self.moving = moving
        (self._idle.clear if moving else self._idle.set)()
        self.emit("started", f"{op}: {len(move.servos)} servos in {move.time_ms} ms", op=op,
                  data={"ms": move.time_ms, "channels": [s.channel for s in move.servos]})

    async def stop(self) -> dict:
        self._require_link()
        # As for moves, a Q behind the STOPs is the controller's word that it took them.
        parser = ReplyParser()
        line = b"".join(encode(StopServo(ch)) for ch in self.channels) + parser.send(QueryMoving())

        async def write(link: SerialLink) -> bool:
            link.discard_input()
            link.write(line)
            answer = await link.read_exactly(1, timeout=0.2 + 3 * self.framing.wire_time_s(len(line) + 1))
            return parser.feed(answer)[0].moving

        self._stop_generation += 1  # moves queued with mode 'wait' are cancelled by a stop
        try:
            still_moving = await self.link.exchange(write)
        except NotConnected as error:
            raise Refused("not_ready", f"the SSC-32 is not connected ({error})") from None
        except SerialTimeout:
            raise Refused("timeout", "the SSC-32 did not acknowledge the stop (no answer to Q)") from None
        except RemoteProtocolError as error:
            raise Refused(
                "device_error", f"the SSC-32 answered the stop's Q with garbage ({error}); check the line"
            ) from None
        if still_moving:
            self.node.log.warning("stop_not_confirmed", detail="Q answered '+' after STOP on every channel")
        self._last_move_sent = asyncio.get_running_loop().time()
        self.targets.clear()  # the servos hold wherever they stopped
        was_moving = self.moving
        self.moving = False
        self._idle.set()
        self.emit(
            "stopped",
            "hand stopped" + (" mid-move" if was_moving else ""),
            op="stop",
            level="warning" if was_moving else "info",
        )
        return {"was_moving": was_moving}

    async def _wait_idle(self, timeout_s: float) -> None:
        try:
            async with asyncio.timeout(timeout_s):
                await self._idle.wait()
        except TimeoutError:
            raise Refused("timeout", f"the hand was still moving after {timeout_s} s") from None

    async def wait_stop(self, timeout_s: float) -> dict:
        self._require_link()
        await self._wait_idle(timeout_s)
        return {"moving": False}
