"""The arm device server: the RV-2A on Zenoh, MELFA R-protocol on the CR1's serial line.

    P/arm/state  ArmState after every poll cycle (DSTATE + JPOSF), as often as the line allows
    P/arm/cmd    every op of schemas.arm.ARM -> one reply, after the controller answered
    P/arm/event  accepted, started, done, stopped, error, refused, alarm, alarm_reset,
                 connected, disconnected, fault, fault_cleared (reliable)

The skeleton (runtime.device_server) serves, gates and publishes; the arm supplies its
parts: `line` (one command in flight, timeouts, pacing), `poller` (state and the
handshake), `motion_tracker` (when moves end), `ops` and `motions` (the ops), `targets`
and `validation` (checks before the wire), `requests` (controller refusals into the
contract's codes). A refused command sends no byte."""

from __future__ import annotations

from typing import Any

from armhand.arm.server.line import DEFAULT_ANSWER_MARGIN_S, DEFAULT_MOVE_GAP_S, ControllerLine
from armhand.arm.server.model import ArmModel
from armhand.arm.server.motion_tracker import MotionTracker
from armhand.arm.server.ops import ArmOps
from armhand.arm.server.poller import ArmPoller
from armhand.arm.server.requests import ArmRequests
from armhand.arm.server.targets import VariableMirror
from armhand.kinematics import RV2A, default_rv2a
from armhand.kinematics.warm import warmup_in_thread
from armhand.runtime import Node
from armhand.runtime.device_server import DeviceServer
from armhand.runtime.serial_link import LineFraming, SerialLink
from armhand.schemas import arm as msg

__all__ = ["ArmServer"]


class ArmServer(DeviceServer):
    commands = msg.ARM
    line_name = "CR1"

    def __init__(self, node: Node, port: str, *, baud: int = 9600, framing: str = "8E2",
                 state_hz: float | None = None, move_gap_s: float = DEFAULT_MOVE_GAP_S,
                 answer_margin_s: float = DEFAULT_ANSWER_MARGIN_S, robot: RV2A | None = None,
                 require_identity: bool = False) -> None:
        super().__init__(node, require_identity=require_identity)
        self.robot = robot if robot is not None else default_rv2a()
        self.framing = LineFraming.parse(baud, framing)
        self.model = ArmModel.for_robot(self.robot)
        self.mirror = VariableMirror()
        self.tracker = MotionTracker(self.emit)
        self.line = ControllerLine(port, self.framing, handshake=self._handshake, on_change=self.link_changed,
                                   log=node.log, answer_margin_s=answer_margin_s, move_gap_s=move_gap_s,
                                   moving=lambda: self.tracker.moving, on_fault=self.line_fault)
        self.link = self.line.link
        self.poller = ArmPoller(self.line, self.model, self.tracker, emit=self.emit, publish=self.publish_state,
                                log=node.log, state_hz=state_hz)
        self.requests = ArmRequests(self.line, self.model, self.tracker, self.mirror)
        self.ops = ArmOps(self.requests, self.model, self.tracker, self.mirror, self.robot, self.poller, self.emit)

    # -- the parts the skeleton asks for ------------------------------------------------------

    def ops_target(self) -> ArmOps:
        return self.ops

    async def prepare(self) -> None:
        # Load (or compile) the kernels a move is checked and followed with before serving, off
        # the loop: alive means a move is checked in its goal's 2 ms. Served behind the
        # liveliness token with the kernels' plain copies meanwhile, a first move's envelope
        # check took ~100 ms and an MVS's path ~50 ms more (see kinematics/_plain_kernels.py);
        # waiting for numba instead outlived a client's patience. The kinematics service, whose
        # single-pose answers the plain copies keep fast enough, loads behind its token.
        # The line opens and handshakes meanwhile (9600 baud: a quarter second of the wire
        # the load no longer waits for); its FK runs the plain formula until the load is done.
        loading = warmup_in_thread(batch=False)
        self.start_line()
        await loading

    def state(self) -> msg.ArmState:
        return self.model.to_state(connected=self.line.connected, moving=self.tracker.moving,
                                   fault=self.link.health.fault)

    async def poll_forever(self) -> None:
        await self.poller.run()

    def connected_event(self, reason: str) -> tuple[str, str, dict[str, Any]]:
        # A PPOSF that disagrees with FK of JPOSF: the controller's TOOL/BASE are not the assumed ones.
        warning = self.poller.frames_warning
        return (reason + (f"; {warning}" if warning else ""), "warning" if warning else "info",
                {"port": self.link.url, "framing": str(self.framing), "frames_warning": warning})

    def link_lost(self, reason: str) -> None:
        self.tracker.link_lost(reason)

    async def _handshake(self, link: SerialLink) -> None:
        await self.poller.handshake(link)
