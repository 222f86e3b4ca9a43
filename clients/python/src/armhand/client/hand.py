"""The hand (MOVEHAND and friends). Joint matrices are 4x5: rows q1..q4, columns fingers
1..5 (index, middle, ring, little, thumb), degrees; NaN or None = leave that joint."""

from __future__ import annotations

from typing import Any

from armhand.client.connection import Connection
from armhand.client.device import DeviceClient
from armhand.schemas.hand import HAND_COMMANDS, HandCommand


class HandClient(DeviceClient):
    def __init__(self, connection: Connection) -> None:
        super().__init__(connection, "hand", HandCommand, HAND_COMMANDS)

    async def move(self, q: Any, ms: int | None = None, clamp: bool = False, mode: str | None = None) -> dict[str, Any]:
        """MOVEHAND: one group move of every joint given; refused out_of_range unless clamp."""
        return await self.command("move", q=_nan_to_none(q), ms=ms, clamp=clamp or None, mode=mode,
                                  client=self._c.lease_client)

    async def move_pulses(self, pw: dict[int | str, int], ms: int = 1000) -> dict[str, Any]:
        return await self.command("move_pulses", pw={str(k): int(v) for k, v in pw.items()}, ms=ms,
                                  client=self._c.lease_client)

    async def stop(self) -> dict[str, Any]:
        return await self.command("stop")

    async def wait_stop(self, timeout_s: float = 60.0) -> dict[str, Any]:
        return await self.command("wait_stop", timeout=timeout_s + 5.0, timeout_s=timeout_s)

    async def get_state(self) -> dict[str, Any]:
        return await self.command("get_state")

    async def limits(self) -> dict[str, Any]:
        return await self.command("limits")

    async def acquire(self, client: str) -> dict[str, Any]:
        return await self.command("acquire", client=client)

    async def release(self, client: str) -> dict[str, Any]:
        return await self.command("release", client=client)


def _nan_to_none(q: Any) -> Any:
    rows = q.tolist() if hasattr(q, "tolist") else q
    return [[None if (v is None or v != v) else v for v in row] for row in rows]
