"""The coordinator: run sequences (documents, stored names, or built in Python), follow
their progress, stop them."""

from __future__ import annotations

import asyncio
from collections.abc import Callable
from typing import Any

import msgspec

from armhand.client.connection import Connection, build, expect
from armhand.schemas import decode_plain, ops_of
from armhand.schemas.common import Command, Reply
from armhand.schemas.coord import (
    COORD_COMMANDS,
    CoordCommand,
    CoordStatus,
    CoordStatusReply,
    CoordStop,
    CoordStopReply,
    Run,
    RunReply,
    Sequence,
)

FINISHED = ("done", "aborted")
_OPS = ops_of(*COORD_COMMANDS)


class CoordClient:
    def __init__(self, connection: Connection) -> None:
        self._c = connection
        self._keys = connection.keys

    async def send(self, command: Command, timeout: float | None = None) -> Reply:
        """Send a coordinator command struct (Run, CoordStop, CoordStatus); its reply struct."""
        return await self._c.send(self._keys.coord_cmd, command, CoordCommand, ops=_OPS, timeout=timeout)

    async def run(self, sequence: Sequence | dict[str, Any] | None = None, name: str | None = None) -> RunReply:
        """Start a sequence (a Sequence struct, its map, or `name` of a stored one). The
        whole sequence is checked first; a refusal names the step and the reason."""
        return expect(RunReply, await self.send(build(Run, "run", self._keys.coord_cmd, sequence=sequence, name=name)))

    async def stop(self) -> CoordStopReply:
        return expect(CoordStopReply, await self.send(CoordStop()))

    async def status(self) -> dict[str, Any]:
        """The coordinator's CoordState, as the map `follow` and its `on_state` see."""
        reply = expect(CoordStatusReply, await self.send(CoordStatus()))
        state: dict[str, Any] = msgspec.to_builtins(reply.state)
        return state

    async def follow(self, sequence_name: str, on_state: Callable[[dict[str, Any]], None] | None = None,
                     timeout: float = 3600.0) -> dict[str, Any]:
        """Wait until `sequence_name` is done or aborted; `on_state` sees every CoordState."""
        finished: asyncio.Future[dict[str, Any]] = asyncio.get_running_loop().create_future()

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
