"""The shape every device server has: a device supplies its line, its poller and its ops;
this owns the rest.

    P/<device>/state  the device's state, after every poll cycle and after every op that changes it
    P/<device>/cmd    every op of the device's command set -> exactly one reply
    P/<device>/event  accepted, refused, error, started, done, stopped, connected,
                      disconnected, fault, fault_cleared (+ the device's own, e.g. alarm)

Owned here: the lifecycle (the line opened and kept open with its handshake and reconnects,
the poller run beside it, both shut down on stop), serving the command key (with the
identity keys) so that the liveliness token comes only once it serves, dispatch by the op's
struct to the ops method of the same name, the motion lease gate, and publishing.

One ordering rule: a reply never overtakes the event it causes. Events and the state an op
changed are published before the op's reply is handed to Zenoh.

A device subclass sets `commands` (its DeviceCommands) and `line_name`, creates `self.link`
(a DeviceLink whose `handshake` it supplies and whose `on_change` / `on_fault` are
`self.link_changed` / `self.line_fault`), and implements `state()` and `poll_forever()`.
Its ops object (`ops_target()`, the server itself by default) has one coroutine method per
op, named as the op: `async def get_state(self, command) -> command.reply`."""

from __future__ import annotations

import asyncio
from collections.abc import Awaitable, Callable
from typing import Any, ClassVar

from armhand.runtime.device_link import DeviceLink
from armhand.runtime.errors import Refused
from armhand.runtime.line_health import emit_line_fault
from armhand.runtime.motion_lease import MotionLease
from armhand.runtime.node import Node
from armhand.schemas.common import Command, Message, Reply
from armhand.schemas.device import DeviceCommands
from armhand.schemas.events import Event

__all__ = ["DeviceRefused", "DeviceServer", "dispatch_table"]

Handler = Callable[[Any], Awaitable[Reply]]
# The lease ops are the same for every device: the skeleton serves them itself.
_LEASE_OPS = ("acquire", "release")


class DeviceRefused(Refused):
    """The device itself refused (e.g. the CR1's QeR): an `error` event rather than `refused`.
    `details` go into the event's data (e.g. the controller's error number)."""

    def __init__(self, code: str, message: str, **details: Any) -> None:
        super().__init__(code, message)
        self.details = details


def dispatch_table(commands: DeviceCommands, ops: object, lease: MotionLease | None = None) -> dict[type, Handler]:
    """Each command struct of `commands` -> the method of `ops` named as its op (the lease
    ops -> `lease`). TypeError names every op that has no method, so a device that forgot
    one does not start."""
    table: dict[type, Handler] = {}
    missing = []
    for kind in commands.commands:
        op = kind.op_name()
        if op in _LEASE_OPS and lease is not None:
            table[kind] = _lease_handler(lease, op)
            continue
        method = getattr(ops, op, None)
        if method is None or not asyncio.iscoroutinefunction(method):
            missing.append(op)
        else:
            table[kind] = method
    if missing:
        raise TypeError(f"{type(ops).__name__} serves no {', '.join(missing)} of the {commands.device}'s ops; "
                        f"each op needs an `async def <op>(self, command)`")
    return table


def _lease_handler(lease: MotionLease, op: str) -> Handler:
    async def handle(command: Any) -> Reply:
        result = await (lease.acquire if op == "acquire" else lease.release)(command.client)
        reply: Reply = type(command).reply(**result)
        return reply

    return handle


