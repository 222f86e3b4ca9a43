"""What the arm and hand clients share: commands on P/<device>/cmd (P/<device>/cmd/as/<identity>
when the connection has an identity), built from the device's command set and answered with
typed replies, every op of that set as a method, the latest state from P/<device>/state,
and subscriptions to states and events."""

from __future__ import annotations

import asyncio
import functools
import inspect
from collections.abc import Callable, Coroutine
from typing import Any, TypeVar

import msgspec

from armhand.client.connection import Connection, build, expect
from armhand.schemas import decode_plain
from armhand.schemas.common import Command, Reply
from armhand.schemas.device import DeviceCommands

R = TypeVar("R", bound=Reply)
OpMethod = Callable[..., Coroutine[Any, Any, Reply]]


class DeviceClient:
    """`command(op, **fields)` and `send(struct)` for any op of the device's command set, and
    each op as a method (`await arm.get_flag()`; fields as keywords): an op added to the
    contract is callable here with no client change. The device clients add friendlier
    methods (positional arguments, numpy arrays, plain values) for the toolbox commands."""

    def __init__(self, connection: Connection, commands: DeviceCommands) -> None:
        self._c = connection
        self._commands = commands
        keys, identity = connection.keys, connection.identity
        self._cmd_key = keys.cmd_as(commands.device, identity) if identity else keys.device_key(commands.device, "cmd")
        self._state_key = keys.device_key(commands.device, "state")
        self._event_key = keys.device_key(commands.device, "event")
        self._latest: dict[str, Any] | None = None
        self._fresh: asyncio.Event | None = None

    @property
    def commands(self) -> DeviceCommands:
        return self._commands

    async def command(self, op: str, timeout: float | None = None, **fields: Any) -> Reply:
        """Send `op` with `fields` (None = not given; numpy arrays welcome); return its reply
        struct or raise Refused. A request the contract refuses (an unknown op, a wrong type,
        a missing field) is refused here, before it is sent. `timeout` overrides the wait the
        command itself asks for."""
        return await self.send(build(functools.partial(self._commands.build, op), op, self._cmd_key, **fields), timeout)

    async def send(self, command: Command, timeout: float | None = None) -> Reply:
        """Send a command struct (e.g. `Mov(target="P1")`). A move that names no `client`
        carries the motion lease this connection holds (client/lease.py)."""
        lease = self._c.lease_client
        if lease is not None and type(command).motion and _names_no_client(command):
            command = msgspec.structs.replace(command, client=lease)
        return await self._c.send(self._cmd_key, command, self._commands.union, ops=self._commands.ops,
                                  timeout=timeout)

    async def _ask(self, reply: type[R], op: str, **fields: Any) -> R:
        """`command(op, **fields)` for the friendly methods, whose return type names the reply."""
        return expect(reply, await self.command(op, **fields))

    def __getattr__(self, name: str) -> OpMethod:
        # Only reached for names the class does not define: the ops without a friendly method.
        # Read through __dict__: before __init__ has set it (copy, pickle) there are no ops.
        commands: DeviceCommands | None = self.__dict__.get("_commands")
        kind = commands.by_op.get(name) if commands is not None and not name.startswith("_") else None
        if commands is None or kind is None:
            raise AttributeError(f"{type(self).__name__} has no attribute or op {name!r}")

        async def op(**fields: Any) -> Reply:
            return await self.command(name, **fields)

        # What help() and a notebook show: the struct's fields (keywords) and its reply.
        op.__name__ = op.__qualname__ = name
        op.__doc__ = kind.__doc__ or f"The {commands.device}'s {name} op."
        op.__signature__ = _keywords_of(kind)  # type: ignore[attr-defined]
        return op

    def __dir__(self) -> list[str]:
        return sorted({*super().__dir__(), *self._commands.ops})

    async def state(self, timeout: float = 2.0) -> dict[str, Any]:
        """The latest published state (a map). The first call subscribes and waits for one
        message; later calls return at once with the newest one seen."""
        if self._fresh is None:
            fresh = self._fresh = asyncio.Event()

            def keep(_key: str, payload: bytes) -> None:
                self._latest = decode_plain(payload)
                fresh.set()

            self._c.node.subscribe(self._state_key, keep)
        async with asyncio.timeout(timeout):
            await self._fresh.wait()
        assert self._latest is not None  # set before the event
        return self._latest

    def subscribe(self, callback: Callable[[dict[str, Any]], None], *, events: bool = False) -> Any:
        """Call `callback(message)` on the event loop for every state (or event) message.
        Returns the Zenoh subscriber; `.undeclare()` it to stop."""
        key = self._event_key if events else self._state_key
        return self._c.node.subscribe(key, lambda _key, payload: callback(decode_plain(payload)))


def _names_no_client(command: Command) -> bool:
    """A move that has a `client` field and leaves it unset."""
    return "client" in type(command).__struct_fields__ and getattr(command, "client", None) is None


def _keywords_of(kind: type[Command]) -> inspect.Signature:
    """The signature of an op's method: its struct's fields, as keywords, and its reply."""
    fields = inspect.signature(kind).parameters.values()
    return inspect.Signature([f.replace(kind=inspect.Parameter.KEYWORD_ONLY) for f in fields],
                             return_annotation=kind.reply)
