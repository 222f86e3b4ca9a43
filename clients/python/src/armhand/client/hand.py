"""The hand (MOVEHAND and friends). Joint matrices are 4x5: rows q1..q4, columns fingers
1..5 (index, middle, ring, little, thumb), degrees; NaN or None = leave that joint. Each
method returns the op's reply struct (schemas.hand), or raises Refused; any other op of the
contract is a method too, its fields as keywords."""

from __future__ import annotations

from typing import Any

from armhand.client.connection import ArrayLike, Connection
from armhand.client.device import DeviceClient
from armhand.schemas.arm import LeaseReply, StopReply
from armhand.schemas.common import HandJoints, Mode
from armhand.schemas.hand import HAND, HandLimitsReply, HandMoveReply, HandStateReply, HandWaitStopReply


class HandClient(DeviceClient):
    def __init__(self, connection: Connection) -> None:
        super().__init__(connection, HAND)

    async def move(self, q: HandJoints | ArrayLike, ms: int | None = None, clamp: bool = False,
                   mode: Mode | None = None) -> HandMoveReply:
        """MOVEHAND: one group move of every joint given; refused out_of_range unless clamp."""
        return await self._ask(HandMoveReply, "move", q=_nan_to_none(q), ms=ms, clamp=clamp, mode=mode)

    async def move_pulses(self, pw: dict[int, int] | dict[str, int], ms: int = 1000) -> HandMoveReply:
        """Pulse widths (µs) by SSC-32 channel."""
        return await self._ask(HandMoveReply, "move_pulses", pw={str(k): int(v) for k, v in pw.items()}, ms=ms)

    async def stop(self) -> StopReply:
        return await self._ask(StopReply, "stop")

    async def wait_stop(self, timeout_s: float = 60.0) -> HandWaitStopReply:
        """Until the running move has ended (at most `timeout_s`; the reply wait follows it)."""
        return await self._ask(HandWaitStopReply, "wait_stop", timeout_s=timeout_s)

    async def get_state(self) -> HandStateReply:
        return await self._ask(HandStateReply, "get_state")

    async def limits(self) -> HandLimitsReply:
        return await self._ask(HandLimitsReply, "limits")

    async def acquire(self, client: str) -> LeaseReply:
        return await self._ask(LeaseReply, "acquire", client=client)

    async def release(self, client: str) -> LeaseReply:
        return await self._ask(LeaseReply, "release", client=client)


def _nan_to_none(q: Any) -> Any:
    """NaN as nil (the contract reads both as "leave that joint")."""
    rows = q.tolist() if hasattr(q, "tolist") else q
    if not isinstance(rows, list | tuple):
        return rows  # not a matrix: the contract check says what is accepted
    return [[None if (v is None or v != v) else v for v in row] if isinstance(row, list | tuple) else row
            for row in rows]
