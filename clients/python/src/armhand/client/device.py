"""What the arm and hand clients share: commands on P/<device>/cmd (P/<device>/cmd/as/<identity>
when the connection has an identity), the latest state from P/<device>/state, and
subscriptions to states and events."""

from __future__ import annotations

import asyncio
from collections.abc import Callable
from typing import Any

from armhand.client.connection import Connection
from armhand.schemas import decode_plain, ops_of


class DeviceClient:
    def __init__(self, connection: Connection, device: str, command_kind: Any, commands: tuple[type, ...]) -> None:
        self._c = connection
        # The contract's command union: a request is checked against it before it is sent.
        self._kind, self._ops = command_kind, ops_of(*commands)
        keys = connection.keys
        identity = connection.identity
        self._cmd_key = keys.cmd_as(device, identity) if identity else getattr(keys, f"{device}_cmd")
        self._state_key = getattr(keys, f"{device}_state")
        self._event_key = getattr(keys, f"{device}_event")
        self._latest: dict[str, Any] | None = None
        self._fresh: asyncio.Event | None = None

    async def command(self, op: str, timeout: float | None = None, **fields: Any) -> dict[str, Any]:
        """Send {"op": op, **fields}; return the ok reply or raise Refused. A request the
        contract refuses (a wrong type, a missing field) is refused here, before it is sent."""
        return await self._c.call(self._cmd_key, {"op": op, **fields}, timeout=timeout, kind=self._kind, ops=self._ops)

    async def state(self, timeout: float = 2.0) -> dict[str, Any]:
        """The latest published state. The first call subscribes and waits for one
        message; later calls return at once with the newest one seen."""
        if self._fresh is None:
            self._fresh = asyncio.Event()

            def keep(_key: str, payload: bytes) -> None:
                self._latest = decode_plain(payload)
                self._fresh.set()

            self._c.node.subscribe(self._state_key, keep)
        async with asyncio.timeout(timeout):
            await self._fresh.wait()
        return self._latest  # type: ignore[return-value]

    def subscribe(self, callback: Callable[[dict[str, Any]], None], *, events: bool = False) -> Any:
        """Call `callback(message)` on the event loop for every state (or event) message.
        Returns the Zenoh subscriber; `.undeclare()` it to stop."""
        key = self._event_key if events else self._state_key
        return self._c.node.subscribe(key, lambda _key, payload: callback(decode_plain(payload)))
