"""Kinematics queries through the kinematics service (`armhand serve kin`)."""

from __future__ import annotations

from typing import Any

from armhand.client.connection import Connection


class KinClient:
    def __init__(self, connection: Connection) -> None:
        self._c = connection
        self._keys = connection.keys

    async def arm_fk(self, q: Any, tool: Any = None, base: Any = None) -> dict[str, Any]:
        """q (6,) or (N, 6) degrees -> T, pose (MELFA vector), flag (FL1)."""
        return await self._c.call(self._keys.kin("arm/fk"), {"q": q, "tool": tool, "base": base})

    async def arm_ik(self, target: Any, tool: Any = None, base: Any = None) -> dict[str, Any]:
        """target: MELFA vector or 4x4, or a list of them -> q: 8x6 by FL1 (NaN rows)."""
        return await self._c.call(self._keys.kin("arm/ik"), {"target": target, "tool": tool, "base": base})

    async def arm_duration(self, from_q: Any, op: str, target: Any, **speed: Any) -> float:
        reply = await self._c.call(
            self._keys.kin("arm/duration"), {"from_q": from_q, "op": op, "target": target, **speed}
        )
        return float(reply["seconds"])

    async def hand_fk(self, q: Any) -> dict[str, Any]:
        return await self._c.call(self._keys.kin("hand/fk"), {"q": q})

    async def hand_ik(self, T: Any = None, gen: Any = None) -> dict[str, Any]:
        return await self._c.call(self._keys.kin("hand/ik"), {"T": T, "gen": gen})

    async def system_fk(self, arm_q: Any, hand_q: Any, base: Any = None) -> dict[str, Any]:
        return await self._c.call(self._keys.kin("system/fk"), {"arm_q": arm_q, "hand_q": hand_q, "base": base})
