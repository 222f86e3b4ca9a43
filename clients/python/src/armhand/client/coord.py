"""The coordinator: run sequences (documents, stored names, or built in Python), follow
their progress, stop them."""

from __future__ import annotations

import asyncio
from collections.abc import Callable
from typing import Any

from armhand.client.connection import Connection
from armhand.schemas import decode_plain, ops_of
from armhand.schemas.coord import COORD_COMMANDS, CoordCommand

FINISHED = ("done", "aborted")
_OPS = ops_of(*COORD_COMMANDS)


class CoordClient:
    def __init__(self, connection: Connection) -> None:
        self._c = connection
        self._keys = connection.keys

    async def run(self, sequence: Any = None, name: str | None = None) -> dict[str, Any]:
        """Start a sequence (a Sequence struct, its map, or `name` of a stored one). The
        whole sequence is checked first; a refusal names the step and the reason."""
        if sequence is not None and not isinstance(sequence, dict):
            import msgspec

            sequence = msgspec.to_builtins(sequence)
        return await self._c.call(self._keys.coord_cmd, {"op": "run", "sequence": sequence, "name": name}, timeout=30.0,
                                  kind=CoordCommand, ops=_OPS)

    async def stop(self) -> dict[str, Any]:
        return await self._c.call(self._keys.coord_cmd, {"op": "stop"}, kind=CoordCommand, ops=_OPS)

    async def status(self) -> dict[str, Any]:
        return (await self._c.call(self._keys.coord_cmd, {"op": "status"}, kind=CoordCommand, ops=_OPS))["state"]

    async def follow(self, sequence_name: str, on_state: Callable[[dict[str, Any]], None] | None = None,
                     timeout: float = 3600.0) -> dict[str, Any]:
        """Wait until `sequence_name` is done or aborted; `on_state` sees every CoordState."""
        finished: asyncio.Future = asyncio.get_running_loop().create_future()

        def on_sample(_key: str, payload: bytes) -> None:
            state = decode_plain(payload)
            if state.get("sequence") != sequence_name:
                return
            if on_state:
                on_state(state)
            if state.get("state") in FINISHED and not finished.done():
                finished.set_result(state)

        subscriber = self._c.node.subscribe(self._keys.coord_state, on_sample)
        try:
            current = await self.status()  # it may have finished already
            if current.get("sequence") == sequence_name and current.get("state") in FINISHED:
                return current
            async with asyncio.timeout(timeout):
                return await finished
        finally:
            subscriber.undeclare()
