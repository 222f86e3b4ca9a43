"""`Cell`: the async client API of the whole cell, over one Zenoh session.

    async with await Cell.open(connect=["tcp/arm-pc:7447"]) as cell:
        await cell.arm.cntl(True)
        await cell.arm.mov([300, 0, 400, 180, 0, 180])
        await cell.hand.move(J, ms=800)

`identity=` (also on BlockingCell) acts under that identity: see connection.py.
"""

from __future__ import annotations

from typing import Any

from armhand.client.arm import ArmClient
from armhand.client.connection import Connection, open_node
from armhand.client.coord import CoordClient
from armhand.client.hand import HandClient
from armhand.client.kin import KinClient
from armhand.runtime import Node


class Cell:
    def __init__(self, node: Node, timeout: float = 10.0) -> None:
        self.node = node
        self.connection = Connection(node, timeout)
        self.arm = ArmClient(self.connection)
        self.hand = HandClient(self.connection)
        self.kin = KinClient(self.connection)
        self.coord = CoordClient(self.connection)

    @classmethod
    async def open(cls, timeout: float = 10.0, *, identity: str | None = None, **network: Any) -> Cell:
        """network: prefix, connect, listen, multicast_scouting, zenoh_config, mode, name.
        identity: act under it (default: env ARMHAND_IDENTITY, else the Zenoh config's)."""
        return cls(await open_node(identity=identity, **network), timeout)

    @property
    def identity(self) -> str | None:
        return self.node.identity

    def close(self) -> None:
        self.node.close()

    async def __aenter__(self) -> Cell:
        return self

    async def __aexit__(self, *exc: Any) -> None:
        self.close()
