"""The arm device server: the RV-2A on Zenoh, MELFA R-protocol on the CR1's serial line.

    P/arm/state  ArmState after every poll cycle (DSTATE + JPOSF), as often as the line allows
    P/arm/cmd    every ArmCommand op -> one reply, after the controller answered
    P/arm/event  accepted, started, done, stopped, error, refused, alarm, alarm_reset,
                 connected, disconnected (reliable)

The parts: `arm_line` (one command in flight, timeouts, pacing), `arm_poller` (state and
the handshake), `arm_motion_tracker` (when moves end), `arm_commands` and `arm_motions`
(the ops), `arm_targets` and `arm_validation` (checks before the wire), `arm_requests`
(controller refusals into the contract's codes). A refused command sends no byte."""

from __future__ import annotations

import asyncio
from typing import Any

from armhand.arm.arm_commands import ArmCommands
from armhand.arm.arm_line import DEFAULT_ANSWER_MARGIN_S, DEFAULT_MOVE_GAP_S, ControllerLine
from armhand.arm.arm_model import ArmModel
from armhand.arm.arm_motion_tracker import MotionTracker
from armhand.arm.arm_motions import ArmMotions
from armhand.arm.arm_poller import ArmPoller
from armhand.arm.arm_refusals import ControllerRefused
from armhand.arm.arm_requests import ArmRequests
from armhand.arm.arm_targets import VariableMirror
from armhand.kinematics import RV2A, default_rv2a, warmup
from armhand.runtime import Node, Refused
from armhand.runtime.line_health import emit_line_fault
from armhand.runtime.motion_lease import MotionLease
from armhand.runtime.serial_link import LineFraming, SerialLink
from armhand.schemas import arm as msg
from armhand.schemas import ops_of
from armhand.schemas.events import Event

__all__ = ["ArmServer"]

# Ops that only read: no `accepted` event for them (a monitor polling get_state would flood it).
_QUERIES = (msg.GetState, msg.GetPosition, msg.GetFlag, msg.GetJoints, msg.WaitStop)
# What an anonymous caller may still send when identities are required: stop and the reads.
_OPEN_OPS = ops_of(msg.Stop, *_QUERIES)


