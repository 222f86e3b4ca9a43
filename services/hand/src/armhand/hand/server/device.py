"""The hand device server: TALOS joints on Zenoh, SSC-32 bytes on the serial line.

    P/hand/state  HandState after every poll cycle, as often as the line allows up to state_hz
    P/hand/cmd    every HandCommand op -> one reply, after the board acknowledged
    P/hand/event  accepted, started, done, stopped, refused, error, connected, disconnected,
                  fault, fault_cleared (reliable)

The parts: `line` (the SSC-32 exchanges), `poller` (state and the handshake), `model` (what
is known of the servos between polls), `ops` (one method per op). Lifecycle, serving, the
lease and publishing are the skeleton's (armhand.runtime.device_server)."""

from __future__ import annotations

from typing import Any

from armhand.hand.calibration import HandCalibration
from armhand.hand.server.line import HandLine
from armhand.hand.server.model import HandModel
from armhand.hand.server.ops import DEFAULT_MS, HandOps
from armhand.hand.server.poller import HandPoller
from armhand.runtime import Node
from armhand.runtime.device_server import DeviceServer
from armhand.runtime.serial_link import LineFraming, SerialLink
from armhand.schemas import hand as msg
from armhand.schemas.hand import HAND

__all__ = ["HandServer"]


class HandServer(DeviceServer):
    commands = HAND
    line_name = "SSC-32"

    def __init__(self, node: Node, port: str, calibration: HandCalibration, *, baud: int = 115200,
                 state_hz: float = 100.0, default_ms: int = DEFAULT_MS, require_identity: bool = False) -> None:
        super().__init__(node, require_identity=require_identity)
        self.cal = calibration
        self.framing = LineFraming(baud)  # 8N1
        self.line = HandLine(port, self.framing, handshake=self._handshake, on_change=self.link_changed,
                             on_fault=self.line_fault, log=node.log)
        self.link = self.line.link
        self.model = HandModel(calibration, self.emit)
        self.poller = HandPoller(self.line, self.model, publish=self.publish_state, log=node.log, state_hz=state_hz)
        self.ops = HandOps(self.line, self.model, emit=self.emit, log=node.log, default_ms=default_ms)

    # -- what the skeleton asks of a device ------------------------------------------------

    def ops_target(self) -> object:
        return self.ops

    def state(self) -> msg.HandState:
        return self.model.to_state(connected=self.line.connected, fault=self.line.fault)

    async def poll_forever(self) -> None:
        await self.poller.run()

    def connected_event(self, reason: str) -> tuple[str, str, dict[str, Any]]:
        return reason, "info", {"port": self.link.url, "version": self.model.version}

    def link_lost(self, reason: str) -> None:
        self.model.link_lost(reason)

    async def _handshake(self, link: SerialLink) -> None:
        await self.poller.handshake(link)