class DeviceServer:
    commands: ClassVar[DeviceCommands]
    line_name: ClassVar[str]  # the device as its messages name it: "CR1", "SSC-32"

    link: DeviceLink

    def __init__(self, node: Node, *, require_identity: bool = False) -> None:
        self.node = node
        device = self.commands.device
        keys = node.keys
        self._cmd_key = keys.device_key(device, "cmd")
        self._state_pub = node.publisher(keys.device_key(device, "state"))
        self._event_pub = node.publisher(keys.device_key(device, "event"), reliable=True)
        self.lease = MotionLease(node, device, self._lease_lost, emit=self.emit, require_identity=require_identity,
                                 open_ops=self.commands.open_ops)
        self._handlers: dict[type, Handler] | None = None
        self._line_tasks: list[asyncio.Task[None]] = []
        self._held_events: list[Event] | None = []  # None once serving

    # -- what a device supplies -----------------------------------------------------------

    def state(self) -> Message:
        raise NotImplementedError

    async def poll_forever(self) -> None:
        raise NotImplementedError

    def ops_target(self) -> object:
        return self

    async def prepare(self) -> None:
        """Work before serving (e.g. loading kernels), so the first command is not the slow one."""

    def connected_event(self, reason: str) -> tuple[str, str, dict[str, Any]]:
        """The `connected` event's message, level and data."""
        return reason, "info", {"port": self.link.url}

    def link_lost(self, reason: str) -> None:
        """The line went away: forget what only a live line can tell (e.g. that it moves)."""

    # -- lifecycle ------------------------------------------------------------------------

    def start_line(self) -> None:
        """Open the line (with its handshake and reconnects) and start polling, if not yet:
        `prepare` may call it so the line comes up while it works."""
        if not self._line_tasks:
            self._line_tasks = [asyncio.create_task(self.link.run()), asyncio.create_task(self.poll_forever())]

    async def run(self, stop: asyncio.Event) -> None:
        self._handlers = dispatch_table(self.commands, self.ops_target(), self.lease)
        try:
            await self.prepare()
            self.lease.start()
            self.node.serve(self._cmd_key, self.handle, self.commands.union, ops=self.commands.ops,
                            identity_key=self.node.keys.cmd_as(self.commands.device, "*"))
            self._serving()
            self.start_line()
            await stop.wait()
        finally:
            tasks = self._line_tasks
            for task in tasks:
                task.cancel()
            if tasks:
                _, stuck = await asyncio.wait(tasks, timeout=3.0)
                if stuck:
                    self.node.log.error("shutdown_stuck", tasks=len(stuck))

    def link_changed(self, connected: bool, reason: str) -> None:
        if connected:
            message, level, data = self.connected_event(reason)
            self.emit("connected", message, level=level, data=data)
        else:
            self.link_lost(reason)
            self.emit("disconnected", reason, level="error")
        self.publish_state()

    def line_fault(self, kind: str | None, message: str | None) -> None:
        emit_line_fault(self.emit, self.line_name, kind, message)
        self.publish_state()

    # -- publishing -----------------------------------------------------------------------

    def publish_state(self) -> None:
        if self._held_events is None:  # serving (see emit)
            self._state_pub.publish(self.state())

    def emit(self, kind: str, message: str, *, level: str = "info", op: str | None = None,
             data: dict[str, Any] | None = None) -> None:
        event = Event(kind=kind, level=level, message=message, op=op, data=data or {})  # type: ignore[arg-type]
        if self._held_events is not None:
            # Not serving yet (the line came up while prepare() ran): held, with the state,
            # until the commands are served, so a client that sees "connected" can command.
            self._held_events.append(event)
            return
        # Published at once: whatever reply follows goes out after it.
        self._event_pub.publish(event)

    def _serving(self) -> None:
        held, self._held_events = self._held_events or [], None
        for event in held:
            self._event_pub.publish(event)
        if held or self.link.connected:  # what the line told while held
            self.publish_state()

    # -- commands -------------------------------------------------------------------------

    async def handle(self, command: Command) -> Reply:
        kind = type(command)  # exact type: a subclass (Mvs of Mov) is its own op
        op = kind.op_name()
        handler = (self._handlers or {}).get(kind)
        try:
            if handler is None:
                raise Refused("bad_request", f"op {op!r} is not served by the {self.commands.device}")
            # Who may send this (identity, lease), before anything reaches the line.
            self.lease.admit(op, getattr(command, "client", None), motion=kind.motion)
            result = await handler(command)
        except DeviceRefused as refusal:
            self.emit("error", refusal.message, level="error", op=op, data={"code": refusal.code, **refusal.details})
            raise
        except Refused as refusal:
            self.emit("refused", refusal.message, level="warning", op=op, data={"code": refusal.code})
            raise
        if not kind.reads:
            if not kind.motion:  # a move's acceptance is the device's to announce (with its plan)
                self.emit("accepted", op, op=op, data=_fields(result))
            self.publish_state()
        return result

    async def _lease_lost(self, _client: str, _why: str) -> None:
        # The holder is gone: the same stop an operator would send.
        try:
            await self.handle(self.commands.stop())
        except Refused as refusal:  # e.g. the line is down: the event says so already
            self.node.log.warning("lease_lost_stop_refused", code=refusal.code, detail=refusal.message)


def _fields(reply: Any) -> dict[str, Any]:
    if isinstance(reply, Reply):
        fields = reply.to_dict()
        fields.pop("ok", None)
        return fields
    return dict(reply) if isinstance(reply, dict) else {}