class ArmServer:
    def __init__(self, node: Node, port: str, *, baud: int = 9600, framing: str = "8E2",
                 state_hz: float | None = None, move_gap_s: float = DEFAULT_MOVE_GAP_S,
                 answer_margin_s: float = DEFAULT_ANSWER_MARGIN_S, robot: RV2A | None = None,
                 require_identity: bool = False) -> None:
        self.node = node
        self.robot = robot if robot is not None else default_rv2a()
        self.framing = LineFraming.parse(baud, framing)
        self.model = ArmModel.for_robot(self.robot)
        self.mirror = VariableMirror()
        self.tracker = MotionTracker(self.emit)
        self.line = ControllerLine(port, self.framing, handshake=self._handshake, on_change=self._link_changed,
                                   log=node.log, answer_margin_s=answer_margin_s, move_gap_s=move_gap_s,
                                   moving=lambda: self.tracker.moving, on_fault=self._line_fault)
        self.poller = ArmPoller(self.line, self.model, self.tracker, emit=self.emit, publish=self.publish_state,
                                log=node.log, state_hz=state_hz)
        self.requests = ArmRequests(self.line, self.model, self.tracker, self.mirror)
        self.commands = ArmCommands(self.requests, self.model, self.tracker, self.mirror, self.poller, self.emit)
        self.motions = ArmMotions(self.requests, self.model, self.tracker, self.mirror, self.robot)
        self._state_pub = node.publisher(node.keys.arm_state)
        self._event_pub = node.publisher(node.keys.arm_event, reliable=True)
        self.lease = MotionLease(node, "arm", self._lease_lost, emit=self.emit, require_identity=require_identity,
                                 open_ops=_OPEN_OPS)
        c = self.commands
        self._handlers = {
            msg.Cntl: c.cntl, msg.Servo: c.servo, msg.Stop: c.stop, msg.Reset: c.reset,
            msg.SetPosition: c.set_position, msg.SetJoints: c.set_joints, msg.Tool: c.frame, msg.Base: c.frame,
            msg.SpdCmd: c.spd, msg.Ovrd: c.ovrd, msg.Jovrd: c.jovrd, msg.Accel: c.accel,
            msg.GetState: c.get_state, msg.WaitStop: c.wait_stop, msg.GetPosition: c.get_position,
            msg.GetFlag: c.get_flag, msg.GetJoints: c.get_joints,
            msg.Acquire: self._acquire, msg.Release: self._release,
            **dict.fromkeys(msg.MOTION_COMMANDS, self.motions.move),
        }  # fmt: skip

    # -- lifecycle ------------------------------------------------------------------------------

    async def run(self, stop: asyncio.Event) -> None:
        # Load (or compile) the kinematics kernels now, off the loop: the first move must not
        # be the slow one.
        await asyncio.to_thread(warmup)
        self.lease.start()
        self.node.serve(self.node.keys.arm_cmd, self.handle, msg.ArmCommand, ops=ops_of(*msg.ARM_COMMANDS),
                        identity_key=self.node.keys.cmd_as("arm", "*"))
        tasks = [asyncio.create_task(self.line.run()), asyncio.create_task(self.poller.run())]
        try:
            await stop.wait()
        finally:
            for task in tasks:
                task.cancel()
            _, stuck = await asyncio.wait(tasks, timeout=3.0)
            if stuck:
                self.node.log.error("shutdown_stuck", tasks=len(stuck))

    async def _handshake(self, link: SerialLink) -> None:
        await self.poller.handshake(link)

    def _link_changed(self, connected: bool, reason: str) -> None:
        if connected:
            warning = self.poller.frames_warning
            self.emit("connected", reason + (f"; {warning}" if warning else ""), level="warning" if warning else "info",
                      data={"port": self.line.link.url, "framing": str(self.framing), "frames_warning": warning})
        else:
            self.tracker.link_lost(reason)
            self.emit("disconnected", reason, level="error")
        self.publish_state()

    def _line_fault(self, kind: str | None, message: str | None) -> None:
        emit_line_fault(self.emit, "CR1", kind, message)
        self.publish_state()

    # -- state and events -----------------------------------------------------------------------

    def state(self) -> msg.ArmState:
        return self.model.to_state(connected=self.line.connected, moving=self.tracker.moving,
                                   fault=self.line.link.health.fault)

    def publish_state(self) -> None:
        self._state_pub.publish(self.state())

    def emit(
        self, kind: str, message: str, *, level: str = "info", op: str | None = None, data: dict | None = None
    ) -> None:
        event = Event(kind=kind, level=level, message=message, op=op, data=data or {})  # type: ignore[arg-type]
        # Published on the next loop turn: a command's reply goes out first (the event is not
        # what the client waits for), and the order of events is kept.
        self._defer(self._event_pub.publish, event)

    def _defer(self, publish, *args) -> None:
        try:
            asyncio.get_running_loop().call_soon(publish, *args)
        except RuntimeError:  # no loop (tests calling in): publish now
            publish(*args)

    # -- commands -------------------------------------------------------------------------------

    async def handle(self, command: Any) -> Any:
        kind = type(command)  # exact type: Mvs is a subclass of Mov, Mvc of Mvr
        op = kind.__struct_config__.tag
        handler = self._handlers.get(kind)
        try:
            if handler is None:
                raise Refused("bad_request", f"op {op!r} is not served by the arm")
            # Who may send this (identity, lease), before anything reaches the line.
            self.lease.admit(op, getattr(command, "client", None), motion=kind in msg.MOTION_COMMANDS)
            result = await handler(command)
        except ControllerRefused as refusal:
            self.emit("error", refusal.message, level="error", op=op, data={"code": refusal.code, "no": refusal.no})
            raise
        except Refused as refusal:
            self.emit("refused", refusal.message, level="warning", op=op, data={"code": refusal.code})
            raise
        if kind not in _QUERIES:
            if kind not in msg.MOTION_COMMANDS:  # a move's acceptance comes from the tracker
                self.emit("accepted", op, op=op, data=result if isinstance(result, dict) else {})
            self._defer(self.publish_state)  # after the reply, like the events
        return result

    # -- motion lease (the logic is in runtime.motion_lease) ----------------------------------

    async def _acquire(self, command: msg.Acquire) -> dict:
        return await self.lease.acquire(command.client)

    async def _release(self, command: msg.Release) -> dict:
        return await self.lease.release(command.client)

    async def _lease_lost(self, _client: str, _why: str) -> None:
        # The holder is gone: the same stop an operator would send (STOP to the controller).
        await self.commands.stop(msg.Stop())
        self.publish_state()
